# Linearisation of the closed loop around a trimmed operating point, from exact CasADi Jacobians
# of the graph the simulator integrates, and the per-channel frequency-domain analysis
# (margins, bandwidth, sensitivity peak, disk margin, poles, robustness to b/b0) with
# python-control.

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field

import casadi as ca
import control
import numpy as np

from ..controllers.base import CHANNELS
from ..model.dynamics import OUTPUT_NAMES, STATE_NAMES

__all__ = ["OperatingPoint", "OPERATING_POINTS", "operating_point", "Trim", "trim",
           "LinearModel", "linear_model", "linearize", "ChannelAnalysis", "analyse_channel",
           "analyse", "loop_transfer", "plant_transfer", "closed_loop_transfer",
           "controller_transfer", "discrete_model", "max_stable_w0_ts", "DiscreteModel",
           "stable_gain_band", "OMEGA"]

# States that never feed back into the controlled outputs (horizontal position and velocity):
# a tilted attitude accelerates them for ever, so they are left out of the trim and the model.
FREE_STATES = ("x", "y", "vx", "vy")
OMEGA = np.logspace(-2, 4, 3000)   # rad/s, grid for the disk margin
_TINY = 1e-11                      # relative size below which a Jacobian entry counts as zero


@dataclass(frozen=True)
class OperatingPoint:
    """A steady attitude and altitude to trim and linearise at (SI units, radians).

    Examples
    --------
    >>> operating_point("hover").z
    6.0
    """

    name: str
    z: float = 6.0                    # m
    phi: float = 0.0                  # rad
    theta: float = 0.0                # rad
    psi: float = 0.0                  # rad
    load_mass: float | None = None    # kg; None keeps the vehicle's

    def __post_init__(self) -> None:
        from ..model.params import check_range
        check_range("op.z", self.z)
        for n in ("phi", "theta"):
            check_range(f"op.{n}", getattr(self, n), -1.2, 1.2)
        check_range("op.psi", self.psi, -math.pi, math.pi)

    def outputs(self) -> np.ndarray:
        return np.array([self.z, self.phi, self.theta, self.psi])


OPERATING_POINTS = {
    "hover": OperatingPoint("hover"),
    "case1-final": OperatingPoint("case1-final", 6.0, math.radians(45), math.radians(35),
                                  math.radians(55)),
}


def operating_point(op) -> OperatingPoint:
    """``op`` as an :class:`OperatingPoint`: a name of ``OPERATING_POINTS`` or the object."""
    if isinstance(op, OperatingPoint):
        return op
    try:
        return OPERATING_POINTS[op]
    except (KeyError, TypeError):
        raise ValueError(f"op = {op!r} is not known; allowed: " + ", ".join(OPERATING_POINTS)
                         + " (or an OperatingPoint)") from None


@dataclass(frozen=True)
class Trim:
    x: np.ndarray            # full closed-loop state at the trim
    ref: np.ndarray          # 4 x 3 references (value, rate, acceleration)
    kept: tuple[int, ...]    # indices of the states in the linear model
    residual: float          # max |xdot| over the kept states at the trim


def _core_args(cl, x, ref, closed, du=None):
    return (0.0, x, np.zeros(4), ref, np.zeros(4) if du is None else du, closed)


