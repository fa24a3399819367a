"""The one-call Python API on case objects: ``prepare(case, controller, **overrides)`` and
``simulate`` for a :class:`~quadadrc.sim.case_study.CaseStudy` or a ``ClosedLoop``.

The paper's case numbers are resolved above this layer, with the paper's cases
(``quadadrc.simulate(1, "ladrc")`` is :func:`quadadrc.analysis.studies.cases.simulate`); a
number given here still works for one release and warns (removed in 0.3.0)."""

from __future__ import annotations

import functools
import importlib
import warnings
from dataclasses import dataclass, fields, is_dataclass, replace
from typing import Any

import numpy as np

from ..controllers import (
    CONTROLLERS,
    ChannelTuning,
    Controller,
    default_params,
    make_controller,
    params_class,
    require,
)
from ..controllers.tuning_file import load_tuning
from ..deprecation import caller_level, renamed
from ..model.params import LoadRelease, VehicleParams
from ..model.vehicle_file import as_vehicle, vehicle_source
from ..validation import InputError, check_field, check_size, checked, unknown_name
from .case_study import HOVER, STEPS, CaseStudy
from .closed_loop import N_DIST, ClosedLoop, build_closed_loop
from .disturbances import WhiteNoise, noise_sequence
from .references import ReferenceSet
from .result import SimResult
from .simulator import SETTING_NAMES, SimSettings, run
from .trim import OperatingPoint, no_equilibrium_reason, trim
from .wind import WIND_MODELS, Wind, wind_sequence

__all__ = ["simulate", "prepare", "PreparedRun", "closed_loop", "closed_loop_of",
           "check_overrides",
           "allowed_overrides",
           "resolve_controller", "with_tuning", "check_model_overrides", "HELD_INPUT_OVERRIDES",
           "WIND_FIELDS_USED"]

DEFAULT_SEED = 0
_CASE_OVERRIDES = {"noise_variance", "noise_hold"}
# drop_time: the whole load released at once then (a LoadRelease of kind "drop")
_EVENT_OVERRIDES = {"drop_time", "tuning"}
# Wind overrides -> fields of sim.wind.Wind ("wind" is the model: a name or a Wind)
_WIND_OVERRIDES = {"wind_speed": "speed", "wind_direction": "direction",
                   "wind_altitude": "altitude", "gust_amplitude": "gust_amplitude",
                   "gust_start": "gust_start", "gust_duration": "gust_duration"}


@dataclass(frozen=True)
class PreparedRun:
    """Everything one run needs: the closed loop, settings, metadata and the disturbance
    (what :func:`prepare` returns; :meth:`run` integrates it). Named ``Scenario`` up to
    0.1.0; a scenario is a campaign's member
    (``quadadrc.analysis.studies.campaign.Scenario``)."""

    closed_loop: ClosedLoop
    settings: SimSettings
    metadata: dict
    disturbance: np.ndarray | None   # (n_out - 1, 4) zero-order-hold sequence, or None

    def run(self, metrics_only: bool = False) -> SimResult:
        """Integrate; ``metrics_only`` keeps only what ``SimResult.metrics`` reads."""
        return run(self.closed_loop, self.settings, p=self.disturbance, metadata=self.metadata,
                   metrics_only=metrics_only)


# Old names kept for one release (removed in 0.3.0): old -> new. Not in __all__; reading
# one warns. "Scenario" is a campaign's member (quadadrc.analysis.studies.campaign.Scenario).
_RENAMED = {"Scenario": "PreparedRun"}


__getattr__ = renamed(__name__, _RENAMED, globals(),
                      "Scenario is a campaign's member, "
                      "quadadrc.analysis.studies.campaign.Scenario")


def _controller_fields(controller) -> set[str]:
    """The parameter names a controller (a registered name or an object) accepts."""
    if isinstance(controller, str):
        pcls = params_class(controller)
    else:
        p = getattr(controller, "params", None)
        pcls = type(p) if is_dataclass(p) else None
    return {f.name for f in fields(pcls)} if pcls is not None else set()


def _split_overrides(controller, overrides: dict[str, Any]):
    groups = {
        "settings": {f.name for f in fields(SimSettings)},
        "vehicle": {f.name for f in fields(VehicleParams)},
        "controller": _controller_fields(controller),
    }
    out: dict[str, dict[str, Any]] = {k: {} for k in groups}
    for key, val in overrides.items():
        for g, names in groups.items():
            if key in names:
                out[g][key] = val
                break
        else:
            raise unknown_name("override", key, set().union(*groups.values()) | _SPECIAL,
                               f" for {_controller_label(controller)}")
    return out


# Overrides that prepare() takes before the groups of _split_overrides see the rest.
_SPECIAL = ({"vehicle", "reference", "seed", "wind"} | _CASE_OVERRIDES | _EVENT_OVERRIDES
            | set(_WIND_OVERRIDES))


def _controller_label(controller) -> str:
    if isinstance(controller, str):
        return controller
    return f"controller {getattr(controller, 'name', type(controller).__name__)!r}"


