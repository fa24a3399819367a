"""Assembly of the closed loop: plant + controller + lift allocation + rotor saturation, as one
CasADi ODE. Simulation, linearisation and the Lyapunov checks all take this one graph.

The graph is built once per *structure* (controller class and its non-numeric options,
kinematics, arm reading, release kind, references) with every number of the vehicle and the
controller as a parameter symbol; a scenario is that graph and a vector of numbers
(:class:`ClosedLoop`), so a new load mass or bandwidth costs microseconds, not a rebuild.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import re
import types
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar, cast

import casadi as ca
import numpy as np

from ..controllers.allocation import allocate, decoupling
from ..controllers.base import CHANNELS, Controller, ControllerInputs
from ..model import dynamics as dyn
from ..model import environment as env
from ..model import graph_parameters as parameters
from ..model import payload as pl
from ..model.params import VehicleParams
from ..validation import user_code, user_error
from .case_study import CaseStudy
from .references import ReferenceSet

__all__ = ["ClosedLoop", "ClosedLoopGraph", "GraphCache", "build_closed_loop",
           "initial_controller_state", "describe_controller",
           "graph_for", "structure_key", "theta_values", "allocate", "plant_input",
           "extra_state_names", "plant_state_names", "measured_outputs", "plant_dynamics",
           "pad_held", "N_DIST", "DRIFTING_STATES"]


def plant_input(law, controller: Controller, vehicle: VehicleParams, y, du, closed):
    """The plant input of a control law with the loop switch: (lifts_cmd, lifts, u_obs).

    ``closed = 1, du = 0``: the controller's command through allocation and saturation, and
    its observers see what the plant received. ``closed_i = 0`` breaks channel i at the plant
    input: the plant gets ``du_i`` and the observer its own command (the classic LADRC break);
    opening the altitude channel also takes the mass estimate out of the lift conversion (the
    nominal mass value converts ``du_z``). The continuous loop and the sampled step both use it.
    The controller's ``allocation`` (controllers/allocation.py) decides how the attitude controls
    reach the mixer; ``du`` enters before it, in the units of the virtual controls.
    """
    u_plant = closed * law.u + du
    nominal_mass = getattr(getattr(controller, "params", None), "mass", vehicle.total_mass)
    mass_alloc = closed[0] * law.mass + (1 - closed[0]) * nominal_mass
    lifts_cmd, lifts, u_app = allocate(u_plant, mass_alloc, y, vehicle,
                                       controller.tilt_compensation, controller.tilt_floor,
                                       decoupling(controller, vehicle, y, law.rates))
    return lifts_cmd, lifts, closed * u_app + (1 - closed) * law.u


_T = TypeVar("_T")


@dataclass
class GraphCache:
    """What is built once per graph and reused by every scenario of its structure, as one
    typed cache per module that fills it (a dataclass with defaults and documented keys,
    defined beside the code that writes it: sim/simulator.py's SimulatorCache, sim/sampled.py's
    SampledCache, sim/stepping.py's BlockMaps and FunctionBuffers, sim/trim.py's TrimCache,
    sim/native.py's NativeCache, analysis/linear.py's LinearCache), by its class."""

    _owned: dict = field(default_factory=dict)

    def owned(self, kind: type[_T]) -> _T:
        """The cache of type ``kind`` for this structure, created empty on first use."""
        got = self._owned.get(kind)
        if got is None:
            got = self._owned[kind] = kind()
        return cast(_T, got)


@dataclass(frozen=True)
class ClosedLoopGraph:
    """The closed loop of one *structure*, built once per process: every number of the
    vehicle and the controller is a symbol of ``theta`` (model/graph_parameters.py).

    ``dae`` is the dict CasADi's ``integrator`` takes (x, t, p, ode, and for the rigid body the
    singularity guard as ``quad``) with ``p = [d (4 disturbances); theta]``; ``rhs``,
    ``signals`` and ``guard`` take the same (t, x, p). ``core`` is the graph before the
    references are substituted and with the loop opened up for analysis:
    ``core(t, x, d, ref[4x3], du[4], closed[4], theta) -> (xdot, y, u, lifts_cmd)``. The plant
    receives ``closed * u + du`` as virtual control: ``closed = 1, du = 0`` is the closed loop
    that ``dae`` integrates; ``closed_i = 0`` breaks channel i at the plant input, where
    ``du_i`` drives the plant, ``u_i`` is the controller's output and the channel's observer
    sees ``u_i`` (linearisation, margins: the loop transfer is L_i = -du_i -> u_i).
    """

    structure: tuple
    theta_names: tuple[str, ...]
    controller: Controller       # the controller with its parameters as symbols
    vehicle: VehicleParams       # the vehicle with its parameters as symbols (a Symbolic)
    reference: ReferenceSet
    dae: dict
    rhs: ca.Function             # (t, x, p) -> xdot
    core: ca.Function            # (t, x, d, ref, du, closed, theta) -> (xdot, y, u, lifts_cmd)
    signals: ca.Function         # (t, x, p) -> signal vector
    metric_signals: ca.Function  # (t, x, p) -> METRIC_SIGNALS (a subset of signals)
    guard: ca.Function | None    # rigid body: (t, x, p) -> max(0, |theta| - limit)
    theta: ca.SX                 # the parameter symbols (for graphs built on this one)
    signal_names: tuple[str, ...]
    state_names: tuple[str, ...]
    n_plant: int
    cache: GraphCache = field(default_factory=GraphCache, compare=False, repr=False)

    @property
    def n_theta(self) -> int:
        return len(self.theta_names)


@dataclass(frozen=True)
class ClosedLoop:
    """One scenario: the shared :class:`ClosedLoopGraph` of its structure and its numbers.

    The simulator calls the graph with ``p = [d; theta]`` (nothing is built per scenario).
    For the analyses, ``rhs``, ``core``, ``signals``, ``guard`` and ``dae`` are the graph's
    functions with this scenario's ``theta`` bound, built on first use: ``core(t, x, d,
    ref[4x3], du[4], closed[4]) -> (xdot, y, u, lifts_cmd)``, ``rhs`` and ``signals`` of
    (t, x, d), with d the paper's four disturbances (wind and noise zero).

    ``case`` is the case study the loop was built for (``quadadrc.closed_loop`` and
    ``prepare`` record it; None for a loop built directly): ``simulate(loop)`` runs that case
    (its horizon, its noise) on the loop as built.
    """

    graph: ClosedLoopGraph
    theta: np.ndarray            # this scenario's parameter values (graph.theta_names)
    vehicle: VehicleParams
    controller: Controller
    reference: ReferenceSet
    x0: np.ndarray
    case: CaseStudy | None = None   # the case study it was built for, or None

    def __repr__(self) -> str:
        # the dataclass's own repr printed the whole graph (its CasADi expressions)
        v = self.vehicle
        where = "built directly" if self.case is None else f"on {self.case.label}"
        return (f"<ClosedLoop {self.controller.name!r} {where}: {self.n_states} states "
                f"({self.graph.n_plant} plant), {len(self.signal_names)} signals; vehicle "
                f"{v.vehicle_mass:g} kg + {v.load_mass:g} kg load, {v.kinematics} kinematics, "
                f"release {v.release.kind}>")

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.graph.state_names

    @property
    def signal_names(self) -> tuple[str, ...]:
        return self.graph.signal_names

    @property
    def n_plant(self) -> int:
        return self.graph.n_plant

    @property
    def n_states(self) -> int:
        return len(self.graph.state_names)

    def p(self, d) -> np.ndarray:
        """The graph's parameter input [d; theta] for held inputs ``d``: (N_DIST,) or
        (N_DIST, n); the paper's four disturbances alone, (4,) or (4, n), leave the wind and
        the noise at zero."""
        d = pad_held(np.asarray(d, float))
        if d.ndim == 1:
            return np.concatenate([d, self.theta])
        return np.vstack([d, np.repeat(self.theta[:, None], d.shape[1], axis=1)])

    @functools.cached_property
    def _bound(self) -> dict:
        g = self.graph
        # The analyses' view: d is the paper's four disturbances; wind and noise are zero.
        t, x, d = ca.SX.sym("t"), ca.SX.sym("x", self.n_states), ca.SX.sym("d", 4)
        ref, du, closed = ca.SX.sym("ref", 4, 3), ca.SX.sym("du", 4), ca.SX.sym("closed", 4)
        th = ca.DM(self.theta)
        dfull = ca.vertcat(d, ca.DM.zeros(N_DIST - 4))
        p = ca.vertcat(dfull, th)
        xdot = g.rhs(t, x, p)
        out: dict[str, Any]
        # A call of core returns the tuple of its four outputs (the stubs say one SX).
        out = {"rhs": ca.Function("closed_loop", [t, x, d], [xdot], ["t", "x", "p"], ["xdot"]),
               "core": ca.Function("closed_loop_core", [t, x, d, ref, du, closed],
                                   cast(tuple[ca.SX, ...],
                                        g.core(t, x, dfull, ref, du, closed, th)),
                                   ["t", "x", "d", "ref", "du", "closed"],
                                   ["xdot", "y", "u", "lifts_cmd"]),
               "signals": ca.Function("signals", [t, x, d], [g.signals(t, x, p)],
                                      ["t", "x", "p"], ["s"]),
               "dae": {"x": x, "t": t, "p": d, "ode": xdot},
               "guard": None}
        if g.guard is not None:
            out["guard"] = ca.Function("guard", [t, x, d], [g.guard(t, x, p)],
                                       ["t", "x", "p"], ["excursion"])
            out["dae"]["quad"] = g.guard(t, x, p)
        return out

    @property
    def rhs(self) -> ca.Function:
        return self._bound["rhs"]

    @property
    def core(self) -> ca.Function:
        return self._bound["core"]

    @property
    def signals(self) -> ca.Function:
        return self._bound["signals"]

    @property
    def guard(self) -> ca.Function | None:
        return self._bound["guard"]

    @property
    def dae(self) -> dict:
        return self._bound["dae"]


N_DIST = env.N_HELD        # the held inputs: disturbances, wind, rotor and sensor noise
# The signals the step metrics need (sim/metrics.py): references and rotor lifts.
METRIC_SIGNALS = tuple(f"{ch}_ref" for ch in CHANNELS) + tuple(dyn.LIFT_NAMES)
# Horizontal position and velocity drift without bound whenever an attitude is held (they
# never feed back): only non-finite values count as divergence for them (both integrators).
DRIFTING_STATES = ("x", "y", "vx", "vy")
# Graphs by structure, most recent last; a process keeps at most this many.
_GRAPHS: "OrderedDict[tuple, ClosedLoopGraph]" = OrderedDict()
GRAPH_CACHE_SIZE = 64


def _fingerprint(v, depth: int = 0, seen: frozenset = frozenset()):
    """A value as a hashable key: arrays by dtype, shape and bytes (their repr rounds to 8
    digits and elides beyond 1000 elements: two lookup tables differing there shared one
    graph, and the second run silently got the first one's numbers), containers element by
    element, plain objects by their class and attributes; what is left (and anything nested
    deeper than a few levels, or met again) by ``repr``. An object whose ``repr`` hides a
    number its law reads, kept where no attribute shows it, is beyond this: keep numbers in
    ``params``."""
    if isinstance(v, np.ndarray):
        if v.dtype == object:
            return ("ndarray", v.shape, tuple(_fingerprint(e, depth + 1, seen)
                                              for e in v.ravel()))
        return ("ndarray", v.dtype.str, v.shape, hashlib.sha256(np.ascontiguousarray(v)
                                                                  .tobytes()).hexdigest())
    if depth > 6 or id(v) in seen:
        return repr(v)
    inner = seen | {id(v)}
    if isinstance(v, (list, tuple, set, frozenset)):
        items = [_fingerprint(e, depth + 1, inner) for e in v]
        if isinstance(v, (set, frozenset)):          # no order of their own
            items = sorted(items, key=repr)
        return (type(v).__name__, tuple(items))
    if isinstance(v, dict):
        return ("dict", tuple(sorted((repr(k), _fingerprint(e, depth + 1, inner))
                                     for k, e in v.items())))
    if isinstance(v, (str, bytes, int, float, complex, bool, type(None), np.generic)):
        return repr(v)
    attrs = getattr(v, "__dict__", None)
    if isinstance(attrs, dict) and not isinstance(v, (type, types.ModuleType,
                                                      types.FunctionType)):
        cls = type(v)
        return (f"{cls.__module__}.{cls.__qualname__}",
                _fingerprint(dict(attrs), depth + 1, inner))
    return repr(v)


def _other_attributes(controller) -> tuple:
    # Whatever else a controller keeps could be read by its law: it is part of the structure
    # (a number kept there is then baked in, safely, not shared). The seed only sets the
    # initial state; what a class lists in ``not_in_law`` (LADRC's ``spec``: the parameters
    # as given, kept for rebuild, resolved into ``params``) its law never reads.
    skip = {"params", "vehicle", "seed", *getattr(type(controller), "not_in_law", ())}
    return tuple(sorted((k, _fingerprint(v)) for k, v in vars(controller).items()
                        if k not in skip))


def structure_key(vehicle: VehicleParams, controller: Controller,
                  reference: ReferenceSet) -> tuple:
    """What a closed loop's graph depends on besides its numbers: the controller's class, the
    non-numeric fields of its parameters and of the vehicle, its other attributes, and the
    references (baked into the graph as expressions of time)."""
    cls = type(controller)
    params = getattr(controller, "params", None)
    pkey = parameters.structure(params) if dataclasses.is_dataclass(params) else repr(params)
    return (f"{cls.__module__}.{cls.__qualname__}", pkey, _other_attributes(controller),
            parameters.structure(vehicle), repr(reference))


def theta_values(vehicle: VehicleParams, controller: Controller) -> np.ndarray:
    """This scenario's parameter vector (the order of ``ClosedLoopGraph.theta_names``)."""
    params = getattr(controller, "params", None)
    parts = [parameters.values(vehicle)]
    if dataclasses.is_dataclass(params):
        parts.append(parameters.values(params))
    return np.concatenate(parts)


def graph_for(vehicle: VehicleParams, controller: Controller,
              reference: ReferenceSet) -> ClosedLoopGraph:
    """The graph of this structure: from the process's cache, or built and kept."""
    key = structure_key(vehicle, controller, reference)
    g = _GRAPHS.get(key)
    if g is None:
        g = _build_graph(vehicle, controller, reference, key)
        _GRAPHS[key] = g
        while len(_GRAPHS) > GRAPH_CACHE_SIZE:
            _GRAPHS.popitem(last=False)
    else:
        _GRAPHS.move_to_end(key)
    return g


def _symbolic_twin(controller: Controller, vehicle_sym):
    """The controller with its parameters (and its vehicle) as symbols: a shallow copy whose
    ``params`` and ``vehicle`` are the symbolic stand-ins. Returns (twin, theta symbols)."""
    twin = copy.copy(controller)
    params = getattr(controller, "params", None)
    theta = ca.SX(0, 1)
    if dataclasses.is_dataclass(params):
        psym, theta = parameters.symbolic(params, "controller")
        twin.__dict__["params"] = psym
    if "vehicle" in vars(controller):
        twin.__dict__["vehicle"] = vehicle_sym
    for name in getattr(type(controller), "not_in_law", ()):    # enforced, not trusted
        if name in vars(controller):
            twin.__dict__[name] = _NotInLaw(controller, name)
    return twin, theta


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


def _check_names(controller, doing: str, what: str, names: tuple, taken: tuple) -> None:
    """A controller's state or signal names become CSV columns, CasADi names and C
    identifiers (codegen writes them into its header): each must be an identifier (letters,
    digits, '_', at most 64), once, and not a name the loop already has (``t``, the plant's
    states, the loop's signals), whose column it would overwrite."""
    seen = set()
    taken_set = set(taken)
    for n in names:
        if not isinstance(n, str) or not _IDENTIFIER.fullmatch(n):
            raise user_error(controller, doing, f"gave the {what} {n!r}, which is not an "
                             "identifier (letters, digits and '_', not starting with a digit, "
                             "at most 64): it becomes a CSV column and a C identifier")
        if n in seen:
            raise user_error(controller, doing, f"gave the {what} {n!r} twice")
        if n in taken_set:
            raise user_error(controller, doing, f"gave the {what} {n!r}, a name the closed "
                             "loop already has (its CSV column would be overwritten)")
        seen.add(n)


def _check_shape(controller, doing: str, what: str, value, n: int, per: str) -> None:
    """A law's output has the length the loop needs (a user's controller that returns
    another is told so, before CasADi's own assertion deep in the integrator)."""
    size = value.numel() if hasattr(value, "numel") else np.size(value)
    if size != n:
        raise user_error(controller, doing, f"returned {what} with {size} elements; the loop "
                         f"needs {n} ({per})")


def initial_controller_state(controller, y0: np.ndarray, n: int | None = None) -> np.ndarray:
    """``controller.initial_state(y0)`` as a float vector, checked against its ``n`` states
    (default: its state names; a wrong length would otherwise shift every state after it,
    or overflow the generated C code's state buffer)."""
    doing = "asked for its initial state"
    with user_code(controller, doing):
        xc0 = np.asarray(controller.initial_state(y0), float).ravel()
        n = len(controller.state_names()) if n is None else n
    if xc0.size != n:
        raise user_error(controller, doing, f"returned {xc0.size} values for {n} state names")
    return xc0


def describe_controller(controller) -> dict:
    """``controller.describe()``, with what a user's controller raises there reported as
    theirs."""
    with user_code(controller, "asked to describe itself (describe())"):
        return controller.describe()


class _NotInLaw:
    """Stands for an attribute its class declares ``not_in_law`` while the graph is built:
    a law that reads it anyway is told so (the graph is shared by every value of it)."""

    def __init__(self, controller, name: str):
        self._what = (controller, name)

    def __getattr__(self, attr):
        controller, name = self._what
        raise user_error(controller, "its closed loop was built (law)",
                         f"read self.{name}.{attr}, which {type(controller).__name__} lists in "
                         f"not_in_law (the graph is shared by every value of it); read "
                         f"self.params instead, or leave {name!r} out of not_in_law")


def _build_graph(vehicle: VehicleParams, controller: Controller, reference: ReferenceSet,
                 key: tuple) -> ClosedLoopGraph:
    v_sym, vtheta = parameters.symbolic(vehicle, "vehicle")
    # The stand-in answers every field, property and method of the vehicle (its numbers as
    # SX symbols): what the plant and allocation functions taking a VehicleParams read.
    v = cast(VehicleParams, v_sym)
    ctrl, ctheta = _symbolic_twin(controller, v)
    theta = ca.vertcat(vtheta, ctheta)
    names = parameters.parameter_names(vehicle, "vehicle")
    params = getattr(controller, "params", None)
    if dataclasses.is_dataclass(params):
        names += parameters.parameter_names(params, "controller")
    n_p = len(plant_state_names(vehicle))           # the plant: everything before the law
    with user_code(controller, "asked for its state names"):
        own_names = tuple(controller.state_names())
    _check_names(controller, "asked for its state names", "state name", own_names,
                 ("t",) + plant_state_names(vehicle))
    nc = len(own_names)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n_p + nc)
    d = ca.SX.sym("d", N_DIST)
    xpa, xc = x[:n_p], x[n_p:]
    xp = xpa[:len(dyn.state_names(vehicle))]
    y = measured_outputs(xpa, d, v, vehicle)        # what the observers see
    ref = ca.SX.sym("ref", len(CHANNELS), 3)
    du = ca.SX.sym("du", len(CHANNELS))
    closed = ca.SX.sym("closed", len(CHANNELS))
    doing = "its closed loop was built (law)"
    with user_code(controller, doing):
        law = ctrl.law(ControllerInputs(t=t, xc=xc, y=y, ref=ref))
    _check_shape(controller, doing, "u", law.u, len(CHANNELS), "one per channel")
    lifts_cmd, lifts_sat, u_obs = plant_input(law, ctrl, v, y, du, closed)
    xpa_dot, lifts, cable = plant_dynamics(t, xpa, lifts_sat, d, v, vehicle)
    with user_code(controller, doing):
        xc_dot = law.xc_dot(u_obs)
    _check_shape(controller, doing, "xc_dot(u)", xc_dot, nc, "one per state name")
    xdot = ca.vertcat(xpa_dot, xc_dot)
    # The law and the adaptation laws rebuild shared terms (the BP network is evaluated in
    # both); common-subexpression elimination halves the bp-aladrc right-hand side (72 -> 36
    # tanh, 2083 -> 1773 instructions), with bit-identical results.
    core = ca.Function("closed_loop_core", [t, x, d, ref, du, closed, theta],
                       ca.cse([xdot, y, law.u, lifts_cmd]),
                       ["t", "x", "d", "ref", "du", "closed", "theta"],
                       ["xdot", "y", "u", "lifts_cmd"])

    dm = dyn.released_mass(t, v)
    sig = {f"{ch}_ref": ref[i, 0] for i, ch in enumerate(CHANNELS)}
    sig |= {f"{ch}_ref_dot": ref[i, 1] for i, ch in enumerate(CHANNELS)}
    sig |= {f"{ch}_ref_ddot": ref[i, 2] for i, ch in enumerate(CHANNELS)}
    sig |= {n: lifts[i] for i, n in enumerate(dyn.LIFT_NAMES)}   # what the rotors give
    sig |= {f"{n}_cmd": lifts_cmd[i] for i, n in enumerate(dyn.LIFT_NAMES)}
    sig |= {f"{ch}_meas": y[i] for i, ch in enumerate(CHANNELS)}      # what the law sees
    sig |= {f"u_{ch}": law.u[i] for i, ch in enumerate(CHANNELS)}
    sig |= {"load_mass": v.load_mass - dm,
            "total_mass": dyn.current_mass(dm, v),
            "z_a": dyn.centroid_offset(dm, v),
            "mass_hat": law.mass}      # the controller's mass value (estimate if adaptive)
    sig |= {n: d[i] for i, n in enumerate(env.HELD_NAMES)}
    if vehicle.payload == "suspended":
        attached = t < v.cable_cut_time
        hook = xp[0:3]
        if vehicle.hook_z != 0.0:
            hook = hook + ca.mtimes(dyn.rotation(xp[3], xp[4], xp[5]), ca.vertcat(0, 0, v.hook_z))
        pos = pl.payload_position(hook, xpa[-4:], v.cable_length)
        sig |= {f"payload_{a}": ca.if_else(attached, pos[i], float("nan"))
                for i, a in enumerate("xyz")}
        sig |= {"cable_tension": ca.norm_2(cable)}
    _check_names(controller, doing, "signal name (law.signals)", tuple(dict(law.signals)),
                 ("t",) + plant_state_names(vehicle) + own_names + tuple(sig))
    sig |= dict(law.signals)
    signal_names = tuple(sig)
    sig_vec = ca.vertcat(*[ca.SX(val) if not isinstance(val, ca.SX) else val
                           for val in sig.values()])

    # The simulated loop: references of time substituted, loop closed, no injection.
    open_syms = ca.vertcat(ca.vec(ref), du, closed)
    sim_vals = ca.vertcat(ca.vec(reference.expr(t)), ca.DM.zeros(len(CHANNELS)),
                          ca.DM.ones(len(CHANNELS)))
    xdot, sig_vec = ca.cse(ca.substitute([xdot, sig_vec], [open_syms], [sim_vals]))
    p = ca.vertcat(d, theta)
    rhs = ca.Function("closed_loop", [t, x, p], [xdot], ["t", "x", "p"], ["xdot"])
    signals = ca.Function("signals", [t, x, p], [sig_vec], ["t", "x", "p"], ["s"])
    # What the step metrics read (references and lifts): the same nodes as ``signals``, so
    # the values agree to the bit, without the rest of the law (for bp-aladrc the network's
    # gains, a tenth of the cost).
    idx = [signal_names.index(n) for n in METRIC_SIGNALS]
    metric_signals = ca.Function("metric_signals", [t, x, p], [sig_vec[idx]],
                                 ["t", "x", "p"], ["s"])
    dae = {"x": x, "t": t, "p": p, "ode": xdot}
    excursion = dyn.singularity_excursion(xp, v)
    guard = None
    if excursion is not None:
        dae["quad"] = excursion
        guard = ca.Function("guard", [t, x, p], [excursion], ["t", "x", "p"], ["excursion"])
    return ClosedLoopGraph(structure=key, theta_names=tuple(names), controller=ctrl, vehicle=v,
                           reference=reference, dae=dae, rhs=rhs, core=core, signals=signals,
                           metric_signals=metric_signals,
                           guard=guard, theta=theta, signal_names=signal_names,
                           state_names=plant_state_names(vehicle) + own_names, n_plant=n_p)


