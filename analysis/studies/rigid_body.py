"""The paper's model beside the rigid body: what the attitude channels see under each allocation,
a one-line summary of a run (converged or not, settling times, IAE), the physics combinations
the report compares, and :func:`rigid_body_study`, which makes every run, linearisation,
stability map and claim of the report's rigid-body section and returns them as a
:class:`RigidBodyStudy`. Numbers, not prose: the report quotes these."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from ...controllers import CONTROLLERS
from ...controllers.base import ALLOCATIONS, CHANNELS
from ...model import dynamics as dyn
from ...model.params import VehicleParams, check_choice
from ...sim.metrics import step_metrics
from ...sim.trim import hold_lift
from ..linear import analyse, linear_model
from ..stability_map import CASE1_ATTITUDE, MAP_LIMIT, StabilityMap, boundary_along
from ..stability_map import stability_map as _stability_map
from . import steps
from .cases import CASES, prepare, simulate
from .claims import claims_for_case
from .rate_search import cost

__all__ = ["PHYSICS", "CLAIM_PHYSICS", "RunSummary", "summarise", "input_gain_eigenvalues",
           "input_gain_phase_deg", "HeldPoles", "HeldMap", "InputGain", "FeedforwardCost",
           "RigidBodyStudy", "rigid_body_study"]

# (kinematics, allocation) pairs, the reproduction first. The paper's allocation on the rigid
# body is what a user gets by switching the plant alone; the decoupled allocation is the
# structure that restores the channels; the paper's model with the decoupled allocation shows
# that the decoupling is not free where the paper's physics held.
PHYSICS = (("paper", "paper"), ("rigid-body", "paper"), ("rigid-body", "decoupled"),
           ("paper", "decoupled"))


def input_gain_eigenvalues(phi: float, theta: float, allocation: str = "paper") -> np.ndarray:
    """Eigenvalues of the rigid body's attitude input gain relative to the controllers' b0.

    With the paper's allocation the Euler accelerations are W(eta)^-1 times the body
    accelerations the mixer produces, so the three attitude channels see diag(b0)^-1 W^-1
    diag(b0) (similar to W^-1) instead of the identity; the decoupled allocation applies W
    first and they see I. The eigenvalues' phase is what eats the loops' phase margin.

    Examples
    --------
    >>> import math
    >>> ev = input_gain_eigenvalues(math.radians(30), 0.0)   # a pure roll rotates by phi
    >>> round(max(abs(math.degrees(math.atan2(v.imag, v.real))) for v in ev), 6)
    30.0
    """
    if check_choice("allocation", allocation, ALLOCATIONS) == "decoupled":
        return np.ones(3, complex)
    Wi = np.asarray(ca.DM(dyn.euler_rate_matrix_inverse(phi, theta)))
    return np.linalg.eigvals(Wi)


def input_gain_phase_deg(phi: float, theta: float, allocation: str = "paper") -> float:
    """The largest |phase| [deg] of :func:`input_gain_eigenvalues`."""
    ev = input_gain_eigenvalues(phi, theta, allocation)
    return float(np.degrees(np.abs(np.angle(ev))).max())


@dataclass(frozen=True)
class RunSummary:
    """One run in a line: exit status, whether every channel ends within the 2 % band of its
    step, settling times [s] (None: not settled by the end) and IAE per channel (SI, rad)."""

    case: int | str          # the paper's number, or a case object's label
    controller: str
    kinematics: str
    allocation: str
    status: str
    t_end: float             # s, where the trajectory ends (the failure time if not "ok")
    converged: bool
    settling: dict
    iae: dict

    def as_dict(self) -> dict:
        return asdict(self)


def summarise(result) -> RunSummary:
    """:class:`RunSummary` of a :class:`~quadadrc.sim.result.SimResult`.

    Parameters
    ----------
    result : SimResult

    Returns
    -------
    RunSummary

    Examples
    --------
    >>> from quadadrc.analysis.studies.cases import simulate
    >>> s = summarise(simulate(1, "ladrc", t_final=4.0))
    >>> s.converged, s.kinematics, s.allocation
    (True, 'paper', 'paper')
    """
    m = {ch: step_metrics(result.t, result[ch], result[f"{ch}_ref"]) for ch in CHANNELS}
    t_final = result.metadata["settings"]["t_final"]
    reached = result.ok and math.isclose(float(result.t[-1]), t_final)
    return RunSummary(
        case=result.metadata.get("case", 0),    # a number, or the label of a case object
        controller=result.metadata.get("controller_name", result.metadata["controller"]["name"]),
        kinematics=result.metadata["vehicle"]["kinematics"],
        allocation=result.metadata["controller"]["allocation"],
        status=result.status, t_end=float(result.t[-1]),
        converged=bool(reached and all(m[ch].settling_time is not None for ch in CHANNELS)),
        settling={ch: m[ch].settling_time for ch in CHANNELS},
        iae={ch: m[ch].iae for ch in CHANNELS})


# ---------------------------------------------------------------------------------------------
# The study: every run, pole, map and claim the report's rigid-body section shows.

# The physics on which the paper's claims are graded again (the paper's model with the
# decoupled allocation is a check of the decoupling, not a model the paper's claims are about).
CLAIM_PHYSICS = PHYSICS[:3]


def _plain(v):
    """``v`` as plain JSON data: tuples to lists, numpy scalars to Python numbers, complex to
    [re, im], non-finite floats to None."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (complex, np.complexfloating)):
        return [_plain(float(v.real)), _plain(float(v.imag))]
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