def trim(cl, op: OperatingPoint, tol: float = 1e-12, max_iter: int = 50) -> Trim:
    """Find the equilibrium of the closed loop at ``op`` and check it.

    The outputs are pinned at ``op`` and the other kept states solve xdot = 0 by Gauss-Newton
    with minimum-norm steps (``lstsq``) on the exact CasADi Jacobian. The equilibrium
    equations are redundant (an observer's z2' = z3 + b0 u holds for any z3 at rest) and an
    adaptive controller has a manifold of equilibria; minimum-norm steps from the controller's
    own initial state pick the equilibrium nearest to it. The residual is returned, not assumed.
    """
    names = cl.state_names
    free = [names.index(n) for n in FREE_STATES]
    pinned = [names.index(n) for n in OUTPUT_NAMES]
    kept = tuple(i for i in range(len(names)) if i not in free)
    unknown = [i for i in kept if i not in pinned]
    ref = np.zeros((4, 3))
    ref[:, 0] = op.outputs()
    xp0 = np.zeros(len(STATE_NAMES))
    xp0[pinned] = op.outputs()
    x = np.concatenate([xp0, cl.controller.initial_state(op.outputs())])
    xs = ca.SX.sym("x", cl.n_states)
    xdot = cl.core(0.0, xs, ca.DM.zeros(4), ref, ca.DM.zeros(4), ca.DM.ones(4))[0]
    r = xdot[list(kept)]
    F = ca.Function("trim_newton", [xs], [r, ca.jacobian(r, xs)[:, unknown]])
    for _ in range(max_iter):
        res, J = (np.asarray(v) for v in F(x))
        res = res.ravel()
        if np.abs(res).max() <= tol:
            break
        step = np.linalg.lstsq(J, -res, rcond=None)[0]
        x[unknown] += step
    res = np.asarray(F(x)[0]).ravel()
    return Trim(x=x, ref=ref, kept=kept, residual=float(np.abs(res).max()))


def _jacobians(cl):
    """Exact Jacobians of (xdot, y, u) w.r.t. x, the reference values, d and du."""
    if "linear_jac" not in cl.cache:
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", cl.n_states)
        d, du, closed = ca.SX.sym("d", 4), ca.SX.sym("du", 4), ca.SX.sym("closed", 4)
        ref = ca.SX.sym("ref", 4, 3)
        xdot, y, u = cl.core(t, x, d, ref, du, closed)
        w = ca.vertcat(ref[:, 0], d, du)
        outs = ca.vertcat(y, u)
        cl.cache["linear_jac"] = ca.Function(
            "linear_jac", [t, x, ref, d, du, closed],
            [ca.jacobian(xdot, x), ca.jacobian(xdot, w), ca.jacobian(outs, x),
             ca.jacobian(outs, w)])
    return cl.cache["linear_jac"]


INPUT_NAMES = tuple(f"r_{ch}" for ch in CHANNELS) + tuple(f"d_{ch}" for ch in CHANNELS) + \
    tuple(f"du_{ch}" for ch in CHANNELS)
OUT_NAMES = tuple(CHANNELS) + tuple(f"u_{ch}" for ch in CHANNELS)


def _held_input(cl, tr: Trim, closed: np.ndarray) -> np.ndarray:
    """An opened channel keeps its operating input: the injection du carries the trim value
    of the controller output, so the plant stays at the operating point (off the lift limits)."""
    u_star = np.asarray(cl.core(*_core_args(cl, tr.x, tr.ref, np.ones(4)))[2]).ravel()
    return (1.0 - closed) * u_star


def _matrices(cl, tr: Trim, closed) -> tuple[np.ndarray, ...]:
    closed = np.asarray(closed, float)
    du = _held_input(cl, tr, closed)
    A, B, C, D = (np.asarray(M) for M in _jacobians(cl)(0.0, tr.x, tr.ref, np.zeros(4), du,
                                                         closed))
    k = list(tr.kept)
    free = [i for i in range(cl.n_states) if i not in k]
    if np.abs(A[np.ix_(k, free)]).max(initial=0.0) > 0 or np.abs(C[:, free]).max(initial=0.0) > 0:
        raise RuntimeError("a dropped state (x, y, vx, vy) feeds back; the reduced model is wrong")
    return A[np.ix_(k, k)], B[k], C[:, k], D


def _named(cl, tr, A, B, C, D, name) -> control.StateSpace:
    return control.ss(A, B, C, D, states=[cl.state_names[i] for i in tr.kept],
                      inputs=list(INPUT_NAMES), outputs=list(OUT_NAMES), name=name)


@dataclass(frozen=True)
class LinearModel:
    """The closed loop linearised at a trimmed operating point (plus what made it)."""

    closed_loop: object
    op: OperatingPoint
    trim: Trim
    sys: control.StateSpace        # inputs r_*, d_*, du_*; outputs z.., u_*

    def opened(self, channels) -> control.StateSpace:
        """The same model with ``channels`` broken at the plant input."""
        closed = np.array([0.0 if ch in channels else 1.0 for ch in CHANNELS])
        return _named(self.closed_loop, self.trim, *_matrices(self.closed_loop, self.trim, closed),
                      name=f"open_{'_'.join(channels)}")


