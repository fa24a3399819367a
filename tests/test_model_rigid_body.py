# The rigid-body kinematics (VehicleParams(kinematics="rigid-body")) against an independent sympy
# derivation (omega read off R^T R'), against the conservation laws of a free rigid body, and
# against the paper's model where the two must agree (hover).

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from quadadrc.model import dynamics as dyn
from quadadrc.model.newton_euler_sympy import rhs_numeric, rotation_body_to_world
from quadadrc.model.params import LoadRelease, VehicleParams

RAMP = LoadRelease(kind="ramp", final_load=0.5, t_start=2, t_end=8)
VARIANTS = {
    "none-paper-arm": VehicleParams(kinematics="rigid-body"),
    "none-rigid-arm": VehicleParams(kinematics="rigid-body", arm_model="rigid"),
    "ramp-paper-arm": VehicleParams(kinematics="rigid-body", release=RAMP),
    "ramp-rigid-arm": VehicleParams(kinematics="rigid-body", release=RAMP, arm_model="rigid"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_sympy_rigid_body_matches_casadi(name):
    p = VARIANTS[name]
    f_ca, f_sp = dyn.plant_function(p), rhs_numeric(p)
    rng = np.random.default_rng(77 + sorted(VARIANTS).index(name))
    for k in range(250):
        x = np.zeros(12)
        x[0:3] = rng.uniform(-50, 50, 3)
        x[3:6] = rng.uniform(-1.2, 1.2, 3)      # |theta| < 69 deg: away from the singularity
        x[6:9] = rng.uniform(-10, 10, 3)
        x[9:12] = rng.uniform(-5, 5, 3)          # body rates p, q, r [rad/s]
        L, d, t = rng.uniform(0, 60, 4), rng.uniform(-3, 3, 4), rng.uniform(0, 10)
        np.testing.assert_allclose(f_sp(t, x, L, d), np.asarray(f_ca(t, x, L, d)).ravel(),
                                   rtol=1e-10, atol=1e-10, err_msg=f"{name} sample {k}")


def test_rigid_body_states_are_body_rates():
    assert dyn.state_names(VehicleParams(kinematics="rigid-body"))[9:] == ("p", "q", "r")
    assert dyn.state_names(VehicleParams())[9:] == ("phi_dot", "theta_dot", "psi_dot")
    # With attitude and body rates, the Euler rates are W^-1 omega, not omega.
    p = VehicleParams(kinematics="rigid-body")
    x = np.r_[0, 0, 6, 0.4, 0.3, 0.2, 0, 0, 0, 0.5, -0.2, 0.7]
    xdot = np.asarray(dyn.plant_function(p)(0, x, dyn.hover_lifts(p), np.zeros(4))).ravel()
    W = np.asarray(ca.DM(dyn.euler_rate_matrix(0.4, 0.3)))
    np.testing.assert_allclose(W @ xdot[3:6], x[9:12], rtol=1e-13)
    assert np.abs(xdot[3:6] - x[9:12]).max() > 0.05


def _free_motion(kinematics: str, omega0, t_final: float = 5.0, n: int = 101):
    """Torque-free rotation: drag off, rotors off, no disturbance (the vehicle falls freely;
    translation does not enter the rotation). CVODES at rtol 1e-12."""
    p = VehicleParams(kinematics=kinematics, drag=0.0)
    f = dyn.plant_function(p)
    x = ca.SX.sym("x", 12)
    grid = np.linspace(0, t_final, n)
    F = ca.integrator("free", "cvodes", {"x": x, "ode": f(0, x, ca.DM.zeros(4), ca.DM.zeros(4))},
                      0.0, grid[1:], {"reltol": 1e-12, "abstol": 1e-14, "max_num_steps": 10**6})
    x0 = np.r_[0, 0, 6, 0.3, -0.2, 0.5, 0, 0, 0, omega0]
    X = np.hstack([x0[:, None], np.asarray(F(x0=x0)["xf"])]).T
    return p, X


def _momentum_energy(p, X, rates_are_body: bool):
    J = np.diag([p.Ix, p.Iy, p.Iz])
    H, E = [], []
    for x in X:
        R = np.array(rotation_body_to_world(*x[3:6]).evalf(), dtype=float)
        w = x[9:12] if rates_are_body else \
            np.asarray(ca.DM(dyn.euler_rate_matrix(x[3], x[4]))).dot(x[9:12])
        H.append(R @ J @ w)
        E.append(0.5 * w @ J @ w)
    return np.array(H), np.array(E)


def test_free_rigid_body_conserves_world_momentum_and_energy():
    omega0 = np.array([0.3, 0.2, 2.0])     # rad/s: spin with nutation, |theta| stays < 40 deg
    p, X = _free_motion("rigid-body", omega0)
    assert np.abs(X[:, 4]).max() < np.radians(60)
    H, E = _momentum_energy(p, X, rates_are_body=True)
    assert np.abs(H - H[0]).max() / np.linalg.norm(H[0]) < 1e-9
    assert np.abs(E - E[0]).max() / E[0] < 1e-9
    # the motion is not trivial: the attitude and the body rates really move
    assert np.ptp(X[:, 3]) > 0.3 and np.ptp(X[:, 9]) > 0.1


def test_paper_model_does_not_conserve_them():
    """The same check fails for the paper's kinematics (Euler rates used as body rates): the
    conservation test above can tell the two apart."""
    p, X = _free_motion("paper", np.array([0.3, 0.2, 2.0]))
    H, _ = _momentum_energy(p, X, rates_are_body=False)
    assert np.abs(H - H[0]).max() / np.linalg.norm(H[0]) > 1e-3


@pytest.mark.parametrize("controller", ["ladrc", "dsadrc", "bp-ladrc", "bp-aladrc",
                                        "bp-aladrc-nomass"])
@pytest.mark.parametrize("allocation", ["paper", "decoupled"])
def test_both_models_linearise_alike_at_hover(controller, allocation):
    """At hover W(0) = I and the rates are zero: the two models' closed loops have the same
    Jacobians (state names aside)."""
    from quadadrc.analysis.linear import linear_model
    a = linear_model(controller, "hover", kinematics="paper", allocation=allocation).sys
    b = linear_model(controller, "hover", kinematics="rigid-body", allocation=allocation).sys
    for M, N in ((a.A, b.A), (a.B, b.B), (a.C, b.C), (a.D, b.D)):
        np.testing.assert_allclose(M, N, rtol=0, atol=1e-12 * max(1.0, np.abs(M).max()))
    assert "p" in b.state_labels and "phi_dot" in a.state_labels


def test_kinematics_is_validated():
    with pytest.raises(ValueError, match="kinematics = 'rigid' is not known; allowed: "
                                         "'paper', 'rigid-body'"):
        VehicleParams(kinematics="rigid")
