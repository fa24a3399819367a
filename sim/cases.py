"""Moved to :mod:`quadadrc.analysis.studies.cases` (the paper's case studies live with its
reproduction; the simulation layer takes case objects, :mod:`quadadrc.sim.case_study`). This
module re-exports it and warns; it is removed in 0.3.0 (CHANGELOG.md has the table of moved
modules)."""

import warnings

from ..analysis.studies.cases import *  # noqa: F403
from ..analysis.studies.cases import __all__  # noqa: F401

warnings.warn("quadadrc.sim.cases moved to quadadrc.analysis.studies.cases; import it from "
              "there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
