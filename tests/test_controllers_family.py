import math

import casadi as ca
import numpy as np
import pytest

from quadadrc.analysis.studies.cases import prepare, simulate
from quadadrc.controllers import CHANNELS, CONTROLLERS, default_params
from quadadrc.controllers import bp_network as bp
from quadadrc.model.params import VehicleParams

FINAL = {"z": 6.0, "phi": math.radians(45), "theta": math.radians(35), "psi": math.radians(55)}


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_tracks_case1_within_2_percent(name):
    r = simulate(1, name)
    assert r.ok
    late = r.t >= 6.0
    for ch in CHANNELS:
        assert np.all(np.abs(r[ch][late] - FINAL[ch]) <= 0.02 * abs(FINAL[ch])), (name, ch)


def test_bp_ladrc_with_zero_learning_rate_is_ladrc():
    tight = dict(rtol=1e-12, atol=1e-14, method="bdf", t_final=5.0)
    a = simulate(1, "ladrc", **tight)
    b = simulate(1, "bp-ladrc", bp_learning_rate=0.0, **tight)
    names = list(prepare(1, "ladrc").closed_loop.state_names)   # plant + the four LESOs
    assert len(names) == 24
    for n in names:
        np.testing.assert_allclose(b[n], a[n], rtol=0, atol=1e-9, err_msg=n)
    assert np.all(b["beta1_z"] == b["beta1_z"][0])


def test_network_gains_stay_in_bounds_and_move_under_noise():
    r = simulate(2, "bp-ladrc", t_final=5.0)
    d = default_params("bp-ladrc").bp_gain_range
    moved = 0.0
    for ch in CHANNELS:
        for k in (1, 2, 3):
            rel = r[f"beta{k}_{ch}"] / r[f"beta{k}_{ch}"][0]
            assert rel.min() >= 1 - d and rel.max() <= 1 + d
            moved = max(moved, np.abs(rel - 1).max())
    assert moved > 1e-3      # the network really retunes the observer


def test_observer_stays_hurwitz_for_every_network_output():
    # The controller's own gain map, driven with large random weights and errors so the
    # network outputs reach the corners of (-1, 1)^3: every LESO polynomial stays Hurwitz.
    from quadadrc.controllers import ControllerInputs, make_controller
    v = VehicleParams()
    c = make_controller("bp-ladrc", v)
    xc = ca.SX.sym("xc", len(c.state_names()))
    inp = ControllerInputs(t=ca.SX.sym("t"), xc=xc, y=ca.SX.sym("y", 4), ref=ca.SX.sym("r", 4, 3))
    betas = ca.Function("b", [xc, inp.y, inp.ref], [ca.horzcat(*c.observer_gains(inp,
                                                                c.split_states(xc)))])
    rng = np.random.default_rng(0)
    worst = np.inf
    for _ in range(300):
        x = c.initial_state(np.zeros(4)) + 30 * rng.standard_normal(len(c.state_names()))
        B = np.asarray(betas(x, rng.normal(0, 3, 4), rng.normal(0, 3, (4, 3))))
        for k in range(4):
            b1, b2, b3 = B[:, k]
            worst = min(worst, np.roots([1, b1, b2, b3]).real.max() * -1)
    assert worst > 0


def test_sensitivities_match_casadi_forward_sensitivities():
    # Independent path: d(zhat)/d(beta) of a LESO driven by given y(t), u(t), computed by CasADi
    # AD through CVODES, against the sensitivity states the BP training integrates.
    t = ca.SX.sym("t")
    z = ca.SX.sym("z", 3)
    S = ca.SX.sym("S", 3, 3)
    beta = ca.SX.sym("beta", 3)
    y, u = ca.sin(2 * t), ca.cos(3 * t)
    e = y - z[0]
    zdot = ca.vertcat(z[1] + beta[0] * e, z[2] + beta[1] * e + 0.5 * u, beta[2] * e)
    beta0 = np.array([30.0, 300.0, 1000.0])
    F = ca.integrator("F", "cvodes", {"x": z, "t": t, "p": beta, "ode": zdot}, 0.0, 1.5,
                      {"reltol": 1e-12, "abstol": 1e-14})
    J = ca.Function("J", [beta], [ca.jacobian(F(x0=ca.DM.zeros(3), p=beta)["xf"], beta)])
    ref = np.asarray(J(beta0))
    x = ca.vertcat(z, ca.reshape(S, 9, 1))
    sdot = ca.reshape(bp.sensitivity_rhs(S, beta, e), 9, 1)
    G = ca.integrator("G", "cvodes", {"x": x, "t": t, "p": beta, "ode": ca.vertcat(zdot, sdot)},
                      0.0, 1.5, {"reltol": 1e-12, "abstol": 1e-14})
    ours = np.asarray(G(x0=np.zeros(12), p=beta0)["xf"])[3:].reshape(3, 3, order="F")
    np.testing.assert_allclose(ours, ref, rtol=1e-6, atol=1e-10)


