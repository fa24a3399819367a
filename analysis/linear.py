"""Linearisation of the closed loop around a trimmed operating point, from exact CasADi Jacobians
of the graph the simulator integrates, and the per-channel frequency-domain analysis
(margins, bandwidth, sensitivity peak, disk margin, poles, robustness to b/b0) with
python-control."""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any

import casadi as ca
import control
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ..controllers import ChannelTuning
from ..controllers.base import CHANNELS, ControllerInputs, has_capability, require
from ..model.dynamics import OUTPUT_INDEX
from ..model.environment import ROTOR_STATE_NAMES, SENSOR_STATE_NAMES
from ..sim.api import check_model_overrides, closed_loop_of, with_tuning
from ..sim.closed_loop import N_DIST, ClosedLoop, build_closed_loop
from ..sim.sampled import sampled_step
from ..sim.simulator import numpy_call
from ..sim.stepping import FunctionBuffers
from ..sim.trim import (
    ADMISSIBLE_RESIDUAL,
    OPERATING_POINTS,
    OperatingPoint,
    Trim,
    hold_lift,
    no_equilibrium_reason,
    operating_point,
    parameter_state_indices,
    trim,
)
from ..validation import RANGES, InputError, checked, integer, number

__all__ = ["OperatingPoint", "OPERATING_POINTS", "operating_point", "Trim", "trim",
           "LinearModel", "linear_model", "linearize", "ChannelAnalysis", "analyse_channel",
           "analyse", "loop_transfer", "channel_loop", "plant_transfer",
           "closed_loop_transfer", "LoopPoles", "loop_poles", "loop_matrix",
           "ADMISSIBLE_RESIDUAL", "hold_lift", "margins",
           "controller_transfer", "controller_paths", "discrete_model", "max_stable_w0_ts",
           "SampledLimit", "sampled_limit",
           "DiscreteModel", "ParameterModesActive", "stable_gain_band", "OMEGA", "plant_gain",
           "hover_plant",
           "LinearAnalysis", "SampledChannel"]

OMEGA = np.logspace(-2, 4, 3000)   # rad/s, grid for the disk margin
_TINY = 1e-11                      # relative size below which a Jacobian entry counts as zero

def _core_args(cl, x, ref, closed, du=None):
    return (0.0, x, np.zeros(4), ref, np.zeros(4) if du is None else du, closed)


@dataclass
class LinearCache:
    """The linear analyses' Functions of one structure (theta an input), built once."""

    jacobians: ca.Function | None = None    # _jacobians: of (xdot, y, u) in x, r, d, du
    loop_A: ca.Function | None = None       # loop_matrix: the kept and free columns
    sampled_jac: dict = field(default_factory=dict)   # (ts, discretization) -> Function


def _jacobians(cl):
    """Exact Jacobians of (xdot, y, u) w.r.t. x, the reference values, d and du."""
    cache = cl.graph.cache.owned(LinearCache)
    if cache.jacobians is None:
        g = cl.graph
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", cl.n_states)
        d, du, closed = ca.SX.sym("d", 4), ca.SX.sym("du", 4), ca.SX.sym("closed", 4)
        ref = ca.SX.sym("ref", 4, 3)
        th = ca.SX.sym("theta", g.n_theta)
        xdot, y, u, _ = g.core(t, x, ca.vertcat(d, ca.DM.zeros(N_DIST - 4)), ref, du, closed,
                               th)
        w = ca.vertcat(ref[:, 0], d, du)
        outs = ca.vertcat(y, u)
        cache.jacobians = ca.Function(
            "linear_jac", [t, x, ref, d, du, closed, th],
            [ca.jacobian(xdot, x), ca.jacobian(xdot, w), ca.jacobian(outs, x),
             ca.jacobian(outs, w)])
    return cache.jacobians


INPUT_NAMES = tuple(f"r_{ch}" for ch in CHANNELS) + tuple(f"d_{ch}" for ch in CHANNELS) + \
    tuple(f"du_{ch}" for ch in CHANNELS)
OUT_NAMES = tuple(CHANNELS) + tuple(f"u_{ch}" for ch in CHANNELS)


def _held_input(cl, tr: Trim, closed: np.ndarray) -> np.ndarray:
    """An opened channel keeps its operating input: the injection du carries the trim value
    of the controller output, so the plant stays at the operating point (off the lift limits)."""
    u_star = np.asarray(cl.core(*_core_args(cl, tr.x, tr.ref, np.ones(4)))[2]).ravel()
    return (1.0 - closed) * u_star


def _matrices(cl, tr: Trim, closed) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    closed = np.asarray(closed, float)
    du = _held_input(cl, tr, closed)
    A, B, C, D = numpy_call(_jacobians(cl), {0: 0.0, 1: tr.x, 2: tr.ref, 3: np.zeros(4), 4: du,
                                             5: closed, 6: cl.theta}, [0, 1, 2, 3],
                            cl.graph.cache.owned(FunctionBuffers))
    k = list(tr.kept)
    kept = set(k)
    free = [i for i in range(cl.n_states) if i not in kept]
    if np.abs(A[np.ix_(k, free)]).max(initial=0.0) > 0 or np.abs(C[:, free]).max(initial=0.0) > 0:
        raise RuntimeError("a dropped state (x, y, vx, vy) feeds back; the reduced model is wrong")
    return A[np.ix_(k, k)], B[k], C[:, k], D


def loop_matrix(cl, tr: Trim) -> np.ndarray:
    """The state matrix of the closed loop (every channel closed) at trim ``tr``, kept states
    only: what the stability map needs, without the input and output matrices.

    Parameters
    ----------
    cl : ClosedLoop
    tr : Trim
        From :func:`trim` on ``cl``.

    Returns
    -------
    numpy.ndarray
        (len(tr.kept), len(tr.kept)) exact Jacobian of the closed loop's right-hand side.

    Examples
    --------
    >>> lm = linear_model("ladrc", "hover")
    >>> bool(np.allclose(loop_matrix(lm.closed_loop, lm.trim), lm.sys.A))
    True
    """
    cache = cl.graph.cache.owned(LinearCache)
    if cache.loop_A is None:
        g = cl.graph
        x, ref = ca.SX.sym("x", cl.n_states), ca.SX.sym("ref", 4, 3)
        th = ca.SX.sym("theta", g.n_theta)
        xdot = g.core(0.0, x, ca.DM.zeros(N_DIST), ref, ca.DM.zeros(4), ca.DM.ones(4), th)[0]
        k = list(tr.kept)
        kept = set(k)
        free = [i for i in range(cl.n_states) if i not in kept]
        J = ca.jacobian(xdot, x)
        cache.loop_A = ca.Function("loop_A", [x, ref, th], [J[k, k], J[k, free]])
    A, coupling = numpy_call(cache.loop_A, {0: tr.x, 1: tr.ref, 2: cl.theta}, [0, 1],
                             cl.graph.cache.owned(FunctionBuffers))
    if np.abs(coupling).max(initial=0.0) > 0:
        raise RuntimeError("a dropped state (x, y, vx, vy) feeds back; the reduced model is wrong")
    return A


