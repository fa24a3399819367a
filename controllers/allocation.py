"""Control allocation: a controller's virtual controls -> saturated rotor lifts, and the control
the plant really received (what the observers must see).

The choices are :data:`ALLOCATIONS` (a controller's ``allocation``, e.g.
``LADRCParams.allocation``), each implemented here; docs/controllers.md "Allocation":
- "paper": u_phi, u_theta, u_psi go to the Eq.-12 mixer as U2..U4, i.e. as body angular
accelerations (over b0). Right for the paper's model, where Euler rates are body rates.
- "decoupled": the attitude channels' virtual controls are desired Euler-angle accelerations
a = b0 u, mapped to body angular accelerations omega' = W(eta) a (+ optional feed-forward
of W' eta' and the gyroscopic term from the estimated rates) before the mixer; the applied
control is mapped back through W(eta)^-1, so each observer sees its own channel."""

from __future__ import annotations

import casadi as ca

# CHANNELS from the model, not from .base: base.py imports ALLOCATIONS from here
from ..model import dynamics as dyn
from ..model.dynamics import CHANNELS
from ..model.params import VehicleParams
from ..validation import InputError

__all__ = ["ALLOCATIONS", "allocate", "decoupling", "decoupling_feedforward"]

# How the attitude channels' virtual controls reach the mixer: "paper" as body angular
# accelerations (Eq. 12, :func:`allocate` with ``decouple=None``), "decoupled" as Euler-angle
# accelerations mapped through W(eta) (:func:`decoupling`, then :func:`allocate`).
ALLOCATIONS = ("paper", "decoupled")


def decoupling_feedforward(phi, theta, eta_dot, vehicle: VehicleParams):
    """W'(eta) eta' + I^-1 (omega x I omega), omega = W(eta) eta', from (estimated) Euler rates.

    With it, omega' = W a + (this) makes the rigid body's Euler accelerations eta'' = a up to
    drag and disturbance (eta'' = W^-1 (omega' - W' eta'), I omega' = tau - omega x I omega).

    Parameters
    ----------
    phi, theta : float or SX
        Roll and pitch [rad].
    eta_dot : array-like or SX (3,)
        Euler-angle rates [rad/s].
    vehicle : VehicleParams
        For the inertias.

    Returns
    -------
    SX or DM (3,)
        Body angular acceleration to add [rad/s^2].

    Examples
    --------
    >>> float(ca.norm_inf(decoupling_feedforward(0.4, 0.2, [0, 0, 0], VehicleParams())))
    0.0
    """
    ang, v, inertia = ca.SX.sym("ang", 2), ca.SX.sym("v", 3), ca.SX.sym("I", 3)
    W = dyn.euler_rate_matrix(ang[0], ang[1])
    # W'(eta) eta' = d/dt (W(eta(t))) v at v = eta': the directional derivative along eta'.
    wdot_v = ca.jtimes(ca.mtimes(W, v), ang, v[0:2])
    w = ca.mtimes(W, v)
    gyro = ca.cross(w, inertia * w) / inertia
    f = ca.Function("decoupling_feedforward", [ang, v, inertia], [wdot_v + gyro])
    return f(ca.vertcat(phi, theta), eta_dot, ca.vertcat(vehicle.Ix, vehicle.Iy, vehicle.Iz))


