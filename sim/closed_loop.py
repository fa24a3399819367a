# Assembly of the closed loop: plant + controller + lift allocation + rotor saturation, as one
# CasADi ODE. Simulation, linearisation and the Lyapunov checks all take this one graph.

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..controllers.base import CHANNELS, Controller, ControllerInputs
from ..model import dynamics as dyn
from ..model.params import VehicleParams
from .allocation import allocate, decoupling
from .references import ReferenceSet

__all__ = ["ClosedLoop", "build_closed_loop", "allocate", "plant_input"]


def plant_input(law, controller: Controller, vehicle: VehicleParams, y, du, closed):
    """The plant input of a control law with the loop switch: (lifts_cmd, lifts, u_obs).

    ``closed = 1, du = 0``: the controller's command through allocation and saturation, and
    its observers see what the plant received. ``closed_i = 0`` breaks channel i at the plant
    input: the plant gets ``du_i`` and the observer its own command (the classic LADRC break);
    opening the altitude channel also takes the mass estimate out of the lift conversion (the
    nominal mass value converts ``du_z``). The continuous loop and the sampled step both use it.
    The controller's ``allocation`` (sim/allocation.py) decides how the attitude controls
    reach the mixer; ``du`` enters before it, in the units of the virtual controls.
    """
    u_plant = closed * law.u + du
    nominal_mass = getattr(getattr(controller, "params", None), "mass", vehicle.total_mass)
    mass_alloc = closed[0] * law.mass + (1 - closed[0]) * nominal_mass
    lifts_cmd, lifts, u_app = allocate(u_plant, mass_alloc, y, vehicle,
                                       controller.tilt_compensation, controller.tilt_floor,
                                       decoupling(controller, vehicle, y, law.rates))
    return lifts_cmd, lifts, closed * u_app + (1 - closed) * law.u


@dataclass(frozen=True)
class ClosedLoop:
    """The closed loop as CasADi objects and the names that go with them.

    ``dae`` is the dict CasADi's ``integrator`` takes (x, t, p, ode, and for the rigid body the
    singularity guard as ``quad``); ``p`` holds the four additive disturbances. ``signals`` maps (t, x, p) to the named signals of a result.

    ``core`` is the same graph before the references are substituted and with the loop opened
    up for analysis: ``core(t, x, d, ref[4x3], du[4], closed[4]) -> (xdot, y, u, lifts_cmd)``
    (lifts_cmd: the lifts before saturation, for the trim's admissibility check). The plant
    receives ``closed * u + du`` as virtual control: ``closed = 1, du = 0`` is the closed loop
    that ``dae`` integrates; ``closed_i = 0`` breaks channel i at the plant input, where ``du_i``
    drives the plant, ``u_i`` is the controller's output and the channel's observer sees ``u_i``
    (linearisation, margins: the loop transfer is L_i = -du_i -> u_i).
    """

    vehicle: VehicleParams
    controller: Controller
    reference: ReferenceSet
    dae: dict
    rhs: ca.Function            # (t, x, p) -> xdot
    core: ca.Function           # (t, x, d, ref, du, closed) -> (xdot, y, u, lifts_cmd)
    signals: ca.Function        # (t, x, p) -> signal vector
    signal_names: tuple[str, ...]
    state_names: tuple[str, ...]
    x0: np.ndarray
    n_plant: int
    # Rigid body: (t, x, p) -> max(0, |theta| - limit), also the dae's "quad" (the singularity
    # guard, integrated over every interval); None for the paper's model.
    guard: ca.Function | None = None
    # Integrators built for this graph, keyed by their settings (built once, called many times).
    cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_states(self) -> int:
        return len(self.state_names)


