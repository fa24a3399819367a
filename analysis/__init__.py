# Analyses of the closed loop: step metrics and exact Jacobians (linearisation, margins and
# Lyapunov checks build on them).

from .jacobian import state_jacobian
from .metrics import StepMetrics, step_metrics, trajectory_metrics

__all__ = ["state_jacobian", "StepMetrics", "step_metrics", "trajectory_metrics"]