def allowed_overrides(controller) -> list[str]:
    """Every override name :func:`simulate` accepts with ``controller`` (a registered name
    or an object), sorted: the simulator settings, the vehicle's fields, the controller's
    parameters and the case, event and wind overrides; with a ``ClosedLoop``, the run's
    alone (the settings, noise, wind and ``seed``)."""
    if isinstance(controller, ClosedLoop):
        return sorted(_RUN_OVERRIDES | {"seed"})
    return sorted({f.name for f in fields(SimSettings)} | {f.name for f in fields(VehicleParams)}
                  | _controller_fields(controller) | _SPECIAL)


def check_overrides(controller, names) -> None:
    """``InputError`` (a ``ValueError``) naming the first of ``names`` that :func:`simulate`
    would not accept, with the closest allowed names ("did you mean") and every allowed one
    (campaigns check their parameter names before running anything)."""
    _split_overrides(controller, {n: None for n in names if n not in _SPECIAL})


def resolve_controller(controller, vehicle: VehicleParams, seed: int | None,
                       params: dict | None = None):
    """The controller object a run uses: a registered name built for ``vehicle``, or a
    controller object rebuilt for it when the vehicle, ``seed`` or ``params`` differ from
    its own (which needs its ``rebuild`` capability)."""
    params = params or {}
    if isinstance(controller, str):
        return make_controller(controller, vehicle, default_params(controller, **params),
                               seed=seed)
    if not isinstance(controller, Controller):
        raise InputError("controller must be a registered name ("
                         + ", ".join(CONTROLLERS) + ") or a controller object, not "
                         f"{type(controller).__name__}")
    same_vehicle = getattr(controller, "vehicle", vehicle) == vehicle
    same_seed = seed is None or getattr(controller, "seed", None) == seed
    if same_vehicle and same_seed and not params:
        return controller
    require(controller, "rebuild", "running it on this case's vehicle or with these "
                                   "parameters or seed")
    # An optional capability, required above: not in the Controller protocol
    return controller.rebuild(vehicle=vehicle, seed=seed, **params)  # type: ignore[attr-defined]


class _DefaultName(str):
    """The default controller name, told apart from the same name given: ``simulate(loop)``
    takes no controller, and ``simulate(loop, "ladrc")`` must be refused, not ignored."""


_DEFAULT_CONTROLLER = _DefaultName("ladrc")
# What a ClosedLoop holds: given beside one they are refused (it is used as it was built).
_LOOP_OVERRIDES = {"vehicle", "reference", "tuning", "drop_time"}
# What a run takes beside its closed loop: allowed with a ClosedLoop, refused by closed_loop.
_RUN_OVERRIDES = SETTING_NAMES | _CASE_OVERRIDES | {"wind"} | set(_WIND_OVERRIDES)


@dataclass(frozen=True)
class _RunInputs:
    """What a run takes beside its closed loop, checked: the settings, the case's noise
    (with its overrides), the wind and the seed of every random draw."""

    settings: SimSettings
    noise: WhiteNoise | None
    wind: Wind
    seed: int                   # the run's draws (DEFAULT_SEED when none is given)
    seed_given: int | None      # as given (a controller object keeps its own seed without)


def _run_inputs(cs, overrides: dict[str, Any]) -> _RunInputs:
    """The run's inputs of case ``cs`` from ``overrides`` (their names removed from it)."""
    seed_given = overrides.pop("seed", None)
    if seed_given is not None:
        seed_given = checked("seed", seed_given)
    seed = DEFAULT_SEED if seed_given is None else seed_given
    noise = cs.noise
    noise_kw = {k: overrides.pop(k) for k in list(overrides) if k in _CASE_OVERRIDES}
    for k, v in noise_kw.items():
        check_field(WhiteNoise, k.removeprefix("noise_"), v, k)
    if "noise_hold" in noise_kw and noise is None and "noise_variance" not in noise_kw:
        raise InputError(f"noise_hold does nothing in {cs.label}, which has no noise: "
                         "give noise_variance too (or run Case 2)")
    if noise_kw:    # the case's own noise (mean, channels kept), or the default one
        noise = replace(noise or WhiteNoise(),
                        **{k.removeprefix("noise_"): v for k, v in noise_kw.items()})
    wind = _wind_of(overrides)
    st = {k: overrides.pop(k) for k in list(overrides) if k in SETTING_NAMES}
    # Types (and the fixed ranges) first: what follows computes with them.
    for k, v in st.items():
        check_field(SimSettings, k, v)
    if "discretization" in st and st.get("ts") is None:
        raise InputError("discretization applies to the sampled-data loop: give ts too")
    if "verify_factor" in st and not st.get("verify"):
        raise InputError("verify_factor applies to verify = True (the re-integration)")
    set_kw = {"t_final": cs.t_final} | st
    if noise is not None:
        if "dt_out" in set_kw and abs(set_kw["dt_out"] - noise.hold) > 1e-12:
            raise InputError(f"dt_out = {set_kw['dt_out']:g} must equal the noise hold "
                             f"{noise.hold:g} s in {cs.label} (the output grid is the hold "
                             "grid); set noise_hold instead")
        set_kw["dt_out"] = noise.hold     # the output grid is the hold grid
    if set_kw.get("ts") is not None:
        ts = set_kw["ts"]
        if noise is not None:
            ratio = noise.hold / ts
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise InputError(f"ts = {ts:g} must divide the noise hold {noise.hold:g} s")
        set_kw["dt_out"] = ts             # the output grid is the sample grid
    dt = set_kw.get("dt_out", SimSettings.dt_out)
    if set_kw["t_final"] < dt:
        what = ("the sample time ts" if set_kw.get("ts") is not None else
                "the noise hold noise_hold" if noise is not None else "the output step dt_out")
        raise InputError(f"t_final = {set_kw['t_final']:g} is shorter than {what} = {dt:g} s; "
                         f"allowed range [{dt:g}, 3600] s")
    return _RunInputs(_settings(set_kw), noise, wind, seed, seed_given)