def _named(cl, tr, A, B, C, D, name) -> control.StateSpace:
    return control.ss(A, B, C, D, states=[cl.state_names[i] for i in tr.kept],
                      inputs=list(INPUT_NAMES), outputs=list(OUT_NAMES), name=name)


@dataclass(frozen=True)
class LinearModel:
    """The closed loop linearised at a trimmed operating point (plus what made it)."""

    closed_loop: ClosedLoop
    op: OperatingPoint
    trim: Trim
    sys: control.StateSpace        # inputs r_*, d_*, du_*; outputs z.., u_*

    def opened(self, channels) -> control.StateSpace:
        """The same model with ``channels`` broken at the plant input."""
        closed = np.array([0.0 if ch in channels else 1.0 for ch in CHANNELS])
        return _named(self.closed_loop, self.trim, *_matrices(self.closed_loop, self.trim, closed),
                      name=f"open_{'_'.join(channels)}")

    def loop_poles(self) -> "LoopPoles":
        """Poles of the whole closed loop (every channel closed, x, y, vx, vy left out)."""
        return loop_poles(self.closed_loop, self.sys.A, self.trim.kept)


@dataclass(frozen=True)
class LoopPoles:
    """Poles of the whole linearised closed loop (x, y, vx, vy left out), sorted by (real,
    imag) part.

    The parameter states (network weights, adapted PD gains) are listed apart: at an
    equilibrium they do not act on the rest of the loop (checked), so the loop's matrix is
    block triangular and its eigenvalues are the loop block's (``poles``) and the parameter
    block's (``parameter_poles``). A gradient law at rest has neutral or decaying modes
    (real part <= 0: there is no restoring force at zero error); ``stable`` asks the loop's
    poles to lie in the open left half-plane and the parameter poles not to lie right of the
    axis (beyond round-off).
    """

    poles: np.ndarray                 # complex, the loop without its parameter states
    parameter_poles: np.ndarray       # complex, the parameter states' own modes

    # Real part below which a parameter mode counts as neutral rather than growing [1/s].
    NEUTRAL = 1e-9

    @property
    def parameter_states_set_aside(self) -> int:
        return len(self.parameter_poles)

    @property
    def max_real(self) -> float:
        return float(self.poles.real.max())

    @property
    def parameter_max_real(self) -> float | None:
        return float(self.parameter_poles.real.max()) if len(self.parameter_poles) else None

    @property
    def stable(self) -> bool:
        return self.max_real < 0.0 and (self.parameter_max_real is None
                                        or self.parameter_max_real <= self.NEUTRAL)

    def pairs(self) -> list[list[float]]:
        """[re, im] per pole of the loop (JSON)."""
        return [[float(p.real), float(p.imag)] for p in self.poles]


