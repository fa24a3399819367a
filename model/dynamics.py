"""Variable-mass 6-DOF quadrotor dynamics (paper Eqs. 1-13) as CasADi SX expressions, with the
paper's kinematics (Euler-angle rates as body rates) or the exact rigid body (body rates,
Euler's equations, Z-Y-X kinematics) selected by ``VehicleParams.kinematics``.

This is the single symbolic plant: the simulator, the linearisation and the Lyapunov checks
all evaluate these expressions. Every reading of a garbled equation is written in
docs/model.md with its equation number."""

from __future__ import annotations

import casadi as ca
import numpy as np

from .params import VehicleParams

__all__ = [
    "CHANNELS", "STATE_NAMES", "RIGID_BODY_STATE_NAMES", "state_names", "OUTPUT_NAMES",
    "LIFT_NAMES",
    "DISTURBANCE_NAMES", "ROLL_SIGNS", "PITCH_SIGNS", "YAW_SIGNS", "PITCH_LIMIT",
    "released_mass", "current_mass", "centroid_offset", "moment_arm",
    "mixer_matrix", "mixer_inverse", "euler_rate_matrix", "euler_rate_matrix_inverse",
    "body_moments", "plant_rhs", "plant_function", "outputs", "output_rates", "hover_lifts",
    "singularity_excursion",
]

# The paper's model (Eqs. 8-11): the last three states are the Euler-angle rates.
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi",
               "vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot")
# The rigid body: the last three states are the body rates p, q, r [rad/s].
RIGID_BODY_STATE_NAMES = STATE_NAMES[:9] + ("p", "q", "r")
# |theta| beyond this [rad] is the Euler-angle singularity of the rigid body's kinematics
# (1/cos(theta) > 11.5): operating points there are refused, and a simulation that gets there
# (between output samples too: singularity_excursion) ends with status "singular". 85 deg, a
# documented choice (docs/model.md).
PITCH_LIMIT = 85.0 * np.pi / 180.0
# The four controlled outputs (Eq. 14): the package's one list of channels, in this order
# everywhere (controllers, references, metrics, reports).
CHANNELS = ("z", "phi", "theta", "psi")
OUTPUT_NAMES = CHANNELS
LIFT_NAMES = ("L1", "L2", "L3", "L4")
DISTURBANCE_NAMES = ("d_z", "d_phi", "d_theta", "d_psi")  # m/s^2, rad/s^2 (additive)
OUTPUT_INDEX = tuple(STATE_NAMES.index(n) for n in OUTPUT_NAMES)

# X-configuration sign patterns recovered from the garbled Eqs. 9, 10 and 12 (docs/model.md):
# rotor 1 front-right, 2 front-left, 3 rear-left, 4 rear-right; 1 and 3 spin the same way.
ROLL_SIGNS = np.array([-1.0, 1.0, 1.0, -1.0])
PITCH_SIGNS = np.array([-1.0, -1.0, 1.0, 1.0])
YAW_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])


