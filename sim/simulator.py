"""Integration of a closed loop: CVODES in one call over the output grid, or interval by
interval where an input is held (sim/stepping.py), the sampled-data loop (sim/sampled.py), and
the result's assembly (exit status, signals, metadata, verification)."""

from __future__ import annotations

import dataclasses
import functools
import platform
import time
import warnings
from dataclasses import asdict, dataclass, field, fields

import casadi as ca
import numpy as np

from ..model.dynamics import CHANNELS, LIFT_NAMES, PITCH_LIMIT
from ..model.params import check_range
from ..validation import InputError, check_types, checked, choice
from . import native as _native  # native_available is looked up at the call (tests patch it)
from .closed_loop import (
    DRIFTING_STATES,
    METRIC_SIGNALS,
    N_DIST,
    ClosedLoop,
    ClosedLoopGraph,
    describe_controller,
    pad_held,
)
from .compiled import compiled_dae, compiled_function
from .native import integrate_native
from .result import LEADING_COLUMNS, SimResult
from .sampled import integrate_sampled
from .stepping import (
    BLOCK,
    CVODES_METHODS,
    METHODS,
    FunctionBuffers,
    Run,
    accumulate,
    cvodes_options,
    explained,
    interval_step,
    numpy_call,
    onestep_stats,
    solver_output,
    trajectory,
)

__all__ = ["SimSettings", "integrate", "run", "assemble", "scaled_deviation", "versions",
           "METHODS", "CVODES_METHODS", "BLOCK", "numpy_call", "interval_step", "accumulate",
           "onestep_stats", "Run", "SETTING_NAMES", "uses_native", "plain", "SimulatorCache"]


# The most output samples one run may have (a 3600 s run at the default 5 ms output step has
# 720 000); the memory a run needs is checked against validation.MAX_RESULT_BYTES too.
MAX_OUTPUT_SAMPLES = 10_000_000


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
        checked("t_final", self.t_final)
        check_range("dt_out", self.dt_out, 0.0, self.t_final, lo_open=True)
        n = self.t_final / self.dt_out
        if n > MAX_OUTPUT_SAMPLES:
            raise InputError(f"t_final / dt_out = {n:.3g} output samples; allowed at most "
                             f"{MAX_OUTPUT_SAMPLES:.0e} (a longer output step, or a shorter run)")
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise InputError(f"t_final = {self.t_final:g} is not a whole number of output steps "
                             f"of {self.dt_out:g} s; allowed: multiples of {self.dt_out:g} s")
        for name in ("rtol", "atol", "verify_factor", "divergence_bound"):
            checked(name, getattr(self, name))
        object.__setattr__(self, "max_num_steps", checked("max_num_steps", self.max_num_steps))
        if self.ts is not None:
            checked("ts", self.ts)
            if abs(self.dt_out - self.ts) > 1e-12:
                raise InputError(f"dt_out = {self.dt_out:g} must equal ts = {self.ts:g} in the "
                                 "sampled-data mode (the output grid is the sample grid)")
        choice("discretization", self.discretization, ("euler", "zoh"))
        choice("method", self.method, METHODS)
        check_types(self)            # the rest (after the ranges, whose messages say more)

    @property
    def n_out(self) -> int:
        return int(round(self.t_final / self.dt_out)) + 1

    def grid(self) -> np.ndarray:
        return np.linspace(0.0, self.t_final, self.n_out)


# The names of the simulator settings: what an analysis that does not integrate refuses (or
# leaves to the simulated check it runs).
SETTING_NAMES = frozenset(f.name for f in fields(SimSettings))


@dataclass
class SimulatorCache:
    """What the simulator builds once per structure (``GraphCache.owned(SimulatorCache)``)."""

    # (first and last output time, samples, rtol, atol, max_steps, method, compiled) -> CVODES
    integrators: dict = field(default_factory=dict)
    compiled_dae: dict = field(default_factory=dict)  # method -> the DAE compiled to C
    # (hold h, rtol, atol, max_steps, method, compiled) -> one held interval's step
    hold_steps: dict = field(default_factory=dict)
    # (samples, compiled, metrics only) -> the signals mapped over the samples
    signal_maps: dict = field(default_factory=dict)


