"""Moved to :mod:`quadadrc.sim.metrics` (every simulation computes its step metrics, so they
sit with the simulator, below the analyses). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from ..sim.metrics import *  # noqa: F403
from ..sim.metrics import __all__  # noqa: F401

warnings.warn("quadadrc.analysis.metrics moved to quadadrc.sim.metrics; import it from there "
              "(this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
