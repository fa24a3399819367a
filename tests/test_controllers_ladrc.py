import casadi as ca
import numpy as np
import pytest

from quadadrc.controllers import CHANNELS, LADRC, ChannelTuning, ControllerInputs, make_controller
from quadadrc.model.dynamics import STATE_NAMES
from quadadrc.model.params import VehicleParams


def _poly(roots):
    return np.poly(np.asarray(roots, float))


def test_leso_error_poles_are_triple_minus_w0():
    v = VehicleParams()
    c = LADRC(v)
    xc = ca.SX.sym("xc", len(c.state_names()))
    inp = ControllerInputs(t=ca.SX.sym("t"), xc=xc, y=ca.SX.sym("y", 4), ref=ca.SX.sym("r", 4, 3))
    law = c.law(inp)
    u_app = ca.SX.sym("u", 4)
    J = np.asarray(ca.Function("J", [], [ca.jacobian(law.xc_dot(u_app), xc)])()["o0"])
    for i, ch in enumerate(CHANNELS):
        blk = J[3 * i:3 * i + 3, 3 * i:3 * i + 3]
        w0 = c.tuning(ch).w0
        np.testing.assert_allclose(np.poly(blk), _poly([-w0] * 3), rtol=1e-12)
        off = np.delete(J[3 * i:3 * i + 3], np.s_[3 * i:3 * i + 3], axis=1)
        assert not off.any()


def test_closed_loop_poles_at_hover_are_w0_cubed_wc_squared(hover_channel_blocks):
    # With no drag and b0 equal to the true input gain, each channel's linearised closed loop
    # has the characteristic polynomial (s + w0)^3 (s + wc)^2 (separation of LADRC).
    c, blocks = hover_channel_blocks(LADRC)
    for ch, (A, coupling) in blocks.items():
        assert coupling < 1e-12                   # the channel is decoupled at hover
        t = c.tuning(ch)
        np.testing.assert_allclose(np.poly(A), _poly([-t.w0] * 3 + [-t.wc] * 2), rtol=1e-9)


def test_unknown_controller_lists_valid_names():
    with pytest.raises(ValueError, match="allowed: ladrc"):
        make_controller("pid", VehicleParams())


def test_channel_tuning_validation():
    with pytest.raises(ValueError, match="w0"):
        ChannelTuning(w0=0.0, wc=1.0, b0=1.0)
    t = ChannelTuning(w0=10.0, wc=2.0, b0=1.0)
    assert (t.kp, t.kd) == (4.0, 4.0)
    np.testing.assert_allclose(t.leso_gains, [30.0, 300.0, 1000.0])


def test_state_names_and_initial_state():
    c = LADRC(VehicleParams())
    assert len(c.state_names()) == 12 and len(set(c.state_names())) == 12
    x0 = c.initial_state(np.array([1.0, 0.1, 0.2, 0.3]))
    np.testing.assert_allclose(x0[0::3], [1.0, 0.1, 0.2, 0.3])
    assert not x0[1::3].any() and not x0[2::3].any()
    assert not set(c.state_names()) & set(STATE_NAMES)


def test_bandwidth_scales_keep_the_vehicles_own_b0():
    # A sweep over the arm and the bandwidth: b0 follows the vehicle being built (its arm l
    # for roll and pitch), w0 and wc the scaled defaults (20 and 4 rad/s for roll).
    v = VehicleParams().with_overrides(arm=2 * VehicleParams().arm)
    from quadadrc.controllers import LADRCParams
    p = LADRC(v, LADRCParams(w0_scale=2.0, wc_scale=0.5)).params
    assert p.phi.b0 == pytest.approx(v.arm)
    assert (p.phi.w0, p.phi.wc, p.z.w0, p.z.wc) == (40.0, 2.0, 30.0, 1.5)
    with pytest.raises(ValueError, match="w0_scale"):
        LADRC(v, LADRCParams(w0_scale=0.0))


def test_the_remembered_default_tuning_is_the_computed_one_and_a_new_dict_each_call():
    from quadadrc.controllers import ladrc
    from quadadrc.model.params import VehicleParams
    v = VehicleParams(arm=0.21)
    a = ladrc.scaled_tuning(v, w0_scale=1.5, wc_scale=0.8)
    assert a == dict(ladrc._scaled(0.21, 1.5, 0.8, None, None))        # computed afresh
    assert a["phi"].b0 == 0.21 and a["phi"].w0 == 30.0 and a["z"].wc == 3.0 * 0.8
    a["phi"] = None                              # a caller's dict is its own
    assert ladrc.scaled_tuning(v, w0_scale=1.5, wc_scale=0.8)["phi"].w0 == 30.0
    # an argument that is not a float (an int scale) takes the uncached path, same values
    assert ladrc.scaled_tuning(v, w0_scale=2) == ladrc.scaled_tuning(v, w0_scale=2.0)
