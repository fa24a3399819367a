"""The closed loop, or the plant alone, as a python-control ``NonlinearIOSystem``.

The update and output functions call the same CasADi graph that ``simulate`` integrates and
``linearize`` differentiates (nothing is written twice), so python-control users can run
``input_output_response``, ``find_eqpt``, ``linearize`` and their own analyses on the toolkit's
models. Signals and states are named as in ``quadadrc.linearize``.

- Closed loop: states every closed-loop state (``ClosedLoop.state_names``); inputs the
  reference values ``r_z, r_phi, r_theta, r_psi`` (their derivatives zero: steps, as in the
  paper's cases), the additive disturbances ``d_z, ..`` (on z'' and the angular
  accelerations) and an injection ``du_z, ..`` at the plant input; outputs ``z, phi, theta,
  psi`` and the controller outputs ``u_z, ..``.
- Plant: states the plant's (``plant_state_names``: the rigid body, and rotor, sensor-delay
  and payload states when the vehicle has them); inputs the commanded lifts ``L1..L4`` [N]
  (clipped to [0, lift_max] as the mixer does), the disturbances ``d_*`` and the wind
  ``wind_u, wind_v, wind_w`` [m/s]; outputs the measured ``z, phi, theta, psi`` (what the
  observers would see).

Each call of an update function is one CasADi evaluation (about 20 µs): fine for
python-control's solvers, slower than ``simulate`` by two orders of magnitude.

Examples
--------
>>> import numpy as np, control
>>> from quadadrc.sim.case_study import HOVER
>>> sys = to_nlsys("ladrc", case=HOVER)     # quadadrc.to_nlsys takes case="hover" too
>>> sys.ninputs, sys.noutputs, sys.nstates
(12, 8, 24)
>>> x0 = hover_state("ladrc")
>>> bool(np.abs(sys.dynamics(0.0, x0, [6, 0, 0, 0] + [0] * 8)).max() < 1e-9)
True
"""

from __future__ import annotations

import casadi as ca
import control
import numpy as np

from ..model.dynamics import CHANNELS, LIFT_NAMES
from ..sim.api import HELD_INPUT_OVERRIDES, case_object, check_model_overrides, closed_loop_of
from ..sim.case_study import HOVER, STEPS
from ..sim.closed_loop import (
    N_DIST,
    ClosedLoop,
    measured_outputs,
    plant_dynamics,
    plant_state_names,
)
from ..validation import InputError, boolean

__all__ = ["to_nlsys", "hover_state"]


def _closed_loop(controller, case, overrides):
    """The loop of ``controller``: a ``ClosedLoop`` as it was built (no overrides nor case
    then), or a name or controller object on ``case`` (a ``CaseStudy``; None: the steps
    from rest, :data:`~quadadrc.sim.case_study.STEPS`) with ``overrides``."""
    if isinstance(controller, ClosedLoop) and case is not None:
        raise InputError(f"case = {getattr(case, 'number', case)!r} given with a ClosedLoop: "
                         "it is used on the vehicle it was built with (build it on that case "
                         "instead)")
    return closed_loop_of(controller, STEPS if case is None else case_object(case),
                          what="to_nlsys", **overrides)


