"""The paper's case studies and the entry points that take their numbers.

``CASES`` holds the paper's three case studies (1, 2, 3) and the toolkit's hover stage
(``"hover"``) as :class:`~quadadrc.sim.case_study.CaseStudy` objects; :func:`simulate`,
:func:`prepare` and :func:`closed_loop` are the simulation layer's functions
(``quadadrc.sim.api``) with a case given by its number, the way ``quadadrc.simulate(1,
"ladrc")`` and the command line name them. Below this layer a case is an object: the
simulation and the generic analyses never resolve a number.
"""

from __future__ import annotations

import functools
import inspect
from typing import Any, Callable

from ...model.params import LoadRelease
from ...sim import api
from ...sim.api import PreparedRun
from ...sim.case_study import HOVER, CaseStudy
from ...sim.closed_loop import ClosedLoop
from ...sim.disturbances import WhiteNoise
from ...sim.references import ReferenceSet
from ...sim.result import SimResult
from ...validation import InputError

__all__ = ["CaseStudy", "CASES", "get_case", "is_papers", "resolve_case", "with_case_numbers",
           "run_folder", "simulate", "prepare", "closed_loop"]


CASES: dict[int | str, CaseStudy] = {
    1: CaseStudy(1, "Case Study 1: steps z_d = 6 m, phi_d = 45 deg, theta_d = 35 deg, "
                    "psi_d = 55 deg from rest, 5 kg vehicle + 3 kg load",
                 ReferenceSet.case1(), 10.0, ("bp-aladrc", "ladrc", "dsadrc")),
    2: CaseStudy(2, "Case Study 2: the Case-1 steps with Gaussian white noise (mean 0, "
                    "variance 2.5) on every channel, held over 0.01 s",
                 ReferenceSet.case1(), 10.0, ("bp-aladrc", "bp-ladrc", "ladrc"),
                 noise=WhiteNoise()),
    3: CaseStudy(3, "Case Study 3: the Case-1 steps while the 3 kg load is released down to "
                    "0.5 kg along a smooth ramp from 2 s to 8 s",
                 ReferenceSet.case1(), 12.0, ("bp-aladrc", "bp-aladrc-nomass"),
                 release=LoadRelease(kind="ramp", final_load=0.5, t_start=2.0, t_end=8.0)),
    "hover": HOVER,
}


def is_papers(case: CaseStudy) -> bool:
    """Whether ``case`` is one of :data:`CASES` (itself, or an equal copy: a pickled one)."""
    return any(case is c or case == c for c in CASES.values())


def get_case(number) -> CaseStudy:
    """The case study ``number``: 1, 2, 3 (ints: 1.0 or "1" are not case numbers) or
    "hover"; one of :data:`CASES` given as an object is itself (a study of the paper's
    cases takes either).

    >>> get_case(3).release.final_load
    0.5
    >>> get_case(get_case(2)) is get_case(2)
    True
    """
    if isinstance(number, CaseStudy):
        if is_papers(number):
            return CASES[number.number]
        raise InputError(f"case = {number.label} is not one of the paper's: this study takes "
                         "1, 2, 3 or 'hover'")
    if isinstance(number, bool) or not isinstance(number, (int, str)) or number not in CASES:
        raise InputError(f"case = {number!r} is not known; allowed: "
                         + ", ".join(repr(k) if isinstance(k, str) else str(k) for k in CASES))
    return CASES[number]


def resolve_case(case, what: str = "case"):
    """``case`` as the simulation layer takes it: a number is looked up in :data:`CASES`;
    a ``CaseStudy`` or a ``ClosedLoop`` is passed as it is."""
    if isinstance(case, (CaseStudy, ClosedLoop)):
        return case
    if isinstance(case, (int, str)) and not isinstance(case, bool):
        return get_case(case)
    raise InputError(f"{what} = {case!r} is not known; allowed: "
                     + ", ".join(repr(k) if isinstance(k, str) else str(k) for k in CASES)
                     + ", a CaseStudy or a ClosedLoop")


def with_case_numbers(fn: Callable, default=None) -> Callable:
    """``fn`` (a function of the layers below, whose ``case`` parameter takes a
    ``CaseStudy``) taking the paper's case numbers too; ``default`` is the case when none is
    given (a number), for a ``case`` without a default of its own. How the package's top
    level offers ``quadadrc.minimum_time(1, ...)`` and ``quadadrc.to_nlsys(..., case=2)``.

    >>> from quadadrc.sim.case_study import CaseStudy
    >>> def horizon(case: CaseStudy) -> float:
    ...     return case.t_final
    >>> with_case_numbers(horizon, default=3)(), with_case_numbers(horizon)("hover")
    (12.0, 20.0)
    """
    sig = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        bound = sig.bind_partial(*args, **kwargs)
        case = bound.arguments.get("case", default)
        if case is not None:
            bound.arguments["case"] = resolve_case(case)
        return fn(*bound.args, **bound.kwargs)

    wrapper.__signature__ = sig.replace(parameters=[  # type: ignore[attr-defined]
        p.replace(default=default) if p.name == "case" and default is not None else p
        for p in sig.parameters.values()])
    return wrapper