@dataclass(frozen=True)
class HeldPoles:
    """Poles of the whole linearised loop of ``controller`` held at ``op`` (x, y, vx, vy left
    out; network weights and adapted gains set aside): stable or not, the largest real part
    [1/s] and the dominant pole (largest real part; of a tie, the smallest |imag|)."""

    controller: str
    kinematics: str
    allocation: str
    op: str
    stable: bool
    max_real: float
    dominant: complex
    poles: tuple = field(repr=False)          # complex, sorted by (real, imag)

    def as_dict(self) -> dict:
        return _plain({"controller": self.controller, "kinematics": self.kinematics,
                       "allocation": self.allocation, "op": self.op, "stable": self.stable,
                       "max_real_part": self.max_real, "dominant_pole": self.dominant,
                       "poles": self.poles,
                       "units": {"max_real_part": "1/s", "poles": "[1/s, rad/s]"}})


@dataclass(frozen=True)
class HeldMap:
    """The :class:`~quadadrc.analysis.stability_map.StabilityMap` of one controller on one
    model and allocation, and the scale of the Case-1 attitude from which the loop held there
    is unstable (:func:`~quadadrc.analysis.stability_map.boundary_along`; None: stable at every
    admissible scale up to 1.5)."""

    controller: str
    kinematics: str
    allocation: str
    map: StabilityMap = field(repr=False)
    case1_boundary: float | None

    @property
    def stable_fraction(self) -> float:
        """Share of the admissible attitudes of the map where the loop is stable."""
        return self.map.stable_fraction

    @property
    def stable_square(self) -> float | None:
        """:meth:`StabilityMap.stable_square` [rad]; None: stable at every grid attitude."""
        return self.map.stable_square()

    def as_dict(self) -> dict:
        return _plain({"controller": self.controller, "kinematics": self.kinematics,
                       "allocation": self.allocation, "case1_boundary": self.case1_boundary,
                       "map": self.map.as_dict()})


@dataclass(frozen=True)
class InputGain:
    """What the attitude channels of the rigid body see at an attitude (``phi``, ``theta``,
    ``psi`` [rad]) with the paper's allocation: the eigenvalues of the input gain relative to
    b0 (:func:`input_gain_eigenvalues`) and their largest |phase| [deg], set against the phase
    margins at hover [deg] of ``controller`` (per channel) and the roll [deg] from which that
    controller on the rigid body with the paper's allocation is lost along a pure roll (None:
    not lost within 80 deg). ``controller`` None: the margins and the roll left out."""

    phi: float
    theta: float
    psi: float
    eigenvalues: tuple
    phase_deg: float
    controller: str | None = None
    phase_margins_deg: dict | None = None
    roll_boundary_deg: float | None = None

    def as_dict(self) -> dict:
        return _plain({"phi": self.phi, "theta": self.theta, "psi": self.psi,
                       "eigenvalues": self.eigenvalues, "phase_deg": self.phase_deg,
                       "controller": self.controller,
                       "phase_margins_deg": self.phase_margins_deg,
                       "roll_boundary_deg": self.roll_boundary_deg,
                       "units": {"phi": "rad", "theta": "rad", "psi": "rad"}})


