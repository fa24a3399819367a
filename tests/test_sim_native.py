"""The whole-run compiled integrator (sim/native.py): what ``compiled=True`` runs.

Checked against CVODES, the toolkit's reference: the same status with the trajectory kept up
to the same event, every model option, and the accuracy bound -- against an rtol 1e-12
CVODES solution, the compiled run's error at the default tolerances is at most twice
CVODES' own."""

from __future__ import annotations

import shutil
import sys
import warnings

import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.simulator import integrate, scaled_deviation

pytestmark = pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")),
                                reason="no C compiler")
OUT = ("z", "phi", "theta", "psi")


def _outputs(r, n=None):
    return np.column_stack([r[c][:n] for c in OUT])


@pytest.mark.parametrize("case, name, kw", [
    (1, "ladrc", {}), (1, "bp-aladrc", {}), (2, "ladrc", {}), (3, "bp-aladrc", {}),
    (1, "dsadrc", {"kinematics": "rigid-body", "allocation": "decoupled"}),
    ("hover", "ladrc", {"wind": "dryden", "wind_speed": 6.0}),
    ("hover", "ladrc", {"wind": "gust"}),
    ("hover", "ladrc", {"motor_tau": 0.05, "sensor_delay": 0.02, "sensor_noise_z": 0.01}),
    ("hover", "bp-aladrc", {"payload": "suspended", "cable_cut_time": 5.0, "swing_angle": 0.3}),
    (1, "ladrc", {"drop_time": 4.0}), (1, "ladrc", {"ts": 0.001}),
    (1, "bp-ladrc", {"ts": 0.01}), (2, "ladrc", {"ts": 0.002, "discretization": "zoh"}),
])
@pytest.mark.slow
def test_error_at_the_default_tolerances_is_at_most_twice_cvodes(case, name, kw):
    sc = prepare(case, name, **kw)
    cl, st, P = sc.closed_loop, sc.settings, sc.disturbance
    ref = integrate(cl, st, P, rtol=1e-12, atol=1e-14, native=False)
    cvodes = integrate(cl, st, P, native=False)
    fast = integrate(cl, st.__class__(**(st.__dict__ | {"compiled": True})), P)
    assert fast.solver and fast.X.shape == ref.X.shape
    e_fast = scaled_deviation(fast.X, ref.X).max()
    e_cvodes = scaled_deviation(cvodes.X, ref.X).max()
    assert e_fast <= 2.0 * max(e_cvodes, 1e-12), (e_fast, e_cvodes)


@pytest.mark.slow
def test_random_campaign_scenarios_are_as_accurate_as_cvodes():
    # issue 21's bound over 1000 random campaign scenarios (load, both bandwidths, three
    # controllers; 3 s, the steps' transients and every lift saturation of Case 1). The
    # reference and CVODES' own run are CVODES on the compiled right-hand side (the same
    # steps as on the graph, to rounding: test_sim_compiled), 40 % cheaper for bp-aladrc.
    rng = np.random.default_rng(7)
    ratios = []
    for _ in range(1000):
        name = str(rng.choice(["ladrc", "dsadrc", "bp-aladrc"]))
        sc = prepare(1, name, load_mass=float(rng.uniform(0, 6)),
                     w0_scale=float(rng.uniform(0.5, 2.0)), wc_scale=float(rng.uniform(0.5, 1.5)),
                     t_final=3.0, compiled=True)
        cl, st = sc.closed_loop, sc.settings
        ref = integrate(cl, st, rtol=1e-12, atol=1e-14, native=False)
        e_cv = scaled_deviation(integrate(cl, st, native=False).X, ref.X).max()
        e_n = scaled_deviation(integrate(cl, st, native=True).X, ref.X).max()
        ratios.append(e_n / max(e_cv, 1e-12))
    assert len(ratios) == 1000 and max(ratios) <= 2.0, (max(ratios), int(np.argmax(ratios)))


@pytest.mark.parametrize("case, kw, status", [
    (1, {"kinematics": "rigid-body"}, "singular"),
    (1, {"kinematics": "rigid-body", "ts": 0.01}, "singular"),
    (1, {"max_num_steps": 3}, "failed"),
    (1, {"divergence_bound": 3.0}, "diverged"),          # z passes 3 m on its way to 6
])
def test_every_status_comes_the_same_with_the_trajectory_kept(case, kw, status):
    a = quadadrc.simulate(case, "ladrc", **kw)
    b = quadadrc.simulate(case, "ladrc", compiled=True, **kw)
    assert a.status == b.status == status
    fa, fb = a.metadata["failure"], b.metadata["failure"]
    if status == "failed":
        assert "max_num_steps" in fb["reason"] and len(b.t) >= 1
    else:                   # the event within one output step of CVODES'
        assert abs(fa["t"] - fb["t"]) <= 1.01 * b.metadata["settings"]["dt_out"] + 1e-9
        n = min(len(a.t), len(b.t))
        assert np.abs(_outputs(a, n) - _outputs(b, n)).max() < 1e-3
    assert np.all(np.isfinite(_outputs(b)))      # kept up to the event, not beyond