def to_nlsys(controller="ladrc", case=None, plant: bool = False,
             **overrides) -> control.NonlinearIOSystem:
    """The closed loop of ``controller`` on ``case``'s vehicle (or, with ``plant=True``, the
    plant alone) as a ``control.NonlinearIOSystem``.

    Parameters
    ----------
    controller : str, Controller or ClosedLoop
        A registered name, a controller object or a closed loop already built (then no
        overrides; the plant of ``plant=True`` is its vehicle's).
    case : CaseStudy or None
        The case whose vehicle (load, release) the system carries (None: the steps from
        rest, :data:`~quadadrc.sim.case_study.STEPS`, Case 1's; ``quadadrc.to_nlsys`` takes
        the paper's numbers 1, 2, 3 and "hover"). Not with a ``ClosedLoop``, which carries
        the vehicle it was built with (a case given then is refused).
    plant : bool
        The plant alone (lifts in, measured outputs out) instead of the closed loop.
    **overrides
        As in ``quadadrc.simulate`` (vehicle and controller parameters, disturbance models
        that are states: ``motor_tau``, ``sensor_delay``, ``payload``, ...).

    Returns
    -------
    control.NonlinearIOSystem
        Named states, inputs and outputs (module docstring); ``params`` are not used.

    Examples
    --------
    >>> from quadadrc.sim.case_study import HOVER
    >>> p = to_nlsys(case=HOVER, plant=True)
    >>> p.input_labels[:4]
    ['L1', 'L2', 'L3', 'L4']
    """
    plant = boolean("plant", plant)
    why = {"reference": "the references are the system's inputs r_z, r_phi, r_theta, r_psi"}
    if plant:
        why |= {k: "the plant system's inputs wind_u, wind_v, wind_w carry the wind"
                for k in HELD_INPUT_OVERRIDES if k.startswith(("wind", "gust"))}
    check_model_overrides(overrides, "to_nlsys", why)
    cl = _closed_loop(controller, case, overrides)
    if plant:
        return _plant_system(cl)
    f = cl.core
    t, x = ca.SX.sym("t"), ca.SX.sym("x", cl.n_states)
    r, d, du = ca.SX.sym("r", 4), ca.SX.sym("d", 4), ca.SX.sym("du", 4)
    ref = ca.horzcat(r, ca.DM.zeros(4, 2))
    xdot, _, u, _ = f(t, x, d, ref, du, ca.DM.ones(4))
    uvec = ca.vertcat(r, d, du)
    F = ca.Function("nlsys_update", [t, x, uvec], [xdot])
    # The true outputs (plant states), not what the observers see through the sensors.
    idx = [cl.state_names.index(n) for n in CHANNELS]
    G = ca.Function("nlsys_output", [t, x, uvec], [ca.vertcat(x[idx], u)])
    return control.NonlinearIOSystem(
        lambda t_, x_, u_, params=None: np.asarray(F(t_, x_, u_)).ravel(),
        lambda t_, x_, u_, params=None: np.asarray(G(t_, x_, u_)).ravel(),
        inputs=[f"r_{c}" for c in CHANNELS] + [f"d_{c}" for c in CHANNELS]
        + [f"du_{c}" for c in CHANNELS],
        outputs=list(CHANNELS) + [f"u_{c}" for c in CHANNELS],
        states=list(cl.state_names), name=f"{cl.controller.name}_closed_loop")


def _plant_system(cl) -> control.NonlinearIOSystem:
    v = cl.vehicle
    names = plant_state_names(v)
    t, x = ca.SX.sym("t"), ca.SX.sym("x", len(names))
    L, d, w = ca.SX.sym("L", 4), ca.SX.sym("d", 4), ca.SX.sym("w", 3)
    held = ca.vertcat(d, w, ca.DM.zeros(N_DIST - 7))
    lifts = ca.fmin(ca.fmax(L, 0.0), v.lift_max)
    xdot, _, _ = plant_dynamics(t, x, lifts, held, v, v)
    y = measured_outputs(x, held, v, v)
    uvec = ca.vertcat(L, d, w)
    F = ca.Function("plant_update", [t, x, uvec], [xdot])
    G = ca.Function("plant_output", [t, x, uvec], [y])
    return control.NonlinearIOSystem(
        lambda t_, x_, u_, params=None: np.asarray(F(t_, x_, u_)).ravel(),
        lambda t_, x_, u_, params=None: np.asarray(G(t_, x_, u_)).ravel(),
        inputs=list(LIFT_NAMES) + [f"d_{c}" for c in CHANNELS] + ["wind_u", "wind_v", "wind_w"],
        outputs=list(CHANNELS), states=list(names), name="plant")


def hover_state(controller="ladrc", **overrides) -> np.ndarray:
    """The closed loop's equilibrium in level hover at 6 m (the hover case's start, the trim of
    ``quadadrc.linearize``), a starting point for ``find_eqpt`` and responses."""
    check_model_overrides(overrides, "hover_state")
    case = None if isinstance(controller, ClosedLoop) else HOVER
    return np.asarray(_closed_loop(controller, case, overrides).x0, float)
