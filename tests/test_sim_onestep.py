# The one-step Dormand-Prince solver (sim/onestep.py): its order and error estimate on an ODE
# with a closed-form solution, its bisection at a jump of the right-hand side, and the held and
# sampled-data loops it integrates against CVODES (an independent integrator).

import shutil

import casadi as ca
import numpy as np
import pytest

from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.closed_loop import GraphCache
from quadadrc.sim.onestep import dopri_step, interval_solver
from quadadrc.sim.sampled import integrate_sampled
from quadadrc.sim.simulator import SimSettings, accumulate, integrate

t, x, p = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("p")
# x' = -2 x + sin t, x(0) = 1: x(t) = 6/5 exp(-2t) + (2 sin t - cos t) / 5
LINEAR = ca.Function("linear", [t, x, p], [-p * x + ca.sin(t)])


def exact(h):
    return 1.2 * np.exp(-2 * h) + (2 * np.sin(h) - np.cos(h)) / 5


def test_dopri_step_is_fifth_order_with_a_fourth_order_estimate():
    step = dopri_step(LINEAR, 1e-8, 1e-10)
    hs = (0.2, 0.1, 0.05)
    err, est = [], []
    for h in hs:
        x5, _, e = step(1.0, -2.0 + np.sin(0.0), 2.0, 0.0, h)
        err.append(abs(float(x5) - exact(h)))
        est.append(float(e) * (1e-8 * 1.0 + 1e-10))     # back from the weighted norm
    # local error of an order-5 step ~ h^6 (ratio 64 per halving); the embedded estimate is
    # the order-4 local error ~ h^5 (ratio 32)
    for a, b in zip(err, err[1:], strict=False):
        assert 50 < a / b < 80
    for a, b in zip(est, est[1:], strict=False):
        assert 26 < a / b < 38


def test_interval_solver_meets_the_tolerance_and_bisects_only_where_needed():
    F = interval_solver(LINEAR, 1.0, 1e-10, 1e-12)
    xn, st = F(1.0, ca.vertcat(2.0, 0.0))
    assert abs(float(xn) - exact(1.0)) < 1e-9
    assert float(st[1]) == 0 and float(st[0]) > 1            # 1 s is too long for one step
    F = interval_solver(LINEAR, 1e-3, 1e-10, 1e-12)
    assert float(F(1.0, ca.vertcat(2.0, 0.0))[1][0]) == 1     # 1 ms is one step
    # a jump of the right-hand side in the state (x' = 1 below 0.5, 0 above: x(1) = 0.5)
    jump = ca.Function("jump", [t, x, p], [ca.if_else(x < 0.5, 1.0, 0.0)])
    xn, st = interval_solver(jump, 1.0, 1e-8, 1e-10)(0.0, ca.vertcat(0.0, 0.0))
    assert abs(float(xn) - 0.5) < 1e-6 and float(st[0]) > 10


def _scaled(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b).max(axis=0))))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ladrc", "bp-aladrc"])
def test_case2_fast_hold_matches_cvodes(name):
    sc = prepare(2, name, noise_hold=0.001, t_final=1.0)
    cl, s = sc.closed_loop, sc.settings
    d = integrate(cl, SimSettings(**{**s.__dict__, "method": "dopri"}), sc.disturbance)
    ref = integrate(cl, s, sc.disturbance, rtol=1e-11, atol=1e-13)
    assert d.failure is None and d.stats["unmet_steps"] == 0
    assert d.stats["nsteps"] >= d.stats["intervals"] == 1000
    assert _scaled(d.X, ref.X) < 1e-6


def test_block_size_does_not_change_the_run():
    sc = prepare(2, "ladrc", noise_hold=0.001, t_final=0.2)
    cl, s = sc.closed_loop, sc.settings
    F = interval_solver(cl.rhs, 0.001, s.rtol, s.atol)
    Q = np.vstack([sc.disturbance.T, s.grid()[:-1][None, :]])
    a = accumulate(F, cl.x0, Q, GraphCache(), block=7)
    b = accumulate(F, cl.x0, Q, GraphCache(), block=250)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1][0], b[1][0])


def test_sampled_data_plant_by_dopri_matches_cvodes():
    sc = prepare(1, "ladrc", ts=0.001, discretization="zoh", t_final=1.0)
    s = sc.settings
    a = integrate_sampled(sc.closed_loop, s, method="dopri")
    r = integrate_sampled(sc.closed_loop, s, rtol=1e-12, atol=1e-14)
    X, out, st, fail, Xr, outr = a.X, a.held, a.stats, a.failure, r.X, r.held
    assert fail is None and st["unmet_steps"] == 0 and st["nsteps"] >= 1000
    assert _scaled(X, Xr) < 1e-8 and _scaled(out, outr) < 1e-8


def test_verification_of_a_dopri_run_uses_cvodes():
    r = prepare(2, "ladrc", noise_hold=0.001, t_final=0.5, method="dopri", verify=True).run()
    v = r.metadata["verification"]
    assert r.metadata["integrator"]["method"] == "dopri" and v["method"] == "adams"
    assert v["max_deviation"] < 1e-6


@pytest.mark.slow
@pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")), reason="no C compiler")
def test_compiled_dopri_step_gives_the_same_run(tmp_path, monkeypatch):
    monkeypatch.setenv("QUADADRC_CACHE", str(tmp_path))
    kw = {"noise_hold": 0.001, "t_final": 0.5, "method": "dopri"}
    a = prepare(2, "ladrc", compiled=True, **kw)
    b = prepare(2, "ladrc", **kw)
    ra = integrate(a.closed_loop, a.settings, a.disturbance, native=False)   # CasADi's dopri
    rb = integrate(b.closed_loop, b.settings, b.disturbance)
    assert len(list(tmp_path.glob("*.so"))) == 1
    np.testing.assert_allclose(ra.X, rb.X, rtol=1e-12, atol=1e-12)
    assert ra.stats["nsteps"] == rb.stats["nsteps"]

