# The one-call Python API: quadadrc.simulate(case=1, controller="ladrc", **overrides).

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..controllers import CONTROLLERS, default_params, make_controller
from ..model.params import VehicleParams
from .cases import get_case
from .closed_loop import ClosedLoop, build_closed_loop
from .disturbances import WhiteNoise, noise_sequence
from .result import SimResult
from .simulator import SimSettings, run

__all__ = ["simulate", "prepare", "Scenario", "check_overrides"]

DEFAULT_SEED = 0
_CASE_OVERRIDES = {"noise_variance", "noise_hold"}


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs: the closed loop, settings, metadata and the disturbance."""

    closed_loop: ClosedLoop
    settings: SimSettings
    metadata: dict
    disturbance: np.ndarray | None   # (n_out - 1, 4) zero-order-hold sequence, or None

    def run(self) -> SimResult:
        return run(self.closed_loop, self.settings, p=self.disturbance, metadata=self.metadata)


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
            allowed = sorted(set().union(*groups.values()) | {"vehicle", "reference", "seed"}
                             | _CASE_OVERRIDES)
            raise ValueError(f"unknown override {key!r}; allowed: " + ", ".join(allowed))
    return out


def check_overrides(controller: str, names) -> None:
    """``ValueError`` naming the first of ``names`` that :func:`simulate` would not accept
    (campaigns check their parameter names before running anything)."""
    special = {"vehicle", "reference", "seed"} | _CASE_OVERRIDES
    _split_overrides(controller, {n: None for n in names if n not in special})


def prepare(case: int = 1, controller: str = "ladrc", **overrides: Any) -> Scenario:
    """Build the :class:`Scenario` of a case without integrating it.

    ``seed`` (default 0) seeds every random draw: the noise sequence and the network weights.
    """
    cs = get_case(case)
    if controller not in CONTROLLERS:
        raise ValueError(f"controller = {controller!r} is not known; allowed: " + ", ".join(CONTROLLERS))
    base = overrides.pop("vehicle", None) or VehicleParams()
    reference = overrides.pop("reference", None) or cs.reference
    seed = overrides.pop("seed", None)
    seed = DEFAULT_SEED if seed is None else int(seed)
    noise = cs.noise
    noise_kw = {k: overrides.pop(k) for k in list(overrides) if k in _CASE_OVERRIDES}
    if noise_kw:    # the case's own noise (mean, channels kept), or the default one
        noise = replace(noise or WhiteNoise(),
                        **{k.removeprefix("noise_"): v for k, v in noise_kw.items()})
    g = _split_overrides(controller, overrides)
    load = g["vehicle"].get("load_mass", base.load_mass)
    if cs.release.kind != "none" and load < cs.release.final_load:
        raise ValueError(f"load_mass = {load:g} is below Case {cs.number}'s final load "
                         f"{cs.release.final_load:g} kg; allowed range "
                         f"[{cs.release.final_load:g}, {base.max_load:g}] kg")
    vehicle = cs.vehicle(base).with_overrides(**g["vehicle"])
    set_kw = {"t_final": cs.t_final} | g["settings"]
    if noise is not None:
        if "dt_out" in set_kw and abs(set_kw["dt_out"] - noise.hold) > 1e-12:
            raise ValueError(f"dt_out = {set_kw['dt_out']:g} must equal the noise hold "
                             f"{noise.hold:g} s in Case {cs.number} (the output grid is the hold "
                             "grid); set noise_hold instead")
        set_kw["dt_out"] = noise.hold     # the output grid is the hold grid
    if set_kw.get("ts") is not None:
        ts = set_kw["ts"]
        if noise is not None:
            ratio = noise.hold / ts
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise ValueError(f"ts = {ts:g} must divide the noise hold {noise.hold:g} s")
        set_kw["dt_out"] = ts             # the output grid is the sample grid
    dt = set_kw.get("dt_out", SimSettings.dt_out)
    if set_kw["t_final"] < dt:
        raise ValueError(f"t_final = {set_kw['t_final']:g} is shorter than the output step "
                         f"{dt:g} s; allowed range [{dt:g}, 3600] s")
    settings = SimSettings(**set_kw)
    ctrl = make_controller(controller, vehicle, default_params(controller, **g["controller"]),
                           seed=seed)
    cl = build_closed_loop(vehicle, ctrl, reference)
    meta = {"case": cs.number, "case_title": cs.title, "controller_name": controller, "seed": seed,
            "reference": {"final": reference.final_values(), "initial": reference.initial_values()},
            "noise": None if noise is None else {"variance": noise.variance, "mean": noise.mean,
                                                 "hold_s": noise.hold,
                                                 "channels": list(noise.channels),
                                                 "generator": "numpy PCG64, SeedSequence(seed)"
                                                              ".spawn(1)[0]"}}
    if noise is None:
        dist = None
    elif settings.ts is not None:     # each held noise value spans hold / ts samples
        per = int(round(noise.hold / settings.ts))
        n_hold = -(-(settings.n_out - 1) // per)
        dist = np.repeat(noise_sequence(noise, n_hold, seed), per, axis=0)[: settings.n_out - 1]
    else:
        dist = noise_sequence(noise, settings.n_out - 1, seed)
    return Scenario(closed_loop=cl, settings=settings, metadata=meta, disturbance=dist)


def simulate(case: int = 1, controller: str = "ladrc", **overrides: Any) -> SimResult:
    """Simulate a case study with one controller and return the :class:`SimResult`.

    Overrides are routed by name to the simulator settings (``t_final``, ``rtol``, ``verify``,
    ...), the vehicle (``load_mass``, ``arm_model``, ``lift_max``, ...), the controller
    parameters (``z``, ``phi``, ``mass``, ``tilt_compensation``, ``bp_learning_rate``, ...) or
    the case (``noise_variance``, ``noise_hold``); ``vehicle=`` and ``reference=`` replace the
    whole object and ``seed=`` seeds every random draw. An unknown name raises ``ValueError``.

    Examples
    --------
    >>> import quadadrc
    >>> r = quadadrc.simulate(case=1, controller="ladrc", t_final=2.0)
    >>> r.status
    'ok'
    """
    return prepare(case, controller, **overrides).run()
