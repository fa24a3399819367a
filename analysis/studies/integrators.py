"""The report's cross-checks of its integrators against CVODES, the reference every number
comes from: the one-step Dormand-Prince 5(4) solver on Case 2's noise holds
(:func:`onestep_against_cvodes`), and the compiled whole-run path on the cases' comparison
sets (:func:`compiled_against_cvodes`). Deviations are the largest |difference| over the
run, scaled by max(1, max |x|) per column (``sim.simulator.scaled_deviation``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...sim.native import native_available
from ...sim.result import SimResult
from ...sim.simulator import scaled_deviation
from .cases import CASES, prepare

__all__ = ["OneStepCheck", "onestep_against_cvodes", "CompiledCheck",
           "compiled_against_cvodes"]

OUTPUTS = ("z", "phi", "theta", "psi")


@dataclass(frozen=True)
class OneStepCheck:
    """Case 2 (bp-aladrc, seed 0) with noise held over ``hold_s``: both integrations' wall
    times [s], the one-step solver's steps per hold interval, and the largest scaled
    deviation over every state."""

    hold_s: float
    cvodes_s: float
    dopri_s: float
    steps_per_interval: float
    max_scaled_deviation: float


def onestep_against_cvodes(case2_run: SimResult | None = None,
                           holds=(None, 0.001)) -> list[OneStepCheck]:
    """:class:`OneStepCheck` for each noise hold (None: the case's own 10 ms);
    ``case2_run``: Case 2's bp-aladrc CVODES run when already made (the case's hold)."""
    out = []
    for hold in holds:
        kw = {} if hold is None else {"noise_hold": hold}
        cv = case2_run if hold is None and case2_run is not None else \
            prepare(2, "bp-aladrc", **kw).run()
        sc = prepare(2, "bp-aladrc", method="dopri", **kw)
        dp, states = sc.run(), sc.closed_loop.state_names
        dev = scaled_deviation(*(np.column_stack([r[n] for n in states]) for r in (dp, cv))).max()
        st = dp.metadata["integrator"]["stats"]
        out.append(OneStepCheck(hold_s=dp.metadata["settings"]["dt_out"],
                                cvodes_s=cv.metadata["integrator"]["wall_time_s"],
                                dopri_s=dp.metadata["integrator"]["wall_time_s"],
                                steps_per_interval=st["nsteps"] / st["intervals"],
                                max_scaled_deviation=float(dev)))
    return out


@dataclass(frozen=True)
class CompiledCheck:
    """One run of a case's comparison set: CVODES' and the compiled path's wall times [s]
    (the compiled one with its library already built) and the largest scaled deviation of
    the outputs z, phi, theta, psi."""

    case: int
    controller: str
    cvodes_s: float
    compiled_s: float
    max_scaled_deviation: float


def compiled_against_cvodes(cvodes_run: Callable[[int, str], SimResult] | None = None
                            ) -> list[CompiledCheck] | None:
    """:class:`CompiledCheck` of every controller of Cases 1-3's comparison sets; None
    without a C compiler. ``cvodes_run(case, name)`` gives the CVODES run when already made
    (default: run it)."""
    if not native_available():
        return None
    out = []
    for case in (1, 2, 3):
        for name in CASES[case].controllers:
            cv = cvodes_run(case, name) if cvodes_run is not None else prepare(case, name).run()
            fast = prepare(case, name, compiled=True).run()
            fast = prepare(case, name, compiled=True).run()       # the library built: its time
            a, b = (np.column_stack([r[o] for o in OUTPUTS]) for r in (fast, cv))
            out.append(CompiledCheck(case=case, controller=name,
                                     cvodes_s=cv.metadata["integrator"]["wall_time_s"],
                                     compiled_s=fast.metadata["integrator"]["wall_time_s"],
                                     max_scaled_deviation=float(scaled_deviation(a, b).max())))
    return out
