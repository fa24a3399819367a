# Analyses of the closed loop: step metrics, exact Jacobians, linearisation and margins,
# stability maps over held attitudes, the paper's model against the rigid body, the paper's
# claims, the adaptive-rate grid search.

from .jacobian import state_jacobian
from .linear import analyse, linear_model, linearize
from .metrics import StepMetrics, step_metrics, trajectory_metrics
from .stability_map import StabilityMap, boundary_along, stability_map

__all__ = ["state_jacobian", "StepMetrics", "step_metrics", "trajectory_metrics", "linearize",
           "linear_model", "analyse", "StabilityMap", "stability_map", "boundary_along"]
