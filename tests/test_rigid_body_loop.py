# The controllers on the rigid body: the paper's allocation loses the Case-1 attitude, the
# decoupled allocation restores it; the linearisation, the stability map and the input-gain
# analysis say why, and agree with each other.

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from quadadrc.analysis.linear import OperatingPoint, analyse, analyse_channel, linear_model
from quadadrc.analysis.stability_map import boundary_along, stability_map
from quadadrc.analysis.studies.cases import simulate
from quadadrc.analysis.studies.rigid_body import input_gain_eigenvalues, summarise
from quadadrc.controllers import CONTROLLERS, LADRC
from quadadrc.controllers.allocation import allocate, decoupling, decoupling_feedforward
from quadadrc.controllers.base import CHANNELS
from quadadrc.model import dynamics as dyn
from quadadrc.model.params import VehicleParams

CASE1 = {"phi": math.radians(45), "theta": math.radians(35), "psi": math.radians(55)}


def test_case1_ladrc_on_the_rigid_body_with_the_paper_allocation_is_lost():
    r = simulate(1, "ladrc", kinematics="rigid-body")
    s = summarise(r)
    assert not s.converged
    # The vehicle tumbles until the pitch reaches the Euler-angle singularity limit; the run
    # ends there with its own status, and everything it kept is finite.
    f = r.metadata["failure"]
    assert r.status == "singular" and r.t[-1] < 5.0 and "singular" in f["reason"]
    assert r.t[-1] == f["interval"][0] and abs(r["theta"][-1]) < dyn.PITCH_LIMIT
    assert all(np.isfinite(v).all() for v in r.columns.values())
    assert max(abs(r["phi"] - r["phi_ref"])) > math.radians(90)


def test_singular_status_does_not_depend_on_the_output_step():
    """The pitch passes 85 deg and comes back within half a second: an output grid that
    samples it before and after must still see it (the excursion is integrated)."""
    fine = simulate(1, "ladrc", kinematics="rigid-body", dt_out=0.001, t_final=4.0)
    lo, hi = fine.metadata["failure"]["interval"]
    assert fine.status == "singular" and hi - lo == pytest.approx(0.001)
    for dt, kw in ((0.5, {}), (0.25, {"method": "dopri"}), (0.5, {"compiled": True})):
        r = simulate(1, "ladrc", kinematics="rigid-body", dt_out=dt, **kw)
        a, b = r.metadata["failure"]["interval"]
        assert r.status == "singular" and a <= lo + 1e-9 and hi <= b + 1e-9, (dt, kw)


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_case1_with_the_decoupled_allocation_reaches_the_references(controller):
    r = simulate(1, controller, kinematics="rigid-body", allocation="decoupled")
    assert r.ok and r.metadata["vehicle"]["kinematics"] == "rigid-body"
    assert r.metadata["controller"]["allocation"] == "decoupled"
    for ch in CHANNELS:
        step = abs(r[f"{ch}_ref"][-1])
        assert abs(r[ch][-1] - r[f"{ch}_ref"][-1]) < 0.02 * step, ch
    assert summarise(r).converged


@pytest.mark.slow
def test_linearisation_at_the_case1_attitude():
    paper = analyse("ladrc", "case1-final")
    rigid = analyse("ladrc", "case1-final", kinematics="rigid-body")
    dec = analyse("ladrc", "case1-final", kinematics="rigid-body", allocation="decoupled")
    assert paper["stable"] and dec["stable"] and not rigid["stable"]
    assert (paper["kinematics"], rigid["kinematics"]) == ("paper", "rigid-body")
    assert dec["allocation"] == "decoupled"
    unstable = [p for p in rigid["closed_loop_poles"] if p[0] > 0]
    assert len(unstable) == 2 and unstable[0][1] == pytest.approx(-unstable[1][1])
    # the independent rigid-body model: "real part about +0.6 at about 10 rad/s"
    assert 0.3 < unstable[0][0] < 1.0 and 8.0 < abs(unstable[0][1]) < 12.0
    # Decoupled, the channels see b0 again: the loop held at the Case-1 attitude is close to
    # the loop at hover, where both models agree (the drag, mapped through W, differs a little)
    hover = analyse("ladrc", "hover")["max_real_part"]
    assert dec["max_real_part"] == pytest.approx(hover, rel=0.1)
    # x, y, vx, vy are not in the loop's poles: 20 of LADRC's 24 states
    assert len(paper["closed_loop_poles"]) == 20


