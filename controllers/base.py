# The controller interface every controller of the toolkit implements.
#
# A controller is a symbolic object: given CasADi symbols for its own states, the measured
# outputs and the references, it returns its virtual control and a function giving its state
# derivative from the *applied* (saturated) control. The closed loop (quadadrc.sim.closed_loop)
# assembles plant, allocation, saturation and any controller generically from this.

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..model.params import check_range

__all__ = ["CHANNELS", "ALLOCATIONS", "ChannelTuning", "ControllerInputs", "ControlLaw",
           "Controller"]

CHANNELS = ("z", "phi", "theta", "psi")
# How the attitude channels' virtual controls reach the mixer (sim/allocation.py): "paper" as
# body angular accelerations (Eq. 12), "decoupled" as Euler-angle accelerations mapped
# through W(eta).
ALLOCATIONS = ("paper", "decoupled")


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
        check_range("w0", self.w0, 0.0, None, lo_open=True)
        check_range("wc", self.wc, 0.0, None, lo_open=True)
        check_range("b0", self.b0, 0.0, None, lo_open=True)

    @property
    def kp(self) -> float:
        return self.wc ** 2

    @property
    def kd(self) -> float:
        return 2.0 * self.wc

    @property
    def leso_gains(self) -> np.ndarray:
        """[beta1, beta2, beta3] = [3 w0, 3 w0^2, w0^3] (Eq. 18)."""
        return np.array([3.0 * self.w0, 3.0 * self.w0 ** 2, self.w0 ** 3])


@dataclass(frozen=True)
class ControllerInputs:
    """Symbols a controller may read. ``ref`` is 4x3: per channel value, rate, acceleration."""

    t: ca.SX
    xc: ca.SX     # controller states
    y: ca.SX      # measured outputs [z, phi, theta, psi] (m, rad)
    ref: ca.SX    # references, rows in CHANNELS order, columns r, r', r''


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
    """Interface of every controller (see ``quadadrc.controllers.ladrc.LADRC``)."""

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