@dataclass(frozen=True)
class FeedforwardCost:
    """The tuning cost (:func:`~quadadrc.analysis.studies.rate_search.cost`: summed ITAE /
    |step|; inf for a failed run) of one controller on one case on the rigid body with the
    decoupled allocation, without and with ``allocation_feedforward``."""

    case: int
    controller: str
    cost_without: float
    cost_with: float

    @property
    def change_pct(self) -> float:
        """100 (with / without - 1) [%]."""
        return 100 * (self.cost_with / self.cost_without - 1)

    def as_dict(self) -> dict:
        return _plain({"case": self.case, "controller": self.controller,
                       "cost_without": self.cost_without, "cost_with": self.cost_with,
                       "change_pct": self.change_pct})


@dataclass(frozen=True, repr=False)
class RigidBodyStudy:
    """Everything :func:`rigid_body_study` found; keys are tuples of (case, controller,
    kinematics, allocation) for runs, (controller, kinematics, allocation) for the held loops
    and (case, kinematics, allocation) for the claims. ``runs`` (the SimResults themselves)
    is not part of :meth:`as_dict`."""

    cases: tuple
    controllers: tuple
    physics: tuple
    summaries: dict               # (case, controller, kinematics, allocation) -> RunSummary
    verification: dict            # the same keys -> largest scaled deviation (verified runs)
    poles: dict                   # (controller, kinematics, allocation) -> HeldPoles
    map_limit: float              # rad, half-width of the maps in roll and pitch
    map_points: int
    hold_lift_at_limit: float     # N per rotor that holds (+-map_limit, +-map_limit)
    maps: dict                    # (controller, kinematics, allocation) -> HeldMap
    input_gain: InputGain
    claims: dict                  # (case, kinematics, allocation) -> tuple of Claim
    feedforward: dict             # (case, controller) -> FeedforwardCost
    runs: dict = field(default_factory=dict, compare=False)   # the summaries' keys -> SimResult

    @property
    def total(self) -> int:
        """Runs per (kinematics, allocation): cases x controllers."""
        return len(self.cases) * len(self.controllers)

    def converged(self, kinematics: str, allocation: str) -> int:
        """How many runs on ``kinematics``, ``allocation`` converged (of :attr:`total`)."""
        return sum(s.converged for (_, _, k, a), s in self.summaries.items()
                   if (k, a) == (kinematics, allocation))

    def verification_split(self) -> tuple[list, list]:
        """The verified runs' largest deviations: (of the runs that converged, of the rest)."""
        conv = [v for key, v in self.verification.items() if self.summaries[key].converged]
        rest = [v for key, v in self.verification.items() if not self.summaries[key].converged]
        return conv, rest

    def map_difference(self, a: str = "bp-ladrc", b: str = "ladrc") -> float | None:
        """The largest |difference| [1/s] between the maps of controllers ``a`` and ``b`` over
        every physics; None unless both were mapped."""
        if a not in self.controllers or b not in self.controllers:
            return None
        return max(float(np.nanmax(np.abs(self.maps[(a,) + k].map.max_real
                                          - self.maps[(b,) + k].map.max_real)))
                   for k in self.physics)

    def claims_held(self, kinematics: str, allocation: str) -> int:
        """How many of the claims graded on ``kinematics``, ``allocation`` hold."""
        return sum(c.verdict == "holds" for (_, k, a), cs in self.claims.items()
                   if (k, a) == (kinematics, allocation) for c in cs)

    def claims_graded(self, kinematics: str, allocation: str) -> int:
        """How many claims were graded on ``kinematics``, ``allocation``."""
        return sum(len(cs) for (_, k, a), cs in self.claims.items()
                   if (k, a) == (kinematics, allocation))

    def feedforward_range(self) -> tuple[float, float] | None:
        """The smallest and the largest :attr:`FeedforwardCost.change_pct` [%]; None without
        feed-forward runs."""
        ch = [f.change_pct for f in self.feedforward.values()]
        return (min(ch), max(ch)) if ch else None

    def as_dict(self) -> dict:
        conv, rest = self.verification_split()
        return _plain({
            "cases": self.cases, "controllers": self.controllers,
            "physics": [{"kinematics": k, "allocation": a} for k, a in self.physics],
            "runs": [s.as_dict() | {"verification_max_deviation": self.verification.get(key)}
                     for key, s in self.summaries.items()],
            "converged": [{"kinematics": k, "allocation": a, "converged": self.converged(k, a),
                           "of": self.total} for k, a in self.physics],
            "verification": {"runs": len(self.verification),
                             "max_converged": max(conv) if conv else None,
                             "max_not_converged": max(rest) if rest else None},
            "poles": [p.as_dict() for p in self.poles.values()],
            "map_limit": self.map_limit, "map_points": self.map_points,
            "hold_lift_at_limit": self.hold_lift_at_limit,
            "maps": [m.as_dict() for m in self.maps.values()],
            "map_difference_bp_ladrc_ladrc": self.map_difference(),
            "input_gain": self.input_gain.as_dict(),
            "claims": [{"case": c, "kinematics": k, "allocation": a,
                        "claims": [x.as_dict() for x in cs]}
                       for (c, k, a), cs in self.claims.items()],
            "feedforward": [f.as_dict() for f in self.feedforward.values()],
            "units": {"map_limit": "rad", "hold_lift_at_limit": "N",
                      "map_difference_bp_ladrc_ladrc": "1/s"}})

    def __repr__(self) -> str:
        conv = ", ".join(f"{k}/{a} {self.converged(k, a)}" for k, a in self.physics)
        return (f"RigidBodyStudy(cases={self.cases}, controllers={len(self.controllers)}, "
                f"runs={len(self.summaries)}, converged: {conv} of {self.total} each; "
                f"maps={len(self.maps)} of {self.map_points}x{self.map_points})")