def _integrator(g: ClosedLoopGraph, grid: np.ndarray, rtol: float, atol: float,
                max_steps: int, method: str, compiled: bool = False):
    """CVODES over the output grid for graph ``g`` (built once per grid and settings)."""
    key = (float(grid[0]), float(grid[-1]), len(grid), rtol, atol, max_steps, method, compiled)
    cache = g.cache.owned(SimulatorCache).integrators
    if key not in cache:
        opts = cvodes_options(rtol, atol, max_steps, method)
        dae = _dae(g, compiled, method)
        cache[key] = ca.integrator("closed_loop_cvodes", "cvodes", dae, float(grid[0]),
                                   grid[1:], opts)
    return cache[key]


def _dae(g: ClosedLoopGraph, compiled: bool, method: str):
    if not compiled:
        return g.dae
    cache = g.cache.owned(SimulatorCache).compiled_dae
    if method not in cache:
        cache[method] = compiled_dae(g.dae, jacobian=method == "bdf")
    return cache[method]


def _hold_step(g: ClosedLoopGraph, h: float, rtol: float, atol: float, max_steps: int,
               method: str, compiled: bool) -> ca.Function:
    key = (h, rtol, atol, max_steps, method, compiled)
    cache = g.cache.owned(SimulatorCache).hold_steps
    if key not in cache:
        cache[key] = interval_step(g.rhs, h, rtol, atol, method, compiled, max_steps,
                                   name="hold_interval", guard=g.guard)
    return cache[key]


def uses_native(settings: SimSettings, method: str | None = None) -> bool:
    """Whether a run with these settings goes through the whole-run compiled integrator
    (sim/native.py): ``compiled=True`` with any method but ``"bdf"`` (which keeps compiled
    CVODES, for stiff settings), and a C compiler on the machine. Without one, compiled runs
    take the interpreted path, and a warning says so once."""
    method = settings.method if method is None else method
    if not settings.compiled or method == "bdf":
        return False
    if _native.native_available():
        return True
    _warn_no_compiler()
    return False


@functools.lru_cache(maxsize=1)
def _warn_no_compiler() -> None:
    warnings.warn("compiled=True: no C compiler (cc or gcc) on the PATH; the run takes the "
                  "interpreted CVODES path", RuntimeWarning, stacklevel=4)


def integrate(cl: ClosedLoop, settings: SimSettings, p: np.ndarray | None = None,
              rtol: float | None = None, atol: float | None = None,
              method: str | None = None, native: bool | None = None) -> Run:
    """Integrate ``cl`` over ``settings.grid()``; on a solver failure keep what was reached.

    ``p`` is either one disturbance vector (held over the whole run: with CVODES, one call over
    the output grid) or an (n_out - 1, 4) sequence held over each output interval (zero-order
    hold: the solver restarts at every interval, blocks of intervals per call). ``method``
    overrides ``settings.method`` (the verification of a dopri run uses CVODES). With
    ``settings.ts`` the sampled-data loop runs instead (sim/sampled.py).

    What the solver prints while it fails (CasADi dumps a failing call's input vectors,
    SUNDIALS its own error lines) is kept off the terminal: the failure's ``reason`` says in
    one line what the solver reported (``failure["solver_output"]`` keeps the first lines).
    """
    if native is None:
        native = uses_native(settings, method)
    if native:
        return integrate_native(cl, settings, p, rtol, atol)[0]
    with solver_output() as captured:
        run = _integrate(cl, settings, p, rtol, atol, method)
    if run.failure is not None:
        run = dataclasses.replace(run, failure=explained(run.failure, captured.getvalue()))
    return run