def _build_loop(cs, controller, overrides: dict[str, Any], seed: int, seed_given: int | None,
                settings: SimSettings | None) -> tuple[ClosedLoop, Any, VehicleParams]:
    """The closed loop of ``controller`` (a name or an object) on case ``cs`` with the loop's
    overrides (the vehicle's, the controller's, ``vehicle``, ``reference``, ``tuning``,
    ``drop_time``), recording the case; with ``settings``, the run's events and size are
    checked before the hover case's trim. Returns (loop, the ``vehicle`` override as given,
    the vehicle it named before the case and the overrides)."""
    if isinstance(controller, str) and controller not in CONTROLLERS:
        raise InputError(f"controller = {controller!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS))
    given = overrides.pop("vehicle", None)
    base = as_vehicle(given)                   # the paper's, an object, or a vehicle file
    reference = overrides.pop("reference", None)
    reference = cs.reference if reference is None else reference
    if not isinstance(reference, ReferenceSet):
        raise InputError(f"reference must be a ReferenceSet, not {type(reference).__name__}")
    tuning = overrides.get("tuning")
    overrides = with_tuning(overrides)
    # Per-channel w0, wc, b0 (a tuning file, --w0/--wc, a design) are for a controller with
    # the tuning capability: another is refused naming it, before its parameters meet values
    # of a type they do not know.
    per_channel = [k for k, v in overrides.items() if isinstance(v, ChannelTuning)]
    if tuning is not None or per_channel:
        require(controller, "tuning", "a tuning file (per-channel w0, wc, b0)"
                if tuning is not None else f"{per_channel[0]} = ChannelTuning(w0, wc, b0)")
    drop = overrides.pop("drop_time", None)
    if drop is not None:
        drop = checked("drop_time", drop)
        if "release" in overrides:
            raise InputError("drop_time and release both set the load's release; give one")
    g = _split_overrides(controller, overrides)
    for k, v in g["vehicle"].items():
        check_field(VehicleParams, k, v)
    load = g["vehicle"].get("load_mass", base.load_mass)
    if cs.release.kind != "none" and load < cs.release.final_load:
        what = (f"load_mass = {load:g}" if "load_mass" in g["vehicle"] else
                f"the vehicle's load ({load:g} kg, not given here)")
        raise InputError(f"{what} is below {cs.label}'s final load "
                         f"{cs.release.final_load:g} kg; allowed range for load_mass "
                         f"[{cs.release.final_load:g}, {base.max_load:g}] kg")
    # One construction with the case's release and the overrides together (an override of
    # release wins): checked against the overridden load, not the base vehicle's.
    vehicle = base.with_overrides(**({"release": cs.release} | g["vehicle"]))
    for k in g["vehicle"]:
        if k in _NEEDS and not _NEEDS[k][1](vehicle):
            raise InputError(f"{k} does nothing without {_NEEDS[k][0]}: give that too")
    if drop is not None:
        vehicle = vehicle.with_overrides(release=LoadRelease(kind="drop", final_load=0.0,
                                                             t_start=drop))
    ctrl = resolve_controller(controller, vehicle,
                              seed if isinstance(controller, str) else seed_given,
                              g["controller"])
    if settings is not None:
        _check_times(vehicle, settings)
    cl = build_closed_loop(vehicle, ctrl, reference, x0_plant=cs.x0_plant, case=cs)
    if settings is not None:
        _check_result_size(cl, settings)
    if cs.at_equilibrium:
        cl = _at_equilibrium(cl, cs, vehicle, ctrl, reference)
    return cl, given, base


def _prepared(cs, cl: ClosedLoop, run: _RunInputs, given=None,
              base: VehicleParams | None = None) -> PreparedRun:
    """The :class:`PreparedRun` of loop ``cl`` on case ``cs``: its metadata and its held
    inputs (the noise, the wind, the rotor and sensor noise, drawn with ``run.seed``).
    ``given`` is the ``vehicle`` override as given (a file is named in the metadata) and
    ``base`` the vehicle it named (a user's is said so in the title)."""
    settings, noise, seed = run.settings, run.noise, run.seed
    vehicle, reference = cl.vehicle, cl.reference
    meta = {"case": cs.number, "case_title": cs.title, "controller_name": cl.controller.name,
            "seed": seed,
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
    dist = _held_inputs(dist, run.wind, vehicle, settings, seed)
    if vehicle_source(given) is not None:
        meta["vehicle_file"] = vehicle_source(given)
    if base is not None and given is not None and \
            replace(base, kinematics="paper") != VehicleParams():
        meta["case_title"] += (f" -- run on a user's vehicle, not the paper's: "
                               f"{vehicle.vehicle_mass:g} kg frame + {vehicle.load_mass:g} kg "
                               "load")
    meta["wind"] = run.wind.describe()
    meta["rotors"] = ({"model": "ideal"} if vehicle.motor_tau == 0 else
                      {"model": "first-order lag", "tau_s": vehicle.motor_tau,
                       "rate_max_N_s": vehicle.lift_rate_max}) | {
        "lift_noise_std_N": vehicle.lift_noise_std}
    meta["sensors"] = {"noise_std": {"z_m": vehicle.sensor_noise_z,
                                     "angles_rad": vehicle.sensor_noise_att},
                       "bias": {"z_m": vehicle.sensor_bias_z,
                                "phi_rad": vehicle.sensor_bias_phi,
                                "theta_rad": vehicle.sensor_bias_theta,
                                "psi_rad": vehicle.sensor_bias_psi},
                       "delay_s": vehicle.sensor_delay,
                       "delay_model": "2nd-order Pade" if vehicle.sensor_delay else None}
    if vehicle.payload == "suspended":
        meta["payload"] = {"model": "point mass on a cable (model/payload.py)",
                           "mass_kg": vehicle.payload_mass, "cable_m": vehicle.cable_length,
                           "swing_rad": vehicle.swing_angle,
                           "cut_s": vehicle.cable_cut_time}
    return PreparedRun(closed_loop=cl, settings=settings, metadata=meta, disturbance=dist)


def _given_with_loop(name: str, what: str) -> str:
    """The refusal of an override that would change a ClosedLoop given as it was built."""
    return (f"{name} given with a ClosedLoop: {what} uses it as it was built (build it with "
            "that value instead)")


def case_object(case, what: str = "case") -> CaseStudy:
    """``case`` as a :class:`CaseStudy`: one given as such; a case number (1, 2, 3,
    "hover") is the paper's, resolved by ``quadadrc.analysis.studies.cases`` above this
    layer, and is taken here for one release with a ``DeprecationWarning``."""
    if isinstance(case, CaseStudy):
        return case
    if isinstance(case, (int, str)) and not isinstance(case, bool):
        warnings.warn(f"a case number ({what} = {case!r}) given to quadadrc.sim: the paper's "
                      "cases are resolved by quadadrc.simulate / quadadrc.prepare / "
                      "quadadrc.closed_loop (quadadrc.analysis.studies.cases), or give a "
                      "CaseStudy (numbers here are removed in 0.3.0)", DeprecationWarning,
                      stacklevel=caller_level())
        paper = importlib.import_module("quadadrc.analysis.studies.cases")  # shim: till 0.3.0
        return paper.get_case(case)
    raise InputError(f"{what} must be a CaseStudy (quadadrc.sim.case_study) or, through "
                     f"quadadrc.simulate, a case number; not {type(case).__name__}")


def _release_text(r: LoadRelease) -> str:
    if r.kind == "none":
        return "none"
    if r.kind == "drop":
        return f"a drop to {r.final_load:g} kg at {r.t_start:g} s"
    return f"a ramp to {r.final_load:g} kg from {r.t_start:g} s to {r.t_end:g} s"


def _check_loop_case(cs, loop: ClosedLoop) -> None:
    """A loop built for another case (or built directly) runs case ``cs`` only when its
    reference and its load release are the case's: the loop is used as built, and the case
    supplies only its horizon, its noise and the hover case's start."""
    if loop.case == cs:      # built for it, with whatever overrides it was given
        return
    built = "" if loop.case is None else f" (it was built for {loop.case.label})"
    named = isinstance(cs.number, int) or cs is HOVER     # a number quadadrc.closed_loop takes
    fix = ("build the loop for it: quadadrc.closed_loop(controller, "
           f"{repr(cs.number) if named else 'case'})")
    label = cs.label
    if loop.reference != cs.reference:
        raise InputError(f"the ClosedLoop's reference is not {label}'s{built}; {fix}")
    if loop.vehicle.release != cs.release:
        raise InputError(f"the ClosedLoop's load release ({_release_text(loop.vehicle.release)})"
                         f" is not {label}'s ({_release_text(cs.release)}){built}; {fix}")


def _prepare_loop(cs, loop: ClosedLoop, overrides: dict[str, Any]) -> PreparedRun:
    """:func:`prepare` of a ClosedLoop: the loop as built on case ``cs``, with the run's
    overrides only (settings, noise, wind, a seed its controller was built with)."""
    changing = ((_LOOP_OVERRIDES | {f.name for f in fields(VehicleParams)}
                 | _controller_fields(loop.controller)) - SETTING_NAMES)
    for k in overrides:
        if k in changing:
            raise InputError(_given_with_loop(k, "simulate"))
    _check_loop_case(cs, loop)
    run = _run_inputs(cs, overrides)
    for k in overrides:
        raise unknown_name("override", k, allowed_overrides(loop), " with a ClosedLoop")
    own = getattr(loop.controller, "seed", None)
    # The seed seeds the run's draws; a name would also draw its controller (bp-aladrc's
    # network weights) with it, so a seed the loop's controller was not built with is refused
    # rather than giving another run than simulate(case, name, seed=...).
    if run.seed_given is not None and own is not None and run.seed_given != own:
        raise InputError(f"seed = {run.seed_given} given with a ClosedLoop whose controller "
                         f"was built with seed {own}: simulate uses it as it was built (build "
                         "it with that value instead)")
    _check_times(loop.vehicle, run.settings)
    _check_result_size(loop, run.settings)
    cl = loop
    if cs.at_equilibrium and loop.case != cs:     # not already started there
        cl = replace(_at_equilibrium(loop, cs, loop.vehicle, loop.controller, loop.reference),
                     case=cs)
    return _prepared(cs, cl, run)


def prepare(case: CaseStudy | ClosedLoop, controller=_DEFAULT_CONTROLLER,
            **overrides: Any) -> PreparedRun:
    """Build the :class:`PreparedRun` of a case without integrating it.

    ``controller`` is a registered name or a controller object (``quadadrc.controller``, or
    a user's class implementing ``quadadrc.controllers.Controller``). ``seed`` (default 0)
    seeds every random draw: the noise sequence and the network weights (an object keeps its
    own seed unless one is given).

    ``controller`` may be a :class:`~quadadrc.sim.closed_loop.ClosedLoop`
    (:func:`closed_loop`), used as it was built: its vehicle with its release, its
    controller, its reference and its initial state; the case gives the horizon, the noise
    and the hover case's equilibrium start (a loop built for the hover case already starts
    there). Only the run's overrides are taken then (the simulator settings, the noise, the
    wind, and ``seed`` for the run's draws, refused when the loop's controller was built with
    another); what would change the loop is refused, and so is a loop whose reference or load
    release is not the case's. ``prepare(loop)`` runs the case the loop records
    (:attr:`ClosedLoop.case`).
    """
    if isinstance(case, ClosedLoop):
        loop = case
        if controller is not _DEFAULT_CONTROLLER:
            raise InputError("controller given with a ClosedLoop as the case: the loop holds "
                             "its controller; give the loop alone, simulate(loop), or after "
                             "the case, simulate(case, loop)")
        if loop.case is None:
            raise InputError("a ClosedLoop given alone must record its case, and this one "
                             "records none (built directly, not by quadadrc.closed_loop): "
                             "give the case first, simulate(case, loop)")
        case, controller = loop.case, loop
    cs = case_object(case)
    overrides = dict(overrides)
    if isinstance(controller, ClosedLoop):
        return _prepare_loop(cs, controller, overrides)
    if isinstance(controller, str) and controller not in CONTROLLERS:
        raise InputError(f"controller = {controller!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS))
    run = _run_inputs(cs, overrides)
    cl, given, base = _build_loop(cs, controller, overrides, run.seed, run.seed_given,
                                  run.settings)
    return _prepared(cs, cl, run, given, base)


def closed_loop(controller, case: CaseStudy, **overrides: Any) -> ClosedLoop:
    """The closed loop :func:`simulate` runs for ``controller`` on ``case``, built once.

    A loop can be simulated (``simulate(loop)``, the case it records, or ``simulate(case,
    loop)`` for another case with its reference and release), linearised, checked
    (``lyapunov(controller=loop)``), turned into C code or a ``NonlinearIOSystem``, each time
    as it was built: a run on it is the run of ``simulate(case, controller, **overrides)``.

    Parameters
    ----------
    controller : str or Controller
        A registered name (``"ladrc"``, ``"bp-aladrc"``, ...) or a controller object.
    case : CaseStudy
        Its reference and load release, and for a case starting at equilibrium (the hover
        case) that start; recorded on the loop (``.case``). ``quadadrc.closed_loop`` takes
        the paper's case numbers (1, 2, 3, "hover").
    **overrides
        What the loop holds, as in :func:`simulate`: the vehicle's fields (``load_mass`` [kg],
        ``kinematics``, ...), the controller's parameters, ``vehicle``, ``reference``,
        ``tuning``, ``drop_time`` [s] and ``seed`` (a name's random draws: its network
        weights). A run's options (simulator settings, noise, wind) are refused: give them to
        :func:`simulate` with the loop.

    Returns
    -------
    ClosedLoop
        The loop (``quadadrc.sim.closed_loop.ClosedLoop``): its graph, numbers, vehicle,
        controller, reference, initial state and case.

    Examples
    --------
    >>> import numpy as np
    >>> import quadadrc
    >>> loop = quadadrc.closed_loop("ladrc", 1, load_mass=2.0)
    >>> loop.case.number, loop.vehicle.load_mass, loop.controller.name
    (1, 2.0, 'ladrc')
    >>> a = quadadrc.simulate(loop, t_final=1.0)
    >>> b = quadadrc.simulate(1, "ladrc", load_mass=2.0, t_final=1.0)
    >>> all(np.array_equal(a[k], b[k]) for k in b.columns)
    True
    """
    if isinstance(controller, ClosedLoop):
        raise InputError("controller is a ClosedLoop already: closed_loop builds one from a "
                         "registered name or a controller object")
    cs = case_object(case)
    overrides = dict(overrides)
    for k in overrides:
        if k in _RUN_OVERRIDES:
            raise InputError(f"{k} is an option of a run, not of its closed loop: give it to "
                             f"simulate(loop, {k}=...)")
    seed_given = overrides.pop("seed", None)
    if seed_given is not None:
        seed_given = checked("seed", seed_given)
    seed = DEFAULT_SEED if seed_given is None else seed_given
    return _build_loop(cs, controller, overrides, seed, seed_given, None)[0]


def closed_loop_of(controller, case: CaseStudy = STEPS, /, *, what: str,
                   **overrides: Any) -> ClosedLoop:
    """The closed loop a function ``what`` (its name, for the messages) runs on: a
    ``ClosedLoop`` as it was built (overrides refused then), or the loop of a name or a
    controller object on ``case`` (the analyses' stage :data:`~quadadrc.sim.case_study.STEPS`
    unless given) with ``overrides`` (:func:`prepare`). The one
    place the analyses, the code generation and ``to_nlsys`` resolve names; ``case`` and
    ``controller`` are never among the overrides."""
    for k, fix in (("case", "build the loop of that case and pass the ClosedLoop"),
                   ("controller", "give it as the first argument")):
        if k in overrides:
            raise InputError(f"{k} is not an override of {what}: {fix}")
    if isinstance(controller, ClosedLoop):
        if overrides:
            raise InputError(_given_with_loop(sorted(overrides)[0], what))
        return controller
    return prepare(case, controller, **overrides).closed_loop


def with_tuning(overrides: dict) -> dict:
    """``overrides`` with its ``tuning`` (a tuning file, its dict or a ``SpecTuning``) read
    into per-channel ``ChannelTuning`` overrides: the one place a tuning meets the other
    overrides, so a channel given twice is refused here and an analysis that varies one
    channel's tuning (the sampled-data limit) replaces it after this, never beside it."""
    out = dict(overrides)
    tuning = out.pop("tuning", None)
    if tuning is not None:
        for ch, t in load_tuning(tuning).items():
            if ch in out:
                raise InputError(f"{ch} is given both as an override and in the tuning; give "
                                 "one")
            out[ch] = t
    return out


# The fields of sim.wind.Wind each model reads: any other one given would do nothing.
WIND_FIELDS_USED = {"none": (), "constant": ("speed", "direction"),
                    "dryden": ("speed", "direction", "altitude"),
                    "gust": ("speed", "direction", "gust_amplitude", "gust_start",
                             "gust_duration")}


@functools.lru_cache(maxsize=256)
def _settings_cached(items: tuple) -> SimSettings:
    return SimSettings(**dict(items))


def _settings(kw: dict) -> SimSettings:
    """``SimSettings(**kw)``, remembered (frozen; a loop of runs asks for the same few, and
    their checks are a tenth of a compiled run's Python time)."""
    try:
        return _settings_cached(tuple(sorted(kw.items())))
    except TypeError:
        return SimSettings(**kw)


def _wind_of(overrides: dict):
    """The Wind of a run from its overrides (removed from ``overrides``). An override the
    model does not read (a speed with wind = 'none', a gust without the gust model) is
    refused, naming the model it needs."""
    model = overrides.pop("wind", None)
    kw = {f: overrides.pop(k) for k, f in _WIND_OVERRIDES.items() if k in overrides}
    option = {f: k for k, f in _WIND_OVERRIDES.items()}
    if model is None:
        model = "constant" if "speed" in kw else "none"
    name = model.model if isinstance(model, Wind) else model
    if name in WIND_FIELDS_USED:
        unused = [f for f in kw if f not in WIND_FIELDS_USED[name]]
        if unused:
            needs = [m for m in WIND_MODELS if unused[0] in WIND_FIELDS_USED[m]]
            raise InputError(f"{option[unused[0]]} does nothing with wind = {name!r}; it "
                             "applies to wind = " + " or ".join(repr(m) for m in needs))
    if isinstance(model, Wind):
        return replace(model, **kw) if kw else model
    for k, v in kw.items():
        check_field(Wind, k, v, option[k])
    try:
        return _wind(model, tuple(sorted(kw.items())))
    except TypeError:
        return Wind(model=model, **kw)


@functools.lru_cache(maxsize=256)
def _wind(model, items: tuple):
    return Wind(model=model, **dict(items))


# Vehicle fields that do nothing unless another one is set: field -> (what it needs, test).
_NEEDS = {
    **{f: ("payload = 'suspended'", lambda v: v.payload == "suspended")
       for f in ("payload_mass", "cable_length", "swing_angle", "hook_z", "cable_cut_time")},
    "lift_rate_max": ("a rotor lag, motor_tau > 0", lambda v: v.motor_tau > 0),
}
# Overrides that are held inputs of a run (drawn or generated over its output grid): a
# model without those inputs (a linearisation, a NonlinearIOSystem) cannot take them.
HELD_INPUT_OVERRIDES = ("wind", *_WIND_OVERRIDES, "noise_variance", "noise_hold",
                        "sensor_noise_z", "sensor_noise_att", "lift_noise_std")


def check_model_overrides(overrides, what: str, extra: dict | None = None) -> None:
    """``InputError`` for the first override that ``what`` (a model that does not integrate
    a run: ``linearize``, ``to_nlsys``) would accept and then ignore: a simulator setting, a
    held input (wind, noise), or a name of ``extra`` (name -> why)."""
    reasons = dict(extra or {})
    for name in overrides:
        if name in reasons:
            raise InputError(f"{name} does nothing in {what}: {reasons[name]}")
        if name in SETTING_NAMES:
            raise InputError(f"{name} is a simulator setting; {what} does not integrate"
                             + (" (the sampled-data loop: analyse(..., ts=...) or "
                                "discrete_model, the CLI's linearize --ts)" if name in
                                ("ts", "discretization") and what == "linearize" else "")
                             + "; allowed: the vehicle's and the controller's parameters")
        if name in HELD_INPUT_OVERRIDES:
            raise InputError(f"{name} is a held input of a simulated run (wind, noise); "
                             f"{what} has no such input")


def _check_times(vehicle: VehicleParams, settings: SimSettings) -> None:
    """Events of the vehicle must happen within the run."""
    r = vehicle.release
    if r.kind == "drop" and r.t_start >= settings.t_final:
        raise InputError(f"drop_time = {r.t_start:g} s is not before the end of the run "
                         f"(t_final = {settings.t_final:g} s)")
    if vehicle.payload == "suspended" and vehicle.cable_cut_time < 1e9 and \
            vehicle.cable_cut_time >= settings.t_final:
        raise InputError(f"cable_cut_time = {vehicle.cable_cut_time:g} s is not before the end "
                         f"of the run (t_final = {settings.t_final:g} s)")


def _held_inputs(dist, wind, vehicle: VehicleParams, settings: SimSettings, seed: int):
    """The held inputs of a run: the case's acceleration noise, the wind, the rotor-lift
    noise and the sensor noise, over each output interval (N_DIST columns); a constant wind
    alone is one vector (the one-call integration), nothing at all is None."""
    n = settings.n_out - 1
    varying = (dist is not None or wind.model in ("dryden", "gust")
               or vehicle.lift_noise_std > 0 or vehicle.sensor_noise_z > 0
               or vehicle.sensor_noise_att > 0)
    if not varying:
        if wind.model == "constant" and wind.speed > 0:
            seq = wind_sequence(wind, settings.grid()[:2], seed)
            assert seq is not None          # only "none" has no sequence
            w = seq[0]
            return np.concatenate([np.zeros(4), w, np.zeros(N_DIST - 7)])
        return None
    P = np.zeros((n, N_DIST))
    if dist is not None:
        P[:, :4] = dist
    w = wind_sequence(wind, settings.grid(), seed)
    if w is not None:
        P[:, 4:7] = w
    if vehicle.lift_noise_std > 0:
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2,)))
        P[:, 7:11] = rng.normal(0.0, vehicle.lift_noise_std, (n, 4))
    if vehicle.sensor_noise_z > 0 or vehicle.sensor_noise_att > 0:
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(3,)))
        std = np.array([vehicle.sensor_noise_z] + [vehicle.sensor_noise_att] * 3)
        P[:, 11:15] = rng.standard_normal((n, 4)) * std
    return P