def _smoothstep5(s):
    """Quintic smoothstep 6s^5 - 15s^4 + 10s^3 on [0, 1], clamped outside (C2)."""
    s = ca.fmin(ca.fmax(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def released_mass(t, p: VehicleParams):
    """Δm(t) [kg]: load released by time t (0 when ``p.release.kind == 'none'``)."""
    r = p.release
    if r.kind == "none":
        return ca.SX(0.0) if isinstance(t, (ca.SX, ca.MX)) else 0.0
    if r.kind == "drop":           # all at once: a step in mass (CVODES restarts there)
        return p.released_mass_max * ca.if_else(t >= r.t_start, 1.0, 0.0)
    return p.released_mass_max * _smoothstep5((t - r.t_start) / (r.t_end - r.t_start))


def current_mass(dm, p: VehicleParams):
    """m = M_total - Δm [kg] (Eq. 1, with M the take-off mass)."""
    return p.total_mass - dm


def centroid_offset(dm, p: VehicleParams):
    """z_a = -z_c Δm / (M_total - Δm) [m] (Eqs. 6-7): the centroid rises as load leaves."""
    return -p.load_centroid_z * dm / (p.total_mass - dm)


def moment_arm(z_a, p: VehicleParams):
    """Effective roll/pitch lever arm [m]: sqrt(l^2 + z_a^2) (paper, Eq. 9) or l (rigid)."""
    if p.arm_model == "paper":
        return ca.sqrt(p.arm ** 2 + z_a ** 2)
    return p.arm + 0.0 * z_a


def mixer_matrix(mass, p: VehicleParams, Ix=None, Iy=None, Iz=None):
    """The input map of Eq. 12: U = Mx @ L, with U1 = sum(L)/m, U2..U4 = moments / inertia.

    U1 [m/s^2], U2 = b1 (roll lift difference)/Ix, U3 = b1 (pitch lift difference)/Iy [1/(m s^2)],
    U4 = b2 (yaw lift difference)/Iz [rad/s^2]. The plant then reads phi'' = arm * U2 + ...
    """
    Ix = p.Ix if Ix is None else Ix
    Iy = p.Iy if Iy is None else Iy
    Iz = p.Iz if Iz is None else Iz
    rows = [ca.DM.ones(1, 4) / mass,
            ca.DM(ROLL_SIGNS).T * (p.lift_coeff / Ix),
            ca.DM(PITCH_SIGNS).T * (p.lift_coeff / Iy),
            ca.DM(YAW_SIGNS).T * (p.yaw_coeff / Iz)]
    return ca.vertcat(*rows)


def mixer_inverse(mass, p: VehicleParams, Ix=None, Iy=None, Iz=None):
    """L = mixer_inverse @ U, in closed form.

    The sign rows of Eq. 12 are mutually orthogonal with norm 2, so the inverse is
    H^T diag(m, Ix/b1, Iy/b1, Iz/b2) / 4 (no numerical factorisation in the graph).
    """
    Ix = p.Ix if Ix is None else Ix
    Iy = p.Iy if Iy is None else Iy
    Iz = p.Iz if Iz is None else Iz
    H = ca.DM(np.vstack([np.ones(4), ROLL_SIGNS, PITCH_SIGNS, YAW_SIGNS]))
    scale = ca.vertcat(mass, Ix / p.lift_coeff, Iy / p.lift_coeff, Iz / p.yaw_coeff)
    return ca.mtimes(H.T, ca.diag(scale)) / 4.0


def state_names(p: "VehicleParams | str") -> tuple[str, ...]:
    """The 12 plant state names of a vehicle (or of a ``kinematics`` name).

    Examples
    --------
    >>> state_names("rigid-body")[9:]
    ('p', 'q', 'r')
    """
    kin = p if isinstance(p, str) else p.kinematics
    return RIGID_BODY_STATE_NAMES if kin == "rigid-body" else STATE_NAMES


def euler_rate_matrix(phi, theta):
    """W(eta) of the Z-Y-X Euler angles: body rates omega = W(eta) eta'.

    p = phi' - sin(theta) psi', q = cos(phi) theta' + sin(phi) cos(theta) psi',
    r = -sin(phi) theta' + cos(phi) cos(theta) psi'. Independent of psi; singular where
    cos(theta) = 0 (det W = cos(theta)).

    Parameters
    ----------
    phi, theta : float or SX
        Roll and pitch [rad].

    Returns
    -------
    SX or DM
        (3, 3) matrix.

    Examples
    --------
    >>> import numpy as np
    >>> W = np.asarray(ca.DM(euler_rate_matrix(0.3, 0.2)))
    >>> Wi = np.asarray(ca.DM(euler_rate_matrix_inverse(0.3, 0.2)))
    >>> bool(np.allclose(W @ Wi, np.eye(3)))
    True
    """
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(1, 0, -sth),
                      ca.horzcat(0, cphi, sphi * cth),
                      ca.horzcat(0, -sphi, cphi * cth))


def euler_rate_matrix_inverse(phi, theta):
    """W(eta)^-1 in closed form: eta' = W^-1 omega (no factorisation in the graph).

    Parameters
    ----------
    phi, theta : float or SX
        Roll and pitch [rad]; |theta| < 90 deg.

    Returns
    -------
    SX or DM
        (3, 3) matrix [[1, s(phi) t(theta), c(phi) t(theta)], [0, c(phi), -s(phi)],
        [0, s(phi) / c(theta), c(phi) / c(theta)]].

    Examples
    --------
    >>> float(ca.DM(euler_rate_matrix_inverse(0.0, 0.0))[1, 1])
    1.0
    """
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, tth = ca.cos(theta), ca.tan(theta)
    return ca.vertcat(ca.horzcat(1, sphi * tth, cphi * tth),
                      ca.horzcat(0, cphi, -sphi),
                      ca.horzcat(0, sphi / cth, cphi / cth))


def body_moments(t, lifts, p: VehicleParams):
    """Rotor moments about the centroid, body axes [N m]: roll and pitch b1 * arm * (signed lift
    sums), yaw b2 * (spin-signed lift sum). The same in both kinematics.

    Parameters
    ----------
    t : float or SX
        Time [s] (the arm depends on the load released so far).
    lifts : array-like or SX (4,)
        Rotor lifts L1..L4 [N].
    p : VehicleParams

    Returns
    -------
    SX (3,)
        Roll, pitch and yaw moments [N m].

    Examples
    --------
    >>> v = VehicleParams()
    >>> [round(float(m), 6) for m in ca.vertsplit(body_moments(0.0, ca.DM([1, 2, 2, 1]), v))]
    [0.3, 0.0, 0.0]
    """
    dm = released_mass(t, p)
    arm = moment_arm(centroid_offset(dm, p), p)
    return ca.vertcat(p.lift_coeff * arm * ca.dot(ca.DM(ROLL_SIGNS), lifts),
                      p.lift_coeff * arm * ca.dot(ca.DM(PITCH_SIGNS), lifts),
                      p.yaw_coeff * ca.dot(ca.DM(YAW_SIGNS), lifts))


def rotation(phi, theta, psi):
    """R_BE = Rz(psi) Ry(theta) Rx(phi) (Eq. 3): body vectors to the world frame."""
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi),
        ca.horzcat(spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi),
        ca.horzcat(-sth, cth * sphi, cth * cphi))


