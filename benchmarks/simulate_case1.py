"""Wall-time benchmark of the Case Study 1 simulation (controller "ladrc", 10 s).

Usage: python benchmarks/simulate_case1.py [--repeat N] [--json PATH]
"""
# What is measured, and why
# -------------------------
# quadadrc builds the whole closed loop (plant + LADRC + allocation + rotor saturation) once as a
# CasADi graph and integrates it with CVODES in ONE call over the whole output grid: the
# right-hand side, its Jacobian and the stepping all run in compiled code, with no Python in the
# loop. The usual alternative is scipy.integrate.solve_ivp with a Python right-hand side, here the
# very same CasADi Function cl.rhs(t, x, p) evaluated numerically, so every RHS evaluation goes
# through the Python interpreter. This script times
#   1. the build: quadadrc.sim.api.prepare(1, "ladrc") (the CasADi graph), the creation of the
#      CVODES integrator, and its first call, each separately;
#   2. one CVODES integration, integrate(cl, settings), with the graph already built
#      (median and min over --repeat runs);
#   3. solve_ivp (LSODA, RK45) on the same closed loop and output grid, AT EQUAL ACCURACY:
#      a CVODES reference at rtol=1e-12, atol=1e-14 gives the "true" final state; each peer uses
#      the loosest rtol in 1e-6 ... 1e-11 (atol = rtol*1e-2) whose scaled final-state error
#      max_i |x_i - x_ref,i| / max(1, |x_ref,i|) is <= that of the CVODES default run.
# The closed loop has rotor saturation (fmin/fmax), so it is only piecewise smooth; errors are
# therefore not monotone in the tolerance, which is why the tolerance is searched, not assumed.
# Times are reported, never asserted: they depend on the machine.

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from quadadrc.sim.api import prepare
from quadadrc.sim.simulator import _integrator, integrate, versions

REF_TOL = (1e-12, 1e-14)                        # (rtol, atol) of the reference run
PEER_RTOLS = [10.0 ** -k for k in range(6, 12)]  # 1e-6 ... 1e-11, atol = rtol * 1e-2
PEER_REPEATS = 3                                # solve_ivp is slow: a few repeats only


def final_error(x, x_ref):
    d = np.abs(np.asarray(x) - x_ref)
    return float(d.max()), float((d / np.maximum(1.0, np.abs(x_ref))).max())


def time_build():
    t0 = time.perf_counter()
    sc = prepare(1, "ladrc")
    cl, settings = sc.closed_loop, sc.settings
    t1 = time.perf_counter()
    F = _integrator(cl, settings.grid(), settings.rtol, settings.atol, settings.max_num_steps,
                    settings.method)
    t2 = time.perf_counter()
    F(x0=cl.x0, p=np.zeros(cl.dae["p"].numel()))
    t3 = time.perf_counter()
    return cl, settings, {"prepare_s": t1 - t0, "integrator_s": t2 - t1,
                          "build_s": t2 - t0, "first_call_s": t3 - t2}


def run_peer(cl, settings, method, rtol):
    p = np.zeros(cl.dae["p"].numel())
    rhs = lambda t, x: np.asarray(cl.rhs(t, x, p)).ravel()  # noqa: E731
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, settings.t_final), cl.x0, method=method, t_eval=settings.grid(),
                    rtol=rtol, atol=rtol * 1e-2)
    return sol, time.perf_counter() - t0


def bench_peer(cl, settings, method, x_ref, target):
    """Loosest rtol reaching ``target`` (scaled error), then the median of a few runs at it."""
    for rtol in PEER_RTOLS:
        sol, wall = run_peer(cl, settings, method, rtol)
        err = final_error(sol.y[:, -1], x_ref) if sol.success else (np.inf, np.inf)
        if err[1] <= target:
            reached = True
            break
    else:
        reached = False                           # the tightest one, with a note in the table
    walls = [wall] + [run_peer(cl, settings, method, rtol)[1] for _ in range(PEER_REPEATS - 1)]
    return {"method": method, "rtol": rtol, "atol": rtol * 1e-2, "reached_target": reached,
            "err_abs": err[0], "err_scaled": err[1], "nfev": int(sol.nfev),
            "wall_median_s": statistics.median(walls), "wall_min_s": min(walls),
            "repeats": len(walls)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20, help="CVODES repeats [20]")
    ap.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    args = ap.parse_args(argv)

    cl, settings, build = time_build()
    runs = [integrate(cl, settings) for _ in range(max(args.repeat, 1))]
    if runs[0].failure is not None:
        raise SystemExit(f"CVODES default run failed: {runs[0].failure}")
    ref = integrate(cl, settings, rtol=REF_TOL[0], atol=REF_TOL[1])
    if ref.failure is not None:
        raise SystemExit(f"CVODES reference run failed: {ref.failure}")
    x_ref = ref.X[-1]
    walls = [r.wall_s for r in runs]
    err = final_error(runs[0].X[-1], x_ref)
    cv = {"method": "CVODES (quadadrc)", "rtol": settings.rtol, "atol": settings.atol,
          "reached_target": True, "err_abs": err[0], "err_scaled": err[1],
          "nfev": runs[0].stats.get("nfevals"), "wall_median_s": statistics.median(walls),
          "wall_min_s": min(walls), "repeats": len(walls)}
    rows = [cv] + [bench_peer(cl, settings, m, x_ref, err[1]) for m in ("LSODA", "RK45")]
    for r in rows:
        r["speedup"] = r["wall_median_s"] / cv["wall_median_s"]
        r["real_time_factor"] = settings.t_final / r["wall_median_s"]

    print(f"Case Study 1, controller ladrc, t_final = {settings.t_final:g} s, "
          f"{settings.n_out} output points, {cl.n_states} states")
    print(f"build: prepare {build['prepare_s'] * 1e3:.1f} ms + CVODES integrator "
          f"{build['integrator_s'] * 1e3:.1f} ms = {build['build_s'] * 1e3:.1f} ms; "
          f"first call {build['first_call_s'] * 1e3:.1f} ms")
    print(f"reference: CVODES rtol={REF_TOL[0]:g}, atol={REF_TOL[1]:g}; "
          f"target scaled final-state error <= {err[1]:.2e} (CVODES default run)\n")
    head = (f"{'method':<18} {'rtol':>7} {'atol':>7} {'err abs':>9} {'err scaled':>10} "
            f"{'nfev':>6} {'median ms':>10} {'min ms':>8} {'n':>3} {'speed-up':>8} {'RTF':>7}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['method']:<18} {r['rtol']:>7.0e} {r['atol']:>7.0e} {r['err_abs']:>9.2e} "
              f"{r['err_scaled']:>10.2e} {r['nfev']:>6} {r['wall_median_s'] * 1e3:>10.2f} "
              f"{r['wall_min_s'] * 1e3:>8.2f} {r['repeats']:>3} {r['speedup']:>7.1f}x "
              f"{r['real_time_factor']:>7.0f}" + ("" if r["reached_target"] else
                                                  "  (target not reached; tightest rtol)"))
    print("\nspeed-up = peer median / CVODES median; RTF = real-time factor = "
          f"{settings.t_final:g} s / median wall time; nfev = RHS evaluations")

    if args.json:
        out = {"case": 1, "controller": "ladrc", "t_final": settings.t_final,
               "n_out": settings.n_out, "reference_tol": REF_TOL, "build": build,
               "results": rows, "machine": platform.platform(), "versions": versions()}
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
