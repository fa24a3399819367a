"""The sampled-data closed loop (the paper's Remark 3): the controller runs at a sample time Ts
with its observer discretised, the plant is integrated by CVODES (or the one-step dopri solver)
between samples with the lifts held. One step of the loop is a CasADi Function; a run maps it
over blocks of samples with ``mapaccum``, and its exact Jacobian gives the discrete loop."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import cast

import casadi as ca
import numpy as np

from ..controllers.base import CHANNELS, ControllerInputs, require
from ..model import dynamics as dyn
from ..model.params import check_range
from ..validation import InputError
from .closed_loop import N_DIST, ClosedLoop, measured_outputs, pad_held, plant_dynamics, plant_input
from .compiled import compiled_function
from .stepping import Run, accumulate, interval_step, onestep_stats, trajectory

__all__ = ["DISCRETIZATIONS", "zoh_current_gains", "zoh_matrices", "controller_sample",
           "sampled_step", "SampledStep", "integrate_sampled", "SampledParts", "sampled_parts",
           "SampledCache"]

DISCRETIZATIONS = ("euler", "zoh")


def _column(v):
    return v if isinstance(v, ca.SX) else ca.DM(v)


def zoh_matrices(ts: float, b0) -> tuple[np.ndarray, np.ndarray | ca.SX]:
    """Exact (ZOH) discretisation of the LESO model x' = A x + B b0 u over ``ts`` (b0 a number
    or a symbol)."""
    Phi = np.array([[1.0, ts, ts ** 2 / 2], [0.0, 1.0, ts], [0.0, 0.0, 1.0]])
    Gam = b0 * np.array([ts ** 2 / 2, ts, 0.0]) if not isinstance(b0, ca.SX) else \
        ca.vertcat(b0 * ts ** 2 / 2, b0 * ts, 0.0)
    return Phi, Gam


def zoh_current_gains(w0: float, ts: float) -> np.ndarray:
    """Gains of the current-estimator LESO with its error poles at exp(-w0 ts) (triple).

    Predictor zbar[k+1] = Phi z[k] + Gam u[k], corrector z[k] = zbar[k] + Lc (y[k] - zbar1[k]);
    the error obeys e[k+1] = (Phi - Lc C Phi)... with characteristic polynomial (l - beta)^3,
    beta = exp(-w0 ts), for Lc = [1 - beta^3, 3 (1 - beta)^2 (1 + beta) / (2 ts),
    (1 - beta)^3 / ts^2] (Miklosovic, Radke and Gao, 2006).

    Examples
    --------
    >>> import numpy as np
    >>> Phi, _ = zoh_matrices(0.01, 1.0)
    >>> Lc = zoh_current_gains(20.0, 0.01)
    >>> E = (np.eye(3) - np.outer(Lc, [1, 0, 0])) @ Phi
    >>> bool(np.allclose(np.poly(E), np.poly([np.exp(-0.2)] * 3)))
    True
    """
    sym = isinstance(w0, ca.SX)               # the bandwidth as the graph's parameter
    beta = ca.exp(-w0 * ts) if sym else np.exp(-w0 * ts)
    g = (1 - beta ** 3, 1.5 * (1 - beta) ** 2 * (1 + beta) / ts, (1 - beta) ** 3 / ts ** 2)
    return ca.vertcat(*g) if sym else np.array(g)


@dataclass
class SampledCache:
    """The sampled-data steps built once per structure (``GraphCache.owned(SampledCache)``):
    (ts, discretisation, rtol, atol, method, compiled) -> SampledStep."""

    steps: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SampledStep:
    """``step(x, q) -> (x_next, out, stats[, excursion])`` with q = [d (N_DIST); t_k; du (4);
    closed (4); theta] and out = [lifts (4); u (4)]; ``ts`` and the discretisation it was
    built with. Built once per graph (structure): ``theta`` carries a scenario's numbers."""

    step: ca.Function
    core: ca.Function      # (x, q, ref[4x3]) -> (x_next, out): references as an input
    ts: float
    discretization: str

    @staticmethod
    def q(d, t, theta, du=None, closed=None) -> np.ndarray:
        return np.concatenate([pad_held(np.asarray(d, float).ravel()), [t],
                               np.zeros(4) if du is None else du,
                               np.ones(4) if closed is None else closed,
                               np.asarray(theta, float)])


