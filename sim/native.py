"""The whole run in one compiled call: the closed loop's right-hand side and signals as the C
that CasADi generates for them, with an integration loop in C (``native_dopri.c``) that
integrates the whole horizon -- Dormand-Prince 5(4) with first-same-as-last stages, dense
output on the output grid, PI step control, the max norm of the weighted error -- and
evaluates the signals at the outputs in the same call. What ``compiled=True`` runs
(``SimSettings.compiled``; ``method="bdf"`` keeps compiled CVODES for stiff settings).

Why not CVODES: CasADi's CVODES interface costs about 9 us a right-hand-side call in plumbing
(two process-clock reads among it, casadi/casadi#2703) against 0.08 us of arithmetic for
ladrc, and restarts at every hold interval or sample; here a call costs what the generated
code costs, and an input that jumps (a hold interval, a controller sample, a load drop, a
cable cut) is a step boundary where one stage is evaluated again, the step size kept.

One library per structure (the numbers are inputs), built once, cached on disk
(sim/compiled.py), loaded with ctypes: the call from Python is one foreign call with the
arrays.
"""

from __future__ import annotations

import ctypes
import functools
import re
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from ..model.dynamics import CHANNELS
from .closed_loop import (
    DRIFTING_STATES,
    METRIC_SIGNALS,
    N_DIST,
    ClosedLoop,
    ClosedLoopGraph,
    pad_held,
)
from .compiled import build_library, c_compiler, native_flags
from .metrics import N_RUN_METRICS, SETTLING_BAND, metrics_of_vector
from .sampled import sampled_parts
from .stepping import Run

__all__ = [
    "SOLVER",
    "STATUS",
    "Batch",
    "BatchRun",
    "NativeLoop",
    "breakpoints",
    "fast_math",
    "integrate_batch",
    "integrate_native",
    "math_header",
    "native_available",
    "native_loop",
    "native_sampled",
]

# What qa_run returns (native_dopri.c).
STATUS = {0: "ok", 1: "event", 2: "singular", 3: "max_steps", 4: "underflow", 5: "memory"}

SOLVER = ("quadadrc.sim.native (compiled Dormand-Prince 5(4), first same as last, dense "
          "output, PI step control, max norm of |err| / (atol + rtol max(|x|, |x5|)), "
          "the right-hand side's kinks located as step boundaries)")



@dataclass(frozen=True)
class NativeLoop:
    """A loaded whole-run integrator of one structure: ``run`` is the C entry ``qa_run``;
    the shapes are those of its arrays."""

    run: Callable[..., int]  # the ctypes function
    path: Path             # the library
    nx: int                # states
    nq: int                # states integrated (the guard's integral too)
    nd: int                # held inputs
    n_theta: int
    ns: int                # signals
    nms: int               # the metrics' signals
    bounded: np.ndarray    # bool per state: checked against the divergence bound
    guard: bool            # the rigid body's singularity guard is integrated (as one state)
    batch: Callable[..., int] | None = None   # the C entry qa_run_batch (continuous loops)

    def limits(self, bound: float) -> np.ndarray:
        """Each state's row limit for the C entries: ``bound`` where it is checked, the
        largest double for the states that drift (only a non-finite value stops those)."""
        return np.where(self.bounded, float(bound), np.finfo(float).max)


@dataclass
class NativeCache:
    """The whole-run integrators of one structure, loaded once."""

    continuous: NativeLoop | None = None
    sampled: dict = field(default_factory=dict)      # (ts, discretization) -> NativeLoop


def native_available() -> bool:
    """Whether a C compiler is there to build the compiled integrators."""
    return c_compiler() is not None


def _template() -> str:
    return resources.files("quadadrc.sim").joinpath("native_dopri.c").read_text()


