"""
Linearising the loop: margins and Bode plots
============================================

:func:`quadadrc.linearize` trims the closed loop at an operating point (here hover at 6 m)
and linearises it with exact CasADi Jacobians into a python-control ``StateSpace``.
:func:`quadadrc.loop_transfer` breaks one channel's loop at its plant input and returns the
loop transfer function L(s), on which python-control's own tools run: ``ct.margin``,
``ct.bode_plot``, ``ct.nyquist_plot``. This example reads LADRC's margins both ways and
checks that they agree with the table ``quadadrc linearize`` prints
(:func:`quadadrc.analysis.linear.analyse`).

Run it as a script: ``python examples/plot_linear_margins.py [--out DIR]``.
"""

import argparse
import tempfile
import warnings
from pathlib import Path

import control as ct
import matplotlib.pyplot as plt
import numpy as np

import quadadrc
from quadadrc.analysis.linear import analyse

ap = argparse.ArgumentParser(description="Margins and Bode plots of the linearised loop")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)
CHANNELS = ("z", "phi", "theta", "psi")

# %%
# The closed loop at hover
# ------------------------
# Inputs: the references ``r_<ch>``, additive disturbances ``d_<ch>`` and an injection at
# the plant input ``du_<ch>``; outputs: the four channels and the controller outputs. The
# horizontal position and speed are left out (they never feed back).

sys_ = quadadrc.linearize("ladrc", "hover")
print(sys_.nstates, "states; inputs", sys_.input_labels)
print("outputs", sys_.output_labels)
poles = np.linalg.eigvals(sys_.A)
print(f"largest real part of the closed-loop poles: {poles.real.max():.3f} 1/s")
assert poles.real.max() < 0          # stable at hover

# The observers' disturbance estimate gives integral action: unit DC gain from each
# reference to its output.
for ch in CHANNELS:
    g = ct.dcgain(sys_[sys_.output_labels.index(ch), sys_.input_labels.index(f"r_{ch}")])
    assert abs(g - 1.0) < 1e-9, (ch, g)

# %%
# The step response of the linear model
# -------------------------------------
# A small reference step at hover; python-control's ``step_response`` on the selected
# input-output pair. Pitch lies on roll and yaw on altitude (dashed): the same bandwidths,
# and the drag is too small to part them.

t = np.linspace(0.0, 4.0, 801)
fig, ax = plt.subplots(figsize=(8, 3.5), layout="constrained")
for ch, style in zip(CHANNELS, ("-", "-", "--", "--"), strict=True):
    sub = sys_[sys_.output_labels.index(ch), sys_.input_labels.index(f"r_{ch}")]
    resp = ct.step_response(sub, t)
    ax.plot(resp.time, np.squeeze(resp.outputs), style, label=f"r_{ch} → {ch}")
ax.axhline(1.0, color="k", ls=":", lw=1)
ax.set_xlabel("t [s]")
ax.set_ylabel("output per unit step [m/m or rad/rad]")
ax.set_title("LADRC at hover, linearised: unit reference steps")
ax.legend()
ax.grid(alpha=0.3)
fig.savefig(out / "linear_steps.png")

# %%
# Margins from the loop transfer functions
# ----------------------------------------
# ``ct.margin(L)`` returns the gain margin (a factor), the phase margin [deg] and the two
# crossover frequencies [rad/s]. The same figures are in the table of ``analyse``
# (``quadadrc linearize`` prints it): they must agree.

table = analyse("ladrc", "hover")
loops = {}
print(f"{'channel':<8}{'gain margin':>12}{'phase margin':>15}{'phase x-over':>15}"
      f"{'gain x-over':>15}")
for ch in CHANNELS:
    L = loops[ch] = quadadrc.loop_transfer("ladrc", ch, "hover")
    gm, pm, wpc, wgc = ct.margin(L)
    c = table.channels[ch]
    print(f"{ch:<8}{gm:>12.3f}{pm:>11.2f} deg{wpc:>9.2f} rad/s{wgc:>9.2f} rad/s")
    assert np.allclose([gm, pm, wpc, wgc], [c.gain_margin, c.phase_margin_deg,
                                            c.phase_crossover_rad_s, c.gain_crossover_rad_s],
                       rtol=1e-9), ch
print(table)

# %%
# A Bode plot
# -----------
# ``display_margins`` marks the gain and phase margins and their crossovers. (Roll and pitch
# have the same loop, the vehicle being symmetric; altitude and yaw have the same bandwidths
# and differ only by their drag.)

plt.figure(figsize=(8, 6))
ct.bode_plot(loops["phi"], omega_limits=(0.1, 1000), display_margins=True,
             title="L_phi at hover with its margins")
plt.gcf().savefig(out / "bode_phi_margins.png")

# %%
# What a rotor lag takes away
# ---------------------------
# Every model option of ``simulate`` is an override here too. A first-order rotor lag
# (``motor_tau``, s) adds phase lag near the crossover: the phase margin shrinks, and by
# 50 ms it is nearly gone. (python-control's margin search meets a harmless polynomial
# overflow on these loops; its warning is silenced.)

lagged = {}
for tau in (0.01, 0.02, 0.05):
    lagged[tau] = quadadrc.loop_transfer("ladrc", "phi", "hover", motor_tau=tau)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        gm, pm, _, wgc = ct.margin(lagged[tau])
    print(f"motor_tau {1e3 * tau:4.0f} ms: phase margin {pm:5.1f} deg at {wgc:.2f} rad/s, "
          f"gain margin {gm:.2f}")
    assert pm < table.channels["phi"].phase_margin_deg

plt.figure(figsize=(8, 6))
ct.bode_plot([loops["phi"], *lagged.values()], omega_limits=(0.1, 1000),
             label=["no lag"] + [f"motor_tau {1e3 * t:g} ms" for t in lagged],
             title="L_phi at hover with a rotor lag")
plt.gcf().savefig(out / "bode_phi_lag.png")

# %%
# A Nyquist plot
# --------------
# The same loops. L_phi has a double pole at the origin (the plant's two integrators, its
# drag pole being small), around which python-control indents the contour; both loops are
# stable (no encirclement of -1), and the closer a curve passes to -1 the less margin it has.
# The figure is zoomed around -1 (the indentation draws the large arcs outside it).

for L in (loops["phi"], lagged[0.05]):
    assert ct.nyquist_response(L).count == 0     # the Nyquist criterion: closed loop stable
plt.figure(figsize=(6, 6))
ct.nyquist_plot([loops["phi"], lagged[0.05]], label=["no lag", "motor_tau 50 ms"],
                title="Nyquist plot of L_phi, around -1")
plt.xlim(-4.0, 1.0)
plt.ylim(-2.5, 2.5)
plt.gcf().savefig(out / "nyquist_phi.png")
print("done")
