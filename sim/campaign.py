"""Moved to :mod:`quadadrc.analysis.studies.campaign` (a campaign names the paper's cases by
number, which are resolved at that layer). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from ..analysis.studies.campaign import *  # noqa: F403
from ..analysis.studies.campaign import __all__  # noqa: F401

warnings.warn("quadadrc.sim.campaign moved to quadadrc.analysis.studies.campaign; import it "
              "from there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