def linear_model(controller: str = "ladrc", op="hover", **overrides) -> LinearModel:
    """Trim and linearise; overrides as in :func:`quadadrc.simulate` (vehicle, controller)."""
    from ..sim.api import prepare
    opp = operating_point(op)
    if opp.load_mass is not None:
        overrides.setdefault("load_mass", opp.load_mass)
    cl = prepare(1, controller, **overrides).closed_loop
    tr = trim(cl, opp)
    sys = _named(cl, tr, *_matrices(cl, tr, np.ones(4)), name=f"{controller}_{opp.name}")
    return LinearModel(closed_loop=cl, op=opp, trim=tr, sys=sys)


def linearize(controller: str = "ladrc", op="hover", **overrides) -> control.StateSpace:
    """The closed loop linearised at ``op`` as a named ``control.StateSpace``.

    Inputs: ``r_<ch>`` (reference values), ``d_<ch>`` (additive disturbances), ``du_<ch>``
    (an injection at the plant input); outputs: the four channels and the controller outputs
    ``u_<ch>``; states: the closed-loop states without x, y, vx, vy (they never feed back).

    Examples
    --------
    >>> sys = linearize("ladrc", "hover")
    >>> sys.ninputs, sys.noutputs, sys.nstates
    (12, 8, 20)
    """
    return linear_model(controller, op, **overrides).sys


PARAMETER_STATES = re.compile(r"^(w\d+_|kp_state_|kd_state_)")


def _loop_states(names, A, tol=_TINY) -> list[int]:
    """Indices of the loop's states: all but the parameter states (network weights, adapted
    gains), after checking that those do not act on the loop at this point (their columns in
    the rows of the loop states vanish), so the loop's eigenvalues are its block's."""
    par = [j for j, n in enumerate(names) if PARAMETER_STATES.match(n)]
    core = [j for j in range(len(names)) if j not in par]
    scale = max(np.abs(A).max(), 1.0)
    if par and np.abs(A[np.ix_(core, par)]).max() > tol * scale:
        raise RuntimeError("a parameter state acts on the loop at this point; its modes "
                           "cannot be set aside")
    return core


def _reduce(A, B, C, D, tol=_TINY):
    """SISO (B, C column/row) reduced to the states both reachable and observable in the
    structural (graph) sense; entries below ``tol`` times the largest count as zero."""
    scale = max(np.abs(A).max(), 1.0)
    S = np.abs(A) > tol * scale
    n = A.shape[0]

    def closure(start, M):
        seen = set(start)
        todo = list(start)
        while todo:
            j = todo.pop()
            for i in np.nonzero(M[:, j])[0]:
                if i not in seen:
                    seen.add(i)
                    todo.append(i)
        return seen

    reach = closure([i for i in range(n) if abs(B[i, 0]) > tol], S)
    obs = closure([i for i in range(n) if abs(C[0, i]) > tol], S.T)
    keep = sorted(reach & obs)
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], D


def _siso(sys: control.StateSpace, inp: str, out: str) -> control.StateSpace:
    i = list(sys.input_labels).index(inp)
    o = list(sys.output_labels).index(out)
    A, B, C, D = _reduce(sys.A, sys.B[:, [i]], sys.C[[o], :], sys.D[[o]][:, [i]])
    return control.ss(A, B, C, D)


def loop_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """L(s) of channel ``ch`` broken at the plant input, the other channels closed:
    L = -(du_ch -> u_ch), so that the closed loop is 1 + L = 0."""
    return -_siso(lm.opened([ch]), f"du_{ch}", f"u_{ch}")


def plant_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """The plant seen by channel ``ch``: controller output u_ch -> output ch, every loop open."""
    return _siso(lm.opened(CHANNELS), f"du_{ch}", ch)


def closed_loop_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """Reference r_ch -> output ch of the full closed loop."""
    return _siso(lm.sys, f"r_{ch}", ch)