def native_loop(g: ClosedLoopGraph) -> NativeLoop:
    """The whole-run integrator of the continuous loop of graph ``g``'s structure (built on
    first use, then taken from the graph and the disk cache)."""
    cache = g.cache.owned(NativeCache)
    if cache.continuous is not None:
        return cache.continuous
    t, x, p = g.dae["t"], g.dae["x"], g.dae["p"]
    nx = x.numel()
    guard = g.dae.get("quad")
    f, nsw = _rhs_with_kinks(t, x, p, g.dae["ode"], guard)
    sig = ca.Function("qa_sig", [t, x, p], [g.signals(t, x, p)])
    msig = ca.Function("qa_msig", [t, x, p], [g.metric_signals(t, x, p)])
    cg = ca.CodeGenerator("qa_native.c", {"with_header": False})
    for fn in (f, sig, msig):
        cg.add(fn)
    n_theta = p.numel() - N_DIST
    nq = f.size1_in(1)
    defines = {"QA_NX": nx, "QA_NQ": nq, "QA_ND": N_DIST, "QA_NP": p.numel(),
               "QA_NTH": n_theta, "QA_NSW": nsw}
    loop = _build(g, "qa_native", cg, defines, "qa_run", nx, nq, n_theta, guard is not None)
    cache.continuous = loop
    return loop


def native_sampled(cl: ClosedLoop, ts: float, discretization: str) -> NativeLoop:
    """The whole-run integrator of the sampled-data loop of ``cl``'s structure at ``ts``
    (the controller's discrete step and the plant between samples, sim/sampled.py's pieces)."""
    g = cl.graph
    key = (ts, discretization)
    cache = g.cache.owned(NativeCache)
    if key in cache.sampled:
        return cache.sampled[key]
    parts = sampled_parts(cl, ts, discretization)
    t, xp, pin = parts.plant.sx_in()
    f, nsw = _rhs_with_kinks(t, xp, pin, parts.plant(t, xp, pin),
                             None if parts.guard is None else parts.guard(t, xp, pin))
    tt, x, p = g.dae["t"], g.dae["x"], g.dae["p"]
    cg = ca.CodeGenerator("qa_sampled.c", {"with_header": False})
    for fn in (f, ca.Function("qa_sig", [tt, x, p], [g.signals(tt, x, p)]),
               ca.Function("qa_msig", [tt, x, p], [g.metric_signals(tt, x, p)]),
               _renamed(parts.measure, "qa_measure"), _renamed(parts.controller, "qa_ctrl"),
               _renamed(parts.reference, "qa_ref")):
        cg.add(fn)
    n_theta = g.n_theta
    nxp = cl.n_plant
    defines = {"QA_SAMPLED": 1, "QA_NX": cl.n_states, "QA_NXP": nxp, "QA_NXC": cl.n_states - nxp,
               "QA_NQ": f.size1_in(1), "QA_ND": N_DIST, "QA_NP": pin.numel(),
               "QA_NTH": n_theta, "QA_NSW": nsw}
    loop = _build(g, "qa_sampled", cg, defines, "qa_run_sampled", cl.n_states,
                  f.size1_in(1), n_theta, parts.guard is not None)
    cache.sampled[key] = loop
    return loop


# Locate the right-hand side's kinks (a rotor lift entering or leaving saturation, a clamp,
# a projection) as step boundaries (native_dopri.c). Without, the embedded 5(4) estimate
# under-counts the error of a step across one: at the run's tolerances the global error
# reached 40x CVODES' own on random Case-1 scenarios (11 of 60 above 2x), and it took a
# twentieth of the tolerances (1.8x the steps) to stay below. With them, at the tolerances
# themselves: at most 0.28x over 100 random scenarios (median 0.02x), in about two thirds the
# evaluations of that twentieth. tests/test_sim_native.py holds the 2x bound.
KINKS = True


def switching_functions(expr: ca.SX, x: ca.SX) -> list:
    """The switching functions of ``expr``'s kinks in the state ``x``, found by walking its
    expression graph (each once): for every fmin and fmax a - b, for every fabs its
    argument, and for every conditional (``if_else``) its condition as +1 / -1 -- the branch
    taken, not the comparisons inside it (a projection's ``rate > 0`` changes sign all the
    time while its ``value >= hi`` keeps the branch). Only those that depend on ``x``: where
    one changes sign the right-hand side switches branch, and the integrator puts a step
    boundary there."""
    if not KINKS:
        return []
    seen: set[int] = set()
    out: dict[int | tuple[str, int], ca.SX] = {}
    stack = [expr[i] for i in range(expr.numel())]
    while stack:
        e = stack.pop()
        h = e.element_hash()
        if h in seen:
            continue
        seen.add(h)
        n = e.n_dep()
        if n == 0:
            continue
        op = e.op()
        s = None
        if op in (ca.OP_FMIN, ca.OP_FMAX):
            s = e.dep(0) - e.dep(1)
        elif op == ca.OP_FABS:
            s = e.dep(0)
        elif op == ca.OP_IF_ELSE_ZERO:
            c = e.dep(0)
            if ca.depends_on(c, x):
                out.setdefault(("c", c.element_hash()), 2 * c - 1)
            stack.append(e.dep(1))      # the value: its own kinks; the condition: done
            continue
        if s is not None and ca.depends_on(s, x):
            out.setdefault(s.element_hash() if s.n_dep() else h, s)
        stack.extend(e.dep(k) for k in range(n))
    return list(out.values())


