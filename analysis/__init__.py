"""Generic analyses of a closed loop: exact Jacobians, linearisation and margins, the
sampled-data limit, stability maps over held attitudes, the Lyapunov check, tuning from
specifications and robust tuning, limit cycles, time-optimal bounds, the LADRC closed form.
The paper's reproduction and the studies around it (its cases, claims, comparison, rate
search, rigid body, disturbances, campaigns) are :mod:`quadadrc.analysis.studies`, above
these.

The names below are loaded on first use: importing the package must not import
python-control and SciPy's signal package, which take two seconds. The step metrics are
the simulator's (``quadadrc.sim.metrics``) and are named here too.
"""

from __future__ import annotations

import importlib

__all__ = ["state_jacobian", "StepMetrics", "step_metrics", "trajectory_metrics", "linearize",
           "linear_model", "analyse", "StabilityMap", "stability_map", "boundary_along"]

_WHERE = {"state_jacobian": ".jacobian", "StepMetrics": "..sim.metrics",
          "step_metrics": "..sim.metrics", "trajectory_metrics": "..sim.metrics",
          "linearize": ".linear", "linear_model": ".linear",
          "analyse": ".linear", "StabilityMap": ".stability_map",
          "stability_map": ".stability_map", "boundary_along": ".stability_map"}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
