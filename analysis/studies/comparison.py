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

from ...model.vehicle_file import vehicle_source
from ...sim.api import simulate
from ...sim.cases import get_case
from .claims import Claim, claims_for_case

__all__ = ["Comparison", "compare", "run_info"]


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
        graded = (", ".join(f"{n} {v}" for v, n in tally.items()) if self.graded
                  else f"not graded ({self.not_graded})")
        return (f"Comparison(case={self.case!r}, controllers={list(self.results)}, "
                f"kinematics={self.kinematics!r}, allocation={self.allocation!r}, "
                f"claims: {graded})")


def compare(case: int | str = 1, controllers=None, **overrides) -> Comparison:
    """Simulate ``case`` with each of ``controllers`` (default: the case's own set, as in
    the paper) under the same ``overrides`` (those of :func:`quadadrc.simulate`) and grade
    the paper's claims of that case on the runs.

    Examples
    --------
    >>> c = compare(3, t_final=2.0)
    >>> list(c.results), c.graded
    (['bp-aladrc', 'bp-aladrc-nomass'], True)
    >>> compare(3, ["bp-aladrc"], t_final=2.0).not_graded
    "without bp-aladrc-nomass, which the paper's Case 3 claims compare"
    """
    names = list(get_case(case).controllers) if controllers is None else list(controllers)
    results = {n: simulate(case, n, **overrides) for n in names}
    vehicle = overrides.get("vehicle")
    missing = [n for n in get_case(case).controllers if n not in results]
    why = ("not the paper's vehicle" if vehicle is not None else
           "without " + ", ".join(missing) + f", which the paper's Case {case} claims compare"
           if missing else None)
    first = next(iter(results.values()))
    claims = tuple(claims_for_case(case, results)) if why is None else ()
    source = None if vehicle is None else vehicle_source(vehicle)
    return Comparison(case=case, results=results, claims=claims, graded=why is None,
                      kinematics=first.metadata["vehicle"]["kinematics"],
                      allocation=first.metadata["controller"]["allocation"],
                      vehicle_file=None if source is None else str(source), not_graded=why)
