"""Stepping: what integrates a closed loop (or a plant) interval by interval, for the
continuous simulator (sim/simulator.py) and the sampled-data loop (sim/sampled.py) alike. Both
depend on this module; it depends on neither.

- :func:`interval_step`: one interval of an ODE with its input held (CVODES restarted at every
  interval, or the one-step Dormand-Prince solver of sim/onestep.py), optionally compiled;
- :func:`accumulate`: a step fed back over many intervals, in blocks of one ``mapaccum`` call;
- :func:`numpy_call`: a CasADi Function evaluated through a function buffer into NumPy arrays;
  :class:`FunctionBuffers` keeps those buffers, one per Function;
- :class:`Run`: the record of one integration; :func:`trajectory`, :func:`onestep_stats`.
"""

from __future__ import annotations

import contextlib
import io
import re
import threading
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..validation import InputError
from .compiled import compiled_dae, compiled_function
from .onestep import interval_solver

__all__ = ["CVODES_METHODS", "METHODS", "BLOCK", "Run", "numpy_call", "FunctionBuffers",
           "BlockMaps",
           "cvodes_options",
           "solver_output", "explained",
           "interval_step", "accumulate", "trajectory", "onestep_stats"]

CVODES_METHODS: dict[str, dict[str, Any]] = {
    # Adams at most order 5: above it the method's stability region shrinks below the
    # observers' fast poles (about -3 w0), and CVODES' order selection, having climbed to
    # order 7-12, is held to steps that stability (not accuracy) allows, at about one
    # evaluation a step: Case 1 LADRC took 2549 evaluations at 5 kg and 2983 at 6 kg against
    # 1143-1436 at the other loads. At order 5 it takes 1114-1179 at every load of 0-6 kg,
    # with the same error against an rtol 1e-12 solution (7e-7 at most, 5.9e-7 before).
    # CasADi's CVODES option is "max_order" ("max_multistep_order" is IDAS' and does nothing
    # here).
    "adams": {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
              "max_order": 5},
    "bdf": {"linear_multistep_method": "bdf", "nonlinear_solver_iteration": "newton"},
}
METHODS = (*CVODES_METHODS, "dopri")

# Intervals per mapaccum call. CasADi 3.8 builds mapaccum(n) in time that grows faster than n
# (measured: 7.5 ms at n = 316, 0.13 s at 1000, 1.5 s at 10 000, for a trivial step), so a
# long run is a few calls of one mapped block (40 calls for 10 000 holds), never one per step.
BLOCK = 250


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


@dataclass(eq=False)
class FunctionBuffers:
    """The function buffers :func:`numpy_call` evaluates through, one per CasADi Function: a
    structure's ``GraphCache.owned(FunctionBuffers)``, or a caller's own (the Lyapunov
    check's mapped functions).

    An entry is keyed by ``id(F)`` and holds ``F`` itself, and it is handed out only for that
    very object (``is``): ids are reused once an object is freed, and another Function's
    buffer has other sizes and other solver memory (it would write past the arrays given).
    Holding ``F`` keeps its id from being reused while the entry lives; the identity check
    keeps that true whatever else writes here.

    Entries are per thread: a buffer is one solver memory and one set of argument pointers,
    and two threads evaluating through it at once (a Dask worker with several threads, a
    thread pool) overwrite each other's pointers and corrupt the heap. Each thread gets its
    own buffer of ``F``; ``len`` and ``in`` answer for the calling thread.

    Examples
    --------
    >>> import casadi as ca
    >>> x = ca.SX.sym("x")
    >>> F, G = ca.Function("F", [x], [2 * x]), ca.Function("G", [x], [x + 1])
    >>> buffers = FunctionBuffers()
    >>> buffers.buffer(F) is buffers.buffer(F), buffers.buffer(F) is buffers.buffer(G)
    (True, False)
    >>> len(buffers), F in buffers
    (2, True)
    """

    # per thread: id(F) -> (F, CasADi FunctionBuffer, its trigger, _plan(F))
    _local: threading.local = field(default_factory=threading.local, repr=False)

    @property
    def _entries(self) -> dict[int, tuple]:
        entries = getattr(self._local, "entries", None)
        if entries is None:
            entries = self._local.entries = {}
        return entries

    def _entry(self, F: ca.Function) -> tuple:
        entries = self._entries
        got = entries.get(id(F))
        if got is None or got[0] is not F:
            got = entries[id(F)] = (F, *F.buffer(), _plan(F))
        return got

    def buffer(self, F: ca.Function):
        """The CasADi ``FunctionBuffer`` of ``F`` (created on first use): its ``stats()`` are
        the solver counters of the last evaluation through it."""
        return self._entry(F)[1]

    def __contains__(self, F: object) -> bool:
        got = self._entries.get(id(F))
        return got is not None and got[0] is F

    def __len__(self) -> int:
        return len(self._entries)


