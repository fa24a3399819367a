"""The whole-run compiled integrator (sim/native.py): what ``compiled=True`` runs.

Checked against CVODES, the toolkit's reference: the same status with the trajectory kept up
to the same event, every model option, and the accuracy bound -- against an rtol 1e-12
CVODES solution, the compiled run's error at the default tolerances is at most twice
CVODES' own."""

from __future__ import annotations

import shutil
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
    # same parameters and seed, to the last bit: the rows' metrics are computed in the batch's
    # compiled call (qa_run_metrics), with sim/metrics.py's operations in its order
    # (test_the_compiled_metrics_are_numpys_to_the_bit)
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


needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                              reason="needs a C compiler")


def _math_library():
    """native_math.h with entries over arrays, built like the integrators (their flags)."""
    import ctypes

    from quadadrc.sim.compiled import build_library, native_flags
    from quadadrc.sim.native import math_header
    entries = "".join(
        f"void qa_t_{n}(long k, const double *x, const double *y, double *a, double *b) "
        f"{{ for (long i = 0; i < k; i++) {{ {body} }} }}\n"
        for n, body in (("sincos", "qa_sincos(x[i], &a[i], &b[i]);"),
                        ("sin_cos", "a[i] = qa_sin(x[i]); b[i] = qa_cos(x[i]);"),
                        ("minmax", "a[i] = qa_fmin(x[i], y[i]); b[i] = qa_fmax(x[i], y[i]);")))
    lib = ctypes.CDLL(str(build_library("qa_mathtest", math_header() + entries,
                                        native_flags())))

    def call(name, x, y=None):
        x = np.ascontiguousarray(x, float)
        y = x if y is None else np.ascontiguousarray(y, float)
        a, b = np.empty_like(x), np.empty_like(x)
        getattr(lib, f"qa_t_{name}")(ctypes.c_long(len(x)), *(ctypes.c_void_p(v.ctypes.data)
                                                              for v in (x, y, a, b)))
        return a, b
    return call


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), np.finfo(float).tiny))


@needs_cc
def test_the_inlined_sine_and_cosine_are_within_one_ulp_of_libm():
    # the compiled path's trigonometry (sim/native_math.h, FreeBSD msun's algorithms): against
    # libm's through Python's math module, over every range of the reduction, each branch
    import math
    call = _math_library()
    rng = np.random.default_rng(11)
    scales = [1e-300, 1e-12, 2 ** -27, 1e-6, 0.5, 0.78, 0.79, 2.0, 4.0, 10.0, 100.0, 1e4,
              1e5, 1.6e6, 1.7e6, 1e10]
    x = np.concatenate([rng.uniform(-1, 1, 6000) * s for s in scales] + [
        np.arange(-2000, 2001) * (np.pi / 2),             # near multiples of pi/2: cancellation
        np.arange(-2000, 2001) * (np.pi / 4)])
    s, c = call("sincos", x)
    want_s = np.array([math.sin(v) for v in x])
    want_c = np.array([math.cos(v) for v in x])
    assert _ulps(s, want_s).max() <= 1.0 and _ulps(c, want_c).max() <= 1.0
    assert 0.0 < np.mean(s != want_s) < 0.1     # not libm itself (it would not be a test)
    s2, c2 = call("sin_cos", x)                 # a fused pair is the separate calls, to the bit
    assert np.array_equal(s, s2) and np.array_equal(c, c2)
    special = np.array([0.0, -0.0, 5e-324, -5e-324, np.pi / 4, np.inf, -np.inf, np.nan, 1e300])
    s, c = call("sincos", special)
    with np.errstate(invalid="ignore"):
        want_s, want_c = np.sin(special), np.cos(special)
    assert np.array_equal(np.signbit(s[:2]), [False, True])     # sin(-0) is -0
    assert np.array_equal(s, want_s, equal_nan=True) and np.array_equal(c, want_c, equal_nan=True)


@needs_cc
def test_the_inlined_minimum_and_maximum_keep_c99s_nan_rule():
    call = _math_library()
    rng = np.random.default_rng(12)
    x, y = rng.normal(size=(2, 1000))
    x[::7], y[::11] = np.nan, np.nan
    x[::13] = y[::13]
    lo, hi = call("minmax", x, y)
    assert np.array_equal(lo, np.fmin(x, y), equal_nan=True)
    assert np.array_equal(hi, np.fmax(x, y), equal_nan=True)


