# The controller contract: what the engine needs is declared by the controller (parameter
# states, the Lyapunov terms as public methods), never read off the names of its states;
# controllers print what they hold; operating points in degrees; a channel's loop transfer
# function as a named python-control system; the template beside the contract runs.

from __future__ import annotations

import math
import re

import casadi as ca
import control
import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.linear import (
    OperatingPoint,
    analyse,
    channel_loop,
    linear_model,
    loop_transfer,
)
from quadadrc.controllers import BPALADRC, CONTROLLERS, LADRC, controller, has_capability
from quadadrc.controllers.base import CHANNELS, parameter_states
from quadadrc.controllers.template import TemplateController
from quadadrc.model.params import VehicleParams
from quadadrc.validation import InputError

GAMMA = 0.5      # 1/s, rate of the user's adaptive gain


class AdaptiveRollLADRC(LADRC):
    """A user's adaptive controller: LADRC whose roll kp is a state with a name of the user's
    choosing, ``gain_hat``, adapted by a gradient law gain_hat' = GAMMA sigma e1 (zero at
    zero error: at an equilibrium the gain neither acts on the loop nor moves)."""

    name = "adaptive-roll"

    def state_names(self):
        return super().state_names() + ("gain_hat",)

    def initial_state(self, y0):
        return np.concatenate([super().initial_state(y0), [self.tuning("phi").kp]])

    def split_states(self, xc):
        return super().split_states(xc) | {"gain": xc[3 * len(CHANNELS)]}

    def pd_gains(self, inp, xs):
        kp, kd = super().pd_gains(inp, xs)
        return [xs["gain"] if ch == "phi" else k for ch, k in zip(CHANNELS, kp, strict=True)], kd

    def extra_dynamics(self, ctx, u, u_applied):
        i = CHANNELS.index("phi")
        z = ctx.xs["leso"][i]
        e1, e1_dot = ctx.inp.ref[i, 0] - z[0], ctx.inp.ref[i, 1] - z[1]
        return GAMMA * (self.tuning("phi").wc * e1 + e1_dot) * e1

    def parameter_states(self):
        return ("gain_hat",)


class UndeclaredAdaptiveRollLADRC(AdaptiveRollLADRC):
    """The same law without the declaration."""

    name = "adaptive-roll-undeclared"

    def parameter_states(self):
        return ()


class FilteredLADRC(LADRC):
    """LADRC with one more state of the loop, a first-order filter of the roll called
    ``w1_x`` (a name a regex on BP-ALADRC's weights would take for a network weight)."""

    name = "filtered"
    TAU = 0.25

    def state_names(self):
        return super().state_names() + ("w1_x",)

    def initial_state(self, y0):
        return np.concatenate([super().initial_state(y0), [y0[1]]])

    def extra_dynamics(self, ctx, u, u_applied):
        return (ctx.inp.y[1] - ctx.inp.xc[3 * len(CHANNELS)]) / self.TAU


def _sorted(poles):
    return np.array(sorted(np.asarray(poles, complex), key=lambda p: (p.real, p.imag)))


@pytest.fixture(scope="module")
def ladrc_poles():
    return linear_model(LADRC(VehicleParams()), "hover").loop_poles()


def test_a_user_s_adaptive_gain_with_any_name_is_set_aside_when_declared(ladrc_poles):
    c = AdaptiveRollLADRC(VehicleParams())
    assert parameter_states(c) == ("gain_hat",)
    lm = linear_model(c, "hover")
    assert "gain_hat" in lm.sys.state_labels
    lp = lm.loop_poles()
    assert lp.parameter_states_set_aside == 1
    assert lp.parameter_poles == pytest.approx([0.0], abs=1e-12)       # its neutral mode
    # the loop's poles are the non-adaptive controller's (the gain at its nominal value)
    np.testing.assert_allclose(_sorted(lp.poles), _sorted(ladrc_poles.poles), rtol=1e-9,
                               atol=1e-9)
    assert lp.stable and lp.max_real == pytest.approx(ladrc_poles.max_real, rel=1e-9)
    res = analyse(c, "hover")
    assert res["stable"] and res["parameter_states_set_aside"] == 1


