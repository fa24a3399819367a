# Integration of a closed loop with CasADi's CVODES: one integrator call over the output grid.

from __future__ import annotations

import platform
import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from ..model.params import check_range
from ..model.dynamics import LIFT_NAMES
from .closed_loop import ClosedLoop
from .result import LEADING_COLUMNS, SimResult

__all__ = ["SimSettings", "integrate", "run", "METHODS", "numpy_call"]

METHODS = {
    "adams": {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"},
    "bdf": {"linear_multistep_method": "bdf", "nonlinear_solver_iteration": "newton"},
}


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
    # CVODES scheme: "adams" (Adams-Moulton with functional iteration: no Jacobian, fastest for
    # this non-stiff loop) or "bdf" (BDF with Newton iteration and a dense Jacobian: for stiff
    # settings such as very high observer bandwidths) ["adams"]
    method: str = "adams"
    # Sampled-data mode (Remark 3): controller sample time [s] and the observer's
    # discretisation, "euler" or "zoh" (current estimator); None runs the continuous loop.
    ts: float | None = None
    discretization: str = "euler"
    # Compile the right-hand side to C once and cache it on disk (sim/compiled.py): about 2x
    # faster integration for the large BP loops, at a one-off compile of a few seconds [False]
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


def numpy_call(F: ca.Function, args: dict, out, cache: dict | None = None):
    """Evaluate ``F`` on NumPy inputs into NumPy outputs through a CasADi function buffer.

    Converting a large DM result to NumPy costs more than integrating it (about 20 ms for a
    201-state loop on a 2001-point grid); the buffer writes the result in place instead.
    ``args`` maps input names or indices to arrays (missing inputs are zero); ``out`` is an
    output name or index (returns one (rows, cols) array) or a list of them (returns a tuple,
    all from one evaluation). A buffer owns solver memory (CVODES is set up once per buffer),
    so pass ``cache`` to reuse it across calls.
    """
    if cache is not None:
        if ("buffer", id(F)) not in cache:
            cache[("buffer", id(F))] = (F, *F.buffer())
        _, buf, trigger = cache[("buffer", id(F))]
    else:
        buf, trigger = F.buffer()
    keep = []
    for k, v in args.items():
        a = np.asfortranarray(np.asarray(v, dtype=float)).ravel(order="F")
        keep.append(a)
        buf.set_arg(F.index_in(k) if isinstance(k, str) else k, memoryview(a))
    outs = out if isinstance(out, (list, tuple)) else [out]
    res = []
    for o in outs:
        j = F.index_out(o) if isinstance(o, str) else o
        n, m = F.size_out(j)
        r = np.empty(n * m)
        buf.set_res(j, memoryview(r))
        res.append(r.reshape((n, m), order="F"))
    trigger()
    return tuple(res) if isinstance(out, (list, tuple)) else res[0]


def _opts(rtol: float, atol: float, max_steps: int, method: str) -> dict:
    return {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps} | METHODS[method]


def _integrator(cl: ClosedLoop, grid: np.ndarray, rtol: float, atol: float, max_steps: int,
                method: str, compiled: bool = False):
    key = ("grid", float(grid[0]), float(grid[-1]), len(grid), rtol, atol, max_steps, method,
           compiled)
    if key not in cl.cache:
        opts = _opts(rtol, atol, max_steps, method)
        dae = _dae(cl.dae, compiled, cl)
        cl.cache[key] = ca.integrator("closed_loop_cvodes", "cvodes", dae, float(grid[0]),
                                      grid[1:], opts)
    return cl.cache[key]


def _dae(dae: dict, compiled: bool, cl):
    if not compiled:
        return dae
    if ("compiled_dae", id(dae["ode"])) not in cl.cache:
        from .compiled import compiled_dae
        cl.cache[("compiled_dae", id(dae["ode"]))] = compiled_dae(dae)
    return cl.cache[("compiled_dae", id(dae["ode"]))]


def _step_integrator(cl: ClosedLoop, h: float, rtol: float, atol: float, max_steps: int,
                     method: str):
    """One interval [t0, t0 + h] with the disturbance and t0 as parameters."""
    key = ("step", h, rtol, atol, max_steps, method)
    if key not in cl.cache:
        tau = ca.SX.sym("tau")
        t0 = ca.SX.sym("t0")
        ode = ca.substitute(cl.dae["ode"], cl.dae["t"], t0 + tau)
        dae = {"x": cl.dae["x"], "t": tau, "p": ca.vertcat(cl.dae["p"], t0), "ode": ode}
        cl.cache[key] = ca.integrator("closed_loop_step", "cvodes", dae, 0.0, h,
                                      _opts(rtol, atol, max_steps, method))
    return cl.cache[key]


def _hold_integrator(cl: ClosedLoop, h: float, n: int, rtol: float, atol: float, max_steps: int,
                     method: str):
    """n hold intervals in one call: the one-interval integrator mapped with ``mapaccum``.

    CVODES restarts at every interval, so a zero-order-hold input never makes it step over a
    discontinuity.
    """
    key = ("hold", h, n, rtol, atol, max_steps, method)
    if key not in cl.cache:
        G = _step_integrator(cl, h, rtol, atol, max_steps, method)
        x = ca.MX.sym("x", cl.n_states)
        q = ca.MX.sym("q", G.size1_in("p"))
        step = ca.Function("hold_step", [x, q], [G(x0=x, p=q)["xf"]])
        cl.cache[key] = step.mapaccum("hold_sequence", n)
    return cl.cache[key]


@dataclass(frozen=True)
class _Run:
    X: np.ndarray          # (n_out, nx), trajectory up to the failure (if any)
    stats: dict
    failure: dict | None
    wall_s: float


def integrate(cl: ClosedLoop, settings: SimSettings, p: np.ndarray | None = None,
              rtol: float | None = None, atol: float | None = None) -> _Run:
    """Integrate ``cl`` over ``settings.grid()``; on a CVODES failure keep what was reached.

    ``p`` is either one disturbance vector (held over the whole run: one CVODES call over the
    output grid) or an (n_out - 1, 4) sequence held over each output interval (zero-order
    hold: a one-interval integrator mapped over the grid, still one call).
    """
    grid = settings.grid()
    rtol = settings.rtol if rtol is None else rtol
    atol = settings.atol if atol is None else atol
    n_p = cl.dae["p"].numel()
    P = np.zeros(n_p) if p is None else np.asarray(p, float)
    held = P.ndim == 2
    if P.ndim == 1:
        P = np.tile(P, (len(grid) - 1, 1))
    if P.shape != (len(grid) - 1, n_p):
        raise ValueError(f"disturbance sequence has shape {P.shape}; expected "
                         f"({len(grid) - 1}, {n_p})")
    if held:
        h = float(grid[1] - grid[0])
        F = _hold_integrator(cl, h, len(grid) - 1, rtol, atol, settings.max_num_steps,
                             settings.method)
        args, out = {0: cl.x0, 1: np.vstack([P.T, grid[:-1][None, :]])}, 0
    else:
        F = _integrator(cl, grid, rtol, atol, settings.max_num_steps, settings.method,
                        settings.compiled)
        args, out = {"x0": cl.x0, "p": P[0]}, "xf"
    t0 = time.perf_counter()
    try:        # only the solver call: a failure here means CVODES stopped
        xf = numpy_call(F, args, out, cl.cache)
    except RuntimeError as exc:
        first_error = str(exc).strip().splitlines()[-1]
    else:
        wall = time.perf_counter() - t0
        stats = ({"intervals": len(grid) - 1} if held
                 else _stats_of(cl.cache[("buffer", id(F))][1].stats()))
        return _Run(X=np.vstack([cl.x0[None, :], xf.T]), stats=stats, failure=None, wall_s=wall)
    # Failure path only: walk the grid one interval at a time to keep the trajectory.
    G = _step_integrator(cl, float(grid[1] - grid[0]), rtol, atol, settings.max_num_steps,
                         settings.method)
    rows = [cl.x0]
    failure = None
    for k in range(len(grid) - 1):
        try:
            rows.append(np.asarray(G(x0=rows[-1], p=np.append(P[k], grid[k]))["xf"]).ravel())
        except RuntimeError as exc:
            msg = str(exc).strip().splitlines()[-1]
            failure = {"t": float(grid[k]), "reason": msg, "first_error": first_error}
            break
    wall = time.perf_counter() - t0
    return _Run(X=np.array(rows), stats=_stats(G), failure=failure or
                {"t": float(grid[-1]), "reason": first_error}, wall_s=wall)


def _stats(F: ca.Function) -> dict:
    return _stats_of(F.stats())


def _stats_of(s: dict) -> dict:
    keep = ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters", "nncfails", "njevals")
    return {k: int(s[k]) for k in keep if k in s}


# Horizontal position and velocity drift without bound whenever an attitude is held (they
# never feed back): only non-finite values count as divergence for them.
_DRIFTING = ("x", "y", "vx", "vy")


def _divergence(X: np.ndarray, grid: np.ndarray, names, bound: float) -> dict | None:
    bounded = np.array([n not in _DRIFTING for n in names])
    bad = ~np.isfinite(X) | ((np.abs(X) > bound) & bounded[None, :])
    if not bad.any():
        return None
    k, j = np.argwhere(bad)[0]
    return {"t": float(grid[k]), "state": names[j], "value": float(X[k, j]), "bound": bound}


def run(cl: ClosedLoop, settings: SimSettings, p: np.ndarray | None = None,
        metadata: dict | None = None) -> SimResult:
    """Simulate and return a :class:`SimResult` with states, signals and metadata."""
    held_out = None
    if settings.ts is not None:
        from .sampled import integrate_sampled
        X, held_out, stats, failure0, wall = integrate_sampled(cl, settings, p)
        main = _Run(X=X, stats=stats, failure=failure0, wall_s=wall)
    else:
        main = integrate(cl, settings, p)
    grid = settings.grid()[: main.X.shape[0]]
    X = main.X
    status, failure = "ok", None
    div = _divergence(X, grid, cl.state_names, settings.divergence_bound)
    if main.failure is not None:
        status, failure = "failed", main.failure
    if div is not None:
        status, failure = "diverged", div
        keep = max(int(np.searchsorted(grid, div["t"])), 1)
        X, grid = X[:keep], grid[:keep]
    n_p = cl.dae["p"].numel()
    P = np.zeros((len(grid), n_p)) if p is None else np.asarray(p, float)
    if P.ndim == 1:
        P = np.tile(P, (len(grid), 1))
    else:  # sample k carries the value held on [t_k, t_k+1); the last sample repeats it
        P = np.vstack([P, P[-1:]])[: len(grid)]
    S = np.asarray(cl.signals.map(len(grid))(grid, X.T, P.T)).T

    columns = {"t": grid}
    columns |= {n: X[:, i] for i, n in enumerate(cl.state_names)}
    columns |= {n: S[:, i] for i, n in enumerate(cl.signal_names)}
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
    ordered = {n: columns[n] for n in LEADING_COLUMNS}
    ordered |= {n: v for n, v in columns.items() if n not in ordered}

    meta = dict(metadata or {})
    meta |= {
        "status": status,
        "failure": failure,
        "settings": asdict(settings),
        "integrator": {"plugin": "cvodes", "method": settings.method, **METHODS[settings.method],
                       "rtol": settings.rtol, "atol": settings.atol,
                       "stats": main.stats, "wall_time_s": main.wall_s},
        "controller": cl.controller.describe(),
        "vehicle": asdict(cl.vehicle),
        "versions": versions(),
    }
    if settings.verify and status == "ok":
        f = settings.verify_factor
        if settings.ts is not None:
            from .sampled import integrate_sampled
            Xt, _, st, fl, wt = integrate_sampled(cl, settings, p, rtol=settings.rtol / f,
                                                  atol=settings.atol / f)
            tight = _Run(X=Xt, stats=st, failure=fl, wall_s=wt)
        else:
            tight = integrate(cl, settings, p, rtol=settings.rtol / f, atol=settings.atol / f)
        meta["verification"] = _deviation(X, tight.X, cl.state_names, cl.n_plant, settings, tight)
    return SimResult(columns=ordered, metadata=meta)


def _deviation(X, Xt, names, n_plant, settings, tight) -> dict:
    if tight.failure is not None:
        return {"ok": False, "reason": f"tight re-integration failed: {tight.failure['reason']}"}
    D = np.abs(X - Xt)
    scale = np.maximum(1.0, np.abs(Xt).max(axis=0))
    rel = D / scale
    k, j = np.unravel_index(np.argmax(rel), rel.shape)
    jp = int(np.argmax(D[:, :n_plant].max(axis=0)))
    return {
        "rtol": settings.rtol / settings.verify_factor, "atol": settings.atol / settings.verify_factor,
        "max_deviation": float(rel.max()),          # max |x - x_tight| / max(1, max|x_tight|)
        "max_deviation_state": names[j], "max_deviation_t": float(settings.grid()[k]),
        "max_abs_deviation_plant": float(D[:, :n_plant].max()),
        "max_abs_deviation_plant_state": names[jp],
        "stats": tight.stats,
    }


def versions() -> dict:
    import importlib.metadata as md
    out = {"python": platform.python_version()}
    for pkg in ("quadadrc", "casadi", "numpy", "scipy", "control", "sympy"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out
