"""Independent Newton-Euler derivation of the variable-mass quadrotor, in SymPy.

A second derivation of the plant, built only from first principles: elementary rotation
matrices, rotor position vectors, cross products and the Euler equations of a rigid body.
It does not use the CasADi model (no casadi import, no shared formulas); the test
tests/test_model_sympy.py compares the two numerically. Conventions: world frame E with z up
and gravity (0, 0, -g); body frame B; R (B -> E) = Rz(psi) Ry(theta) Rx(phi); states, lifts
and disturbances in the order of quadadrc.model.dynamics."""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
import sympy as sp

from ..validation import InputError
from .params import VehicleParams

__all__ = [
    "PlantSymbols", "rot_x", "rot_y", "rot_z", "rotation_body_to_world",
    "rotor_positions", "SPIN_SIGNS", "released_mass_expr", "body_rates_from_rotation",
    "derive", "rhs_numeric",
]

# Rotor spin signs s_i of the yaw reaction torque yaw_coeff * s_i * L_i (rotors 1 and 3 alike).
SPIN_SIGNS = (1, -1, 1, -1)


class PlantSymbols(NamedTuple):
    """The free symbols of the derived right-hand side.

    Attributes
    ----------
    t : sympy.Symbol
        Time [s].
    x : sympy.Matrix
        (12, 1) states x, y, z, phi, theta, psi, vx, vy, vz and the three rates:
        phi_dot, theta_dot, psi_dot (paper) or the body rates p, q, r (rigid body).
    L : sympy.Matrix
        (4, 1) rotor lifts L1..L4 [N].
    d : sympy.Matrix
        (4, 1) additive disturbances d_z, d_phi, d_theta, d_psi [m/s^2, rad/s^2].
    """

    t: sp.Symbol
    x: sp.Matrix
    L: sp.Matrix
    d: sp.Matrix


def rot_x(a) -> sp.Matrix:
    """Elementary rotation about x by angle ``a``.

    Parameters
    ----------
    a : sympy expression
        Angle [rad].

    Returns
    -------
    sympy.Matrix
        (3, 3) proper rotation matrix.

    Examples
    --------
    >>> rot_x(0) == sp.eye(3)
    True
    """
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a) -> sp.Matrix:
    """Elementary rotation about y by angle ``a``.

    Parameters
    ----------
    a : sympy expression
        Angle [rad].

    Returns
    -------
    sympy.Matrix
        (3, 3) proper rotation matrix.

    Examples
    --------
    >>> rot_y(sp.pi / 2) * sp.Matrix([0, 0, 1])
    Matrix([
    [1],
    [0],
    [0]])
    """
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a) -> sp.Matrix:
    """Elementary rotation about z by angle ``a``.

    Parameters
    ----------
    a : sympy expression
        Angle [rad].

    Returns
    -------
    sympy.Matrix
        (3, 3) proper rotation matrix.

    Examples
    --------
    >>> rot_z(sp.pi / 2) * sp.Matrix([1, 0, 0])
    Matrix([
    [0],
    [1],
    [0]])
    """
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation_body_to_world(phi, theta, psi) -> sp.Matrix:
    """Z-Y-X Euler rotation from body B to world E: R = Rz(psi) Ry(theta) Rx(phi).

    Parameters
    ----------
    phi, theta, psi : sympy expressions
        Roll, pitch and yaw [rad].

    Returns
    -------
    sympy.Matrix
        (3, 3) matrix mapping body-frame components to world-frame components.

    Examples
    --------
    >>> R = rotation_body_to_world(*sp.symbols("phi theta psi"))
    >>> sp.simplify(R.T * R) == sp.eye(3)
    True
    """
    return rot_z(psi) * rot_y(theta) * rot_x(phi)


def rotor_positions(arm, z_a) -> list[sp.Matrix]:
    """Rotor hub positions relative to the current centroid, body frame.

    Rotor 1 (+l, -l), 2 (+l, +l), 3 (-l, +l), 4 (-l, -l) in the rotor plane; the centroid sits
    ``z_a`` above the geometric centre, so every hub is at body height ``-z_a`` from it.

    Parameters
    ----------
    arm : sympy expression
        Half the rotor spacing l [m] along body x and y.
    z_a : sympy expression
        Centroid offset [m] (positive: centroid above the rotor plane's centre).

    Returns
    -------
    list of sympy.Matrix
        Four (3, 1) position vectors r_1..r_4 [m].

    Examples
    --------
    >>> rotor_positions(1, 0)[0].T
    Matrix([[1, -1, 0]])
    """
    xy = ((1, -1), (1, 1), (-1, 1), (-1, -1))
    return [sp.Matrix([sx * arm, sy * arm, -z_a]) for sx, sy in xy]


