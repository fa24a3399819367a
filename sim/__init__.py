"""Simulation: references, case objects, closed-loop assembly, CVODES integration, results.

The functions here take a case as an object (:class:`CaseStudy`); the paper's numbered
cases are ``quadadrc.analysis.studies.cases`` (``quadadrc.simulate(1, ...)``).
"""

import importlib
import warnings

from .api import prepare, simulate
from .case_study import HOVER, STEPS, CaseStudy
from .closed_loop import ClosedLoop, build_closed_loop
from .references import ReferenceSet, SmoothStep, Step
from .result import SimResult
from .simulator import SimSettings, run

__all__ = ["prepare", "simulate", "CaseStudy", "STEPS", "HOVER", "ClosedLoop",
           "build_closed_loop", "ReferenceSet", "SmoothStep", "Step", "SimResult", "SimSettings",
           "run"]

# Moved with the paper's cases (removed in 0.3.0): reading one warns.
_MOVED = ("CASES", "get_case")


def __getattr__(name: str):
    if name in _MOVED:
        warnings.warn(f"quadadrc.sim.{name} moved to quadadrc.analysis.studies.cases; import "
                      "it from there (the old name is removed in 0.3.0)", DeprecationWarning,
                      stacklevel=2)
        home = importlib.import_module("quadadrc.analysis.studies.cases")  # shim: till 0.3.0
        return getattr(home, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
