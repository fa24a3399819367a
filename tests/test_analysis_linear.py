import math

import control
import numpy as np
import pytest
import sympy as sp

from quadadrc.analysis import ladrc_sympy as ls
from quadadrc.analysis.linear import (
    OperatingPoint,
    analyse_channel,
    linear_model,
    linearize,
    loop_transfer,
    operating_point,
    plant_transfer,
    stable_gain_band,
)
from quadadrc.controllers import CHANNELS
from quadadrc.model.params import VehicleParams


@pytest.fixture(scope="module")
def hover():
    return linear_model("ladrc", "hover")


def test_linearize_returns_named_statespace(hover):
    sys = linearize("ladrc", "hover")
    assert isinstance(sys, control.StateSpace)
    assert "z3_phi" in sys.state_labels and "x" not in sys.state_labels
    assert list(sys.input_labels[:4]) == ["r_z", "r_phi", "r_theta", "r_psi"]
    assert list(sys.output_labels[:4]) == list(CHANNELS)
    assert hover.trim.residual < 1e-10


def test_trim_at_case1_final_holds_the_tilted_vehicle():
    lm = linear_model("ladrc", "case1-final")
    assert lm.trim.residual < 1e-9
    x = dict(zip(lm.closed_loop.state_names, lm.trim.x, strict=True))
    assert x["phi"] == pytest.approx(math.radians(45)) and x["vz"] == pytest.approx(0, abs=1e-12)
    # The observer's disturbance estimate holds gravity: z3 = -g at the trim.
    assert x["z3_z"] == pytest.approx(-9.8, rel=1e-9)


def test_closed_loop_poles_are_analytic_without_drag():
    lm = linear_model("ladrc", "hover", vehicle=VehicleParams(drag=0.0))
    for ch in CHANNELS:
        a = analyse_channel(lm, ch)
        poles = np.array([complex(*p) for p in a.closed_loop_poles])
        np.testing.assert_allclose(np.poly(poles).real,
                                   np.poly([-a.w0] * 3 + [-a.wc] * 2), rtol=1e-7)
        assert a.b == pytest.approx(a.b0, rel=1e-12)


def test_plant_is_b_over_s_s_plus_a(hover):
    v = VehicleParams()
    expected_a = {"z": v.drag / v.total_mass, "phi": v.arm * v.drag / v.Ix,
                  "theta": v.arm * v.drag / v.Iy, "psi": v.drag / v.Iz}
    # Eq. 14's input gains in the U units of Eq. 12 (tilt compensation, mass value = mass):
    # U2 = b1 (lift difference) / Ix already carries b1, and the roll moment is b1 arm (lift
    # difference), so phi'' = arm U2
    expected_b = {"z": 1.0, "phi": v.arm, "theta": v.arm, "psi": 1.0}
    for ch in CHANNELS:
        a = analyse_channel(hover, ch)
        np.testing.assert_allclose(a.plant_den, [1.0, expected_a[ch], 0.0], atol=1e-12)
        np.testing.assert_allclose(a.plant_num, [expected_b[ch]], rtol=1e-12)


def test_load_mass_shows_as_an_altitude_gain_error():
    lm = linear_model("ladrc", "hover", load_mass=0.0, mass=8.0)
    a = analyse_channel(lm, "z")
    assert a.b == pytest.approx(8.0 / 5.0, rel=1e-12)
    lo, hi = a.b_ratio_stable_band
    base = analyse_channel(linear_model("ladrc", "hover"), "z").b_ratio_stable_band
    assert lo == pytest.approx(base[0], rel=0.05) and hi == pytest.approx(base[1], rel=0.05)


def test_sympy_closed_form_characteristic_polynomial():
    tf = ls.ladrc_channel()
    S = ls.SYMBOLS
    nominal = sp.factor(tf["charpoly"].subs({S["b"]: S["b0"], S["a"]: 0}))
    assert sp.simplify(nominal - (S["s"] + S["w0"]) ** 3 * (S["s"] + S["wc"]) ** 2) == 0


@pytest.mark.parametrize("ch", ["z", "phi", "psi"])
def test_loop_matches_the_sympy_transfer_function(hover, ch):
    # Independent path: sympy's C(s) P(s) against the loop cut out of the CasADi Jacobians.
    a = analyse_channel(hover, ch)
    Ls = ls.numeric("L", w0=a.w0, wc=a.wc, b0=a.b0, b=a.b, a=a.plant_den[1])
    L = loop_transfer(hover, ch)
    w = np.logspace(-1, 3, 25)
    np.testing.assert_allclose(L(1j * w), Ls(1j * w), rtol=1e-9)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(Ls)
    assert a.gain_margin == pytest.approx(gm, rel=1e-6)
    assert a.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert a.gain_crossover_rad_s == pytest.approx(wgc, rel=1e-6)
    assert a.ms == pytest.approx(1 / sm, rel=1e-6)


