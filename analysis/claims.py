"""Moved to :mod:`quadadrc.analysis.studies.claims` (the paper's reproduction and the studies
live together in ``quadadrc.analysis.studies``). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from .studies.claims import *  # noqa: F403
from .studies.claims import __all__  # noqa: F401

warnings.warn("quadadrc.analysis.claims moved to quadadrc.analysis.studies.claims; import it "
              "from there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