def _at_equilibrium(cl: ClosedLoop, cs, vehicle: VehicleParams, ctrl, reference) -> ClosedLoop:
    """The hover case starts at the closed loop's equilibrium at its reference (observers
    converged, lifts holding the weight) without the sensor biases: the plain stage on which
    a disturbance is seen alone, a bias then acting as a step at t = 0 (with a bias the
    vehicle settles at the reference minus it). The payload's initial swing is applied
    after."""
    ref = cs.reference.final_values()
    biases = ("sensor_bias_z", "sensor_bias_phi", "sensor_bias_theta", "sensor_bias_psi")
    base = cl
    if any(getattr(vehicle, b) for b in biases):
        base = build_closed_loop(vehicle.with_overrides(**{b: 0.0 for b in biases}), ctrl,
                                 reference, x0_plant=cs.x0_plant)
    tr = trim(base, OperatingPoint("hover", ref["z"], ref["phi"], ref["theta"], ref["psi"]))
    if not tr.admissible:
        why = no_equilibrium_reason(base, OperatingPoint("hover", ref["z"]), tr)
        raise InputError(f"the hover case starts at the closed loop's equilibrium, and there "
                         f"is none here: {why}")
    x0 = np.asarray(tr.x, float).copy()
    if vehicle.payload == "suspended":
        j = cl.state_names.index("cable_beta")
        x0[j] = vehicle.swing_angle
    return replace(cl, x0=x0)


