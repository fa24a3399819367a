"""
Case study 1: three controllers side by side
============================================

The paper's first case study steps the altitude by 6 m and the roll, pitch and yaw by 45°,
35° and 55° from rest, with an 8 kg vehicle (5 kg frame and 3 kg of load). This example runs
it with the three controllers the paper compares (BP-ALADRC, LADRC and DSADRC), prints each
one's step metrics and the paper's claims graded on the runs, and plots the responses.

Everything is in SI units and radians; the figures show angles in degrees and say so.

Run it as a script: ``python examples/plot_case_study.py [--out DIR]`` (the figures are
saved in DIR, a temporary folder by default).
"""

import argparse
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import quadadrc

ap = argparse.ArgumentParser(description="Case study 1 with three controllers")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)

# %%
# Run the case with each controller
# ---------------------------------
# :func:`quadadrc.compare` simulates a case with its controllers (by default the ones the
# paper compares in that case) and grades the paper's claims on the runs.
# :func:`quadadrc.simulate` does one run: ``quadadrc.simulate(1, "ladrc")``.

cmp = quadadrc.compare(1)
print(cmp)
assert cmp.ok, {n: r.status for n, r in cmp.results.items()}

# %%
# Step metrics
# ------------
# ``SimResult.metrics`` holds, per channel, the rise time (10-90 %) and the 2 % settling
# time [s], the overshoot [%], the steady-state error and the IAE (in the channel's SI unit:
# m for the altitude, rad for the angles).

print(f"{'controller':<11}" + "".join(f"{ch + ' settling':>17}" for ch in ("z", "phi",
                                                                           "theta", "psi"))
      + f"{'peak lift':>11}")
for name, r in cmp.results.items():
    m = r.metrics
    print(f"{name:<11}" + "".join(f"{m[ch]['settling_time']:>15.2f} s"
                                  for ch in ("z", "phi", "theta", "psi"))
          + f"{m['peak_lift']:>9.1f} N")

settle_z = {n: r.metrics["z"]["settling_time"] for n, r in cmp.results.items()}
# The altitude ordering the paper claims (BP-ALADRC first, then DSADRC, then LADRC) holds
# with the toolkit's default gains; each run ends inside the 2 % band of the 6 m step.
assert settle_z["bp-aladrc"] < settle_z["dsadrc"] < settle_z["ladrc"], settle_z
for name, r in cmp.results.items():
    assert abs(r["z"][-1] - 6.0) < 0.02 * 6.0, (name, r["z"][-1])

# %%
# The paper's claims
# ------------------
# Each claim of Section 6 for this case, what was measured and the verdict. An absolute
# settling time of the paper's is "not comparable": it belongs to the paper's own gains,
# which it does not publish.

for c in cmp.claims:
    print(f"[{c.verdict}] {c.paper}\n    measured: {c.measured}")

# %%
# One run's own plot
# ------------------
# ``SimResult.plot()`` draws each output and its reference (angles in degrees). It returns a
# matplotlib ``Figure`` that pyplot does not manage; ``plt.figure(fig)`` hands it to pyplot
# (to show it, or here for the gallery to pick it up).

r = cmp.results["bp-aladrc"]
print(r)
fig = plt.figure(r.plot())
fig.savefig(out / "case1_bp-aladrc.png")

# %%
# The three controllers on one figure
# -----------------------------------
# The columns of a result are read by name (``r["z"]``, ``r["phi_ref"]``, ...; ``r.columns``
# lists them all).

labels = {"z": ("altitude z", "m", 1.0), "phi": ("roll φ", "deg", 180 / math.pi),
          "theta": ("pitch θ", "deg", 180 / math.pi), "psi": ("yaw ψ", "deg", 180 / math.pi)}
fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, layout="constrained")
for ax, (ch, (what, unit, scale)) in zip(axes.flat, labels.items(), strict=True):
    for name, res in cmp.results.items():
        ax.plot(res.t, scale * res[ch], label=name)
    ax.plot(r.t, scale * r[f"{ch}_ref"], "k--", lw=1, label="reference")
    ax.set_ylabel(f"{what} [{unit}]")
    ax.set_xlim(0, 5)
    ax.grid(alpha=0.3)
for ax in axes[1]:
    ax.set_xlabel("t [s]")
axes[0, 0].legend(loc="lower right")
fig.suptitle("Case 1: outputs of the three controllers (first 5 s of 10)")
fig.savefig(out / "case1_outputs.png")

# %%
# The rotor lifts
# ---------------
# The 6 m step drives the rotors to their limits (0 and ``lift_max`` = 60 N): the lifts the
# controller commands are clipped, and each observer sees the control the rotors really
# applied.

lift_max = quadadrc.VehicleParams().lift_max
fig, ax = plt.subplots(figsize=(9, 3.5), layout="constrained")
for i in range(1, 5):
    ax.plot(r.t, r[f"L{i}"], label=f"L{i}")
ax.axhline(lift_max, color="k", ls=":", lw=1, label="lift_max")
ax.set_xlim(0, 3)
ax.set_xlabel("t [s]")
ax.set_ylabel("rotor lift [N]")
ax.set_title("Case 1, bp-aladrc: the four rotor lifts (first 3 s)")
ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
ax.grid(alpha=0.3)
fig.savefig(out / "case1_lifts.png")
lifts = np.column_stack([r[f"L{i}"] for i in range(1, 5)])
assert lifts.min() >= 0.0 and lifts.max() <= lift_max + 1e-9
print(f"lifts between {lifts.min():.1f} and {lifts.max():.1f} N; figures in {out}")
print("done")