def test_an_undeclared_adaptive_gain_counts_as_a_loop_pole(ladrc_poles):
    lp = linear_model(UndeclaredAdaptiveRollLADRC(VehicleParams()), "hover").loop_poles()
    assert lp.parameter_states_set_aside == 0
    assert len(lp.poles) == len(ladrc_poles.poles) + 1
    # the neutral mode, in the loop: it leads (0 to round-off), where LADRC's lead is -2.8
    assert np.abs(lp.poles).min() < 1e-12 and abs(lp.max_real) < 1e-12
    assert ladrc_poles.max_real < -1.0


def test_a_user_state_called_w1_x_is_a_loop_state(ladrc_poles):
    c = FilteredLADRC(VehicleParams())
    assert parameter_states(c) == ()
    lp = linear_model(c, "hover").loop_poles()
    assert lp.parameter_states_set_aside == 0
    assert len(lp.poles) == len(ladrc_poles.poles) + 1
    assert np.abs(lp.poles - (-1.0 / FilteredLADRC.TAU)).min() < 1e-9


def test_the_bp_family_declares_its_weights_and_adapted_gains():
    old = re.compile(r"^(w\d+_|kp_state_|kd_state_)")    # what was read off the names
    for name in ("bp-ladrc", "bp-aladrc", "bp-aladrc-nomass"):
        c = controller(name)
        declared = parameter_states(c)
        assert declared == tuple(n for n in c.state_names() if old.match(n))
        assert "mass_state" not in declared and not any(n.startswith("S") for n in declared)
    for name in ("ladrc", "dsadrc"):
        assert parameter_states(controller(name)) == ()


def test_a_declaration_must_name_the_controller_s_states():
    class Wrong(AdaptiveRollLADRC):
        def parameter_states(self):
            return ("gain_hta",)

    with pytest.raises(InputError, match="'gain_hta', which is not one of its states"):
        parameter_states(Wrong(VehicleParams()))

    class Bare(AdaptiveRollLADRC):
        def parameter_states(self):
            return "gain_hat"

    with pytest.raises(InputError, match="returned the string 'gain_hat'"):
        parameter_states(Bare(VehicleParams()))


def test_the_lyapunov_terms_are_public_and_follow_the_controller_s_names():
    c = controller("bp-aladrc")
    assert has_capability(c, "lyapunov")
    assert c.xi("phi") == c.tuning("phi").wc
    assert not hasattr(c, "_xi") and not hasattr(c, "_accel_demand")
    inp = quadadrc.controllers.ControllerInputs(
        t=ca.SX.sym("t"), xc=ca.SX.sym("xc", len(c.state_names())), y=ca.SX.sym("y", 4),
        ref=ca.DM([[1.0, 0.5, 0.25]] * 4))
    xs = c.split_states(inp.xc)
    a = c.accel_demand(1, inp, xs, 16.0, 8.0)        # r'' + kp e1 + kd e1'
    z = xs["leso"][1]
    expected = 0.25 + 16.0 * (1.0 - z[0]) + 8.0 * (0.5 - z[1])
    assert float(ca.simplify(a - expected)) == 0.0

    class Renamed(BPALADRC):
        def gain_states(self, ch):
            return f"gp_{ch}", f"gd_{ch}"

        def mass_state(self):
            return "m_est"

    r = Renamed(VehicleParams())
    assert {"gp_phi", "gd_psi", "m_est"} <= set(r.state_names())
    assert "gp_phi" in parameter_states(r) and "kp_state_phi" not in r.state_names()
    out = quadadrc.lyapunov("exact-observer", 200, controller=r)
    ref = quadadrc.lyapunov("exact-observer", 200, controller="bp-aladrc")
    assert {"gp_phi", "m_est"} <= set(out["worst"]["state"])
    assert out["fraction_claim_holds"] == ref["fraction_claim_holds"] == 1.0
    assert out["worst"]["vdot"] == ref["worst"]["vdot"]


@pytest.mark.parametrize("name", sorted(n for n in CONTROLLERS
                                        if n in ("ladrc", "dsadrc") or n.startswith("bp-")))