def _rhs_with_kinks(t, x, p, ode, guard) -> tuple[ca.Function, int]:
    """``qa_f(t, x_a, p) -> [x'; guard; kinks]``: the right-hand side (with the rigid body's
    guard as one more state, x_a = [x; q], when there is one) and then its switching
    functions, which are its own subexpressions (so their values at every stage cost no
    second evaluation); and how many switching functions there are."""
    xa = x
    out = ode
    if guard is not None:
        xa = ca.vertcat(x, ca.SX.sym("q"))
        out = ca.vertcat(ode, guard)
    sw = switching_functions(out, xa)
    # cse: the sampled loop's plant and guard come from two calls of their Functions, whose
    # copies of the same subexpressions (the attitude's sines and cosines: 6 -> 3 of each)
    # would each be evaluated; the values are the same operations on the same numbers.
    f = ca.Function("qa_f", [t, xa, p], [ca.cse(ca.vertcat(out, *sw))])
    return f, len(sw)


_ASSIGN = re.compile(r"^\s*(a\d+)=")
_TRIG = re.compile(r"^(\s*)(a\d+)=(sin|cos)\((a\d+)\);\s*$")
_FUNCTION = re.compile(r"^static int casadi_f\d+\(.*\)\s*\{\s*$")
_MINMAX = re.compile(r"^(\s*)return (fmin|fmax)\(x, y\);\s*$")


def fast_math(src: str) -> str:
    r"""CasADi's generated C calling quadadrc's inlined sine, cosine, minimum and maximum
    (``native_math.h``) instead of libm's, with each sine and cosine of one value computed
    by one ``qa_sincos``. The attitude's trigonometry was a third of a Case-1 ladrc run and
    of a 1 kHz sampled run as libm calls (perf), and GCC merged only some pairs into one
    ``sincos`` (the stores between them are ordered with errno). The functions are FreeBSD
    msun's algorithms, below one ulp (they differ from glibc's in the last bit of about 2 %
    of arguments: tested), so a trajectory moves by rounding, far inside the integration's
    tolerance; a pair's sine and cosine are the separate calls' to the bit.

    Within each generated function (straight-line code in which a variable ``aN`` is
    assigned again and again), ``X=cos(V);`` and ``Y=sin(V);`` of the same assignment of V
    become one call at the first of them and a copy at the other; a lone one calls
    ``qa_sin`` or ``qa_cos``; ``casadi_fmin``/``casadi_fmax`` return ``qa_fmin``/``qa_fmax``.

    >>> print(fast_math("static int casadi_f0(int x) {\n  a1=cos(a0);\n  a0=sin(a0);\n"
    ...                 "  a2=sin(a0);\n}"))
    static int casadi_f0(int x) {
      casadi_real qa_s0, qa_c0;
      qa_sincos(a0, &qa_s0, &qa_c0); a1=qa_c0;
      a0=qa_s0;
      a2=qa_sin(a0);
    }
    """
    lines = src.split("\n")
    out = list(lines)
    for k, line in enumerate(lines):
        m = _MINMAX.match(line)
        if m:
            out[k] = f"{m.group(1)}return qa_{m.group(2)}(x, y);"
    fused = 0
    i = 0
    while i < len(lines):
        if not _FUNCTION.match(lines[i]):
            i += 1
            continue
        end = i + 1
        while end < len(lines) and lines[end] != "}":
            end += 1
        version: dict[str, int] = {}
        uses: dict[tuple[str, int], list] = {}
        for k in range(i + 1, end):
            m = _TRIG.match(lines[k])
            if m:
                v = m.group(4)
                uses.setdefault((v, version.get(v, 0)), []).append(
                    (k, m.group(1), m.group(2), m.group(3)))
            a = _ASSIGN.match(lines[k])
            if a:
                version[a.group(1)] = version.get(a.group(1), 0) + 1
        names = []
        for (v, _), calls in uses.items():
            if {c[3] for c in calls} != {"sin", "cos"}:
                for k, ind, x, fn in calls:
                    out[k] = f"{ind}{x}=qa_{fn}({v});"
                continue
            sn, cn = f"qa_s{fused}", f"qa_c{fused}"
            fused += 1
            names += [sn, cn]
            k, ind, x, fn = calls[0]
            out[k] = f"{ind}qa_sincos({v}, &{sn}, &{cn}); {x}={sn if fn == 'sin' else cn};"
            for k, ind, x, fn in calls[1:]:
                out[k] = f"{ind}{x}={sn if fn == 'sin' else cn};"
        if names:
            out[i] = lines[i] + "\n  casadi_real " + ", ".join(names) + ";"
        i = end + 1
    return "\n".join(out)


