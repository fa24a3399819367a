"""A suspended payload: a point mass m_p on a massless cable of length l hanging from the
vehicle's centre of mass, swinging in two angles, until the cable is cut.

Coordinates: the cable's unit vector (hook to payload, world frame, z up)

    e(alpha, beta) = (sin(beta) cos(alpha), -sin(alpha), -cos(alpha) cos(beta)),

so e = (0, 0, -1) hangs straight down; beta swings in the x-z plane, alpha in the y-z plane.
The vehicle (mass m_v, the current mass of the paper's model) and the payload obey, with F the
force on the vehicle other than gravity and the cable (lift, drag, the z disturbance):

    m_v a = F + m_v g + T e,          m_p (a + l e'') = m_p g - T e,

and the cable keeps |e| = 1. Projecting the payload's equation on e (e . e'' = -|e'|^2) gives the
tension in closed form,

    T = m_v m_p / (m_v + m_p) (l |e'|^2 - F . e / m_v),

(in hover F = (m_v + m_p) g z: T = m_p g), and the cable's acceleration
l e'' = -T e (1/m_p + 1/m_v) - F/m_v; the angle accelerations are its components along the
tangent vectors de/dalpha, de/dbeta (which are orthogonal to each other and to e). This is
Newton's form of Lagrange's equations of the two bodies with the constraint eliminated;
``model/newton_euler_sympy.py`` derives the same system from the Lagrangian with sympy and the
tests compare the two on random states. After ``cable_cut_time`` the cable force is zero and the
angles stop (the payload leaves the model: its columns are NaN).
"""

from __future__ import annotations

import casadi as ca

__all__ = ["PAYLOAD_STATE_NAMES", "cable_vector", "payload_accelerations", "payload_position"]

PAYLOAD_STATE_NAMES = ("cable_alpha", "cable_beta", "cable_alpha_dot", "cable_beta_dot")


def cable_vector(alpha, beta):
    """e(alpha, beta): the unit vector from the hook to the payload (world frame)."""
    return ca.vertcat(ca.sin(beta) * ca.cos(alpha), -ca.sin(alpha),
                      -ca.cos(alpha) * ca.cos(beta))


def payload_position(r, q, length):
    """World position of the payload: the hook ``r`` (the vehicle's centre of mass, or the
    hook off it) plus ``length`` along the cable."""
    return r + length * cable_vector(q[0], q[1])


def payload_accelerations(q, force, m_v, m_p, length, attached, hook=None):
    """(cable force on the vehicle [N, world], the angle states' derivative (4,), the cable's
    moment on the vehicle [N m, body] or None).

    Parameters
    ----------
    q : SX (4,)
        alpha, beta [rad], alpha', beta' [rad/s].
    force : SX (3,)
        The force on the vehicle other than gravity and the cable [N, world frame].
    m_v, m_p : vehicle (current) and payload mass [kg].
    length : cable length [m].
    attached : SX
        1 while the cable holds, 0 after the cut.
    hook : dict, optional
        The hook off the centre of mass: ``R`` (body to world), ``r`` (the hook in the body
        frame [m]), ``w`` (the rates), ``w_dot`` (their derivative without the cable's
        moment), ``inertia`` (Ix, Iy, Iz). The hook's acceleration then carries the vehicle's
        rotation, R (w' x r + w x (w x r)), and the cable's moment r x R^T T e feeds back into
        w': the tension solves one linear equation (module docstring of the derivation in
        docs/model.md).
    """
    alpha, beta, da, db = ca.vertsplit(q)
    e = cable_vector(alpha, beta)
    ea = ca.jacobian(e, alpha)                 # de/dalpha
    eb = ca.jacobian(e, beta)                  # de/dbeta
    e_dot = ea * da + eb * db
    # The hook's acceleration less gravity (it cancels), without the tension (h0) and per unit
    # tension (h1); at the centre of mass these are F / m_v and e / m_v.
    h0, h1, moment = force / m_v, e / m_v, None
    if hook is not None:
        R, r, w, w_dot0, inertia = (hook[k] for k in ("R", "r", "w", "w_dot", "inertia"))
        h0 = h0 + ca.mtimes(R, ca.cross(w_dot0, r) + ca.cross(w, ca.cross(w, r)))
        dw_per_t = ca.mtimes(ca.diag(1.0 / inertia), ca.cross(r, ca.mtimes(R.T, e)))
        h1 = h1 + ca.mtimes(R, ca.cross(dw_per_t, r))
    # m_p e . (payload acc.) = m_p e . g - T, payload acc. = hook acc. + l e'' and
    # e . e'' = -|e'|^2:  T (1 + m_p e . h1) = m_p (l |e'|^2 - e . h0).
    tension = m_p * (length * ca.dot(e_dot, e_dot) - ca.dot(e, h0)) / (1.0 + m_p * ca.dot(e, h1))
    acc_hook = h0 + tension * h1
    if hook is not None:
        moment = attached * tension * ca.cross(r, ca.mtimes(R.T, e))
    # l e'' = payload acc. - hook acc. (gravity cancels) = -T e / m_p - acc_hook
    e_ddot = (-tension * e / m_p - acc_hook) / length
    # e'' = ea alpha'' + eb beta'' + (d/dt of the tangents) (alpha', beta'); the tangents are
    # orthogonal, so each angle's acceleration is a projection.
    qd = ca.vertcat(da, db)
    ang = ca.vertcat(alpha, beta)
    rest = e_ddot - ca.jtimes(ea, ang, qd) * da - ca.jtimes(eb, ang, qd) * db
    dda = ca.dot(rest, ea) / ca.dot(ea, ea)
    ddb = ca.dot(rest, eb) / ca.dot(eb, eb)
    qdot = attached * ca.vertcat(da, db, dda, ddb)
    return attached * tension * e, qdot, moment
