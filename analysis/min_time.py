"""What the physics allows: time-optimal manoeuvres of the plant alone under its lift limits.

No controller can settle faster than the plant's time-optimal manoeuvre, so these bounds judge
absolute settling-time claims without the claimant's gains. The plant is the one symbolic
model the closed loop uses (:func:`quadadrc.model.dynamics.plant_rhs`, either kinematics, the
case's load release), with the four rotor lifts as inputs within ``[0, lift_max]``; an optional
rotor lag makes the lifts states driven towards a command within ``[0, lift_max]`` at a rate
bounded by ``lift_rate_max`` (a path constraint: the simulator's clip of that rate is not
smooth enough for IPOPT, and when the constraint holds the two are the same model).

Two problems per target, both solved by direct multiple shooting (piecewise-constant lifts,
RK4 steps inside each interval) with CasADi's ``Opti`` and IPOPT, minimising the time, on a
mesh refined until the time changes by less than 0.1 %:

- the **minimum time**: from the case's initial state to the listed channels at their
  references and at rest (output and output rate), the other channels back where they started
  and at rest, x, y and their speeds free;
- the **settling-time bound**: the earliest time T after which the listed outputs can stay
  within 2 % of their steps until the vehicle is at rest inside that band (a second phase,
  of free length, with the band imposed at every node), the other channels again back where
  they started at the end.

Roll and pitch stay within +-85 deg throughout (the rigid body's Euler angles are singular at
90 deg pitch). Each solution is checked independently: its lifts, held over each interval,
integrated by CVODES, must reach the target (the residual is reported) and, for the bound,
stay in the band (the largest excursion is reported).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import casadi as ca
import numpy as np

from ..controllers import CONTROLLERS
from ..files import read_json
from ..model import dynamics as dyn
from ..model.params import VehicleParams
from ..model.vehicle_file import as_vehicle
from ..outdir import write_atomic
from ..sim.api import case_object, simulate
from ..sim.case_study import CaseStudy
from ..sim.compiled import cache_dir
from ..sim.references import Step
from ..validation import RANGES, InputError, number

try:
    import fcntl  # POSIX: file locks; elsewhere none (documented)
except ImportError:
    fcntl = None  # type: ignore[assignment]

__all__ = ["MinimumTime", "Manoeuvre", "minimum_time", "lift_for_time", "solve_manoeuvre",
           "smallest_lift_max", "solve_lock",
           "BAND", "ZERO_STEP_BAND", "ANGLE_LIMIT", "MESH", "MESH_TOLERANCE"]

BAND = 0.02                     # the settling band, a fraction of each step (the metrics' own)
# A listed channel whose step is zero is held within this absolute band [m, rad] instead.
ZERO_STEP_BAND = {"z": 0.01, "phi": math.radians(0.2), "theta": math.radians(0.2),
                  "psi": math.radians(0.2)}
ANGLE_LIMIT = dyn.PITCH_LIMIT   # |roll|, |pitch| bound during the manoeuvre [rad]
MESH = (40, 80, 160, 320)       # intervals of the first phase, refined in this order
MESH_TOLERANCE = 1e-3           # stop refining when the time changes by less than this
RK_STEPS = 2                    # RK4 steps per interval
PHASE2_MAX = 5.0                # s, the longest second phase (at rest inside the band)
PHASE2_WEIGHT = 1e-2            # its length's weight in the objective (keeps it short)
T_MAX = 60.0                    # s, the longest manoeuvre searched
CHECK_TOLERANCE = 1e-4          # the CVODES check's residual must be below this [m, rad, /s]
_WARM = {"warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-8,
         "warm_start_mult_bound_push": 1e-8, "bound_push": 1e-8, "bound_frac": 1e-8}
_CACHE_VERSION = 4              # bump when the formulation changes: old cached solves go stale


@dataclass(frozen=True)
class Manoeuvre:
    """One solved time-optimal problem (SI units, radians).

    ``t`` [s] is the solver grid (nodes); ``states`` the plant's states there (rows: nodes,
    columns ``state_names``); ``lifts`` [N] the lifts held over each interval (rows:
    intervals), the actual lifts when the rotors lag (``commands`` then holds the commands).
    ``time`` is the minimised time: the arrival at rest for ``kind="minimum-time"``, the entry
    into the band for ``kind="settling"`` (``t_rest`` is then when the vehicle is at rest
    inside it). ``status`` is IPOPT's return status; ``ok`` whether it solved and the CVODES
    check passed (``residual``: the largest target deviation after integrating the lifts;
    ``excursion``: the largest step outside the band in phase two, a fraction of the band).
    """

    kind: str
    time: float
    t: np.ndarray
    states: np.ndarray
    lifts: np.ndarray
    state_names: tuple[str, ...]
    status: str
    ok: bool
    residual: float
    excursion: float
    mesh: tuple[tuple[int, float], ...]     # (intervals, time) of each refinement
    iterations: int
    t_rest: float | None = None
    commands: np.ndarray | None = None
    message: str = ""
    starts: tuple[float, ...] = ()          # the time from each initial guess, when several
    converged: bool = True                  # the last two meshes within MESH_TOLERANCE

    def __repr__(self) -> str:
        flag = "" if self.ok else f", FAILED: {self.message or self.status}"
        return (f"Manoeuvre({self.kind}, time={self.time:.4f} s, {len(self.lifts)} intervals, "
                f"residual {self.residual:.1e}{flag})")

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "time_s": self.time, "status": self.status, "ok": self.ok,
               "residual": self.residual, "excursion": self.excursion,
               "mesh": [{"intervals": n, "time_s": t} for n, t in self.mesh],
               "iterations": self.iterations, "t_rest_s": self.t_rest,
               "message": self.message, "state_names": list(self.state_names),
               "starts_s": list(self.starts), "converged": self.converged,
               "t_s": self.t.tolist(), "states": self.states.tolist(),
               "lifts_N": self.lifts.tolist()}
        if self.commands is not None:
            out["lift_commands_N"] = self.commands.tolist()
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "Manoeuvre":
        """The manoeuvre :meth:`as_dict` wrote (a cache entry; checked by the caller)."""
        cmd = d.get("lift_commands_N")
        return cls(kind=str(d["kind"]), time=float(d["time_s"]), t=np.asarray(d["t_s"], float),
                   states=np.asarray(d["states"], float), lifts=np.asarray(d["lifts_N"], float),
                   state_names=tuple(d["state_names"]), status=str(d["status"]),
                   ok=bool(d["ok"]), residual=float(d["residual"]),
                   excursion=float(d["excursion"]),
                   mesh=tuple((int(m["intervals"]), float(m["time_s"])) for m in d["mesh"]),
                   iterations=int(d["iterations"]),
                   t_rest=None if d["t_rest_s"] is None else float(d["t_rest_s"]),
                   commands=None if cmd is None else np.asarray(cmd, float),
                   message=str(d.get("message", "")),
                   starts=tuple(float(x) for x in d.get("starts_s", ())),
                   converged=bool(d.get("converged", True)))


@dataclass(frozen=True)
class MinimumTime:
    """The time-optimal bounds of one target: what :func:`minimum_time` returns.

    ``minimum_time`` [s]: the earliest arrival of the listed channels at their references at
    rest; ``settling_time_bound`` [s]: the earliest time from which they can stay within 2 %
    of their steps (no controller's settling time on this vehicle can be shorter).
    ``arrival`` and ``settling`` are the two solved manoeuvres (the optimal lifts, states).
    """

    case: int | str
    channels: tuple[str, ...]
    kinematics: str
    lift_max: float                 # N, each rotor
    thrust_to_weight: float         # 4 lift_max / (m g) at t = 0
    mass: float                     # kg at t = 0
    motor_tau: float                # s (0: ideal rotors)
    vehicle: VehicleParams          # the vehicle solved for (with the overrides)
    targets: dict[str, float]       # final values of the listed channels [m, rad]
    band: dict[str, float]          # the settling band of each listed channel [m, rad]
    arrival: Manoeuvre
    settling: Manoeuvre | None
    cached: bool = field(default=False, compare=False)

    @property
    def minimum_time(self) -> float:
        return self.arrival.time

    @property
    def settling_time_bound(self) -> float | None:
        return None if self.settling is None else self.settling.time

    @property
    def ok(self) -> bool:
        return self.arrival.ok and (self.settling is None or self.settling.ok)

    @property
    def lifts(self) -> np.ndarray:
        """The minimum-time manoeuvre's lifts on its solver grid [N] (intervals x 4)."""
        return self.arrival.lifts

    def __repr__(self) -> str:
        st = ("" if self.settling is None else
              f", settling_time_bound={self.settling.time:.4f} s")
        flag = "" if self.ok else ", NOT SOLVED (see .arrival / .settling)"
        return (f"MinimumTime(case {self.case}, {'+'.join(self.channels)}, {self.kinematics}, "
                f"lift_max={self.lift_max:g} N: minimum_time={self.minimum_time:.4f} s{st}"
                f"{flag})")

    def as_dict(self) -> dict:
        """JSON: top-level ``minimum_time`` and ``settling_time_bound`` [s] and ``lifts`` [N]
        (the minimum-time manoeuvre's, on its solver grid), then the two manoeuvres."""
        return {"case": self.case, "channels": list(self.channels),
                "kinematics": self.kinematics, "lift_max_N": self.lift_max,
                "thrust_to_weight": self.thrust_to_weight, "mass_kg": self.mass,
                "motor_tau_s": self.motor_tau, "ok": self.ok,
                "minimum_time": self.minimum_time,
                "settling_time_bound": self.settling_time_bound,
                "lifts": self.arrival.lifts.tolist(),
                "targets": dict(self.targets), "band": dict(self.band),
                "arrival": self.arrival.as_dict(),
                "settling": None if self.settling is None else self.settling.as_dict()}


# -- the problem --------------------------------------------------------------------------

@dataclass(frozen=True)
class _Problem:
    vehicle: VehicleParams
    x0: np.ndarray                  # plant state (12), then the lifts when they lag (4)
    listed: tuple[int, ...]         # channel indices (CHANNELS order) at their targets
    target: np.ndarray              # (4,) final value of every channel (unlisted: initial)
    band: np.ndarray                # (4,) band of each listed channel (unlisted: unused)
    kind: str                       # "minimum-time" | "settling"

    @property
    def lag(self) -> bool:
        return self.vehicle.motor_tau > 0

    def key(self) -> str:
        v = {f.name: getattr(self.vehicle, f.name) for f in fields(self.vehicle)}
        v["release"] = repr(v["release"])
        blob = json.dumps({"v": _CACHE_VERSION, "vehicle": v, "x0": self.x0.tolist(),
                           "listed": self.listed, "target": self.target.tolist(),
                           "band": self.band.tolist(), "kind": self.kind, "mesh": MESH,
                           "tol": MESH_TOLERANCE, "rk": RK_STEPS}, sort_keys=True,
                          default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _dynamics(v: VehicleParams) -> ca.Function:
    """f(t, x, u) -> xdot with u the lifts (ideal rotors) or the lift commands (lag)."""
    n = 12
    t, x = ca.SX.sym("t"), ca.SX.sym("x", n + (4 if v.motor_tau > 0 else 0))
    u = ca.SX.sym("u", 4)
    d = ca.DM.zeros(4)
    if v.motor_tau > 0:
        lifts = x[n:]
        xdot = ca.vertcat(dyn.plant_rhs(t, x[:n], lifts, d, v), (u - lifts) / v.motor_tau)
    else:
        xdot = dyn.plant_rhs(t, x, u, d, v)
    return ca.Function("f", [t, x, u], [xdot])


def _rk4_step(f: ca.Function, nx: int) -> ca.Function:
    """One interval [t0, t0 + h] of RK_STEPS RK4 steps, the input held: the state at its
    end and at its middle (where the band is imposed too: between nodes it could be left)."""
    t0, h = ca.SX.sym("t0"), ca.SX.sym("h")
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", 4)
    dt = h / RK_STEPS
    xk, tk = x, t0
    mid = x
    for j in range(RK_STEPS):
        if j == RK_STEPS // 2:
            mid = xk
        k1 = f(tk, xk, u)
        k2 = f(tk + dt / 2, xk + dt / 2 * k1, u)
        k3 = f(tk + dt / 2, xk + dt / 2 * k2, u)
        k4 = f(tk + dt, xk + dt * k3, u)
        xk = xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        tk = tk + dt
    return ca.Function("step", [x, u, t0, h], [xk, mid])


def _rates(x, v: VehicleParams):
    return dyn.output_rates(x[:12], v)


def _outputs(x):
    return dyn.outputs(x[:12])


@dataclass
class _Guess:
    T1: float
    X1: np.ndarray          # (nx, N1 + 1)
    U1: np.ndarray          # (4, N1), scaled to [0, 1]
    T2: float = 0.5
    X2: np.ndarray | None = None
    U2: np.ndarray | None = None


def _resample(t_src: np.ndarray, Y: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Rows of Y (columns: time) interpolated onto t_new."""
    return np.vstack([np.interp(t_new, t_src, row) for row in Y])


def _solve_once(pb: _Problem, N1: int, guess: _Guess, n2: int,
                fixed_time: float | None = None,
                lift_bounds: tuple[float, float] = (0.0, 0.0), warm: bool = False) -> dict:
    """One NLP on a mesh of N1 (and n2 second-phase) intervals: the time and the iterate.

    With ``fixed_time``, the inverse problem instead: the time is fixed and the per-rotor lift
    limit (within ``lift_bounds``, N) is minimised; its value is ``out["lift_max"]``.
    ``warm``: the guess is a solution of a neighbouring problem (a coarser mesh, another
    limit): IPOPT starts near it (small barrier, bounds barely pushed), 4-20 iterations
    instead of 100-300 measured; from a controller's run it would take longer."""
    v = pb.vehicle
    nx = len(pb.x0)
    f = _dynamics(v)
    step = _rk4_step(f, nx)
    opti = ca.Opti()
    inverse = fixed_time is not None
    scale = opti.variable() if inverse else None     # the lift limit over the vehicle's
    lmax = v.lift_max * scale if scale is not None else v.lift_max
    T1 = opti.variable()
    X1, U1 = opti.variable(nx, N1 + 1), opti.variable(4, N1)
    phases: list[tuple[Any, Any, Any, int, Any]] = [(T1, X1, U1, N1, 0.0)]
    settling = pb.kind == "settling"
    if settling:
        T2 = opti.variable()
        X2, U2 = opti.variable(nx, n2 + 1), opti.variable(4, n2)
        phases.append((T2, X2, U2, n2, T1))
        opti.subject_to(X2[:, 0] == X1[:, N1])
        opti.subject_to(opti.bounded(0.02, T2, PHASE2_MAX))
    opti.subject_to(X1[:, 0] == ca.DM(pb.x0))
    if scale is not None:
        opti.subject_to(T1 == fixed_time)
        opti.subject_to(opti.bounded(lift_bounds[0] / v.lift_max, scale,
                                     lift_bounds[1] / v.lift_max))
    else:
        opti.subject_to(opti.bounded(1e-3, T1, T_MAX))
    mids = []
    for T, X, U, n, t_start in phases:
        h = T / n
        tk = t_start + h * ca.DM(np.arange(n)).T
        nxt, mid = step.map(n)(X[:, :-1], U * lmax, tk, ca.repmat(h, 1, n))
        opti.subject_to(X[:, 1:] == nxt)
        mids.append(mid)
        opti.subject_to(opti.bounded(0, ca.vec(U), 1))
        opti.subject_to(opti.bounded(-ANGLE_LIMIT, ca.vec(X[3:5, :]), ANGLE_LIMIT))
        if pb.lag:
            opti.subject_to(opti.bounded(0, ca.vec(X[12:, :]), lmax))
            rate = (U * lmax - X[12:, :-1]) / v.motor_tau
            opti.subject_to(opti.bounded(-v.lift_rate_max, ca.vec(rate), v.lift_rate_max))
    X_end = phases[-1][1]
    xe = X_end[:, -1]
    y, yd = _outputs(xe), _rates(xe, v)
    for i in range(4):
        if settling and i in pb.listed:
            continue                                    # at rest inside the band, below
        opti.subject_to(y[i] == pb.target[i])
        opti.subject_to(yd[i] == 0)
    if settling:
        for i in pb.listed:
            opti.subject_to(yd[i] == 0)
            k = dyn.OUTPUT_INDEX[i]
            rows = ca.horzcat(X2[k, :], mids[1][k, :])
            opti.subject_to(opti.bounded(pb.target[i] - pb.band[i], ca.vec(rows),
                                         pb.target[i] + pb.band[i]))
    # A second phase of any length is as good; its length, weighted PHASE2_WEIGHT, is kept
    # short so that its mesh stays fine. Measured on Case 1: the entry time of weights 1e-2 and
    # 1e-1 differ by 4e-5 s, and 1e-4 let IPOPT stop at a 4.5 s phase two and a worse entry.
    opti.minimize((scale if scale is not None else T1)
                  + (PHASE2_WEIGHT * T2 if settling else 0))
    opti.set_initial(T1, guess.T1 if fixed_time is None else fixed_time)
    if scale is not None:
        opti.set_initial(scale, 1.0)
    opti.set_initial(X1, guess.X1)
    opti.set_initial(U1, guess.U1)
    if settling:
        assert guess.X2 is not None and guess.U2 is not None
        opti.set_initial(T2, guess.T2)
        opti.set_initial(X2, guess.X2)
        opti.set_initial(U2, guess.U2)
    ipopt: dict[str, Any] = {"print_level": 0, "max_iter": 3000, "tol": 1e-10,
                             "acceptable_tol": 1e-7, "mu_strategy": "adaptive"}
    ipopt |= _WARM if warm else {}
    opti.solver("ipopt", {"print_time": False, "ipopt.sb": "yes"}, ipopt)
    try:
        sol = opti.solve()
        val, status = sol.value, opti.stats()["return_status"]
    except RuntimeError:        # IPOPT did not converge: keep its last iterate
        val, status = opti.debug.value, opti.stats()["return_status"]
    out = {"status": status, "iterations": int(opti.stats().get("iter_count", 0)),
           "T1": float(val(T1)), "X1": np.asarray(val(X1)).reshape(nx, N1 + 1),
           "U1": np.asarray(val(U1)).reshape(4, N1),
           "solved": status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")}
    if scale is not None:
        out["lift_max"] = float(val(scale)) * v.lift_max
    if settling:
        out |= {"T2": float(val(T2)), "X2": np.asarray(val(X2)).reshape(nx, n2 + 1),
                "U2": np.asarray(val(U2)).reshape(4, n2)}
    return out


def _refine(g: _Guess, res: dict, N1: int, n2: int) -> _Guess:
    """The solution of a coarser mesh as the guess on a finer one."""
    def up(X, U, n):
        s_old = np.linspace(0.0, 1.0, X.shape[1])
        s_new = np.linspace(0.0, 1.0, n + 1)
        su_old = (s_old[:-1] + s_old[1:]) / 2
        su_new = (s_new[:-1] + s_new[1:]) / 2
        return _resample(s_old, X, s_new), np.clip(_resample(su_old, U, su_new), 0, 1)
    X1, U1 = up(res["X1"], res["U1"], N1)
    out = _Guess(res["T1"], X1, U1)
    if "X2" in res:
        out.T2 = res["T2"]
        out.X2, out.U2 = up(res["X2"], res["U2"], n2)
    return out


def _cvodes_check(pb: _Problem, t: np.ndarray, X: np.ndarray, U: np.ndarray,
                  listed_band: bool, sub: int = 8) -> tuple[np.ndarray, float]:
    """Integrate the held inputs U (scaled) with CVODES from X[:, 0] over the grid t: the
    states at the nodes, and the largest excursion outside the band (a fraction of the band,
    sampled ``sub`` times per interval; 0 when inside) when ``listed_band``."""
    v = pb.vehicle
    f = _dynamics(v)
    nx = len(pb.x0)
    x, u, t0 = ca.SX.sym("x", nx), ca.SX.sym("u", 4), ca.SX.sym("t0")
    tau = ca.SX.sym("tau")
    h = ca.SX.sym("h")
    # time scaled to [0, 1] on each interval: one integrator serves every interval length
    dae = {"x": x, "p": ca.vertcat(u, t0, h), "t": tau, "ode": h * f(t0 + h * tau, x, u)}
    F = ca.integrator("check", "cvodes", dae, 0.0, np.linspace(0, 1, sub + 1)[1:],
                      {"abstol": 1e-11, "reltol": 1e-11, "max_num_steps": 100000})
    out = [X[:, 0]]
    xk = X[:, 0]
    worst = 0.0
    for k in range(U.shape[1]):
        hk = t[k + 1] - t[k]
        xs = np.asarray(F(x0=xk, p=np.concatenate([U[:, k] * v.lift_max, [t[k], hk]]))["xf"])
        if listed_band:
            for i in pb.listed:
                dev = np.abs(xs[dyn.OUTPUT_INDEX[i], :] - pb.target[i]) - pb.band[i]
                worst = max(worst, float(dev.max()) / pb.band[i])
        xk = xs[:, -1]
        out.append(xk)
    return np.array(out).T, worst


def _residual(pb: _Problem, xe: np.ndarray, settling: bool) -> float:
    v = pb.vehicle
    y = np.asarray(ca.evalf(_outputs(ca.DM(xe)))).ravel()
    yd = np.asarray(ca.evalf(_rates(ca.DM(xe), v))).ravel()
    r = 0.0
    for i in range(4):
        if not (settling and i in pb.listed):
            r = max(r, abs(y[i] - pb.target[i]))
        r = max(r, abs(yd[i]))
    return r


def _solve(pb: _Problem, guess: _Guess, mesh: Sequence[int], warm: bool = False) -> Manoeuvre:
    history: list[tuple[int, float]] = []
    res: dict[str, Any] = {}
    g = guess
    iters = 0
    for j, N1 in enumerate(mesh):
        n2 = max(10, N1 // 2)
        if j > 0:
            g = _refine(g, res, N1, n2)
        elif pb.kind == "settling":
            g = _Guess(g.T1, _resample(np.linspace(0, 1, g.X1.shape[1]), g.X1,
                                       np.linspace(0, 1, N1 + 1)),
                       _resample(np.linspace(0, 1, g.U1.shape[1]), g.U1,
                                 np.linspace(0, 1, N1)),
                       g.T2, _resample(np.linspace(0, 1, g.X2.shape[1]), g.X2,
                                       np.linspace(0, 1, n2 + 1))
                       if g.X2 is not None else None,
                       _resample(np.linspace(0, 1, g.U2.shape[1]), g.U2, np.linspace(0, 1, n2))
                       if g.U2 is not None else None)
        else:
            g = _Guess(g.T1, _resample(np.linspace(0, 1, g.X1.shape[1]), g.X1,
                                       np.linspace(0, 1, N1 + 1)),
                       _resample(np.linspace(0, 1, g.U1.shape[1]), g.U1,
                                 np.linspace(0, 1, N1)))
        new = _solve_once(pb, N1, g, n2, warm=warm or j > 0)
        iters += new["iterations"]
        if not new["solved"]:
            res = new
            break
        res = new
        history.append((N1, res["T1"]))
        if len(history) >= 2 and abs(history[-1][1] - history[-2][1]) <= \
                MESH_TOLERANCE * history[-1][1]:
            break
    return _finish(pb, res, history, iters, mesh)


def _finish(pb: _Problem, res: dict, history: list, iters: int,
            mesh: Sequence[int]) -> Manoeuvre:
    """The manoeuvre of a solved (or last) iterate, with its CVODES check."""
    settling = pb.kind == "settling"
    N1 = res["X1"].shape[1] - 1
    t1 = np.linspace(0.0, res["T1"], N1 + 1)
    X, U, t = res["X1"], res["U1"], t1
    if settling:
        n2 = res["X2"].shape[1] - 1
        t2 = res["T1"] + np.linspace(0.0, res["T2"], n2 + 1)
        X = np.hstack([res["X1"], res["X2"][:, 1:]])
        U = np.hstack([res["U1"], res["U2"]])
        t = np.concatenate([t1, t2[1:]])
    # IPOPT relaxes bounds by about 1e-8: the lifts reported and checked are the bounded ones
    U = np.clip(U, 0.0, 1.0)
    Xc, _ = _cvodes_check(pb, t[: N1 + 1], X[:, : N1 + 1], U[:, :N1], False)
    excursion = 0.0
    if settling:
        Xc2, excursion = _cvodes_check(replace(pb, x0=Xc[:, -1]), t[N1:], X[:, N1:],
                                       U[:, N1:], True)
        Xc = np.hstack([Xc, Xc2[:, 1:]])
    residual = _residual(pb, Xc[:, -1], settling)
    solved = res["solved"]
    converged = len(history) >= 2 and abs(history[-1][1] - history[-2][1]) <= \
        MESH_TOLERANCE * history[-1][1]
    ok = solved and residual <= CHECK_TOLERANCE * max(1.0, float(np.abs(pb.target).max())) \
        and excursion <= 0.05
    msg = ""
    if not solved:
        msg = (f"IPOPT: {res['status']} on {N1} intervals (the last iterate is kept: "
               f"time {res['T1']:.4f} s)")
    elif not ok:
        msg = (f"the CVODES check failed: target residual {residual:.2e}, band excursion "
               f"{excursion:.1%} of the band")
    elif not converged:
        msg = f"the mesh did not converge to {MESH_TOLERANCE:.1%} within {mesh[-1]} intervals"
    lifts = U.T * pb.vehicle.lift_max
    commands = None
    if pb.lag:
        commands = lifts
        lifts = X[12:, :-1].T
    names = dyn.state_names(pb.vehicle) + (("L1", "L2", "L3", "L4") if pb.lag else ())
    return Manoeuvre(kind=pb.kind, time=res["T1"], t=t, states=X.T, lifts=lifts,
                     state_names=tuple(names), status=str(res["status"]), ok=bool(ok),
                     residual=float(residual), excursion=float(excursion),
                     mesh=tuple(history),
                     iterations=iters,
                     t_rest=float(t[-1]) if settling else None, commands=commands, message=msg,
                     converged=bool(converged))


# -- the initial guess -----------------------------------------------------------------------

def _controller_guess(pb: _Problem, case: CaseStudy, controller: str) -> _Guess:
    """A controller's own closed-loop trajectory on the case, up to where it settles, as the
    guess (its lifts scaled; for the bound the rest of the run as the second phase)."""
    v = pb.vehicle
    # the unlisted channels held where they start: a guess that tilts for nothing leads IPOPT
    # to a local optimum that still tilts (seen: the altitude alone 0.9 % above its optimum)
    held = {ch: Step(float(pb.target[i]), initial=float(pb.target[i]))
            for i, ch in enumerate(dyn.CHANNELS) if i not in pb.listed}
    reference = replace(case.reference, **held)
    try:
        r = simulate(case, controller, vehicle=v, t_final=min(case.t_final, 6.0),
                     dt_out=0.01, reference=reference)
        usable = r.status == "ok"
    except (InputError, RuntimeError):
        usable = False
    if not usable:
        return _straight_guess(pb)
    t = r.t
    Xs = np.vstack([r[n] for n in dyn.state_names(v)] + (
        [r[n] for n in ("L1", "L2", "L3", "L4")] if pb.lag else []))
    L = np.vstack([r[n] for n in ("L1_cmd", "L2_cmd", "L3_cmd", "L4_cmd")]
                  if pb.lag else [r[n] for n in ("L1", "L2", "L3", "L4")]) / v.lift_max
    settle = [r.metrics[dyn.CHANNELS[i]]["settling_time"] for i in pb.listed]
    T1 = max([s for s in settle if s is not None and np.isfinite(s)] or [2.0])
    T1 = float(min(max(T1, 0.3), t[-1] - 0.6))
    g1 = np.linspace(0, T1, 41)
    gu = (g1[:-1] + g1[1:]) / 2
    g = _Guess(T1, _resample(t, Xs, g1), np.clip(_resample(t, L, gu), 0, 1))
    if pb.kind == "settling":
        g2 = np.linspace(T1, min(T1 + 0.5, t[-1]), 21)
        g.T2 = float(g2[-1] - g2[0])
        g.X2 = _resample(t, Xs, g2)
        g.U2 = np.clip(_resample(t, L, (g2[:-1] + g2[1:]) / 2), 0, 1)
    return g


def _straight_guess(pb: _Problem) -> _Guess:
    """Hover lifts and a straight line to the target, 2 s (when no controller run helps)."""
    x1 = pb.x0.copy()
    for i in range(4):
        x1[dyn.OUTPUT_INDEX[i]] = pb.target[i]
    g1 = np.linspace(0, 1, 41)
    X = np.outer(pb.x0, 1 - g1) + np.outer(x1, g1)
    u = dyn.hover_lifts(pb.vehicle) / pb.vehicle.lift_max
    g = _Guess(2.0, X, np.repeat(u[:, None], 40, axis=1))
    if pb.kind == "settling":
        g.X2 = np.repeat(x1[:, None], 21, axis=1)
        g.U2 = np.repeat(u[:, None], 20, axis=1)
    return g


# -- the cache ---------------------------------------------------------------------------------

def _cache_dir() -> Path | None:
    if os.environ.get("QUADADRC_NO_SOLVE_CACHE"):
        return None
    return cache_dir() / "min_time"


def _cached(key: str) -> Manoeuvre | None:
    d = _cache_dir()
    if d is None or not (d / f"{key}.json").is_file():
        return None
    try:
        m = Manoeuvre.from_dict(read_json(d / f"{key}.json", "a cached solve", 50_000_000))
    except (InputError, KeyError, TypeError, ValueError):
        return None                             # unreadable or foreign: solve again
    if not (np.all(np.isfinite(m.states)) and np.all(np.isfinite(m.lifts))
            and m.lifts.shape[1:] == (4,) and m.states.shape[0] == m.t.size):
        return None
    return m


def _store(key: str, m: Manoeuvre) -> None:
    d = _cache_dir()
    if d is None:
        return
    d.mkdir(parents=True, exist_ok=True)
    write_atomic(d / f"{key}.json", json.dumps(m.as_dict()))


# -- the public functions ----------------------------------------------------------------------

def _vehicle(case: CaseStudy, vehicle, lift_max, load_mass, motor_tau, kinematics,
             lift_rate_max) -> VehicleParams:
    base = as_vehicle(vehicle)
    if base.payload != "rigid":
        raise InputError(f"payload = {base.payload!r}: the time-optimal bounds are the rigid "
                         "vehicle's (the cable is not modelled here); allowed: 'rigid'")
    kw: dict[str, Any] = {"release": case.release}
    for name, val in (("lift_max", lift_max), ("load_mass", load_mass),
                      ("motor_tau", motor_tau), ("kinematics", kinematics),
                      ("lift_rate_max", lift_rate_max)):
        if val is not None:
            kw[name] = val
    return base.with_overrides(**kw)


def _channels(channels, case: CaseStudy) -> tuple[str, ...]:
    if channels is None:
        return dyn.CHANNELS
    if isinstance(channels, str):
        channels = [c.strip() for c in channels.split(",") if c.strip()]
    channels = tuple(channels)
    if not channels:
        raise InputError("channels names nothing; allowed: one or more of "
                         + ", ".join(dyn.CHANNELS))
    for c in channels:
        if c not in dyn.CHANNELS:
            raise InputError(f"channels: {c!r} is not a channel; allowed: "
                             + ", ".join(dyn.CHANNELS))
    return tuple(c for c in dyn.CHANNELS if c in channels)


def _problem(case: CaseStudy, v: VehicleParams, channels: tuple[str, ...], kind: str) -> _Problem:
    xp = np.zeros(12) if case.x0_plant is None else np.asarray(case.x0_plant, float)[:12]
    y0 = xp[list(dyn.OUTPUT_INDEX)]
    final = case.reference.final_values()
    listed = tuple(dyn.CHANNELS.index(c) for c in channels)
    target = y0.copy()
    band = np.zeros(4)
    for i in listed:
        ch = dyn.CHANNELS[i]
        target[i] = final[ch]
        stepsize = abs(final[ch] - y0[i])
        band[i] = BAND * stepsize if stepsize > 0 else ZERO_STEP_BAND[ch]
    for i, name in ((1, "roll"), (2, "pitch")):
        if abs(target[i]) >= ANGLE_LIMIT:
            raise InputError(f"the {name} target {math.degrees(target[i]):g} deg is not "
                             f"reachable: the manoeuvre keeps |{name}| below "
                             f"{math.degrees(ANGLE_LIMIT):g} deg")
    x0 = xp
    if v.motor_tau > 0:                 # the rotors start holding the hover
        x0 = np.concatenate([xp, dyn.hover_lifts(v)])
    return _Problem(vehicle=v, x0=x0, listed=listed, target=target, band=band, kind=kind)


def solve_manoeuvre(pb: _Problem, guess: _Guess | Callable[[], _Guess] | None = None,
                    mesh: Sequence[int] = MESH, use_cache: bool = True,
                    warm: bool = False,
                    more_starts: Sequence[_Guess] | Callable[[], Sequence[_Guess]] = ()
                    ) -> tuple[Manoeuvre, bool]:
    """Solve one problem (cached on disk under its hash): the manoeuvre and whether it came
    from the cache. ``more_starts``: other initial guesses, each solved; the lowest time
    that passed its check is kept, with every start's time in ``starts``. Either may be a
    function building them, called on a cache miss only."""
    key = pb.key()
    cached = use_cache and tuple(mesh) == MESH
    with solve_lock(key if cached else None):
        if cached:
            got = _cached(key)
            if got is not None:
                return got, True
        g0 = guess() if callable(guess) else guess
        m = _solve(pb, g0 if g0 is not None else _straight_guess(pb), mesh, warm=warm)
        starts = more_starts() if callable(more_starts) else more_starts
        if starts:
            tried = [m] + [_solve(pb, g, mesh) for g in starts]
            good = [x for x in tried if x.ok] or tried
            m = replace(min(good, key=lambda x: x.time), starts=tuple(x.time for x in tried))
        if cached and m.ok:
            _store(key, m)
    return m, False


@contextlib.contextmanager
def solve_lock(key: str | None):
    """Held while one process solves the problem ``key`` (``flock`` on a file beside the
    cache entry, POSIX): another process asking for it waits, then reads the entry instead of
    solving it again (a report and a test session's warm-up, two reports at once). None:
    no lock."""
    d = _cache_dir() if key is not None else None
    if d is None or fcntl is None:
        yield
        return
    d.mkdir(parents=True, exist_ok=True)
    fd = os.open(d / f"{key}.lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                    # closing releases the lock


def minimum_time(case: CaseStudy, channels: Sequence[str] | str | None = None, *,
                 lift_max: float | None = None, vehicle=None, load_mass: float | None = None,
                 motor_tau: float | None = None, lift_rate_max: float | None = None,
                 kinematics: str | None = None, settling: bool = True,
                 guess: str = "ladrc", mesh: Sequence[int] = MESH,
                 use_cache: bool = True) -> MinimumTime:
    """The time-optimal bounds of a case's steps on its vehicle: no controller can settle
    faster.

    Parameters
    ----------
    case : CaseStudy
        The case study (its initial state, references and load release);
        ``quadadrc.minimum_time`` takes the paper's numbers (1, 2, 3, "hover").
    channels : sequence of str or str, optional
        The channels driven to their references (default all four); the others end where they
        started, at rest, and are free in between. A comma-separated string is accepted.
    lift_max : float, optional
        Each rotor's largest lift [N] (default the vehicle's, 60 N for the paper's).
    vehicle : VehicleParams or path, optional
        The paper's (default), a ``VehicleParams`` or a vehicle file.
    load_mass, motor_tau, lift_rate_max, kinematics : optional
        Overrides of the vehicle's fields (kg, s, N/s, ``"paper"`` or ``"rigid-body"``).
    settling : bool
        Also solve the settling-time bound (the second, longer problem).
    guess : str
        The controller whose closed-loop run is the initial guess.
    mesh : sequence of int
        The first phase's intervals, refined in this order until the time changes by less
        than 0.1 % (the cache holds the default mesh's solves only).
    use_cache : bool
        Read and write solves on disk (``$QUADADRC_CACHE/min_time``, under a hash of the
        problem).

    Returns
    -------
    MinimumTime
        ``minimum_time`` and ``settling_time_bound`` [s], the two manoeuvres (optimal lifts,
        states, the CVODES check), ``.as_dict()`` for JSON.

    Examples
    --------
    >>> import quadadrc
    >>> r = quadadrc.minimum_time(1, ["z"], settling=False, mesh=(20, 40))
    >>> 1.2 < r.minimum_time < 1.5
    True
    """
    cs = case_object(case)
    chans = _channels(channels, cs)
    if not isinstance(settling, bool):
        raise InputError(f"settling must be True or False, not {settling!r}")
    if isinstance(mesh, (str, bytes)) or not all(
            isinstance(n, (int, np.integer)) and not isinstance(n, bool) for n in mesh):
        raise InputError("mesh: a sequence of whole numbers of intervals in [4, 2000]")
    mesh = tuple(int(n) for n in mesh)
    if not mesh or any(n < 4 or n > 2000 for n in mesh):
        raise InputError("mesh: each entry is a number of intervals in [4, 2000]")
    v = _vehicle(cs, vehicle, lift_max, load_mass, motor_tau, kinematics, lift_rate_max)
    pb = _problem(cs, v, chans, "minimum-time")
    if guess not in CONTROLLERS:
        raise InputError(f"guess = {guess!r} is not a controller; allowed: "
                         + ", ".join(CONTROLLERS))
    # the guesses are built on a cache miss only (each costs a run, the settling one a solve)
    arrival, c1 = solve_manoeuvre(pb, lambda: _controller_guess(pb, cs, guess), mesh,
                                  use_cache)
    st, c2 = None, True
    if settling:
        pb2 = replace(pb, kind="settling")
        # the arrival is a feasible settling manoeuvre (it enters the band, then comes to
        # rest inside): IPOPT from it takes 34 iterations where a controller's run takes 149
        # (Case 1, all four; with the warm-start options it would take 149 again)
        def g2() -> _Guess:
            return (_far_edge_guess(pb2, arrival) if arrival.ok
                    else _controller_guess(pb2, cs, guess))

        # Several channels together have local optima (Case 1 on the rigid body: 1.2388 s from
        # the arrival, 1.2200 s from a controller's run): both starts, the lower one kept,
        # and both times recorded (``starts``).
        def others() -> list[_Guess]:
            return [_controller_guess(pb2, cs, guess)] if len(chans) > 1 and arrival.ok else []
        st, c2 = solve_manoeuvre(pb2, g2, mesh, use_cache, more_starts=others)
    mass = dyn.current_mass(0.0, v)
    return MinimumTime(case=cs.number, channels=chans, kinematics=v.kinematics,
                       lift_max=v.lift_max, thrust_to_weight=4 * v.lift_max / (mass * v.g),
                       mass=float(mass), motor_tau=v.motor_tau, vehicle=v,
                       targets={dyn.CHANNELS[i]: float(pb.target[i]) for i in pb.listed},
                       band={dyn.CHANNELS[i]: float(pb.band[i]) for i in pb.listed},
                       arrival=arrival, settling=st, cached=c1 and c2)


def _inverse_direct(pb: _Problem, time: float, guess: _Guess, mesh: tuple[int, ...],
                    lift_bounds: tuple[float, float]) -> tuple[float, Manoeuvre] | None:
    """The smallest lift limit [N] reaching ``time`` as one NLP per mesh (the time fixed, the
    limit minimised), refined until the limit changes by less than MESH_TOLERANCE; None when
    IPOPT does not solve it (infeasible: the time is out of reach within the bounds). With
    the limit, its manoeuvre at that limit (checked by CVODES: ``ok``)."""
    g = replace(guess, T1=time)
    last = None
    res: dict[str, Any] = {}
    L = math.nan
    for j, N1 in enumerate(mesh):
        n2 = max(10, N1 // 2)
        if j == 0:
            g = _refine(g, {"T1": time, "X1": g.X1, "U1": g.U1}
                        | ({"T2": g.T2, "X2": g.X2, "U2": g.U2} if g.X2 is not None else {}),
                        N1, n2)
        else:
            g = _refine(g, res, N1, n2)
        res = _solve_once(pb, N1, g, n2, fixed_time=time, lift_bounds=lift_bounds, warm=j > 0)
        if not res["solved"]:
            return None
        L = res["lift_max"]
        if last is not None and abs(L - last) <= MESH_TOLERANCE * L:
            break
        last = L
    # its lifts, re-integrated by CVODES on the vehicle with that limit, must reach the target
    # (inside the band until at rest) by ``time``: the proof that the limit is enough
    res = res | {"lift_max": L}
    at = replace(pb, vehicle=pb.vehicle.with_overrides(lift_max=L))
    # (the iterate's U are fractions of the limit solved for: the same on that vehicle)
    m = _finish(at, res, [(res["X1"].shape[1] - 1, time)], 0, mesh)
    return L, m


def _far_edge_guess(pb: _Problem, arrival: Manoeuvre) -> _Guess:
    """The settling problem's guess: the time-optimal arrival at rest at the far edge of each
    listed channel's band (the shape of the optimal settling: enter the band at speed, stop
    at its far edge; exact for one channel alone), split where it enters the band. From the
    arrival at the target itself IPOPT took 260-290 iterations for the altitude alone at
    80 N; from this one, about 20 (one more small solve)."""
    step = pb.target - np.asarray(pb.x0)[list(dyn.OUTPUT_INDEX)]
    far = pb.target.copy()
    for i in pb.listed:
        far[i] += np.sign(step[i]) * pb.band[i] * (1 - 1e-3) if step[i] != 0 else 0.0
    top = replace(pb, target=far, kind="minimum-time")
    g = _guess_of(arrival, pb.vehicle.lift_max)
    m = _solve(top, g, MESH[:1], warm=False)
    return _entry_guess(pb, m if m.ok or m.status.startswith("Solve") else arrival)


def _entry_guess(pb: _Problem, arrival: Manoeuvre) -> _Guess:
    """The settling problem's guess from the arrival at rest: phase one up to the node where
    every listed output is inside its band from then on, phase two the rest."""
    X = arrival.states.T
    inside = np.ones(X.shape[1], bool)
    for i in pb.listed:
        inside &= np.abs(X[dyn.OUTPUT_INDEX[i], :] - pb.target[i]) <= pb.band[i]
    after = np.flatnonzero(~inside)
    k = int(after[-1]) + 1 if after.size else 1
    k = min(max(k, 2), X.shape[1] - 3)
    U = np.clip((arrival.lifts if arrival.commands is None else arrival.commands).T
                / pb.vehicle.lift_max, 0.0, 1.0)
    t = arrival.t
    return _Guess(float(t[k]), X[:, : k + 1], U[:, :k], float(t[-1] - t[k]), X[:, k:],
                  U[:, k:])


def smallest_lift_max(v: VehicleParams) -> float:
    """The smallest per-rotor lift limit [N] a vehicle may have: just above the hover lift at
    its largest load (``VehicleParams`` refuses less)."""
    return v.hover_lift(v.vehicle_mass + v.max_load) * (1 + 1e-6)


def _guess_of(m: Manoeuvre, lift_max: float) -> _Guess:
    """A solved manoeuvre as the guess of a neighbouring problem (the lifts as fractions of
    ``lift_max``, which is where the bang-bang arcs stay)."""
    U = np.clip((m.lifts if m.commands is None else m.commands).T / lift_max, 0.0, 1.0)
    X = m.states.T
    if m.kind != "settling":
        return _Guess(m.time, X, U)
    n1 = int(np.searchsorted(m.t, m.time - 1e-12))
    return _Guess(m.time, X[:, : n1 + 1], U[:, :n1], float(m.t[-1] - m.time), X[:, n1:],
                  U[:, n1:])


def lift_for_time(time: float, case: CaseStudy, channels=None, *,
                  which: str = "settling", vehicle=None, load_mass: float | None = None,
                  kinematics: str | None = None, rel_tol: float = 2e-3,
                  mesh: Sequence[int] = (40,), lift_range: tuple[float, float] | None = None,
                  guess: str = "ladrc", method: str = "direct") -> tuple[float, float]:
    """The inverse question: the smallest per-rotor lift limit [N] for which ``time`` [s] is
    reachable at all (the settling-time bound, or the minimum time with ``which =
    "minimum-time"``).

    ``method="direct"`` (default) solves one NLP per mesh with the time fixed and the limit
    minimised, and keeps its answer when CVODES confirms that its lifts reach the target in
    time and a limit ``2 rel_tol`` lower does not (the forward bound there); otherwise, and
    with ``method="bisection"``, the bracket over the forward bound: it falls as the limit
    grows, so the limit is doubled from the hover lift at the largest load until the time is
    reached, then the bracket is narrowed by a safeguarded secant on the logarithm of the
    limit (each solve warm-started from the last) to ``rel_tol``, and the answer is confirmed
    on one finer mesh. The two are independent paths to one number (tested).

    Returns ``(lift_max, thrust_to_weight)`` (at the case's take-off mass); both ``inf``
    when even the largest allowed limit is not enough; ``RuntimeError`` when a forward solve
    the answer depends on fails (the braking is gravity's: some times
    are out of reach for any lift). ``lift_range`` [N] narrows the search (the answer is its
    low end when that is enough already).
    """
    time = number("time", time, 1e-3, T_MAX, unit="s")
    if which not in ("settling", "minimum-time"):
        raise InputError(f"which = {which!r}; allowed: settling, minimum-time")
    number("rel_tol", rel_tol, 1e-6, 0.5)
    cs = case_object(case)
    chans = _channels(channels, cs)
    base = _vehicle(cs, vehicle, None, load_mass, None, kinematics, None)
    mass = float(dyn.current_mass(0.0, base))
    lo = smallest_lift_max(base)
    hi = float(RANGES["lift_max"].hi or 1e4)
    if lift_range is not None:
        a, b = (number("lift_range", x, lo, hi, unit="N") for x in lift_range)
        if not a < b:
            raise InputError(f"lift_range = {tuple(lift_range)}: the first must be below the "
                             "second")
        lo, hi = a, b
    kind = "settling" if which == "settling" else "minimum-time"
    prev: list[Manoeuvre] = []

    def bound(L: float, m=tuple(mesh), g: _Guess | None = None) -> float:
        pb = _problem(cs, base.with_overrides(lift_max=L), chans, kind)
        warm = g is not None or bool(prev)
        if g is None:
            g = _guess_of(prev[-1], L) if prev else _controller_guess(pb, cs, guess)
        res = _solve(pb, g, m, warm=warm)
        if res.ok or res.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            prev.append(res)
            return res.time
        # a failed solve says nothing about the limit: never read as "not enough"
        raise RuntimeError(f"the forward bound at lift_max = {L:.4g} N did not solve "
                           f"({res.message or res.status}); the inverse question has no answer")

    def ttw(L: float) -> float:
        return 4 * L / (mass * base.g)

    # First the direct answer: one NLP with the time fixed and the lift limit minimised,
    # on the mesh refined as the bounds are; it stands when the forward bound at its answer
    # (the independent check) is the time asked. Otherwise, the bracket below.
    if method not in ("direct", "bisection"):
        raise InputError(f"method = {method!r}; allowed: direct, bisection")
    pb0 = _problem(cs, base, chans, kind)
    direct = None if method == "bisection" else _inverse_direct(
        pb0, time, _controller_guess(pb0, cs, guess), tuple(mesh), (lo, hi))
    fine = tuple(mesh) + (2 * mesh[-1],)
    if method == "direct" and direct is None:
        # infeasible as IPOPT sees it: the largest limit decides (gravity brakes: some
        # times are out of reach for any lift)
        if bound(hi) > time:
            return math.inf, math.inf
    elif direct is not None:
        # enough: its lifts reach the target in time (CVODES); the least: a limit 2 rel_tol
        # lower is not enough (the forward bound there, warm-started from the manoeuvre)
        L, m = direct
        if m.ok and L <= lo * (1 + rel_tol):
            return lo, ttw(lo)
        if m.ok and L < hi * (1 - rel_tol):
            below = L / (1 + 2 * rel_tol)
            if bound(below, fine, _guess_of(m, below)) > time * (1 - MESH_TOLERANCE):
                return L, ttw(L)
    prev.clear()
    f_lo = bound(lo)
    if f_lo <= time:
        return lo, ttw(lo)
    a, fa = lo, f_lo                         # a: not enough
    b = min(2 * lo, hi)
    while True:
        fb = bound(b)
        if fb <= time:
            break
        if b >= hi:
            return math.inf, math.inf
        a, fa = b, fb
        b = min(2 * b, hi)
    # a not enough, b enough: the secant on log L, halving when it stalls (Illinois)
    la, lb = math.log(a), math.log(b)
    ga, gb = fa - time, fb - time
    side = 0
    while lb - la > math.log1p(rel_tol):
        if math.isfinite(ga) and ga != gb:
            lm = lb - gb * (lb - la) / (gb - ga)
            lm = min(max(lm, la + 0.1 * (lb - la)), lb - 0.1 * (lb - la))
        else:
            lm = (la + lb) / 2
        gm = bound(math.exp(lm)) - time
        if gm <= 0:
            lb, gb = lm, gm
            if side == -1:
                ga /= 2
            side = -1
        else:
            la, ga = lm, gm
            if side == 1:
                gb /= 2
            side = 1
    L = math.exp(lb)
    # confirmed on a finer mesh: the coarse bound is within MESH_TOLERANCE of it
    if bound(L, fine) > time * (1 + 2 * MESH_TOLERANCE):
        L = L * (1 + rel_tol)
    return L, ttw(L)
