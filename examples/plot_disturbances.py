"""
Wind, rotor lag and a swinging payload
======================================

Beyond the paper's disturbances, every run takes a wind (constant, Dryden turbulence or a
gust), a first-order rotor lag, sensor noise, bias and delay, and a payload hanging on a
cable; each is an override of :func:`quadadrc.simulate` (and a CLI option of
``quadadrc simulate``, and a campaign dimension). The ``"hover"`` case, level hover at 6 m
from the loop's equilibrium, is the plain stage on which each is seen alone. The models are
described in ``docs/model.md`` ("Beyond the paper's disturbances").

Run it as a script: ``python examples/plot_disturbances.py [--out DIR]``.
"""

import argparse
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import quadadrc

ap = argparse.ArgumentParser(description="Wind, rotor lag and a swinging payload")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)
v = quadadrc.VehicleParams()          # the paper's vehicle: 8 kg, linear drag 0.21 N s/m

# %%
# A constant wind
# ---------------
# The drag acts on the air-relative velocity, −k_f (v − w). x and y are not controlled (the
# paper's channels are z, φ, θ, ψ), so a horizontal wind carries the level vehicle along, at
# exactly vx(t) = W (1 − exp(−k_f t / m)).

W = 6.0                                  # m/s, towards world x (wind_direction = 0 rad)
const = quadadrc.simulate("hover", "ladrc", wind="constant", wind_speed=W, t_final=10.0)
vx_exact = W * (1.0 - np.exp(-v.drag * const.t / v.total_mass))
print(f"constant wind: largest |vx - closed form| {np.abs(const['vx'] - vx_exact).max():.2g} "
      f"m/s; altitude error {np.abs(const['z'] - 6.0).max():.2g} m")
assert np.allclose(const["vx"], vx_exact, atol=1e-6)

# %%
# Dryden turbulence
# -----------------
# MIL-F-8785C low-altitude turbulence about a 6 m/s mean wind, drawn from the run's seed
# (reproducible). A centre of pressure 5 cm above the centre of mass
# (``pressure_center_z``) gives the drag a moment that tilts the vehicle in the gusts.

turb = quadadrc.simulate("hover", "ladrc", wind="dryden", wind_speed=W,
                         pressure_center_z=0.05, t_final=10.0, seed=1)
wm = turb.metadata["wind"]
print(f"Dryden: sigma_u = sigma_v = {wm['sigma_u']:.3f} m/s, sigma_w = {wm['sigma_w']:.3f} m/s, "
      f"length scales L_u {wm['L_u']:.1f} m, L_w {wm['L_w']:.1f} m")
dz = np.abs(turb["z"] - 6.0).max()
tilt = np.degrees(np.abs(np.column_stack([turb["phi"], turb["theta"]])).max())
print(f"largest altitude error {1e3 * dz:.2f} mm, largest tilt {tilt:.3f} deg")
assert turb.ok and dz < 0.01 and tilt > 0

fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, layout="constrained")
for c in ("wind_u", "wind_v", "wind_w"):
    axes[0].plot(turb.t, turb[c], label=c)
axes[0].set_ylabel("wind [m/s]")
axes[0].legend(ncol=3, loc="center right")
axes[1].plot(turb.t, 1e3 * (turb["z"] - 6.0), color="k")
axes[1].set_ylabel("z − 6 m [mm]")
axes[2].plot(turb.t, np.degrees(turb["phi"]), label="roll φ")
axes[2].plot(turb.t, np.degrees(turb["theta"]), label="pitch θ")
axes[2].set_ylabel("attitude [deg]")
axes[2].legend()
axes[2].set_xlabel("t [s]")
for ax in axes:
    ax.grid(alpha=0.3)
fig.suptitle("Hover in Dryden turbulence, 6 m/s mean wind, LADRC")
fig.savefig(out / "dryden.png")

# %%
# Rotor lag
# ---------
# ``motor_tau`` makes each rotor's lift follow its command through a first-order lag (the
# actual lifts are states; the result holds ``L1..L4`` and the commands ``L1_cmd..L4_cmd``).
# The lag takes phase from every loop (see the linear-analysis example): in Case 1 the roll
# overshoots more and more.

lag = {tau: quadadrc.simulate(1, "ladrc", motor_tau=tau, t_final=6.0)
       for tau in (0.0, 0.02, 0.05)}