def plant_rhs(t, x, lifts, d, p: VehicleParams, wind=None, force=None, moment=None):
    """Right-hand side of Eq. 13 with the full translational part of Eq. 4.

    ``p.kinematics == "paper"``: the last three states are the Euler rates and obey Eq. 11
    (Euler's equations written in the Euler rates). ``"rigid-body"``: they are the body rates
    omega = (p, q, r), I omega' + omega x I omega = tau + drag, and eta' = W(eta)^-1 omega.
    The moments, the drag coefficients (l k_f, l k_f, k_f on the rates), the disturbances
    (added to the angular accelerations: body accelerations for the rigid body) and the
    translational part are the same in both.

    Parameters
    ----------
    t : SX, time [s] (the load-release profile depends on it)
    x : SX (12,), states in ``state_names(p)`` order, SI units and radians
    lifts : SX (4,), rotor lifts L1..L4 [N]
    d : SX (4,), additive disturbances on z'' and on the three angular accelerations
    wind : SX (3,), optional: the air's velocity [m/s, world frame]; the translational drag
        acts on the velocity relative to the air, -k_f (v - wind), at the centre of pressure
        ``p.pressure_center_z`` above the centre of mass (a moment when that is not 0)
    force : SX (3,), optional: an external force on the centre of mass [N, world frame] (the
        suspended payload's cable)
    moment : SX (3,), optional: an external moment [N m, body frame] added to the roll,
        pitch and yaw moments (the cable's, when its hook is off the centre of mass)
    """
    _, _, _, phi, theta, psi, vx, vy, vz, w1, w2, w3 = ca.vertsplit(x)
    dm = released_mass(t, p)
    m = current_mass(dm, p)
    L = ca.sum1(lifts)
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    kf = p.drag
    # Eq. 4: lift along the body z axis rotated by R_BE (Eq. 3, Z-Y-X Euler angles).
    wx, wy, wz = (0.0, 0.0, 0.0) if wind is None else ca.vertsplit(wind)
    fx, fy, fz = (0.0, 0.0, 0.0) if force is None else ca.vertsplit(force)
    ax = (-kf * (vx - wx) + L * (cpsi * sth * cphi + spsi * sphi) + fx) / m
    ay = (-kf * (vy - wy) + L * (spsi * sth * cphi - cpsi * sphi) + fy) / m
    az = (-kf * (vz - wz) + L * cphi * cth + fz) / m - p.g + d[0]
    # Euler's equations in the rates (w1, w2, w3): the Euler rates in the paper's model
    # (Eqs. 8-11), the body rates of the rigid body.
    roll, pitch, yaw = ca.vertsplit(body_moments(t, lifts, p))
    if wind is not None:
        # The drag at the centre of pressure h above the centre of mass (body z): its moment
        # (0, 0, h) x F_body = (-h F_by, h F_bx, 0), with F_body = R^T F_drag.
        f = -kf * ca.vertcat(vx - wx, vy - wy, vz - wz)
        R = rotation(phi, theta, psi)
        fb = ca.mtimes(R.T, f)
        roll = roll - p.pressure_center_z * fb[1]
        pitch = pitch + p.pressure_center_z * fb[0]
    if moment is not None:
        roll, pitch, yaw = roll + moment[0], pitch + moment[1], yaw + moment[2]
    dw1 = (-p.arm * kf * w1 + roll + (p.Iy - p.Iz) * w2 * w3) / p.Ix + d[1]
    dw2 = (-p.arm * kf * w2 + pitch + (p.Iz - p.Ix) * w1 * w3) / p.Iy + d[2]
    dw3 = (-kf * w3 + yaw + (p.Ix - p.Iy) * w1 * w2) / p.Iz + d[3]
    if p.kinematics == "rigid-body":
        eta_dot = ca.mtimes(euler_rate_matrix_inverse(phi, theta), ca.vertcat(w1, w2, w3))
    else:
        eta_dot = ca.vertcat(w1, w2, w3)
    return ca.vertcat(vx, vy, vz, eta_dot, ax, ay, az, dw1, dw2, dw3)


