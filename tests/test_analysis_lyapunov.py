import numpy as np
import pytest

from quadadrc.analysis import lyapunov as ly


def test_exact_observer_claim_holds_on_every_sample():
    res = ly.check("exact-observer", samples=12000, seed=3)
    assert res.samples >= 10000
    assert res.fraction_claim_holds == 1.0 and res.fraction_vdot_nonpositive == 1.0
    assert res.worst.claim_margin <= res.tolerance * (1 + abs(res.worst.vdot))
    assert res.label == "sampled, not certified" and res.holds and res.violations == 0


def test_exact_observer_V_is_non_increasing_along_a_trajectory():
    g = ly.exact_observer_graph(8.0)
    X, _ = ly.sample(g, ly.Region(), 3, np.random.default_rng(5), 8.0, (5.0, 11.0), (0.5, 2.0))
    for x0 in X:
        t, V = ly.trajectory(g, x0, 5.0, 501)
        assert np.all(np.diff(V) <= 1e-8 * (1 + np.abs(V[:-1])))
        assert V[-1] < V[0]


def test_full_setting_without_observer_error_is_the_exact_setting():
    # Cross-check of the two graphs: with z1 = y, z2 = y', z3 = the true disturbance, the full
    # loop's V' obeys the claim wherever the rotors do not saturate.
    res = ly.check("full", samples=4000, seed=1,
                   region=ly.Region(obs_pos=0.0, obs_rate=0.0, obs_dist=0.0))
    assert res.unsaturated.samples > 1000
    assert res.unsaturated.fraction_claim_holds == 1.0


def test_full_setting_finds_violations_with_a_slow_observer():
    res = ly.check("full", samples=4000, seed=1, w0_scale=0.2)
    u = res.unsaturated
    assert u.fraction_claim_holds is not None and u.worst_claim_margin is not None
    assert u.fraction_claim_holds < 1.0 and u.worst_claim_margin > 0
    assert not res.holds and res.violations > 0
    w = res.worst.state
    # the worst sample carries an observer error (z1 differs from the output it estimates)
    assert max(abs(w[f"z1_{c}"] - w[c]) for c in ("z", "phi", "theta", "psi")) > 0


def test_claim_margin_is_independent_of_the_sampler_shape():
    a = ly.check("exact-observer", samples=2000, seed=2, region=ly.Region(kind="ball"))
    assert a.fraction_claim_holds == 1.0 and a.sampler == "uniform in the ball (numpy PCG64)"


def test_quadratic_lyapunov_function():
    q = ly.quadratic(samples=1000)
    A, P, Q = q.A, q.P, q.Q
    assert A is not None and P is not None and Q is not None
    assert np.all(np.linalg.eigvalsh(0.5 * (P + P.T)) > 0)
    assert np.abs(A.T @ P + P @ A + Q).max() <= 1e-9 * np.abs(Q).max()
    assert np.all(np.linalg.eigvals(A).real < 0)
    assert q.roa_level is not None and q.roa_largest_error_deg is not None
    assert 0 < q.roa_level and 0 < q.roa_largest_error_deg["phi"] < 90
    assert "mass_state" in q.state_names and not any(n.startswith("kp_state")
                                                     for n in q.state_names)


def test_region_estimate_is_recovered_in_simulation():
    # Independent check of the estimate: start the full nonlinear loop at hover with a roll
    # error of 90 % of the estimated extent and see it return.
    import math

    from quadadrc.sim.references import ReferenceSet, Step
    q = ly.quadratic(samples=1000)
    assert q.roa_largest_error is not None
    phi0 = 0.9 * q.roa_largest_error["phi"]
    hover = ReferenceSet(z=Step(6.0), phi=Step(0.0), theta=Step(0.0), psi=Step(0.0))
    import dataclasses

    from quadadrc.analysis.linear import linear_model
    lm = linear_model("bp-aladrc", "hover", reference=hover)
    x0 = lm.trim.x.copy()
    x0[lm.closed_loop.state_names.index("phi")] += phi0
    from quadadrc.sim.simulator import SimSettings, run
    r = run(dataclasses.replace(lm.closed_loop, x0=x0), SimSettings(t_final=6.0))
    assert r.ok and abs(r["phi"][-1]) < 1e-3 * max(1.0, math.degrees(phi0))


def test_samples_needed():
    assert ly.samples_needed(1e-3, 1e-3) == 6908
    with pytest.raises(ValueError, match="setting"):
        ly.check("proof")


@pytest.mark.parametrize("kw, says", [
    ({"samples": 0}, "samples = 0 is out of range; allowed range [10, 1000000]"),
    ({"samples": -1}, "samples = -1 is out of range; allowed range [10, 1000000]"),
    ({"samples": 2.5}, "samples = 2.5 is not a whole number"),
    ({"samples": 50, "seed": "x"}, "seed = 'x' is not a whole number; allowed range [0, 2^63 - 1]"),
    ({"samples": 50, "seed": -1}, "seed = -1 is out of range"),
])
def test_quadratic_checks_samples_and_seed_as_lyapunov_does(kw, says):
    from quadadrc.validation import InputError
    with pytest.raises(InputError) as e:
        ly.quadratic(**kw)
    assert says in str(e.value)
