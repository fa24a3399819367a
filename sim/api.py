# The one-call Python API: quadadrc.simulate(case=1, controller="ladrc", **overrides).

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ..controllers import CONTROLLERS, make_controller
from ..model.params import VehicleParams
from .cases import get_case
from .closed_loop import build_closed_loop
from .result import SimResult
from .simulator import SimSettings, run

__all__ = ["simulate", "prepare"]


def _split_overrides(controller: str, overrides: dict[str, Any]):
    groups = {
        "settings": {f.name for f in fields(SimSettings)},
        "vehicle": {f.name for f in fields(VehicleParams)},
        "controller": {f.name for f in fields(CONTROLLERS[controller][1])},
    }
    out: dict[str, dict[str, Any]] = {k: {} for k in groups}
    for key, val in overrides.items():
        for g, names in groups.items():
            if key in names:
                out[g][key] = val
                break
        else:
            allowed = sorted(set().union(*groups.values()) | {"vehicle", "reference", "seed"})
            raise ValueError(f"unknown override {key!r}; allowed: " + ", ".join(allowed))
    return out


def prepare(case: int = 1, controller: str = "ladrc", **overrides: Any):
    """Build (closed loop, settings, metadata) for a case without integrating it."""
    cs = get_case(case)
    if controller not in CONTROLLERS:
        raise ValueError(f"controller = {controller!r} is not known; allowed: " + ", ".join(CONTROLLERS))
    base = overrides.pop("vehicle", None) or VehicleParams()
    reference = overrides.pop("reference", None) or cs.reference
    seed = overrides.pop("seed", None)
    g = _split_overrides(controller, overrides)
    vehicle = cs.vehicle(base).with_overrides(**g["vehicle"])
    settings = SimSettings(**({"t_final": cs.t_final} | g["settings"]))
    ctrl = make_controller(controller, vehicle, CONTROLLERS[controller][1](**g["controller"]))
    cl = build_closed_loop(vehicle, ctrl, reference)
    meta = {"case": cs.number, "case_title": cs.title, "controller_name": controller, "seed": seed,
            "reference": {"final": reference.final_values(), "initial": reference.initial_values()}}
    return cl, settings, meta


def simulate(case: int = 1, controller: str = "ladrc", **overrides: Any) -> SimResult:
    """Simulate a case study with one controller and return the :class:`SimResult`.

    Overrides are routed by name to the simulator settings (``t_final``, ``rtol``, ``verify``,
    ...), the vehicle (``load_mass``, ``arm_model``, ``lift_max``, ...) or the controller
    parameters (``z``, ``phi``, ``mass``, ``tilt_compensation``, ...); ``vehicle=`` and
    ``reference=`` replace the whole object. An unknown name raises ``ValueError``.

    Examples
    --------
    >>> import quadadrc
    >>> r = quadadrc.simulate(case=1, controller="ladrc", t_final=2.0)
    >>> r.status
    'ok'
    """
    cl, settings, meta = prepare(case, controller, **overrides)
    return run(cl, settings, metadata=meta)