def math_header() -> str:
    """``native_math.h``: the functions :func:`fast_math`'s code calls (put before it)."""
    return resources.files("quadadrc.sim").joinpath("native_math.h").read_text()


def _renamed(fn: ca.Function, name: str) -> ca.Function:
    args = fn.sx_in()
    out = fn.call(args)
    return ca.Function(name, args, out)


def _build(g, name: str, cg, defines: dict, entry: str, nx: int, nq: int, n_theta: int,
           guard: bool) -> NativeLoop:
    defines = defines | {"QA_NS": len(g.signal_names), "QA_NMS": len(METRIC_SIGNALS),
                         "QA_NRM": N_RUN_METRICS, "QA_NCH": len(CHANNELS)}
    head = "".join(f"#define {k} {v}\n" for k, v in defines.items())
    code = math_header() + fast_math(cg.dump())
    lib_path = build_library(name, code + "\n" + head + _template(), native_flags())
    lib = ctypes.CDLL(str(lib_path))
    run = getattr(lib, entry)
    run.restype = ctypes.c_int
    # array arguments as addresses (c_void_p): a ctypes pointer object per array cost about
    # 2 us each, a tenth of a Case-1 run's Python side; the arrays are made here, of the
    # dtypes the C expects
    V, i32, f64, i64 = ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_long
    if entry == "qa_run":
        run.argtypes = [i32, V, V, i32, V, V, i32, V, f64, f64, i64, V, V, V, i32, V, V, V]
    else:
        run.argtypes = [i32, V, V, i32, V, V, i32, V, f64, f64, i64, V, V, V, V, i32, V, V, V]
    batch = None
    if entry == "qa_run":
        batch = lib.qa_run_batch
        batch.restype = ctypes.c_int
        batch.argtypes = [i32, i32, V, V, i32, V, V, i32, V, V, f64, f64, i64, V, V, V, V, f64,
                          V, V, V, V, V, V]
    bounded = np.array([n not in DRIFTING_STATES for n in g.state_names], bool)
    return NativeLoop(run=run, path=lib_path, nx=nx, nq=nq, nd=N_DIST, n_theta=n_theta,
                      ns=len(g.signal_names), nms=len(METRIC_SIGNALS), bounded=bounded,
                      guard=guard, batch=batch)


def _addr(a: np.ndarray | None) -> int | None:
    """``a``'s data address, for the entries' ``c_void_p`` arguments (None: NULL)."""
    return None if a is None else a.ctypes.data


@functools.lru_cache(maxsize=64)
def _grid(settings) -> np.ndarray:
    """``settings.grid()``, made once per settings (read-only: it is shared)."""
    g = settings.grid()
    g.flags.writeable = False
    return g