def test_input_gain_eigenvalues():
    """W^-1 in closed form: a pure roll rotates the pitch/yaw inputs by phi, a pure pitch does
    not rotate them (eigenvalues 1, 1, 1/cos(theta))."""
    phi = math.radians(40)
    ev = input_gain_eigenvalues(phi, 0.0)
    np.testing.assert_allclose(sorted(ev, key=lambda v: v.imag), [np.exp(-1j * phi), 1.0,
                                                                  np.exp(1j * phi)], atol=1e-12)
    th = math.radians(50)
    np.testing.assert_allclose(sorted(input_gain_eigenvalues(0.0, th).real),
                               [1.0, 1.0, 1 / math.cos(th)], atol=1e-12)
    np.testing.assert_allclose(input_gain_eigenvalues(0.7, 0.5, "decoupled"), 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["ladrc", "dsadrc"])
def test_pure_roll_boundary_is_the_phase_margin(controller):
    """On the rigid body with the paper's allocation a held roll phi rotates the pitch and yaw
    inputs by phi, so the loop must be lost where phi reaches the phase margin of those
    channels (python-control's margins of the per-channel loops at hover): two independent
    paths, the MIMO poles along a ray and the SISO margins."""
    a = analyse(controller, "hover")["channels"]
    pm = [a[ch]["phase_margin_deg"] for ch in ("theta", "psi")]
    s = boundary_along(controller, "rigid-body", "paper", direction=(math.radians(1), 0, 0),
                       s_max=80)
    assert min(pm) - 0.5 < s < max(pm) + 0.5
    # a pure pitch never destabilises it within the attitudes the rotors can hold
    assert boundary_along(controller, "rigid-body", "paper",
                          direction=(0, math.radians(1), 0), s_max=70) is None


def test_decoupled_channels_see_their_own_b0_at_the_case1_attitude():
    lm = linear_model("ladrc", OperatingPoint("c1", 6.0, **CASE1), kinematics="rigid-body",
                      allocation="decoupled")
    for ch in ("phi", "theta", "psi"):
        a = analyse_channel(lm, ch)
        assert a.b == pytest.approx(a.b0, rel=1e-9)


def test_feedforward_does_not_change_the_linearisation():
    """W' eta' and omega x I omega are quadratic in the rates: at rest their Jacobian is 0."""
    kw = {"kinematics": "rigid-body", "allocation": "decoupled"}
    a = linear_model("ladrc", "case1-final", **kw).sys
    b = linear_model("ladrc", "case1-final", allocation_feedforward=True, **kw).sys
    np.testing.assert_allclose(a.A, b.A, atol=1e-12)


