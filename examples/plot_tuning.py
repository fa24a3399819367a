"""
Tuning from specifications
==========================

:func:`quadadrc.tune` turns a 2 % settling time and a phase margin per channel into the
LADRC numbers ω0 (observer bandwidth), ωc (controller bandwidth) and b0 (input gain). The
design uses the closed-form loop of one channel on its plant as linearised at hover; the
result is then checked on the full linearised loop (every channel closed) and, below, on a
simulated hover step and with python-control. Here: the altitude and roll channels to settle
in 1.5 s with a 50° phase margin (pitch is roll's twin, yaw keeps its tuning). The result
is what ``quadadrc tune --json`` writes, and every command takes it as ``--tuning FILE``
(``tuning=`` in Python).

Run it as a script: ``python examples/plot_tuning.py [--out DIR]``.
"""

import argparse
import json
import math
import tempfile
from pathlib import Path

import control as ct
import matplotlib.pyplot as plt
import numpy as np

import quadadrc
from quadadrc.sim.references import ReferenceSet, Step

ap = argparse.ArgumentParser(description="LADRC tuned from a settling time and a margin")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the tuning file and the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)
TS, PM = 1.5, 50.0           # s, deg

# %%
# The design
# ----------
# ``linear_pm_deg`` is the phase margin of the full linearised loop, every channel closed.
# ``check=False`` leaves out the library's own simulated check (a hover step per channel,
# ``simulated_settling``), which the next section does by hand.

t = quadadrc.tune(settling_time=TS, phase_margin_deg=PM, channels=("z", "phi"), check=False)
print(f"{'channel':<8}{'w0 [rad/s]':>11}{'wc [rad/s]':>11}{'b0':>7}{'design settling':>18}"
      f"{'full-loop PM':>15}")
for ch, d in t.channels.items():
    print(f"{ch:<8}{d.w0:>11.2f}{d.wc:>11.3f}{d.b0:>7.3g}{d.settling_time:>16.3f} s"
          f"{t.linear_pm_deg[ch]:>11.2f} deg")
    assert abs(t.linear_pm_deg[ch] - PM) < 1.0

# %%
# A simulated hover step
# ----------------------
# The hover case starts at the loop's equilibrium at 6 m; ``reference`` replaces its
# references (``quadadrc.sim.references``): 0.5 m up and 5° of roll at t = 0.5 s. The
# metrics count time from the start of the run, so the step's settling time is the metric
# less 0.5 s.

ref = ReferenceSet(z=Step(6.5, t0=0.5, initial=6.0), phi=Step(math.radians(5.0), t0=0.5),
                   theta=Step(0.0), psi=Step(0.0))
steps = {"default": quadadrc.simulate("hover", "ladrc", reference=ref, t_final=4.0),
         "tuned": quadadrc.simulate("hover", "ladrc", reference=ref, t_final=4.0, tuning=t)}
for label, r in steps.items():
    st = {ch: r.metrics[ch]["settling_time"] - 0.5 for ch in ("z", "phi")}
    print(f"hover step, {label}: settles in z {st['z']:.3f} s, phi {st['phi']:.3f} s")
    if label == "tuned":       # within 2 % of the target and the 5 ms output grid
        assert all(abs(v - TS) <= 0.02 * TS + 0.005 for v in st.values()), st

# %%
# The tuning file
# ---------------
# ``as_dict()`` is the file ``quadadrc tune --json`` prints: the three numbers per channel,
# the specifications, the design and the checks.

path = out / "tuning.json"
path.write_text(json.dumps(t.as_dict(), indent=1))
print(json.dumps(t.as_dict()["channels"], indent=1))

# %%
# Checking it with python-control
# -------------------------------
# The loop transfer functions of the tuned controller (``tuning=`` takes the result, its
# dict or the file) and their margins; the linearised closed loop's unit step responses and
# their settling times, beside the default tuning's, and the simulated hover steps above
# (scaled to a unit step) on top of them.

default = quadadrc.linearize("ladrc", "hover")
tuned = quadadrc.linearize("ladrc", "hover", tuning=path)
tt = np.linspace(0.0, 4.0, 2001)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
for ax, ch, what in ((axes[0], "z", "altitude"), (axes[1], "phi", "roll")):
    gm, pm, _, wgc = ct.margin(quadadrc.loop_transfer("ladrc", ch, "hover", tuning=t))
    assert abs(pm - PM) < 1.0, (ch, pm)
    for label, sys_ in (("default", default), ("tuned", tuned)):
        sub = sys_[sys_.output_labels.index(ch), sys_.input_labels.index(f"r_{ch}")]
        y = np.squeeze(ct.step_response(sub, tt).outputs)
        settle = ct.step_info(y, tt, SettlingTimeThreshold=0.02)["SettlingTime"]
        line, = ax.plot(tt, y, label=f"{label}: settles in {settle:.2f} s")
        if label == "tuned":
            assert abs(settle - TS) < 0.02 * TS, (ch, settle)
        r = steps[label]
        r0, r1 = r[f"{ch}_ref"][0], r[f"{ch}_ref"][-1]
        ax.plot(r.t - 0.5, (r[ch] - r0) / (r1 - r0), ".", ms=2, color=line.get_color(),
                markevery=8)
    print(f"{ch}: tuned loop phase margin {pm:.2f} deg at {wgc:.2f} rad/s (ct.margin)")
    for edge in (0.98, 1.02):
        ax.axhline(edge, color="k", ls=":", lw=1)
    ax.axvline(TS, color="r", ls="--", lw=1, label=f"target {TS:g} s")
    ax.set_xlim(0, 4)
    ax.set_xlabel("t after the step [s]")
    ax.set_ylabel(f"{what} per unit reference step [-]")
    ax.set_title(f"{what} at hover: linear (lines), simulated (dots)")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
fig.savefig(out / "tuned_steps.png")

# %%
# Case 1 with the tuned controller
# --------------------------------
# Case 1's large steps drive the rotors to their lift limits, so the saturation, not the
# linear design for small steps, sets how fast it settles.

runs = {"default": quadadrc.simulate(1, "ladrc"),
        "tuned": quadadrc.simulate(1, "ladrc", tuning=path)}
assert runs["tuned"].metrics == quadadrc.simulate(1, "ladrc", tuning=t).metrics
fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained")
for label, r in runs.items():
    m = r.metrics
    print(f"Case 1, {label}: settling z {m['z']['settling_time']:.2f} s, phi "
          f"{m['phi']['settling_time']:.2f} s, overshoot phi {m['phi']['overshoot']:.1f} %")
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
fig.suptitle("Case 1, LADRC: default and tuned (first 5 s)")
fig.savefig(out / "tuned_case1.png")
assert all(r.ok for r in runs.values()) and math.isclose(runs["tuned"]["z"][-1], 6.0, rel_tol=0.02)
print("done")