RunHook = Callable[[int, str, str, str], Any]


def rigid_body_study(runs: Mapping | RunHook | None = None, controllers=None, cases=(1, 2, 3),
                     physics=PHYSICS, map_points: int = 21, verify: bool = True,
                     cause: str | None = "ladrc", progress=None) -> RigidBodyStudy:
    """The paper's model beside the rigid body: every controller on ``cases`` under each
    (kinematics, allocation) of ``physics``, the loops held at the Case-1 attitude, the
    stability maps, the paper's claims graded again, and the feed-forward of the decoupled
    allocation.

    Parameters
    ----------
    runs : mapping or callable, optional
        Runs already made: a mapping (case, controller, kinematics, allocation) -> SimResult
        (a key it lacks is simulated), or a callable ``runs(case, controller, kinematics,
        allocation)`` returning the SimResult, called once per key (the report's cache).
        None: the study simulates every run itself (``quadadrc.simulate`` with ``verify``,
        as the report does).
    controllers : sequence of str, optional
        Registered names; default every one (``quadadrc.controllers.CONTROLLERS``).
    cases : sequence of int
        Case studies (1, 2, 3).
    physics : sequence of (kinematics, allocation)
        Default :data:`PHYSICS`.
    map_points : int
        Grid points per axis of the stability maps over roll and pitch in +-60 deg.
    verify : bool
        Verify the runs the study makes itself (a 100x tighter re-integration).
    cause : str or None
        The controller whose phase margins at hover and pure-roll boundary are set against
        the input gain's phase at the Case-1 attitude (:class:`InputGain`); None leaves them
        out (an analysis and about 800 trims).
    progress : callable or bool, optional
        Each group of work (the runs, the held loops, the maps, the feed-forward runs)
        passed through ``progress(items, desc=..., total=...)``, tqdm's signature (the
        report's bars; ``tqdm.tqdm`` itself works); True: tqdm's bar on stderr. Default
        quiet.

    Returns
    -------
    RigidBodyStudy

    Notes
    -----
    The claims of a case are graded (``claims_for_case``) on each physics of
    :data:`CLAIM_PHYSICS` in ``physics`` when every controller the case compares is among
    ``controllers``. The feed-forward runs (``allocation_feedforward=True``) are made by the
    study whenever ("rigid-body", "decoupled") is in ``physics``; they are not verified.

    Examples
    --------
    >>> s = rigid_body_study(controllers=["ladrc"], cases=[1], map_points=3, verify=False,
    ...                      cause=None)
    >>> s.converged("rigid-body", "paper"), s.converged("rigid-body", "decoupled")
    (0, 1)
    >>> s.poles[("ladrc", "rigid-body", "paper")].stable
    False
    >>> s.maps[("ladrc", "rigid-body", "decoupled")].case1_boundary is None
    True
    >>> s.claims          # Case 1 compares three controllers: not graded on one
    {}
    """
    names = tuple(CONTROLLERS) if controllers is None else tuple(controllers)
    cases, physics = tuple(cases), tuple(tuple(p) for p in physics)

    def run(c: int, n: str, k: str, a: str):
        if callable(runs):
            return runs(c, n, k, a)
        if runs is not None and (c, n, k, a) in runs:
            return runs[(c, n, k, a)]
        return simulate(case=c, controller=n, verify=verify, kinematics=k, allocation=a)

    keys = [(c, n, k, a) for c in cases for n in names for k, a in physics]
    results = {key: run(*key) for key in steps(progress, keys, "runs")}
    summ = {key: summarise(r) for key, r in results.items()}
    ver = {key: r.metadata["verification"]["max_deviation"] for key, r in results.items()
           if r.metadata.get("verification", {}).get("max_deviation") is not None}

    held = [(n, k, a) for n in names for k, a in physics]
    poles = {}
    for n, k, a in steps(progress, held, "loops held at the Case-1 attitude"):
        lp = linear_model(n, "case1-final", kinematics=k, allocation=a).loop_poles()
        lead = lp.poles[np.lexsort((-np.abs(lp.poles.imag), lp.poles.real))[-1]]
        poles[(n, k, a)] = HeldPoles(n, k, a, "case1-final", bool(lp.stable), lp.max_real,
                                     complex(lead), tuple(complex(p) for p in lp.poles))

    maps = {}
    for n, k, a in steps(progress, held, "stability maps"):
        cl = prepare(1, n, kinematics=k, allocation=a).closed_loop
        maps[(n, k, a)] = HeldMap(n, k, a, _stability_map(cl, n=map_points),
                                  boundary_along(cl))
    lift = hold_lift(VehicleParams(), MAP_LIMIT, MAP_LIMIT)

    ph, th, ps = CASE1_ATTITUDE
    ev = input_gain_eigenvalues(ph, th)
    gain = InputGain(ph, th, ps, tuple(complex(v) for v in ev), input_gain_phase_deg(ph, th))
    for who in steps(progress, [] if cause is None else [cause],
                     "phase margins and pure-roll boundary"):
        chans = analyse(who, "hover")["channels"]
        pm = {ch: float(chans[ch]["phase_margin_deg"]) for ch in CHANNELS}
        roll = boundary_along(who, "rigid-body", "paper", direction=(math.radians(1), 0, 0),
                              s_max=80)
        gain = replace(gain, controller=who, phase_margins_deg=pm, roll_boundary_deg=roll)

    claims = {}
    for c in cases:
        compared = CASES[c].controllers
        if not set(compared) <= set(names):
            continue
        for k, a in physics:
            if (k, a) in CLAIM_PHYSICS:
                claims[(c, k, a)] = tuple(claims_for_case(c, {n: results[(c, n, k, a)]
                                                              for n in compared}))

    ff = {}
    if ("rigid-body", "decoupled") in physics:
        for c, n in steps(progress, [(c, n) for c in cases for n in names],
                          "feed-forward runs"):
            r = simulate(c, n, kinematics="rigid-body", allocation="decoupled",
                         allocation_feedforward=True)
            base = results[(c, n, "rigid-body", "decoupled")]
            ff[(c, n)] = FeedforwardCost(c, n, float(cost(base)), float(cost(r)))
    return RigidBodyStudy(cases, names, physics, summ, ver, poles, MAP_LIMIT, int(map_points),
                          lift, maps, gain, claims, ff, results)