def singularity_excursion(x, p: VehicleParams):
    """max(0, |theta| - PITCH_LIMIT) [rad] for the rigid body, None for the paper's model.

    Integrated as a quadrature over every output interval, hold and sample, so that a rigid
    body passing the singularity limit between two output samples is caught (the time spent
    beyond it is positive exactly when the limit was crossed).

    Parameters
    ----------
    x : SX (12,)
        Plant state.
    p : VehicleParams

    Returns
    -------
    SX or None

    Examples
    --------
    >>> singularity_excursion(ca.SX.sym("x", 12), VehicleParams()) is None
    True
    """
    if p.kinematics != "rigid-body":
        return None
    return ca.fmax(0.0, ca.fabs(x[4]) - PITCH_LIMIT)


def outputs(x):
    """The controlled outputs [z, phi, theta, psi] of a state vector (Eq. 14)."""
    return ca.vertcat(*[x[i] for i in OUTPUT_INDEX])


def output_rates(x, p: VehicleParams):
    """The true rates [z', phi', theta', psi'] of the outputs of a plant state: the states
    themselves in the paper's model, W(eta)^-1 omega for the rigid body.

    Parameters
    ----------
    x : array-like or SX (12,)
        Plant state in ``state_names(p)`` order.
    p : VehicleParams

    Returns
    -------
    SX or DM (4,)

    Examples
    --------
    >>> x = [0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 1.0, 0]       # roll 0.5 rad, body rate q = 1
    >>> [round(float(v), 4) for v in ca.vertsplit(output_rates(ca.DM(x),
    ...                                           VehicleParams(kinematics="rigid-body")))]
    [0.0, 0.0, 0.8776, 0.4794]
    """
    if p.kinematics == "rigid-body":
        return ca.vertcat(x[8], ca.mtimes(euler_rate_matrix_inverse(x[3], x[4]), x[9:12]))
    return ca.vertcat(x[8], x[9], x[10], x[11])


def plant_function(p: VehicleParams) -> ca.Function:
    """CasADi Function ``plant(t, x[12], L[4], d[4]) -> xdot[12]``.

    Examples
    --------
    >>> f = plant_function(VehicleParams())
    >>> import numpy as np
    >>> xdot = f(0.0, np.zeros(12), hover_lifts(VehicleParams()), np.zeros(4))
    >>> float(np.abs(np.asarray(xdot)).max()) < 1e-12
    True
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 12)
    L = ca.SX.sym("L", 4)
    d = ca.SX.sym("d", 4)
    return ca.Function("plant", [t, x, L, d], [plant_rhs(t, x, L, d, p)],
                       ["t", "x", "L", "d"], ["xdot"])


def hover_lifts(p: VehicleParams, t: float = 0.0) -> np.ndarray:
    """Lifts that hold a level hover: m(t) g / 4 on every rotor [N]."""
    m = current_mass(float(released_mass(t, p)), p)
    return np.full(4, m * p.g / 4.0)