over = {tau: r.metrics["phi"]["overshoot"] for tau, r in lag.items()}
for tau, r in lag.items():
    print(f"motor_tau {1e3 * tau:2.0f} ms: roll overshoot {over[tau]:6.2f} %, settling "
          f"{r.metrics['phi']['settling_time']:.2f} s")
assert all(r.ok for r in lag.values()) and over[0.0] < over[0.02] < over[0.05]

fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
for tau, r in lag.items():
    axes[0].plot(r.t, np.degrees(r["phi"]), label=f"motor_tau {1e3 * tau:g} ms")
axes[0].plot(r.t, np.degrees(r["phi_ref"]), "k--", lw=1, label="reference")
axes[0].set_xlim(0, 4)
axes[0].set_xlabel("t [s]")
axes[0].set_ylabel("roll φ [deg]")
axes[0].set_title("Case 1, LADRC: roll with a rotor lag")
axes[0].legend(loc="lower right")
r = lag[0.05]
axes[1].plot(r.t, np.clip(r["L1_cmd"], 0.0, v.lift_max), label="L1 commanded (clipped)")
axes[1].plot(r.t, r["L1"], label="L1 actual")
axes[1].set_xlim(0, 1.5)
axes[1].set_xlabel("t [s]")
axes[1].set_ylabel("rotor 1 lift [N]")
axes[1].set_title("motor_tau 50 ms: the lift lags its command")
axes[1].legend()
for ax in axes:
    ax.grid(alpha=0.3)
fig.savefig(out / "rotor_lag.png")

# %%
# A swinging payload
# ------------------
# ``payload="suspended"``: a 1.5 kg point mass on a massless 1 m cable, released at a 20°
# swing, the cable cut at 6 s. Hung from the centre of mass the cable exerts no moment, and
# the pendulum swings at √((g/ℓ)(M + m)/M), less about θ0²/16 for a swing of amplitude θ0.
# Hung 20 cm below it (``hook_z``) the cable tilts the vehicle, which damps the swing.

swing, M, m, ell = math.radians(20.0), v.total_mass, 1.5, 1.0
payload = dict(payload="suspended", payload_mass=m, cable_length=ell, swing_angle=swing,
               cable_cut_time=6.0, t_final=10.0)
runs = {"hook at the centre of mass": quadadrc.simulate("hover", "ladrc", **payload),
        "hook 20 cm below": quadadrc.simulate("hover", "ladrc", hook_z=-0.2, **payload)}

r = runs["hook at the centre of mass"]
before = r.t < 6.0
b, t = r["cable_beta"][before], r.t[before]
k = np.nonzero(np.diff(np.sign(b)) != 0)[0]
crossings = t[k] - b[k] * (t[k + 1] - t[k]) / (b[k + 1] - b[k])
omega = math.pi / np.mean(np.diff(crossings))
omega_theory = math.sqrt(v.g / ell * (M + m) / M) * (1.0 - swing ** 2 / 16.0)
print(f"swing frequency {omega:.4f} rad/s, pendulum theory {omega_theory:.4f} rad/s")
assert abs(omega / omega_theory - 1.0) < 0.01
after = r.t > 6.0
assert np.all(r["cable_tension"][after] == 0.0) and np.all(np.isnan(r["payload_x"][after]))

fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, layout="constrained")
for label, rr in runs.items():        # the cable's angle means nothing once it is cut
    beta = np.where(rr.t > 6.0, np.nan, rr["cable_beta"])
    axes[0].plot(rr.t, np.degrees(beta), label=label)
    axes[1].plot(rr.t, rr["cable_tension"], label=label)
    axes[2].plot(rr.t, np.degrees(rr["theta"]), label=label)
axes[1].axhline(m * v.g, color="k", ls=":", lw=1, label="m g")
for ax in axes:
    ax.axvline(6.0, color="r", ls="--", lw=1)
    ax.grid(alpha=0.3)
axes[0].set_ylabel("cable angle β [deg]")
axes[1].set_ylabel("cable tension [N]")
axes[2].set_ylabel("pitch θ [deg]")
axes[2].set_xlabel("t [s] (cable cut at 6 s)")
axes[1].legend(loc="center right")
fig.suptitle("Hover with a 1.5 kg payload on a 1 m cable, LADRC")
fig.savefig(out / "payload.png")
print("done")