def numpy_call(F: ca.Function, args: dict, out, cache: FunctionBuffers | None = None,
               into: dict | None = None):
    """Evaluate ``F`` on NumPy inputs into NumPy outputs through a CasADi function buffer.

    Converting a large DM result to NumPy costs more than integrating it (about 20 ms for a
    201-state loop on a 2001-point grid); the buffer writes the result in place instead.
    ``args`` maps input names or indices to arrays (missing inputs are zero); ``out`` is an
    output name or index (returns one (rows, cols) array) or a list of them (returns a tuple,
    all from one evaluation). Sparse outputs (Jacobians) come back dense. A buffer owns solver
    memory (CVODES is set up once per buffer), so pass ``cache`` (a :class:`FunctionBuffers`) to
    reuse it across calls.
    ``into`` maps dense outputs (names or indices) to caller-owned, Fortran-contiguous arrays of
    their shape that the buffer writes into (a trajectory lands in its final array, uncopied).
    """
    if isinstance(cache, FunctionBuffers):
        _, buf, trigger, plan = cache._entry(F)
    elif cache is not None:
        raise InputError(f"cache = {type(cache).__name__} is not allowed; allowed: a "
                         "FunctionBuffers (GraphCache.owned(FunctionBuffers)) or None")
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
        # numpy's stubs give ndarray __buffer__ only for Python >= 3.12; mypy targets 3.10
        buf.set_arg(i, memoryview(a))  # type: ignore[arg-type]
    outs = out if isinstance(out, (list, tuple)) else [out]
    want = [plan["index_out"][o] if isinstance(o, str) else o for o in outs]
    bufs = [np.empty(nnz) for nnz, _, _ in plan["outs"]]     # structural nonzeros only
    for j, a in (into or {}).items():
        j = plan["index_out"][j] if isinstance(j, str) else j
        nnz, shape, where = plan["outs"][j]
        if where is not None or a.shape != shape or not a.flags.f_contiguous:
            raise RuntimeError(f"numpy_call: output {j} of {F.name()} needs a dense "
                               f"Fortran-contiguous {shape} array")
        bufs[j] = a.reshape(-1, order="F")                       # a view: no copy
    for j, r in enumerate(bufs):
        buf.set_res(j, memoryview(r))  # type: ignore[arg-type]  # as set_arg above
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


def cvodes_options(rtol: float, atol: float, max_steps: int, method: str) -> dict:
    return {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps} | CVODES_METHODS[method]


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
            step = compiled_function(step)
        return step
    tau, t0 = ca.SX.sym("tau"), ca.SX.sym("t0")
    dae = {"x": x, "t": tau, "p": ca.vertcat(p, t0), "ode": f(t0 + tau, x, p)}
    if guard is not None:
        dae["quad"] = guard(t0 + tau, x, p)
    problem: dict[str, ca.SX] | ca.Function = dae
    if compiled:
        problem = compiled_dae(dae, f"qa_{name}_dae", jacobian=method == "bdf")
    G = ca.integrator(f"{name}_cvodes", "cvodes", problem, 0.0, h,
                      cvodes_options(rtol, atol, max_steps, method))
    xm, qm = ca.MX.sym("x", nx), ca.MX.sym("q", p.numel() + 1)
    sol = G(x0=xm, p=qm)
    if guard is None:
        return ca.Function(name, [xm, qm], [sol["xf"], ca.DM.nan(2, 1)],
                           ["x", "q"], ["x_next", "stats"])
    return ca.Function(name, [xm, qm], [sol["xf"], ca.DM.nan(2, 1), sol["qf"]],
                       ["x", "q"], ["x_next", "stats", "excursion"])


def accumulate(step: ca.Function, x0: np.ndarray, Q: np.ndarray, cache,
               block: int = BLOCK):
    """Run ``step(x, q) -> (x_next, *outs)`` over the columns of ``Q``, feeding x back.

    Blocks of ``block`` steps are one ``mapaccum`` call each (through function buffers; the
    maps and buffers are kept in ``cache``, a ``GraphCache``: its ``owned(FunctionBuffers)``).
    A solver error inside a block is located by walking that block alone, one step at a time.
    Returns (X (nx, k), [outs (m, k)], k_failed or None, message or None), with k the number of
    steps completed.
    """
    n = Q.shape[1]
    X = np.empty((step.size1_out(0), n))
    outs = [np.empty((step.size1_out(j), n)) for j in range(1, step.n_out())]
    maps = cache.owned(BlockMaps).blocks.setdefault((step.name(), id(step)), {"step": step})
    x = np.asarray(x0, float)
    for k0 in range(0, n, block):
        nb = min(block, n - k0)
        if nb not in maps:
            maps[nb] = step.mapaccum(f"{step.name()}_block", nb)
        try:        # only the solver call: a failure here means the integrator stopped
            res = numpy_call(maps[nb], {0: x, 1: Q[:, k0:k0 + nb]}, list(range(step.n_out())),
                             cache.owned(FunctionBuffers))
        except RuntimeError:
            for k in range(k0, k0 + nb):
                try:
                    res = step(x, Q[:, k])
                except RuntimeError as exc:
                    msg = str(exc).strip().splitlines()[-1]
                    return X[:, :k], [o[:, :k] for o in outs], k, msg
                res = [np.asarray(r).ravel() for r in res]
                x = X[:, k] = res[0]
                for o, r in zip(outs, res[1:], strict=True):
                    o[:, k] = r
            return X[:, :k0 + nb], [o[:, :k0 + nb] for o in outs], None, None
        X[:, k0:k0 + nb] = res[0]
        for o, r in zip(outs, res[1:], strict=True):
            o[:, k0:k0 + nb] = r
        x = res[0][:, -1]
    return X, outs, None, None