def _block_eigenvalues(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``A`` from the diagonal blocks of its strongly connected components
    (the parameter block of a bp-aladrc loop is 152 states in 92 components of at most 6:
    exact, and ~50 times cheaper than one dense eigenvalue problem)."""
    if A.size == 0:
        return np.zeros(0, complex)
    n, label = connected_components(csr_matrix(A != 0), directed=True, connection="strong")
    sizes = np.bincount(label, minlength=n)
    single = sizes[label] == 1                    # a 1 x 1 block: its diagonal entry
    parts = [np.diag(A)[single].astype(complex)]
    order = np.argsort(label, kind="stable")
    bounds = np.r_[0, np.cumsum(sizes)]
    for m in np.unique(sizes[sizes > 1]):       # blocks of one size: one stacked eigvals call
        blocks = [order[bounds[k]:bounds[k + 1]] for k in np.flatnonzero(sizes == m)]
        stack = np.stack([A[np.ix_(idx, idx)] for idx in blocks])
        parts.append(np.linalg.eigvals(stack).ravel())
    return np.concatenate(parts)


def loop_poles(cl, A: np.ndarray, kept) -> LoopPoles:
    """:class:`LoopPoles` of the kept-state matrix ``A`` of closed loop ``cl``.

    Examples
    --------
    >>> lm = linear_model("ladrc", "hover")
    >>> lp = loop_poles(lm.closed_loop, lm.sys.A, lm.trim.kept)
    >>> lp.stable, len(lp.poles), lp.parameter_states_set_aside
    (True, 20, 0)
    """
    core, par = _loop_states(cl, kept, A)
    ev = np.linalg.eigvals(A[np.ix_(core, core)])
    ev = np.array(sorted(ev, key=lambda p: (p.real, p.imag)))
    return LoopPoles(poles=ev, parameter_poles=_block_eigenvalues(A[np.ix_(par, par)]))


def linear_model(controller="ladrc", op="hover", **overrides) -> LinearModel:
    """Trim and linearise.

    ``controller`` is a :class:`~quadadrc.sim.closed_loop.ClosedLoop` (linearised as it is:
    no overrides then), or a name or controller object with overrides as in
    :func:`quadadrc.simulate` (vehicle, controller), from which the loop is built once.
    """
    opp = operating_point(op)
    cl = _closed_loop(controller, opp, overrides)
    tr = trim(cl, opp)
    if not tr.admissible:
        raise InputError(no_equilibrium_reason(cl, opp, tr))
    sys = _named(cl, tr, *_matrices(cl, tr, np.ones(4)),
                 name=f"{cl.controller.name}_{opp.name}")
    return LinearModel(closed_loop=cl, op=opp, trim=tr, sys=sys)


def _closed_loop(controller, op: OperatingPoint, overrides: dict) -> ClosedLoop:
    """The loop the linear analyses run on (:func:`~quadadrc.sim.api.closed_loop_of`), with
    the operating point's load among the overrides."""
    # What prepare would accept and this model ignore (a simulator setting, a held wind or
    # noise, a release in time) is refused: the model is the continuous loop's Jacobian at
    # the trim (sampled data: analyse(ts=...) or discrete_model). A reference is taken: the
    # closed loop the model carries (``closed_loop``, to simulate from the trim) follows it.
    check_model_overrides(overrides, "linearize", {
        "drop_time": "the loop is linearised at a fixed load (load_mass), not along a run",
        "release": "the loop is linearised at a fixed load (load_mass), not along a run"})
    if op.load_mass is not None:
        if "load_mass" in overrides:
            raise InputError(f"load_mass = {overrides['load_mass']:g} and op.load_mass = "
                             f"{op.load_mass:g} both give the load: give it once")
        if isinstance(controller, ClosedLoop):
            raise InputError("op.load_mass given with a ClosedLoop: the linear analyses use "
                             "it as it was built (build it with that load instead)")
        overrides = {"load_mass": op.load_mass} | overrides
    return closed_loop_of(controller, what="the linear analyses", **overrides)


def linearize(controller="ladrc", op="hover", **overrides) -> control.StateSpace:
    """The closed loop trimmed at an operating point and linearised with exact Jacobians.

    Parameters
    ----------
    controller : str or Controller
        A registered name or a controller object (``quadadrc.controller``, a user's class).
    op : str or OperatingPoint
        ``"hover"``, ``"case1-final"`` or an :class:`OperatingPoint` (altitude, attitude,
        load); an attitude the rotors cannot hold, or at the Euler-angle singularity, raises
        ``ValueError``.
    **overrides
        As in ``quadadrc.simulate``: vehicle (``kinematics``, ``load_mass``, ...) and
        controller parameters (``allocation``, ``phi``, ...).

    Returns
    -------
    control.StateSpace
        Inputs ``r_<ch>`` (reference values), ``d_<ch>`` (additive disturbances), ``du_<ch>``
        (an injection at the plant input); outputs the four channels and the controller
        outputs ``u_<ch>``; states the closed-loop states without x, y, vx, vy (they never
        feed back).

    Examples
    --------
    >>> sys = linearize("ladrc", "hover")
    >>> sys.ninputs, sys.noutputs, sys.nstates
    (12, 8, 20)
    >>> import numpy as np
    >>> bool(np.linalg.eigvals(linearize("ladrc", "case1-final",
    ...                                  kinematics="rigid-body").A).real.max() > 0)
    True
    """
    return linear_model(controller, op, **overrides).sys


def _loop_states(cl, kept, A, tol=_TINY) -> tuple[list[int], list[int]]:
    """Positions in ``kept`` (the rows of ``A``) of the loop's states and of the parameter
    states the controller of ``cl`` declares (``parameter_states()``: network weights,
    adapted gains), after checking that those do not act on the loop at this point (their
    columns in the rows of the loop states vanish), so the loop's eigenvalues are its
    block's. Only declared states are set aside, whatever the others are called."""
    declared = set(parameter_state_indices(cl))
    par = [j for j, i in enumerate(kept) if i in declared]
    core = [j for j, i in enumerate(kept) if i not in declared]
    scale = max(np.abs(A).max(), 1.0)
    if par and np.abs(A[np.ix_(core, par)]).max() > tol * scale:
        worst = par[int(np.argmax(np.abs(A[np.ix_(core, par)]).max(axis=0)))]
        raise ParameterModesActive(
            f"a parameter state ({cl.state_names[kept[worst]]}, declared by "
            f"{cl.controller.name}'s parameter_states()) acts on the loop at this point; its "
            "modes cannot be set aside")
    return core, par


class ParameterModesActive(InputError):
    """The loop's eigenvalues are not its block's alone: a parameter state (network weight,
    adapted gain) acts on the loop at this point, and their neutral modes would mix in."""


def _reduce(A, B, C, D, tol=_TINY):
    """SISO (B, C column/row) reduced to the states both reachable and observable in the
    structural (graph) sense; entries below ``tol`` times the largest count as zero."""
    keep = _structural_keep(A, B, C, tol)
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], D


def _structural_keep(A, B, C, tol=_TINY) -> list[int]:
    """The states :func:`_reduce` keeps, in order."""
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
    return sorted(reach & obs)


def _channel(ch) -> str:
    """``ch`` checked: one of CHANNELS (the per-channel functions' one refusal)."""
    if not isinstance(ch, str) or ch not in CHANNELS:
        raise InputError(f"ch = {ch!r} is not a channel; allowed: " + ", ".join(CHANNELS))
    return ch


def _siso(sys: control.StateSpace, inp: str, out: str) -> control.StateSpace:
    i = list(sys.input_labels).index(inp)
    o = list(sys.output_labels).index(out)
    A, B, C, D = _reduce(sys.A, sys.B[:, [i]], sys.C[[o], :], sys.D[[o]][:, [i]])
    return control.ss(A, B, C, D)


def loop_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """L(s) of channel ``ch`` broken at the plant input, the other channels closed:
    L = -(du_ch -> u_ch), so that the closed loop is 1 + L = 0."""
    _channel(ch)
    return -_siso(lm.opened([ch]), f"du_{ch}", f"u_{ch}")


