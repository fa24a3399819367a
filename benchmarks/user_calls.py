"""The calls users make, timed as they make them, beside the integration alone.

Usage: python benchmarks/user_calls.py [--repeat N] [--json PATH] [--quick]

Rows:
- ``simulate()`` in a loop, Case 1, a new load mass on every call (ladrc, bp-aladrc;
  interpreted and compiled): the whole call (validation, graph lookup, integration, signals,
  result assembly, metrics) and, beside it, the integration alone as ``integrate()`` reports it;
- the first call of a fresh Python process (``import quadadrc`` included), with the compiled
  cache warm;
- what CasADi's own timers cost on this machine: every right-hand-side call of its CVODES
  interface is timed with ``std::clock()`` whatever ``record_time`` says (casadi/casadi#2703),
  a ``clock_gettime(CLOCK_PROCESS_CPUTIME_ID)`` system call, cheap on some hosts and a few
  microseconds in some virtual machines: the same code's integration moves with it;
- campaigns of Case 1 over the load mass (ladrc, bp-aladrc; interpreted and with
  ``fixed = {compiled = true}``): scenarios per second on the local pool, start-up included,
  and on a 2-worker Dask ``LocalCluster`` (its start-up excluded: a cluster outlives a
  campaign).
Medians over ``--repeat`` runs. No assertion on time: this prints what it measures.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import repeats  # benchmarks/ is this script's own folder on sys.path

import quadadrc
from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.simulator import integrate


def _median(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def bench_simulate(name: str, compiled: bool, repeat: int) -> dict:
    loads = np.linspace(0.5, 5.5, repeat)
    quadadrc.simulate(1, name, compiled=compiled)                  # structure built once
    it = iter(np.tile(loads, 2))
    call = _median(lambda: quadadrc.simulate(1, name, load_mass=float(next(it)),
                                             compiled=compiled), repeat)
    sc = prepare(1, name, compiled=compiled)
    integrate(sc.closed_loop, sc.settings)
    alone = _median(lambda: integrate(sc.closed_loop, sc.settings), repeat)
    return {"row": f"simulate() loop, Case 1, {name}" + (", compiled" if compiled else ""),
            "call_ms": 1e3 * call, "integration_ms": 1e3 * alone, "rtf_call": 10.0 / call,
            "rtf_integration": 10.0 / alone}


def bench_first_call(name: str, compiled: bool = False) -> dict:
    code = ("import time; t0 = time.perf_counter(); import quadadrc; "
            f"quadadrc.simulate(1, {name!r}, compiled={compiled}); "
            "print(time.perf_counter() - t0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return {"row": f"first call of a process, Case 1, {name}"
                   + (", compiled, cache warm" if compiled else "") + " (import included)",
            "call_ms": 1e3 * float(out.split()[-1])}


def bench_timers(repeat: int) -> dict:
    """CasADi's timing overhead in the ladrc integration alone: two ``std::clock()`` calls per
    timed call (``OracleFunction::calc_function``), each as long as a process-CPU-time read
    here (measured through ``time.process_time``, the same system call, less the cost of a
    Python call of ``time.perf_counter``, a vDSO clock)."""
    n = 100_000

    def per_call(clock) -> float:
        t0 = time.perf_counter()
        for _ in range(n):
            clock()
        return (time.perf_counter() - t0) / n
    cpu = min(per_call(time.process_time) for _ in range(3))
    base = min(per_call(time.perf_counter) for _ in range(3))
    sc = prepare(1, "ladrc")
    run = integrate(sc.closed_loop, sc.settings)
    calls = run.stats.get("nfevals", 0) + run.stats.get("njevals", 0)
    alone = _median(lambda: integrate(sc.closed_loop, sc.settings), repeat)
    timers = 2 * calls * max(cpu - base, 0.0)
    return {"clock_us": 1e6 * cpu, "python_call_us": 1e6 * base, "timed_calls": calls,
            "timers_ms": 1e3 * timers, "integration_ms": 1e3 * alone,
            "share": timers / alone}


def bench_campaign(name: str, n: int, scheduler: str | None = None,
                   compiled: bool = False) -> dict:
    from quadadrc.analysis.studies.campaign import Campaign, run_campaign
    c = Campaign(name=f"bench-{name}", case=1, controller=name,
                 fixed={"compiled": True} if compiled else {},
                 grid={"load_mass": [float(v) for v in np.linspace(0.0, 6.0, n)]})
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        if scheduler == "dask":
            from distributed import Client, LocalCluster
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as lc, Client(lc) as cl:
                t0 = time.perf_counter()
                run_campaign(c, Path(d) / "r.jsonl", scheduler=cl, progress=False)
        else:
            run_campaign(c, Path(d) / "r.jsonl", progress=False)
        dt = time.perf_counter() - t0
    return {"row": f"campaign, Case 1, {name}, {n} scenarios, "
                   + ("Dask LocalCluster (2 workers)" if scheduler else "local pool")
                   + (", compiled" if compiled else ""),
            "call_ms": 1e3 * dt, "scenarios_per_s": n / dt}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeat", type=repeats, default=20)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer repeats and scenarios")
    a = ap.parse_args()
    rep = 5 if a.quick else a.repeat
    timers = bench_timers(rep)
    print(f"CasADi's timers here: a process-CPU-time read costs {timers['clock_us']:.2f} us "
          f"({timers['python_call_us']:.2f} us of it the Python call); the ladrc Case-1 "
          f"integration makes {timers['timed_calls']} timed calls, two reads each: about "
          f"{timers['timers_ms']:.2f} ms of its {timers['integration_ms']:.2f} ms "
          f"({100 * timers['share']:.0f} %), an overhead no CasADi option turns off "
          "(casadi/casadi#2703)")
    rows = [bench_simulate(n, c, rep) for n in ("ladrc", "bp-aladrc") for c in (False, True)]
    rows += [bench_first_call(n) for n in ("ladrc", "bp-aladrc")]
    sizes = {"ladrc": 200 if a.quick else 1000, "bp-aladrc": 40 if a.quick else 200}
    for compiled in (False, True):
        rows += [bench_campaign(n, sizes[n], compiled=compiled) for n in sizes]
        try:
            rows += [bench_campaign(n, sizes[n], "dask", compiled) for n in sizes]
        except ImportError:
            pass
    print(f"{'what':<84}{'user call [ms]':>16}{'integration alone [ms]':>24}{'x real time':>13}"
          f"{'scenarios/s':>13}")
    for r in rows:
        integ = f"{r['integration_ms']:.2f}" if "integration_ms" in r else ""
        rtf = f"{r['rtf_call']:.0f}" if "rtf_call" in r else ""
        sps = f"{r['scenarios_per_s']:.0f}" if "scenarios_per_s" in r else ""
        print(f"{r['row']:<84}{r['call_ms']:>16.2f}{integ:>24}{rtf:>13}{sps:>13}")
    print("user call: everything simulate() does (or the whole campaign, start-up included); "
          "integration alone: the CVODES call only; x real time: 10 s / user call")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        with open(a.json, "w") as fh:
            json.dump({"machine": platform.platform(), "casadi_timers": timers, "rows": rows},
                      fh, indent=1)


if __name__ == "__main__":
    main()