def pad_held(d: np.ndarray) -> np.ndarray:
    """Held inputs from the paper's four disturbances alone: (4,) or (4, n) padded with zero
    wind and noise to N_DIST rows; (N_DIST, ...) as it is."""
    if d.shape[0] == N_DIST:
        return d
    if d.shape[0] != 4:
        raise ValueError(f"held inputs have {d.shape[0]} rows; expected 4 or {N_DIST}")
    return np.concatenate([d, np.zeros((N_DIST - 4,) + d.shape[1:])])


def extra_state_names(vehicle: VehicleParams) -> tuple[str, ...]:
    """The plant's states beyond the rigid body, in order: the actual lifts (rotor lag),
    the sensor delay's Pade states, the suspended payload's cable angles."""
    out: tuple[str, ...] = ()
    if vehicle.motor_tau > 0:
        out += env.ROTOR_STATE_NAMES
    if vehicle.sensor_delay > 0:
        out += env.SENSOR_STATE_NAMES
    if vehicle.payload == "suspended":
        out += pl.PAYLOAD_STATE_NAMES
    return out


def plant_state_names(vehicle: VehicleParams) -> tuple[str, ...]:
    """The rigid body's states, then :func:`extra_state_names`."""
    return tuple(dyn.state_names(vehicle)) + extra_state_names(vehicle)