def decoupling(controller, vehicle: VehicleParams, y, rates=None):
    """The decoupled allocation's data for ``controller``: (b0 of phi, theta, psi; feed-forward)
    or None for the paper's allocation.

    Parameters
    ----------
    controller : Controller
        Its ``allocation``, ``allocation_feedforward`` and per-channel ``tuning(ch).b0``.
    vehicle : VehicleParams
    y : SX (4,)
        Measured outputs [z, phi, theta, psi].
    rates : SX (4,), optional
        The law's estimated output rates (``ControlLaw.rates``), for the feed-forward.

    Returns
    -------
    tuple (DM (3,), SX (3,)) or None
        What :func:`allocate` takes as ``decouple``.

    Examples
    --------
    >>> from quadadrc.controllers import LADRC
    >>> decoupling(LADRC(VehicleParams()), VehicleParams(), ca.SX.sym("y", 4)) is None
    True
    """
    if getattr(controller, "allocation", "paper") != "decoupled":
        return None
    from .base import require  # cycle: base imports allocation at load
    require(controller, "tuning", "the decoupled allocation (each channel's b0)")
    b0 = ca.vertcat(*[controller.tuning(ch).b0 for ch in CHANNELS[1:]])
    ff = ca.DM.zeros(3)
    if getattr(controller, "allocation_feedforward", False):
        if rates is None:
            raise InputError(f"allocation_feedforward needs the estimated rates of the control "
                             f"law (ControlLaw.rates), which {controller.name} does not give")
        ff = decoupling_feedforward(y[1], y[2], rates[1:4], vehicle)
    return b0, ff


def allocate(u, mass, y, vehicle: VehicleParams, tilt_compensation: bool,
             tilt_floor: float = 0.2, decouple=None):
    """Virtual controls -> saturated rotor lifts, and the control the plant really received.

    u_z is converted to U1 (dividing by the clamped cos(phi)cos(theta) when tilt compensation
    is on). The attitude controls are U2..U4 as they are (``decouple=None``, the paper's
    allocation) or, with ``decouple = (b0, ff)`` from :func:`decoupling`, desired Euler
    accelerations b0 u mapped to body accelerations (W(eta) b0 u + ff) / b0. U goes through the
    inverse of the Eq.-12 mixer built with the controller's mass value; each lift is clamped
    to [0, lift_max]; the clamped lifts are mapped back through the same mixer (and W^-1), so
    ``u_applied`` is exactly what an observer must see.

    Parameters
    ----------
    u : SX (4,)
        Virtual controls [u_z, u_phi, u_theta, u_psi] in the channels' b0 units.
    mass : float or SX
        The controller's mass value converting U1 into lift [kg].
    y : SX (4,)
        Measured outputs [z, phi, theta, psi].
    vehicle : VehicleParams
    tilt_compensation : bool
    tilt_floor : float
        Lower clamp of cos(phi) cos(theta) for the tilt division.
    decouple : tuple, optional
        From :func:`decoupling`; None is the paper's allocation.

    Returns
    -------
    lifts_cmd, lifts_sat, u_applied : SX (4,)

    Examples
    --------
    >>> v = VehicleParams()
    >>> cmd, sat, app = allocate(ca.DM([9.8, 0, 0, 0]), 8.0, ca.DM.zeros(4), v, True)
    >>> [round(float(L), 6) for L in ca.vertsplit(sat)]            # hover: m g / 4 each
    [19.6, 19.6, 19.6, 19.6]
    """
    if tilt_compensation:
        c = ca.fmax(ca.cos(y[1]) * ca.cos(y[2]), tilt_floor)
    else:
        c = 1.0
    u_att = u[1:4]
    if decouple is not None:
        b0, ff = decouple
        W = dyn.euler_rate_matrix(y[1], y[2])
        u_att = (ca.mtimes(W, b0 * u_att) + ff) / b0
    Mx = dyn.mixer_matrix(mass, vehicle)
    U = ca.vertcat(u[0] / c, u_att)
    lifts_cmd = ca.mtimes(dyn.mixer_inverse(mass, vehicle), U)
    lifts_sat = ca.fmin(ca.fmax(lifts_cmd, 0.0), vehicle.lift_max)
    U_app = ca.mtimes(Mx, lifts_sat)
    u_app_att = U_app[1:4]
    if decouple is not None:
        Wi = dyn.euler_rate_matrix_inverse(y[1], y[2])
        u_app_att = ca.mtimes(Wi, b0 * u_app_att - ff) / b0
    u_applied = ca.vertcat(U_app[0] * c, u_app_att)
    return lifts_cmd, lifts_sat, u_applied
