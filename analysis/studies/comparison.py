"""A case study's controllers side by side: their runs, their metrics and the paper's claims
graded on them. What ``quadadrc simulate --controller all`` writes (``comparison.json``,
``comparison.md``) and what a Python session gets from :func:`compare`; the report's case
sections grade the same claims with the same function (:func:`claims_for_case`).

The paper's claims are about its own vehicle (its Table 1) and its set of controllers per
case: on a user's vehicle, or without every controller of the case, they are not graded
(``Comparison.graded`` is False, ``claims`` is empty and ``not_graded`` says why).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ...controllers import CONTROLLERS
from ...controllers.base import Controller
from ...model.params import VehicleParams
from ...model.vehicle_file import as_vehicle, vehicle_source
from ...sim.metrics import iae_after
from ...validation import InputError, close_names
from .cases import get_case, simulate
from .claims import Claim, claims_for_case

__all__ = ["Comparison", "compare", "run_info", "MASS_LAW_ABLATION", "MassLawContext",
           "mass_law_context"]


def run_info(result) -> dict[str, Any]:
    """What a stored metric entry says of its run: seed, load, horizon, verification,
    kinematics and allocation (``metrics.json`` and ``comparison.json`` keep it beside the
    metrics)."""
    md = result.metadata
    return {"seed": md["seed"], "load_mass": md["vehicle"]["load_mass"],
            "t_final": md["settings"]["t_final"], "verify": md["settings"]["verify"],
            "kinematics": md["vehicle"]["kinematics"],
            "allocation": md["controller"]["allocation"]}


@dataclass(frozen=True)
class Comparison:
    """The runs of one case with several controllers and the paper's claims on them.

    Metrics are SI (radians and rad·s for the angles): ``as_dict`` keeps them so, the report
    and ``comparison.md`` convert angles to degrees and say so.
    """

    case: int | str
    results: dict = field(repr=False)        # controller name -> SimResult
    claims: tuple[Claim, ...]
    graded: bool                             # the paper's claims were graded on these runs
    kinematics: str = "paper"
    allocation: str = "paper"
    vehicle_file: str | None = None
    not_graded: str | None = None            # why the claims were not graded

    @property
    def metrics(self) -> dict[str, dict]:
        """Each controller's metrics and what its run was (:func:`run_info`)."""
        return {n: r.metrics | {"run": run_info(r)} for n, r in self.results.items()}

    @property
    def ok(self) -> bool:
        """Every run reached its horizon."""
        return all(r.ok for r in self.results.values())

    def as_dict(self) -> dict[str, Any]:
        """The content of ``comparison.json``."""
        return {"case": self.case, "kinematics": self.kinematics,
                "allocation": self.allocation, "vehicle_file": self.vehicle_file,
                "metrics": self.metrics, "claims": [c.as_dict() for c in self.claims]}

    def __repr__(self) -> str:
        tally: dict[str, int] = {}
        for c in self.claims:
            tally[c.verdict] = tally.get(c.verdict, 0) + 1
        graded = (", ".join(f"{n} {v}" for v, n in tally.items()) if self.graded and tally
                  else "no claims (the paper has none for this case)" if self.graded
                  else f"not graded ({self.not_graded})")
        return (f"Comparison(case={self.case!r}, controllers={list(self.results)}, "
                f"kinematics={self.kinematics!r}, allocation={self.allocation!r}, "
                f"claims: {graded})")


