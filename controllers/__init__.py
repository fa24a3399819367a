# Controllers: the common interface, the LESO, and the registry of controllers by CLI name.

from __future__ import annotations

from .base import CHANNELS, ChannelTuning, Controller, ControlLaw, ControllerInputs
from .aladrc import BPALADRC, BPALADRCParams, VARIANTS
from .dsadrc import DSADRC, DSADRCParams
from .ladrc import LADRC, LADRCParams, default_tuning, scaled_tuning

__all__ = ["CHANNELS", "ChannelTuning", "Controller", "ControlLaw", "ControllerInputs",
           "LADRC", "LADRCParams", "default_tuning", "scaled_tuning", "BPALADRC", "BPALADRCParams",
           "DSADRC", "DSADRCParams", "CONTROLLERS", "make_controller", "default_params"]

# CLI name -> (class, parameter class, configuration defaults of that name)
CONTROLLERS = {"ladrc": (LADRC, LADRCParams, {})}
CONTROLLERS |= {name: (BPALADRC, BPALADRCParams, cfg) for name, (_, cfg) in VARIANTS.items()}
CONTROLLERS |= {"dsadrc": (DSADRC, DSADRCParams, {})}


def _lookup(name: str):
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller = {name!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS)) from None


def default_params(name: str, **overrides):
    """The parameter object of controller ``name`` with its configuration and ``overrides``."""
    _, pcls, cfg = _lookup(name)
    return pcls(**(cfg | overrides))


def make_controller(name: str, vehicle, params=None, seed: int | None = None) -> Controller:
    """Controller by CLI name; an unknown name raises ``ValueError`` listing the valid ones."""
    cls, _, _ = _lookup(name)
    params = default_params(name) if params is None else params
    if cls is not BPALADRC:
        return cls(vehicle, params, seed)
    return cls(vehicle, params, seed, name=name)