def released_mass_expr(t, p: VehicleParams):
    """Released load Δm(t) [kg] as a SymPy expression in ``t``.

    ``0`` for ``release.kind == 'none'``; for ``'ramp'``
    ``(load_mass - final_load) * S(s)`` with ``S(s) = 6 s^5 - 15 s^4 + 10 s^3`` and
    ``s = clamp((t - t_start) / (t_end - t_start), 0, 1)`` (a Piecewise).

    Parameters
    ----------
    t : sympy.Symbol or number
        Time [s].
    p : VehicleParams
        Vehicle and release parameters.

    Returns
    -------
    sympy expression
        Δm(t) [kg].

    Examples
    --------
    >>> from quadadrc.model.params import LoadRelease, VehicleParams
    >>> p = VehicleParams(release=LoadRelease(kind="ramp", final_load=0.5, t_start=2, t_end=8))
    >>> float(released_mass_expr(sp.Float(5.0), p))
    1.25
    """
    r = p.release
    if r.kind == "none":
        return sp.Integer(0)
    tau = (t - sp.Float(r.t_start)) / (sp.Float(r.t_end) - sp.Float(r.t_start))
    s = sp.Piecewise((0, tau < 0), (1, tau > 1), (tau, True))
    smooth = 6 * s ** 5 - 15 * s ** 4 + 10 * s ** 3
    return (sp.Float(p.load_mass) - sp.Float(r.final_load)) * smooth


def body_rates_from_rotation(phi, theta, psi, eta_dot) -> sp.Matrix:
    """Body rates omega of the Z-Y-X Euler angles moving at ``eta_dot``, from the rotation
    matrix alone: the skew matrix R^T R' = [omega]_x, with R' the chain rule along eta'.

    Parameters
    ----------
    phi, theta, psi : sympy.Symbol
        Roll, pitch and yaw [rad] (symbols: R is differentiated with respect to them).
    eta_dot : sequence of three sympy expressions
        Their rates [rad/s].

    Returns
    -------
    sympy.Matrix
        (3, 1) body rates (p, q, r) [rad/s], linear in ``eta_dot``.

    Examples
    --------
    >>> a, b, c, da, db, dc = sp.symbols("a b c da db dc")
    >>> w = body_rates_from_rotation(a, b, c, (da, db, dc))
    >>> sp.simplify(w.subs({a: 0, b: 0})).T          # level: the body rates are eta'
    Matrix([[da, db, dc]])
    """
    R = rotation_body_to_world(phi, theta, psi)
    R_dot = sum((sp.diff(R, a) * ad for a, ad in zip((phi, theta, psi), eta_dot, strict=True)),
                sp.zeros(3, 3))
    S = R.T * R_dot             # exact as is: the tests compare numbers, not forms
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


