"""
Your own vehicle
================

A user's own vehicle in one file, and every capability of the toolkit run on it.

``examples/light_quad.toml`` is a vehicle file (``quadadrc vehicle`` prints the template with
every field and its unit): a 1.6 kg frame with up to 0.8 kg of payload. This script reads it
and runs, on that vehicle: the trim and linearisation at hover with the loops' margins
(checking the trimmed lift against m g / 4), a tuning from specifications (settling time and
phase margin per channel), Case 1 with the default and the tuned controller, the Lyapunov
check of the adaptive laws over the vehicle's own mass range, a small campaign over its
payload, and the generated C of the controller step. From the command line the same file
goes everywhere with ``--vehicle``::

    quadadrc vehicle --vehicle examples/light_quad.toml
    quadadrc simulate --case 1 --controller ladrc --vehicle examples/light_quad.toml --out out
    quadadrc linearize --controller ladrc --vehicle examples/light_quad.toml
    quadadrc tune --settling-time 2 --channels z,phi,theta --vehicle examples/light_quad.toml

Run it: ``python examples/custom_vehicle.py [--out DIR]``.
"""

import argparse
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import quadadrc
from quadadrc.analysis.linear import analyse
from quadadrc.model.vehicle_file import load_vehicle
from quadadrc.sim.codegen import generate

ap = argparse.ArgumentParser(description="A user's vehicle through the toolkit")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the generated C and the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)
try:
    HERE = Path(__file__).resolve().parent
except NameError:          # sphinx-gallery runs it without __file__, in its folder
    HERE = Path.cwd()

# %%
# The vehicle file
# ----------------
# Every key and value is checked on reading (a misspelt key or a value out of range is
# refused, naming the file and the field); fields left out keep the paper's values. The
# path or the ``VehicleParams`` goes to every function as ``vehicle=``.

v = load_vehicle(HERE / "light_quad.toml")
print(f"vehicle: {v.vehicle_mass:g} kg frame + {v.load_mass:g} kg payload "
      f"(at most {v.max_load:g} kg), arm {v.arm:g} m, Ix {v.Ix:g} kg m^2, "
      f"lift_max {v.lift_max:g} N")

# %%
# Trim and margins at hover
# -------------------------
# The trimmed lifts must carry the weight, m g / 4 each.

res = analyse("ladrc", "hover", vehicle=v)
lifts = np.array(res.trim_lifts)
assert res.stable and np.allclose(lifts, v.total_mass * v.g / 4.0, rtol=1e-9), lifts
print(f"hover: lifts {lifts[0]:.4f} N each (m g / 4 = {v.total_mass * v.g / 4:.4f} N); "
      "phase margins " + ", ".join(f"{ch} {c.phase_margin_deg:.1f}"
                                  for ch, c in res.channels.items()) + " deg")

# %%
# Tuning for this vehicle
# -----------------------
# The default bandwidths are the paper vehicle's; tune altitude and roll for a 1.5 s
# settling time with a 45° phase margin on this one (``check=False``: the full-loop margin is
# checked, the simulated step is not).

t = quadadrc.tune(settling_time=1.5, phase_margin_deg=45.0, channels=("z", "phi"),
                  check=False, vehicle=v)
for ch in t.channels:
    assert abs(t.linear_pm_deg[ch] - 45.0) < 1.0, t.linear_pm_deg
print("tuned: " + ", ".join(f"{ch} w0 {d.w0:.3g} wc {d.wc:.3g} b0 {d.b0:.3g}"
                            for ch, d in t.channels.items()))

# %%
# Case 1 on this vehicle
# ----------------------
# Steps of 6 m, 45°, 35° and 55°, with the default and the tuned LADRC. The large steps drive
# the rotors to ``lift_max``, so Case 1 settles as the saturation allows, not as the linear
# design for small steps at hover says.

runs = {"default": quadadrc.simulate(1, "ladrc", vehicle=v),
        "tuned": quadadrc.simulate(1, "ladrc", vehicle=v, tuning=t)}
fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained")
for label, r in runs.items():
    assert r.ok, r.status
    m = r.metrics
    print(f"Case 1, ladrc {label}: settling z {m['z']['settling_time']:.2f} s, "
          f"phi {m['phi']['settling_time']:.2f} s; overshoot phi {m['phi']['overshoot']:.2f} %"
          f"; peak lift {m['peak_lift']:.2f} N of {v.lift_max:g}")
    axes[0].plot(r.t, r["z"], label=label)
    axes[1].plot(r.t, np.degrees(r["phi"]), label=label)
axes[0].plot(r.t, r["z_ref"], "k--", lw=1, label="reference")
axes[1].plot(r.t, np.degrees(r["phi_ref"]), "k--", lw=1, label="reference")
axes[0].set_ylabel("altitude z [m]")
axes[1].set_ylabel("roll φ [deg]")
axes[1].set_xlabel("t [s]")
axes[1].set_xlim(0, 5)
axes[0].legend(loc="lower right")
for ax in axes:
    ax.grid(alpha=0.3)
fig.suptitle("Case 1 on light_quad.toml: LADRC default and tuned (first 5 s)")
fig.savefig(out / "light_quad_case1.png")

# %%
# The Lyapunov check over this vehicle's masses
# ---------------------------------------------
# The adaptive laws' claim, sampled with true masses from the frame alone to the frame with
# its largest load.

ly = quadadrc.lyapunov("exact-observer", samples=1000, vehicle=v)
lo, hi = ly.mass_estimate_kg
assert math.isclose(lo, v.vehicle_mass) and math.isclose(hi, v.vehicle_mass + v.max_load)
assert ly.holds, ly.worst
print(f"lyapunov (exact observer): claim holds on {100 * ly.fraction_claim_holds:.1f} % "
      f"of {ly.samples} samples, true mass {lo:g}-{hi:g} kg")

# %%
# A campaign over the payload
# ---------------------------
# ``fixed.vehicle`` puts every scenario on this vehicle (in a campaign file, a path relative
# to the file).

loads = [0.0, 0.4, 0.8]
run = quadadrc.campaign({"name": "light", "controller": "ladrc",
                         "fixed": {"vehicle": v, "t_final": 5.0},
                         "grid": {"load_mass": loads}}, workers=1)
assert [r["status"] for r in run.rows] == ["ok"] * len(loads)
iae = {r["params"]["load_mass"]: r["metrics"]["z"]["iae"] for r in run.rows}
print("campaign over the payload: z IAE " + ", ".join(f"{m:g} kg {iae[m]:.3f} m s"
                                                      for m in loads))

# %%
# The controller step as C
# ------------------------
# With this vehicle's numbers, and the tuning, written into it.

info = generate("ladrc", out / "codegen_light_quad", 0.002, vehicle=v, tuning=t)
assert all(Path(f).is_file() for f in info["files"])
print(f"codegen: {len(info['files'])} files, {info['n_instructions']} operations a step")
print("done")