def _check_result_size(cl: ClosedLoop, settings: SimSettings) -> None:
    """The memory the run would allocate, before it allocates any: its states and signals
    over the output grid (twice the states with ``verify``), the disturbance sequence and,
    in sampled data, the held lifts and controls."""
    cols = cl.n_states * (2 if settings.verify else 1) + len(cl.signal_names) + 4 + \
        (8 if settings.ts is not None else 0)
    n_bytes = 8.0 * settings.n_out * cols
    check_size(f"a run of {settings.n_out:,} output samples x {cols} columns", n_bytes,
               "shorten t_final or lengthen the output step (dt_out, or ts in sampled data)")


def simulate(case: CaseStudy | ClosedLoop, controller=_DEFAULT_CONTROLLER,
             **overrides: Any) -> SimResult:
    """Simulate a case study with one controller.

    The closed loop's graph is built once per process for each structure (controller kind,
    kinematics, allocation, ...); a call with new numbers (a load mass, a bandwidth) reuses
    it, so a loop of calls costs about the integration.

    Parameters
    ----------
    case : CaseStudy or ClosedLoop
        A case (``quadadrc.sim.case_study.CaseStudy``; ``quadadrc.simulate`` takes the
        paper's numbers 1, 2, 3 and "hover", ``quadadrc.analysis.studies.cases.CASES``); or a
        ``ClosedLoop`` alone (:func:`closed_loop`), which runs the case it was built for.
    controller : str or Controller or ClosedLoop
        A registered name (``"ladrc"``, ``"bp-aladrc"``, ...) or a controller object
        (``quadadrc.controller(...)`` or a user's own class); or a ``ClosedLoop``, run as it
        was built (its vehicle and release, controller, reference, initial state) with the
        case's horizon, noise and hover start: only the run's overrides are taken then (the
        settings, noise and wind; ``seed`` when its controller was built with it), and the
        result is that of ``simulate(case, controller, **overrides)`` with the loop's
        overrides. A loop whose reference or load release is not the case's is refused.
    **overrides
        Routed by name to the simulator settings (``t_final``, ``rtol``, ``verify``,
        ``method``, ``compiled``, ``ts``, ...), the vehicle (``load_mass``, ``kinematics``,
        ``arm_model``, ``lift_max``, ...), the controller parameters (``phi``, ``mass``,
        ``allocation``, ``bp_learning_rate``, ...) or the case (``noise_variance``,
        ``noise_hold``), the wind (``wind``: "none", "constant", "dryden", "gust" or a
        ``sim.wind.Wind``; ``wind_speed``, ``wind_direction``, ``gust_amplitude``, ...),
        the rotors (``motor_tau``, ``lift_rate_max``, ``lift_noise_std``), the sensors
        (``sensor_noise_z``, ``sensor_noise_att``, ``sensor_bias_*``, ``sensor_delay``),
        the payload (``payload="suspended"``, ``payload_mass``, ``cable_length``,
        ``swing_angle``, ``cable_cut_time``) and ``drop_time`` (the whole load released at
        once then); ``tuning`` a tuning file (``quadadrc tune --json``), its dict or a
        ``SpecTuning``: per-channel w0, wc, b0;
        ``vehicle=`` and ``reference=`` replace the whole object and ``seed=`` seeds every
        random draw. An unknown name raises ``InputError`` (a ``ValueError``).

    Returns
    -------
    SimResult
        States, signals and metadata; ``.status`` is ``"ok"``, ``"failed"``, ``"diverged"``
        or ``"singular"``; ``.metrics`` the per-channel step metrics.

    Examples
    --------
    A case object (``quadadrc.simulate`` takes the paper's numbers for these):

    >>> import quadadrc
    >>> from quadadrc.sim.case_study import HOVER, STEPS
    >>> r = simulate(STEPS, "ladrc", t_final=2.0)
    >>> r.status, round(float(r["z"][-1]), 2)
    ('ok', 5.84)
    >>> c = quadadrc.controller("ladrc", wc_scale=1.2)
    >>> simulate(HOVER, c, t_final=2.0, load_mass=1.0).metadata["case"]
    'hover'
    """
    return prepare(case, controller, **overrides).run()
