"""SUNDIALS called directly from C on the toolkit's generated right-hand side, beside the
compiled path (``compiled=True``: sim/native.py), all measured in one run on this machine.

Issue 21 named SUNDIALS CVODE called from C (without CasADi's call plumbing) as the other
candidate for the compiled path, to be measured if its headers can be had on a fresh machine
by the project's own files: the casadi wheel ships none; Debian's ``libsundials-dev`` (6.4.1
on this project's machines: ``apt-get install libsundials-dev``) has them. With it this script
builds, for one closed loop, the C that CasADi generates for the right-hand side (the same
``qa_f`` as the compiled path, kinks' switching functions included) and a driver calling

- CVODE, Adams at most order 5 with fixed-point iteration (the toolkit's CVODES settings),
  the output grid by CVODE's own interpolation, restarted (``CVodeReInit``) at every jump of
  a held input; optionally with CVODE's root finding on the switching functions, restarted at
  each kink (what the compiled path does with its own kink location);
- ARKODE's explicit Runge-Kutta stepper (ERKStep) with a built-in pair: Dormand-Prince 5(4),
  Verner 6(5) or Fehlberg 8(7), its Hermite interpolant for the grid, a stop at every jump
  (the step size carried over it): what a higher order buys where held inputs jump.

Both use SUNDIALS' weighted RMS error norm (the compiled path: the max norm), so rows are
compared at equal accuracy as well as at equal tolerance: each tolerance is tightened (halved)
until the run's error is at most the compiled path's. Error: the largest scaled deviation from
an rtol 1e-12 CVODES run (infinite for a run SUNDIALS gave up on: a negative flag). Medians
over interleaved rounds, each candidate's best of three calls in a round. No assertion on
time.

Usage: python benchmarks/sundials_direct.py [--repeat N] [--json PATH]
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
from _common import (  # benchmarks/ is this script's own folder on sys.path
    equal_accuracy,
    repeats,
    rounds,
)

from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim import native
from quadadrc.sim.closed_loop import N_DIST, pad_held
from quadadrc.sim.simulator import integrate, scaled_deviation

HEADERS = (Path("/usr/include/cvode/cvode.h"), Path("/usr/include/arkode/arkode_erkstep.h"))
LIBS = ("-lsundials_cvode", "-lsundials_arkode", "-lsundials_nvecserial")
TABLES = {"Dormand-Prince 5(4)": 8, "Verner 6(5)": 10, "Fehlberg 8(7)": 11}  # ARKODE_ERKTableID

DRIVER = r"""
#include <cvode/cvode.h>
#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

typedef struct {
    const casadi_real *arg[3];
    casadi_real *res[1];
    casadi_int iw[QA_SZ_IW + 1];
    casadi_real w[QA_SZ_W + 1];
    double p[QA_NP];
    double out[QA_NQ + QA_NSW + 1];
} qa_user;

static void qa_eval(qa_user *u, double t, const double *x) {
    u->arg[0] = &t; u->arg[1] = x; u->arg[2] = u->p; u->res[0] = u->out;
    qa_f(u->arg, u->res, u->iw, u->w, 0);
}

static int qa_rhs(realtype t, N_Vector y, N_Vector ydot, void *data) {
    qa_user *u = (qa_user *) data;
    qa_eval(u, t, N_VGetArrayPointer(y));
    memcpy(N_VGetArrayPointer(ydot), u->out, sizeof(double) * QA_NQ);
    return 0;
}

static int qa_roots(realtype t, N_Vector y, realtype *g, void *data) {
    qa_user *u = (qa_user *) data;
    qa_eval(u, t, N_VGetArrayPointer(y));
    memcpy(g, u->out + QA_NQ, sizeof(double) * QA_NSW);
    return 0;
}

/* The held inputs of output interval k (n_hold rows of QA_ND, or one row for the run). */
static void qa_hold(qa_user *u, int n_hold, const double *D, int k) {
    memcpy(u->p, D + (size_t) (n_hold > 1 ? k : 0) * QA_ND, sizeof(double) * QA_ND);
}

/* A run's start: the context, the numbers and the first held inputs, the state vector at x0
 * (and X's first row); 0 if the context cannot be made. */