def breakpoints(cl: ClosedLoop, t_final: float) -> np.ndarray:
    """The times inside (0, t_final) where the right-hand side jumps whatever the inputs: a
    load dropped at once, a cable cut, a reference step after t = 0."""
    v = cl.vehicle
    times = []
    if v.release.kind == "drop":
        times.append(v.release.t_start)
    if v.payload == "suspended":
        times.append(v.cable_cut_time)
    for ch in ("z", "phi", "theta", "psi"):
        t0 = getattr(getattr(cl.reference, ch, None), "t0", 0.0)
        times.append(t0)
    return np.array(sorted({t for t in times if 0.0 < t < t_final}), float)


def integrate_native(cl: ClosedLoop, settings, p: np.ndarray | None = None,
                     rtol: float | None = None, atol: float | None = None,
                     which: int = 0) -> tuple[Run, np.ndarray | None]:
    """Integrate ``cl`` over ``settings.grid()`` in one compiled call: the :class:`Run` the
    CVODES path would give (the trajectory kept up to an event or a failure) and, with
    ``which`` 1 (the metrics' signals) or 2 (all), the signals at the rows kept."""
    sampled = settings.ts is not None
    loop = (native_sampled(cl, settings.ts, settings.discretization) if sampled
            else native_loop(cl.graph))
    grid = _grid(settings)
    n_out = len(grid)
    rtol = settings.rtol if rtol is None else rtol
    atol = settings.atol if atol is None else atol
    P = np.zeros(N_DIST) if p is None else np.asarray(p, float)
    D = np.ascontiguousarray(pad_held(P.T).T, float).reshape(-1, N_DIST)
    if D.shape[0] not in (1, n_out - 1):
        raise ValueError(f"held inputs have {D.shape[0]} rows; expected 1 or {n_out - 1}")
    theta = np.ascontiguousarray(cl.theta, float)
    brk = breakpoints(cl, settings.t_final)
    x0 = np.ascontiguousarray(cl.x0, float)
    X = np.empty((n_out, loop.nx))
    Q = np.empty(n_out) if loop.guard else None
    S = np.empty((n_out, loop.ns if which == 2 else loop.nms)) if which else None
    stats = np.zeros(5, np.int64)
    fail_t = ctypes.c_double(np.nan)
    H = np.full((n_out - 1, 8), np.nan) if sampled else None
    limit = loop.limits(settings.divergence_bound)
    head = (n_out, _addr(grid), _addr(x0), D.shape[0], _addr(D), _addr(theta), len(brk),
            _addr(brk), rtol, atol, int(settings.max_num_steps), _addr(limit), _addr(X),
            _addr(Q))
    tail = (which, _addr(S), _addr(stats), ctypes.addressof(fail_t))
    t0 = time.perf_counter()
    status = loop.run(*head, *((_addr(H),) if sampled else ()), *tail)
    wall = time.perf_counter() - t0
    n_done = int(stats[3])
    failure = None
    if status in (3, 4, 5):
        why = {3: f"more than max_num_steps = {settings.max_num_steps} steps within one "
                  "output interval",
               4: "the step size fell below what the time resolves (a jump of the "
                  "right-hand side in the state, or a stiff loop: try method='bdf')",
               5: "out of memory"}[status]
        failure = {"t": float(fail_t.value), "reason": f"the compiled Dormand-Prince "
                   f"integrator stopped: {why}"}
    st = {"nsteps": int(stats[0]), "nrejected": int(stats[1]), "nfevals": int(stats[2]),
          "kinks": int(stats[4])}
    if sampled:
        st = {"samples": n_done - 1} | st
    run = Run(X=X[:n_done], stats=st, failure=failure, wall_s=wall,
              held=None if H is None else H[:n_done - 1],
              excursion=None if Q is None else np.diff(Q[:n_done]), solver=SOLVER,
              rows_checked=status in (0, 2, 3, 4))
    return run, (None if S is None else S[:n_done])


@dataclass(frozen=True)
class BatchRun:
    """One run of :func:`integrate_batch`: its status (``STATUS``), the rows written, its
    statistics and where it stopped (NaN: it did not)."""

    status: str
    rows: int
    stats: dict
    fail_t: float