def run_folder(case: int | str, kinematics: str = "paper", allocation: str = "paper",
               vehicle: str | None = None) -> str:
    """Output folder of a case's runs: ``case1`` for the paper's vehicle, kinematics and
    allocation (the reproduction), ``case1_rigid-body``, ``case1_rigid-body_decoupled``,
    ``case1_vehicle-LABEL`` (a user's vehicle: the CLI's label is the file name and a hash of
    what it holds), ... otherwise, so runs on
    different physics never overwrite each other.

    Examples
    --------
    >>> run_folder(1, "rigid-body", "decoupled")
    'case1_rigid-body_decoupled'
    >>> run_folder(1, vehicle="light_quad-0123abcd")
    'case1_vehicle-light_quad-0123abcd'
    """
    base = case if isinstance(case, str) else f"case{case}"
    if vehicle is not None:
        base += f"_vehicle-{vehicle}"
    return base + "".join(f"_{v}" for v in (kinematics, allocation) if v != "paper")


def prepare(case: int | str | CaseStudy | ClosedLoop = 1, controller=api._DEFAULT_CONTROLLER,
            **overrides: Any) -> PreparedRun:
    """:func:`quadadrc.sim.api.prepare` with the case by its number (1, 2, 3, "hover"), a
    ``CaseStudy`` or a ``ClosedLoop``: the run built, not integrated.

    >>> s = prepare(1, "ladrc", t_final=1.0)
    >>> s.settings.t_final, s.metadata["case"]
    (1.0, 1)
    """
    return api.prepare(resolve_case(case), controller, **overrides)


def simulate(case: int | str | CaseStudy | ClosedLoop = 1, controller=api._DEFAULT_CONTROLLER,
             **overrides: Any) -> SimResult:
    """Simulate a case study with one controller (``quadadrc.simulate``).

    The closed loop's graph is built once per process for each structure (controller kind,
    kinematics, allocation, ...); a call with new numbers (a load mass, a bandwidth) reuses
    it, so a loop of calls costs about the integration.

    Parameters
    ----------
    case : int or str or CaseStudy or ClosedLoop
        1, 2, 3 or "hover" (:data:`CASES`), a case of one's own (a ``CaseStudy``), or a
        ``ClosedLoop`` alone (:func:`closed_loop`), which runs the case it was built for.
    controller : str or Controller or ClosedLoop
        A registered name (``"ladrc"``, ``"bp-aladrc"``, ...) or a controller object
        (``quadadrc.controller(...)`` or a user's own class); or a ``ClosedLoop``, run as it
        was built with the case's horizon, noise and hover start (only the run's overrides
        are taken then).
    **overrides
        Routed by name to the simulator settings, the vehicle, the controller, the case's
        noise, the wind, the rotors, the sensors, the payload and the events: every name of
        :func:`quadadrc.sim.api.simulate` (``quadadrc.sim.api.allowed_overrides(controller)``
        lists them). An unknown name raises ``InputError`` (a ``ValueError``) with the
        closest names.

    Returns
    -------
    SimResult
        The run (:func:`quadadrc.sim.api.simulate`'s): its status, states, signals,
        metadata and per-channel step metrics.

    Examples
    --------
    >>> import quadadrc
    >>> r = quadadrc.simulate(case=1, controller="ladrc", t_final=2.0)
    >>> r.status, round(float(r["z"][-1]), 2)
    ('ok', 5.84)
    >>> loop = quadadrc.closed_loop("ladrc", 1)          # built once, run as it is
    >>> quadadrc.simulate(loop, t_final=2.0).metadata["case"]
    1
    """
    return api.prepare(resolve_case(case), controller, **overrides).run()


def closed_loop(controller="ladrc", case: int | str | CaseStudy = 1,
                **overrides: Any) -> ClosedLoop:
    """:func:`quadadrc.sim.api.closed_loop` with the case by its number
    (``quadadrc.closed_loop``): the loop :func:`simulate` runs for ``controller`` on
    ``case``, built once, to simulate, linearise, check or generate code from as it is.

    >>> loop = closed_loop("ladrc", 1, load_mass=2.0)
    >>> loop.case.number, loop.vehicle.load_mass
    (1, 2.0)
    """
    if isinstance(case, ClosedLoop):
        raise InputError("case must be a case number or a CaseStudy, not a ClosedLoop")
    return api.closed_loop(controller, resolve_case(case), **overrides)
