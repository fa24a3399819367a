import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadadrc.model import dynamics as dyn
from quadadrc.model.params import LoadRelease, VehicleParams

RAMP = VehicleParams(release=LoadRelease(kind="ramp", final_load=0.5, t_start=2.0, t_end=8.0))


@pytest.mark.parametrize("p, t", [(VehicleParams(), 0.0), (RAMP, 0.0), (RAMP, 5.0), (RAMP, 9.0),
                                  (VehicleParams(arm_model="rigid"), 3.0)])
def test_hover_equilibrium(p, t):
    f = dyn.plant_function(p)
    lifts = dyn.hover_lifts(p, t)
    m = p.total_mass - float(dyn.released_mass(t, p))
    np.testing.assert_allclose(lifts, m * p.g / 4)
    xdot = np.asarray(f(t, np.r_[1.0, -2.0, 6.0, np.zeros(9)], lifts, np.zeros(4))).ravel()
    assert np.max(np.abs(xdot)) < 1e-12


def test_released_mass_profile_endpoints_and_monotone():
    t = np.linspace(0, 10, 1001)
    dm = np.array([float(dyn.released_mass(ti, RAMP)) for ti in t])
    assert dm[t <= 2.0].max() == 0.0
    np.testing.assert_allclose(dm[t >= 8.0], 2.5, rtol=0, atol=1e-15)
    assert np.all(np.diff(dm) >= -1e-15)
    # C1 at the ends: the symbolic derivative vanishes at t_start and t_end.
    ts = ca.SX.sym("t")
    d = ca.Function("d", [ts], [ca.jacobian(dyn.released_mass(ts, RAMP), ts)])
    assert abs(float(d(2.0))) < 1e-12 and abs(float(d(8.0))) < 1e-12


@given(dm=st.floats(0.0, 3.0), zc=st.floats(-0.5, 0.5))
@settings(max_examples=200, deadline=None)
def test_centroid_offset_is_mass_weighted_mean(dm, zc):
    # Centroid of (M_total at 0) minus (dm at z_c), computed as a weighted mean of two points.
    p = VehicleParams(load_centroid_z=zc)
    masses = np.array([p.total_mass, -dm])
    heights = np.array([0.0, zc])
    expected = float(masses @ heights / masses.sum())
    assert dyn.centroid_offset(dm, p) == pytest.approx(expected, abs=1e-15)


def test_centroid_rises_when_hanging_load_is_released():
    assert dyn.centroid_offset(2.5, VehicleParams()) > 0.0


def test_moment_arm_readings():
    p, r = VehicleParams(), VehicleParams(arm_model="rigid")
    za = 0.09
    assert float(dyn.moment_arm(za, p)) == pytest.approx(np.hypot(0.15, za))
    assert float(dyn.moment_arm(za, r)) == pytest.approx(0.15)


def test_mixer_is_invertible_and_maps_hover_to_g():
    p = VehicleParams()
    Mx = np.asarray(dyn.mixer_matrix(p.total_mass, p))
    U = Mx @ dyn.hover_lifts(p)
    np.testing.assert_allclose(U, [p.g, 0, 0, 0], atol=1e-12)
    Minv = np.asarray(dyn.mixer_inverse(p.total_mass, p))
    np.testing.assert_allclose(Minv @ Mx, np.eye(4), atol=1e-14)


def test_disturbance_enters_its_channel_only():
    p = VehicleParams()
    f = dyn.plant_function(p)
    base = np.asarray(f(0, np.zeros(12), dyn.hover_lifts(p), np.zeros(4))).ravel()
    for k, idx in enumerate((8, 9, 10, 11)):
        d = np.zeros(4)
        d[k] = 1.5
        diff = np.asarray(f(0, np.zeros(12), dyn.hover_lifts(p), d)).ravel() - base
        expected = np.zeros(12)
        expected[idx] = 1.5
        np.testing.assert_allclose(diff, expected, atol=1e-14)
