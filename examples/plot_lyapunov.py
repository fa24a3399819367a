r"""
The Lyapunov check
==================

The paper's Section 5 proves BP-ALADRC stable with a Lyapunov function (Eq. 46), summed over
the four channels,

.. math::

   V = \sum_{ch} \left[\frac{\sigma^2}{2} + \frac{\tilde k_p^2}{2\varphi}
       + \frac{\tilde k_d^2}{2\zeta}\right] + \frac{\tilde m^2}{2\kappa_m},
   \qquad \sigma = \xi e_1 + \dot e_1,

and claims :math:`\dot V \le -\sum \mu \sigma^2` for the adaptive laws.
:func:`quadadrc.lyapunov` samples that claim with V' computed exactly (a CasADi gradient
times the closed loop's right-hand side) in two settings: ``"exact-observer"``, the proof's
own (the observer states equal the plant's and the total disturbance is cancelled), and
``"full"``, the loop as simulated, with observer errors sampled too. Sampled, not
certified. Details: ``docs/lyapunov.md``.

Run it as a script: ``python examples/plot_lyapunov.py [--out DIR]``.
"""

import argparse
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import quadadrc
from quadadrc.analysis.lyapunov import (
    Region,
    evaluate,
    exact_observer_graph,
    full_graph,
    quadratic,
    sample,
)

ap = argparse.ArgumentParser(description="The paper's Lyapunov claim, sampled")
ap.add_argument("--out", type=Path, default=None,
                help="folder for the figures (default: a temporary one)")
args, _ = ap.parse_known_args()
_tmp = tempfile.TemporaryDirectory()
out = args.out or Path(_tmp.name)
out.mkdir(parents=True, exist_ok=True)

# %%
# The proof's setting
# -------------------
# Samples uniform in a box around hover at 6 m (tracking errors ±0.5 m and ±10°, rates, the
# adapted gains within their projection bounds, the mass estimate and the true mass over
# 5-11 kg).

exact = quadadrc.lyapunov("exact-observer", samples=4000)
print(exact)
assert exact.holds and exact.violations == 0

# %%
# The loop as simulated
# ---------------------
# With the observer errors sampled too (±0.02, ±0.2, ±2 around what each observer state
# estimates) the claim fails on about half of the samples.

full = quadadrc.lyapunov("full", samples=4000)
print(full)
assert not full.holds and 0 < full.violations < full.samples

# %%
# V' against the claimed bound, sample by sample
# ----------------------------------------------
# The graphs behind the check, for a true mass of 8 kg: ``sample`` draws states in the
# region, ``evaluate`` returns V, V', the claimed bound −Σ μ σ² and the commanded lifts on
# each. A sample above the diagonal violates the claim. In the proof's setting V' equals the
# bound to round-off (the laws cancel every other term); with observer errors it does not.

rng = np.random.default_rng(0)
settings = {"exact observer": exact_observer_graph(8.0), "full loop": full_graph(8.0)}
fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharex=True, sharey=True,
                         layout="constrained")
for ax, (label, g) in zip(axes, settings.items(), strict=True):
    X, _ = sample(g, Region(), 2000, rng, 8.0)
    V, Vdot, bound, lifts = evaluate(g, X, 8.0)
    holds = Vdot <= bound + 1e-9 * (1 + np.abs(bound) + np.abs(Vdot))
    print(f"{label}: V' <= bound on {100 * holds.mean():.1f} %, V' <= 0 on "
          f"{100 * (Vdot <= 0).mean():.1f} % of {len(V)} samples")
    if label == "exact observer":
        assert holds.all() and (Vdot <= 0).all()        # negative on every sample
    else:
        assert not holds.all()
    ax.scatter(bound[holds], Vdot[holds], s=4, alpha=0.5, label="claim holds")
    ax.scatter(bound[~holds], Vdot[~holds], s=4, alpha=0.5, color="C3", label="claim fails")
    lo = min(bound.min(), Vdot.min())
    ax.plot([lo, 0], [lo, 0], "k--", lw=1, label="V' = bound")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("claimed bound −Σ μ σ² [units of V per s]")
    ax.set_title(f"{label}: V' ≤ bound on {100 * holds.mean():.1f} %")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", markerscale=3)
axes[0].set_ylabel("V' [units of V per s]")
fig.suptitle("BP-ALADRC, Eq. 46: V' against the paper's bound (true mass 8 kg)")
fig.savefig(out / "lyapunov_samples.png")

# %%
# V along Case 1
# --------------
# The full setting's V evaluated on a simulated run (its state columns are the graph's
# states, by name), with Case 1's references. It falls by two orders of magnitude in the
# first two seconds and levels off above 0: the adapted gains do not return to the ideal
# gains of V. It is not quite monotonic: it rises on a few output steps, by very little.

g = settings["full loop"]
r = quadadrc.simulate(1, "bp-aladrc", t_final=5.0)
ref = np.array([[6.0, 0, 0], [math.radians(45), 0, 0], [math.radians(35), 0, 0],
                [math.radians(55), 0, 0]])
Vt = g.V.map(len(r.t))(np.vstack([r[n] for n in g.state_names]), np.tile(ref, len(r.t)),
                        8.0)
Vt = np.asarray(Vt).ravel()
rise = np.diff(Vt)
print(f"V from {Vt[0]:.1f} to {Vt[-1]:.3f}; it rises on {(rise > 0).sum()} of {rise.size} "
      f"steps of 5 ms, by at most {rise.max():.2g}")
assert Vt[-1] < 0.05 * Vt[0] and Vt.min() > 0
fig, ax = plt.subplots(figsize=(8, 3.5), layout="constrained")
ax.semilogy(r.t, Vt)
ax.set_xlabel("t [s]")
ax.set_ylabel("V of Eq. 46 [mixed units]")
ax.set_title("Case 1, BP-ALADRC: V along the run (full setting)")
ax.grid(alpha=0.3, which="both")
fig.savefig(out / "lyapunov_case1.png")

# %%
# A quadratic Lyapunov function of the linearised loop
# ----------------------------------------------------
# Beside the paper's V: P from AᵀP + PA = −Q for the loop linearised at hover, and the
# largest level of xᵀPx on which the nonlinear derivative stays negative on samples (an
# estimate of the region of attraction).

q = quadratic("bp-aladrc", samples=1000)
print(q)
assert q.exists and q.P_min_eig > 0 and q.roa_level > 0
print("done")
