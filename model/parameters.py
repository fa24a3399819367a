"""Moved to :mod:`quadadrc.model.graph_parameters` (which numbers of a dataclass are the
graph's parameters and which its structure; "parameters" stood too close to params.py, the
vehicle's parameters). This module re-exports it and warns; it is removed in 0.3.0
(CHANGELOG.md has the table of moved modules)."""

import warnings

from .graph_parameters import *  # noqa: F403
from .graph_parameters import __all__  # noqa: F401

warnings.warn("quadadrc.model.parameters moved to quadadrc.model.graph_parameters; import it "
              "from there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