def test_b_ratio_band_endpoints_are_where_the_poles_cross():
    # Independent check: change the true input gain in the model itself (the roll arm, and
    # the true mass for altitude; no drag so nothing else moves), rebuild and re-linearise.
    base = VehicleParams(drag=0.0)
    lm = linear_model("ladrc", "hover", vehicle=base)
    tunings = {ch: lm.closed_loop.controller.tuning(ch) for ch in CHANNELS}

    def max_real(k, ch):
        if ch == "phi":
            v = base.with_overrides(arm=base.arm * k)
        else:   # altitude: b/b0 = m_ctrl / m, so the true mass is m_ctrl / k
            m = base.total_mass / k
            v = base.with_overrides(vehicle_mass=m, load_mass=0.0, max_load=0.0,
                                    lift_max=max(base.lift_max, m * base.g))
        m = linear_model("ladrc", "hover", vehicle=v, mass=base.total_mass, **tunings)
        return np.linalg.eigvals(m.sys.A).real.max()

    for ch in ("phi", "z"):
        lo, hi = stable_gain_band(loop_transfer(lm, ch))
        for k, sign in ((lo, -1), (hi, +1)):
            if k is None:
                continue
            inside, outside = k * (1 - 0.02 * sign), k * (1 + 0.02 * sign)
            assert max_real(inside, ch) < 0 < max_real(outside, ch), (ch, k)


def test_phase_margin_falls_with_gain_error(hover):
    L = loop_transfer(hover, "phi")
    pms = [control.stability_margins(k * L)[1] for k in (0.5, 1.0, 2.0)]
    assert pms[1] > 0 and pms[2] < pms[1]


def test_operating_point_validation():
    with pytest.raises(ValueError, match="op = 'moon'"):
        operating_point("moon")
    with pytest.raises(ValueError, match="op.phi"):
        OperatingPoint("bad", phi=2.0)


def test_adaptive_and_dsadrc_linearise_with_small_residual():
    for name in ("dsadrc", "bp-aladrc"):
        lm = linear_model(name, "case1-final")
        assert lm.trim.residual < 1e-9
        assert np.linalg.eigvals(lm.sys.A).real.max() < 1e-9   # marginal at most


@pytest.mark.parametrize("ch", ["z", "theta"])
def test_controller_alone_times_plant_is_the_loop(hover, ch):
    from quadadrc.analysis.linear import controller_transfer
    C = controller_transfer(hover, ch)
    P = plant_transfer(hover, ch)
    L = loop_transfer(hover, ch)
    w = np.logspace(-1, 3, 20)
    np.testing.assert_allclose(C(1j * w) * P(1j * w), L(1j * w), rtol=1e-9)
    a = analyse_channel(hover, ch)
    Cs = ls.numeric("C", w0=a.w0, wc=a.wc, b0=a.b0)     # sympy: the controller in closed form
    np.testing.assert_allclose(C(1j * w), Cs(1j * w), rtol=1e-9)


@pytest.mark.slow
def test_discrete_mode_of_analyse():
    from quadadrc.analysis.linear import analyse
    res = analyse("ladrc", "hover", ts=0.01, discretization="zoh")
    assert res["spectral_radius"] < 1 and res["fixed_point_residual"] < 1e-9
    for ch in CHANNELS:
        c = res["channels"][ch]
        assert c["ts"] == 0.01 and c["discrete"]["phase_margin_deg"] > 0
        assert c["max_stable_w0_ts"] is None or c["max_stable_w0_ts"] > c["w0"] * 0.01


def test_block_eigenvalues_equal_the_dense_ones():
    """The strongly-connected-component split used for the parameter modes against NumPy's
    dense eigenvalues, on a permuted block-triangular matrix with blocks of 1, 2 and 5."""
    from quadadrc.analysis.linear import _block_eigenvalues
    rng = np.random.default_rng(4)
    A = np.zeros((8, 8))
    A[np.triu_indices(8)] = rng.normal(size=36)
    A[2, 1], A[6, 3], A[7, 4], A[5, 3] = 0.7, -1.3, 0.4, 2.0    # couple 1-2 and 3..7
    P = np.eye(8)[rng.permutation(8)]
    B = P @ A @ P.T
    np.testing.assert_allclose(np.sort_complex(_block_eigenvalues(B)),
                               np.sort_complex(np.linalg.eigvals(B)), atol=1e-10)


def test_default_b0_is_the_plant_gain_for_any_lift_coefficient():
    """b0 must match the plant's gain whatever b1 is (it was b1 * l, twice the gain at b1 = 2)."""
    lm = linear_model("ladrc", "hover", lift_coeff=2.0)
    for ch in CHANNELS:
        a = analyse_channel(lm, ch)
        assert a.b == pytest.approx(a.b0, rel=1e-12), ch


@pytest.mark.slow
def test_plant_gain_and_band_with_rotor_lag_and_sensor_delay():
    # With the lag and the delay the command reaches the output only through their states
    # (CB = CAB = 0): b is read with them residualised, so it is the rigid body's gain, and
    # the stable band of b/b0 is in b/b0 (it holds the nominal point 1; its upper end is
    # the gain margin, the loop being broken at the plant input).
    from quadadrc.analysis.linear import plant_gain
    lm = linear_model("ladrc", "hover", motor_tau=0.02, sensor_delay=0.005)
    plain = linear_model("ladrc", "hover")
    for ch in ("z", "phi", "psi"):
        assert plant_gain(lm, ch) == pytest.approx(plant_gain(plain, ch), rel=1e-9)
        a = analyse_channel(lm, ch)
        assert a.b == pytest.approx(a.b0, rel=1e-9)         # the default b0 is the plant's b
        lo, hi = a.b_ratio_stable_band
        assert a.loop_stable and lo < 1.0 < hi
        assert hi == pytest.approx(a.gain_margin, rel=1e-3)
    # the README's lag and delay take the default tuning past its margin: the band says so
    a = analyse_channel(linear_model("ladrc", "hover", motor_tau=0.05, sensor_delay=0.03), "phi")
    assert a.b == pytest.approx(0.15, rel=1e-9) and not a.loop_stable and a.phase_margin_deg < 0