def _integrate(cl: ClosedLoop, settings: SimSettings, p, rtol, atol, method) -> Run:
    if settings.ts is not None:
        return integrate_sampled(cl, settings, p, rtol, atol, method)
    grid = settings.grid()
    rtol = settings.rtol if rtol is None else rtol
    atol = settings.atol if atol is None else atol
    method = settings.method if method is None else method
    g = cl.graph
    P = np.zeros(N_DIST) if p is None else np.asarray(p, float)
    P = pad_held(P.T).T                 # the paper's four disturbances alone: no wind, noise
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
        X = trajectory(cl.x0, n=len(grid) - 1)
        try:        # only the solver call: a failure here means CVODES stopped
            _, qf = numpy_call(F, {"x0": cl.x0, "p": cl.p(P[0])}, ["xf", "qf"],
                               g.cache.owned(FunctionBuffers), into={"xf": X.T[:, 1:]})
        except RuntimeError as exc:
            first_error = str(exc).strip().splitlines()[-1]
        else:
            excursion = np.diff(np.r_[0.0, qf.ravel()]) if g.guard is not None else None
            return Run(X=X,
                        stats=_stats_of(g.cache.owned(FunctionBuffers).buffer(F).stats()),
                        failure=None, wall_s=time.perf_counter() - t0, excursion=excursion)
    # Held inputs (or, after a failed one-call run, to find where it failed): interval steps.
    step = _hold_step(g, float(grid[1] - grid[0]), rtol, atol, settings.max_num_steps, method,
                      settings.compiled)
    Q = np.vstack([cl.p(P.T), grid[:-1][None, :]])
    X, (S, *E), k_fail, msg = accumulate(step, cl.x0, Q, g.cache)
    wall = time.perf_counter() - t0
    X = trajectory(cl.x0, X)
    stats = {"intervals": S.shape[1]} | onestep_stats(S, grid, method)
    failure = None
    if k_fail is not None:
        failure = {"t": float(grid[k_fail]), "reason": msg}
    elif first_error is not None:   # the one call failed, the interval walk did not
        failure = {"t": float(grid[-1]), "reason": first_error}
    if failure is not None and first_error is not None:
        failure["first_error"] = first_error
    return Run(X=X, stats=stats, failure=failure, wall_s=wall,
                excursion=E[0].ravel() if E else None)


def _stats_of(s: dict) -> dict:
    keep = ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters", "nncfails", "njevals")
    return {k: int(s[k]) for k in keep if k in s}




def _divergence(X: np.ndarray, grid: np.ndarray, names, bound: float) -> dict | None:
    bounded = np.array([n not in DRIFTING_STATES for n in names])
    # NaN propagates through max and min: one pass each decides the usual case, with no
    # |X| temporary (3.4 MB for bp-aladrc, a third of this check's time)
    peak = np.maximum(X.max(axis=0), -X.min(axis=0))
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
    cache = g.cache.owned(SimulatorCache).signal_maps
    if key not in cache:
        f = g.metric_signals if metrics_only else g.signals
        if compiled:
            f = compiled_function(f)
        cache[key] = f.map(n)
    return cache[key]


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
    if uses_native(settings):
        main, S = integrate_native(cl, settings, p, which=1 if metrics_only else 2)
        return assemble(cl, settings, main, p, metadata, signals=S, metrics_only=metrics_only)
    return assemble(cl, settings, integrate(cl, settings, p), p, metadata,
                    metrics_only=metrics_only)