@needs_cc
def test_fast_math_rewrites_casadis_calls_and_keeps_their_values():
    import ctypes

    import casadi as ca

    from quadadrc.sim.compiled import build_library, native_flags
    from quadadrc.sim.native import fast_math, math_header
    x = ca.SX.sym("x", 3)
    f = ca.Function("qa_t", [x], [ca.vertcat(ca.sin(x[0]) * ca.cos(x[1]),
                                             ca.cos(x[0]) + ca.sin(x[1]),
                                             ca.sin(x[2]) - ca.cos(x[2]) * x[0],
                                             ca.cos(2 * x[1]), ca.fmax(x[0], x[1]),
                                             ca.fmin(x[1], x[2]))])
    cg = ca.CodeGenerator("qa_t", {"with_header": False})
    cg.add(f)
    code = fast_math(cg.dump())
    assert code.count("qa_sincos(") == 3 and code.count("=qa_cos(") == 1
    assert "=sin(" not in code and "=cos(" not in code
    assert "return qa_fmax(x, y);" in code and "return qa_fmin(x, y);" in code
    lib = ctypes.CDLL(str(build_library("qa_fastmath", math_header() + code, native_flags())))
    rng = np.random.default_rng(5)
    xs = np.concatenate([rng.uniform(-4, 4, (2000, 3)), rng.uniform(-1e4, 1e4, (1000, 3))])
    P = ctypes.POINTER(ctypes.c_double)
    xin, y = (ctypes.c_double * 3)(), (ctypes.c_double * 6)()
    arg, res = (P * 1)(ctypes.cast(xin, P)), (P * 1)(ctypes.cast(y, P))
    w = (ctypes.c_double * max(1, f.sz_w()))()
    iw = (ctypes.c_longlong * max(1, f.sz_iw()))()
    got = np.empty((len(xs), 6))
    for i, row in enumerate(xs):
        xin[:] = row
        assert lib.qa_t(arg, res, iw, w, 0) == 0
        got[i] = y[:]
    want = np.asarray(f.map(len(xs))(xs.T)).T       # CasADi's own evaluation (libm)
    # each output a product or sum of two values within one ulp: a few ulps of its scale
    assert np.max(np.abs(got - want) / (1 + np.abs(xs).max(axis=1, keepdims=True))) < 1e-15
    assert np.array_equal(got[:, 4:], want[:, 4:])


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


@needs_cc
def test_the_compiled_metrics_are_numpys_to_the_bit():
    # qa_run_metrics (native_dopri.c), what a compiled campaign's rows are made of, against
    # sim/metrics.py run_metrics on the same arrays: every branch (a step, none, a negative
    # one, never reaching 90 %, outside the band at the end, a NaN, noise), lengths around
    # numpy's pairwise blocks (8, 128), exactly equal
    import ctypes

    from quadadrc.sim import native
    from quadadrc.sim.metrics import N_RUN_METRICS, SETTLING_BAND, metrics_of_vector, run_metrics
    lib = ctypes.CDLL(str(native.native_loop(prepare(1, "ladrc").closed_loop.graph).path))
    rng = np.random.default_rng(21)
    for n in (1, 2, 7, 9, 129, 257, 2001):
        t = np.linspace(0.0, 10.0, n)
        e = 1.0 - np.exp(-t)
        shapes = [(e, np.ones(n)), (np.full(n, 0.3), np.full(n, 0.3)),
                  (-2.0 * e, np.full(n, -2.0)), (0.5 * e, np.ones(n)),
                  (e + 0.1 * np.sin(7 * t), np.ones(n)), (np.where(t > 5, np.nan, e), np.ones(n)),
                  (rng.normal(size=n), rng.normal(size=n)), (1.2 * e - 0.2 * e ** 3, np.ones(n))]
        for k in range(0, len(shapes), 2):
            runs = shapes[k:k + 2] * 2                            # four channels
            Y = np.ascontiguousarray(np.stack([y for y, _ in runs], axis=1))
            L = np.abs(rng.normal(5.0, 2.0, size=(n, 4)))
            if k == 4:
                L[n // 2, 1] = np.nan
            S = np.ascontiguousarray(np.hstack([np.stack([r for _, r in runs], axis=1), L]))
            out = np.empty(N_RUN_METRICS)
            i4 = (ctypes.c_int * 4)
            assert lib.qa_run_metrics(n, ctypes.c_void_p(t.ctypes.data),
                                      ctypes.c_void_p(Y.ctypes.data), 4, i4(0, 1, 2, 3),
                                      ctypes.c_void_p(S.ctypes.data), 8, i4(0, 1, 2, 3),
                                      i4(4, 5, 6, 7), ctypes.c_double(SETTLING_BAND),
                                      ctypes.c_void_p(out.ctypes.data)) == 0
            # the arrays laid out as trajectory_metrics stacks a single run's columns, C-ordered
            # (numpy sums such rows pairwise; the rows of an F-ordered array in sequence)
            want = run_metrics(t, *(np.ascontiguousarray(a.T)[None] for a in (Y, S[:, :4], L)))[0]
            assert repr(metrics_of_vector(out)) == repr(want), (n, k)


@needs_cc
def test_a_batch_keeps_the_trajectories_when_asked_and_they_are_the_single_runs():
    from quadadrc.model.dynamics import CHANNELS
    from quadadrc.sim import native
    scs = [prepare(1, "ladrc", compiled=True, t_final=2.0, load_mass=m) for m in (0.5, 4.0)]
    items = [(s.closed_loop, s.disturbance) for s in scs]
    lean = native.integrate_batch(items, scs[0].settings)
    full = native.integrate_batch(items, scs[0].settings, trajectories=True)
    assert lean.columns is None and lean.metric_signals is None and lean.metrics == full.metrics
    cols = [scs[0].closed_loop.state_names.index(ch) for ch in CHANNELS]
    for b, s in enumerate(scs):
        run, S = native.integrate_native(s.closed_loop, s.settings, s.disturbance, which=1)
        assert np.array_equal(full.columns[b], run.X[:, cols])
        assert np.array_equal(full.metric_signals[b], S)
        single = {k: v for k, v in s.run(metrics_only=True).metrics.items()
                  if k not in ("units", "status")}
        assert repr(full.metrics[b]) == repr(single)
