"""Simulation: references, case studies, closed-loop assembly, CVODES integration, results."""

from .api import prepare, simulate
from .cases import CASES, CaseStudy, get_case
from .closed_loop import ClosedLoop, build_closed_loop
from .references import ReferenceSet, SmoothStep, Step
from .result import SimResult
from .simulator import SimSettings, run

__all__ = ["prepare", "simulate", "CASES", "CaseStudy", "get_case", "ClosedLoop",
           "build_closed_loop", "ReferenceSet", "SmoothStep", "Step", "SimResult", "SimSettings",
           "run"]
