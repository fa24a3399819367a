"""Moved to :mod:`quadadrc.analysis.studies.disturbances` (the paper's reproduction and the studies
live together in ``quadadrc.analysis.studies``). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from .studies.disturbances import *  # noqa: F403
from .studies.disturbances import (
              __all__,  # noqa: F401
              __getattr__,  # noqa: F401  (Scenario: DisturbanceCase)
)

warnings.warn("quadadrc.analysis.disturbance_study moved to "
              "quadadrc.analysis.studies.disturbances; import it from there (this "
              "path is removed in 0.3.0)",
              DeprecationWarning, stacklevel=2)
