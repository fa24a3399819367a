"""Moved to :mod:`quadadrc.analysis.studies.rate_search` (the paper's reproduction and the studies
live together in ``quadadrc.analysis.studies``). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from .studies.rate_search import *  # noqa: F403
from .studies.rate_search import __all__  # noqa: F401

warnings.warn("quadadrc.analysis.tuning moved to quadadrc.analysis.studies.rate_search; import it "
              "from there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