def channel_loop(controller="ladrc", ch: str = "phi", op="hover",
                 **overrides) -> control.StateSpace:
    """The loop transfer function of one channel at an operating point, ready for
    ``control.margin``, ``control.stability_margins`` and ``control.bode_plot``.

    The closed loop is trimmed and linearised at ``op`` (:func:`linear_model`) and broken at
    channel ``ch``'s plant input, the other channels closed: L(s) = -(du_ch -> u_ch), the
    injection at the plant input to the controller's command with its sign turned, so that
    1 + L = 0 is the closed loop (``control.feedback(L)``, unity negative feedback, closes
    it) and its margins are the ones :func:`analyse` reports for the channel. (The system
    :func:`linearize` returns is the closed loop: its margins mean nothing.) States neither
    reachable from the input nor observable at the output are left out.

    Parameters
    ----------
    controller : str or Controller
        A registered name or a controller object.
    ch : str
        The channel: ``"z"``, ``"phi"``, ``"theta"`` or ``"psi"``.
    op : str or OperatingPoint
        ``"hover"``, ``"case1-final"`` or an :class:`OperatingPoint`.
    **overrides
        As in :func:`linear_model` (vehicle and controller parameters).

    Returns
    -------
    control.StateSpace
        SISO, input ``du_<ch>``, output ``minus_u_<ch>``, states named as in the closed loop,
        ``name`` ``L_<controller>_<ch>_<op>``.

    Examples
    --------
    >>> import control as ct
    >>> L = channel_loop("ladrc", "phi", "hover")
    >>> L.name, L.input_labels, L.output_labels
    ('L_ladrc_phi_hover', ['du_phi'], ['minus_u_phi'])
    >>> gm, pm, wpc, wgc = ct.margin(L)
    >>> round(float(pm), 1), round(float(wgc), 2)     # phase margin [deg], crossover [rad/s]
    (41.4, 10.94)
    """
    if ch not in CHANNELS:
        raise InputError(f"ch = {ch!r} is not a channel; allowed: " + ", ".join(CHANNELS))
    lm = linear_model(controller, op, **overrides)
    P = lm.opened([ch])
    i = list(P.input_labels).index(f"du_{ch}")
    o = list(P.output_labels).index(f"u_{ch}")
    A, B, C, D = P.A, P.B[:, [i]], P.C[[o], :], P.D[[o]][:, [i]]
    keep = _structural_keep(A, B, C)
    # the numbers of loop_transfer(lm, ch): the same reduction, the sign on C and D
    return control.ss(A[np.ix_(keep, keep)], B[keep], -C[:, keep], -D,
                      states=[P.state_labels[k] for k in keep], inputs=[f"du_{ch}"],
                      outputs=[f"minus_u_{ch}"],
                      name=f"L_{lm.closed_loop.controller.name}_{ch}_{lm.op.name}")


def plant_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """The plant seen by channel ``ch``: controller output u_ch -> output ch, every loop open."""
    _channel(ch)
    return _siso(lm.opened(CHANNELS), f"du_{ch}", ch)


def closed_loop_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """Reference r_ch -> output ch of the full closed loop."""
    _channel(ch)
    return _siso(lm.sys, f"r_{ch}", ch)


def _law_jacobians(lm: LinearModel) -> tuple:
    """The controller's law linearised at the trim with the control its observer is told
    was applied, u_obs, as an input of its own: x_c' = A x_c + B_y y + B_u u_obs,
    u = C x_c + D_y y (A, B_y, B_u, C, D_y as arrays; u_obs taken at the trim's command)."""
    cl = lm.closed_loop
    n_p = cl.n_plant
    xc = ca.SX.sym("xc", cl.n_states - n_p)
    y, u_obs = ca.SX.sym("y", 4), ca.SX.sym("u_obs", 4)
    law = cl.controller.law(ControllerInputs(t=ca.SX.sym("t"), xc=xc, y=y,
                                             ref=ca.DM(lm.trim.ref)))
    xdot = law.xc_dot(u_obs)
    F = ca.Function("ctrl_lin", [xc, y, u_obs],
                    [ca.jacobian(xdot, xc), ca.jacobian(xdot, y), ca.jacobian(xdot, u_obs),
                     ca.jacobian(law.u, xc), ca.jacobian(law.u, y), law.u])
    xc0, y0 = lm.trim.x[n_p:], lm.trim.x[list(OUTPUT_INDEX)]
    u0 = F(xc0, y0, np.zeros(4))[5]           # the command does not depend on u_obs
    return tuple(np.asarray(M) for M in F(xc0, y0, u0)[:5])


def controller_paths(lm: LinearModel, ch: str) -> tuple[control.StateSpace, control.StateSpace]:
    """The controller of channel ``ch`` with its two inputs apart, u = G_y(s) y + G_u(s) u_obs
    (y the channel's measurement, u_obs the control its observer sees), the other outputs held
    at the trim: (G_y, G_u)."""
    _channel(ch)
    A, By, Bu, C, Dy = _law_jacobians(lm)
    i = CHANNELS.index(ch)
    Gy = control.ss(*_reduce(A, By[:, [i]], C[[i], :], Dy[[i]][:, [i]]))
    Gu = control.ss(*_reduce(A, Bu[:, [i]], C[[i], :], np.zeros((1, 1))))
    return Gy, Gu


def controller_transfer(lm: LinearModel, ch: str) -> control.StateSpace:
    """The controller alone on channel ``ch``: measured output y_ch -> its command u_ch, with
    its observer fed its own command (as in the loop broken at the plant input) and the other
    outputs held at the trim. Built from the controller's own ``law`` at the trim state, so
    C(s) P(s) = L(s) (tested)."""
    A, By, Bu, C, Dy = _law_jacobians(lm)
    # u_obs = u = C x_c + D_y y closes the observer's input on the command.
    A, B, C, D = A + Bu @ C, By + Bu @ Dy, C, Dy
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
        if A.size == 0:                 # a static loop (every state cancelled): no poles
            return -math.inf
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
    """Frequency-domain figures of one channel (rad/s, degrees where the name says so); the
    tuning fields (w0, wc, b0, kp, kd) are None for a controller without the ``tuning``
    capability, and the stable band is then in loop-gain factors rather than b/b0."""

    w0: float | None
    wc: float | None
    b0: float | None
    b: float
    kp: float | None
    kd: float | None
    plant_num: list
    plant_den: list
    gain_margin: float | None
    gain_margin_db: float | None
    phase_margin_deg: float | None
    gain_crossover_rad_s: float | None
    phase_crossover_rad_s: float | None
    bandwidth_rad_s: float | None
    ms: float | None          # None where margins() finds no stability margin
    disk_margin: float
    closed_loop_poles: list
    b_ratio_stable_band: list = field(default_factory=list)
    # 1 + L = 0 stable with this channel's loop broken at its plant input (the band is
    # [None, None] both when it is not and when it holds over all of [1e-3, 1e3])
    loop_stable: bool = True

    def as_dict(self) -> dict:
        return asdict(self)


def _finite(v):
    v = float(v)
    return None if not math.isfinite(v) else v