def controller_sample(cl: ClosedLoop, ts: float, discretization: str = "euler") -> ca.Function:
    """The controller's discrete step as an SX Function (what runs on a flight computer):
    ``(t, xc, y, ref[4x3], du, closed, theta) -> (lifts, u, xc_next)``: observer correction
    (zoh), control law, allocation and rotor saturation, then the observer/adaptation update
    with the control the rotors really apply. ``du = 0, closed = 1`` is normal operation;
    ``theta`` is a scenario's parameter vector (``cl.theta``). Built on the graph of ``cl``'s
    structure, with its parameters as symbols."""
    if discretization not in DISCRETIZATIONS:
        raise InputError(f"discretization = {discretization!r} is not known; allowed: "
                         + ", ".join(DISCRETIZATIONS))
    g = cl.graph
    ctrl = g.controller
    # mypy checks the default in the bool context of the `and` (python/mypy#7192)
    if discretization == "zoh" and getattr(ctrl, "nw", 0):  # type: ignore[arg-type]
        raise InputError(f"discretization 'zoh' needs fixed observer gains; {ctrl.name} retunes "
                         "them online: use 'euler'")
    if discretization == "zoh":
        require(cl.controller, "leso", "the 'zoh' discretisation")
    v = g.vehicle
    nc = cl.n_states - cl.n_plant
    t = ca.SX.sym("t")
    xc = ca.SX.sym("xc", nc)
    y = ca.SX.sym("y", 4)
    du, closed = ca.SX.sym("du", 4), ca.SX.sym("closed", 4)
    ref = ca.SX.sym("ref", len(CHANNELS), 3)
    if discretization == "zoh":
        # The "leso" capability, required above: not in the Controller protocol
        xs = ctrl.split_states(xc)  # type: ignore[attr-defined]
        corrected = []
        for i, ch in enumerate(CHANNELS):
            zb = xs["leso"][i]
            Lc = zoh_current_gains(ctrl.tuning(ch).w0, ts)  # type: ignore[attr-defined]
            corrected.append(zb + _column(Lc) * (y[i] - zb[0]))
        xc_used = ca.vertcat(*corrected, xc[3 * len(CHANNELS):])
    else:
        xc_used = xc
    law = ctrl.law(ControllerInputs(t=t, xc=xc_used, y=y, ref=ref))
    _, lifts, u_obs = plant_input(law, ctrl, v, y, du, closed)
    rate = law.xc_dot(u_obs)
    xc_next = xc_used + ts * rate
    if discretization == "zoh":
        pred = []
        for i, ch in enumerate(CHANNELS):
            # "leso" again, as in the correction above
            Phi, Gam = zoh_matrices(ts, ctrl.tuning(ch).b0)  # type: ignore[attr-defined]
            pred.append(ca.mtimes(ca.DM(Phi), corrected[i]) + _column(Gam) * u_obs[i])
        xc_next = ca.vertcat(*pred, xc_next[3 * len(CHANNELS):])
    ctrl_fn = ca.Function("controller_sample", [t, xc, y, ref, du, closed, g.theta],
                          ca.cse([lifts, law.u, xc_next]))     # shared terms once (closed_loop)
    return ctrl_fn


@dataclass(frozen=True)
class SampledParts:
    """The pieces of one sample of the loop, as SX Functions of the graph's structure (its
    numbers, theta, are inputs): ``controller`` (:func:`controller_sample`), ``plant``
    ``(t, xp, [lifts; d; theta]) -> xp'`` (the rigid body with whatever the vehicle carries,
    the lifts and held inputs held), ``measure`` ``(xp, d, theta) -> y``, ``guard`` (the rigid
    body's singularity excursion, or None) and ``reference`` ``(t) -> ref[4x3]``. The CVODES
    step (:func:`sampled_step`) and the compiled whole run (sim/native.py) are built from
    them."""

    controller: ca.Function
    plant: ca.Function
    measure: ca.Function
    guard: ca.Function | None
    reference: ca.Function


def sampled_parts(cl: ClosedLoop, ts: float, discretization: str = "euler") -> SampledParts:
    """:class:`SampledParts` of ``cl``'s structure at sample time ``ts``."""
    g = cl.graph
    ctrl_fn = controller_sample(cl, ts, discretization)    # validates the discretisation
    v = g.vehicle
    xp, t = ca.SX.sym("xp", cl.n_plant), ca.SX.sym("t")
    L, d = ca.SX.sym("L", 4), ca.SX.sym("d", N_DIST)
    pin = ca.vertcat(L, d, g.theta)
    f = ca.Function("plant", [t, xp, pin], [plant_dynamics(t, xp, L, d, v, cl.vehicle)[0]])
    measure = ca.Function("measure", [xp, d, g.theta],
                          [measured_outputs(xp, d, v, cl.vehicle)])
    excursion = dyn.singularity_excursion(xp, v)
    guard = None if excursion is None else ca.Function("guard", [t, xp, pin], [excursion])
    ref_fn = ca.Function("reference", [t], [g.reference.expr(t)])
    return SampledParts(ctrl_fn, f, measure, guard, ref_fn)