def build_closed_loop(vehicle: VehicleParams, controller: Controller, reference: ReferenceSet,
                      x0_plant: np.ndarray | None = None) -> ClosedLoop:
    """Build the closed-loop ODE once.

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> from quadadrc.controllers.ladrc import LADRC
    >>> v = VehicleParams()
    >>> cl = build_closed_loop(v, LADRC(v), ReferenceSet.case1())
    >>> cl.n_states
    24
    """
    n_p = len(dyn.state_names(vehicle))
    nc = len(controller.state_names())
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n_p + nc)
    d = ca.SX.sym("d", len(dyn.DISTURBANCE_NAMES))
    xp, xc = x[:n_p], x[n_p:]
    y = dyn.outputs(xp)
    ref = ca.SX.sym("ref", len(CHANNELS), 3)
    du = ca.SX.sym("du", len(CHANNELS))
    closed = ca.SX.sym("closed", len(CHANNELS))
    law = controller.law(ControllerInputs(t=t, xc=xc, y=y, ref=ref))
    lifts_cmd, lifts, u_obs = plant_input(law, controller, vehicle, y, du, closed)
    xdot = ca.vertcat(dyn.plant_rhs(t, xp, lifts, d, vehicle), law.xc_dot(u_obs))
    # The law and the adaptation laws rebuild shared terms (the BP network is evaluated in
    # both); common-subexpression elimination halves the bp-aladrc right-hand side (72 -> 36
    # tanh, 2083 -> 1773 instructions), with bit-identical results.
    core = ca.Function("closed_loop_core", [t, x, d, ref, du, closed],
                       ca.cse([xdot, y, law.u, lifts_cmd]),
                       ["t", "x", "d", "ref", "du", "closed"], ["xdot", "y", "u", "lifts_cmd"])

    dm = dyn.released_mass(t, vehicle)
    sig = {f"{ch}_ref": ref[i, 0] for i, ch in enumerate(CHANNELS)}
    sig |= {f"{ch}_ref_dot": ref[i, 1] for i, ch in enumerate(CHANNELS)}
    sig |= {f"{ch}_ref_ddot": ref[i, 2] for i, ch in enumerate(CHANNELS)}
    sig |= {n: lifts[i] for i, n in enumerate(dyn.LIFT_NAMES)}
    sig |= {f"{n}_cmd": lifts_cmd[i] for i, n in enumerate(dyn.LIFT_NAMES)}
    sig |= {f"u_{ch}": law.u[i] for i, ch in enumerate(CHANNELS)}
    sig |= {"load_mass": vehicle.load_mass - dm,
            "total_mass": dyn.current_mass(dm, vehicle),
            "z_a": dyn.centroid_offset(dm, vehicle),
            "mass_hat": law.mass}      # the controller's mass value (estimate if adaptive)
    sig |= {n: d[i] for i, n in enumerate(dyn.DISTURBANCE_NAMES)}
    sig |= dict(law.signals)
    names = tuple(sig)
    sig_vec = ca.vertcat(*[ca.SX(v) if not isinstance(v, ca.SX) else v for v in sig.values()])

    # The simulated loop: references of time substituted, loop closed, no injection.
    open_syms = ca.vertcat(ca.vec(ref), du, closed)
    sim_vals = ca.vertcat(ca.vec(reference.expr(t)), ca.DM.zeros(len(CHANNELS)),
                          ca.DM.ones(len(CHANNELS)))
    xdot, sig_vec = ca.cse(ca.substitute([xdot, sig_vec], [open_syms], [sim_vals]))

    rhs = ca.Function("closed_loop", [t, x, d], [xdot], ["t", "x", "p"], ["xdot"])
    signals = ca.Function("signals", [t, x, d], [sig_vec], ["t", "x", "p"], ["s"])
    dae = {"x": x, "t": t, "p": d, "ode": xdot}
    excursion = dyn.singularity_excursion(xp, vehicle)
    guard = None
    if excursion is not None:
        dae["quad"] = excursion
        guard = ca.Function("guard", [t, x, d], [excursion], ["t", "x", "p"], ["excursion"])

    xp0 = np.zeros(n_p) if x0_plant is None else np.asarray(x0_plant, float)
    y0 = xp0[list(dyn.OUTPUT_INDEX)]
    x0 = np.concatenate([xp0, controller.initial_state(y0)])
    return ClosedLoop(vehicle=vehicle, controller=controller, reference=reference,
                      dae=dae, rhs=rhs, core=core, signals=signals, guard=guard,
                      signal_names=names, state_names=tuple(dyn.state_names(vehicle)) + controller.state_names(),
                      x0=x0, n_plant=n_p)
