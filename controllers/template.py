"""A template for a controller of your own: the smallest class that implements the whole
controller contract (:class:`quadadrc.controllers.Controller`), with the optional parts
written out where they are one line and documented where they are not.

Copy this file, rename the class, and change the law. The controller here is a PID per
channel (z, phi, theta, psi) on the double integrator y'' = b0 u, tuned by pole placement
(a triple pole at -wc: kp = 3 wc^2, ki = wc^3, kd = 3 wc), the derivative taken on a
first-order filtered output, with back-calculation anti-windup. ``examples/custom_controller.py``
is the same kind of controller run through every part of the toolkit.

Required (the engine calls them unconditionally):

- ``name``; ``tilt_compensation``, ``tilt_floor``, ``allocation`` (read through ``params``
  here, never copied: every number of ``params`` is a symbol of the graph);
- ``state_names()``, ``initial_state(y0)``, ``law(inputs) -> ControlLaw``, ``describe()``.

Optional, with the default the engine takes when absent:

- ``parameter_states() -> tuple[str, ...]`` (``()``): the states that are adapted
  parameters with neutral modes at an equilibrium (network weights, adapted gains). The trim
  holds them first and ``linearize``/``analyse`` set their modes apart from the loop's poles.
  Declare them by name; nothing is inferred from the names of the states;
- ``params.mass`` (the vehicle's total mass): the mass converting the altitude command into
  lift when the altitude loop is opened for analysis; ``seed`` (None), ``nw`` (0),
  ``allocation_feedforward`` (False); ``not_in_law`` (``()``): attributes the law never reads;
- the capabilities of ``CAPABILITIES``: ``rebuild`` (below: a case with another vehicle, a
  campaign, parameter overrides), ``tuning(ch) -> ChannelTuning`` (the decoupled allocation,
  tuning files, the sampled-data limit), ``leso`` (``split_states(xc)["leso"]``: the ``zoh``
  discretisation) and ``lyapunov`` (the adaptive laws of Eq. 46: ``adaptation_gains``,
  ``mass_gain``, ``xi``, ``accel_demand``, ``gain_states``, ``mass_state``, ...). A function
  needing one the controller lacks says so, naming it.

Register it to use it by name (CLI ``--import FILE --controller NAME``, campaign files)::

    quadadrc.register_controller("mine", TemplateController)

Examples
--------
>>> import quadadrc
>>> c = TemplateController(wc_phi=3.0)
>>> c
<TemplateController 'template' wc: z 2, phi 3, theta 2.5, psi 2; mass 8 kg, allocation 'paper'>
>>> r = quadadrc.simulate(1, c, t_final=2.0)
>>> r.status, bool(abs(r["z"][-1] - 6.0) < 1.0)
('ok', True)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import casadi as ca
import numpy as np

from ..model.params import VehicleParams, check_choice, check_range
from .base import ALLOCATIONS, CHANNELS, ControlLaw, ControllerInputs

__all__ = ["TemplateParams", "TemplateController"]


@dataclass(frozen=True)
class TemplateParams:
    """The controller's numbers (each one a parameter of the toolkit's graph: a new value
    reuses the graph) and its options (strings and booleans: the graph's structure)."""

    wc_z: float = 2.0               # rad/s, closed-loop bandwidth (triple pole at -wc)
    wc_phi: float = 2.5
    wc_theta: float = 2.5
    wc_psi: float = 2.0
    filter_tau: float = 0.02        # s, first-order filter of the measured output
    windup_tau: float = 0.1         # s, back-calculation anti-windup time constant
    mass: float | None = None       # kg, converts the altitude command into lift; None: take-off
    tilt_compensation: bool = True  # divide the altitude command by cos(phi) cos(theta)
    tilt_floor: float = 0.2         # -, lower clamp of that cosine product
    allocation: str = "paper"       # one of ALLOCATIONS ("decoupled" needs the tuning capability)

    def __post_init__(self) -> None:
        for ch in CHANNELS:
            check_range(f"wc_{ch}", getattr(self, f"wc_{ch}"), 0.0, None, lo_open=True)
        check_range("filter_tau", self.filter_tau, 0.0, 1.0, lo_open=True)
        check_range("windup_tau", self.windup_tau, 0.0, 10.0, lo_open=True)
        if self.mass is not None:
            check_range("mass", self.mass, 0.0, None, lo_open=True)
        check_range("tilt_floor", self.tilt_floor, 0.0, 1.0, lo_open=True)
        check_choice("allocation", self.allocation, ALLOCATIONS)


class TemplateController:
    """PID per channel with a filtered derivative and anti-windup (a template to copy).

    Parameters
    ----------
    vehicle : VehicleParams, optional
        The vehicle it is tuned for (default the paper's).
    params : TemplateParams, optional
    seed : int, optional
        Kept (a run keeps an object's seed); nothing here is random.
    **fields
        Fields of :class:`TemplateParams`, instead of ``params``.

    Examples
    --------
    >>> c = TemplateController()
    >>> c.state_names()[:2], c.parameter_states()
    (('int_z', 'yf_z'), ())
    """

    name = "template"
    params_class = TemplateParams     # what register_controller and the CLI build it with
    # The parameters as given (the mass maybe left to the vehicle), kept for rebuild(); the
    # law reads ``params`` only, so ``spec`` is left out of the graph's structure.
    not_in_law = ("spec",)

    def __init__(self, vehicle: VehicleParams | None = None,
                 params: TemplateParams | None = None, seed: int | None = None, **fields):
        self.vehicle = vehicle if vehicle is not None else VehicleParams()
        self.spec = replace(params or TemplateParams(), **fields)
        self.params = (self.spec if self.spec.mass is not None
                       else replace(self.spec, mass=self.vehicle.total_mass))
        self.seed = seed

    # ---- required attributes: read through params, never copied ---------------------------
    @property
    def tilt_compensation(self) -> bool:
        return self.params.tilt_compensation

    @property
    def tilt_floor(self):
        return self.params.tilt_floor

    @property
    def allocation(self) -> str:
        return self.params.allocation

    # ---- required methods ----------------------------------------------------------------
    def state_names(self) -> tuple[str, ...]:
        """Per channel: the integral of the error and the filtered output."""
        return tuple(f"{k}_{ch}" for ch in CHANNELS for k in ("int", "yf"))

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        """No integral, the filter at the measured output."""
        return np.ravel([[0.0, y0[i]] for i in range(len(CHANNELS))])

    def _b0(self, ch: str):
        # The plant's input gain (docs/controllers.md): the arm for roll and pitch, 1 else.
        return self.vehicle.arm if ch in ("phi", "theta") else 1.0

    def law(self, inp: ControllerInputs) -> ControlLaw:
        """u per channel (altitude: the vertical acceleration command, gravity included),
        and the state derivative given the control the rotors really applied."""
        p = self.params
        u, rates, err = [], [], []
        for i, ch in enumerate(CHANNELS):
            wc, b0 = getattr(p, f"wc_{ch}"), self._b0(ch)
            integral, yf = inp.xc[2 * i], inp.xc[2 * i + 1]
            r, rd, rdd = inp.ref[i, 0], inp.ref[i, 1], inp.ref[i, 2]
            e = r - inp.y[i]
            y_dot = (inp.y[i] - yf) / p.filter_tau          # the filtered derivative
            a = rdd + 3 * wc ** 2 * e + wc ** 3 * integral + 3 * wc * (rd - y_dot)
            if ch == "z":
                a = a + self.vehicle.g
            u.append(a / b0)
            rates.append(y_dot)
            err.append(e)
        u_cmd = ca.vertcat(*u)

        def xc_dot(u_applied):
            dx = []
            for i, ch in enumerate(CHANNELS):
                wc, b0 = getattr(p, f"wc_{ch}"), self._b0(ch)
                # back-calculation: while a rotor saturates the integral stops growing
                back = b0 * (u_applied[i] - u_cmd[i]) / (wc ** 3 * p.windup_tau)
                dx += [err[i] + back, (inp.y[i] - inp.xc[2 * i + 1]) / p.filter_tau]
            return ca.vertcat(*dx)

        mass: Any = p.mass           # resolved in __init__ (the vehicle's when not given)
        return ControlLaw(u=u_cmd, mass=mass, xc_dot=xc_dot, rates=ca.vertcat(*rates))

    def describe(self) -> dict[str, Any]:
        """Plain data for the result's metadata."""
        return {"name": self.name} | asdict(self.params)

    # ---- optional ------------------------------------------------------------------------
    def parameter_states(self) -> tuple[str, ...]:
        """No adapted parameters here. An adaptive law whose gain is a state ``gain_hat``
        would return ``("gain_hat",)``: its neutral mode then stays out of the loop poles."""
        return ()

    def rebuild(self, vehicle: VehicleParams | None = None, seed: int | None = None,
                **params) -> "TemplateController":
        """The ``rebuild`` capability: the same controller for another vehicle, seed or
        parameter values (a mass left to the vehicle follows the new one)."""
        return type(self)(vehicle or self.vehicle, replace(self.spec, **params),
                          self.seed if seed is None else seed)

    def __repr__(self) -> str:
        """One line: class, name, the bandwidths, mass, allocation, what else differs from
        the defaults, the seed if any."""
        p, base = self.params, TemplateParams()
        mass: Any = p.mass
        try:
            wc = ", ".join(f"{ch} {float(getattr(p, f'wc_{ch}')):.4g}" for ch in CHANNELS)
            text = (f"<{type(self).__name__} {self.name!r} wc: {wc}; mass "
                    f"{float(mass):.4g} kg, allocation {p.allocation!r}")
            other = [f"{f.name}={getattr(p, f.name)!r}" for f in fields(p)
                     if not f.name.startswith("wc_") and f.name not in ("mass", "allocation")
                     and bool(getattr(p, f.name) != getattr(base, f.name))]
        except Exception:        # the parameters as symbols (while the graph is built)
            return f"<{type(self).__name__} {self.name!r}>"
        other += [f"seed={self.seed}"] if self.seed is not None else []
        return text + ("; " + ", ".join(other) if other else "") + ">"