def assemble(cl: ClosedLoop, settings: SimSettings, main: Run, p: np.ndarray | None = None,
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
    # The compiled integrator checked every row it wrote for what _divergence looks for
    # (and stopped at the first): with none found, there is nothing to look for here.
    diverged = None if main.rows_checked else _divergence(X, grid, cl.state_names,
                                                          settings.divergence_bound)
    found = [("singular", _singular(main.excursion, X, grid, cl.state_names)),
             ("diverged", diverged)]
    events = [(e["t"], k, e) for k, e in found if e is not None]
    if events:
        _, status, failure = min(events, key=lambda e: e[0])   # earliest; singular on a tie
        keep = max(int(np.searchsorted(grid, failure["t"])), 1)
        X, grid = X[:keep], grid[:keep]
    names = METRIC_SIGNALS if metrics_only else cl.signal_names
    if signals is None or signals.shape[0] < len(grid):
        P = held_rows(p, len(grid))
        S = numpy_call(_signal_map(cl.graph, len(grid), settings.compiled, metrics_only),
                       {0: grid, 1: X.T, 2: cl.p(P.T)}, 0,
                       cl.graph.cache.owned(FunctionBuffers)).T
    else:
        S = signals[:len(grid)]

    columns = {"t": grid}
    columns |= {n: X[:, i] for i, n in enumerate(cl.state_names)}
    columns |= {n: S[:, i] for i, n in enumerate(names)}
    if held_out is not None:
        # Sampled data: lifts and controls are what the controller held over each sample
        # (the last sample repeats); the continuous-law columns L*_cmd do not apply.
        H = np.vstack([held_out, held_out[-1:]])[: len(grid)] if len(held_out) else \
            np.full((len(grid), 8), np.nan)
        lift_noise = held_rows(p, len(grid))[:, 7:11]
        for i, n in enumerate(LIFT_NAMES):
            if f"rotor_{n}" in cl.state_names:      # lagging rotors: the states are the lifts
                columns[n] = X[:, cl.state_names.index(f"rotor_{n}")]
                columns[f"{n}_cmd"] = H[:, i]
            else:                                   # ideal rotors: the held lift plus noise
                columns[n] = H[:, i] + lift_noise[:, i]
                columns.pop(f"{n}_cmd", None)
        for i, ch in enumerate(CHANNELS):
            columns[f"u_{ch}"] = H[:, 4 + i]
    if metrics_only:
        return SimResult(columns=columns, metadata={"status": status, "failure": failure})
    ordered = {n: columns[n] for n in LEADING_COLUMNS}
    ordered |= {n: v for n, v in columns.items() if n not in ordered}

    meta = dict(metadata or {})
    meta |= {
        "status": status,
        "failure": failure,
        "settings": plain(settings),
        "integrator": ({"plugin": main.solver, "method": "dopri5"} if main.solver else
                       {"plugin": "cvodes" if settings.method in CVODES_METHODS else
                        "quadadrc.sim.onestep (Dormand-Prince 5(4), bisection, max norm)",
                        "method": settings.method, **CVODES_METHODS.get(settings.method, {})})
                      | {
                       "rtol": settings.rtol, "atol": settings.atol,
                       "stats": main.stats, "wall_time_s": main.wall_s},
        "controller": describe_controller(cl.controller),
        "vehicle": plain(cl.vehicle),
        "versions": versions(),
    }
    if settings.verify and status == "ok":
        f = settings.verify_factor
        # A dopri or compiled run is checked against CVODES: a second, independent
        # integrator.
        vm = "adams" if settings.method == "dopri" else settings.method
        # ... on the graph itself, not on code compiled from it (an independent check, and
        # no second library to build for a compiled run).
        plain_settings = dataclasses.replace(settings, compiled=False)
        tight = integrate(cl, plain_settings, p, rtol=settings.rtol / f,
                          atol=settings.atol / f, method=vm, native=False)
        meta["verification"] = _deviation(X, tight.X, cl.state_names, cl.n_plant, settings, tight,
                                          vm)
    return SimResult(columns=ordered, metadata=meta)


def held_rows(p: np.ndarray | None, n: int) -> np.ndarray:
    """The held inputs at each of ``n`` output samples, (n, N_DIST): sample k carries the
    value held on [t_k, t_k+1), the last sample repeats it."""
    P = np.zeros((n, N_DIST)) if p is None else pad_held(np.asarray(p, float).T).T
    if P.ndim == 1:
        return np.tile(P, (n, 1))
    return np.vstack([P, P[-1:]])[:n]


def plain(obj) -> dict:
    """``dataclasses.asdict(obj)`` of a frozen dataclass (the settings, the vehicle), built
    once per object and copied (nested dicts too) for each result's metadata: ``asdict``
    deep-copies every field, a fifth of a compiled run's Python time."""
    try:
        d = _plain(obj)
    except TypeError:                 # unhashable: not remembered
        d = asdict(obj)
    return {k: (dict(v) if isinstance(v, dict) else v) for k, v in d.items()}


@functools.lru_cache(maxsize=256)
def _plain(obj) -> dict:
    return asdict(obj)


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
        "rtol": settings.rtol / settings.verify_factor,
        "atol": settings.atol / settings.verify_factor,
        "max_deviation": float(rel.max()),          # max |x - x_tight| / max(1, max|x_tight|)
        "max_deviation_state": names[j], "max_deviation_t": float(settings.grid()[k]),
        "max_abs_deviation_plant": float(D[:, :n_plant].max()),
        "max_abs_deviation_plant_state": names[jp],
        "stats": tight.stats,
    }


@functools.lru_cache(maxsize=1)
def _versions() -> tuple:
    import importlib.metadata as md  # ~30 ms to import: only once a run records versions
    out: dict[str, str | None] = {"python": platform.python_version()}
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
