"""The controller interface every controller of the toolkit implements.

A controller is a symbolic object: given CasADi symbols for its own states, the measured
outputs and the references, it returns its virtual control and a function giving its state
derivative from the *applied* (saturated) control. The closed loop (quadadrc.sim.closed_loop)
assembles plant, allocation, saturation and any controller generically from this."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..model.dynamics import CHANNELS
from ..validation import InputError, checked
from .allocation import ALLOCATIONS

__all__ = ["CHANNELS", "ALLOCATIONS", "ChannelTuning", "ControllerInputs", "ControlLaw",
           "Controller", "CAPABILITIES", "has_capability", "require", "parameter_states"]

# ALLOCATIONS, how the attitude channels' virtual controls reach the mixer ("paper",
# "decoupled"), is defined beside the code implementing each (controllers/allocation.py) and
# named here too: a controller's ``allocation`` is one of them.


@dataclass(frozen=True)
class ChannelTuning:
    """LADRC tuning of one channel (bandwidth parameterisation).

    Observer gains are [3 w0, 3 w0^2, w0^3] (Eq. 18); the PD gains are kp = wc^2, kd = 2 wc,
    which place the tracking poles at a double -wc.

    Examples
    --------
    >>> ChannelTuning(w0=20.0, wc=4.0, b0=0.15).kp
    16.0
    """

    w0: float  # rad/s, observer (LESO) bandwidth
    wc: float  # rad/s, controller bandwidth
    b0: float  # input-gain estimate of the channel: y'' = f + b0 u

    def __post_init__(self) -> None:
        for name in ("w0", "wc", "b0"):
            checked(name, getattr(self, name))

    @property
    def kp(self) -> float:
        return self.wc ** 2

    @property
    def kd(self) -> float:
        return 2.0 * self.wc

    @property
    def leso_gains(self):
        """[beta1, beta2, beta3] = [3 w0, 3 w0^2, w0^3] (Eq. 18): a NumPy array, or an SX
        column when w0 is a symbol (the graph's parameter)."""
        g = (3.0 * self.w0, 3.0 * self.w0 ** 2, self.w0 ** 3)
        return ca.vertcat(*g) if isinstance(self.w0, ca.SX) else np.array(g)


@dataclass(frozen=True)
class ControllerInputs:
    """Symbols a controller may read. ``ref`` is 4x3: per channel value, rate, acceleration."""

    t: ca.SX
    xc: ca.SX     # controller states
    y: ca.SX      # measured outputs [z, phi, theta, psi] (m, rad)
    # references, rows in CHANNELS order, columns r, r', r''; numbers (a DM) where the law
    # is linearised at a trim (analysis/linear.py)
    ref: ca.SX | ca.DM


@dataclass(frozen=True)
class ControlLaw:
    """What a controller returns: virtual control, mass value, and its state dynamics.

    ``u`` is per channel in the units of that channel's b0: u_z is the vertical acceleration
    command (U1 of Eq. 12 times cos(phi)cos(theta) when tilt compensation is on), u_phi, u_theta,
    u_psi are U2, U3, U4 of Eq. 12. ``xc_dot(u_applied)`` must use the control that the plant
    really received (after rotor saturation), so the observers see the saturated input.
    """

    u: ca.SX
    mass: ca.SX | float
    xc_dot: Callable[[ca.SX], ca.SX]
    signals: dict[str, ca.SX] = field(default_factory=dict)
    # Estimated rates of the outputs [z', phi', theta', psi'] (the LESOs' z2), for the
    # decoupled allocation's feed-forward; None if the controller has none.
    rates: ca.SX | None = None


@runtime_checkable
class Controller(Protocol):
    """What the engine needs of every controller (``quadadrc.controllers.ladrc.LADRC`` is the
    reference implementation; ``examples/custom_controller.py`` a user's own in one file).

    Required:

    - ``name``; ``tilt_compensation`` (divide the altitude command by cos(phi) cos(theta)),
      ``tilt_floor`` (the clamp of that cosine product) and ``allocation`` (one of
      ``ALLOCATIONS``; ``allocation_feedforward`` defaults to False when absent);
    - ``state_names()``, ``initial_state(y0)``, ``law(inputs) -> ControlLaw``,
      ``describe()`` (plain data for the result's metadata).

    Optional attributes, read with these defaults when absent: ``params.mass`` (the mass
    converting the altitude command to lift when the altitude loop is opened for analysis;
    the vehicle's total mass), ``nw`` (weights of a network that retunes the observer gains
    online, per channel; 0: the gains are fixed, which the ``zoh`` discretisation and the
    ``leso`` capability need), ``seed`` (the seed the object was built with; a run keeps it
    unless given another) and ``allocation_feedforward`` (False).

    Optional method, read with this default when absent (:func:`parameter_states`):
    ``parameter_states() -> tuple[str, ...]`` (``()``), the names of the controller's own
    states that are adapted parameters (network weights, adapted gains) whose modes are
    neutral at an equilibrium: there they do not act on the rest of the loop at first order
    (a gradient law at zero error), so the trim holds them first and the linear analysis sets
    their modes apart from the loop's poles (checked: a declared state that does act on the
    loop stops the analysis with ``ParameterModesActive``). A state that does act there
    (BP-ALADRC's mass estimate: the lift is m_hat u_z) is not one of them. Only what is
    declared is set aside: state names carry no meaning of their own.
    ``controllers/template.py`` is a minimal controller showing every method.

    Parameters: a controller that keeps its numbers in a frozen dataclass ``params`` (and
    reads its vehicle from ``vehicle``) has its graph built once per structure, with every
    number of ``params`` a parameter of the graph (model/graph_parameters.py); the law must read
    its numbers from there, never from copies (a number kept elsewhere in the object becomes
    part of the structure: correct, but not shared between scenarios; arrays are keyed by
    their bytes, containers and plain objects by what they hold, the rest by ``repr``).
    Attributes the law never reads (LADRC's ``spec``, the parameters as given, kept for
    ``rebuild``) are listed in a class attribute ``not_in_law`` and left out of the
    structure; a law that reads one anyway is stopped with a message saying so. The numbers
    are symbols while the graph is built: the law may compute with them but not branch on
    them in Python (``if self.params.k > 0`` fails; use ``casadi.if_else``, or a non-numeric
    field). The optional capabilities are listed in ``CAPABILITIES``; a function that needs
    one a controller lacks says so, naming it (:func:`require`).
    """

    name: str
    tilt_compensation: bool   # divide the altitude command by cos(phi)cos(theta)
    tilt_floor: float         # lower clamp of cos(phi)cos(theta) for that division
    allocation: str           # one of ALLOCATIONS

    def state_names(self) -> tuple[str, ...]:
        """Names of the controller states, in order."""

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        """Controller state at t = 0 given the measured outputs at t = 0."""

    def law(self, inp: ControllerInputs) -> ControlLaw:
        """The symbolic control law."""

    def describe(self) -> dict[str, Any]:
        """Plain-data description of the parameters (for result metadata and reports)."""


# The optional capabilities: name -> (what the controller provides, what needs it).
CAPABILITIES = {
    "rebuild": ("rebuild(vehicle=None, seed=None, **params) -> a controller of the same kind "
                "for another vehicle, seed or parameter values",
                "a case that changes the vehicle, overrides of the controller's parameters, a "
                "seed, campaigns"),
    "tuning": ("tuning(ch) -> ChannelTuning (w0, wc, b0, kp, kd) of each channel",
               "the decoupled allocation (its b0), per-channel w0, wc, b0 (tuning files, "
               "--w0/--wc, tune), the sampled-data stability limit and linearize's "
               "per-channel tuning summary"),
    "leso": ("split_states(xc)['leso'] -> the four 3-state LESOs, their gains fixed by "
             "tuning(ch).w0",
             "the sampled-data 'zoh' discretisation"),
    "lyapunov": ("the adaptive laws of Eq. 46 switched on (eq46_laws, when present: the "
                 "adaptive PD gains and the mass law): adaptation_gains(ch), mass_gain(), "
                 "xi(ch), accel_demand(i, inp, xs, kp, kd), gain_states(ch), mass_state(), "
                 "pd_gains, mass_value, channel_command, extra_dynamics",
                 "the Lyapunov check of the paper's claim (analysis/lyapunov.py)"),
}
_NEEDS = {"rebuild": ("rebuild",), "tuning": ("tuning",), "leso": ("split_states", "tuning"),
          "lyapunov": ("adaptation_gains", "mass_gain", "xi", "accel_demand", "gain_states",
                       "mass_state", "pd_gains", "mass_value", "channel_command",
                       "extra_dynamics")}


def has_capability(controller, capability: str) -> bool:
    """Whether ``controller`` provides ``capability`` (a key of ``CAPABILITIES``).

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> from quadadrc.controllers import LADRC
    >>> c = LADRC(VehicleParams())
    >>> has_capability(c, "leso"), has_capability(c, "lyapunov")
    (True, False)
    """
    if capability not in CAPABILITIES:
        raise InputError(f"capability = {capability!r} is not known; allowed: "
                         + ", ".join(CAPABILITIES))
    ok = all(callable(getattr(controller, m, None)) for m in _NEEDS[capability])
    if capability == "leso":     # observer gains retuned online are not fixed
        ok = ok and not getattr(controller, "nw", 0)
    if capability == "lyapunov":     # the methods, and the adaptive laws switched on
        ok = ok and bool(getattr(controller, "eq46_laws", True))
    return ok


def require(controller, capability: str, needed_by: str) -> None:
    """``ValueError`` naming the missing capability, what it is, and what needs it.
    ``controller`` is an object or a registered name (checked on its default object: some
    capabilities depend on the configuration, not the class; an unknown name is refused)."""
    if isinstance(controller, str):
        from . import controller as build  # cycle: controllers/__init__ imports base at load
        controller = build(controller)
    if not has_capability(controller, capability):
        what, _ = CAPABILITIES[capability]
        name = getattr(controller, "name", type(controller).__name__)
        raise InputError(f"controller {name!r} has no {capability!r} capability ({what}); "
                         f"{needed_by} needs it")


def parameter_states(controller) -> tuple[str, ...]:
    """The controller's declared parameter states (``controller.parameter_states()``, or
    ``()`` for a controller without the method), checked to be names of its own states.

    Parameters
    ----------
    controller : Controller

    Returns
    -------
    tuple of str
        Names among ``controller.state_names()``, in the order declared; ``InputError`` (a
        ``ValueError``) for a name that is not one of its states, or one given twice.

    Examples
    --------
    >>> from quadadrc.controllers import controller
    >>> parameter_states(controller("ladrc"))
    ()
    >>> names = parameter_states(controller("bp-aladrc"))
    >>> len(names), names[0], names[-1]
    (152, 'w0_z', 'kd_state_psi')
    """
    method = getattr(controller, "parameter_states", None)
    if method is None:
        return ()
    if not callable(method):
        raise InputError(f"{_name(controller)}: parameter_states must be a method returning "
                         "names of its states, not " + type(method).__name__)
    got = method()
    if isinstance(got, str):
        raise InputError(f"{_name(controller)}: parameter_states() returned the string {got!r}; "
                         "it returns a tuple of names, e.g. (" + repr(got) + ",)")
    declared = tuple(got)
    own = set(controller.state_names())
    seen: set[str] = set()
    for n in declared:
        if not isinstance(n, str) or n not in own:
            raise InputError(f"{_name(controller)} declares the parameter state {n!r}, which is "
                             "not one of its states (state_names())")
        if n in seen:
            raise InputError(f"{_name(controller)} declares the parameter state {n!r} twice")
        seen.add(n)
    return declared


def _name(controller) -> str:
    return f"controller {getattr(controller, 'name', type(controller).__name__)!r}"