static int qa_begin(SUNContext *ctx, qa_user *u, N_Vector *y, const double *x0, int n_hold,
                    const double *D, const double *theta, double *X) {
    if (SUNContext_Create(NULL, ctx)) return 0;
    memcpy(u->p + QA_ND, theta, sizeof(double) * QA_NTH);
    qa_hold(u, n_hold, D, 0);
    *y = N_VNew_Serial(QA_NQ, *ctx);
    memcpy(N_VGetArrayPointer(*y), x0, sizeof(double) * QA_NQ);
    memcpy(X, x0, sizeof(double) * QA_NQ);
    return 1;
}

static void qa_end(SUNContext *ctx, N_Vector y) {
    N_VDestroy(y);
    SUNContext_Free(ctx);
}

/* CVODE's counters restart with CVodeReInit: added up before each restart and at the end
 * (evaluations, steps, error-test failures, root-function evaluations). */
static void qa_cvode_counts(void *mem, int roots, long *sum) {
    long nfe = 0, nst = 0, netf = 0, nge = 0;
    CVodeGetNumRhsEvals(mem, &nfe);
    CVodeGetNumSteps(mem, &nst);
    CVodeGetNumErrTestFails(mem, &netf);
    if (roots && QA_NSW) CVodeGetNumGEvals(mem, &nge);
    sum[0] += nfe; sum[1] += nst; sum[2] += netf; sum[3] += nge;
}

/* CVODE (Adams, order <= 5, fixed-point iteration) over the grid; X[n_out * QA_NQ];
 * stats: rhs evaluations, steps, error-test failures, roots. Returns the last flag. */
int qa_cvode(int n_out, const double *grid, const double *x0, int n_hold, const double *D,
             const double *theta, double rtol, double atol, long max_steps, int roots,
             double *X, long *stats) {
    SUNContext ctx;
    qa_user u;
    N_Vector y;
    SUNNonlinearSolver nls;
    void *mem;
    double t = grid[0];
    int k, flag = 0;
    long nroots = 0;
    long sum[4] = {0, 0, 0, 0};
    if (!qa_begin(&ctx, &u, &y, x0, n_hold, D, theta, X)) return -100;
    mem = CVodeCreate(CV_ADAMS, ctx);
    CVodeSetErrFile(mem, NULL);          /* failures are reported by the flag */
    CVodeInit(mem, qa_rhs, t, y);
    CVodeSStolerances(mem, rtol, atol);
    nls = SUNNonlinSol_FixedPoint(y, 0, ctx);
    CVodeSetNonlinearSolver(mem, nls);
    CVodeSetMaxOrd(mem, 5);
    CVodeSetMaxNumSteps(mem, max_steps);
    CVodeSetUserData(mem, &u);
    if (roots && QA_NSW) CVodeRootInit(mem, QA_NSW, qa_roots);
    for (k = 1; k < n_out; k++) {
        if (n_hold > 1) {                 /* the input jumps at grid[k - 1]: restart there */
            qa_hold(&u, n_hold, D, k - 1);
            if (k > 1) {
                qa_cvode_counts(mem, roots, sum);
                CVodeReInit(mem, t, y);
            }
            CVodeSetStopTime(mem, grid[k]);
        }
        do {
            flag = CVode(mem, grid[k], y, &t, CV_NORMAL);
            if (flag == CV_ROOT_RETURN) {  /* a kink: restart the multistep history there */
                nroots++;
                qa_cvode_counts(mem, roots, sum);
                CVodeReInit(mem, t, y);
            }
        } while (flag == CV_ROOT_RETURN);
        if (flag < 0) break;
        memcpy(X + (size_t) k * QA_NQ, N_VGetArrayPointer(y), sizeof(double) * QA_NQ);
    }
    qa_cvode_counts(mem, roots, sum);
    stats[0] = sum[0] + sum[3]; stats[1] = sum[1]; stats[2] = sum[2]; stats[3] = nroots;
    stats[4] = k;
    CVodeFree(&mem);
    SUNNonlinSolFree(nls);
    qa_end(&ctx, y);
    return flag;
}

/* ARKODE ERKStep with built-in table `table` over the grid, stopping at every jump of a held
 * input with the step size carried over it. Stats as qa_cvode's. */
