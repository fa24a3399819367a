"""Robust tuning of the altitude loop over a range of loads and the release, by gradient-based
optimisation with exact gradients through CVODES (forward sensitivities).

The problem (``robust_tune``): choose the altitude channel's observer and controller
bandwidths (w0_z, wc_z; b0_z stays at the controller's value for the take-off mass, as in
ADRC practice) to minimise the summed ITAE of the altitude over a set of scenarios of the hover
case -- a 0.5 m step with each of ``N_LOADS`` loads (0, 2, 4, 6 kg) on board, and the release
of the paper's Case 3 (3 kg to 0.5 kg between 2 and 8 s) at constant reference -- subject to

- a phase margin of at least the target at every load, imposed as the circle condition
  |1 + L(jw)| >= 2 sin(PM/2) on a frequency grid (sufficient: at the gain crossover it is the
  margin itself; it also bounds the sensitivity peak), with L(s) the closed-form loop of
  ``analysis/ladrc_sympy.py`` on the plant b/(s (s + a)) of each load;
- the commanded lifts within [0, lift_max]: the integral of the squared excess over every
  scenario at most ``LIFT_TOLERANCE``.

Every scenario is one CasADi integrator of the closed loop's graph (the graph ``simulate``
uses, with the two bandwidths as symbols of its parameter vector) with the ITAE and the lift
excess as quadratures; ``nlpsol("ipopt")`` gets the cost's and constraints' exact gradients
(CasADi differentiates the integrator: CVODES forward sensitivities) and a limited-memory
Hessian. |e| is smoothed as sqrt(e^2 + eps^2), eps = 1e-4 m. The gradient is tested against
central finite differences. ``grid_search`` spends the same number of cost evaluations on a
grid for comparison. ``tune_robust`` (``quadadrc.tune(robust=True)``, ``quadadrc tune
--robust``) does all three and returns a :class:`RobustTuning`.

The equilibrium the scenarios start from does not depend on w0 and wc (the observer at rest
holds z1 = z, z2 = 0, z3 = -b0 u), so the start is the default tuning's trim.

Examples
--------
>>> p = RobustProblem.build(loads=(0.0, 6.0), release=False, t_final=4.0)
>>> J, grad = p.cost_and_gradient(p.default)
>>> bool(J > 0 and grad.shape == (2,))
True
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import casadi as ca
import control
import numpy as np

from ..controllers import require
from ..controllers.tuning_file import TUNING_FORMAT
from ..model.params import LoadRelease
from ..model.vehicle_file import as_vehicle
from ..sim.api import prepare
from ..sim.case_study import HOVER
from ..sim.references import ReferenceSet, Step
from ..sim.stepping import solver_output
from ..validation import InputError, checked
from .ladrc_sympy import _coeff_functions, fast_tf
from .linear import hover_plant

__all__ = ["N_LOADS", "RobustProblem", "RobustResult", "RobustTuning", "robust_tune",
           "tune_robust", "grid_search", "LIFT_TOLERANCE", "Infeasible", "margin_grid",
           "margin_infeasible", "GRID_MAX"]

N_LOADS = 4                            # loads on board, from 0 to max_load (the paper's:
                                       # 0, 2, 4, 6 kg)
LIFT_TOLERANCE = 1e-3                  # N^2 s, integral of the squared lift excess
EPS = 1e-4                             # m, smoothing of |e| in the ITAE
OMEGA = np.geomspace(0.1, 300.0, 160)   # rad/s, the circle condition's grid
# Derivatives in forward mode: two parameters, so CVODES integrates two forward sensitivities
# (the adjoint alternative was 2 % off central differences here).
FORWARD = {"ad_weight": 0, "ad_weight_sp": 0}
SOFTMIN_BETA = 400.0                   # the soft minimum's sharpness (log(160)/400 = 0.013)
# The search box (w0, wc) [rad/s]: w0 at most 60 rad/s, the bandwidth a 2 cm altitude sensor
# noise allows (without noise in the model, the ITAE alone would push w0 to any bound given).
BOX = ((2.0, 0.5), (60.0, 10.0))


@dataclass
class RobustProblem:
    """The scenarios as CasADi functions of theta = (log w0_z, log wc_z)."""

    scenarios: list                      # (label, F: theta -> [itae, lift excess])
    plants: list                         # (load, b, a): the altitude plant of each load
    b0: float
    default: np.ndarray                  # theta of the default tuning
    pm_target: float
    t_final: float
    # Set by build() once the problem exists (C needs its plants and target).
    J: ca.Function | None = field(repr=False, default=None)    # theta -> summed ITAE
    G: ca.Function | None = field(repr=False, default=None)    # theta -> constraints
    C: ca.Function | None = field(repr=False, default=None)    # theta -> circle condition
    calls: dict = field(default_factory=lambda: {"f": 0, "grad": 0})
    loads: tuple = ()                    # kg on board, one scenario each
    vehicle: dict | None = None          # the vehicle tuned for (VehicleParams fields)

    @classmethod
    def build(cls, loads=None, release: bool = True, t_final: float = 8.0,
              pm_target: float = 35.0, controller: str = "ladrc",
              vehicle=None) -> "RobustProblem":
        """The problem on ``vehicle`` (the paper's, or a user's ``VehicleParams`` or vehicle
        file): ``loads`` default ``N_LOADS`` from 0 to its ``max_load``; the release goes
        from the vehicle's take-off load to a sixth of it (3 to 0.5 kg for the paper's, as in
        Case 3)."""
        # It varies the altitude channel's w0 and wc, parameters of the graph by those names.
        require(controller, "tuning", "robust tuning (the altitude channel's w0 and wc)")
        base = as_vehicle(vehicle)
        if loads is None:
            # (one load for a vehicle rated for none: max_load = 0)
            loads = tuple(sorted({round(float(m), 12)
                                  for m in np.linspace(0.0, base.max_load, N_LOADS)}))
        # The controller keeps its mass value for the take-off mass whatever the load: the
        # loads are what it must be robust to.
        m0 = {"mass": base.total_mass, "vehicle": base}
        step = ReferenceSet(z=Step(6.5, initial=6.0), phi=Step(0.0), theta=Step(0.0),
                            psi=Step(0.0))
        specs = [(f"0.5 m step, {m:g} kg", {"load_mass": m, "reference": step} | m0, 6.5)
                 for m in loads]
        if release and base.load_mass > 0.0:
            m1, m2 = base.load_mass, base.load_mass / 6.0
            specs.append((f"release {m1:g} -> {m2:g} kg (2-8 s)",
                          {"load_mass": m1, "release": LoadRelease(
                              kind="ramp", final_load=m2, t_start=2.0, t_end=8.0)} | m0, 6.0))
        th = ca.MX.sym("theta", 2)
        scen: list[tuple[str, ca.Function]] = []
        b0 = default = None
        for label, kw, zref in specs:
            sc = prepare(HOVER, controller, t_final=t_final, **kw)
            cl = sc.closed_loop
            g = cl.graph
            names = g.theta_names
            iw0, iwc = names.index("controller.z.w0"), names.index("controller.z.wc")
            b0 = float(cl.theta[names.index("controller.z.b0")])
            x, t, p = g.dae["x"], g.dae["t"], g.dae["p"]
            iz = g.state_names.index("z")
            sig = g.signals(t, x, p)
            cmd = ca.vertcat(*[sig[g.signal_names.index(f"L{i}_cmd")] for i in range(1, 5)])
            lmax = cl.vehicle.lift_max
            excess = ca.sumsqr(ca.fmax(cmd - lmax, 0)) + ca.sumsqr(ca.fmin(cmd, 0))
            e = x[iz] - zref
            quad = ca.vertcat(t * ca.sqrt(e ** 2 + EPS ** 2), excess)
            dae = {"x": x, "t": t, "p": p, "ode": g.dae["ode"], "quad": quad}
            integ = ca.integrator(f"robust_{len(scen)}", "cvodes", dae, 0.0, t_final,
                              {"abstol": 1e-9, "reltol": 1e-8, "max_num_steps": 200000,
                               "fsens_err_con": True, "ad_weight": 0, "ad_weight_sp": 0})
            n_d = p.numel() - len(names)
            pv = ca.DM(np.concatenate([np.zeros(n_d), cl.theta]))
            pth = ca.vertcat(pv[:n_d + iw0], ca.exp(th[0]), pv[n_d + iw0 + 1:n_d + iwc],
                             ca.exp(th[1]), pv[n_d + iwc + 1:])
            q = integ(x0=ca.DM(cl.x0), p=pth)["qf"]
            scen.append((label, ca.Function(f"scenario_{len(scen)}", [th], [q], FORWARD)))
            if default is None:            # the tuning is the same in every scenario
                default = np.log([float(cl.theta[iw0]), float(cl.theta[iwc])])
        if b0 is None or default is None:   # no load given and no release: no scenario ran
            raise InputError(f"loads = {tuple(loads)!r} and no release leave no scenario to "
                             "tune over; give at least one load")
        plants = [(m, *hover_plant(controller, "z", load_mass=m, **m0)) for m in loads]
        prob = cls(scen, plants, b0, default, pm_target, t_final, loads=tuple(loads),
                   vehicle=asdict(base))
        total = sum(f(th)[0] for _, f in scen)
        lifts = sum(f(th)[1] for _, f in scen)
        prob.J = ca.Function("J", [th], [total], FORWARD)
        prob.C = ca.Function("C", [th], [prob._circle(th)])
        prob.G = ca.Function("G", [th], [ca.vertcat(lifts, prob.C(th))], FORWARD)
        return prob

    def _circle(self, th):
        """Per load, a smooth minimum over the frequency grid of |1 + L(jw)|^2 - (2 sin(PM/2))^2
        (>= 0 is the constraint; L = N/D). The soft minimum -(1/beta) log sum exp(-beta g)
        is below the true minimum by at most log(n)/beta, so the constraint stays sufficient."""
        fn, fd = _coeff_functions("L")
        w0, wc = ca.exp(th[0]), ca.exp(th[1])
        k2 = (2 * math.sin(math.radians(self.pm_target) / 2)) ** 2
        beta = SOFTMIN_BETA
        out = []
        for _, b, a in self.plants:
            num = fn(w0, wc, self.b0, b, a)
            den = fd(w0, wc, self.b0, b, a)
            g = []
            for w in OMEGA:
                nr, ni = _at_jw(num, w)
                dr, di = _at_jw(den, w)
                g.append(((dr + nr) ** 2 + (di + ni) ** 2) / (dr ** 2 + di ** 2) - k2)
            g = ca.vertcat(*g)
            m = ca.mmin(g)
            out.append(m - ca.log(ca.sum1(ca.exp(-beta * (g - m)))) / beta)
        return ca.vertcat(*out)

    def cost_and_gradient(self, theta) -> tuple[float, np.ndarray]:
        assert self.J is not None          # set by build()
        th = ca.MX.sym("th", 2)
        f = ca.Function("jg", [th], [self.J(th), ca.jacobian(self.J(th), th).T], FORWARD)
        J, g = f(np.asarray(theta, float))
        return float(J), np.asarray(g).ravel()


def _at_jw(coeffs, w):
    """Real and imaginary parts of the polynomial (descending coefficients) at s = jw."""
    n = len(coeffs) - 1
    re, im = 0, 0
    for k, c in enumerate(coeffs):
        m = n - k
        v = c * w ** m
        r = m % 4
        if r == 0:
            re = re + v
        elif r == 1:
            im = im + v
        elif r == 2:
            re = re - v
        else:
            im = im - v
    return re, im


@dataclass(frozen=True)
class RobustResult:
    """A tuning point and what it gives: the bandwidths, the summed ITAE, each scenario's
    ITAE, the smallest phase margin over the loads (python-control, closed form), the lift
    excess, and the cost evaluations it took."""

    label: str
    w0: float
    wc: float
    b0: float
    itae: float
    itae_by_scenario: dict
    min_phase_margin_deg: float
    lift_excess: float
    evaluations: int
    seconds: float
    feasible: bool

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _evaluate(prob: RobustProblem, theta, label: str, evaluations: int,
              seconds: float) -> RobustResult:
    th = np.asarray(theta, float)
    by = {lab: float(f(th)[0]) for lab, f in prob.scenarios}
    lifts = float(sum(float(f(th)[1]) for _, f in prob.scenarios))
    w0, wc = float(np.exp(th[0])), float(np.exp(th[1]))
    assert prob.C is not None              # set by build()
    circle = float(np.min(np.asarray(prob.C(th))))
    ok = circle >= -1e-8 and lifts <= LIFT_TOLERANCE
    return RobustResult(label, w0, wc, prob.b0, sum(by.values()), by,
                        _evaluate_margin(prob, th), lifts, evaluations, seconds, ok)


GRID_MAX = 64          # points per axis of the margin grid (4096 closed-form checks, one call)
MAX_SECONDS = 900.0    # IPOPT's CPU-time bound (a full problem takes about a minute)


def margin_grid(prob: RobustProblem, n: int = GRID_MAX) -> tuple[np.ndarray, np.ndarray]:
    """The soft circle condition of every load over an n x n log grid of the box, in one
    mapped call: (theta points 2 x n^2, their smallest margin over the loads n^2; >= 0 meets
    the phase margin at every load)."""
    w0s = np.geomspace(BOX[0][0], BOX[1][0], n)
    wcs = np.geomspace(BOX[0][1], BOX[1][1], n)
    TH = np.log(np.array([[w0, wc] for w0 in w0s for wc in wcs])).T
    assert prob.C is not None              # set by build()
    G = np.asarray(prob.C.map(TH.shape[1])(TH))
    return TH, G.min(axis=0)


@dataclass(frozen=True)
class Infeasible:
    """Why no tuning can be had: the constraint that cannot hold, and the best the box
    offers against it (the margin grid's best point, python-control's margin there)."""

    constraint: str
    target: float
    best: float
    w0: float
    wc: float
    grid: int

    def message(self) -> str:
        return (f"no (w0, wc) in the box [{BOX[0][0]:g}, {BOX[1][0]:g}] x [{BOX[0][1]:g}, "
                f"{BOX[1][1]:g}] rad/s gives a phase margin of {self.target:g} deg at every "
                f"load: the best of a {self.grid} x {self.grid} grid is {self.best:.1f} deg "
                f"(w0 {self.w0:.3g}, wc {self.wc:.3g} rad/s); ask for a smaller margin")


def margin_infeasible(prob: RobustProblem, n: int = GRID_MAX) -> Infeasible | None:
    """An :class:`Infeasible` when no point of the margin grid meets the phase margin at
    every load (then no point of the box does, to the grid's resolution), else None."""
    TH, g = margin_grid(prob, n)
    if np.any(g >= 0):
        return None
    k = int(np.argmax(g))
    best = _evaluate_margin(prob, TH[:, k])
    w0, wc = np.exp(TH[:, k])
    return Infeasible("phase margin at every load", prob.pm_target, best, float(w0),
                      float(wc), n)


def _evaluate_margin(prob: RobustProblem, th) -> float:
    """The smallest phase margin over the loads [deg] (python-control, closed form)."""

    w0, wc = np.exp(np.asarray(th, float))
    pms = []
    for _, b, a in prob.plants:
        pm = control.stability_margins(fast_tf("L", w0, wc, prob.b0, b, a))[1]
        pms.append(float(pm) if np.isfinite(pm) else 180.0)
    return min(pms)


def robust_tune(prob: RobustProblem | None = None, max_iter: int = 60,
                max_seconds: float = MAX_SECONDS, progress=None) -> dict:
    """Solve the problem with IPOPT from the default tuning; returns {"default", "optimum"}
    as :class:`RobustResult`, the solver's statistics and ``stopped`` (None when IPOPT
    converged, else why it stopped).

    The work is bounded: at most ``max_iter`` IPOPT iterations and ``max_seconds`` of CPU
    time. A phase-margin target that no point of the box meets (checked first, on the margin
    grid, in closed form) is not handed to IPOPT: ``infeasible`` then says so
    (:class:`Infeasible`) and ``optimum`` is None. ``progress(stage)`` is called with a line
    before each stage.
    """
    say = progress or (lambda line: None)
    prob = prob or RobustProblem.build()
    say(f"checking the phase margin over a {GRID_MAX} x {GRID_MAX} grid of the box")
    infeasible = margin_infeasible(prob)
    default = _evaluate(prob, prob.default, "default tuning", 0, 0.0)
    if infeasible is not None:
        return {"default": default, "optimum": None, "status": "Infeasible_Problem_Detected",
                "iterations": 0, "calls": {"f": 0, "grad_f": 0}, "infeasible": infeasible,
                "stopped": infeasible.message()}
    th = ca.MX.sym("th", 2)
    assert prob.G is not None and prob.J is not None      # set by build()
    g = prob.G(th)
    n_circle = g.numel() - 1
    nlp = {"x": th, "f": prob.J(th), "g": g}
    opts: dict[str, Any] = {
        "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
        "ipopt.max_cpu_time": float(max_seconds),
        "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-6,
        "ipopt.acceptable_tol": 1e-4,
        # IPOPT relaxes bounds by 1e-8 and accepts constraints violated by up to 1e-4:
        # the box exactly, and the constraints with a margin, so that the answer passes
        # the same strict check as the default and the grid (measured on a light
        # vehicle: w0 = 60.0000024 and a lift excess 1e-8 above its bound otherwise).
        "ipopt.bound_relax_factor": 0.0}
    S = ca.nlpsol("robust", "ipopt", nlp, opts)
    lbg = np.concatenate([[-np.inf], np.full(n_circle, 1e-6)])
    ubg = np.concatenate([[LIFT_TOLERANCE * (1.0 - 1e-3)], np.full(n_circle, np.inf)])
    lo, hi = np.log(BOX[0]), np.log(BOX[1])
    say(f"IPOPT with CVODES sensitivities ({len(prob.scenarios)} scenarios; at most "
        f"{max_iter} iterations, {max_seconds:g} s)")
    t0 = time.perf_counter()
    with solver_output():
        sol = S(x0=prob.default, lbg=lbg, ubg=ubg, lbx=lo, ubx=hi)
    secs = time.perf_counter() - t0
    st = S.stats()
    status = st.get("return_status")
    n_eval = int(st.get("n_call_nlp_f", 0)) + int(st.get("n_call_nlp_grad_f", 0))
    opt = _evaluate(prob, np.asarray(sol["x"]).ravel(), "gradient (IPOPT, CVODES sensitivities)",
                    n_eval, secs)
    converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    stopped = None
    if not converged:
        stopped = f"IPOPT stopped: {status} after {int(st.get('iter_count', 0))} iterations"
    if not opt.feasible:
        why = ("the lifts leave [0, lift_max] in some scenario" if opt.lift_excess >
               LIFT_TOLERANCE else "the phase margin is not met at every load")
        stopped = (stopped + "; " if stopped else "") + f"its point is infeasible: {why}"
    return {"default": default, "optimum": opt, "status": status,
            "iterations": int(st.get("iter_count", 0)),
            "calls": {"f": int(st.get("n_call_nlp_f", 0)),
                      "grad_f": int(st.get("n_call_nlp_grad_f", 0))},
            "infeasible": None, "stopped": stopped}


def grid_search(prob: RobustProblem, budget: int) -> RobustResult:
    """The best point of a log grid over the same box with the same constraints, spending
    ``budget`` cost evaluations (the gradient method's count) on points that meet the margin
    constraint: the coarsest grid of at most ``GRID_MAX`` points per axis with that many
    feasible points (the margin is closed form: all of a grid's points are checked in one
    mapped call); with fewer, every feasible point of the finest grid."""
    t0 = time.perf_counter()
    pts, n = [], 2
    for n in range(2, GRID_MAX + 1):
        TH, g = margin_grid(prob, n)
        pts = [TH[:, k] for k in np.flatnonzero(g >= 0)]
        if len(pts) >= budget:
            break
    pts = pts[:: max(1, len(pts) // max(budget, 1))][:budget]
    best, best_th = math.inf, None
    assert prob.G is not None and prob.J is not None      # set by build()
    for th in pts:
        J = float(prob.J(th))
        if float(prob.G(th)[0]) <= LIFT_TOLERANCE and J < best:
            best, best_th = J, th
    secs = time.perf_counter() - t0
    if best_th is None:
        return RobustResult(f"grid search ({n} x {n} grid: no feasible point)", math.nan,
                            math.nan, prob.b0, math.nan, {}, math.nan, math.nan, len(pts),
                            secs, False)
    return _evaluate(prob, best_th, f"grid search ({n} x {n} grid, {len(pts)} feasible "
                                    "points evaluated)", len(pts), secs)


@dataclass(frozen=True)
class RobustTuning:
    """The result of :func:`tune_robust` (``quadadrc.tune(robust=True)``): the default
    tuning, the gradient optimum and the grid search of the same budget, with the solver's
    statistics. ``optimum`` and ``grid`` are None when no tuning meets the phase margin
    (``infeasible`` says why); ``stopped`` is None when IPOPT converged to a feasible point,
    else why not. Its fields are also read as ``r["optimum"]``, the keys of
    :func:`robust_tune`'s dict."""

    controller: str
    pm_target_deg: float
    loads_kg: tuple
    scenarios: tuple                   # the scenarios' labels (the loads, the release)
    default: RobustResult
    optimum: RobustResult | None
    grid: RobustResult | None
    status: str | None                 # IPOPT's return status
    stopped: str | None
    iterations: int
    calls: dict
    infeasible: Infeasible | None
    vehicle: dict | None               # the vehicle tuned for (VehicleParams fields)

    @property
    def ok(self) -> bool:
        """Whether IPOPT converged to a point that meets every constraint."""
        return self.stopped is None

    def __repr__(self) -> str:
        def one(name: str, r: RobustResult | None) -> str:
            if r is None:
                return f"  {name}: none"
            return (f"  {name}: w0 {r.w0:.4g}, wc {r.wc:.4g} rad/s, b0 {r.b0:.4g}; summed "
                    f"ITAE {r.itae:.4g}, smallest PM {r.min_phase_margin_deg:.1f} deg, "
                    f"{'feasible' if r.feasible else 'infeasible'}, {r.evaluations} evaluations")
        state = "converged" if self.ok else f"stopped: {self.stopped}"
        if self.infeasible is not None:
            state = "infeasible"
        return "\n".join([f"RobustTuning of {self.controller!r} (altitude, PM >= "
                          f"{self.pm_target_deg:g} deg over {len(self.loads_kg)} loads; "
                          f"{state})", one("default", self.default),
                          one("gradient", self.optimum), one("grid", self.grid)])

    def __getitem__(self, key: str):
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)

    def tuning(self) -> dict:
        """{"z": {"w0", "wc", "b0"}} of the optimum (the ``tuning=`` of ``simulate``); {}
        without one."""
        o = self.optimum
        return {} if o is None else {"z": {"w0": o.w0, "wc": o.wc, "b0": o.b0}}

    def as_dict(self) -> dict:
        """What ``quadadrc tune --robust --json`` prints: the tuning file (``--tuning FILE``,
        ``tuning=``) with the comparison under "robust"; without an optimum, only "robust"
        (the status, the target, the loads and the default tuning: not a tuning file)."""
        robust = {"status": self.status, "stopped": self.stopped,
                  "pm_target_deg": self.pm_target_deg, "loads_kg": list(self.loads_kg),
                  "default": self.default.as_dict()}
        if self.optimum is None or self.grid is None:
            return {"robust": robust}
        return {"format": TUNING_FORMAT, "controller": self.controller,
                "channels": self.tuning(),
                "robust": {"default": robust["default"], "gradient": self.optimum.as_dict(),
                           "grid": self.grid.as_dict(), "status": self.status,
                           "stopped": self.stopped, "pm_target_deg": self.pm_target_deg,
                           "loads_kg": list(self.loads_kg)},
                "vehicle": self.vehicle}


def tune_robust(pm_target: float = 35.0, controller="ladrc", vehicle=None,
                progress=None, max_iter: int = 60,
                max_seconds: float = MAX_SECONDS) -> RobustTuning:
    """Robust altitude tuning over the loads and the release of ``vehicle`` (the paper's, or
    a user's ``VehicleParams`` or vehicle file): :meth:`RobustProblem.build`, then
    :func:`robust_tune` (IPOPT) and :func:`grid_search` of the same budget, as ``quadadrc
    tune --robust`` does. ``progress(line)`` is called before each stage.

    Examples
    --------
    >>> r = tune_robust(pm_target=75.0)      # no tuning of the box has that margin
    >>> r.optimum, r.ok, r["infeasible"].target, sorted(r.as_dict())
    (None, False, 75.0, ['robust'])
    """
    pm_target = checked("pm_target", pm_target, "tune.phase_margin_deg")
    say = progress or (lambda line: None)
    say("building the scenarios (CVODES with sensitivities)")
    prob = RobustProblem.build(pm_target=pm_target, controller=controller, vehicle=vehicle)
    r = robust_tune(prob, max_iter=max_iter, max_seconds=max_seconds, progress=say)
    grid = None
    if r["infeasible"] is None:
        say("the grid search of the same budget")
        grid = grid_search(prob, r["optimum"].evaluations)
    name = controller if isinstance(controller, str) else getattr(controller, "name",
                                                                  type(controller).__name__)
    return RobustTuning(name, float(pm_target), tuple(prob.loads),
                        tuple(lab for lab, _ in prob.scenarios), r["default"], r["optimum"],
                        grid, r["status"], r["stopped"], r["iterations"], r["calls"],
                        r["infeasible"], prob.vehicle)
