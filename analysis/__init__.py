# Analyses of the closed loop: step metrics, exact Jacobians, linearisation and margins, the
# paper's claims, the adaptive-rate grid search.

from .jacobian import state_jacobian
from .linear import analyse, linear_model, linearize
from .metrics import StepMetrics, step_metrics, trajectory_metrics

__all__ = ["state_jacobian", "StepMetrics", "step_metrics", "trajectory_metrics", "linearize",
           "linear_model", "analyse"]