def analyse_channel(lm: LinearModel, ch: str) -> ChannelAnalysis:
    """All per-channel figures of :class:`ChannelAnalysis` for the linear model ``lm``."""
    _channel(ch)
    L = loop_transfer(lm, ch)
    P = plant_transfer(lm, ch)
    T = closed_loop_transfer(lm, ch)
    dm, _, _ = control.disk_margins(L, OMEGA)
    Ptf = control.ss2tf(P)
    num = np.trim_zeros(np.atleast_1d(np.squeeze(Ptf.num[0][0])), "f")
    den = np.atleast_1d(np.squeeze(Ptf.den[0][0]))
    num, den = num / den[0], den / den[0]
    num = np.trim_zeros(np.where(np.abs(num) < 1e-12 * np.abs(num).max(), 0.0, num), "f")
    b = plant_gain(lm, ch)
    # Any: tuning() is an optional capability (has_capability), not in the Controller protocol.
    ctrl: Any = lm.closed_loop.controller
    # The tuning summary (w0, wc, b0, kp, kd) is an optional capability: without it the band
    # is in loop-gain factors k (b/b0 unknown) and the tuning fields are None.
    tune = ctrl.tuning(ch) if has_capability(ctrl, "tuning") else None
    ratio = 1.0 if tune is None else b / tune.b0
    # The band of loop-gain factors k around this point, expressed as b/b0 = k (b/b0 here).
    band = tuple(None if k is None else k * ratio for k in stable_gain_band(L))
    loop_stable = bool(L.A.size == 0 or np.linalg.eigvals(L.A - L.B @ L.C).real.max() < 0)
    try:
        bw = _finite(control.bandwidth(T))
    except Exception:  # python-control raises when |T| never falls 3 dB below DC
        bw = None
    poles = np.linalg.eigvals(T.A)
    t = {k: (None if tune is None else float(getattr(tune, k)))
         for k in ("w0", "wc", "b0", "kp", "kd")}
    return ChannelAnalysis(
        w0=t["w0"], wc=t["wc"], b0=t["b0"], kp=t["kp"], kd=t["kd"], b=b,
        plant_num=[float(c) for c in num], plant_den=[float(c) for c in den],
        **margins(L), bandwidth_rad_s=bw, disk_margin=float(dm),
        closed_loop_poles=[[float(p.real), float(p.imag)]
                           for p in sorted(poles, key=lambda p: (p.real, p.imag))],
        b_ratio_stable_band=[band[0], band[1]], loop_stable=loop_stable)


def hover_plant(controller, ch: str, **overrides) -> tuple[float, float]:
    """b and a of channel ``ch``'s plant P(s) = b / (s (s + a)) at hover, from the exact
    linearisation (``overrides`` as in :func:`linear_model`): the plant of the closed-form
    designs (``spec_tuning``, ``robust_tuning``)."""
    c = analyse_channel(linear_model(controller, "hover", **overrides), ch)
    den = c.plant_den
    a = float(den[1]) if len(den) == 3 else 0.0
    return float(c.b), a

def plant_gain(lm: LinearModel, ch: str) -> float:
    """The plant gain b of channel ``ch`` (y'' = b u + ..., what ADRC's b0 stands for): the
    first non-zero Markov parameter of the plant u_ch -> y_ch (every loop open) once the
    rotor-lag and sensor-delay states are residualised -- set to their steady state, which
    keeps the plant's DC behaviour (both have unit DC gain) and removes the extra relative
    degree they add (with them the first Markov parameters vanish: the input reaches the
    output only through the lag).

    Examples
    --------
    >>> lm = linear_model("ladrc", "hover", motor_tau=0.05, sensor_delay=0.03)
    >>> round(plant_gain(lm, "z"), 9), round(plant_gain(lm, "phi"), 9)
    (1.0, 0.15)
    """
    P = lm.opened(CHANNELS)
    i = list(P.input_labels).index(f"du_{ch}")
    o = list(P.output_labels).index(ch)
    A, B, C = P.A, P.B[:, [i]], P.C[[o], :]
    lag = set(ROTOR_STATE_NAMES) | set(SENSOR_STATE_NAMES)
    fast = [k for k, n in enumerate(P.state_labels) if n in lag]
    if fast:
        slow = [k for k in range(len(A)) if k not in set(fast)]
        A22 = A[np.ix_(fast, fast)]
        X = np.linalg.solve(A22, A[np.ix_(fast, slow)])          # A22^-1 A21
        y = np.linalg.solve(A22, B[fast])                         # A22^-1 B2
        A, B, C = (A[np.ix_(slow, slow)] - A[np.ix_(slow, fast)] @ X,
                   B[slow] - A[np.ix_(slow, fast)] @ y,
                   C[:, slow] - C[:, fast] @ X)
    Ar, Br, Cr, _ = _reduce(A, B, C, np.zeros((1, 1)))
    scale = max(1.0, float(np.abs(Cr).max(initial=0.0) * np.abs(Br).max(initial=0.0)))
    markov = Br
    for _ in range(max(1, len(Ar))):
        m = float((Cr @ markov)[0, 0])
        if abs(m) > 1e-12 * scale:
            return m
        markov = Ar @ markov
    return 0.0


def margins(L) -> dict:
    """python-control's stability margins of loop ``L`` as plain data (None where infinite):
    gain margin (and in dB), phase margin [deg], both crossovers [rad/s], Ms."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, _ = control.stability_margins(L)
    gm = _finite(gm)
    return {"gain_margin": gm, "gain_margin_db": None if gm is None else 20 * math.log10(gm),
            "phase_margin_deg": _finite(pm), "gain_crossover_rad_s": _finite(wgc),
            "phase_crossover_rad_s": _finite(wpc), "ms": float(1.0 / sm) if sm else None}


@dataclass(frozen=True)
class SampledChannel:
    """A channel's sampled-data figures at ``ts`` (:func:`analyse` with ``ts``)."""

    ts: float                          # s
    discrete: dict                     # margins of the discrete loop broken at the plant
                                       # input, and the whole sampled loop's spectral radius
    limit: "SampledLimit | None" = None   # the w0 Ts limit (a controller with ``tuning``)
    limit_not_found: str | None = None    # why the limit search stopped, when it did
    searched: bool = False             # the limit was searched (the tuning capability)

    def as_dict(self) -> dict:
        """The channel's keys ``analyse`` has always added: ts, the limit, discrete."""
        out: dict[str, Any] = {"ts": self.ts}
        if self.limit_not_found is not None:
            out["max_stable_w0_ts_not_found"] = self.limit_not_found
        elif self.searched and self.limit is not None:
            out["max_stable_w0_ts"] = self.limit.w0_ts
            out["max_stable_w0_ts_search"] = self.limit.as_dict()
        out["discrete"] = self.discrete
        return out