int qa_erk(int n_out, const double *grid, const double *x0, int n_hold, const double *D,
           const double *theta, double rtol, double atol, long max_steps, int table,
           double *X, long *stats) {
    SUNContext ctx;
    qa_user u;
    N_Vector y;
    void *mem;
    double t = grid[0], h = 0.0;
    int k, flag = 0;
    long nfe = 0, nst = 0, netf = 0;
    if (!qa_begin(&ctx, &u, &y, x0, n_hold, D, theta, X)) return -100;
    mem = ERKStepCreate(qa_rhs, t, y, ctx);
    ERKStepSetErrFile(mem, NULL);
    ERKStepSetTableNum(mem, (ARKODE_ERKTableID) table);
    ERKStepSStolerances(mem, rtol, atol);
    ERKStepSetMaxNumSteps(mem, max_steps);
    ERKStepSetUserData(mem, &u);
    for (k = 1; k < n_out; k++) {
        if (n_hold > 1) {
            qa_hold(&u, n_hold, D, k - 1);
            if (k > 1) {
                ERKStepGetLastStep(mem, &h);
                ERKStepSetInitStep(mem, h);
                ERKStepReset(mem, t, y);
            }
            ERKStepSetStopTime(mem, grid[k]);
        }
        flag = ERKStepEvolve(mem, grid[k], y, &t, ARK_NORMAL);
        if (flag < 0) break;
        memcpy(X + (size_t) k * QA_NQ, N_VGetArrayPointer(y), sizeof(double) * QA_NQ);
    }
    ERKStepGetNumRhsEvals(mem, &nfe);
    ERKStepGetNumSteps(mem, &nst);
    ERKStepGetNumErrTestFails(mem, &netf);
    stats[0] = nfe; stats[1] = nst; stats[2] = netf; stats[3] = 0; stats[4] = k;
    ERKStepFree(&mem);
    qa_end(&ctx, y);
    return flag;
}
"""

_D = ctypes.POINTER(ctypes.c_double)
_L = ctypes.POINTER(ctypes.c_long)


def available() -> str | None:
    """Why SUNDIALS cannot be used here (None: it can)."""
    missing = [str(h) for h in HEADERS if not h.exists()]
    if missing:
        return (f"no SUNDIALS headers ({missing[0]}); on Debian: apt-get install "
                "libsundials-dev")
    if not (shutil.which("cc") or shutil.which("gcc")):
        return "no C compiler"
    return None


def build(cl) -> ctypes.CDLL:
    """The driver for ``cl``'s structure, built once into build/bench/ (keyed by its source)."""
    g = cl.graph
    t, x, p = g.dae["t"], g.dae["x"], g.dae["p"]
    if g.dae.get("quad") is not None:
        raise ValueError("the rigid body's guard is not driven here (paper kinematics only)")
    f, nsw = native._rhs_with_kinks(t, x, p, g.dae["ode"], None)
    cg = ca.CodeGenerator("qa_sundials.c", {"with_header": False})
    cg.add(f)
    sz_arg, sz_res, sz_iw, sz_w = f.sz_arg(), f.sz_res(), f.sz_iw(), f.sz_w()
    assert sz_arg <= 3 and sz_res <= 1, (sz_arg, sz_res)
    head = "".join(f"#define {k} {v}\n" for k, v in {
        "QA_NQ": x.numel(), "QA_ND": N_DIST, "QA_NP": p.numel(), "QA_NTH": p.numel() - N_DIST,
        "QA_NSW": nsw, "QA_SZ_IW": sz_iw, "QA_SZ_W": sz_w}.items())
    src = cg.dump() + "\n#include <string.h>\n" + head + DRIVER
    key = hashlib.sha1(src.encode()).hexdigest()[:16]
    out = Path(__file__).resolve().parents[1] / "build" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    lib = out / f"qa_sundials_{key}.so"
    if not lib.exists():
        c_file = out / f"qa_sundials_{key}.c"
        c_file.write_text(src)
        cc = shutil.which("cc") or shutil.which("gcc")
        tmp = lib.with_suffix(".tmp.so")
        subprocess.run([cc, "-O3", "-march=native", "-ffp-contract=off", "-fPIC", "-shared",
                        "-o", str(tmp), str(c_file), *LIBS, "-lm"], check=True)
        os.replace(tmp, lib)
    dll = ctypes.CDLL(str(lib))
    for name in ("qa_cvode", "qa_erk"):
        fn = getattr(dll, name)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_int, _D, _D, ctypes.c_int, _D, _D, ctypes.c_double,
                       ctypes.c_double, ctypes.c_long, ctypes.c_int, _D, _L]
    return dll


def _ptr(a, kind=_D):
    return a.ctypes.data_as(kind)


