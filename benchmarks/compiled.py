"""The compiled path (``compiled=True``: sim/native.py) against its limit and its peers, all
measured in one run on this machine.

Usage: python benchmarks/compiled.py [--repeat N] [--json PATH] [--quick]

Rows:
- the arithmetic limit of a Case-1 run: the compiled right-hand side's measured cost (in a
  loop at one state, and over the states the run visits) times the evaluations a
  Dormand-Prince 5(4) integration needs at rtol 1e-8, atol 1e-10 (max norm): the numba
  peer's count for ladrc; for bp-aladrc (nobody writes its 201 states by hand) the count of
  quadadrc's own compiled run (the same method at the same tolerance, its kink location's
  evaluations included);
- the integration: quadadrc compiled, the numba peer (benchmarks/numba_peer.py) at 1e-8 and
  at the tolerance that reaches quadadrc's accuracy, and CVODES (the interpreted default);
- ``simulate(compiled=True)`` in a loop, a new load each call, beside the numba peer's whole
  call (a new parameter vector, its integration), and the first call of a new process with
  the compile cache warm, for every built-in controller;
- campaigns of Case 1 (``compiled = true``) on 2 local workers, start-up included;
- Case 2 (10 ms noise holds), the 1 kHz sampled loop and hover in Dryden turbulence: real-time
  factors.
Medians over interleaved rounds, each candidate's best of three calls in a row in a round
(benchmarks/_common.py ``rounds``); each error is the largest scaled deviation from a CVODES run
at rtol 1e-12. The machine's state is printed first (load average): the same code's figures
move with it. No assertion on time.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import equal_accuracy, per_call_ns, repeats, rounds
from user_calls import bench_first_call

import quadadrc
from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim import native
from quadadrc.sim.simulator import integrate, scaled_deviation


def rhs_ns(cl) -> float:
    """The compiled right-hand side's cost [ns], from the library's own loop."""
    loop = native.native_loop(cl.graph)
    f = ctypes.CDLL(str(loop.path)).qa_bench_f
    f.restype = ctypes.c_double
    f.argtypes = [ctypes.c_long, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p]
    x = np.ascontiguousarray(np.r_[cl.x0, np.zeros(loop.nq - loop.nx)])
    p = np.concatenate([np.zeros(native.N_DIST), cl.theta])
    return per_call_ns(lambda n: f(n, 0.3, native._addr(x), native._addr(p)), 200_000)


def rhs_ns_over_run(cl, st) -> float:
    """The same cost [ns] over the states a Case-1 run visits (its output rows in turn, each
    at its own time): the arithmetic of the integration's own evaluations, whose branches and
    function arguments change from call to call (the loop above repeats one state)."""
    loop = native.native_loop(cl.graph)
    run, _ = native.integrate_native(cl, st)
    f = ctypes.CDLL(str(loop.path)).qa_bench_f_rows
    f.restype = ctypes.c_double
    f.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                  ctypes.c_void_p]
    X = np.ascontiguousarray(np.c_[run.X, np.zeros((len(run.X), loop.nq - loop.nx))])
    T = np.ascontiguousarray(st.grid()[:len(X)])
    p = np.concatenate([np.zeros(native.N_DIST), cl.theta])
    return per_call_ns(lambda n: f(n, len(X), native._addr(T), native._addr(X),
                                   native._addr(p)), 200_000)


def _native(cl, st):
    return native.integrate_native(cl, st)[0]


def bench_case1(name: str, repeat: int) -> list[dict]:
    sc = prepare(1, name, compiled=True)
    cl, st = sc.closed_loop, sc.settings
    ref = integrate(cl, st, rtol=1e-12, atol=1e-14, native=False).X
    cv = integrate(cl, st, native=False)
    fast = _native(cl, st)
    ns = rhs_ns(cl)
    ns_run = rhs_ns_over_run(cl, st)
    fns = {"compiled": lambda: _native(cl, st),
           "cvodes": lambda: integrate(cl, st, native=False)}
    peer = None
    if name == "ladrc":
        import numba_peer as npr
        if npr.numba is not None:
            npr.check_against_graph(cl)
            X8, n8 = npr.run_peer(cl, st, 1e-8, 1e-10)
            e_fast = scaled_deviation(fast.X, ref).max()
            # the peer's tolerance that reaches the compiled run's accuracy
            tol = equal_accuracy(lambda r: scaled_deviation(
                npr.run_peer(cl, st, r, r / 100)[0], ref).max(), e_fast, floor=1e-12)
            peer = {"evals_1e-8": n8, "error_1e-8": float(scaled_deviation(X8, ref).max()),
                    "equal_accuracy_rtol": tol, "rhs_ns": npr.rhs_ns(cl)}
            fns["numba_1e-8"] = lambda: npr.run_peer(cl, st, 1e-8, 1e-10)
            fns["numba_equal"] = lambda: npr.run_peer(cl, st, tol, tol / 100)
    t = rounds(fns, repeat)
    evals_limit = peer["evals_1e-8"] if peer else fast.stats["nfevals"]
    limit_ms = 1e-6 * ns * evals_limit
    limit_run_ms = 1e-6 * ns_run * evals_limit
    rows = [{"row": f"Case 1 {name}: the arithmetic limit", "rhs_ns": ns,
             "evaluations": evals_limit, "ms": limit_ms,
             "evaluations_from": "numba peer at 1e-8" if peer else
                                 "Dormand-Prince at 1e-8 (quadadrc's compiled run)"},
            {"row": f"Case 1 {name}: the arithmetic limit, the right-hand side timed over "
                    "the run's states", "rhs_ns": ns_run, "evaluations": evals_limit,
             "ms": limit_run_ms},
            {"row": f"Case 1 {name}: compiled", "ms": 1e3 * t["compiled"],
             "evaluations": fast.stats["nfevals"],
             "error": float(scaled_deviation(fast.X, ref).max()),
             "x_limit": 1e3 * t["compiled"] / limit_ms,
             "x_limit_over_run": 1e3 * t["compiled"] / limit_run_ms},
            {"row": f"Case 1 {name}: CVODES (interpreted, default)", "ms": 1e3 * t["cvodes"],
             "evaluations": cv.stats.get("nfevals"),
             "error": float(scaled_deviation(cv.X, ref).max())}]
    if peer:
        rows += [{"row": "Case 1 ladrc: numba peer at 1e-8", "ms": 1e3 * t["numba_1e-8"],
                  "evaluations": peer["evals_1e-8"], "error": peer["error_1e-8"],
                  "rhs_ns": peer["rhs_ns"]},
                 {"row": f"Case 1 ladrc: numba peer at equal accuracy (rtol "
                         f"{peer['equal_accuracy_rtol']:.2g})", "ms": 1e3 * t["numba_equal"]}]
    return rows


def bench_simulate(name: str, repeat: int) -> dict:
    quadadrc.simulate(1, name, compiled=True)
    loads = iter(np.tile(np.linspace(0.5, 5.5, 37), 100))
    fns = {"simulate": lambda: quadadrc.simulate(1, name, compiled=True,
                                                 load_mass=float(next(loads)))}
    if name == "ladrc":
        import numba_peer as npr
        if npr.numba is not None:
            fns["peer"] = _peer_call(npr)
    t = rounds(fns, repeat)
    return {"row": f"simulate(1, {name!r}, compiled=True), a new load each call",
            "ms": 1e3 * t["simulate"],
            "peer_ms": 1e3 * t["peer"] if "peer" in t else None,
            "x_peer": t["simulate"] / t["peer"] if "peer" in t else None}


def _peer_call(npr):
    """The numba peer's whole call as its user writes it, a new load each call: the
    parameter vector with the new take-off mass, the trajectory's array, the integration
    at 1e-8 (its trajectory only: no signals, metrics or checks)."""
    sc = prepare(1, "ladrc")
    cl, st = sc.closed_loop, sc.settings
    base = npr.parameters(cl)
    # the load enters the hand-written loop only through the take-off mass P[0]
    other = prepare(1, "ladrc", load_mass=1.25).closed_loop
    check = base.copy()
    check[0] = other.vehicle.total_mass
    assert np.array_equal(check, npr.parameters(other)), "the peer's vector moved elsewhere"
    _, run = npr.funcs()
    grid, x0 = st.grid(), np.asarray(cl.x0, float)
    m_vehicle = cl.vehicle.vehicle_mass
    loads = iter(np.tile(np.linspace(0.5, 5.5, 37), 100))

    def call():
        P = base.copy()
        P[0] = m_vehicle + float(next(loads))
        X = np.empty((len(grid), len(x0)))
        run(grid, x0, P, 1e-8, 1e-10, X)
        return X
    return call


def bench_campaign(name: str, n: int) -> dict:
    spec = {"name": "bench", "controller": name, "fixed": {"compiled": True},
            "grid": {"load_mass": list(np.round(np.linspace(0.0, 6.0, n), 9))}}
    quadadrc.campaign(spec | {"grid": {"load_mass": [1.0]}}, workers=1)   # cache warm
    t0 = time.perf_counter()
    run = quadadrc.campaign(spec, workers=2)
    dt = time.perf_counter() - t0
    return {"row": f"campaign, Case 1 {name}, {n} scenarios, 2 workers, start-up included",
            "scenarios_per_s": n / dt, "ok": sum(r["status"] == "ok" for r in run.rows)}


def bench_rtf(repeat: int) -> list[dict]:
    rows = []
    for case, kw, T, label in ((2, {}, 10.0, "Case 2 (10 ms noise holds)"),
                               (1, {"ts": 0.001}, 10.0, "Case 1 at a 1 kHz sampled controller"),
                               ("hover", {"wind": "dryden", "wind_speed": 6.0}, 20.0,
                                "hover in Dryden turbulence (5 ms wind holds)")):
        for name in ("ladrc", "dsadrc", "bp-ladrc", "bp-aladrc"):
            sc = prepare(case, name, compiled=True, **kw)
            integrate(sc.closed_loop, sc.settings, sc.disturbance)
            t = rounds({"c": lambda sc=sc: integrate(sc.closed_loop, sc.settings,
                                                           sc.disturbance)}, max(3, repeat // 3))
            rows.append({"row": f"{label}, {name}: integration", "ms": 1e3 * t["c"],
                         "real_time_factor": T / t["c"]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=repeats, default=15)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller campaigns")
    a = ap.parse_args()
    repeat = 5 if a.quick else a.repeat
    state = {"machine": platform.platform(), "cpus": os.cpu_count(),
             "load_average": os.getloadavg(), "python": platform.python_version(),
             "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")}
    print(f"machine: {state}")
    rows = []
    for name in ("ladrc", "bp-aladrc"):
        rows += bench_case1(name, repeat)
    for name in ("ladrc", "bp-aladrc"):
        rows.append(bench_simulate(name, repeat * 4))
    for name in ("ladrc", "dsadrc", "bp-ladrc", "bp-aladrc", "bp-aladrc-nomass"):
        bench_first_call(name, compiled=True)        # the compile cache warm for this one
        rows.append(bench_first_call(name, compiled=True))
    n = 2000 if a.quick else 20000
    rows += [bench_campaign("ladrc", n), bench_campaign("bp-aladrc", n // 4)]
    rows += bench_rtf(repeat)
    for r in rows:
        vals = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                         for k, v in r.items() if k != "row" and v is not None)
        print(f"{r['row']}: {vals}")
    if a.json:
        Path(a.json).write_text(json.dumps({"state": state, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