def test_mass_estimate_converges_in_case3():
    r = simulate(3, "bp-aladrc")
    assert r.ok
    assert r["total_mass"][-1] == pytest.approx(5.5)
    assert abs(r["mass_hat"][-1] - r["total_mass"][-1]) < 0.05        # 1 % of the final mass
    lo, hi = 5.0, 11.0
    assert r["mass_hat"].min() >= lo and r["mass_hat"].max() <= hi     # the value used
    # The integrator state itself: projection stops it at the bound (within a step's overshoot).
    assert r["mass_state"].min() >= lo - 1e-3 and r["mass_state"].max() <= hi + 1e-3
    nomass = simulate(3, "bp-aladrc-nomass")
    assert np.all(nomass["mass_hat"] == 8.0)


@pytest.mark.slow
def test_adapted_pd_gains_respect_projection_bounds():
    r = simulate(2, "bp-aladrc")
    p = default_params("bp-aladrc")
    for ch in CHANNELS:
        for g in ("kp", "kd"):
            # the raw integrator states of the laws (the used gains are clamped copies)
            rel = r[f"{g}_state_{ch}"] / r[f"{g}_state_{ch}"][0]
            assert rel.min() >= p.pd_lower - 1e-4 and rel.max() <= p.pd_upper + 1e-4
    # with a rate large enough to reach a bound, the projection holds it there
    r = simulate(2, "bp-aladrc", pd_rate=2.0, pd_upper=1.2, t_final=3.0)
    rel = np.array([r[f"kp_state_{ch}"] / r[f"kp_state_{ch}"][0] for ch in CHANNELS])
    assert rel.max() > 1.2 - 1e-3 and rel.max() <= 1.2 + 1e-3


def test_case2_same_seed_is_bit_identical_other_seed_differs():
    a = simulate(2, "bp-aladrc", seed=7, t_final=3.0)
    b = simulate(2, "bp-aladrc", seed=7, t_final=3.0)
    c = simulate(2, "bp-aladrc", seed=8, t_final=3.0)
    assert a.metadata["seed"] == 7
    for n in a.columns:
        assert np.array_equal(a[n], b[n]), n
    assert not np.array_equal(a["d_z"], c["d_z"])
    assert np.abs(a["z"] - c["z"]).max() > 1e-6


def test_case2_noise_has_the_stated_statistics():
    sc = prepare(2, "ladrc", seed=1)
    from quadadrc.sim.closed_loop import N_DIST
    assert sc.disturbance.shape == (1000, N_DIST)      # the paper's four, then wind and noise
    assert not sc.disturbance[:, 4:].any()              # Case 2 has no wind, no sensor noise
    d = sc.disturbance[:, :4]
    assert np.all(np.abs(d.mean(axis=0)) < 3 * math.sqrt(2.5 / 1000))
    np.testing.assert_allclose(d.var(axis=0), 2.5, rtol=0.15)
    r = sc.run()
    np.testing.assert_array_equal(r["d_z"][:-1], d[:, 0])   # each sample labels its interval


def test_dsadrc_linear_poles(hover_channel_blocks):
    # With no drag and b0 = b, a channel's linearised closed loop has the characteristic
    # polynomial (s + w0)^3 (s + c2) (s^2 + s / tau + c1 / tau) (derivation: DSADRC docstring).
    from quadadrc.controllers.dsadrc import DSADRC
    c, blocks = hover_channel_blocks(DSADRC, extra=("xf",))
    tau = c.params.filter_tau
    for ch, (A, _) in blocks.items():
        t = c.tuning(ch)
        expected = np.polymul(np.poly([-t.w0] * 3 + [-t.wc]), [1.0, 1 / tau, t.wc / tau])
        np.testing.assert_allclose(np.poly(A), expected, rtol=1e-8)