@dataclass(frozen=True)
class LinearAnalysis:
    """What :func:`analyse` finds: the trim, the whole loop's poles and every channel's
    figures (:class:`ChannelAnalysis`), and with ``ts`` the sampled-data ones
    (:class:`SampledChannel`). SI units, angles in radians except where a name says deg.

    ``as_dict()`` is the plain data the CLI's ``--json`` prints. Reading it like that dict
    (``result["stable"]``) still works, for one release (CHANGELOG.md); use the attributes.
    """

    controller: str
    kinematics: str
    allocation: str
    op: OperatingPoint
    vehicle: dict                      # the vehicle's fields (VehicleParams)
    trim_residual: float
    trim_lifts: list                   # N, the four commanded lifts at the trim
    closed_loop_poles: list            # (real, imag) pairs, 1/s
    stable: bool
    max_real_part: float               # 1/s
    parameter_states_set_aside: int    # their neutral modes, left out of the poles above
    parameter_modes_max_real_part: float | None
    channels: dict                     # channel -> ChannelAnalysis
    ts: float | None = None            # s; the rest below is None without it
    discretization: str | None = None
    fixed_point_residual: float | None = None
    spectral_radius: float | None = None
    sampled: dict | None = None        # channel -> SampledChannel
    model: LinearModel | None = field(default=None, repr=False, compare=False)

    def as_dict(self) -> dict:
        out: dict[str, Any] = {"controller": self.controller, "kinematics": self.kinematics,
               "allocation": self.allocation, "op": asdict(self.op), "vehicle": self.vehicle,
               "trim_residual": self.trim_residual, "trim_lifts": self.trim_lifts,
               "closed_loop_poles": self.closed_loop_poles, "stable": self.stable,
               "max_real_part": self.max_real_part,
               "parameter_states_set_aside": self.parameter_states_set_aside,
               "parameter_modes_max_real_part": self.parameter_modes_max_real_part,
               "channels": {ch: c.as_dict() for ch, c in self.channels.items()}}
        if self.ts is not None:
            out |= {"ts": self.ts, "discretization": self.discretization,
                    "fixed_point_residual": self.fixed_point_residual,
                    "spectral_radius": self.spectral_radius}
            for ch, sc in (self.sampled or {}).items():
                out["channels"][ch] |= sc.as_dict()
        return out

    def __getitem__(self, key: str):
        # the dict analyse() returned before 0.2 (read-only, for one release)
        return self.as_dict()[key]

    def __repr__(self) -> str:
        op = self.op
        lines = [f"LinearAnalysis: {self.controller} at {op.name!r} (z {op.z:g} m, roll "
                 f"{math.degrees(op.phi):g} deg, pitch {math.degrees(op.theta):g} deg, yaw "
                 f"{math.degrees(op.psi):g} deg); kinematics {self.kinematics}, allocation "
                 f"{self.allocation}",
                 f"  whole loop {'stable' if self.stable else 'UNSTABLE'}, largest real part "
                 f"{self.max_real_part:.4g} 1/s; trim residual {self.trim_residual:.2g}"]
        for ch, c in self.channels.items():
            pm = "n/a" if c.phase_margin_deg is None else f"{c.phase_margin_deg:.3g} deg"
            gm = "inf" if c.gain_margin is None else f"{c.gain_margin:.3g}"
            bw = "n/a" if c.bandwidth_rad_s is None else f"{c.bandwidth_rad_s:.3g} rad/s"
            line = f"    {ch:<6} PM {pm}, GM {gm}, bandwidth {bw}"
            sc = (self.sampled or {}).get(ch)
            if sc is not None and sc.limit is not None:
                line += f", max w0 Ts {sc.limit.cell()}"
            lines.append(line)
        if self.ts is not None:
            lines.append(f"  sampled at ts {self.ts:g} s ({self.discretization}): spectral "
                         f"radius {self.spectral_radius:.4g}")
        return "\n".join(lines)