def controller_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """The controller alone on channel ``ch``: measured output y_ch -> its command u_ch, with
    its observer fed its own command (as in the loop broken at the plant input) and the other
    outputs held at the trim. Built from the controller's own ``law`` at the trim state, so
    C(s) P(s) = L(s) (tested)."""
    from ..controllers.base import ControllerInputs
    cl = lm.closed_loop
    ctrl = cl.controller
    n_p = cl.n_plant
    xc = ca.SX.sym("xc", cl.n_states - n_p)
    y = ca.SX.sym("y", 4)
    law = ctrl.law(ControllerInputs(t=ca.SX.sym("t"), xc=xc, y=y, ref=ca.DM(lm.trim.ref)))
    xdot = law.xc_dot(law.u)
    F = ca.Function("ctrl_lin", [xc, y], [ca.jacobian(xdot, xc), ca.jacobian(xdot, y),
                                          ca.jacobian(law.u, xc), ca.jacobian(law.u, y)])
    y0 = np.array([lm.trim.x[STATE_NAMES.index(n)] for n in OUTPUT_NAMES])
    A, B, C, D = (np.asarray(M) for M in F(lm.trim.x[n_p:], y0))
    i = CHANNELS.index(ch)
    A, B, C, D = _reduce(A, B[:, [i]], C[[i], :], D[[i]][:, [i]])
    return -control.ss(A, B, C, D)   # u = -C(s) y (+ reference terms)


def stable_gain_band(L: control.StateSpace, lo: float = 1e-3, hi: float = 1e3,
                     n: int = 241) -> tuple[float | None, float | None]:
    """The interval of loop-gain factors k around 1 for which 1 + k L = 0 is stable.

    With the loop broken at the plant input, k is the ratio b/b0 of the true to the assumed
    input gain. ``None`` marks an end beyond [lo, hi]. Endpoints refined by bisection on the
    largest real part of the closed-loop poles.
    """
    A, B, C, D = L.A, L.B, L.C, L.D
    if np.abs(D).max(initial=0.0) > 0:
        raise ValueError("loop with direct feedthrough is not supported")

    def alpha(k):
        return np.linalg.eigvals(A - k * B @ C).real.max()

    if alpha(1.0) >= 0:
        return (None, None)
    ks = np.logspace(math.log10(lo), math.log10(hi), n)
    i1 = int(np.searchsorted(ks, 1.0))

    def edge(a, b):
        for _ in range(60):
            m = math.sqrt(a * b)
            if alpha(m) < 0:
                a = m
            else:
                b = m
        return math.sqrt(a * b)

    lower = None
    below = ks[:i1][::-1]                        # from 1 downwards
    for j, k in enumerate(below):
        if alpha(k) >= 0:
            lower = edge(below[j - 1] if j else 1.0, k)
            break
    upper = None
    above = ks[i1:]
    for j, k in enumerate(above):
        if alpha(k) >= 0:
            upper = edge(above[j - 1] if j else 1.0, k)
            break
    return lower, upper


@dataclass(frozen=True)
class ChannelAnalysis:
    """Frequency-domain figures of one channel (rad/s, degrees where the name says so)."""

    w0: float
    wc: float
    b0: float
    b: float
    kp: float
    kd: float
    plant_num: list
    plant_den: list
    gain_margin: float | None
    gain_margin_db: float | None
    phase_margin_deg: float | None
    gain_crossover_rad_s: float | None
    phase_crossover_rad_s: float | None
    bandwidth_rad_s: float | None
    ms: float
    disk_margin: float
    closed_loop_poles: list
    b_ratio_stable_band: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def _finite(v):
    v = float(v)
    return None if not math.isfinite(v) else v


