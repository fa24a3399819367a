"""The report's checks of the toolkit's own tools, each against what the tool does not use:
tuning from specifications against the full linearised loop and simulated steps
(:func:`spec_tuning_check`), robust tuning against the default tuning and a grid search of
the same budget (:func:`robust_tuning_check`), and the paper's Lyapunov claim sampled in
several settings, along trajectories and beside a quadratic function of the linearised loop
(:func:`lyapunov_check`), and the describing function's limit-cycle predictions against
simulated starts (:func:`limit_cycle_check`).

Each returns a dataclass that the report's section renders; the CLI has the tools
themselves (``quadadrc tune``, ``quadadrc lyapunov``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ...controllers import ChannelTuning
from ...model.dynamics import CHANNELS
from ...model.params import LoadRelease, VehicleParams
from ...sim.references import ReferenceSet, Step
from ...sim.result import SimResult
from .. import lyapunov as ly
from ..limit_cycles import ChannelLimitCycles, CycleCheck, analyse_limit_cycles, check_limit_cycles
from ..linear import analyse
from ..robust_tuning import RobustProblem, RobustResult, grid_search, robust_tune
from ..spec_tuning import STEP_SIZES, SpecTuning, simulated_settling, tune_from_specs
from . import steps
from .cases import simulate

__all__ = ["SPECS", "SpecTuningCheck", "spec_tuning_check", "RobustTuningCheck",
           "robust_tuning_check", "LYAPUNOV_SETTINGS", "LyapunovStudy", "lyapunov_check",
           "LAGGED", "LimitCycleCheck", "limit_cycle_check"]

# The report's example: slower altitude, faster attitude, 50 deg of phase margin everywhere.
SPECS = {"z": {"settling_time": 2.5, "phase_margin_deg": 50.0},
         "phi": {"settling_time": 1.2, "phase_margin_deg": 50.0},
         "theta": {"settling_time": 1.2, "phase_margin_deg": 50.0},
         "psi": {"settling_time": 1.5, "phase_margin_deg": 50.0}}


@dataclass(frozen=True)
class SpecTuningCheck:
    """LADRC tuned from ``specs`` and checked, beside the default tuning checked the same
    way: ``default`` is ``analyse("ladrc", "hover").channels``, ``default_settling`` its
    simulated settling times [s]; ``runs`` the hover steps (0.5 m, 5 deg) with each."""

    specs: dict
    result: SpecTuning
    default: dict
    default_settling: dict
    runs: dict

    @property
    def worst_pm_error_deg(self) -> float:
        """The largest |full-loop phase margin - specified| over the channels [deg]."""
        return max(abs(self.result.linear_pm_deg[ch] - self.specs[ch]["phase_margin_deg"])
                   for ch in CHANNELS)

    @property
    def worst_settling_error(self) -> float:
        """The largest |simulated settling time - specified| / specified."""
        return max(abs(self.result.simulated_settling[ch] - self.specs[ch]["settling_time"])
                   / self.specs[ch]["settling_time"] for ch in CHANNELS)

    def __repr__(self) -> str:
        return (f"SpecTuningCheck: largest PM error {self.worst_pm_error_deg:.2g} deg, largest "
                f"settling-time error {100 * self.worst_settling_error:.2g} %")


def spec_tuning_check(specs: dict = SPECS, progress=None) -> SpecTuningCheck:
    """The design of ``specs`` for ladrc (with its two checks), the default tuning's checks
    and the step responses of both; ``progress`` as in
    :func:`~quadadrc.analysis.studies.steps` (three stages)."""
    out: dict = {}

    def design():
        out["result"] = tune_from_specs(specs, "ladrc")

    def default():
        out["default"] = analyse("ladrc", "hover").channels
        out["default_settling"] = simulated_settling("ladrc", {}, CHANNELS)

    def responses():
        ref = ReferenceSet(z=Step(6.0 + STEP_SIZES["z"], initial=6.0),
                           **{c: Step(STEP_SIZES[c]) for c in ("phi", "theta", "psi")})
        tuned = {ch: ChannelTuning(**t) for ch, t in out["result"].tuning().items()}
        out["runs"] = {"default tuning": simulate("hover", "ladrc", reference=ref, t_final=6.0),
                       "tuned from the specifications": simulate("hover", "ladrc", reference=ref,
                                                                 t_final=6.0, **tuned)}

    for stage in steps(progress, [design, default, responses], "stages"):
        stage()
    return SpecTuningCheck(specs=specs, **out)


@dataclass(frozen=True)
class RobustTuningCheck:
    """Robust altitude tuning (:func:`~quadadrc.analysis.robust_tuning.robust_tune`) beside
    the default tuning and a grid search of the same budget: the problem, the solver's dict,
    the three results, the loads where the default loop enters the margin's circle, and the
    responses (the heaviest load's 0.5 m step; the Case-3 release) with both tunings."""

    problem: RobustProblem
    solver: dict                 # robust_tune's dict: status, iterations, calls, ...
    default: RobustResult
    optimum: RobustResult
    grid: RobustResult
    short_loads: tuple           # kg
    step_runs: dict
    release_runs: dict

    def __repr__(self) -> str:
        return (f"RobustTuningCheck: summed ITAE default {self.default.itae:.3g}, grid "
                f"{self.grid.itae:.3g}, gradient {self.optimum.itae:.3g}")


def robust_tuning_check(progress=None) -> RobustTuningCheck:
    """The report's robust tuning and its comparisons; ``progress`` as in
    :func:`~quadadrc.analysis.studies.steps` (four stages)."""
    out: dict = {}

    def build():
        out["problem"] = RobustProblem.build()

    def tune():
        out["solver"] = robust_tune(out["problem"])

    def grid():
        out["grid"] = grid_search(out["problem"], out["solver"]["optimum"].evaluations)

    def responses():
        prob, opt = out["problem"], out["solver"]["optimum"]
        assert prob.C is not None              # set by RobustProblem.build()
        circle = np.asarray(prob.C(prob.default)).ravel()
        out["short_loads"] = tuple(m for (m, _, _), c in zip(prob.plants, circle, strict=True)
                                   if c < 0)
        m0 = {"mass": VehicleParams().total_mass}
        step = ReferenceSet(z=Step(6.5, initial=6.0), phi=Step(0.0), theta=Step(0.0),
                            psi=Step(0.0))
        tuned = {"z": ChannelTuning(w0=opt.w0, wc=opt.wc, b0=opt.b0)}
        out["step_runs"] = {
            "default": simulate("hover", "ladrc", load_mass=max(prob.loads), reference=step,
                                t_final=8.0, **m0),
            "robust (gradient)": simulate("hover", "ladrc", load_mass=max(prob.loads),
                                          reference=step, t_final=8.0, **(m0 | tuned))}
        rel = LoadRelease(kind="ramp", final_load=0.5, t_start=2.0, t_end=8.0)
        out["release_runs"] = {
            "default": simulate("hover", "ladrc", load_mass=3.0, release=rel, t_final=10.0,
                                **m0),
            "robust (gradient)": simulate("hover", "ladrc", load_mass=3.0, release=rel,
                                          t_final=10.0, **(m0 | tuned))}

    for stage in steps(progress, [build, tune, grid, responses], "stages"):
        stage()
    s = out["solver"]
    return RobustTuningCheck(default=s["default"], optimum=s["optimum"], **out)


# The sampled settings of the Lyapunov claim: label -> (graph, check's keywords)
LYAPUNOV_SETTINGS = {
    "exact-observer": ("exact-observer", {}),
    "full, observer exact (errors 0)": ("full", {"region": ly.Region(
        obs_pos=0.0, obs_rate=0.0, obs_dist=0.0)}),
    "full": ("full", {}),
    "full, ω0 × 0.2": ("full", {"w0_scale": 0.2}),
    "exact-observer, rigid body": ("exact-observer", {"kinematics": "rigid-body"}),
    "full, rigid body, paper allocation": ("full", {"kinematics": "rigid-body"}),
    "full, rigid body, decoupled allocation": ("full", {
        "kinematics": "rigid-body", "allocation": "decoupled"})}


@dataclass(frozen=True)
class LyapunovStudy:
    """The Lyapunov claim of Eq. 46 sampled in each of :data:`LYAPUNOV_SETTINGS`
    (``checks``: 20000 samples each), the claim margin V' + Σμσ² over 5000 samples of the
    exact-observer and full settings (``margins``), V(t) along the three cases' bp-aladrc
    runs and one exact-observer trajectory (``series``: label -> (t, V)), the quadratic
    function of the linearised loop (``quadratic``) and the terms of Eq. 49 printed against
    implemented (``terms``)."""

    checks: dict
    margins: dict
    series: dict
    quadratic: ly.QuadraticLyapunov
    terms: list

    @property
    def largest_increase(self) -> dict:
        """Each series' largest one-step increase of V."""
        return {k: float(np.max(np.diff(v[1]))) for k, v in self.series.items()}

    def __repr__(self) -> str:
        ex = self.checks["exact-observer"]
        return (f"LyapunovStudy: {len(self.checks)} settings; the claim holds on "
                f"{100 * ex.fraction_claim_holds:.2f} % of the exact-observer samples")


def lyapunov_check(runs: Mapping[int, SimResult], progress=None) -> LyapunovStudy:
    """The study of :class:`LyapunovStudy`; ``runs`` maps cases 1, 2, 3 to their bp-aladrc
    runs (the report's, run once for every section)."""
    checks = {k: ly.check(g, 20000, 0, **kw)
              for k, (g, kw) in steps(progress, LYAPUNOV_SETTINGS.items(),
                                      "sampled settings (20000 samples each)",
                                      total=len(LYAPUNOV_SETTINGS))}
    margins = {}
    for k in ("exact-observer", "full"):
        g = ly.exact_observer_graph(8.0) if k == "exact-observer" else ly.full_graph(8.0)
        X, _ = ly.sample(g, ly.Region(), 5000, np.random.default_rng(1), 8.0, (5.0, 11.0),
                         (0.5, 2.0))
        _, Dv, Bv, _ = ly.evaluate(g, X, 8.0)
        margins[k] = Dv - Bv
    series = {}
    for case in (1, 2, 3):
        r = runs[case]
        series[f"Case {case}"] = (r.t, ly.along_result(r))
    g = ly.exact_observer_graph(8.0)
    X, _ = ly.sample(g, ly.Region(), 1, np.random.default_rng(3), 8.0, (5.0, 11.0), (0.5, 2.0))
    t, V = ly.trajectory(g, X[0], 10.0, 1001)
    series["exact observer, from a sampled state"] = (t, V)
    return LyapunovStudy(checks=checks, margins=margins, series=series,
                         quadratic=ly.quadratic(), terms=ly.printed_law_terms())


LAGGED = {"motor_tau": 0.05, "sensor_delay": 0.03}     # s: the rotors and sensors compared


@dataclass(frozen=True)
class LimitCycleCheck:
    """LADRC's limit-cycle predictions (the lift saturation's describing function) checked
    by simulated starts on the nominal vehicle and with :data:`LAGGED` (``checks``: every
    channel's), and the roll loop's describing-function analysis of both (``nominal``,
    ``lagged``)."""

    checks: list[CycleCheck]
    nominal: ChannelLimitCycles
    lagged: ChannelLimitCycles


def limit_cycle_check(progress=None) -> LimitCycleCheck:
    """The study of :class:`LimitCycleCheck`; ``progress`` as in
    :func:`~quadadrc.analysis.studies.steps` (one step a vehicle)."""
    vehicles = {"nominal": {}, "rotor lag 50 ms + sensor delay 30 ms": LAGGED}
    checks = [c for label, kw in steps(progress, vehicles.items(),
                                       "predictions and simulated starts", total=len(vehicles))
              for c in check_limit_cycles("ladrc", cases={label: kw})]
    return LimitCycleCheck(checks=checks,
                           nominal=analyse_limit_cycles("ladrc", channels=("phi",))["phi"],
                           lagged=analyse_limit_cycles("ladrc", channels=("phi",),
                                                       **LAGGED)["phi"])
