import dataclasses

import numpy as np
import pytest

from quadadrc.analysis.linear import discrete_model, max_stable_w0_ts
from quadadrc.analysis.studies.cases import simulate
from quadadrc.controllers import ChannelTuning
from quadadrc.sim.references import ReferenceSet, Step
from quadadrc.sim.sampled import zoh_current_gains, zoh_matrices
from quadadrc.sim.simulator import SimSettings, run

HOVER = ReferenceSet(z=Step(6.0), phi=Step(0.0), theta=Step(0.0), psi=Step(0.0))


@pytest.mark.parametrize("w0, ts", [(20.0, 0.01), (150.0, 0.002), (400.0, 0.01)])
def test_zoh_current_estimator_poles(w0, ts):
    Phi, _ = zoh_matrices(ts, 1.0)
    Lc = zoh_current_gains(w0, ts)
    E = Phi @ (np.eye(3) - np.outer(Lc, [1.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.poly(E), np.poly([np.exp(-w0 * ts)] * 3), atol=1e-12)


def test_sampled_case1_matches_the_continuous_loop_at_a_fast_rate():
    a = simulate(1, "ladrc", t_final=4.0)
    b = simulate(1, "ladrc", t_final=4.0, ts=0.0005, discretization="zoh")
    assert b.ok and b.metadata["settings"]["ts"] == 0.0005
    k = np.searchsorted(b.t, a.t)
    for ch in ("z", "phi", "theta", "psi"):
        assert np.abs(b[ch][k] - a[ch]).max() < 0.02 * abs(a[ch + "_ref"][-1])


def test_sampled_noise_is_held_over_whole_samples():
    r = simulate(2, "ladrc", t_final=1.0, ts=0.002, seed=4)
    d = r["d_z"][:-1].reshape(-1, 5)            # 0.01 s hold = 5 samples of 2 ms
    assert np.all(d == d[:, :1])
    with pytest.raises(ValueError, match="must divide the noise hold"):
        simulate(2, "ladrc", ts=0.003)


def _growth(w0ts: float, ts: float = 0.01) -> float:
    w0 = w0ts / ts
    phi = ChannelTuning(w0=w0, wc=w0 / 5.0, b0=0.15)
    dm = discrete_model("ladrc", "hover", ts, "euler", reference=HOVER, phi=phi)
    cl = dm.linear.closed_loop
    x0 = dm.x.copy()
    x0[cl.state_names.index("phi")] += 1e-10     # small enough that no rotor saturates
    r = run(dataclasses.replace(cl, x0=x0),
            SimSettings(t_final=1.0, dt_out=ts, ts=ts, discretization="euler"))
    assert r.ok
    lifts = np.vstack([r[n] for n in ("L1", "L2", "L3", "L4")])
    assert 0 < lifts.min() and lifts.max() < 60     # the linear regime
    e = np.abs(r["z3_phi"] - r["z3_phi"][0]) + np.abs(r["phi"])
    n = len(e) // 4
    return e[-n:].max() / e[:n].max()


def test_discrete_limit_is_where_the_simulation_starts_to_diverge():
    limit = max_stable_w0_ts("ladrc", "phi", 0.01, "euler", reference=HOVER)
    assert 0.3 < limit < 2.0          # well below the observer-alone Euler limit of 2
    assert _growth(0.95 * limit) < 0.5
    assert _growth(1.05 * limit) > 2.0


def test_zoh_observer_outlasts_euler():
    e = max_stable_w0_ts("ladrc", "phi", 0.01, "euler", reference=HOVER, iters=12)
    z = max_stable_w0_ts("ladrc", "phi", 0.01, "zoh", reference=HOVER, iters=12)
    assert z is not None and z > 2 * e
    # with the ZOH current estimator the PD loop sets the limit: wc Ts ~ 1 (ratio w0/wc = 5)
    assert z == pytest.approx(5.0, rel=0.01)


@pytest.mark.slow
def test_bp_controllers_have_a_finite_discrete_limit():
    # The network weights and adapted gains are neutral at the equilibrium; the limit must
    # come from the loop, not collapse to 0 or run off to the search bound.
    lim = max_stable_w0_ts("bp-aladrc", "phi", 0.01, "euler", reference=HOVER, iters=12)
    ref = max_stable_w0_ts("ladrc", "phi", 0.01, "euler", reference=HOVER, iters=12)
    assert lim is not None and lim == pytest.approx(ref, rel=0.02)
