# Cross-check of the CasADi plant (model/dynamics.py) against the independent SymPy
# Newton-Euler derivation (model/newton_euler_sympy.py), plus physical sanity checks of the
# SymPy model itself (hover equilibrium, pure roll input).

from __future__ import annotations

import numpy as np
import pytest

from quadadrc.model.dynamics import STATE_NAMES, plant_function
from quadadrc.model.newton_euler_sympy import derive, released_mass_expr, rhs_numeric
from quadadrc.model.params import LoadRelease, VehicleParams

N_SAMPLES = 250
RAMP = LoadRelease(kind="ramp", final_load=0.5, t_start=2, t_end=8)

CASES = {
    "none-paper": VehicleParams(arm_model="paper"),
    "none-rigid": VehicleParams(arm_model="rigid"),
    "ramp-paper": VehicleParams(release=RAMP, arm_model="paper"),
    "ramp-rigid": VehicleParams(release=RAMP, arm_model="rigid"),
}


def _samples(seed: int, n: int = N_SAMPLES):
    """Seeded random (t, x, L, d) within the brief's ranges."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = np.zeros(12)
        x[0:3] = rng.uniform(-50.0, 50.0, 3)      # positions (do not enter the rhs)
        x[3:6] = rng.uniform(-1.2, 1.2, 3)        # angles [rad]
        x[6:9] = rng.uniform(-10.0, 10.0, 3)      # velocities [m/s]
        x[9:12] = rng.uniform(-5.0, 5.0, 3)       # rates [rad/s]
        L = rng.uniform(0.0, 60.0, 4)
        d = rng.uniform(-3.0, 3.0, 4)
        t = rng.uniform(0.0, 10.0)
        yield t, x, L, d


@pytest.mark.parametrize("name", sorted(CASES))
def test_sympy_matches_casadi(name):
    p = CASES[name]
    f_ca = plant_function(p)
    f_sp = rhs_numeric(p)
    for k, (t, x, L, d) in enumerate(_samples(seed=1234 + sorted(CASES).index(name))):
        ref = np.asarray(f_ca(t, x, L, d)).ravel()
        got = f_sp(t, x, L, d)
        bad = ~np.isclose(got, ref, rtol=1e-10, atol=1e-10)
        msg = (f"{name} sample {k}: t={t!r} x={x.tolist()} L={L.tolist()} d={d.tolist()}; "
               "disagreeing xdot components: "
               + ", ".join(f"d{STATE_NAMES[i]}/dt sympy={got[i]!r} casadi={ref[i]!r}"
                           for i in np.flatnonzero(bad)))
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10, err_msg=msg)


def test_arm_models_differ_during_ramp():
    """The two arm models must give different roll/pitch accelerations once load is released
    (otherwise the comparison above would not exercise the 'paper' scaling)."""
    f_paper = rhs_numeric(CASES["ramp-paper"])
    f_rigid = rhs_numeric(CASES["ramp-rigid"])
    x = np.zeros(12)
    L = np.array([10.0, 20.0, 25.0, 12.0])
    a, b = f_paper(6.0, x, L, np.zeros(4)), f_rigid(6.0, x, L, np.zeros(4))
    assert abs(a[9] - b[9]) > 1e-6 and abs(a[10] - b[10]) > 1e-6
    np.testing.assert_allclose(a[:9], b[:9], rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(a[11], b[11], rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("t", [0.0, 3.0, 5.0, 9.0])
def test_hover_is_equilibrium(name, t):
    p = CASES[name]
    m = p.total_mass - float(released_mass_expr(t, p))
    xdot = rhs_numeric(p)(t, np.zeros(12), np.full(4, m * p.g / 4.0), np.zeros(4))
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(CASES))
def test_pure_roll_difference_gives_only_phi_ddot(name):
    """Rotors 2, 3 (+y side) up by delta, 1, 4 (-y side) down: a positive roll moment only."""
    p = CASES[name]
    t = 5.0
    m = p.total_mass - float(released_mass_expr(t, p))
    delta = 1.5
    L = m * p.g / 4.0 + delta * np.array([-1.0, 1.0, 1.0, -1.0])
    xdot = rhs_numeric(p)(t, np.zeros(12), L, np.zeros(4))
    i_phi, i_theta, i_psi = (STATE_NAMES.index(n) for n in ("phi_dot", "theta_dot", "psi_dot"))
    assert xdot[i_phi] > 0.0
    others = np.delete(xdot, i_phi)
    np.testing.assert_allclose(others, 0.0, atol=1e-12)
    # Rigid arm: phi'' = b1 * 4 * l * delta / Ix exactly.
    if p.arm_model == "rigid":
        np.testing.assert_allclose(xdot[i_phi], p.lift_coeff * 4 * p.arm * delta / p.Ix,
                                   rtol=1e-12)
    assert xdot[i_theta] == pytest.approx(0.0, abs=1e-12)
    assert xdot[i_psi] == pytest.approx(0.0, abs=1e-12)


def test_derive_returns_symbols_and_expression():
    syms, xdot = derive(VehicleParams(release=RAMP), arm_model="paper")
    assert xdot.shape == (12, 1)
    free = xdot.free_symbols
    assert free <= {syms.t, *syms.x, *syms.L, *syms.d}
    assert syms.t in free                       # the ramp makes the plant time-varying
    assert not ({syms.x[0], syms.x[1], syms.x[2]} & free)   # position does not enter
