"""Moved to :mod:`quadadrc.sim.codegen` (it generates the sampled-data loop's controller
step, which the simulator builds). This module re-exports it and warns; it is removed in
0.3.0 (CHANGELOG.md has the table of moved modules)."""

import warnings

from ..sim.codegen import *  # noqa: F403
from ..sim.codegen import __all__  # noqa: F401

warnings.warn("quadadrc.controllers.codegen moved to quadadrc.sim.codegen; import it from "
              "there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
