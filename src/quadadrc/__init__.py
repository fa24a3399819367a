# quadadrc: CasADi symbolic modelling, simulation and analysis of ADRC-family controllers for a
# quadrotor whose load mass changes in flight (reproduction and audit of BP-ALADRC, Gao et al.,
# Appl. Sci. 2022, 12, 12698).

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__", "simulate", "SimResult", "VehicleParams", "LoadRelease"]


def __getattr__(name):
    # Lazy: `import quadadrc` stays cheap and the CLI can report bad input before CasADi loads.
    if name == "simulate":
        from .sim.api import simulate
        return simulate
    if name == "SimResult":
        from .sim.result import SimResult
        return SimResult
    if name in ("VehicleParams", "LoadRelease"):
        from .model import params
        return getattr(params, name)
    raise AttributeError(f"module 'quadadrc' has no attribute {name!r}")
