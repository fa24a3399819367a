"""
The rigid body and the stability map
====================================

The paper's model takes the Euler-angle rates as the body rates (a small-angle model). With
``kinematics="rigid-body"`` the plant is the exact rigid body instead: body rates, Euler's
equations and the Z-Y-X kinematics η' = W(η)⁻¹ ω. At a tilted attitude the attitude
channels then see their inputs through W(η)⁻¹, whose eigenvalues have a phase, and that
phase eats the loops' phase margins: with the paper's allocation Case 1 is lost. The
decoupled allocation (``allocation="decoupled"``) maps the attitude commands through W(η)
first and restores the channels.

This example runs the rigid-body study of the report
(:func:`quadadrc.analysis.studies.rigid_body.rigid_body_study`) for LADRC on Case 1, with
coarse 17 × 17 stability maps over held roll and pitch angles
(:func:`quadadrc.analysis.stability_map.stability_map` behind it), and draws the runs and
the maps.

Run it as a script: ``python examples/plot_rigid_body.py [--out DIR]``.
"""

import argparse
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import TwoSlopeNorm

from quadadrc.analysis.studies.rigid_body import PHYSICS, rigid_body_study

ap = argparse.ArgumentParser(description="The rigid body and the stability map")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)

# %%
# The study
# ---------
# Three physics (kinematics, allocation): the paper's model with the paper's allocation
# (the reproduction), the rigid body with the paper's allocation, and the rigid body with the
# decoupled allocation. For each: the Case-1 run, the loop held at the Case-1 attitude
# (45°, 35°, 55°) and its poles, and the stability map. ``cause="ladrc"`` adds the input
# gain's phase set against LADRC's margins and the roll from which it is lost.

physics = PHYSICS[:3]
s = rigid_body_study(controllers=["ladrc"], cases=[1], physics=physics, map_points=17,
                     verify=False, cause="ladrc")
print(s)
for (k, a) in physics:
    run = s.summaries[(1, "ladrc", k, a)]
    p = s.poles[("ladrc", k, a)]
    print(f"{k:>10} / {a:<9}: Case 1 {run.status} at {run.t_end:g} s; held at the Case-1 "
          f"attitude {'stable' if p.stable else 'UNSTABLE'}, dominant pole "
          f"{p.dominant.real:+.3f} {p.dominant.imag:+.2f}j 1/s")

assert s.summaries[(1, "ladrc", "paper", "paper")].status == "ok"
assert s.summaries[(1, "ladrc", "rigid-body", "paper")].status == "singular"
assert s.summaries[(1, "ladrc", "rigid-body", "decoupled")].status == "ok"
assert not s.poles[("ladrc", "rigid-body", "paper")].stable
assert s.poles[("ladrc", "rigid-body", "decoupled")].stable

# %%
# Why it is lost
# --------------
# At the Case-1 attitude W(η)⁻¹ has eigenvalues 1 and a complex pair whose phase exceeds
# LADRC's phase margins. Along a pure roll W⁻¹ rotates the pitch and yaw inputs by φ itself,
# so the loop is lost where φ passes the margins of those loops.

g = s.input_gain
pm = g.phase_margins_deg
print("eigenvalues of W^-1 at the Case-1 attitude:",
      ", ".join(f"{v.real:.3f}{v.imag:+.3f}j" for v in g.eigenvalues))
print(f"their largest phase {g.phase_deg:.1f} deg; LADRC's phase margins at hover: "
      + ", ".join(f"{ch} {v:.2f}" for ch, v in pm.items()) + " deg")
print(f"along a pure roll the loop is lost at {g.roll_boundary_deg:.2f} deg")
assert g.phase_deg > max(pm.values())
assert pm["theta"] < g.roll_boundary_deg < pm["psi"]

# %%
# The runs
# --------
# The rigid body with the paper's allocation tumbles: the pitch reaches the ±85° limit of
# the Euler angles (the singularity is at 90°) and the run stops with status ``singular``
# (marked x).

fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, layout="constrained")
for (k, a) in physics:
    r = s.runs[(1, "ladrc", k, a)]
    for ax, ch in zip(axes, ("phi", "theta"), strict=True):
        line, = ax.plot(r.t, np.degrees(r[ch]), label=f"{k}, {a} allocation: {r.status}")
        if not r.ok:
            ax.plot(r.t[-1], np.degrees(r[ch][-1]), "x", color=line.get_color(), ms=9)
for ax, ch, what in zip(axes, ("phi", "theta"), ("roll φ", "pitch θ"), strict=True):
    ax.plot(r.t, np.degrees(r[f"{ch}_ref"]), "k--", lw=1, label="reference")
    ax.set_ylabel(f"{what} [deg]")
    ax.grid(alpha=0.3)
for lim in (85.0, -85.0):
    axes[1].axhline(lim, color="r", ls=":", lw=1, label="±85° limit" if lim > 0 else None)
axes[1].legend(loc="lower right", fontsize=8)
axes[1].set_xlabel("t [s]")
axes[1].set_xlim(0, 6)
fig.suptitle("Case 1, LADRC: the paper's model and the rigid body (first 6 s)")
fig.savefig(out / "rigid_body_runs.png")

# %%
# The stability maps
# ------------------
# The largest real part of the closed-loop poles with the loop held at each (roll, pitch),
# yaw 0: blue is stable, red unstable, grey no equilibrium within the rotors' lift. The
# black line is the stability boundary, the star the Case-1 attitude.

fig, axes = plt.subplots(1, 3, figsize=(13, 4.3), sharey=True, layout="constrained")
cmap = plt.get_cmap("RdBu_r").copy()
cmap.set_bad("0.8")
norm = TwoSlopeNorm(vcenter=0.0, vmin=-3.0, vmax=3.0)
for ax, (k, a) in zip(axes, physics, strict=True):
    hm = s.maps[("ladrc", k, a)]
    m = hm.map
    P, T = np.degrees(m.phi), np.degrees(m.theta)
    im = ax.pcolormesh(P, T, np.clip(m.max_real, -3, 3), cmap=cmap, norm=norm, shading="nearest")
    if np.nanmax(m.max_real) > 0 > np.nanmin(m.max_real):
        ax.contour(P, T, m.max_real, levels=[0.0], colors="k", linewidths=1.2)
    ax.plot(45, 35, "*", color="gold", mec="k", ms=14)
    bound = "stable at every scale" if hm.case1_boundary is None else \
        f"lost from {hm.case1_boundary:.3f} × the Case-1 angles"
    ax.set_title(f"{k}, {a} allocation\nstable on {100 * m.stable_fraction:.0f} %; {bound}",
                 fontsize=9)
    ax.set_xlabel("held roll φ [deg]")
    ax.set_aspect("equal")
axes[0].set_ylabel("held pitch θ [deg]")
fig.colorbar(im, ax=axes, label="largest real part of the poles [1/s] (clipped at ±3)")
fig.suptitle("LADRC held at an attitude: where the loop is stable (17 × 17 grid)")
fig.savefig(out / "stability_maps.png")

rb = s.maps[("ladrc", "rigid-body", "paper")]
assert s.maps[("ladrc", "rigid-body", "decoupled")].stable_fraction == 1.0
assert 0.5 < rb.case1_boundary < 1.0
print(f"rigid body, paper allocation: stable on {100 * rb.stable_fraction:.1f} % of the "
      f"admissible attitudes, within |angles| <= {math.degrees(rb.stable_square):.1f} deg on "
      f"the grid; lost from {rb.case1_boundary:.3f} x the Case-1 angles")
print("done")