def compare(case: int | str = 1, controllers=None, **overrides) -> Comparison:
    """Simulate ``case`` with each of ``controllers`` (default: the case's own set, as in
    the paper) under the same ``overrides`` (those of :func:`quadadrc.simulate`) and grade
    the paper's claims of that case on the runs.

    ``controllers`` is a list of names or controller objects (or one of them alone); the
    results are keyed by each controller's name (an object's ``name``), so two entries of the
    same name are refused. The claims are graded only on the paper's vehicle (a ``vehicle``
    equal to ``VehicleParams()`` is the paper's) and with every controller they compare.

    Examples
    --------
    >>> c = compare(3, t_final=2.0)
    >>> list(c.results), c.graded
    (['bp-aladrc', 'bp-aladrc-nomass'], True)
    >>> compare(3, ["bp-aladrc"], t_final=2.0).not_graded
    "without bp-aladrc-nomass, which the paper's Case 3 claims compare"
    """
    cs = get_case(case)
    if "controller" in overrides:
        raise InputError("controller is not an override of compare: give the controllers to "
                         "compare as controllers (a name, a controller object, or a list of "
                         "them), e.g. compare(1, ['ladrc'])")
    runs = _controllers(list(cs.controllers) if controllers is None else controllers)
    results = {n: simulate(case, c, **overrides) for n, c in runs.items()}
    vehicle = overrides.get("vehicle")
    # As simulate's case title: a user's vehicle is one that differs from the paper's
    # (whatever its kinematics, which the runs record apart).
    own = vehicle is not None and \
        as_vehicle(vehicle).with_overrides(kinematics="paper") != VehicleParams()
    # The hover case is ours: the paper claims nothing there, whichever controllers run.
    missing = [n for n in cs.controllers if n not in results] if cs.number in (1, 2, 3) else []
    why = ("not the paper's vehicle" if own else
           "without " + ", ".join(missing) + f", which the paper's Case {case} claims compare"
           if missing else None)
    first = next(iter(results.values()))
    claims = tuple(claims_for_case(case, results)) if why is None else ()
    source = None if vehicle is None else vehicle_source(vehicle)
    return Comparison(case=case, results=results, claims=claims, graded=why is None,
                      kinematics=first.metadata["vehicle"]["kinematics"],
                      allocation=first.metadata["controller"]["allocation"],
                      vehicle_file=None if source is None else str(source), not_graded=why)


_ALLOWED = "a controller's name, a controller object, or a non-empty list of them"


def _controllers(controllers) -> dict[str, Any]:
    """``controllers`` of :func:`compare` as {name: name or object}, in the order given: a
    single name or object is a list of one; an empty list, a name given twice (two objects
    of the same name too), an unknown name or something else is an :class:`InputError`."""
    if isinstance(controllers, str) or isinstance(controllers, Controller):
        controllers = [controllers]
    elif isinstance(controllers, (list, tuple)):
        controllers = list(controllers)
    else:
        raise InputError(f"controllers = {controllers!r} is not allowed; allowed: {_ALLOWED}")
    if not controllers:
        raise InputError(f"controllers = {controllers!r} is empty; allowed: {_ALLOWED}")
    out: dict[str, Any] = {}
    for i, c in enumerate(controllers):
        if isinstance(c, str):
            if c not in CONTROLLERS:
                near = close_names(c, CONTROLLERS)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise InputError(f"controllers[{i}] = {c!r} is not a known controller{hint} "
                                 "(allowed: " + ", ".join(CONTROLLERS) + ")")
            name = c
        elif isinstance(c, Controller) and isinstance(getattr(c, "name", None), str):
            name = c.name
        else:
            raise InputError(f"controllers[{i}] = {c!r} is not allowed; allowed: a "
                             "controller's name (" + ", ".join(CONTROLLERS) + ") or a "
                             "controller object")
        if name in out:
            raise InputError(f"controllers: {name!r} is given twice; each controller is run "
                             "once and its results are keyed by its name")
        out[name] = c
    return out


# The run beside Case 3's comparison that the mass-law claim needs: freezing the mass
# (bp-aladrc-nomass) with Eq. 37's altitude law also removes the altitude channel's only
# integral action, so the ablation is also run with the LESO altitude law.
MASS_LAW_ABLATION = ("BP-ALADRC without mass law, LESO altitude law",
                     {"controller": "bp-aladrc-nomass", "altitude_law": "leso"})


@dataclass(frozen=True)
class MassLawContext:
    """Case 3's altitude IAE from the release's start (2 s) [m·s] of each run of its
    comparison (``iae``, by controller name), of LADRC (the plain LESO) and of
    :data:`MASS_LAW_ABLATION` (``context``, by label), and whether LADRC rejects the load
    change at least as well as bp-aladrc's mass law."""

    iae: dict
    context: dict
    plain_leso_at_least_as_good: bool


def mass_law_context(runs: dict, ladrc=None) -> MassLawContext:
    """:class:`MassLawContext` of Case 3's runs by controller name (``runs``, with
    bp-aladrc); ``ladrc``: its LADRC run when already made."""
    label, kw = MASS_LAW_ABLATION
    kw = dict(kw)
    context = {"LADRC": ladrc if ladrc is not None else simulate(3, "ladrc"),
               label: simulate(3, kw.pop("controller"), **kw)}
    iae = {n: iae_after(r, 2.0) for n, r in runs.items()}
    ctx_iae = {k: iae_after(v, 2.0) for k, v in context.items()}
    return MassLawContext(iae=iae, context=ctx_iae,
                          plain_leso_at_least_as_good=ctx_iae["LADRC"] <= iae["bp-aladrc"])