@pytest.mark.parametrize("feedforward", [False, True])
def test_decoupled_allocation_gives_the_demanded_euler_accelerations(feedforward):
    """Unsaturated and without drag, the rigid body's Euler accelerations are exactly b0 u
    with the feed-forward, and b0 u less W^-1 times it without (the W' eta' and gyroscopic
    terms it cancels); the observers see u itself either way."""
    v = VehicleParams(kinematics="rigid-body", lift_max=1e4, drag=0.0)
    ctrl = LADRC(v, LADRC.params_class(allocation="decoupled",
                                       allocation_feedforward=feedforward))
    rng = np.random.default_rng(3)
    xp = ca.SX.sym("xp", 12)
    u, rates = ca.SX.sym("u", 4), ca.SX.sym("rates", 4)
    y = dyn.outputs(xp)
    _, lifts, u_obs = allocate(u, v.total_mass, y, v, True, 0.2,
                               decoupling(ctrl, v, y, rates))
    eta_dot = dyn.output_rates(xp, v)[1:4]
    acc = ca.jtimes(eta_dot, xp, dyn.plant_rhs(0.0, xp, lifts, ca.DM.zeros(4), v))
    F = ca.Function("f", [xp, u, rates], [acc, u_obs, eta_dot])
    b0 = np.array([ctrl.tuning(ch).b0 for ch in CHANNELS[1:]])
    for _ in range(50):
        x = np.zeros(12)
        x[3:5] = rng.uniform(-1.0, 1.0, 2)
        x[5] = rng.uniform(-3, 3)
        x[9:12] = rng.uniform(-1.0, 1.0, 3)          # body rates
        uu = np.r_[v.g + rng.uniform(-2, 2), rng.uniform(-1, 1, 3)]   # lifts stay positive
        true_rates = np.asarray(F(x, uu, np.zeros(4))[2]).ravel()
        acc_v, obs, _ = (np.asarray(m).ravel() for m in F(x, uu, np.r_[0, true_rates]))
        np.testing.assert_allclose(obs, uu, rtol=1e-10, atol=1e-10)
        if feedforward:
            np.testing.assert_allclose(acc_v, b0 * uu[1:], rtol=1e-9, atol=1e-9)
        else:
            ff = np.asarray(decoupling_feedforward(x[3], x[4], true_rates, v)).ravel()
            Wi = np.asarray(ca.DM(dyn.euler_rate_matrix_inverse(x[3], x[4])))
            np.testing.assert_allclose(acc_v, b0 * uu[1:] - Wi @ ff, rtol=1e-9, atol=1e-9)
            assert np.abs(Wi @ ff).max() > 1e-3       # the terms are really there


def test_stability_maps_are_symmetric_and_bp_ladrc_equals_ladrc():
    m = stability_map("ladrc", "rigid-body", "paper", n=9)
    np.testing.assert_allclose(m.max_real, m.max_real[:, ::-1], atol=1e-9)   # phi -> -phi
    np.testing.assert_allclose(m.max_real, m.max_real[::-1, :], atol=1e-9)   # theta -> -theta
    assert m.stable[4, 4] and not m.stable.all() and m.admissible[4].all()
    b = stability_map("bp-ladrc", "rigid-body", "paper", n=9)
    np.testing.assert_allclose(b.max_real, m.max_real, atol=1e-9)
    d = stability_map("ladrc", "rigid-body", "decoupled", n=9)
    assert d.stable[d.admissible].all()
    # The corners need more than the rotors give: no equilibrium, marked, not guessed.
    assert not m.admissible[0, 0] and np.isnan(m.max_real[0, 0])


def test_case1_direction_boundary():
    """Hover is stable and the Case-1 attitude is not, so the boundary lies between; the issue
    (an independent rigid-body model) found the loop degrading from about 0.9 x the angles."""
    s = boundary_along("ladrc", "rigid-body", "paper")
    assert 0.8 < s < 1.0
    assert boundary_along("ladrc", "rigid-body", "decoupled") is None
    assert boundary_along("ladrc", "paper", "paper") is None


def test_sampled_data_on_the_rigid_body():
    r = simulate(1, "ladrc", kinematics="rigid-body", allocation="decoupled", ts=0.005,
                 discretization="zoh", t_final=5.0)
    assert r.ok and abs(r["phi"][-1] - CASE1["phi"]) < 0.02 * CASE1["phi"]


def test_operating_point_at_the_singularity_is_refused():
    with pytest.raises(ValueError, match="op.theta = .* singularity.*85 deg"):
        OperatingPoint("x", 6.0, 0.0, math.radians(89.0))
    with pytest.raises(ValueError, match="no equilibrium within the rotor limits.*78.4 N"):
        linear_model("ladrc", OperatingPoint("x", 6.0, math.radians(60), math.radians(60)))


@pytest.mark.parametrize("kw, field", [({"kinematics": "euler"}, "kinematics"),
                                       ({"allocation": "body"}, "allocation"),
                                       ({"allocation_feedforward": True}, "allocation")])
def test_bad_physics_options_name_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        simulate(1, "ladrc", t_final=1.0, **kw)
