"""quadadrc's CVODES path against the ways a user would otherwise integrate the same loop.

Usage: python benchmarks/peers.py [--repeat N] [--json PATH] [--quick]

Rows (10 s each):
- Case 1, ladrc: quadadrc (CVODES, one call) vs a hand-written NumPy right-hand side with
  scipy's solve_ivp (LSODA, RK45) and with python-control's nlsys + input_output_response;
- Case 1, bp-aladrc: quadadrc vs solve_ivp calling the CasADi right-hand side from Python
  (nobody writes the 201-state network and adaptive laws by hand; this is the fair peer);
- Case 2 with a 1 kHz noise hold (bp-aladrc, ladrc) and the 1 kHz sampled-data loop (ladrc,
  bp-aladrc): CVODES restarted at every interval (the default) against the one-step dopri
  solver, interpreted and compiled; the error there is over the whole trajectory.
Equal accuracy: every method's final state is compared with a CVODES run at rtol 1e-12; a peer's
tolerance is the loosest of 1e-6 .. 1e-11 that reaches quadadrc's error. No assertion on time.
"""
# The NumPy right-hand side below is a deliberate second copy of the LADRC loop (what a user
# writes by hand); it is checked against the CasADi graph before anything is timed.

from __future__ import annotations

import argparse
import json
import math
import platform
import time
import warnings

import numpy as np
from _common import repeats  # benchmarks/ is this script's own folder on sys.path
from scipy.integrate import solve_ivp

from quadadrc.analysis.studies.cases import prepare
from quadadrc.model.dynamics import CHANNELS
from quadadrc.sim.simulator import integrate

EVAL_BUDGET = 200_000    # a peer run needing more right-hand-side calls counts as failed
ROLL = np.array([-1.0, 1.0, 1.0, -1.0])
PITCH = np.array([-1.0, -1.0, 1.0, 1.0])
YAW = np.array([1.0, -1.0, 1.0, -1.0])


def numpy_ladrc_rhs(cl):
    """Hand-written NumPy closed loop: plant of Eq. 13, four LESOs, Eq. 20, allocation."""
    v = cl.vehicle
    c = cl.controller
    tun = [c.tuning(ch) for ch in CHANNELS]
    beta = np.array([t.leso_gains for t in tun])
    kp = np.array([t.kp for t in tun])
    kd = np.array([t.kd for t in tun])
    b0 = np.array([t.b0 for t in tun])
    r = np.array([cl.reference.final_values()[ch] for ch in CHANNELS])
    m, g, kf, arm = v.total_mass, v.g, v.drag, v.arm
    H = np.vstack([np.ones(4), ROLL, PITCH, YAW])
    scale = np.array([m, v.Ix / v.lift_coeff, v.Iy / v.lift_coeff, v.Iz / v.yaw_coeff])
    Minv = H.T * scale / 4.0
    Mx = np.vstack([np.ones(4) / m, ROLL * v.lift_coeff / v.Ix, PITCH * v.lift_coeff / v.Iy,
                    YAW * v.yaw_coeff / v.Iz])

    def f(t, x):
        phi, th, psi = x[3], x[4], x[5]
        vx, vy, vz, p, q, rr = x[6:12]
        y = x[[2, 3, 4, 5]]
        Z = x[12:24].reshape(4, 3)
        u = (kp * (r - Z[:, 0]) - kd * Z[:, 1] - Z[:, 2]) / b0
        cc = max(math.cos(phi) * math.cos(th), c.tilt_floor)
        U = np.array([u[0] / cc, u[1], u[2], u[3]])
        L = np.clip(Minv @ U, 0.0, v.lift_max)
        Ua = Mx @ L
        ua = np.array([Ua[0] * cc, Ua[1], Ua[2], Ua[3]])
        Lt = L.sum()
        cph, sph, cth, sth, cps, sps = (math.cos(phi), math.sin(phi), math.cos(th),
                                        math.sin(th), math.cos(psi), math.sin(psi))
        dx = np.empty(24)
        dx[0:6] = [vx, vy, vz, p, q, rr]
        dx[6] = (-kf * vx + Lt * (cps * sth * cph + sps * sph)) / m
        dx[7] = (-kf * vy + Lt * (sps * sth * cph - cps * sph)) / m
        dx[8] = (-kf * vz + Lt * cph * cth) / m - g
        dx[9] = (-arm * kf * p + v.lift_coeff * arm * ROLL @ L + (v.Iy - v.Iz) * q * rr) / v.Ix
        dx[10] = (-arm * kf * q + v.lift_coeff * arm * PITCH @ L + (v.Iz - v.Ix) * p * rr) / v.Iy
        dx[11] = (-kf * rr + v.yaw_coeff * YAW @ L + (v.Ix - v.Iy) * p * q) / v.Iz
        e = y - Z[:, 0]
        dZ = np.column_stack([Z[:, 1] + beta[:, 0] * e, Z[:, 2] + beta[:, 1] * e + b0 * ua,
                              beta[:, 2] * e])
        dx[12:24] = dZ.ravel()
        return dx

    return f


