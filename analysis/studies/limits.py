"""The paper's absolute timing claims judged against what the physics allows.

The paper times its Case-1 altitude settling (BP-ALADRC within 1 s, DSADRC 1.2 s, LADRC
2.3 s) with gains it does not publish, on a vehicle whose lift limits it does not publish.
No controller can beat the plant's time-optimal manoeuvre (:mod:`quadadrc.analysis.min_time`),
so a claimed time below the bound on this vehicle does not hold, and a claim above it says
what lift the paper's vehicle needed at least.

The altitude bound is the altitude alone, level: tilting only takes vertical thrust away and
the drag acts on the vertical speed alone, so no manoeuvre of the other channels lets the
altitude settle sooner (a rigorous bound for the Case-1 claims). The attitude channels alone
and all four together are solved too (the joint bound is the one a whole manoeuvre meets);
for the attitude channels alone the bound is what that channel allows by itself (the other
channels' motion could couple in through gyroscopic terms, so it is not a bound on their
settling inside the joint manoeuvre).
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from dataclasses import fields as dc_fields

from ...files import read_text
from ...model.dynamics import CHANNELS
from ...model.params import VehicleParams
from ...outdir import write_atomic
from ...sim.result import SimResult
from ...validation import InputError
from .. import min_time as mt
from . import steps
from .cases import get_case, simulate

__all__ = ["PAPER_SETTLING_TIMES", "TimeClaim", "PhysicsLimits", "physics_limits",
           "settling_times", "judge_time_claims", "implied_lift", "warm_cache", "later_cases"]

# The paper's absolute altitude settling times [s] (Section 6, Case Study 1).
PAPER_SETTLING_TIMES = {1: {"bp-aladrc": 1.0, "dsadrc": 1.2, "ladrc": 2.3}}


@dataclass(frozen=True)
class TimeClaim:
    """One absolute-time claim set against the bound (SI units)."""

    case: int
    controller: str
    channel: str
    claimed: float                  # s
    bound: float                    # s, the settling-time bound on this vehicle
    lift_max: float                 # N, this vehicle's per-rotor limit
    lift_needed: float              # N, the smallest per-rotor limit that allows the claim
    thrust_to_weight_needed: float
    kinematics: str
    verdict: str                    # "does not hold" | "not comparable"
    reason: str

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class PhysicsLimits:
    """A case's bounds and how close each controller comes: what :func:`physics_limits`
    returns. ``bounds`` maps a channel (alone) or ``"all"`` (the four together) to its
    :class:`~quadadrc.analysis.min_time.MinimumTime`; ``settling`` maps a controller to its
    settling time [s] per channel and ``"all"`` (the latest channel's); ``ratio`` is settling
    time over bound (1 = time-optimal; None where a run never settles)."""

    case: int | str
    kinematics: str
    allocation: str
    bounds: dict[str, mt.MinimumTime]
    settling: dict[str, dict[str, float | None]]
    claims: tuple[TimeClaim, ...] = ()
    runs: dict[str, SimResult] = field(default_factory=dict, compare=False, repr=False)

    @property
    def ratio(self) -> dict[str, dict[str, float | None]]:
        out: dict[str, dict[str, float | None]] = {}
        for name, per in self.settling.items():
            out[name] = {}
            for key, ts in per.items():
                b = self.bounds.get(key)
                bt = None if b is None or not b.ok else b.settling_time_bound
                out[name][key] = None if ts is None or not bt else ts / bt
        return out

    def __repr__(self) -> str:
        key = "all" if "all" in self.bounds else next(iter(self.bounds))
        b = self.bounds[key].settling_time_bound
        return (f"PhysicsLimits(case {self.case}, {self.kinematics}: {len(self.bounds)} bounds, "
                f"settling bound ({key}) {b if b is None else round(b, 3)} s, "
                f"{len(self.claims)} claims judged)")

    def as_dict(self) -> dict:
        return {"case": self.case, "kinematics": self.kinematics,
                "allocation": self.allocation,
                "bounds": {k: {"minimum_time_s": b.minimum_time,
                               "settling_time_bound_s": b.settling_time_bound,
                               "ok": b.ok, "lift_max_N": b.lift_max}
                           for k, b in self.bounds.items()},
                "settling_s": self.settling, "ratio": self.ratio,
                "claims": [c.as_dict() for c in self.claims]}


def settling_times(r: SimResult) -> dict[str, float | None]:
    """A run's 2 % settling time [s] per channel and ``"all"`` (the latest), None where it
    never settles or the run did not end "ok"."""
    out: dict[str, float | None] = {}
    for ch in CHANNELS:
        ts = r.metrics[ch]["settling_time"] if r.ok else None
        out[ch] = None if ts is None or not math.isfinite(ts) else float(ts)
    vals = [out[ch] for ch in CHANNELS]
    out["all"] = None if any(v is None for v in vals) else max(v for v in vals if v is not None)
    return out


def implied_lift(time: float, case: int | str = 1, channels=("z",), *,
                 vehicle: VehicleParams | None = None,
                 use_cache: bool = True) -> tuple[float, float]:
    """The smallest per-rotor lift [N] (and thrust-to-weight ratio) at which ``channels`` can
    settle by ``time`` [s] on ``vehicle`` (default the paper's; its own lift limit is what is
    searched) (:func:`~quadadrc.analysis.min_time.lift_for_time`), cached on disk beside the
    solves."""
    v = vehicle if vehicle is not None else VehicleParams()
    fields_ = {f.name: repr(getattr(v, f.name)) for f in dc_fields(v) if f.name != "lift_max"}
    key = hashlib.sha256(json.dumps([mt._CACHE_VERSION, time, case, list(channels), fields_],
                                    sort_keys=True).encode()).hexdigest()[:24]
    d = mt._cache_dir()
    path = None if d is None or not use_cache else d / f"lift-{key}.json"
    with mt.solve_lock(None if path is None else f"lift-{key}"):
        return _implied_lift(time, case, channels, v, path)


def _implied_lift(time, case, channels, v, path) -> tuple[float, float]:
    if path is not None and path.is_file():
        try:
            # the safe reader refuses Infinity, which an unreachable time stores
            got = json.loads(read_text(path, "a cached inverse answer", 10_000))
            L, tw = float(got["lift_N"]), float(got["thrust_to_weight"])
            if (math.isinf(L) and math.isinf(tw)) or (L > 0 and tw > 0):
                return L, tw
        except (InputError, ValueError, KeyError, TypeError, OSError):
            pass                                    # unreadable: computed again
    L, tw = mt.lift_for_time(time, get_case(case), list(channels), which="settling", vehicle=v,
                             rel_tol=5e-3)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps({"lift_N": L, "thrust_to_weight": tw}))
    return L, tw


def judge_time_claims(case: int, z_bound: mt.MinimumTime, *, use_cache: bool = True,
                      workers: int = 1) -> tuple[TimeClaim, ...]:
    """Each absolute altitude settling time the paper claims for ``case``, against the
    altitude's settling-time bound ``z_bound`` (on the vehicle it was solved for); the
    inverse questions in ``workers`` processes."""
    claims = PAPER_SETTLING_TIMES.get(case, {})
    bound = z_bound.settling_time_bound
    if not claims or bound is None or not z_bound.ok:
        return ()
    out = []
    if z_bound.channels != ("z",):
        raise InputError(f"z_bound is the bound of {'+'.join(z_bound.channels)}: the paper's "
                         "times are the altitude's; give minimum_time(case, ['z'])")
    lifts = _in_parallel(_lift_job, [(t, case, z_bound.vehicle, use_cache)
                                     for t in claims.values()], workers)
    assert z_bound.settling is not None
    converged = z_bound.settling.converged
    for (name, claimed), (L, tw) in zip(claims.items(), lifts, strict=True):
        floor = mt.smallest_lift_max(z_bound.vehicle)
        if isinstance(L, str):                    # the inverse question failed: its reason
            need, L, tw = L, math.nan, math.nan
        elif math.isinf(L):
            need = "no lift limit is enough (the braking is gravity's)"
        elif L <= floor * (1 + 1e-5):
            need = (f"any lift limit the vehicle allows reaches it (the smallest, {floor:.2f} N "
                    "per rotor, the hover lift at its largest load)")
        else:
            need = f"it needs at least {L:.1f} N per rotor (thrust-to-weight {tw:.2f})"
        if math.isnan(L):
            verdict = "not comparable"
            reason = f"the inverse question did not solve ({need})"
        elif not converged:
            verdict = "not comparable"
            reason = (f"the bound {bound:.3f} s did not converge on the meshes tried; {need}")
        elif claimed < bound * (1 - mt.MESH_TOLERANCE):   # below it beyond the mesh's error
            verdict = "does not hold"
            reason = (f"{claimed:g} s is below the time-optimal bound {bound:.3f} s of this "
                      f"vehicle ({z_bound.lift_max:g} N per rotor): {need}")
        else:
            verdict = "not comparable"
            reason = (f"an absolute time of the paper's unpublished gains, above the bound "
                      f"{bound:.3f} s on this vehicle ({z_bound.lift_max:g} N per rotor); "
                      f"on the paper's vehicle {need}")
        out.append(TimeClaim(case=case, controller=name, channel="z", claimed=claimed,
                             bound=bound, lift_max=z_bound.lift_max, lift_needed=L,
                             thrust_to_weight_needed=tw, kinematics=z_bound.kinematics,
                             verdict=verdict, reason=reason))
    return tuple(out)


def _bound_job(args) -> mt.MinimumTime:
    case, channels, kinematics, use_cache = args
    return mt.minimum_time(get_case(case), channels, kinematics=kinematics,
                           use_cache=use_cache)


def _lift_job(args) -> tuple[float | str, float]:
    """implied_lift, or (the reason, nan) when a solve it needs failed."""
    time, case, vehicle, use_cache = args
    try:
        return implied_lift(time, case, ("z",), vehicle=vehicle, use_cache=use_cache)
    except RuntimeError as exc:
        return str(exc), math.nan


def _in_parallel(job, items: list, workers: int, progress=None, desc: str = "") -> list:
    """``[job(i) for i in items]``, in ``workers`` processes when more than one (spawned:
    each loads CasADi afresh; the results are plain data and arrays, no CasADi object);
    the results passed through ``progress`` (:func:`quadadrc.analysis.studies.steps`) as
    they come, in order."""
    if workers <= 1 or len(items) <= 1:
        return [job(i) for i in steps(progress, items, desc)]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=ctx) as pool:
        return list(steps(progress, pool.map(job, items), desc, total=len(items)))


def _job(item) -> None:
    kind, *args = item
    if kind == "bound":
        _bound_job((*args, True))
    else:
        _lift_job((*args, True))


def warm_cache(items: list[tuple], workers: int = 2, progress=None) -> None:
    """Solve ``items`` into the disk cache in ``workers`` processes, in the order given
    (longest first balances them): ``("bound", case, channels, kinematics)`` for
    :func:`~quadadrc.analysis.min_time.minimum_time` (channels None: all four) and
    ``("lift", time, case, vehicle)`` for :func:`implied_lift`. A later
    :func:`physics_limits` then reads them. Nothing happens when the cache is off
    (``QUADADRC_NO_SOLVE_CACHE``). ``progress``: the solves passed through it as they
    finish (tqdm's signature, True for tqdm's bar; :func:`quadadrc.analysis.studies.steps`),
    default quiet."""
    if mt._cache_dir() is None:
        return
    _in_parallel(_job, list(items), workers, progress, "time-optimal solves")


def physics_limits(case: int | str = 1, *, kinematics: str = "paper",
                   allocation: str | None = None,
                   alone: tuple[str, ...] = CHANNELS,
                   controllers: tuple[str, ...] | None = None,
                   judge: bool = True, use_cache: bool = True,
                   runs: dict[str, SimResult] | None = None,
                   workers: int = 1, joint: bool = True) -> PhysicsLimits:
    """A case's time-optimal bounds, its controllers' settling times against them and the
    paper's timing claims judged.

    Parameters
    ----------
    case : int or str
        The case study.
    kinematics : {"paper", "rigid-body"}
        The plant's (the bounds and the controllers' runs).
    allocation : str, optional
        The controllers' allocation (default ``"paper"`` with the paper's kinematics,
        ``"decoupled"`` with the rigid body: the combination the rigid body flies with).
    alone : tuple of str
        The channels also solved alone (``()``: the joint bound only; the altitude alone is
        solved whenever the claims are judged).
    controllers : tuple of str, optional
        Default the case's comparison set.
    judge : bool
        Judge the paper's absolute times (the inverse question per claim).
    use_cache : bool
        Read and write the solves on disk.
    runs : dict, optional
        The controllers' runs of this case and physics (name -> SimResult), when the caller
        has them already (the report); simulated otherwise.
    workers : int
        Processes for the independent solves (the bounds, then the claims' inverse
        questions); 1 solves them in this process.
    joint : bool
        Also the four channels together (``"all"``).

    Returns
    -------
    PhysicsLimits

    Examples
    --------
    >>> lim = physics_limits(1, alone=(), judge=False)   # doctest: +SKIP
    """
    cs = get_case(case)
    if kinematics not in ("paper", "rigid-body"):
        raise InputError(f"kinematics = {kinematics!r}; allowed: paper, rigid-body")
    alloc = allocation or ("paper" if kinematics == "paper" else "decoupled")
    names = controllers or cs.controllers
    for ch in alone:
        if ch not in CHANNELS:
            raise InputError(f"alone: {ch!r} is not a channel; allowed: " + ", ".join(CHANNELS))
    keys = (["z"] if judge else []) + list(alone) + (["all"] if joint else [])
    if not keys:
        raise InputError("nothing to solve: give alone channels, judge or joint")
    keys = list(dict.fromkeys(keys))
    solved = _in_parallel(_bound_job, [(cs.number, None if k == "all" else [k], kinematics,
                                        use_cache) for k in keys], workers)
    bounds = dict(zip(keys, solved, strict=True))
    if runs is None:
        runs = {n: simulate(cs.number, n, kinematics=kinematics, allocation=alloc)
                for n in names}
    settling = {n: settling_times(r) for n, r in runs.items()}
    claims = judge_time_claims(cs.number, bounds["z"], use_cache=use_cache, workers=workers) \
        if judge and isinstance(cs.number, int) and "z" in bounds else ()
    return PhysicsLimits(case=cs.number, kinematics=kinematics, allocation=alloc,
                         bounds=bounds, settling=settling, claims=claims, runs=runs)


def later_cases(lim: PhysicsLimits, runs: Mapping[int, Mapping[str, SimResult]]
                ) -> dict[int, PhysicsLimits]:
    """Cases 2 and 3 against the bounds ``lim`` of Case 1 (``runs``: each case's runs by
    controller): Case 2's plant without its noise is Case 1's, so its bounds are; Case 3 is
    held against its own joint bound only, solved with its release (its arrival is at rest
    before the release starts at 2 s, so its minimum time is Case 1's; the settling bound's
    second phase could reach past it)."""
    later = {c: replace(lim, case=c, settling={n: settling_times(r) for n, r in runs[c].items()})
             for c in (2, 3)}
    later[3] = replace(later[3], bounds={"all": mt.minimum_time(get_case(3))})
    return later