def measured_outputs(xpa, d, v, vehicle: VehicleParams):
    """What the observers see: (z, phi, theta, psi) plus bias plus held noise, through the
    sensor delay's Pade filter when there is one. ``v`` holds the numbers (symbols in the
    graph), ``vehicle`` the structure."""
    n_rb = len(dyn.state_names(vehicle))
    blocks = _extra_blocks(vehicle, xpa[n_rb:])
    _, _, _, n_sens = env.held_parts(d)
    bias = ca.vertcat(v.sensor_bias_z, v.sensor_bias_phi, v.sensor_bias_theta,
                      v.sensor_bias_psi)
    y_raw = dyn.outputs(xpa[:n_rb]) + bias + n_sens
    if "delay" in blocks:
        return env.sensor_delay_output(blocks["delay"], y_raw, v.sensor_delay)
    return y_raw


def plant_dynamics(t, xpa, lifts_sat, d, v, vehicle: VehicleParams):
    """(derivative of every plant state, the lifts the rotors give, the cable force or None)
    for the saturated commanded lifts ``lifts_sat`` and the held inputs ``d``: the rigid body
    in the wind, the rotors' lag, the sensor delay's filter, the suspended payload. The
    continuous loop and the sampled plant both integrate this."""
    n_rb = len(dyn.state_names(vehicle))
    xp = xpa[:n_rb]
    blocks = _extra_blocks(vehicle, xpa[n_rb:])
    d_acc, wind, n_lift, n_sens = env.held_parts(d)
    extra_dot = []
    if "rotor" in blocks:
        lifts = blocks["rotor"]
        extra_dot.append(env.rotor_rhs(lifts, lifts_sat + n_lift, v.motor_tau, v.lift_rate_max))
    else:
        lifts = lifts_sat + n_lift
    if "delay" in blocks:
        bias = ca.vertcat(v.sensor_bias_z, v.sensor_bias_phi, v.sensor_bias_theta,
                          v.sensor_bias_psi)
        extra_dot.append(env.sensor_delay_rhs(blocks["delay"], dyn.outputs(xp) + bias + n_sens,
                                              v.sensor_delay))
    cable = moment = None
    if "payload" in blocks:
        m_v = dyn.current_mass(dyn.released_mass(t, v), v)
        hook = None
        if vehicle.hook_z != 0.0:   # structural: the hook off the centre of mass
            # The rates' derivative without the cable's moment (the tension solves for it).
            w_dot0 = dyn.plant_rhs(t, xp, lifts, d_acc, v, wind=wind)[9:12]
            hook = {"R": dyn.rotation(xp[3], xp[4], xp[5]), "r": ca.vertcat(0, 0, v.hook_z),
                    "w": xp[9:12], "w_dot": w_dot0, "inertia": ca.vertcat(v.Ix, v.Iy, v.Iz)}
        cable, q_dot, moment = pl.payload_accelerations(
            blocks["payload"], _thrust_force(xp, lifts, wind, d_acc, m_v, v), m_v,
            v.payload_mass, v.cable_length, ca.if_else(t < v.cable_cut_time, 1.0, 0.0),
            hook=hook)
        extra_dot.append(q_dot)
    xdot = ca.vertcat(dyn.plant_rhs(t, xp, lifts, d_acc, v, wind=wind, force=cable,
                                    moment=moment), *extra_dot)
    return xdot, lifts, cable


