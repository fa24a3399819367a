"""Calibration of a controller's channel bandwidths to a target settling time (Case Study 1).

The paper claims absolute altitude settling times for Case Study 1 (BP-ALADRC within 1 s,
DSADRC within 1.2 s, LADRC 2.3 s) but publishes no gains, so the toolkit grades those times
"not comparable" (:mod:`.claims`). This study asks the converse question: which bandwidths of
the toolkit's own controllers reproduce the paper's times, and do the paper's other Case-1
claims change when each controller is tuned so?

:func:`calibrate` searches one channel's observer and controller bandwidths (w0, wc) for the
Case-1 settling time (:func:`quadadrc.sim.metrics.step_metrics`, 2 % band) closest to a
target; the input gain b0 is kept at the controller's default, as are the other channels'
tunings. The settling time jumps with the gains (an overshoot peak crossing the band edge
moves the last exit from the band by a whole oscillation, and next to the jump the time dips
to the first entry into the band), so the search is derivative-free: a coarse grid in log
space over a box of the allowed ranges, then cells refined, halved along the directions in
which their times change, where the corner times straddle the target band, where the
overshoot crosses the band's edge (the dips), and around the closest points; then an
optional Nelder-Mead polish. The answer is a **set** -- every grid point within
``tolerance`` of the target, with its ranges -- not one point: many tunings give the same
time. A target that no tuning searched reaches gives an empty set and says why (for the
altitude, also whether the lift limit rules it out for any controller:
:func:`quadadrc.analysis.min_time.minimum_time`); a run that failed or diverged is counted
and never a member. The runs are Case 1's 10 s: the settling time is the last exit from the
band within the run, which a shorter run could miss.

:func:`claims_under` reruns Case 1 with each controller tuned to members of its set and
grades the paper's Case-1 claims (:func:`.claims.claims_for_case`) on every combination of
the members tried, against the default tunings.

Examples
--------
>>> from quadadrc.analysis.studies.calibration import calibrate
>>> cal = calibrate("ladrc", 2.3, bounds={"w0": (10.0, 40.0), "wc": (2.0, 4.0)},
...                 per_decade=3, levels=1, polish=False, crosscheck=0)
>>> cal.reached, cal.b0
(True, 1.0)
>>> all(abs(m.settling_time - 2.3) <= 0.05 * 2.3 for m in cal.members)
True
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ...controllers import CHANNELS, CONTROLLERS, ChannelTuning
from ...sim.metrics import step_metrics
from ...validation import RANGES, InputError, integer, number
from ..min_time import BAND as MT_BAND
from ..min_time import minimum_time
from .cases import get_case, prepare
from .claims import LABELS, Claim, claims_for_case
from .limits import PAPER_SETTLING_TIMES

__all__ = ["PAPER_SETTLING", "DEFAULT_BOUNDS", "CASE1_CONTROLLERS", "Sample", "Calibration",
           "ClaimsUnder", "settling_time", "calibrate",
           "claims_under"]

# The paper's Case-1 altitude settling times [s] (Section 6, Case Study 1): the default targets.
PAPER_SETTLING = PAPER_SETTLING_TIMES[1]      # the paper's Case-1 altitude times [s]
CASE1_CONTROLLERS = ("bp-aladrc", "dsadrc", "ladrc")
# The default search box [rad/s], inside the allowed ranges (validation.RANGES, [1e-3, 1e3]):
# below 0.3 rad/s a tracking double pole -wc needs 5.8 / wc > 19 s to settle in 2 % (the
# 10-s horizon), and a scan of the whole allowed square (quarter-decade grid, all three
# controllers) settled nowhere with w0 or wc below 0.56 rad/s. Pass ``bounds`` to search
# elsewhere (up to the allowed ranges).
DEFAULT_BOUNDS = {"w0": (0.3, 1000.0), "wc": (0.3, 1000.0)}
CASE = 1
HORIZON = 10.0              # s, Case 1's run (studies.cases.CASES[1].t_final)
BAND = MT_BAND              # the settling band, a fraction of the step (the bounds' own)


@dataclass(frozen=True)
class Sample:
    """One simulated tuning: the bandwidths, the settling time of the channel (None: the
    output is outside the 2 % band at the end of the run, or the run stopped) and the run's
    status ("ok", "failed", "diverged", "singular")."""

    w0: float                       # rad/s
    wc: float                       # rad/s
    settling_time: float | None     # s
    status: str = "ok"
    overshoot: float | None = None  # % of the step (None for a run that stopped)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def settled(self) -> bool:
        return self.ok and self.settling_time is not None

    @property
    def time(self) -> float:
        """The settling time, infinite for a run that did not settle (for comparisons)."""
        return math.inf if self.settling_time is None or not self.ok else self.settling_time

    def as_dict(self) -> dict[str, Any]:
        """Plain types only (``json.dumps`` takes it)."""
        return {"w0": float(self.w0), "wc": float(self.wc),
                "settling_time": None if self.settling_time is None
                else float(self.settling_time), "status": self.status,
                "overshoot_pct": None if self.overshoot is None else float(self.overshoot)}

    def __repr__(self) -> str:
        ts = "not settled" if self.settling_time is None else f"{self.settling_time:.4g} s"
        st = "" if self.ok else f", {self.status}"
        return f"Sample(w0={self.w0:.4g}, wc={self.wc:.4g}: {ts}{st})"


def _log_distance(a: Sample, w0: float, wc: float) -> float:
    return math.hypot(math.log10(a.w0 / w0), math.log10(a.wc / wc))


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` found for one controller and channel.

    ``members`` are the grid points (and the polished best point) whose settling time is
    within ``tolerance`` (relative) of ``target``, sorted by (w0, wc); ``best`` is the
    closest point found; ``failed`` the runs whose status was not "ok" (never members);
    ``reason`` says why the set is empty (None when it is not). Bandwidths in rad/s, times
    in s; ``cell`` is the finest grid spacing in log10 units, (w0, wc).
    """

    controller: str
    channel: str
    target: float
    tolerance: float
    b0: float                           # kept at the controller's default
    default: Sample                     # the controller's default tuning and its time
    bounds: tuple[tuple[float, float], tuple[float, float]]   # (w0 lo, hi), (wc lo, hi)
    grid: tuple[int, int]               # coarse points (w0, wc)
    levels: int                         # refinement levels run
    cell: tuple[float, float]           # finest spacing, log10 (w0, wc)
    members: tuple[Sample, ...] = field(repr=False)
    best: Sample | None
    n_runs: int                         # simulations, the polish and the cross-check included
    n_grid: int                         # of which on the grid
    n_polish: int                       # of which by the Nelder-Mead polish
    n_unsettled: int                    # runs "ok" but outside the band at the end
    failed: tuple[Sample, ...] = field(repr=False)
    polished: bool                      # the best point came from the Nelder-Mead polish
    crosscheck_deviation: float | None  # max |T compiled - T interpreted| over the points checked
    wall_time_s: float
    lower_bound: float | None = None    # no controller settles faster (altitude only)
    reason: str | None = None
    notes: tuple[str, ...] = ()

    @property
    def reached(self) -> bool:
        """Some grid point settles within the tolerance of the target."""
        return bool(self.members)

    @property
    def band(self) -> tuple[float, float]:
        """The settling times that count as reaching the target [s]."""
        return (self.target * (1 - self.tolerance), self.target * (1 + self.tolerance))

    def _range(self, key: str) -> tuple[float, float] | None:
        vals = [getattr(m, key) for m in self.members]
        return (float(min(vals)), float(max(vals))) if vals else None

    @property
    def w0_range(self) -> tuple[float, float] | None:
        """(lowest, highest) w0 of the members [rad/s]; None for an empty set."""
        return self._range("w0")

    @property
    def wc_range(self) -> tuple[float, float] | None:
        """(lowest, highest) wc of the members [rad/s]; None for an empty set."""
        return self._range("wc")

    @property
    def settling_range(self) -> tuple[float, float] | None:
        """(lowest, highest) settling time of the members [s]; None for an empty set."""
        return self._range("settling_time")

    def nearest_default(self) -> Sample | None:
        """The member closest to the controller's default tuning (log distance over
        (w0, wc)); None for an empty set."""
        if not self.members:
            return None
        return min(self.members, key=lambda m: _log_distance(m, self.default.w0,
                                                             self.default.wc))

    def as_dict(self) -> dict[str, Any]:
        """Plain types only (``json.dumps`` takes it)."""
        return {"controller": self.controller, "channel": self.channel, "case": CASE,
                "target_s": float(self.target), "tolerance": float(self.tolerance),
                "band_s": [float(x) for x in self.band], "b0": float(self.b0),
                "b0_note": "kept at the controller's default; the other channels too",
                "default": self.default.as_dict(),
                "bounds": {"w0": list(map(float, self.bounds[0])),
                           "wc": list(map(float, self.bounds[1]))},
                "grid": {"coarse": list(self.grid), "levels": self.levels,
                         "finest_cell_log10": [float(c) for c in self.cell]},
                "reached": self.reached, "reason": self.reason,
                "n_members": len(self.members),
                "members": [m.as_dict() for m in self.members],
                "ranges": {"w0": _plain_range(self.w0_range), "wc": _plain_range(self.wc_range),
                           "settling_time": _plain_range(self.settling_range)},
                "nearest_default": None if (nd := self.nearest_default()) is None
                else nd.as_dict(),
                "best": None if self.best is None else self.best.as_dict(),
                "polished": self.polished, "n_runs": self.n_runs, "n_grid": self.n_grid,
                "n_polish": self.n_polish,
                "n_unsettled": self.n_unsettled, "n_failed": len(self.failed),
                "failed": [f.as_dict() for f in self.failed],
                "crosscheck_deviation_s": self.crosscheck_deviation,
                "lower_bound_s": self.lower_bound,
                "wall_time_s": float(self.wall_time_s), "notes": list(self.notes)}

    def __repr__(self) -> str:
        head = (f"Calibration({self.controller}, {self.channel}: target {self.target:g} s "
                f"+-{self.tolerance:.0%}")
        if self.reached:
            w0, wc = self.w0_range, self.wc_range
            assert w0 is not None and wc is not None
            found = (f"{len(self.members)} members, w0 {w0[0]:.3g}-{w0[1]:.3g}, "
                     f"wc {wc[0]:.3g}-{wc[1]:.3g} rad/s")
        else:
            found = "not reached"
        best = "" if self.best is None else (f", best {self.best.settling_time:.4g} s at "
                                             f"w0={self.best.w0:.4g}, wc={self.best.wc:.4g}")
        return (f"{head}: {found}{best}; {self.n_runs} runs, {len(self.failed)} failed, "
                f"{self.wall_time_s:.1f} s)")