def test_a_built_in_controller_prints_what_it_holds(name):
    c = controller(name, seed=3)
    text = repr(c)
    assert text.startswith(f"<{type(c).__name__} {name!r} ") and " at 0x" not in text
    assert "\n" not in text and len(text) < 200
    assert "phi 20/4/0.15" in text and "mass 8 kg" in text
    assert ("seed=3" in text) == (c.seed == 3)
    assert "pd_rate=0.05" in repr(controller(name, pd_rate=0.05)) if name.startswith("bp-") \
        else "w0/wc/b0" in text


def test_operating_points_in_degrees_are_the_same_in_radians():
    deg = OperatingPoint("tilt", 5.0, roll_deg=30.0, pitch_deg=-20.0, yaw_deg=45.0)
    rad = OperatingPoint("tilt", 5.0, math.radians(30.0), math.radians(-20.0),
                         math.radians(45.0))
    assert deg == rad and deg.phi == math.radians(30.0)
    assert OperatingPoint.from_degrees("tilt", 5.0, 30.0, -20.0, 45.0) == rad
    assert OperatingPoint(roll_deg=20).name == "custom"
    with pytest.raises(InputError, match="op.phi and op.roll_deg are both given"):
        OperatingPoint("x", phi=0.1, roll_deg=5.0)
    with pytest.raises(InputError, match="op.roll_deg = 95 is out of range"):
        OperatingPoint(roll_deg=95)
    with pytest.raises(InputError, match="singularity"):
        OperatingPoint(pitch_deg=89)
    np.testing.assert_array_equal(linear_model("ladrc", deg).sys.A,
                                  linear_model("ladrc", rad).sys.A)


@pytest.mark.parametrize("name", ["ladrc", "bp-aladrc"])
def test_the_channel_loop_has_the_margins_of_analyse_s_table(name):
    table = analyse(name, "hover")["channels"]
    lm = linear_model(name, "hover")
    for ch in CHANNELS:
        L = channel_loop(name, ch, "hover")
        assert L.name == f"L_{name}_{ch}_hover"
        assert L.input_labels == [f"du_{ch}"] and L.output_labels == [f"minus_u_{ch}"]
        ref = loop_transfer(lm, ch)
        np.testing.assert_array_equal(L.A, ref.A)
        np.testing.assert_array_equal(L.C, ref.C)
        gm, pm, wpc, wgc = control.margin(L)          # pm in degrees
        c = table[ch]
        assert pm == pytest.approx(c["phase_margin_deg"], rel=1e-12)
        assert wgc == pytest.approx(c["gain_crossover_rad_s"], rel=1e-12)
        if c["gain_margin"] is None:
            assert not math.isfinite(gm)
        else:
            assert gm == pytest.approx(c["gain_margin"], rel=1e-12)
            assert wpc == pytest.approx(c["phase_crossover_rad_s"], rel=1e-12)
            assert 20 * math.log10(gm) == pytest.approx(c["gain_margin_db"], rel=1e-12)
        sm = control.stability_margins(L)
        assert sm[1] == pytest.approx(c["phase_margin_deg"], rel=1e-12)
    # 1 + L = 0 is the loop: feedback(L) is stable as the linearised closed loop is
    assert np.linalg.eigvals(control.feedback(channel_loop(name, "phi")).A).real.max() < 0


def test_the_channel_loop_refuses_an_unknown_channel():
    with pytest.raises(InputError, match="ch = 'roll' is not a channel"):
        channel_loop("ladrc", "roll")


def test_the_template_runs_and_linearises():
    c = TemplateController(wc_phi=3.0)
    assert repr(c).startswith("<TemplateController 'template' wc: z 2, phi 3,")
    assert has_capability(c, "rebuild") and not has_capability(c, "tuning")
    r = quadadrc.simulate(1, c, t_final=4.0)
    assert r.ok and abs(r["z"][-1] - 6.0) < 0.02 * 6.0
    assert quadadrc.simulate(1, c, t_final=1.0, load_mass=2.0).ok      # rebuilt for it
    res = analyse(c, "hover")
    assert res["stable"] and res["parameter_states_set_aside"] == 0
    assert res["channels"]["phi"]["phase_margin_deg"] > 30
