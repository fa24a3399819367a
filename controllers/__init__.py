# Controllers: the common interface, the LESO, and the registry of controllers by CLI name.

from __future__ import annotations

from .base import CHANNELS, ChannelTuning, Controller, ControlLaw, ControllerInputs
from .ladrc import LADRC, LADRCParams, default_tuning

__all__ = ["CHANNELS", "ChannelTuning", "Controller", "ControlLaw", "ControllerInputs",
           "LADRC", "LADRCParams", "default_tuning", "CONTROLLERS", "make_controller"]

CONTROLLERS = {"ladrc": (LADRC, LADRCParams)}


def make_controller(name: str, vehicle, params=None) -> Controller:
    """Controller by CLI name; an unknown name raises ``ValueError`` listing the valid ones."""
    try:
        cls, _ = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller = {name!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS)) from None
    return cls(vehicle, params)