def analyse_channel(lm: LinearModel, ch: str) -> ChannelAnalysis:
    """All per-channel figures of :class:`ChannelAnalysis` for the linear model ``lm``."""
    L = loop_transfer(lm, ch)
    P = plant_transfer(lm, ch)
    T = closed_loop_transfer(lm, ch)
    dm, _, _ = control.disk_margins(L, OMEGA)
    Ptf = control.ss2tf(P)
    num = np.trim_zeros(np.atleast_1d(np.squeeze(Ptf.num[0][0])), "f")
    den = np.atleast_1d(np.squeeze(Ptf.den[0][0]))
    num, den = num / den[0], den / den[0]
    num = np.trim_zeros(np.where(np.abs(num) < 1e-12 * np.abs(num).max(), 0.0, num), "f")
    b = float((P.C @ P.A @ P.B)[0, 0]) if np.abs(P.C @ P.B).max() < 1e-12 else float((P.C @ P.B)[0, 0])
    tune = lm.closed_loop.controller.tuning(ch)
    kp_, kd_ = tune.kp, tune.kd
    # The band of loop-gain factors k around this point, expressed as b/b0 = k (b/b0 here).
    ratio = b / tune.b0
    band = tuple(None if k is None else k * ratio for k in stable_gain_band(L))
    try:
        bw = _finite(control.bandwidth(T))
    except Exception:  # python-control raises when |T| never falls 3 dB below DC
        bw = None
    poles = np.linalg.eigvals(T.A)
    return ChannelAnalysis(
        w0=tune.w0, wc=tune.wc, b0=tune.b0, b=b, kp=kp_, kd=kd_,
        plant_num=[float(c) for c in num], plant_den=[float(c) for c in den],
        **_margins_of(L), bandwidth_rad_s=bw, disk_margin=float(dm),
        closed_loop_poles=[[float(p.real), float(p.imag)] for p in sorted(poles, key=lambda p: (p.real, p.imag))],
        b_ratio_stable_band=[band[0], band[1]])


def _margins_of(L) -> dict:
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, _ = control.stability_margins(L)
    gm = _finite(gm)
    return {"gain_margin": gm, "gain_margin_db": None if gm is None else 20 * math.log10(gm),
            "phase_margin_deg": _finite(pm), "gain_crossover_rad_s": _finite(wgc),
            "phase_crossover_rad_s": _finite(wpc), "ms": float(1.0 / sm) if sm else None}


def analyse(controller: str = "ladrc", op="hover", ts: float | None = None,
            discretization: str = "euler", **overrides) -> dict:
    """Linearise and analyse every channel; a plain-data dict (the CLI's ``--json``).

    With ``ts``, each channel also carries the sampled-data figures: ``ts``,
    ``max_stable_w0_ts`` (that channel's w0 varied at its own w0/wc) and ``discrete`` (the
    margins of the discrete loop broken at the plant input, and the spectral radius of the
    whole sampled loop).
    """
    lm = linear_model(controller, op, **overrides)
    out = {"controller": controller, "op": asdict(lm.op), "trim_residual": lm.trim.residual,
           "channels": {ch: analyse_channel(lm, ch).as_dict() for ch in CHANNELS}}
    if ts is not None:
        dm = discrete_model(controller, op, ts, discretization, **overrides)
        rho = dm.spectral_radius()
        out |= {"ts": ts, "discretization": discretization, "fixed_point_residual": dm.residual,
                "spectral_radius": rho}
        for ch in CHANNELS:
            c = out["channels"][ch]
            c["ts"] = ts
            c["max_stable_w0_ts"] = max_stable_w0_ts(controller, ch, ts, discretization, op=op,
                                                     **overrides)
            c["discrete"] = _margins_of(dm.loop(ch)) | {"spectral_radius": rho}
    return out


# ---- sampled-data (discrete-time) analysis: the paper's Remark 3 ---------------------------