class Driver:
    """One closed loop's runs through the driver: ``cvode(rtol, atol, roots)`` and
    ``erk(rtol, atol, table)``, each (trajectory, stats)."""

    def __init__(self, sc):
        self.cl, self.st = sc.closed_loop, sc.settings
        self.dll = build(self.cl)
        self.grid = np.ascontiguousarray(self.st.grid())
        P = np.zeros(N_DIST) if sc.disturbance is None else np.asarray(sc.disturbance, float)
        self.D = np.ascontiguousarray(pad_held(P.T).T, float).reshape(-1, N_DIST)
        self.theta = np.ascontiguousarray(self.cl.theta, float)
        self.x0 = np.ascontiguousarray(self.cl.x0, float)

    def _call(self, fn, rtol, atol, extra):
        X = np.full((len(self.grid), len(self.x0)), np.nan)
        stats = np.zeros(5, np.int64)
        flag = fn(len(self.grid), _ptr(self.grid), _ptr(self.x0), self.D.shape[0],
                  _ptr(self.D), _ptr(self.theta), rtol, atol, 10 ** 7, extra, _ptr(X),
                  _ptr(stats, _L))
        return X, {"flag": int(flag), "evaluations": int(stats[0]), "steps": int(stats[1]),
                   "error_test_failures": int(stats[2]), "roots": int(stats[3])}

    def cvode(self, rtol, atol, roots=False):
        return self._call(self.dll.qa_cvode, rtol, atol, int(roots))

    def erk(self, rtol, atol, table):
        return self._call(self.dll.qa_erk, rtol, atol, table)


def _error(result, ref) -> float:
    """The run's largest scaled deviation from ``ref``; infinite when it failed (a negative
    flag: SUNDIALS stopped before the end)."""
    X, s = result
    if s["flag"] < 0 or not np.isfinite(X).all():
        return np.inf
    return float(scaled_deviation(X, ref).max())


def bench(case, name: str, repeat: int) -> list[dict]:
    sc = prepare(case, name, compiled=True)
    cl, st, dist = sc.closed_loop, sc.settings, sc.disturbance
    ref = integrate(cl, st, dist, rtol=1e-12, atol=1e-14, native=False).X
    drv = Driver(sc)
    rt, at = st.rtol, st.atol
    fast = native.integrate_native(cl, st, dist)[0]
    e_fast = float(scaled_deviation(fast.X, ref).max())
    cands = {"CVODE Adams": lambda r, a: drv.cvode(r, a),
             "CVODE Adams, roots at the kinks": lambda r, a: drv.cvode(r, a, True)}
    cands |= {f"ARKODE ERK {k}": (lambda r, a, v=v: drv.erk(r, a, v)) for k, v in TABLES.items()}
    rows, fns = [], {"quadadrc compiled": lambda: native.integrate_native(cl, st, dist)}
    info = {"quadadrc compiled": {"evaluations": fast.stats["nfevals"],
                                  "steps": fast.stats["nsteps"], "error": e_fast}}
    for label, run in cands.items():
        X, s = run(rt, at)
        tol = equal_accuracy(lambda r, run=run: _error(run(r, r / 100), ref), e_fast)
        Xe, se = run(tol, tol / 100)
        info[label] = s | {"error": _error((X, s), ref)}
        fns[label] = lambda run=run: run(rt, at)
        if _error((Xe, se), ref) <= e_fast:
            info[label + " at equal accuracy"] = se | {"rtol": tol,
                                                       "error": _error((Xe, se), ref)}
            fns[label + " at equal accuracy"] = lambda run=run, tol=tol: run(tol, tol / 100)
        else:           # no tolerance down to 1e-13 reached it (or the runs failed)
            rows.append({"row": f"Case {case} {name}: {label} at equal accuracy",
                         "reached": False, "error_at_1e-13": _error((Xe, se), ref)})
    t = rounds(fns, repeat)
    for label, sec in t.items():
        rows.append({"row": f"Case {case} {name}: {label}", "ms": 1e3 * sec,
                     "x_compiled": sec / t["quadadrc compiled"]} | info[label])
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=repeats, default=9)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    why = available()
    if why:
        print(f"skipped: {why}")
        return
    state = {"machine": platform.platform(), "cpus": os.cpu_count(),
             "load_average": os.getloadavg(),
             "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")}
    print(f"machine: {state}")
    rows = []
    for case, name in ((1, "ladrc"), (1, "bp-aladrc"), (2, "ladrc"), (2, "bp-aladrc")):
        rows += bench(case, name, a.repeat)
    for r in rows:
        vals = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                         for k, v in r.items() if k != "row")
        print(f"{r['row']}: {vals}")
    if a.json:
        Path(a.json).write_text(json.dumps({"state": state, "rows": rows}, indent=2))


if __name__ == "__main__":
    sys.exit(main())