def _median_time(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def _err(x, ref):
    return float(np.max(np.abs(x - ref) / np.maximum(1.0, np.abs(ref))))


def _equal_accuracy(run_at, target, ref, tightest: int = 11):
    """Loosest rtol of 1e-6 .. 10^-tightest whose final-state error reaches ``target``."""
    last = None
    for k in range(6, tightest + 1):
        rtol = 10.0 ** -k
        try:
            x = run_at(rtol)
        except Exception:      # a peer that fails at a tolerance counts as not reaching it
            continue
        last = (rtol, _err(x, ref))
        if last[1] <= target:
            return last
    return last


def bench_case1(name, repeat, quick):
    sc = prepare(1, name)
    cl, settings = sc.closed_loop, sc.settings
    grid = settings.grid()
    t0 = time.perf_counter()
    sc2 = prepare(1, name)
    integrate(sc2.closed_loop, settings)          # build plus first call
    build = time.perf_counter() - t0
    ref = integrate(cl, settings, rtol=1e-12, atol=1e-14).X[-1]
    tq, res = _median_time(lambda: integrate(cl, settings).X[-1], repeat)
    target = _err(res, ref)
    rows = [{"case": f"Case 1, {name}", "method": "quadadrc CVODES (adams, one call)",
             "wall_ms": 1e3 * tq, "build_plus_first_ms": 1e3 * build, "error": target,
             "rtf": 10.0 / tq}]
    # The same with the right-hand side compiled to C (cached on disk after the first build).
    t0 = time.perf_counter()
    scc = prepare(1, name, compiled=True)
    integrate(scc.closed_loop, scc.settings, native=False)
    build_c = time.perf_counter() - t0
    tc, resc = _median_time(lambda: integrate(scc.closed_loop, scc.settings,
                                              native=False).X[-1], repeat)
    rows.append({"case": f"Case 1, {name}", "method": "quadadrc CVODES, compiled RHS (disk cache)",
                 "wall_ms": 1e3 * tc, "build_plus_first_ms": 1e3 * build_c,
                 "error": _err(resc, ref), "rtf": 10.0 / tc})
    # compiled=True: the whole run in one compiled call (sim/native.py)
    tn, resn = _median_time(lambda: integrate(scc.closed_loop, scc.settings).X[-1], repeat)
    rows.append({"case": f"Case 1, {name}", "method": "quadadrc compiled=True (whole-run "
                 "Dormand-Prince in C)", "wall_ms": 1e3 * tn, "error": _err(resn, ref),
                 "rtf": 10.0 / tn})
    if name == "ladrc":
        f = numpy_ladrc_rhs(cl)
        xt = cl.x0 + 0.01 * np.arange(cl.n_states)
        a = f(0.3, xt)
        b = np.asarray(cl.rhs(0.3, xt, np.zeros(4))).ravel()
        if not np.allclose(a, b, rtol=1e-12, atol=1e-12):
            raise SystemExit("the NumPy peer is not the same closed loop; refusing to time it")
        peer_rhs, label = f, "NumPy RHS"
    else:
        def peer_rhs(t, x, F=cl.rhs):
            return np.asarray(F(t, x, np.zeros(4))).ravel()
        label = "CasADi RHS called from Python"
    # The 201-state loop through a Python callback is slow at tight tolerances: LSODA only,
    # and the search stops at 1e-9 (the row says when the peer did not reach quadadrc's error).
    methods = ("LSODA",) if quick or name != "ladrc" else ("LSODA", "RK45")
    for method in methods:
        def at(rtol, method=method):
            calls = [0]

            def budgeted(t, x):     # at tight tolerances LSODA can crawl over the switches
                calls[0] += 1
                if calls[0] > EVAL_BUDGET:
                    raise RuntimeError(f"more than {EVAL_BUDGET} right-hand-side calls")
                return peer_rhs(t, x)
            return solve_ivp(budgeted, (0, 10.0), cl.x0, method=method, t_eval=grid,
                             rtol=rtol, atol=rtol * 1e-2).y[:, -1]
        found = _equal_accuracy(at, target, ref, 11 if name == "ladrc" else 9)
        if found is None:
            rows.append({"case": f"Case 1, {name}", "method": f"solve_ivp {method}, {label}",
                         "wall_ms": float("nan"), "note": "no tolerance finished"})
            continue
        rt, err = found
        tp, _ = _median_time(lambda rt=rt: at(rt), 1 if quick else 3)
        rows.append({"case": f"Case 1, {name}", "method": f"solve_ivp {method}, {label}",
                     "wall_ms": 1e3 * tp, "rtol": rt, "error": err, "rtf": 10.0 / tp,
                     "speedup": tp / tq, "reached": err <= target})
    if name == "ladrc":
        import control as ct
        sys = ct.nlsys(lambda t, x, u, params: f(t, x), None, states=cl.n_states, inputs=0,
                       outputs=cl.n_states, name="ladrc_numpy")

        def at(rtol):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                resp = ct.input_output_response(sys, grid, 0, cl.x0, solve_ivp_method="LSODA",
                                                solve_ivp_kwargs={"rtol": rtol,
                                                                  "atol": rtol * 1e-2})
            return np.asarray(resp.states)[:, -1]
        rt, err = _equal_accuracy(at, target, ref)
        tp, _ = _median_time(lambda rt=rt: at(rt), 1 if quick else 3)
        rows.append({"case": "Case 1, ladrc", "method": "python-control nlsys + "
                     "input_output_response (LSODA)", "wall_ms": 1e3 * tp, "rtol": rt,
                     "error": err, "rtf": 10.0 / tp, "speedup": tp / tq})
    return rows


def bench_other(repeat):
    """Held inputs and sampled data at 1 kHz: CVODES (the default, restarted at every
    interval) against the one-step dopri solver, interpreted and compiled. Build plus first
    call is timed twice for compiled rows: with an empty disk cache (cold: includes the C
    compile) and again in a fresh scenario (warm: the library is loaded from the cache)."""
    import os
    import tempfile

    from quadadrc.sim.simulator import scaled_deviation
    rows = []
    cases = (("Case 2 (1 kHz noise hold), bp-aladrc", 2, "bp-aladrc", {"noise_hold": 0.001}),
             ("Case 2 (1 kHz noise hold), ladrc", 2, "ladrc", {"noise_hold": 0.001}),
             ("sampled data 1 kHz, ladrc (zoh)", 1, "ladrc",
              {"ts": 0.001, "discretization": "zoh"}),
             ("sampled data 1 kHz, bp-aladrc", 1, "bp-aladrc", {"ts": 0.001}))
    configs = (("quadadrc CVODES adams (default), restarted per interval", "adams", False),
               ("quadadrc dopri 5(4), one-step", "dopri", False),
               ("quadadrc compiled=True (whole run in C, disk cache)", "dopri", True))
    old_cache = os.environ.get("QUADADRC_CACHE")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["QUADADRC_CACHE"] = cache
        try:
            for label, case, name, kw in cases:
                sr = prepare(case, name, rtol=1e-12, atol=1e-14, **kw)
                names = sr.closed_loop.state_names
                rr = sr.run()
                ref = np.column_stack([rr[n] for n in names])
                for mlabel, method, compiled in configs:
                    t0 = time.perf_counter()
                    sc = prepare(case, name, method=method, compiled=compiled, **kw)
                    sc.run()
                    build = time.perf_counter() - t0
                    row = {"case": label, "method": mlabel, "build_plus_first_ms": 1e3 * build}
                    if compiled:
                        t0 = time.perf_counter()
                        prepare(case, name, method=method, compiled=compiled, **kw).run()
                        row["build_plus_first_cold_ms"] = row["build_plus_first_ms"]
                        row["build_plus_first_ms"] = 1e3 * (time.perf_counter() - t0)
                    walls, r = [], None
                    for _ in range(repeat):
                        r = sc.run()
                        walls.append(r.metadata["integrator"]["wall_time_s"])
                    w = float(np.median(walls))
                    X = np.column_stack([r[n] for n in names])
                    row |= {"wall_ms": 1e3 * w, "rtf": 10.0 / w,
                            "error": float(scaled_deviation(X, ref).max()),
                            "stats": r.metadata["integrator"]["stats"]}
                    rows.append(row)
        finally:
            if old_cache is None:
                os.environ.pop("QUADADRC_CACHE", None)
            else:
                os.environ["QUADADRC_CACHE"] = old_cache
    return rows


def bench_lyapunov():
    from quadadrc.analysis import lyapunov as ly
    g = ly.exact_observer_graph(8.0)
    n = 100_000
    X, _ = ly.sample(g, ly.Region(), n, np.random.default_rng(0), 8.0, (5, 11), (0.5, 2.0))
    ly.evaluate(g, X, 8.0)                          # build the mapped functions once
    t0 = time.perf_counter()
    ly.evaluate(g, X, 8.0)
    dt = time.perf_counter() - t0
    # V' alone: the mapped function check() uses, through its buffer
    from quadadrc.sim.simulator import numpy_call
    maps, cache = ly._maps(g, n)
    args = {0: X.T, 1: ly._refs(g, n), 2: np.full(n, 8.0)}
    numpy_call(maps["Vdot"], args, 0, cache)
    t0 = time.perf_counter()
    numpy_call(maps["Vdot"], args, 0, cache)
    dv = time.perf_counter() - t0
    return [{"case": "Lyapunov V' (exact observer)", "method": "CasADi map, 2 threads, buffer",
             "wall_ms": 1e3 * dv, "evaluations_per_s": n / dv},
            {"case": "Lyapunov V, V', bound, lifts", "method": "lyapunov.evaluate (4 maps)",
             "wall_ms": 1e3 * dt, "evaluations_per_s": n / dt}]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeat", type=repeats, default=10)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer peers and repeats")
    a = ap.parse_args()
    rows = bench_case1("ladrc", a.repeat, a.quick) + bench_case1("bp-aladrc", a.repeat, a.quick)
    rows += bench_other(max(2, a.repeat // 3)) + bench_lyapunov()
    print(f"{'case':<40}{'method':<58}{'ms':>9}{'RTF':>9}{'speed-up':>10}{'error':>10}")
    for r in rows:
        sp = f"{r['speedup']:.1f}x" if "speedup" in r else ""
        err = f"{r['error']:.1e}" if "error" in r else ""
        extra = (f"  ({r['evaluations_per_s']:.2e} V'/s)" if "evaluations_per_s" in r else "")
        bf = f"  [build+first {r['build_plus_first_ms']:.0f} ms" if "build_plus_first_ms" in r \
            else ""
        if "build_plus_first_cold_ms" in r:
            bf += f", cold cache {r['build_plus_first_cold_ms']:.0f} ms"
        bf += "]" if bf else ""
        print(f"{r['case']:<40}{r['method']:<58}{r['wall_ms']:>9.2f}"
              f"{r.get('rtf', float('nan')):>9.0f}{sp:>10}{err:>10}{extra}{bf}")
    print("RTF = 10 s / wall time; speed-up = peer / quadadrc; error = final state against "
          "CVODES at rtol 1e-12, scaled by max(1, |x|); a peer row whose error is above "
          "quadadrc's did not reach equal accuracy within its tolerance search")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"machine": platform.platform(), "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