@pytest.mark.slow
def test_a_compiled_run_is_one_library_built_once_and_verified_by_cvodes(tmp_path, monkeypatch):
    monkeypatch.setenv("QUADADRC_CACHE", str(tmp_path))
    from quadadrc.sim.closed_loop import _GRAPHS
    _GRAPHS.clear()                              # build it in this cache
    r = quadadrc.simulate(1, "ladrc", compiled=True, verify=True, t_final=2.0)
    libs = sorted(tmp_path.glob("*.so"))
    assert [p.name.split("_")[1] for p in libs] == ["native"]
    v = r.metadata["verification"]
    assert r.metadata["integrator"]["method"] == "dopri5" and v["method"] == "adams"
    assert v["max_deviation"] < 1e-6
    mtime = libs[0].stat().st_mtime
    _GRAPHS.clear()
    quadadrc.simulate(1, "ladrc", compiled=True, load_mass=1.0, t_final=2.0)
    assert sorted(tmp_path.glob("*.so")) == libs and libs[0].stat().st_mtime == mtime


def test_the_signals_are_the_graph_s():
    # The signal columns the compiled call evaluates are those the graph's map gives.
    b = quadadrc.simulate(3, "bp-aladrc", compiled=True, t_final=3.0)
    sc = prepare(3, "bp-aladrc", t_final=3.0, compiled=True)
    from quadadrc.sim.simulator import assemble
    again = assemble(sc.closed_loop, sc.settings, integrate(sc.closed_loop, sc.settings),
                     sc.disturbance, sc.metadata)
    for name in ("L1", "L1_cmd", "u_z", "mass_hat", "z_ref", "load_mass", "kp_hat_phi"):
        np.testing.assert_allclose(b[name], again[name], rtol=1e-12, atol=1e-12)


def test_without_a_compiler_it_runs_as_before_and_says_so(monkeypatch):
    from quadadrc.sim import native, simulator
    monkeypatch.setattr(native, "native_available", lambda: False)
    simulator._warn_no_compiler.cache_clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        a = quadadrc.simulate(1, "ladrc", compiled=True, t_final=1.0)
        quadadrc.simulate(1, "ladrc", compiled=True, t_final=1.0)
    said = [w for w in caught if "no C compiler" in str(w.message)]
    assert len(said) == 1 and a.ok
    assert a.metadata["integrator"]["plugin"] == "cvodes"


@pytest.mark.slow
def test_a_compiled_campaign_s_rows_are_single_compiled_runs():
    # 1000 random scenarios; a row is the metrics of a single compiled simulate() with the
    # same parameters and seed, to the last bit (one code path: the rows' metrics come from
    # the same compiled call and the same step_metrics_rows)
    import json
    spec = {"name": "fast", "controller": "ladrc", "samples": 1000, "seed": 3,
            "fixed": {"compiled": True, "t_final": 3.0},
            "random": {"load_mass": {"dist": "uniform", "low": 0.0, "high": 6.0},
                       "w0_scale": {"dist": "uniform", "low": 0.6, "high": 1.6}}}
    run = quadadrc.campaign(spec, workers=2)
    assert run.ran == 1000 and {r["status"] for r in run.rows} == {"ok"}
    for row in run.rows[::1]:
        single = quadadrc.simulate(1, "ladrc", compiled=True, t_final=3.0, seed=row["seed"],
                                   **row["params"]).metrics
        expected = {k: v for k, v in single.items() if k != "units"}
        assert json.dumps(row["metrics"], sort_keys=True) == json.dumps(expected,
                                                                        sort_keys=True)


