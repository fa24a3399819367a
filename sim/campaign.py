"""Moved to :mod:`quadadrc.analysis.studies.campaign` (a campaign names the paper's cases by
number, which are resolved at that layer). This module re-exports it and warns; it is
removed in 0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from ..analysis.studies.campaign import *  # noqa: F403
from ..analysis.studies.campaign import (  # noqa: F401  (public, not in its __all__)
    DISTRIBUTIONS,
    MAX_CAMPAIGN_BYTES,
    MAX_IMPORT_BYTES,
    MAX_ROW_BYTES,
    __all__,
)

warnings.warn("quadadrc.sim.campaign moved to quadadrc.analysis.studies.campaign; import it "
              "from there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
