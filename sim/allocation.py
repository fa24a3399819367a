"""Moved to :mod:`quadadrc.controllers.allocation` (the mixer and the decoupling implement
the controllers' ``ALLOCATIONS`` choices and need nothing of the simulator, so they sit
beside those choices). This module re-exports it and warns; it is removed in 0.3.0
(CHANGELOG.md has the table of moved modules)."""

import warnings

from ..controllers.allocation import *  # noqa: F403
from ..controllers.allocation import __all__  # noqa: F401

warnings.warn("quadadrc.sim.allocation moved to quadadrc.controllers.allocation; import it "
              "from there (this path is removed in 0.3.0)", DeprecationWarning, stacklevel=2)