def derive(params: VehicleParams, arm_model: str | None = None,
           kinematics: str | None = None) -> tuple[PlantSymbols, sp.Matrix]:
    """Derive the 12-state right-hand side xdot = f(t, x, L, d) from Newton-Euler.

    Translation (world frame, variable mass, the load leaves with the vehicle's velocity so it
    carries no thrust term): ``m a = R (0, 0, sum L) + (0, 0, -m g) - drag v``, plus ``d_z`` on
    z''. Rotation (body frame, Euler rates standing in for body rates w, as in the paper):
    ``I w' + w x (I w) = M_lift + M_yaw + M_drag`` with ``M_lift = b1 * sum_i r_i x (0, 0, L_i)``
    about the centroid; ``arm_model='paper'`` scales its x and y parts by sqrt(l^2 + z_a^2)/l.

    ``kinematics='rigid-body'``: w are the body rates (p, q, r) and the Euler angles follow
    eta' = W(eta)^-1 w, with W read off R^T R' (:func:`body_rates_from_rotation`) and inverted
    by sympy, not taken from a closed form.

    Parameters
    ----------
    params : VehicleParams
        Vehicle parameters; their numbers are substituted into the expressions.
    arm_model : {'paper', 'rigid'}, optional
        Overrides ``params.arm_model`` when given.
    kinematics : {'paper', 'rigid-body'}, optional
        Overrides ``params.kinematics`` when given.

    Returns
    -------
    symbols : PlantSymbols
        The symbols (t, x, L, d) the expression depends on.
    xdot : sympy.Matrix
        (12, 1) time derivative of the state.

    Examples
    --------
    >>> syms, f = derive(VehicleParams(), "rigid")
    >>> f.shape
    (12, 1)
    """
    p = params
    arm_model = p.arm_model if arm_model is None else arm_model
    kinematics = p.kinematics if kinematics is None else kinematics
    if arm_model not in ("paper", "rigid"):
        raise InputError(f"arm_model = {arm_model!r} is not known; allowed 'paper', 'rigid'")
    if kinematics not in ("paper", "rigid-body"):
        raise InputError(f"kinematics = {kinematics!r} is not known; allowed 'paper', "
                         "'rigid-body'")

    t = sp.Symbol("t", real=True)
    rate_names = ("p", "q", "r") if kinematics == "rigid-body" else \
        ("phi_dot", "theta_dot", "psi_dot")
    names = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz") + rate_names
    x = sp.Matrix(sp.symbols(names, real=True))
    L = sp.Matrix(sp.symbols("L1:5", real=True))
    d = sp.Matrix(sp.symbols("d_z d_phi d_theta d_psi", real=True))
    phi, theta, psi = x[3], x[4], x[5]
    v = x[6:9, 0]
    w = x[9:12, 0]

    # Symbolic parameters first, numbers substituted at the end.
    arm, drag, g, b1, b2, zc, M = sp.symbols("l k_f g b_1 b_2 z_c M_total", positive=True)
    Ix, Iy, Iz = sp.symbols("I_x I_y I_z", positive=True)
    dm_sym = sp.Symbol("Delta_m", real=True)

    m = M - dm_sym
    z_a = -zc * dm_sym / (M - dm_sym)

    # --- Newton: translation in E.
    R = rotation_body_to_world(phi, theta, psi)
    thrust_body = sp.Matrix([0, 0, sum(L)])
    gravity = sp.Matrix([0, 0, -m * g])
    force = R * thrust_body + gravity - drag * v
    acc = force / m + sp.Matrix([0, 0, d[0]])

    # --- Euler: rotation in B.
    F = [sp.Matrix([0, 0, Li]) for Li in L]
    r = rotor_positions(arm, z_a)
    M_lift = b1 * sum((ri.cross(Fi) for ri, Fi in zip(r, F, strict=True)), sp.zeros(3, 1))
    if arm_model == "paper":
        scale = sp.sqrt(arm ** 2 + z_a ** 2) / arm
        M_lift = sp.Matrix([M_lift[0] * scale, M_lift[1] * scale, M_lift[2]])
    M_yaw = sp.Matrix([0, 0, b2 * sum(si * Li for si, Li in zip(SPIN_SIGNS, L, strict=True))])
    M_drag = sp.Matrix([-arm * drag * w[0], -arm * drag * w[1], -drag * w[2]])
    J = sp.diag(Ix, Iy, Iz)
    w_dot = J.inv() * (M_lift + M_yaw + M_drag - w.cross(J * w)) + sp.Matrix(d[1:4])

    if kinematics == "rigid-body":
        eta_dot = sp.Matrix(sp.symbols("phi_dot theta_dot psi_dot", real=True))
        omega = body_rates_from_rotation(phi, theta, psi, eta_dot)
        W = omega.jacobian(eta_dot)          # omega = W eta' (linear in eta')
        angles_dot = W.LUsolve(w)
    else:
        angles_dot = w
    xdot = sp.Matrix.vstack(v, angles_dot, acc, w_dot)

    values = {arm: p.arm, drag: p.drag, g: p.g, b1: p.lift_coeff, b2: p.yaw_coeff,
              zc: p.load_centroid_z, M: p.total_mass, Ix: p.Ix, Iy: p.Iy, Iz: p.Iz}
    values = {k: sp.Float(val, 17) for k, val in values.items()}
    xdot = xdot.subs(values).subs(dm_sym, released_mass_expr(t, p))
    return PlantSymbols(t, x, L, d), xdot


def rhs_numeric(params: VehicleParams) -> Callable[[float, np.ndarray, np.ndarray, np.ndarray],
                                                   np.ndarray]:
    """Lambdify :func:`derive` into a NumPy function ``f(t, x, L, d) -> xdot``.

    Parameters
    ----------
    params : VehicleParams
        Vehicle parameters (``params.arm_model`` selects the arm model).

    Returns
    -------
    callable
        ``f(t, x, L, d)`` with ``t`` a float, ``x`` (12,), ``L`` (4,), ``d`` (4,) array-likes,
        returning a float ``np.ndarray`` of shape (12,).

    Examples
    --------
    >>> f = rhs_numeric(VehicleParams())
    >>> p = VehicleParams()
    >>> xd = f(0.0, np.zeros(12), np.full(4, p.total_mass * p.g / 4), np.zeros(4))
    >>> bool(np.abs(xd).max() < 1e-12)
    True
    """
    syms, xdot = derive(params)
    args = [syms.t, *syms.x, *syms.L, *syms.d]
    fn = sp.lambdify(args, list(xdot), modules="numpy")

    def f(t, x, L, d) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(12)
        L = np.asarray(L, dtype=float).reshape(4)
        d = np.asarray(d, dtype=float).reshape(4)
        out = fn(float(t), *x, *L, *d)
        return np.array([float(v) for v in out], dtype=float)

    return f
