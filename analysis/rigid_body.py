"""Moved to :mod:`quadadrc.analysis.studies.rigid_body` (the paper's reproduction and the studies
live together in ``quadadrc.analysis.studies``). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from .studies.rigid_body import *  # noqa: F403
from .studies.rigid_body import __all__  # noqa: F401

warnings.warn("quadadrc.analysis.rigid_body moved to "
              "quadadrc.analysis.studies.rigid_body; import it from there (this path "
              "is removed in 0.3.0)",
              DeprecationWarning, stacklevel=2)