def _plain_range(r):
    return None if r is None else [float(r[0]), float(r[1])]


# -- checks --------------------------------------------------------------------------------

def _check_controller(controller) -> str:
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise InputError(f"controller = {controller!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS))
    return controller


def _check_channel(channel) -> str:
    if not isinstance(channel, str) or channel not in CHANNELS:
        raise InputError(f"channel = {channel!r} is not known; allowed: "
                         + ", ".join(CHANNELS))
    return channel


def _check_target(target, controller: str, channel: str) -> float:
    if target is None:
        if channel != "z" or controller not in PAPER_SETTLING:
            raise InputError(f"target: the paper claims no Case-1 settling time for "
                             f"{controller}'s {channel} channel, so give one; allowed: a time "
                             "> 0 s (the paper's are for the altitude: " + ", ".join(
                                 f"{n} {v:g} s" for n, v in PAPER_SETTLING.items()) + ")")
        return PAPER_SETTLING[controller]
    return number("target", target, 0.0, None, lo_open=True, unit="s")


def _check_bounds(bounds) -> tuple[tuple[float, float], tuple[float, float]]:
    b = dict(DEFAULT_BOUNDS)
    if bounds is not None:
        if not isinstance(bounds, Mapping):
            raise InputError(f"bounds = {bounds!r} is not allowed; allowed: a dict with keys "
                             "'w0' and/or 'wc', each (low, high) in rad/s")
        for k, v in bounds.items():
            if k not in b:
                raise InputError(f"bounds key {k!r} is not known; allowed: 'w0', 'wc'")
            if not isinstance(v, (tuple, list)) or len(v) != 2:
                raise InputError(f"bounds[{k!r}] = {v!r} is not allowed; allowed: (low, high) "
                                 f"within {RANGES[k].text()}")
            b[k] = tuple(v)
    out = []
    for k in ("w0", "wc"):
        r = RANGES[k]
        lo = number(f"bounds[{k!r}][0]", b[k][0], r.lo, r.hi, unit=r.unit)
        hi = number(f"bounds[{k!r}][1]", b[k][1], r.lo, r.hi, unit=r.unit)
        if not hi > lo:
            raise InputError(f"bounds[{k!r}] = ({lo:g}, {hi:g}) is empty; allowed: low < high "
                             f"within {r.text()}")
        out.append((lo, hi))
    return out[0], out[1]


# -- one run -----------------------------------------------------------------------------

def settling_time(controller: str, w0: float, wc: float, channel: str = "z", *,
                  b0: float | None = None, compiled: bool = True) -> Sample:
    """The Case-1 settling time (2 % band) of ``channel`` with its bandwidths set to
    ``w0``, ``wc`` (``b0`` the controller's default when None; the other channels at their
    defaults), from one run with ``metrics_only``.

    Parameters
    ----------
    controller : str
        A registered controller name.
    w0, wc : float
        Observer and controller bandwidths [rad/s], within ``validation.RANGES``.
    channel : {"z", "phi", "theta", "psi"}
    b0 : float, optional
        The channel's input-gain estimate; None keeps the default.
    compiled : bool
        Run through the compiled whole-run integrator (``SimSettings.compiled``).

    Returns
    -------
    Sample
        ``settling_time`` None if the output is outside the band at 10 s or the run stopped
        (``status`` says which).

    Examples
    --------
    >>> s = settling_time("ladrc", 15.0, 3.0)
    >>> s.status, round(s.settling_time, 2)
    ('ok', 2.11)
    """
    controller, channel = _check_controller(controller), _check_channel(channel)
    if b0 is None:
        b0 = _default_tuning(controller, channel).b0
    return _run(controller, channel, float(w0), float(wc), float(b0), compiled)


def _default_tuning(controller: str, channel: str) -> ChannelTuning:
    ctrl = prepare(CASE, controller).closed_loop.controller
    if not callable(getattr(ctrl, "tuning", None)):
        raise InputError(f"controller = {controller!r} has no per-channel tuning (w0, wc, b0) "
                         "to calibrate; allowed: " + ", ".join(
                             n for n in CONTROLLERS if n != controller))
    # an optional capability, checked above: not in the Controller protocol
    return ctrl.tuning(channel)  # type: ignore[attr-defined]


def _run(controller: str, channel: str, w0: float, wc: float, b0: float,
         compiled: bool) -> Sample:
    r = prepare(CASE, controller, compiled=compiled,
                **{channel: ChannelTuning(w0, wc, b0)}).run(metrics_only=True)
    if not r.ok:
        return Sample(w0, wc, None, r.status)
    m = step_metrics(r.t, r[channel], r[f"{channel}_ref"], BAND)
    return Sample(w0, wc, m.settling_time, "ok", m.overshoot)


# -- the search ----------------------------------------------------------------------------

def _value(s: Sample, horizon: float) -> float:
    """A run's time for the refinement: its settling time, or the horizon for a run that
    never settled or stopped (its time is beyond the run); never a member's."""
    return s.settling_time if s.settled else horizon     # type: ignore[return-value]


class _Lattice:
    """The evaluated points of a log-spaced lattice whose finest spacing is the coarse one
    divided by 2**levels (integer indices; a point is simulated once)."""

    def __init__(self, evaluate: Callable[[float, float], Sample], bounds, n, levels: int):
        self.evaluate = evaluate
        self.scale = 2 ** levels
        self.n = n
        self.lo = [math.log10(bounds[0][0]), math.log10(bounds[1][0])]
        self.h = [(math.log10(bounds[k][1]) - self.lo[k]) / ((n[k] - 1) * self.scale)
                  for k in (0, 1)]
        self.points: dict[tuple[int, int], Sample] = {}

    def at(self, i: int, j: int) -> Sample:
        if (i, j) not in self.points:
            self.points[(i, j)] = self.evaluate(10 ** (self.lo[0] + i * self.h[0]),
                                                10 ** (self.lo[1] + j * self.h[1]))
        return self.points[(i, j)]


def _corners(cell):
    i, j, si, sj = cell
    return ((i, j), (i + si, j), (i, j + sj), (i + si, j + sj))


def _crosses(a: Sample, b: Sample) -> bool:
    """Whether the overshoot crosses the band's edge between two settled runs."""
    if not (a.settled and b.settled) or a.overshoot is None or b.overshoot is None:
        return False
    return min(a.overshoot, b.overshoot) <= 100 * BAND < max(a.overshoot, b.overshoot)


def _needs(pts, vals, lo: float, hi: float, floor: float) -> bool:
    """Whether a cell with corners ``pts`` (times ``vals``) may hold a time in [lo, hi]
    that none of its corners has: the corners straddle the band, or the overshoot crosses
    the band's edge inside it (where the settling time jumps: on the side of the smaller
    overshoot it dips to the first entry into the band, below the corners' times) and the
    band is neither above every corner nor below ``floor`` (a bound no run can beat)."""
    if any(lo <= v <= hi for v in vals):
        return False
    if min(vals) <= hi and max(vals) >= lo:
        return True
    jump = any(_crosses(pts[x], pts[y]) for x, y in _EDGES)
    return jump and max(vals) >= lo and hi >= floor


_EDGES = ((0, 1), (2, 3), (0, 2), (1, 3))      # corner pairs: two along w0, two along wc


def _split(cell, pts, V, width: float):
    """The sub-cells of ``cell``: halved along each direction in which its corner times
    differ by more than ``width`` or its overshoot crosses the band's edge (both when
    neither does), never below one lattice step."""
    i, j, si, sj = cell

    def active(x, y):
        return abs(V[x] - V[y]) > width or _crosses(pts[x], pts[y])

    along_w0 = active(0, 1) or active(2, 3)
    along_wc = active(0, 2) or active(1, 3)
    if not (along_w0 or along_wc):
        along_w0 = along_wc = True
    hi_ = si // 2 if along_w0 and si > 1 else si
    hj = sj // 2 if along_wc and sj > 1 else sj
    return [(i + x, j + y, hi_, hj) for x in range(0, si, hi_) for y in range(0, sj, hj)]


def _refine(lat: _Lattice, levels: int, band: tuple[float, float], target: float,
            chase: int, max_runs: int, horizon: float, floor: float) -> tuple[int, bool]:
    """Refine the cells of ``lat`` that may hold a time in ``band`` none of their corners
    has (:func:`_needs`), and the cells around the ``chase`` points closest to ``target``,
    halving them along the directions in which their times change (:func:`_split`);
    returns (levels run, whether ``max_runs`` stopped it)."""
    lo, hi = band
    s = lat.scale
    cells = [(i * s, j * s, s, s) for i in range(lat.n[0] - 1) for j in range(lat.n[1] - 1)]
    for level in range(levels):
        def pts(cell):
            return [lat.points[k] for k in _corners(cell)]

        def vals(cell):
            return [_value(p, horizon) for p in pts(cell)]

        chosen = {c for c in cells if _needs(pts(c), vals(c), lo, hi, floor)}
        closest = sorted((p for p in lat.points.values() if p.settled),
                         key=lambda p: abs(_value(p, horizon) - target))[:chase]
        near = {(round((math.log10(p.w0) - lat.lo[0]) / lat.h[0]),
                 round((math.log10(p.wc) - lat.lo[1]) / lat.h[1])) for p in closest}
        chased = {c for c in cells if any(k in near for k in _corners(c))}
        chosen |= chased
        new_cells = []
        # the cells whose corners come closest to the target first (the budget may stop it)
        for cell in sorted(chosen, key=lambda c: min(abs(v - target) for v in vals(c))):
            if cell[2] == 1 and cell[3] == 1:
                continue
            width = 0.0 if cell in chased else hi - lo
            subs = _split(cell, pts(cell), vals(cell), width)
            new = {k for sub in subs for k in _corners(sub)} - set(lat.points)
            if len(lat.points) + len(new) > max_runs:
                return level + 1, True
            for k in sorted(new):
                lat.at(*k)
            new_cells += subs
        cells = new_cells
        if not cells:
            return level + 1, False
    return levels, False


def _polish(evaluate, start: Sample, target: float, bounds, cell, max_evals: int
            ) -> list[Sample]:
    """Nelder-Mead on |T - target| in log10 (w0, wc), clipped to the box, from ``start``
    with an initial simplex of one finest cell; every point it simulated."""
    from scipy.optimize import minimize

    seen: dict[tuple[float, float], Sample] = {}
    lo = np.log10([bounds[0][0], bounds[1][0]])
    hi = np.log10([bounds[0][1], bounds[1][1]])

    def f(u):
        u = np.clip(u, lo, hi)
        key = (float(u[0]), float(u[1]))
        if key not in seen:
            seen[key] = evaluate(10 ** key[0], 10 ** key[1])
        s = seen[key]
        return abs(s.time - target) if s.settled else 10.0 * target + 1.0

    u0 = np.log10([start.w0, start.wc])
    simplex = np.array([u0, u0 + [cell[0], 0.0], u0 + [0.0, cell[1]]])
    minimize(f, u0, method="Nelder-Mead",
             options={"initial_simplex": np.clip(simplex, lo, hi), "maxfev": max_evals,
                      "xatol": 1e-4, "fatol": 1e-4 * target})
    return list(seen.values())


def calibrate(controller: str, target: float | None = None, channel: str = "z", *,
              tolerance: float = 0.05, bounds: Mapping | None = None, per_decade: int = 4,
              levels: int = 5, chase: int = 2, polish: bool = True, polish_evals: int = 40,
              crosscheck: int = 2, compiled: bool = True, max_runs: int = 4000
              ) -> Calibration:
    """The bandwidths (w0, wc) of one channel that bring its Case-1 settling time within
    ``tolerance`` of ``target``.

    b0 and the other channels keep the controller's defaults (seed 0, the paper's vehicle,
    the 10-s horizon: a shorter run could miss a late exit from the band, so it is kept).

    Parameters
    ----------
    controller : str
        A registered controller name ("bp-aladrc", "dsadrc", "ladrc", ...).
    target : float, optional
        The settling time sought [s]; default the paper's Case-1 altitude claim for the
        controller (:data:`PAPER_SETTLING`; other channels and controllers need one).
    channel : {"z", "phi", "theta", "psi"}
        The channel tuned (and whose settling time is measured).
    tolerance : float
        Relative half-width of the band of times that count as reached, in (0, 1).
    bounds : dict, optional
        The search box, ``{"w0": (lo, hi), "wc": (lo, hi)}`` in rad/s within the allowed
        ranges (``validation.RANGES``); default :data:`DEFAULT_BOUNDS`.
    per_decade : int
        Coarse grid points per decade of each bandwidth (log-spaced, ends included).
    levels : int
        Refinement levels: each halves the cells it refines, along the directions in which
        their times change, where no corner is in the band and either the corner times
        straddle it or the overshoot crosses the band's edge (a jump, next to which the time
        dips; not when the band is above every corner or below the altitude bound), and
        the cells around the ``chase`` points closest to the target. A run that never
        settles counts as 10 s (the horizon) there; cells on the far side of a jump to an
        unsettled run with all settled corners below the band are not refined.
    chase : int
        Closest points whose cells are refined at every level (so that an unreachable target
        still gets its closest time resolved).
    polish : bool
        Polish the best grid point with Nelder-Mead (``polish_evals`` runs at most).
    crosscheck : int
        Points (the best, then members) re-run with ``compiled=False``; the largest
        difference of settling time is reported.
    compiled : bool
        The compiled whole-run integrator (a one-off compile per controller structure, cached
        on disk; then a few ms per run).
    max_runs : int
        The most simulations the grid may take; a refinement that would pass it stops (a
        note says so).

    Returns
    -------
    Calibration
        The set of grid points reaching the target, its ranges, the best point, the counts.
        An unreachable target gives an empty set with ``reason`` (not an error).

    Raises
    ------
    InputError
        An unknown controller or channel, a target not finite or <= 0, a box outside the
        allowed ranges, or a bad option.

    Examples
    --------
    >>> cal = calibrate("ladrc", 0.05, bounds={"w0": (10.0, 40.0), "wc": (2.0, 4.0)},
    ...                 per_decade=2, levels=1, polish=False, crosscheck=0)
    >>> cal.reached, cal.reason.split(";")[0]
    (False, 'no tuning searched settles within 5% of 0.05 s')
    """
    t_start = time.perf_counter()
    controller, channel = _check_controller(controller), _check_channel(channel)
    target = _check_target(target, controller, channel)
    tolerance = number("tolerance", tolerance, 0.0, 1.0, lo_open=True, hi_open=True)
    box = _check_bounds(bounds)
    per_decade = integer("per_decade", per_decade, 1, 100)
    levels = integer("levels", levels, 0, 12)
    chase = integer("chase", chase, 0, 1000)
    polish_evals = integer("polish_evals", polish_evals, 1, 10_000)
    crosscheck = integer("crosscheck", crosscheck, 0, 1000)
    max_runs = integer("max_runs", max_runs, 1, 10 ** 7)
    for name, v in (("polish", polish), ("compiled", compiled)):
        if not isinstance(v, bool):
            raise InputError(f"{name} = {v!r} is not allowed; allowed: True, False")
    n0, n1 = (max(2, math.ceil(round(per_decade * math.log10(hi / lo), 9)) + 1)
              for lo, hi in box)
    n = (n0, n1)
    if n[0] * n[1] > max_runs:
        raise InputError(f"max_runs = {max_runs} is below the coarse grid's {n[0] * n[1]} "
                         "runs; allowed: at least that, or fewer points (per_decade, bounds)")
    loop = prepare(CASE, controller).closed_loop
    default_t = _default_tuning(controller, channel)
    b0 = float(default_t.b0)
    # the altitude's time-optimal settling bound (analysis/min_time.py, cached on disk)
    physics = minimum_time(get_case(CASE), ["z"], vehicle=loop.vehicle) if channel == "z" else None
    bound = physics.settling_time_bound if physics is not None and physics.ok else None
    runs = {"n": 0}

    def evaluate(w0: float, wc: float, compiled: bool = compiled) -> Sample:
        runs["n"] += 1
        return _run(controller, channel, w0, wc, b0, compiled)

    lo_b, hi_b = target * (1 - tolerance), target * (1 + tolerance)
    lat = _Lattice(evaluate, box, n, levels)
    for i in range(n[0]):
        for j in range(n[1]):
            lat.at(i * lat.scale, j * lat.scale)
    done, hit = _refine(lat, levels, (lo_b, hi_b), target, chase, max_runs, HORIZON,
                        0.0 if bound is None else bound)
    samples = list(lat.points.values())
    n_grid = len(samples)
    default = evaluate(float(default_t.w0), float(default_t.wc))
    settled = [s for s in samples if s.settled]
    best = min(settled, key=lambda s: abs(s.time - target)) if settled else None
    polished = False
    cell = (lat.h[0], lat.h[1])
    n_polish = 0
    if polish and best is not None and abs(best.time - target) > 1e-6 * target:
        tried = _polish(evaluate, best, target, box, cell, polish_evals)
        n_polish = len(tried)
        cand = min((s for s in tried if s.settled), default=None,
                   key=lambda s: abs(s.time - target))
        if cand is not None and abs(cand.time - target) < abs(best.time - target):
            best, polished = cand, True
        samples += [s for s in tried if s not in lat.points.values()]
    # the grid's points, and the polished best (its other points cluster around it)
    found = list(lat.points.values()) + ([best] if polished and best else [])
    members = tuple(sorted({s for s in found if s.settled and lo_b <= s.time <= hi_b},
                           key=lambda s: (s.w0, s.wc)))
    failed = tuple(s for s in samples if not s.ok)
    n_unsettled = sum(1 for s in samples if s.ok and s.settling_time is None)
    dev = None
    if crosscheck and best is not None:
        pts = [best] + [m for m in members if m != best][: crosscheck - 1]
        devs = []
        for p in pts:
            q = evaluate(p.w0, p.wc, compiled=not compiled)
            if q.settled != p.settled:
                devs.append(math.inf)
            elif p.settled:
                devs.append(abs(q.time - p.time))
        dev = max(devs) if devs else None
    notes = []
    if hit:
        notes.append(f"the refinement stopped at level {done} of {levels}: max_runs = "
                     f"{max_runs} reached")
    edge = _edges(members, box)
    if edge:
        notes.append("the set reaches the search box's edge at " + ", ".join(edge)
                     + ": it may extend beyond the box")
    reason = None
    if not members:
        closest = ("no run settled" if best is None else
                   f"the closest was {best.settling_time:.4g} s at w0 = {best.w0:.4g}, "
                   f"wc = {best.wc:.4g} rad/s")
        reason = (f"no tuning searched settles within {tolerance:.0%} of {target:g} s; "
                  f"{closest} (grid {n[0]}x{n[1]}, {done} refinement levels, finest cell "
                  f"{cell[0]:.3g} x {cell[1]:.3g} decades"
                  + (", Nelder-Mead polish" if polish else "") + ")")
        if lo_b >= HORIZON:
            reason += f"; a {HORIZON:g}-s run cannot show a settling time beyond it"
        if bound is not None and hi_b < bound:
            reason += (f"; nor can any controller: the lift limit bounds the altitude "
                       f"settling time below by {bound:.4g} s (analysis/min_time.py)")
    return Calibration(controller=controller, channel=channel, target=target,
                       tolerance=tolerance, b0=b0, default=default, bounds=box, grid=n,
                       levels=done, cell=cell, members=members, best=best,
                       n_runs=runs["n"], n_grid=n_grid, n_polish=n_polish,
                       n_unsettled=n_unsettled, failed=failed,
                       polished=polished, crosscheck_deviation=dev,
                       wall_time_s=time.perf_counter() - t_start, lower_bound=bound,
                       reason=reason,
                       notes=tuple(notes))


def _edges(members, box) -> list[str]:
    out = []
    for k, (lo, hi) in zip(("w0", "wc"), box, strict=True):
        vals = [getattr(m, k) for m in members]
        for end, v, cmp in (("low", lo, min), ("high", hi, max)):
            if vals and abs(math.log10(cmp(vals) / v)) < 1e-9:
                allowed = RANGES[k].lo if end == "low" else RANGES[k].hi
                lim = " (the allowed limit)" if allowed == v else ""
                out.append(f"{k} = {v:g} rad/s{lim}")
    return out


# -- the claims under calibrated tunings -------------------------------------------------

@dataclass(frozen=True)
class ClaimsUnder:
    """The paper's Case-1 claims graded on runs with calibrated altitude tunings.

    ``tried`` holds, per controller, the tunings run (the first is the primary: the member
    closest to the default tuning, or the best point when the set is empty); ``calibrated``
    the claims on the primary combination, ``default`` those on the default tunings;
    ``changed`` the claims whose verdict differs between the two; ``tally`` how often each
    verdict came over every combination of the tunings tried; ``fail_for_all`` the claims
    graded "does not hold" in every combination, ``hold_for_all`` those graded "holds" in
    every one.
    ``conclusions`` says what these allow and do not allow to conclude.
    """

    tried: dict = field(repr=False)              # name -> tuple of Sample (primary first)
    reached: dict = field(repr=False)            # name -> the set was non-empty
    default: tuple[Claim, ...] = field(repr=False)
    calibrated: tuple[Claim, ...] = field(repr=False)
    changed: tuple[tuple[str, str, str], ...]    # (claim, default verdict, calibrated verdict)
    tally: dict = field(repr=False)              # claim -> {verdict: count}
    n_combinations: int
    fail_for_all: tuple[str, ...]
    hold_for_all: tuple[str, ...]
    conclusions: tuple[str, ...] = field(repr=False)
    n_runs: int = 0

    def as_dict(self) -> dict[str, Any]:
        """Plain types only (``json.dumps`` takes it)."""
        return {"case": CASE,
                "tried": {n: [s.as_dict() for s in v] for n, v in self.tried.items()},
                "reached": dict(self.reached),
                "default": [c.as_dict() for c in self.default],
                "calibrated": [c.as_dict() for c in self.calibrated],
                "changed": [{"claim": c, "default": a, "calibrated": b}
                            for c, a, b in self.changed],
                "tally": {c: dict(v) for c, v in self.tally.items()},
                "n_combinations": self.n_combinations,
                "fail_for_all": list(self.fail_for_all),
                "hold_for_all": list(self.hold_for_all),
                "conclusions": list(self.conclusions), "n_runs": self.n_runs}

    def __repr__(self) -> str:
        used = ", ".join(f"{LABELS.get(n, n)} w0={v[0].w0:.3g} wc={v[0].wc:.3g}"
                         for n, v in self.tried.items())
        return (f"ClaimsUnder(Case 1, {used}; {len(self.changed)} verdicts changed, "
                f"{len(self.fail_for_all)} fail in all {self.n_combinations} combinations)")


def _representatives(cal: Calibration, k: int) -> tuple[tuple[Sample, ...], bool]:
    """Up to ``k`` members spread over the set: the one nearest the default tuning, then the
    extremes of w0 and wc and the fastest/slowest time; the best point alone for an empty
    set (False: not a member)."""
    if not cal.members:
        if cal.best is None:
            raise InputError(f"calibrations[{cal.controller!r}] has no settled run to use")
        return (cal.best,), False
    nd = cal.nearest_default()
    assert nd is not None
    pool = [nd,
            min(cal.members, key=lambda m: (m.w0, m.wc)),
            max(cal.members, key=lambda m: (m.w0, m.wc)),
            min(cal.members, key=lambda m: (m.wc, m.w0)),
            max(cal.members, key=lambda m: (m.wc, m.w0)),
            min(cal.members, key=lambda m: m.time),
            max(cal.members, key=lambda m: m.time)]
    out: list[Sample] = []
    for m in pool:
        if m not in out:
            out.append(m)
    return tuple(out[:k]), True


def _runs_of(name: str, channel: str, b0: float, samples, compiled: bool):
    return [prepare(CASE, name, compiled=compiled, **{channel: ChannelTuning(s.w0, s.wc, b0)})
            .run(metrics_only=True) for s in samples]


def claims_under(calibrations: Mapping[str, Calibration] | Iterable[Calibration], *,
                 per_controller: int = 5, compiled: bool = True) -> ClaimsUnder:
    """Rerun Case 1 with each controller's altitude tuned to members of its calibrated set
    and grade the paper's Case-1 claims on every combination, against the default tunings.

    Parameters
    ----------
    calibrations : dict or iterable of Calibration
        Altitude (channel "z") calibrations of bp-aladrc, dsadrc and ladrc (the paper's
        Case-1 set), keyed by name or as a list.
    per_controller : int
        Tunings tried per controller: the member nearest the default tuning (the primary),
        then members at the extremes of the set (lowest/highest w0, wc, settling time). A
        controller with an empty set is run at its best point (and ``reached`` says so).
    compiled : bool
        The compiled whole-run integrator.

    Returns
    -------
    ClaimsUnder

    Examples
    --------
    >>> from quadadrc.analysis.studies.calibration import calibrate, claims_under
    >>> box = {"w0": (10.0, 30.0), "wc": (3.0, 4.0)}
    >>> cals = [calibrate(n, 1.9, bounds=box, per_decade=2, levels=0, polish=False,
    ...                   crosscheck=0) for n in ("bp-aladrc", "dsadrc", "ladrc")]
    >>> cu = claims_under(cals, per_controller=1)
    >>> cu.n_combinations, len(cu.calibrated) == len(cu.default)
    (1, True)
    """
    per_controller = integer("per_controller", per_controller, 1, 100)
    if not isinstance(compiled, bool):
        raise InputError(f"compiled = {compiled!r} is not allowed; allowed: True, False")
    if isinstance(calibrations, Mapping):
        cals = dict(calibrations)
    else:
        cals = {}
        for c in calibrations:
            if not isinstance(c, Calibration):
                raise InputError(f"calibrations: {c!r} is not a Calibration")
            if c.controller in cals:
                raise InputError(f"calibrations: {c.controller!r} is given twice")
            cals[c.controller] = c
    missing = [n for n in CASE1_CONTROLLERS if n not in cals]
    extra = [n for n in cals if n not in CASE1_CONTROLLERS]
    if missing or extra:
        raise InputError("calibrations must be exactly the Case-1 controllers ("
                         + ", ".join(CASE1_CONTROLLERS) + "); "
                         + (f"missing {', '.join(missing)}" if missing else
                            f"not in Case 1: {', '.join(extra)}"))
    for n, c in cals.items():
        if not isinstance(c, Calibration) or c.controller != n or c.channel != "z":
            raise InputError(f"calibrations[{n!r}] must be the altitude (channel 'z') "
                             f"Calibration of {n}")
    tried, reached, runs = {}, {}, {}
    for n in CASE1_CONTROLLERS:
        tried[n], reached[n] = _representatives(cals[n], per_controller)
        runs[n] = _runs_of(n, "z", cals[n].b0, tried[n], compiled)
    default_res = {n: prepare(CASE, n, compiled=compiled).run(metrics_only=True)
                   for n in CASE1_CONTROLLERS}
    default = tuple(claims_for_case(CASE, default_res))
    names = list(CASE1_CONTROLLERS)
    tally: dict[str, dict[str, int]] = {c.paper: {} for c in default}
    calibrated: tuple[Claim, ...] = ()
    n_comb = 0
    for combo in itertools.product(*(range(len(runs[n])) for n in names)):
        res = {n: runs[n][k] for n, k in zip(names, combo, strict=True)}
        cl = claims_for_case(CASE, res)
        if n_comb == 0:
            calibrated = tuple(cl)
        for claim in cl:
            tally[claim.paper][claim.verdict] = tally[claim.paper].get(claim.verdict, 0) + 1
        n_comb += 1
    changed = tuple((d.paper, d.verdict, c.verdict)
                    for d, c in zip(default, calibrated, strict=True) if d.verdict != c.verdict)
    fail_all = tuple(p for p, v in tally.items() if v.get("does not hold", 0) == n_comb)
    hold_all = tuple(p for p, v in tally.items() if v.get("holds", 0) == n_comb)
    return ClaimsUnder(tried=tried, reached=reached, default=default, calibrated=calibrated,
                       changed=changed, tally=tally, n_combinations=n_comb,
                       fail_for_all=fail_all, hold_for_all=hold_all,
                       conclusions=_conclusions(cals, tried, reached, n_comb),
                       n_runs=sum(len(v) for v in runs.values()) + len(default_res))


def _conclusions(cals, tried, reached, n_comb) -> tuple[str, ...]:
    bands = {n: cals[n].band for n in CASE1_CONTROLLERS}
    out = [f"Only the altitude bandwidths (w0_z, wc_z) were calibrated; b0_z, the attitude "
           f"channels, the adaptive rates and seed 0 are the toolkit's defaults. "
           f"{n_comb} combinations of {', '.join(f'{len(tried[n])} {n}' for n in tried)} "
           "tunings were graded: a claim that fails in all of them is shown to fail for "
           "these tunings only, not for every member of the sets (the sets are grid points, "
           "the tunings a handful of them) nor for other attitude tunings.",
           "The absolute settling times stay 'not comparable' in claims_for_case; each "
           "controller was fitted to the paper's time, so matching it is by construction, "
           "not evidence for the paper's method."]
    unreached = [n for n in CASE1_CONTROLLERS if not reached[n]]
    if unreached:
        out.append("No tuning searched reached the target of " + ", ".join(
            f"{n} ({cals[n].target:g} s; closest "
            f"{cals[n].best.settling_time:.3g} s)" for n in unreached)
            + ": those controllers were run at their closest point, so the ordering claim is "
              "graded on times that are not the paper's.")
    else:
        order = sorted(CASE1_CONTROLLERS, key=lambda n: bands[n][0])
        disjoint = all(bands[a][1] < bands[b][0] for a, b in zip(order[:-1], order[1:],
                                                                  strict=True))
        if disjoint and order == list(CASE1_CONTROLLERS):
            out.append("Every controller reached its target and the bands are disjoint, so "
                       "the settling-order claim holds for every member combination by "
                       "construction (it follows from the targets, not from the method).")
    out.append("The rise-time claim (altitude) is graded on the members tried only; the roll "
               "and pitch overshoot and the yaw rise-time claims are about channels left at "
               "their default tunings, changed here only through the coupling to altitude "
               "(shared lift budget): a verdict on them says nothing about attitude tunings.")
    return tuple(out)