def sampled_step(cl: ClosedLoop, ts: float, discretization: str = "euler", rtol: float = 1e-10,
                 atol: float = 1e-12, method: str = "adams", compiled: bool = False
                 ) -> SampledStep:
    """One sample of the sampled-data loop of ``cl``'s structure (cached on its graph).

    ``euler``: every controller state advances by forward Euler of its own ODE. ``zoh``: the
    four LESOs are the exact-discretised current estimators of :func:`zoh_current_gains`
    (fixed gains: for controllers whose observer gains do not move); any other controller state
    (filters, adaptive gains) advances by forward Euler. The plant between samples is
    integrated by CVODES (``method`` "adams" or "bdf", restarted at every sample) or by the
    one-step Dormand-Prince solver ("dopri", sim/onestep.py). ``compiled`` compiles the
    controller and the plant's right-hand side (CVODES) or the whole step (dopri) to C.
    """
    check_range("ts", ts, 0.0, 1.0, lo_open=True)
    g = cl.graph
    key = (ts, discretization, rtol, atol, method, compiled)
    cache = g.cache.owned(SampledCache).steps
    if key in cache:
        return cache[key]
    parts = sampled_parts(cl, ts, discretization)
    ctrl_fn, f, measure, guard, ref_fn = (parts.controller, parts.plant, parts.measure,
                                          parts.guard, parts.reference)
    n_p = cl.n_plant
    # The plant over one sample with the lifts held, restarted at every sample. With dopri
    # and compiled, the whole step is compiled below instead.
    plant = interval_step(f, ts, rtol, atol, method, compiled and method != "dopri",
                          name="plant_hold", guard=guard)
    if compiled and method != "dopri":
        ctrl_fn = compiled_function(ctrl_fn)
    # The step in MX: controller at t_k, plant over [t_k, t_k + ts]. ``core`` takes the
    # references as an input (analysis); ``step`` evaluates the case's references at t_k and
    # also returns the plant solver's statistics.
    x = ca.MX.sym("x", cl.n_states)
    nd = N_DIST
    q = ca.MX.sym("q", nd + 9 + g.n_theta)
    R = ca.MX.sym("ref", len(CHANNELS), 3)
    dk, tk, duk, clk, thk = q[0:nd], q[nd], q[nd + 1:nd + 5], q[nd + 5:nd + 9], q[nd + 9:]
    xpk, xck = x[:n_p], x[n_p:]
    yk = measure(xpk, dk, thk)          # what the controller samples
    lifts_k, u_k, xc_k1 = ctrl_fn(tk, xck, yk, R, duk, clk, thk)
    xp_k1, st, *exc = plant(xpk, ca.vertcat(lifts_k, dk, thk, tk))
    core_st = ca.Function("sampled_core_stats", [x, q, R],
                          [ca.vertcat(xp_k1, xc_k1), ca.vertcat(lifts_k, u_k), st, *exc])
    # A call of core_st returns the tuple of its outputs (the stubs say one MX).
    core = ca.Function("sampled_core", [x, q, R], cast(tuple[ca.MX, ...], core_st(x, q, R))[:2],
                       ["x", "q", "ref"], ["x_next", "out"])
    # The rigid body's step also returns the singularity excursion over the sample.
    step = ca.Function("sampled_step", [x, q],
                       cast(tuple[ca.MX, ...], core_st(x, q, ref_fn(q[nd]))),
                       ["x", "q"], ["x_next", "out", "stats"] + ["excursion"] * len(exc))
    if compiled and method == "dopri":
        step = compiled_function(step)
    out = SampledStep(step=step, core=core, ts=ts, discretization=discretization)
    cache[key] = out
    return out


def integrate_sampled(cl: ClosedLoop, settings, P: np.ndarray | None = None,
                      rtol: float | None = None, atol: float | None = None,
                      method: str | None = None):
    """Run the sampled-data loop over ``settings.grid()`` (its step is ``settings.ts``);
    ``simulator.integrate`` calls this when ``settings.ts`` is set.

    Returns the simulator's run record: X (k + 1, nx), ``held`` (k, 8) the lifts and u held
    over each sample, stats, failure or None and wall time, k the samples completed.
    """
    rtol = settings.rtol if rtol is None else rtol
    atol = settings.atol if atol is None else atol
    method = settings.method if method is None else method
    S = sampled_step(cl, settings.ts, settings.discretization, rtol, atol, method,
                     settings.compiled)
    grid = settings.grid()
    n = len(grid) - 1
    P = np.zeros((n, N_DIST)) if P is None else pad_held(np.asarray(P, float).T).T
    if P.ndim == 1:
        P = np.tile(P, (n, 1))
    Q = np.vstack([P.T, grid[:-1][None, :], np.zeros((4, n)), np.ones((4, n)),
                   np.repeat(cl.theta[:, None], n, axis=1)])
    t0 = time.perf_counter()
    Xn, (OUT, ST, *EXC), k_fail, msg = accumulate(S.step, cl.x0, Q, cl.graph.cache)
    wall = time.perf_counter() - t0
    failure = None if k_fail is None else {"t": float(grid[k_fail]), "reason": msg}
    return Run(X=trajectory(cl.x0, Xn), held=OUT.T, failure=failure, wall_s=wall,
                stats={"samples": OUT.shape[1]} | onestep_stats(ST, grid, method),
                excursion=EXC[0].ravel() if EXC else None)