@dataclass(frozen=True)
class Batch:
    """What :func:`integrate_batch` returns: each run, its metrics (``metrics[b]``: the dict
    :func:`~quadadrc.sim.metrics.run_metrics` gives for the run alone, computed in the same
    compiled call; None for a run that stopped early), and with ``trajectories`` the batch's
    arrays, run ``b``'s own rows being ``columns[b, :runs[b].rows]`` and
    ``metric_signals[b, :runs[b].rows]`` (the rest of a run that stopped early is not
    written)."""

    runs: tuple[BatchRun, ...]
    metrics: tuple[dict | None, ...]
    columns: np.ndarray | None = None          # (B, n_out, 4): the channels (CHANNELS)
    metric_signals: np.ndarray | None = None   # (B, n_out, len(METRIC_SIGNALS))


def integrate_batch(items, settings, *, trajectories: bool = False) -> Batch:
    """Runs of one structure and one settings in one compiled call: ``items`` is a list of
    (closed loop, held inputs or None) sharing ``settings`` and their graph, with held inputs
    of one shape. What a campaign's batch of rows needs: their metrics, computed in C in
    the same call (native_dopri.c ``qa_run_metrics``: sim/metrics.py's operations in its
    order, numpy's pairwise sums included, so a row is the single run's to the bit:
    tested), without a call from Python per run; the channels' trajectories only when asked
    (``trajectories``)."""
    cl0 = items[0][0]
    loop = native_loop(cl0.graph)
    grid = _grid(settings)
    n_out, B = len(grid), len(items)
    Ds = []
    for _, p in items:
        P = np.zeros(N_DIST) if p is None else np.asarray(p, float)
        Ds.append(np.ascontiguousarray(pad_held(P.T).T, float).reshape(-1, N_DIST))
    n_hold = Ds[0].shape[0]
    if any(d.shape[0] != n_hold for d in Ds) or n_hold not in (1, n_out - 1):
        raise ValueError("the runs of a batch hold their inputs over one grid")
    D = np.ascontiguousarray(np.stack(Ds))
    TH = np.ascontiguousarray(np.stack([cl.theta for cl, _ in items]), float)
    X0 = np.ascontiguousarray(np.stack([cl.x0 for cl, _ in items]), float)
    brks = [breakpoints(cl, settings.t_final) for cl, _ in items]
    mb = max(1, max(len(b) for b in brks))
    BRK = np.full((B, mb), np.inf)
    for i, brk in enumerate(brks):
        BRK[i, :len(brk)] = brk
    NBRK = np.array([len(b) for b in brks], np.intc)
    c = np.array([cl0.state_names.index(ch) for ch in CHANNELS], np.intc)
    refs = np.array([METRIC_SIGNALS.index(f"{ch}_ref") for ch in CHANNELS], np.intc)
    lifts = np.array([METRIC_SIGNALS.index(n) for n in ("L1", "L2", "L3", "L4")], np.intc)
    MET = np.full((B, N_RUN_METRICS), np.nan)
    OUTC = np.empty((B, n_out, len(c))) if trajectories else None
    SM = np.empty((B, n_out, loop.nms)) if trajectories else None
    STATS = np.zeros((B, 5), np.int64)
    FAIL = np.full(B, np.nan)
    STATUS_ = np.zeros(B, np.intc)
    limit = loop.limits(settings.divergence_bound)
    assert loop.batch is not None       # native_loop builds the continuous entries
    loop.batch(B, n_out, _addr(grid), _addr(X0), n_hold, _addr(D), _addr(TH), mb, _addr(BRK),
               _addr(NBRK), settings.rtol, settings.atol, int(settings.max_num_steps),
               _addr(limit), _addr(c), _addr(refs), _addr(lifts), SETTLING_BAND, _addr(MET),
               _addr(OUTC), _addr(SM), _addr(STATS), _addr(FAIL), _addr(STATUS_))
    runs = tuple(BatchRun(status=STATUS.get(int(STATUS_[b]), "memory"), rows=int(STATS[b, 3]),
                          stats={"nsteps": int(STATS[b, 0]), "nrejected": int(STATS[b, 1]),
                                 "nfevals": int(STATS[b, 2])}, fail_t=float(FAIL[b]))
                 for b in range(B))
    whole = [r.status == "ok" and r.rows == n_out for r in runs]
    return Batch(runs=runs, metrics=tuple(metrics_of_vector(MET[b]) if whole[b] else None
                                          for b in range(B)),
                 columns=OUTC, metric_signals=SM)
