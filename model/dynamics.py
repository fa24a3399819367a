# Variable-mass 6-DOF quadrotor dynamics (paper Eqs. 1-13) as CasADi SX expressions.
#
# This is the single symbolic plant: the simulator, the linearisation and the Lyapunov checks
# all evaluate these expressions. Every reading of a garbled equation is written in
# docs/model.md with its equation number.

from __future__ import annotations

import casadi as ca
import numpy as np

from .params import VehicleParams

__all__ = [
    "STATE_NAMES", "OUTPUT_NAMES", "LIFT_NAMES", "DISTURBANCE_NAMES",
    "ROLL_SIGNS", "PITCH_SIGNS", "YAW_SIGNS",
    "released_mass", "current_mass", "centroid_offset", "moment_arm",
    "mixer_matrix", "mixer_inverse", "plant_rhs", "plant_function", "outputs", "hover_lifts",
]

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi",
               "vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot")
OUTPUT_NAMES = ("z", "phi", "theta", "psi")          # the four controlled outputs (Eq. 14)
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


def plant_rhs(t, x, lifts, d, p: VehicleParams):
    """Right-hand side of Eq. 13 with the full translational part of Eq. 4.

    Parameters
    ----------
    t : SX, time [s] (the load-release profile depends on it)
    x : SX (12,), states in ``STATE_NAMES`` order, SI units and radians
    lifts : SX (4,), rotor lifts L1..L4 [N]
    d : SX (4,), additive disturbances on z'', phi'', theta'', psi''
    """
    _, _, _, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi = ca.vertsplit(x)
    dm = released_mass(t, p)
    m = current_mass(dm, p)
    arm = moment_arm(centroid_offset(dm, p), p)
    L = ca.sum1(lifts)
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    kf = p.drag
    # Eq. 4: lift along the body z axis rotated by R_BE (Eq. 3, Z-Y-X Euler angles).
    ax = (-kf * vx + L * (cpsi * sth * cphi + spsi * sphi)) / m
    ay = (-kf * vy + L * (spsi * sth * cphi - cpsi * sphi)) / m
    az = (-kf * vz + L * cphi * cth) / m - p.g + d[0]
    # Eqs. 8-11: Euler rates stand in for the body rates, as in the paper.
    roll = p.lift_coeff * arm * ca.dot(ca.DM(ROLL_SIGNS), lifts)
    pitch = p.lift_coeff * arm * ca.dot(ca.DM(PITCH_SIGNS), lifts)
    yaw = p.yaw_coeff * ca.dot(ca.DM(YAW_SIGNS), lifts)
    ddphi = (-p.arm * kf * dphi + roll + (p.Iy - p.Iz) * dtheta * dpsi) / p.Ix + d[1]
    ddtheta = (-p.arm * kf * dtheta + pitch + (p.Iz - p.Ix) * dphi * dpsi) / p.Iy + d[2]
    ddpsi = (-kf * dpsi + yaw + (p.Ix - p.Iy) * dphi * dtheta) / p.Iz + d[3]
    return ca.vertcat(vx, vy, vz, dphi, dtheta, dpsi, ax, ay, az, ddphi, ddtheta, ddpsi)


def outputs(x):
    """The controlled outputs [z, phi, theta, psi] of a state vector (Eq. 14)."""
    return ca.vertcat(*[x[i] for i in OUTPUT_INDEX])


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