@dataclass(frozen=True)
class DiscreteModel:
    """The sampled-data loop linearised at a fixed point: x[k+1] = Phi x[k] + Gam q[k]."""

    linear: LinearModel          # the continuous model it came from (trim, op, closed loop)
    ts: float
    discretization: str
    x: np.ndarray                # fixed point of the step map
    residual: float              # max |x - step(x)| over the kept states
    kept: tuple[int, ...]

    def matrices(self, closed) -> tuple[np.ndarray, ...]:
        from ..sim.sampled import sampled_step
        cl = self.linear.closed_loop
        S = sampled_step(cl, self.ts, self.discretization)
        closed = np.asarray(closed, float)
        q0 = S.q(np.zeros(4), 0.0, _held_input(cl, self.linear.trim, closed), closed)
        key = ("sampled_jac", self.ts, self.discretization)
        if key not in cl.cache:
            x = ca.MX.sym("x", cl.n_states)
            q = ca.MX.sym("q", 13)
            R = ca.MX.sym("ref", 4, 3)
            xn, out = S.core(x, q, R)
            cl.cache[key] = ca.Function("sampled_jac", [x, q, R],
                                        [ca.jacobian(xn, x), ca.jacobian(xn, q),
                                         ca.jacobian(out, x)])
        Jx, Jq, Cx = (np.asarray(M) for M in cl.cache[key](self.x, q0, self.linear.trim.ref))
        k = list(self.kept)
        return Jx[np.ix_(k, k)], Jq[k][:, 5:9], Cx[4:8][:, k]

    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of the sampled loop without its parameter states (network
        weights, adapted PD gains). At the equilibrium these do not act on the rest of the
        loop (checked), so the loop's eigenvalues are those of the remaining block; their own
        modes are neutral (|eigenvalue| = 1: a gradient law has no restoring force at zero
        error) and say nothing about Remark 3."""
        Phi, _, _ = self.matrices(np.ones(4))
        names = [self.linear.closed_loop.state_names[i] for i in self.kept]
        core = _loop_states(names, Phi - np.eye(len(Phi)))
        return float(np.abs(np.linalg.eigvals(Phi[np.ix_(core, core)])).max())

    def loop(self, ch: str) -> control.StateSpace:
        """Discrete loop of channel ``ch`` broken at the plant input: L = -(du_ch -> u_ch)."""
        closed = np.array([0.0 if c == ch else 1.0 for c in CHANNELS])
        Phi, G, Cu = self.matrices(closed)
        i = CHANNELS.index(ch)
        A, B, C, D = Phi, G[:, [i]], Cu[[i], :], np.zeros((1, 1))
        # structural reduction around the unit circle: shift by I so "zero" means no coupling
        Ar, Br, Cr, Dr = _reduce(A - np.eye(len(A)), B, C, D)
        return -control.ss(Ar + np.eye(len(Ar)), Br, Cr, Dr, dt=self.ts)


def discrete_model(controller: str = "ladrc", op="hover", ts: float = 0.01,
                   discretization: str = "euler", **overrides) -> DiscreteModel:
    """Trim, then find the fixed point of the sampled-data step and linearise it."""
    from ..sim.sampled import sampled_step
    lm = linear_model(controller, op, **overrides)
    cl = lm.closed_loop
    S = sampled_step(cl, ts, discretization)
    x = lm.trim.x.copy()
    kept = lm.trim.kept
    q = S.q(np.zeros(4), 0.0)
    xn = np.asarray(S.core(x, q, lm.trim.ref)[0]).ravel()
    res = float(np.abs(xn - x)[list(kept)].max())
    return DiscreteModel(linear=lm, ts=ts, discretization=discretization, x=x, residual=res,
                         kept=kept)


def max_stable_w0_ts(controller: str = "ladrc", ch: str = "phi", ts: float = 0.01,
                     discretization: str = "euler", ratio: float | None = None,
                     op="hover", hi: float = 6.0, iters: int = 22,
                     **overrides) -> float | None:
    """The largest w0 Ts for which the sampled-data closed loop is stable (spectral radius
    below 1), varying w0 of channel ``ch`` with wc = w0 / ratio (default: the controller's own
    ratio) and the other channels as tuned. Bisection on w0 Ts in (0, hi]; ``None`` when the
    loop is still stable at ``hi`` (no limit found in the range searched)."""
    from ..controllers import ChannelTuning, default_tuning
    from ..model.params import VehicleParams
    base = default_tuning(overrides.get("vehicle") or VehicleParams())[ch]
    ratio = base.w0 / base.wc if ratio is None else ratio

    def rho(w0ts: float) -> float:
        w0 = w0ts / ts
        t = ChannelTuning(w0=w0, wc=w0 / ratio, b0=base.b0)
        return discrete_model(controller, op, ts, discretization, **(overrides | {ch: t})
                              ).spectral_radius()

    lo, up = 0.0, hi
    if rho(hi) < 1.0:
        return None
    for _ in range(iters):
        mid = 0.5 * (lo + up)
        if rho(mid) < 1.0:
            lo = mid
        else:
            up = mid
    return lo