def analyse(controller="ladrc", op="hover", ts: float | None = None,
            discretization: str | None = None, progress=None,
            **overrides) -> LinearAnalysis:
    """Linearise and analyse every channel (:class:`LinearAnalysis`; ``.as_dict()`` is the
    CLI's ``--json``).

    ``controller``: a name, a controller object (with overrides as in
    :func:`quadadrc.simulate`) or a ``ClosedLoop``; the loop is built once and every figure
    below comes from it. With ``ts``, each channel also carries the sampled-data figures
    (:class:`SampledChannel`): the margins of the discrete loop broken at the plant input,
    the spectral radius of the whole sampled loop and, for a controller with the ``tuning``
    capability, the w0 Ts limit (:class:`SampledLimit`: that channel's w0 varied at its own
    w0/wc and b0; ``w0_ts`` None: no limit within the allowed bandwidths) -- or the reason
    when the search meets a point where the parameter states act on the loop.
    ``progress(line)``, if given, is called as each channel's limit search (a bisection of at
    most 24 spectral radii) starts.

    Examples
    --------
    >>> a = analyse("ladrc")
    >>> a.stable, round(a.channels["phi"].phase_margin_deg, 1)
    (True, 41.4)
    """
    if progress is not None and not callable(progress):
        raise InputError(f"progress = {progress!r} is not callable; allowed: a function of one "
                         "line of text, or None")
    if ts is None and discretization is not None:
        raise InputError("discretization applies to the sampled-data analysis: give ts too")
    discretization = "euler" if discretization is None else discretization
    lm = linear_model(controller, op, **overrides)
    lp = lm.loop_poles()
    cl = lm.closed_loop
    assert lm.trim.lifts is not None      # linear_model() returns admissible trims only
    fixed: dict[str, Any] = {}
    if ts is not None:
        dm = discrete_model(lm, ts=ts, discretization=discretization)
        rho = dm.spectral_radius()
        # The limit varies the LESO bandwidth: only for a controller with per-channel w0, wc
        # (the tuning capability).
        vary = has_capability(cl.controller, "tuning")
        sampled = {}
        for ch in CHANNELS:
            lim, why = None, None
            if vary:
                if progress is not None:
                    progress(f"max w0 Ts of {ch} (bisection on the spectral radius)")
                try:
                    lim = sampled_limit(cl, ch, ts, discretization, op=lm.op)
                except ParameterModesActive as exc:     # e.g. bp-ladrc at a faster LESO
                    why = f"{exc} (at a trial bandwidth)"
            sampled[ch] = SampledChannel(ts=ts, discrete=margins(dm.loop(ch))
                                         | {"spectral_radius": rho}, limit=lim,
                                         limit_not_found=why, searched=vary)
        fixed = {"ts": ts, "discretization": discretization,
                 "fixed_point_residual": dm.residual, "spectral_radius": rho, "sampled": sampled}
    return LinearAnalysis(
        controller=cl.controller.name, kinematics=cl.vehicle.kinematics,
        allocation=cl.controller.allocation, op=lm.op, vehicle=asdict(cl.vehicle),
        trim_residual=lm.trim.residual, trim_lifts=lm.trim.lifts.tolist(),
        closed_loop_poles=lp.pairs(), stable=lp.stable, max_real_part=lp.max_real,
        parameter_states_set_aside=lp.parameter_states_set_aside,
        parameter_modes_max_real_part=lp.parameter_max_real,
        channels={ch: analyse_channel(lm, ch) for ch in CHANNELS}, model=lm, **fixed)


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
        cl = self.linear.closed_loop
        S = sampled_step(cl, self.ts, self.discretization)
        closed = np.asarray(closed, float)
        q0 = S.q(np.zeros(4), 0.0, cl.theta, _held_input(cl, self.linear.trim, closed), closed)
        key = (self.ts, self.discretization)
        cache = cl.graph.cache.owned(LinearCache).sampled_jac   # theta is in q: one per structure
        if key not in cache:
            x = ca.MX.sym("x", cl.n_states)
            q = ca.MX.sym("q", N_DIST + 9 + cl.graph.n_theta)
            R = ca.MX.sym("ref", 4, 3)
            xn, out = S.core(x, q, R)
            cache[key] = ca.Function("sampled_jac", [x, q, R],
                                     [ca.jacobian(xn, x), ca.jacobian(xn, q),
                                      ca.jacobian(out, x)])
        Jx, Jq, Cx = (np.asarray(M) for M in cache[key](self.x, q0, self.linear.trim.ref))
        k = list(self.kept)
        du = slice(N_DIST + 1, N_DIST + 5)           # q = [d; t; du; closed; theta]
        return Jx[np.ix_(k, k)], Jq[k][:, du], Cx[4:8][:, k]

    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of the sampled loop without its parameter states (network
        weights, adapted PD gains). At the equilibrium these do not act on the rest of the
        loop (checked), so the loop's eigenvalues are those of the remaining block; their own
        modes are neutral (|eigenvalue| = 1: a gradient law has no restoring force at zero
        error) and say nothing about Remark 3."""
        Phi, _, _ = self.matrices(np.ones(4))
        core, _ = _loop_states(self.linear.closed_loop, self.kept, Phi - np.eye(len(Phi)))
        return float(np.abs(np.linalg.eigvals(Phi[np.ix_(core, core)])).max())

    def loop(self, ch: str) -> control.StateSpace:
        """Discrete loop of channel ``ch`` broken at the plant input: L = -(du_ch -> u_ch)."""
        _channel(ch)
        closed = np.array([0.0 if c == ch else 1.0 for c in CHANNELS])
        Phi, G, Cu = self.matrices(closed)
        i = CHANNELS.index(ch)
        A, B, C, D = Phi, G[:, [i]], Cu[[i], :], np.zeros((1, 1))
        # structural reduction around the unit circle: shift by I so "zero" means no coupling
        Ar, Br, Cr, Dr = _reduce(A - np.eye(len(A)), B, C, D)
        return -control.ss(Ar + np.eye(len(Ar)), Br, Cr, Dr, dt=self.ts)


def discrete_model(controller="ladrc", op=None, ts: float = 0.01,
                   discretization: str = "euler", **overrides) -> DiscreteModel:
    """Trim, then find the fixed point of the sampled-data step and linearise it.

    ``controller``: a :class:`LinearModel` (its trim and operating point are used: no ``op``
    or overrides then), a ``ClosedLoop``, or a name or controller object with overrides
    (:func:`linear_model`); ``op`` default ``"hover"``.
    """
    if isinstance(controller, LinearModel):
        if op is not None or overrides:
            what = "op" if op is not None else sorted(overrides)[0]
            raise InputError(f"{what} given with a LinearModel: its trim is used as it is "
                             "(linearise at that point first)")
        lm = controller
    else:
        lm = linear_model(controller, "hover" if op is None else op, **overrides)
    cl = lm.closed_loop
    S = sampled_step(cl, ts, discretization)
    x = lm.trim.x.copy()
    kept = lm.trim.kept
    q = S.q(np.zeros(4), 0.0, cl.theta)
    xn = np.asarray(S.core(x, q, lm.trim.ref)[0]).ravel()
    res = float(np.abs(xn - x)[list(kept)].max())
    return DiscreteModel(linear=lm, ts=ts, discretization=discretization, x=x, residual=res,
                         kept=kept)


@dataclass(frozen=True)
class SampledLimit:
    """The largest w0 Ts at which the sampled-data loop stays stable, for one channel.

    The channel's w0 is varied with its own ratio w0/wc and b0 (the controller's tuning of
    that channel, or ``ratio`` as asked), the other channels as tuned, by bisection on the
    spectral radius over the w0 Ts the allowed bandwidths reach at this Ts
    (``validation.RANGES``: w0 and wc in [1e-3, 1e3] rad/s). ``status``:

    - ``"found"``: ``w0_ts`` is the limit (to ``resolution``);
    - ``"stable in the allowed range"``: stable up to ``searched[1]``: no limit within the
      allowed bandwidths (``w0_ts`` None);
    - ``"unstable in the allowed range"``: unstable already at ``searched[0]`` (another
      channel, or the loop itself, is unstable at this Ts; ``w0_ts`` None).
    """

    channel: str
    ts: float                       # s
    discretization: str
    ratio: float                    # w0/wc kept while w0 varies
    b0: float
    w0_ts: float | None
    status: str
    searched: tuple[float, float]   # the w0 Ts bracket
    resolution: float               # width of the last bisection interval (w0 Ts)
    evaluations: int                # spectral radii computed

    STATUSES = ("found", "stable in the allowed range", "unstable in the allowed range")

    def as_dict(self) -> dict:
        d = asdict(self)
        d["searched"] = list(self.searched)
        return d

    def cell(self, f=lambda v: f"{v:.3g}") -> str:
        """The table cell: the limit, '> hi' (none within the range) or '< lo'."""
        if self.status == "found":
            return f(self.w0_ts)
        if self.status == "stable in the allowed range":
            return "> " + f(self.searched[1])
        return "< " + f(self.searched[0])


def sampled_limit(controller="ladrc", ch: str = "phi", ts: float = 0.01,
                  discretization: str = "euler", ratio: float | None = None, op="hover",
                  iters: int = 22, **overrides) -> SampledLimit:
    """The sampled-data stability limit of channel ``ch`` (:class:`SampledLimit`).

    Parameters
    ----------
    controller : str, Controller or ClosedLoop
        A controller with the ``tuning`` capability (per-channel w0, wc, b0), or a closed
        loop of one (its own tuning is the one varied from).
    ch : str
        The channel whose observer bandwidth is varied.
    ts : float
        Sample time [s].
    discretization : str
        ``"euler"`` or ``"zoh"`` (sim/sampled.py).
    ratio : float, optional
        w0/wc while w0 varies (default: the channel's own, from its tuning).
    op : str or OperatingPoint
    iters : int
        Bisection steps (the work is bounded: ``iters + 2`` spectral radii).
    **overrides
        As in :func:`linear_model`, ``tuning`` included (its channel ``ch`` is what varies).

    Examples
    --------
    >>> lim = sampled_limit("ladrc", "phi", 0.01, iters=10)
    >>> lim.status, round(lim.w0_ts, 1), lim.ratio
    ('found', 0.8, 5.0)
    """
    what = "the sampled-data stability limit (max w0 Ts, varying w0)"
    require(controller.controller if isinstance(controller, ClosedLoop) else controller,
            "tuning", what)
    if ch not in CHANNELS:
        raise InputError(f"ch = {ch!r} is not a channel; allowed: " + ", ".join(CHANNELS))
    ts = checked("ts", ts)
    iters = integer("iters", iters, 1, 200)
    opp = operating_point(op)
    # The loop is resolved once (a tuning file read into its channels); each trial is that
    # loop's own controller with channel ch's tuning replaced (the rebuild capability).
    cl = (controller if isinstance(controller, ClosedLoop)
          else _closed_loop(controller, opp, with_tuning(overrides)))
    if isinstance(controller, ClosedLoop) and (overrides or opp.load_mass is not None):
        linear_model(controller, opp, **overrides)      # refuses, naming what was given
    # Any: tuning() and rebuild() are optional capabilities, not in the Controller protocol.
    ctrl: Any = cl.controller
    require(ctrl, "rebuild", what)
    own: ChannelTuning = ctrl.tuning(ch)
    ratio = own.w0 / own.wc if ratio is None else number("ratio", ratio, 0.0, None,
                                                         lo_open=True)
    w0_range, wc_range = RANGES["w0"], RANGES["wc"]
    # Both bandwidths have a bounded range ([1e-3, 1e3] rad/s).
    assert w0_range.lo is not None and w0_range.hi is not None
    assert wc_range.lo is not None and wc_range.hi is not None
    lo = ts * max(w0_range.lo, wc_range.lo * ratio)
    hi = ts * min(w0_range.hi, wc_range.hi * ratio)
    if not lo < hi:                     # no w0 with w0 / ratio inside wc's range
        raise InputError(f"ratio = {ratio:g} leaves no w0 in [{w0_range.lo:g}, "
                         f"{w0_range.hi:g}] rad/s with wc = w0 / ratio in [{wc_range.lo:g}, "
                         f"{wc_range.hi:g}] rad/s; allowed range ({w0_range.lo / wc_range.hi:g}"
                         f", {w0_range.hi / wc_range.lo:g})")
    n = 0

    def rho(w0ts: float) -> float:
        nonlocal n
        n += 1
        w0 = w0ts / ts
        t = ChannelTuning(w0=w0, wc=w0 / ratio, b0=own.b0)
        trial = build_closed_loop(cl.vehicle, ctrl.rebuild(**{ch: t}), cl.reference,
                                  x0_plant=cl.x0[:cl.n_plant])
        return discrete_model(trial, opp, ts, discretization).spectral_radius()

    def result(value, status, width):
        return SampledLimit(channel=ch, ts=ts, discretization=discretization, ratio=ratio,
                            b0=own.b0, w0_ts=value, status=status, searched=(lo, hi),
                            resolution=width, evaluations=n)

    if rho(hi) < 1.0:
        return result(None, "stable in the allowed range", 0.0)
    if rho(lo) >= 1.0:
        return result(None, "unstable in the allowed range", 0.0)
    a, b = lo, hi
    for _ in range(iters):
        # In log space across decades (a long Ts spans w0 Ts from 1e-3 to 1e3), then plain.
        mid = math.sqrt(a * b) if b > 4 * a else 0.5 * (a + b)
        if rho(mid) < 1.0:
            a = mid
        else:
            b = mid
    return result(a, "found", b - a)


def max_stable_w0_ts(controller: str = "ladrc", ch: str = "phi", ts: float = 0.01,
                     discretization: str = "euler", ratio: float | None = None,
                     op="hover", iters: int = 22, **overrides) -> float | None:
    """:func:`sampled_limit`'s ``w0_ts``: the largest stable w0 Ts, or None when there is
    none within the allowed bandwidths (stable throughout, or unstable throughout: the
    :class:`SampledLimit` says which)."""
    return sampled_limit(controller, ch, ts, discretization, ratio, op, iters,
                         **overrides).w0_ts
