# Integration of a closed loop with CasADi's CVODES: one integrator call over the output grid.

from __future__ import annotations

import functools
import platform
import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from ..model.params import check_range
from ..model.dynamics import LIFT_NAMES, PITCH_LIMIT
from .closed_loop import METRIC_SIGNALS, N_DIST, ClosedLoop, ClosedLoopGraph, GraphCache
from .result import LEADING_COLUMNS, SimResult

__all__ = ["SimSettings", "integrate", "run", "assemble", "METHODS", "CVODES_METHODS",
           "numpy_call",
           "interval_step", "accumulate", "scaled_deviation", "onestep_stats"]

CVODES_METHODS = {
    "adams": {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"},
    "bdf": {"linear_multistep_method": "bdf", "nonlinear_solver_iteration": "newton"},
}
METHODS = (*CVODES_METHODS, "dopri")

# Intervals per mapaccum call. CasADi 3.8 builds mapaccum(n) in time that grows faster than n
# (measured: 7.5 ms at n = 316, 0.13 s at 1000, 1.5 s at 10 000, for a trivial step), so a
# long run is a few calls of one mapped block (40 calls for 10 000 holds), never one per step.
BLOCK = 250


@dataclass(frozen=True)
class SimSettings:
    """Simulator settings (defaults in brackets are what ``quadadrc simulate`` uses).

    Examples
    --------
    >>> SimSettings(t_final=5.0).n_out
    1001
    """

    t_final: float = 10.0          # s, end of the simulation [10]
    dt_out: float = 0.005          # s, spacing of the output grid [0.005]
    rtol: float = 1e-8             # CVODES relative tolerance [1e-8]
    atol: float = 1e-10            # CVODES absolute tolerance [1e-10]
    max_num_steps: int = 100_000   # CVODES internal steps allowed per output interval
    verify: bool = False           # re-integrate with tolerances verify_factor tighter
    verify_factor: float = 100.0   # tightening of both tolerances for --verify [100]
    divergence_bound: float = 1e6  # |state| beyond this counts as diverged [1e6]
    # Integrator: "adams" (CVODES Adams-Moulton with functional iteration: no Jacobian, fastest
    # for this non-stiff loop), "bdf" (CVODES BDF with Newton iteration and a dense Jacobian:
    # for stiff settings such as very high observer bandwidths) or "dopri" (Dormand-Prince 5(4)
    # restarted at every output interval, which bisects itself to meet rtol/atol in the max
    # norm: sim/onestep.py; for fast holds and samples, around 1 kHz, where CVODES spends its
    # time restarting; a --verify of a dopri run re-integrates with CVODES) ["adams"]
    method: str = "adams"
    # Sampled-data mode (Remark 3): controller sample time [s] and the observer's
    # discretisation, "euler" or "zoh" (current estimator); None runs the continuous loop.
    ts: float | None = None
    discretization: str = "euler"
    # Compile the right-hand side (CVODES) or the whole interval step (dopri, sampled data) to C
    # once and cache it on disk (sim/compiled.py): 2-9x faster for the large BP loops, at a
    # one-off compile of a few seconds per model and controller parameter set [False]
    compiled: bool = False

    def __post_init__(self) -> None:
        check_range("t_final", self.t_final, 0.0, None, lo_open=True)
        check_range("dt_out", self.dt_out, 0.0, self.t_final, lo_open=True)
        n = self.t_final / self.dt_out
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ValueError(f"t_final = {self.t_final:g} is not a whole number of output steps "
                             f"of {self.dt_out:g} s; allowed: multiples of {self.dt_out:g} s")
        check_range("rtol", self.rtol, 1e-14, 1e-2)
        check_range("atol", self.atol, 1e-16, 1.0)
        check_range("max_num_steps", self.max_num_steps, 1, None)
        check_range("verify_factor", self.verify_factor, 1.0, 1e4)
        check_range("divergence_bound", self.divergence_bound, 0.0, None, lo_open=True)
        if self.ts is not None:
            check_range("ts", self.ts, 1e-5, 1.0)
            if abs(self.dt_out - self.ts) > 1e-12:
                raise ValueError(f"dt_out = {self.dt_out:g} must equal ts = {self.ts:g} in the "
                                 "sampled-data mode (the output grid is the sample grid)")
        if self.discretization not in ("euler", "zoh"):
            raise ValueError(f"discretization = {self.discretization!r} is not known; allowed: "
                             "'euler', 'zoh'")
        if self.method not in METHODS:
            raise ValueError(f"method = {self.method!r} is not known; allowed: "
                             + ", ".join(repr(m) for m in METHODS))

    @property
    def n_out(self) -> int:
        return int(round(self.t_final / self.dt_out)) + 1

    def grid(self) -> np.ndarray:
        return np.linspace(0.0, self.t_final, self.n_out)


def _plan(F: ca.Function) -> dict:
    """What :func:`numpy_call` needs to know of ``F`` (asked of CasADi once per function:
    each query crosses the SWIG boundary)."""
    outs = []
    for j in range(F.n_out()):
        sp = F.sparsity_out(j)
        where = None if sp.is_dense() else tuple(np.array(v, dtype=np.intp)
                                                  for v in sp.get_triplet())
        outs.append((sp.nnz(), sp.shape, where))
    for i in range(F.n_in()):
        if not F.sparsity_in(i).is_dense():    # values would be taken for its nonzeros
            raise RuntimeError(f"numpy_call: input {i} of {F.name()} is sparse; only dense "
                               "inputs are supported")
    return {"nnz_in": [F.nnz_in(i) for i in range(F.n_in())], "outs": outs,
            "index_in": {F.name_in(i): i for i in range(F.n_in())},
            "index_out": {F.name_out(j): j for j in range(F.n_out())}}


def numpy_call(F: ca.Function, args: dict, out, cache: dict | None = None):
    """Evaluate ``F`` on NumPy inputs into NumPy outputs through a CasADi function buffer.

    Converting a large DM result to NumPy costs more than integrating it (about 20 ms for a
    201-state loop on a 2001-point grid); the buffer writes the result in place instead.
    ``args`` maps input names or indices to arrays (missing inputs are zero); ``out`` is an
    output name or index (returns one (rows, cols) array) or a list of them (returns a tuple,
    all from one evaluation). Sparse outputs (Jacobians) come back dense. A buffer owns solver
    memory (CVODES is set up once per buffer), so pass ``cache`` to reuse it across calls.
    """
    if cache is not None:
        if ("buffer", id(F)) not in cache:
            cache[("buffer", id(F))] = (F, *F.buffer(), _plan(F))
        _, buf, trigger, plan = cache[("buffer", id(F))]
    else:
        buf, trigger = F.buffer()
        plan = _plan(F)
    # Every input and output pointer is set on every call: a reused buffer would otherwise
    # read or write the arrays of an earlier call, long freed.
    given = {(plan["index_in"][k] if isinstance(k, str) else k): v for k, v in args.items()}
    keep = []
    for i, nnz in enumerate(plan["nnz_in"]):
        if i in given:
            a = np.asfortranarray(np.asarray(given[i], dtype=float)).ravel(order="F")
            if a.size != nnz:                  # the buffer would read past it, or short
                raise RuntimeError(f"numpy_call: input {i} of {F.name()} has {a.size} "
                                   f"values; it takes {nnz}")
        else:
            a = np.zeros(nnz)
        keep.append(a)
        buf.set_arg(i, memoryview(a))
    outs = out if isinstance(out, (list, tuple)) else [out]
    want = [plan["index_out"][o] if isinstance(o, str) else o for o in outs]
    bufs = [np.empty(nnz) for nnz, _, _ in plan["outs"]]     # structural nonzeros only
    for j, r in enumerate(bufs):
        buf.set_res(j, memoryview(r))
    trigger()
    res = []
    for j in want:
        _, shape, where = plan["outs"][j]
        if where is None:
            res.append(bufs[j].reshape(shape, order="F"))
        else:                         # a Jacobian: scatter its nonzeros into a dense array
            dense = np.zeros(shape)
            dense[where] = bufs[j]
            res.append(dense)
    return tuple(res) if isinstance(out, (list, tuple)) else res[0]


def _opts(rtol: float, atol: float, max_steps: int, method: str) -> dict:
    return {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps} | CVODES_METHODS[method]


def _integrator(g: ClosedLoopGraph, grid: np.ndarray, rtol: float, atol: float,
                max_steps: int, method: str, compiled: bool = False):
    """CVODES over the output grid for graph ``g`` (built once per grid and settings)."""
    key = (float(grid[0]), float(grid[-1]), len(grid), rtol, atol, max_steps, method, compiled)
    if key not in g.cache.integrators:
        opts = _opts(rtol, atol, max_steps, method)
        dae = _dae(g, compiled, method)
        g.cache.integrators[key] = ca.integrator("closed_loop_cvodes", "cvodes", dae,
                                                 float(grid[0]), grid[1:], opts)
    return g.cache.integrators[key]


def _dae(g: ClosedLoopGraph, compiled: bool, method: str):
    if not compiled:
        return g.dae
    if method not in g.cache.compiled_dae:
        from .compiled import compiled_dae
        g.cache.compiled_dae[method] = compiled_dae(g.dae, jacobian=method == "bdf")
    return g.cache.compiled_dae[method]


def interval_step(f: ca.Function, h: float, rtol: float, atol: float, method: str,
                  compiled: bool = False, max_steps: int = 100_000, name: str = "hold",
                  guard: ca.Function | None = None) -> ca.Function:
    """``(x, q) -> (x_next, stats)`` over one interval [t0, t0 + h] of ``f(t, x, p)`` with p
    held, q = [p; t0]: the solver restarts at every interval, so a zero-order-hold input never
    makes it step over a jump.

    CVODES (``adams``, ``bdf``; stats are NaN, its counters are not visible through a map) or
    the one-step ``dopri`` (stats = [steps taken, steps above tolerance], sim/onestep.py).
    ``compiled``: the ODE (CVODES) or the whole step (dopri) compiled to C, cached on disk.
    ``guard(t, x, p)`` (the rigid body's singularity excursion) adds a third output, its
    integral over the interval (a CVODES quadrature, or a state appended for dopri).
    Used for the closed loop's noise holds and for the plant between controller samples.
    """
    t, x, p = f.sx_in()
    nx = x.numel()
    if method == "dopri":
        from .onestep import interval_solver
        if guard is None:
            step = interval_solver(f, h, rtol, atol, name=name)
        else:
            s = ca.SX.sym("excursion")
            xa = ca.vertcat(x, s)
            fa = ca.Function(f"{name}_guarded", [t, xa, p],
                             [ca.vertcat(f(t, x, p), guard(t, x, p))])
            inner = interval_solver(fa, h, rtol, atol, name=name)
            xm, qm = ca.MX.sym("x", nx), ca.MX.sym("q", p.numel() + 1)
            xn, st = inner(ca.vertcat(xm, 0), qm)
            step = ca.Function(name, [xm, qm], [xn[:nx], st, xn[nx]],
                               ["x", "q"], ["x_next", "stats", "excursion"])
        if compiled:
            from .compiled import compiled_function
            step = compiled_function(step)
        return step
    tau, t0 = ca.SX.sym("tau"), ca.SX.sym("t0")
    dae = {"x": x, "t": tau, "p": ca.vertcat(p, t0), "ode": f(t0 + tau, x, p)}
    if guard is not None:
        dae["quad"] = guard(t0 + tau, x, p)
    if compiled:
        from .compiled import compiled_dae
        dae = compiled_dae(dae, f"qa_{name}_dae", jacobian=method == "bdf")
    G = ca.integrator(f"{name}_cvodes", "cvodes", dae, 0.0, h, _opts(rtol, atol, max_steps, method))
    xm, qm = ca.MX.sym("x", nx), ca.MX.sym("q", p.numel() + 1)
    sol = G(x0=xm, p=qm)
    if guard is None:
        return ca.Function(name, [xm, qm], [sol["xf"], ca.DM.nan(2, 1)],
                           ["x", "q"], ["x_next", "stats"])
    return ca.Function(name, [xm, qm], [sol["xf"], ca.DM.nan(2, 1), sol["qf"]],
                       ["x", "q"], ["x_next", "stats", "excursion"])


def _hold_step(g: ClosedLoopGraph, h: float, rtol: float, atol: float, max_steps: int,
               method: str, compiled: bool) -> ca.Function:
    key = (h, rtol, atol, max_steps, method, compiled)
    if key not in g.cache.hold_steps:
        g.cache.hold_steps[key] = interval_step(g.rhs, h, rtol, atol, method, compiled,
                                                max_steps, name="hold_interval", guard=g.guard)
    return g.cache.hold_steps[key]


def accumulate(step: ca.Function, x0: np.ndarray, Q: np.ndarray, cache: GraphCache,
               block: int = BLOCK):
    """Run ``step(x, q) -> (x_next, *outs)`` over the columns of ``Q``, feeding x back.

    Blocks of ``block`` steps are one ``mapaccum`` call each (through function buffers; the
    maps and buffers are kept in ``cache``). A solver error inside a block is located by
    walking that block alone, one step at a time. Returns (X (nx, k), [outs (m, k)],
    k_failed or None, message or None), with k the number of steps completed.
    """
    n = Q.shape[1]
    X = np.empty((step.size1_out(0), n))
    outs = [np.empty((step.size1_out(j), n)) for j in range(1, step.n_out())]
    maps = cache.blocks.setdefault((step.name(), id(step)), {"step": step})
    x = np.asarray(x0, float)
    for k0 in range(0, n, block):
        nb = min(block, n - k0)
        if nb not in maps:
            maps[nb] = step.mapaccum(f"{step.name()}_block", nb)
        try:        # only the solver call: a failure here means the integrator stopped
            res = numpy_call(maps[nb], {0: x, 1: Q[:, k0:k0 + nb]}, list(range(step.n_out())),
                             cache.buffers)
        except RuntimeError:
            for k in range(k0, k0 + nb):
                try:
                    res = step(x, Q[:, k])
                except RuntimeError as exc:
                    msg = str(exc).strip().splitlines()[-1]
                    return X[:, :k], [o[:, :k] for o in outs], k, msg
                res = [np.asarray(r).ravel() for r in res]
                x = X[:, k] = res[0]
                for o, r in zip(outs, res[1:]):
                    o[:, k] = r
            return X[:, :k0 + nb], [o[:, :k0 + nb] for o in outs], None, None
        X[:, k0:k0 + nb] = res[0]
        for o, r in zip(outs, res[1:]):
            o[:, k0:k0 + nb] = r
        x = res[0][:, -1]
    return X, outs, None, None


@dataclass(frozen=True)
class _Run:
    X: np.ndarray          # (n_out, nx), trajectory up to the failure (if any)
    stats: dict
    failure: dict | None
    wall_s: float
    held: np.ndarray | None = None   # sampled data: (k, 8) lifts and u held over each sample
    # Rigid body: (k,) time integral of max(0, |theta| - limit) over each interval [rad s]
    excursion: np.ndarray | None = None


def integrate(cl: ClosedLoop, settings: SimSettings, p: np.ndarray | None = None,
              rtol: float | None = None, atol: float | None = None,
              method: str | None = None) -> _Run:
    """Integrate ``cl`` over ``settings.grid()``; on a solver failure keep what was reached.

    ``p`` is either one disturbance vector (held over the whole run: with CVODES, one call over
    the output grid) or an (n_out - 1, 4) sequence held over each output interval (zero-order
    hold: the solver restarts at every interval, blocks of intervals per call). ``method``
    overrides ``settings.method`` (the verification of a dopri run uses CVODES). With
    ``settings.ts`` the sampled-data loop runs instead (sim/sampled.py).
    """
    if settings.ts is not None:
        from .sampled import integrate_sampled
        return integrate_sampled(cl, settings, p, rtol, atol, method)
    grid = settings.grid()
    rtol = settings.rtol if rtol is None else rtol
    atol = settings.atol if atol is None else atol
    method = settings.method if method is None else method
    g = cl.graph
    P = np.zeros(N_DIST) if p is None else np.asarray(p, float)
    held = P.ndim == 2 or method == "dopri"
    if P.ndim == 1:
        P = np.tile(P, (len(grid) - 1, 1))
    if P.shape != (len(grid) - 1, N_DIST):
        raise ValueError(f"disturbance sequence has shape {P.shape}; expected "
                         f"({len(grid) - 1}, {N_DIST})")
    t0 = time.perf_counter()
    first_error = None
    if not held:
        F = _integrator(g, grid, rtol, atol, settings.max_num_steps, method, settings.compiled)
        try:        # only the solver call: a failure here means CVODES stopped
            xf, qf = numpy_call(F, {"x0": cl.x0, "p": cl.p(P[0])}, ["xf", "qf"],
                                g.cache.buffers)
        except RuntimeError as exc:
            first_error = str(exc).strip().splitlines()[-1]
        else:
            exc = np.diff(np.r_[0.0, qf.ravel()]) if g.guard is not None else None
            return _Run(X=_trajectory(cl.x0, xf),
                        stats=_stats_of(g.cache.buffers[("buffer", id(F))][1].stats()),
                        failure=None, wall_s=time.perf_counter() - t0, excursion=exc)
    # Held inputs (or, after a failed one-call run, to find where it failed): interval steps.
    step = _hold_step(g, float(grid[1] - grid[0]), rtol, atol, settings.max_num_steps, method,
                      settings.compiled)
    Q = np.vstack([cl.p(P.T), grid[:-1][None, :]])
    X, (S, *E), k_fail, msg = accumulate(step, cl.x0, Q, g.cache)
    wall = time.perf_counter() - t0
    X = _trajectory(cl.x0, X)
    stats = {"intervals": S.shape[1]} | onestep_stats(S, grid, method)
    failure = None
    if k_fail is not None:
        failure = {"t": float(grid[k_fail]), "reason": msg}
    elif first_error is not None:   # the one call failed, the interval walk did not
        failure = {"t": float(grid[-1]), "reason": first_error}
    if failure is not None and first_error is not None:
        failure["first_error"] = first_error
    return _Run(X=X, stats=stats, failure=failure, wall_s=wall,
                excursion=E[0].ravel() if E else None)


def onestep_stats(S: np.ndarray, grid: np.ndarray, method: str) -> dict:
    """The counters of a held or sampled run from the steps' ``stats`` rows (dopri only:
    CVODES' counters are not visible through the map)."""
    if method != "dopri":
        return {}
    unmet = np.flatnonzero(S[1] > 0)
    return {"nsteps": int(S[0].sum()), "nfevals": 6 * int(S[0].sum()) + S.shape[1],
            "unmet_steps": int(S[1].sum()),      # nfevals: 6 per step + each first stage
            "first_unmet_t": float(grid[unmet[0]]) if len(unmet) else None}


def _stats_of(s: dict) -> dict:
    keep = ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters", "nncfails", "njevals")
    return {k: int(s[k]) for k in keep if k in s}


# Horizontal position and velocity drift without bound whenever an attitude is held (they
# never feed back): only non-finite values count as divergence for them.
_DRIFTING = ("x", "y", "vx", "vy")


def _trajectory(x0: np.ndarray, XT: np.ndarray) -> np.ndarray:
    """(n + 1, nx) trajectory from x0 and the solver's (nx, n) columns, as the transposed
    view of one (nx, n + 1) array: each state's time series is contiguous (the result's
    columns are views of it) and nothing is transposed in memory."""
    out = np.empty((XT.shape[0], XT.shape[1] + 1))
    out[:, 0] = x0
    out[:, 1:] = XT
    return out.T


def _divergence(X: np.ndarray, grid: np.ndarray, names, bound: float) -> dict | None:
    bounded = np.array([n not in _DRIFTING for n in names])
    peak = np.abs(X).max(axis=0)             # NaN propagates: one pass decides the usual case
    if np.all(np.isfinite(peak)) and np.all(peak[bounded] <= bound):
        return None
    bad = ~np.isfinite(X) | ((np.abs(X) > bound) & bounded[None, :])
    k, j = np.argwhere(bad)[0]
    return {"t": float(grid[k]), "state": names[j], "value": float(X[k, j]), "bound": bound}


def _signal_map(g: ClosedLoopGraph, n: int, compiled: bool, metrics_only: bool = False
                ) -> ca.Function:
    """The graph's signals (or only the metrics' ones) mapped over n samples, serially (two
    threads were slower for a few thousand samples: 1.6 against 0.9 ms for ladrc), compiled
    with the graph when asked."""
    key = (n, compiled, metrics_only)
    if key not in g.cache.signal_maps:
        f = g.metric_signals if metrics_only else g.signals
        if compiled:
            from .compiled import compiled_function
            f = compiled_function(f)
        g.cache.signal_maps[key] = f.map(n)
    return g.cache.signal_maps[key]


def _singular(excursion: np.ndarray | None, X: np.ndarray, grid: np.ndarray, names
              ) -> dict | None:
    """The first interval in which the pitch went beyond the singularity limit (its
    excursion integral is positive exactly then, whether or not an output sample saw it)."""
    if excursion is None:
        return None
    bad = np.flatnonzero(~(excursion[: len(grid) - 1] <= 0.0))     # NaN counts too
    if not len(bad):
        return None
    k = int(bad[0])                     # beyond the limit within [t_k, t_k+1]
    j = list(names).index("theta")
    return {"t": float(grid[k + 1]), "interval": [float(grid[k]), float(grid[k + 1])],
            "state": "theta", "value": float(X[k + 1, j]) if k + 1 < len(X) else None,
            "bound": PITCH_LIMIT,
            "reason": f"|theta| passed {np.degrees(PITCH_LIMIT):g} deg between t = "
                      f"{grid[k]:g} and {grid[k + 1]:g} s: the rigid body's Euler-angle "
                      "kinematics are singular at +-90 deg"}


def run(cl: ClosedLoop, settings: SimSettings, p: np.ndarray | None = None,
        metadata: dict | None = None, metrics_only: bool = False) -> SimResult:
    """Simulate and return a :class:`SimResult` with states, signals and metadata.

    The exit status is the first of: ``"singular"`` (rigid body: |theta| passed
    ``model.dynamics.PITCH_LIMIT``, 85 deg, within an output interval), ``"diverged"`` (a
    state beyond the divergence bound or not finite), ``"failed"`` (the integrator stopped);
    ``"ok"`` otherwise. The trajectory is kept up to that point.
    """
    return assemble(cl, settings, integrate(cl, settings, p), p, metadata,
                    metrics_only=metrics_only)


def assemble(cl: ClosedLoop, settings: SimSettings, main: _Run, p: np.ndarray | None = None,
             metadata: dict | None = None, signals: np.ndarray | None = None,
             metrics_only: bool = False) -> SimResult:
    """The :class:`SimResult` of an integration ``main`` of ``cl``: exit status, the
    trajectory kept up to it, the signals (``signals``: the (n_out, n_signals) values when the
    caller evaluated them already, for a full-length run) and the metadata.

    ``metrics_only``: only what ``SimResult.metrics`` reads (states, references, lifts, the
    status): the campaigns' rows, computed from the same values as a full result's."""
    held_out = main.held
    grid = settings.grid()[: main.X.shape[0]]
    X = main.X
    status, failure = "ok", None
    if main.failure is not None:
        status, failure = "failed", main.failure
    events = [("singular", _singular(main.excursion, X, grid, cl.state_names)),
              ("diverged", _divergence(X, grid, cl.state_names, settings.divergence_bound))]
    events = [(e["t"], k, e) for k, e in events if e is not None]
    if events:
        _, status, failure = min(events, key=lambda e: e[0])   # earliest; singular on a tie
        keep = max(int(np.searchsorted(grid, failure["t"])), 1)
        X, grid = X[:keep], grid[:keep]
    P = np.zeros((len(grid), N_DIST)) if p is None else np.asarray(p, float)
    if P.ndim == 1:
        P = np.tile(P, (len(grid), 1))
    else:  # sample k carries the value held on [t_k, t_k+1); the last sample repeats it
        P = np.vstack([P, P[-1:]])[: len(grid)]
    names = METRIC_SIGNALS if metrics_only else cl.signal_names
    if signals is not None and signals.shape[0] == len(grid):
        S = signals
    else:
        S = numpy_call(_signal_map(cl.graph, len(grid), settings.compiled, metrics_only),
                       {0: grid, 1: X.T, 2: cl.p(P.T)}, 0, cl.graph.cache.buffers).T

    columns = {"t": grid}
    columns |= {n: X[:, i] for i, n in enumerate(cl.state_names)}
    columns |= {n: S[:, i] for i, n in enumerate(names)}
    if held_out is not None:
        # Sampled data: lifts and controls are what the controller held over each sample
        # (the last sample repeats); the continuous-law columns L*_cmd do not apply.
        H = np.vstack([held_out, held_out[-1:]])[: len(grid)] if len(held_out) else \
            np.full((len(grid), 8), np.nan)
        for i, n in enumerate(LIFT_NAMES):
            columns[n] = H[:, i]
            columns.pop(f"{n}_cmd", None)
        for i, ch in enumerate(("z", "phi", "theta", "psi")):
            columns[f"u_{ch}"] = H[:, 4 + i]
    if metrics_only:
        return SimResult(columns=columns, metadata={"status": status, "failure": failure})
    ordered = {n: columns[n] for n in LEADING_COLUMNS}
    ordered |= {n: v for n, v in columns.items() if n not in ordered}

    meta = dict(metadata or {})
    meta |= {
        "status": status,
        "failure": failure,
        "settings": asdict(settings),
        "integrator": {"plugin": "cvodes" if settings.method in CVODES_METHODS else
                       "quadadrc.sim.onestep (Dormand-Prince 5(4), bisection, max norm)",
                       "method": settings.method, **CVODES_METHODS.get(settings.method, {}),
                       "rtol": settings.rtol, "atol": settings.atol,
                       "stats": main.stats, "wall_time_s": main.wall_s},
        "controller": cl.controller.describe(),
        "vehicle": asdict(cl.vehicle),
        "versions": versions(),
    }
    if settings.verify and status == "ok":
        f = settings.verify_factor
        # A dopri run is checked against CVODES: a second, independent integrator.
        vm = "adams" if settings.method == "dopri" else settings.method
        tight = integrate(cl, settings, p, rtol=settings.rtol / f, atol=settings.atol / f,
                          method=vm)
        meta["verification"] = _deviation(X, tight.X, cl.state_names, cl.n_plant, settings, tight,
                                          vm)
    return SimResult(columns=ordered, metadata=meta)


def scaled_deviation(X: np.ndarray, X_ref: np.ndarray) -> np.ndarray:
    """|X - X_ref| / max(1, max over time of |X_ref|), per sample (rows) and state (columns):
    the measure ``--verify``, the benchmarks and the report's integrator check quote (its
    maximum)."""
    return np.abs(X - X_ref) / np.maximum(1.0, np.abs(X_ref).max(axis=0))


def _deviation(X, Xt, names, n_plant, settings, tight, method) -> dict:
    if tight.failure is not None:
        return {"ok": False, "reason": f"tight re-integration failed: {tight.failure['reason']}"}
    D = np.abs(X - Xt)
    rel = scaled_deviation(X, Xt)
    k, j = np.unravel_index(np.argmax(rel), rel.shape)
    jp = int(np.argmax(D[:, :n_plant].max(axis=0)))
    return {
        "method": method,
        "rtol": settings.rtol / settings.verify_factor, "atol": settings.atol / settings.verify_factor,
        "max_deviation": float(rel.max()),          # max |x - x_tight| / max(1, max|x_tight|)
        "max_deviation_state": names[j], "max_deviation_t": float(settings.grid()[k]),
        "max_abs_deviation_plant": float(D[:, :n_plant].max()),
        "max_abs_deviation_plant_state": names[jp],
        "stats": tight.stats,
    }


@functools.lru_cache(maxsize=1)
def _versions() -> tuple:
    import importlib.metadata as md
    out = {"python": platform.python_version()}
    for pkg in ("quadadrc", "casadi", "numpy", "scipy", "control", "sympy"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return tuple(out.items())


def versions() -> dict:
    """Python and package versions (read once per process: importlib.metadata parses every
    installed distribution's metadata, a third of a simulate() call when read each time)."""
    return dict(_versions())