def _extra_blocks(vehicle: VehicleParams, xe) -> dict:
    out, k = {}, 0
    for name, on, n in (("rotor", vehicle.motor_tau > 0, 4),
                        ("delay", vehicle.sensor_delay > 0, 8),
                        ("payload", vehicle.payload == "suspended", 4)):
        if on:
            out[name] = xe[k:k + n]
            k += n
    return out


def _thrust_force(xp, lifts, wind, d_acc, m_v, v):
    """The force on the vehicle other than gravity and the cable [N, world]: the rotors'
    lift along body z, the drag on the air-relative velocity and the z disturbance (as the
    plant applies them)."""
    phi, theta, psi = xp[3], xp[4], xp[5]
    L = ca.sum1(lifts)
    cphi, sphi, cth, sth = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    lift = L * ca.vertcat(cpsi * sth * cphi + spsi * sphi, spsi * sth * cphi - cpsi * sphi,
                          cphi * cth)
    return lift - v.drag * (xp[6:9] - wind) + ca.vertcat(0, 0, m_v * d_acc[0])


def build_closed_loop(vehicle: VehicleParams, controller: Controller, reference: ReferenceSet,
                      x0_plant: np.ndarray | Sequence[float] | None = None, *,
                      case: CaseStudy | None = None) -> ClosedLoop:
    """The closed loop of ``controller`` on ``vehicle`` tracking ``reference``: its structure's
    graph (built on the first call of the process, then shared) with this scenario's numbers.
    ``case`` records the case study it is built for (:attr:`ClosedLoop.case`).

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> from quadadrc.controllers.ladrc import LADRC
    >>> v = VehicleParams()
    >>> cl = build_closed_loop(v, LADRC(v), ReferenceSet.case1())
    >>> cl.n_states
    24
    >>> v2 = v.with_overrides(load_mass=1.0)           # another number: the same graph
    >>> build_closed_loop(v2, LADRC(v2), ReferenceSet.case1()).graph is cl.graph
    True
    """
    graph = graph_for(vehicle, controller, reference)
    n_rb = len(dyn.state_names(vehicle))
    xp0 = np.zeros(n_rb) if x0_plant is None else np.asarray(x0_plant, float)[:n_rb]
    y0 = xp0[list(dyn.OUTPUT_INDEX)]
    y0_meas = y0 + np.array([vehicle.sensor_bias_z, vehicle.sensor_bias_phi,
                             vehicle.sensor_bias_theta, vehicle.sensor_bias_psi])
    xe0 = []
    if vehicle.motor_tau > 0:
        xe0.append(np.zeros(4))          # filled below with the first command
    if vehicle.sensor_delay > 0:
        xe0.append(env.sensor_delay_initial(y0_meas, vehicle.sensor_delay))
    if vehicle.payload == "suspended":
        xe0.append(np.array([0.0, vehicle.swing_angle, 0.0, 0.0]))
    if x0_plant is not None and len(x0_plant) > n_rb:
        xe0 = [np.asarray(x0_plant, float)[n_rb:]]
    x0 = np.concatenate([xp0, *xe0, initial_controller_state(
        controller, y0_meas, len(graph.state_names) - graph.n_plant)])
    cl = ClosedLoop(graph=graph, theta=theta_values(vehicle, controller), vehicle=vehicle,
                    controller=controller, reference=reference, x0=x0, case=case)
    if vehicle.motor_tau > 0 and (x0_plant is None or len(x0_plant) <= n_rb):
        # The rotors start at the controller's first command: no start-up transient that the
        # ideal rotors would not have either.
        i = graph.signal_names.index("L1_cmd")
        s0 = np.asarray(cl.signals(0.0, x0, np.zeros(4))).ravel()
        j = graph.state_names.index(env.ROTOR_STATE_NAMES[0])
        lo, hi = 0.0, vehicle.lift_max
        x0[j:j + 4] = np.clip(s0[i:i + 4], lo, hi)
    return cl