@dataclass
class BlockMaps:
    """The ``mapaccum`` blocks of each interval step (``GraphCache.owned(BlockMaps)``):
    (step's name, id(step)) -> {"step": the step (kept, so its id is not reused), block
    size: its mapaccum}."""

    blocks: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Run:
    """One integration: the trajectory kept up to a failure, the solver's statistics, where
    it failed (or None), its wall time, and for sampled data the held lifts and controls."""

    X: np.ndarray          # (n_out, nx), trajectory up to the failure (if any)
    stats: dict
    failure: dict | None
    wall_s: float
    held: np.ndarray | None = None   # sampled data: (k, 8) lifts and u held over each sample
    # Rigid body: (k,) time integral of max(0, |theta| - limit) over each interval [rad s]
    excursion: np.ndarray | None = None
    # The integrator when it is not the settings' method (the compiled whole-run one)
    solver: str | None = None
    # Every row was checked for a non-finite value and a bounded state beyond the bound,
    # and none held one (the compiled integrator stops at the first it finds)
    rows_checked: bool = False


def onestep_stats(S: np.ndarray, grid: np.ndarray, method: str) -> dict:
    """The counters of a held or sampled run from the steps' ``stats`` rows (dopri only:
    CVODES' counters are not visible through the map)."""
    if method != "dopri":
        return {}
    unmet = np.flatnonzero(S[1] > 0)
    return {"nsteps": int(S[0].sum()), "nfevals": 6 * int(S[0].sum()) + S.shape[1],
            "unmet_steps": int(S[1].sum()),      # nfevals: 6 per step + each first stage
            "first_unmet_t": float(grid[unmet[0]]) if len(unmet) else None}


def trajectory(x0: np.ndarray, XT: np.ndarray | None = None, n: int | None = None
               ) -> np.ndarray:
    """(n + 1, nx) trajectory from x0 and the solver's (nx, n) columns ``XT``, as the
    transposed view of one Fortran-ordered (nx, n + 1) array: its transpose is what the signal
    map reads, so neither the solver's output nor the signals' input is copied. Without ``XT``
    the array is returned with only x0 filled, for a solver to write ``out.T[:, 1:]`` into."""
    n = XT.shape[1] if XT is not None else n
    assert n is not None, "trajectory: give XT or n"
    out = np.empty((len(x0), n + 1), order="F")
    out[:, 0] = x0
    if XT is not None:
        out[:, 1:] = XT
    return out.T


@contextlib.contextmanager
def solver_output():
    """Python's ``sys.stderr`` taken into a buffer while a solver runs: CasADi writes there
    (through Python) the input vectors of a call that failed, and SUNDIALS its error lines;
    neither belongs on a user's terminal (:func:`explained` puts the gist in the failure).
    Process-wide while it lasts, like any redirection of ``sys.stderr``."""
    buf = io.StringIO()
    with contextlib.redirect_stderr(buf):
        yield buf


_SUNDIALS_LINE = re.compile(r"^At t = .*$", re.M)
_RETURNED = re.compile(r'(CVode|IDA|CVodeF|CVodeB)\w* returned "?(\w+)"?')


def explained(failure: dict, captured: str) -> dict:
    """``failure`` with a one-line ``reason`` (which solver call returned what, and the
    solver's own sentence on it) instead of CasADi's source path, and ``solver_output``: the
    first distinct lines the solver printed (not the input vectors), for whoever needs them."""
    out = dict(failure)
    reason = str(out.get("reason") or "")
    m = _RETURNED.search(reason)
    said = _SUNDIALS_LINE.findall(captured)
    if m:
        reason = f"CVODES stopped ({m.group(2)})" + (f": {said[0].strip()}" if said else "")
    out["reason"] = " ".join(reason.split())
    lines = []              # the solver's sentences, once each; not the input vectors
    for ln in captured.splitlines():
        if ln.strip() and not ln.startswith("Input ") and ln[:300] not in lines:
            lines.append(ln[:300])
    if lines:
        out["solver_output"] = lines[:4]
    return out