def test_the_switching_functions_are_the_kinks_in_the_state():
    import casadi as ca

    from quadadrc.sim.native import switching_functions
    x, p = ca.SX.sym("x"), ca.SX.sym("p")
    expr = ca.vertcat(ca.fmin(x, 1.0) + ca.fabs(x - 2.0), ca.if_else(x > 3.0, x * x, 0.0),
                      ca.fmax(p, 0.5))                  # p's clamp is no kink in time of x
    fns = ca.Function("s", [x, p], switching_functions(expr, x))
    # each function's zero is where its kink is, with a sign change across it
    zeros = sorted(float(z) for z in (1.0, 2.0, 3.0))
    found = []
    for k in range(fns.n_out()):
        def f(v, k=k):
            return float(fns(v, 0.0)[k])
        assert np.sign(f(-10.0)) != np.sign(f(10.0))
        a, b = -10.0, 10.0
        for _ in range(60):
            m = 0.5 * (a + b)
            a, b = (m, b) if np.sign(f(m)) == np.sign(f(a)) else (a, m)
        found.append(0.5 * (a + b))
    assert sorted(found) == pytest.approx(zeros, abs=1e-9)


@pytest.mark.parametrize("case, name", [(1, "ladrc"), (1, "bp-aladrc"), (2, "ladrc")])
def test_every_lift_saturation_entry_and_exit_is_a_located_kink(case, name):
    # counted on the CVODES trajectory (the reference): a lift clamped where its command is not
    r = quadadrc.simulate(case, name)
    changes = sum(int(np.count_nonzero(np.diff((np.abs(r[f"L{k}_cmd"] - r[f"L{k}"]) > 1e-9)
                                               .astype(int)))) for k in "1234")
    assert changes >= 1
    sc = prepare(case, name)
    run = integrate(sc.closed_loop, sc.settings.__class__(**(sc.settings.__dict__
                                                               | {"compiled": True})),
                    sc.disturbance)
    assert run.stats["kinks"] >= changes


@pytest.mark.skipif((shutil.which("cc") is None and shutil.which("gcc") is None)
                    or not sys.platform.startswith("linux"),
                    reason="needs a C compiler and a libm with sincos (glibc, musl)")
def test_the_fused_sine_and_cosine_are_the_separate_ones_to_the_bit():
    # the compiled path computes each sin/cos pair of one value with glibc's sincos: its
    # results must be the two calls' exactly (the trajectories stay what they were)
    import ctypes

    import casadi as ca

    from quadadrc.sim.compiled import build_library, native_flags
    from quadadrc.sim.native import SINCOS_PROTOTYPE, fuse_sincos
    x = ca.SX.sym("x", 3)
    f = ca.Function("qa_t", [x], [ca.vertcat(ca.sin(x[0]) * ca.cos(x[1]),
                                             ca.cos(x[0]) + ca.sin(x[1]),
                                             ca.sin(x[2]) - ca.cos(x[2]) * x[0])])
    cg = ca.CodeGenerator("qa_t", {"with_header": False})
    cg.add(f)
    src = cg.dump()
    fused = fuse_sincos(src)
    assert fused.count("sincos(") == 3 and "=sin(" not in fused and "=cos(" not in fused
    rng = np.random.default_rng(5)
    xs = np.concatenate([rng.uniform(-4, 4, (4000, 3)), rng.uniform(-1e4, 1e4, (2000, 3)),
                         rng.uniform(-1e-8, 1e-8, (1000, 3))])
    outs = []
    for name, code in (("qa_sep", src), ("qa_fused", SINCOS_PROTOTYPE + fused)):
        lib = ctypes.CDLL(str(build_library(name, code, native_flags())))
        P = ctypes.POINTER(ctypes.c_double)
        xin, y = (ctypes.c_double * 3)(), (ctypes.c_double * 3)()
        arg, res = (P * 1)(ctypes.cast(xin, P)), (P * 1)(ctypes.cast(y, P))
        w = (ctypes.c_double * max(1, f.sz_w()))()
        iw = (ctypes.c_longlong * max(1, f.sz_iw()))()
        got = np.empty_like(xs)
        for i, row in enumerate(xs):
            xin[:] = row
            assert lib.qa_t(arg, res, iw, w, 0) == 0
            got[i] = y[:]
        outs.append(got)
    assert np.array_equal(outs[0], outs[1])
    assert np.array_equal(outs[0], np.asarray(f.map(len(xs))(xs.T)).T)   # and CasADi's own


def test_the_reports_compiled_check_covers_every_compared_run():
    from quadadrc.analysis.studies.cases import CASES
    from quadadrc.analysis.studies.integrators import compiled_against_cvodes
    from quadadrc.sim.native import native_available
    if not native_available():
        assert compiled_against_cvodes() is None
        return
    checks = compiled_against_cvodes()
    assert [(c.case, c.controller) for c in checks] == [
        (k, n) for k in (1, 2, 3) for n in CASES[k].controllers]
    # the compiled path at default tolerances against CVODES' own: both within their errors
    assert all(0 < c.max_scaled_deviation < 1e-5 and c.compiled_s > 0 for c in checks)
