"""The closed loop's equilibria: operating points (a steady attitude and altitude) and the
trim that finds the state at rest there by Gauss-Newton on the exact CasADi Jacobian of the
graph the simulator integrates. The hover case starts from it (sim/api.py) and the linear
analysis linearises at it (analysis/linear.py)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..controllers.base import parameter_states
from ..model.dynamics import OUTPUT_NAMES, PITCH_LIMIT, plant_function
from ..model.params import check_range
from ..validation import InputError, check_types, checked, number
from .closed_loop import N_DIST, initial_controller_state
from .stepping import FunctionBuffers, numpy_call

__all__ = ["FREE_STATES", "OperatingPoint", "OPERATING_POINTS", "operating_point",
           "ADMISSIBLE_RESIDUAL", "Trim", "trim", "hold_lift", "no_equilibrium_reason",
           "parameter_state_indices"]

# States that never feed back into the controlled outputs (horizontal position and velocity):
# a tilted attitude accelerates them for ever, so they are left out of the trim and the model.
FREE_STATES = ("x", "y", "vx", "vy")


# The angles of an operating point: field (radians), keyword in degrees, what it is called.
# (The degrees' bounds are the fields' own; the pitch's singularity is checked in radians,
# its message giving degrees too.)
# (field, degree keyword, what, bound in degrees; None: the pitch's, open at the singularity)
_ANGLES: tuple[tuple[str, str, str, float | None], ...] = (
    ("phi", "roll_deg", "roll", 90.0), ("theta", "pitch_deg", "pitch", None),
    ("psi", "yaw_deg", "yaw", 180.0))


@dataclass(frozen=True, init=False)
class OperatingPoint:
    """A steady attitude and altitude to trim and linearise at (SI units, radians inside).

    Each angle is given in radians (``phi``, ``theta``, ``psi``) or in degrees by keyword
    (``roll_deg``, ``pitch_deg``, ``yaw_deg``, converted on construction; one angle given both
    ways is an ``InputError``, a ``ValueError``). The fields stay in radians.

    Parameters
    ----------
    name : str
        What reports call it (default ``"custom"``, as the CLI's ``--op custom``).
    z : float
        Altitude [m].
    phi, theta, psi : float, optional
        Roll, pitch, yaw [rad] (0 when neither these nor the degrees are given).
    load_mass : float, optional
        Load [kg]; None keeps the vehicle's.
    roll_deg, pitch_deg, yaw_deg : float, optional
        The same angles in degrees (keyword only).

    Examples
    --------
    >>> operating_point("hover").z
    6.0
    >>> op = OperatingPoint(roll_deg=20, pitch_deg=-10)
    >>> op.name, round(op.phi, 6), op == OperatingPoint(phi=math.radians(20),
    ...                                                 theta=math.radians(-10))
    ('custom', 0.349066, True)
    """

    name: str
    z: float                      # m
    phi: float                    # rad
    theta: float                  # rad
    psi: float                    # rad
    load_mass: float | None       # kg; None keeps the vehicle's

    def __init__(self, name: str = "custom", z: float = 6.0, phi: float | None = None,
                 theta: float | None = None, psi: float | None = None,
                 load_mass: float | None = None, *, roll_deg: float | None = None,
                 pitch_deg: float | None = None, yaw_deg: float | None = None) -> None:
        given = {"phi": phi, "theta": theta, "psi": psi}
        degrees = {"roll_deg": roll_deg, "pitch_deg": pitch_deg, "yaw_deg": yaw_deg}
        angles = {}
        for field_, kw, what, bound in _ANGLES:
            rad, deg = given[field_], degrees[kw]
            if rad is not None and deg is not None:
                raise InputError(f"op.{field_} and op.{kw} are both given: the {what} angle "
                                 f"once, in radians ({field_}=) or in degrees ({kw}=)")
            if deg is not None:
                if bound is None:        # open at the Euler-angle singularity (+-90 deg)
                    lim = math.degrees(PITCH_LIMIT)
                    deg = number(f"op.{kw}", deg, unit="deg")
                    if abs(deg) >= lim:
                        raise InputError(f"op.{kw} = {deg:g} deg is at or past the Euler-angle "
                                         f"singularity; allowed range (-{lim:g}, {lim:g}) deg")
                    angles[field_] = math.radians(deg)
                else:
                    angles[field_] = math.radians(number(f"op.{kw}", deg, -bound, bound,
                                                         unit="deg"))
            else:
                angles[field_] = 0.0 if rad is None else rad
        for k, v in (("name", name), ("z", z), *angles.items(), ("load_mass", load_mass)):
            object.__setattr__(self, k, v)
        self.__post_init__()

    def __post_init__(self) -> None:
        check_types(self, "op.")
        checked("op.z", self.z)
        check_range("op.phi", self.phi, -math.pi / 2, math.pi / 2)
        theta = check_range("op.theta", self.theta)
        if abs(theta) >= PITCH_LIMIT:
            raise InputError(
                f"op.theta = {theta:g} rad ({math.degrees(theta):g} deg) is at the Euler-angle "
                f"singularity (theta = +-90 deg); allowed range (-{PITCH_LIMIT:.4f}, "
                f"{PITCH_LIMIT:.4f}) rad, i.e. |theta| < {math.degrees(PITCH_LIMIT):g} deg")
        check_range("op.psi", self.psi, -math.pi, math.pi)
        if self.load_mass is not None:       # the vehicle's max_load bounds it when it is used
            number("op.load_mass", self.load_mass, 0.0, None, unit="kg")

    @classmethod
    def from_degrees(cls, name: str = "custom", z: float = 6.0, roll_deg: float = 0.0,
                     pitch_deg: float = 0.0, yaw_deg: float = 0.0,
                     load_mass: float | None = None) -> "OperatingPoint":
        """The operating point with its attitude in degrees (what the CLI's ``--altitude``,
        ``--roll-deg``, ``--pitch-deg``, ``--yaw-deg`` give).

        Examples
        --------
        >>> OperatingPoint.from_degrees("tilt", 5.0, roll_deg=30).phi == math.radians(30)
        True
        """
        return cls(name, z, load_mass=load_mass, roll_deg=roll_deg, pitch_deg=pitch_deg,
                   yaw_deg=yaw_deg)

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
        raise InputError(f"op = {op!r} is not known; allowed: " + ", ".join(OPERATING_POINTS)
                         + " (or an OperatingPoint)") from None


def parameter_state_indices(cl) -> tuple[int, ...]:
    """Positions in ``cl.state_names`` of the parameter states its controller declares
    (``parameter_states()``: network weights, adapted gains; none without the method), which
    the trim holds first and the linear analysis sets aside (their modes are neutral).

    Examples
    --------
    >>> from quadadrc import prepare
    >>> cl = prepare(1, "bp-aladrc").closed_loop
    >>> idx = parameter_state_indices(cl)
    >>> len(idx), cl.state_names[idx[0]]
    (152, 'w0_z')
    >>> parameter_state_indices(prepare(1, "ladrc").closed_loop)
    ()
    """
    declared = parameter_states(cl.controller)
    if not declared:
        return ()
    own = {n: cl.n_plant + k for k, n in enumerate(cl.state_names[cl.n_plant:])}
    return tuple(sorted(own[n] for n in declared))


# A trim counts as an equilibrium within the rotor limits when its residual is below this
# (the Gauss-Newton reaches ~1e-13 where one exists) and every commanded lift is inside
# (0, lift_max) (a saturated rotor cannot hold the attitude: no equilibrium there).
ADMISSIBLE_RESIDUAL = 1e-8


@dataclass(frozen=True)
class Trim:
    x: np.ndarray            # full closed-loop state at the trim
    ref: np.ndarray          # 4 x 3 references (value, rate, acceleration)
    kept: tuple[int, ...]    # indices of the states in the linear model
    residual: float          # max |xdot| over the kept states at the trim
    lifts: np.ndarray | None = None   # N, commanded (unsaturated) lifts at the trim
    lift_max: float = math.inf        # N, the vehicle's rotor limit

    @property
    def admissible(self) -> bool:
        """An equilibrium exists here with every rotor strictly inside its limits."""
        return bool(self.residual <= ADMISSIBLE_RESIDUAL and self.lifts is not None
                    and np.all(self.lifts > 0.0) and np.all(self.lifts < self.lift_max))


@dataclass
class TrimCache:
    """The trim's Functions of one structure (theta an input): built once, every operating
    point and every scenario of the structure reuses them."""

    newton: tuple | None = None        # _newton's (F, kept, pinned, unknown, held)


def _newton(cl):
    """The trim's Gauss-Newton data of closed loop ``cl``, built once (every operating point
    of a map reuses it): ``(F, kept, pinned, unknown, held)`` with
    ``F[all_unknowns](x, ref) -> (residual over the kept states, its Jacobian in the free
    unknowns, commanded lifts)``; ``held`` are the positions in ``unknown`` of the parameter
    states (network weights, adapted gains), which ``F[False]`` keeps fixed."""
    cache = cl.graph.cache.owned(TrimCache)
    if cache.newton is None:
        g = cl.graph
        names = cl.state_names
        free = [names.index(n) for n in FREE_STATES]
        pinned = [names.index(n) for n in OUTPUT_NAMES]
        kept = tuple(i for i in range(len(names)) if i not in free)
        unknown = [i for i in kept if i not in pinned]
        par = set(parameter_state_indices(cl))
        held = [k for k, i in enumerate(unknown) if i in par]
        xs = ca.SX.sym("x", cl.n_states)
        ref = ca.SX.sym("ref", 4, 3)
        th = ca.SX.sym("theta", g.n_theta)
        xdot, _, _, lifts = g.core(0.0, xs, ca.DM.zeros(N_DIST), ref, ca.DM.zeros(4),
                                   ca.DM.ones(4), th)
        r = xdot[list(kept)]
        J = ca.jacobian(r, xs)
        fast = [unknown[k] for k in range(len(unknown)) if k not in set(held)]
        F = {flag: ca.Function("trim_newton", [xs, ref, th], [r, J[:, cols], lifts])
             for flag, cols in ((True, unknown), (False, fast))}
        cache.newton = (F, kept, pinned, unknown, held)
    return cache.newton


def _newton_solve(cl, x0: np.ndarray, ref: np.ndarray, tol: float, max_iter: int,
                  all_unknowns: bool):
    """Gauss-Newton from ``x0`` with the outputs pinned at ``ref[:, 0]``: (x, residual, lifts).

    ``all_unknowns=False`` holds the parameter states (network weights, adapted gains): at an
    equilibrium their laws are at rest anyway (zero errors and innovation), and the
    least-squares steps are then over ~60 unknowns instead of ~200 for bp-aladrc.
    """
    Fs, _, _, unknown, held = _newton(cl)
    F = Fs[all_unknowns or not held]
    hs = set(held)
    idx = unknown if all_unknowns else [i for k, i in enumerate(unknown) if k not in hs]
    x = x0.copy()
    best, stalled = (math.inf, x.copy(), np.full(4, np.nan)), 0
    for _ in range(max_iter):
        res, J, lifts = numpy_call(F, {0: x, 1: ref, 2: cl.theta}, [0, 1, 2],
                                   cl.graph.cache.owned(FunctionBuffers))
        r = float(np.abs(res).max()) if np.all(np.isfinite(res)) else math.inf
        if not math.isfinite(r):
            break
        # Stop at the tolerance, or after ten iterations that did not halve the best residual:
        # round-off (about 1e-13 relative to the observer terms w0^3 e) or no equilibrium
        # nearby. (Saturated lifts can hold the residual on a plateau for a few iterations.)
        stalled = stalled + 1 if r >= 0.5 * best[0] else 0
        if r < best[0]:
            best = (r, x.copy(), lifts.ravel())
        if r <= tol or stalled >= 10:
            break
        x[idx] += np.linalg.lstsq(J, -res.ravel(), rcond=None)[0]
    r, x, lifts = best
    return x, r, lifts


def trim(cl, op: OperatingPoint, tol: float = 1e-12, max_iter: int = 50,
         near: Trim | None = None) -> Trim:
    """Find the equilibrium of the closed loop at ``op`` and check it.

    The outputs are pinned at ``op`` and the other kept states solve xdot = 0 by Gauss-Newton
    with minimum-norm steps (``lstsq``) on the exact CasADi Jacobian. The equilibrium
    equations are redundant (an observer's z2' = z3 + b0 u holds for any z3 at rest) and an
    adaptive controller has a manifold of equilibria; minimum-norm steps from the controller's
    own initial state pick the equilibrium nearest to it (``near``: the equilibrium of a
    neighbouring operating point is tried first, moved to ``op``). Where that start sends
    the lifts into saturation (the Jacobian then loses the rows that would bring them back),
    the attitude is reached by continuation from hover in eighth steps, each from the last
    equilibrium. The parameter states (network weights, adapted gains) are held first and
    freed only if no equilibrium is found with them held. The residual and the commanded
    lifts are returned, not assumed (``Trim.admissible``). Works for both kinematics: at rest
    body and Euler rates are zero.
    """
    _, kept, pinned, _, held = _newton(cl)

    def start(outputs):
        xp0 = np.zeros(cl.n_plant)
        xp0[pinned] = outputs
        return np.concatenate([xp0, initial_controller_state(cl.controller, outputs)])

    def ref_of(outputs):
        ref = np.zeros((4, 3))
        ref[:, 0] = outputs
        return ref

    target = op.outputs()
    hover = target * np.array([1.0, 0.0, 0.0, 0.0])
    if hold_lift(cl.vehicle, op.phi, op.theta) >= cl.vehicle.lift_max:
        # At rest every moment vanishes and the lift balances gravity along body z, so all
        # four rotors would need m g / (4 cos(phi) cos(theta)): no equilibrium to search for.
        return Trim(x=start(target), ref=ref_of(target), kept=kept, residual=math.inf,
                    lifts=np.full(4, hold_lift(cl.vehicle, op.phi, op.theta)),
                    lift_max=cl.vehicle.lift_max)

    def continuation(all_unknowns):
        xc, prev = start(hover), hover
        for s in np.linspace(0.0, 1.0, 9):
            outs = hover + s * (target - hover)
            # Move the pinned outputs and, with them, the controller states the way its own
            # initial state moves (an observer's z1 follows its output), so the last
            # equilibrium's lifts stay interior and the step does not start saturated.
            xc = xc + start(outs) - start(prev)
            xc, r, lf = _newton_solve(cl, xc, ref_of(outs), tol, max_iter, all_unknowns)
            prev = outs
            if r > ADMISSIBLE_RESIDUAL:
                return xc, math.inf, lf      # stuck short of the target attitude
        return xc, r, lf

    def attempts(all_unknowns):
        if near is not None:      # the neighbour's equilibrium, moved like the continuation
            yield _newton_solve(cl, near.x + start(target) - start(near.ref[:, 0]),
                                ref_of(target), tol, max_iter, all_unknowns)
        yield _newton_solve(cl, start(target), ref_of(target), tol, max_iter, all_unknowns)
        yield continuation(all_unknowns)

    best = None
    for all_unknowns in ((False, True) if held else (False,)):
        for best in attempts(all_unknowns):
            if best[1] <= ADMISSIBLE_RESIDUAL:
                break
        assert best is not None           # attempts() always yields (at least twice)
        if best[1] <= ADMISSIBLE_RESIDUAL:
            break
    assert best is not None               # the loop above runs at least once
    x, resid, lifts = best
    return Trim(x=x, ref=ref_of(target), kept=kept, residual=resid, lifts=lifts,
                lift_max=cl.vehicle.lift_max)


@functools.lru_cache(maxsize=32)
def _plant(vehicle) -> ca.Function:
    return plant_function(vehicle)


def hold_lift(vehicle, phi: float, theta: float) -> float:
    """Lift per rotor [N] that holds an attitude at rest, from the plant's vertical
    acceleration (affine in equal lifts); m g / (4 cos(phi) cos(theta)) in both kinematics,
    since at rest the moments vanish. ``inf`` where no lift can (cos(phi) cos(theta) <= 0).

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> round(hold_lift(VehicleParams(), 0.0, 0.0), 6)      # m g / 4
    19.6
    """
    x = np.zeros(12)
    x[3], x[4] = phi, theta
    az = [float(_plant(vehicle)(0.0, x, np.full(4, L), np.zeros(4))[8]) for L in (0.0, 1.0)]
    slope = az[1] - az[0]
    return -az[0] / slope if slope > 1e-12 else math.inf


def no_equilibrium_reason(cl, op: OperatingPoint, tr: Trim) -> str:
    """Why ``tr`` is no admissible equilibrium of ``cl`` at ``op``, in one sentence (what a
    user who asked for that operating point is told)."""
    v = cl.vehicle
    need = hold_lift(v, op.phi, op.theta)
    if need < v.lift_max and tr.lifts is not None and np.all(tr.lifts > 0) and \
            np.all(tr.lifts < v.lift_max):
        # The rotors could hold the attitude: the closed loop has no rest point with its
        # outputs there (a law without integral action on a wrong mass settles elsewhere).
        return (f"op {op.name!r} (roll {math.degrees(op.phi):g} deg, pitch "
                f"{math.degrees(op.theta):g} deg): the closed loop of {cl.controller.name} "
                f"has no equilibrium with its outputs there (trim residual "
                f"{tr.residual:.1e} after Gauss-Newton and continuation, its lifts "
                f"{float(np.max(tr.lifts)):.1f} N within (0, {v.lift_max:g}) N): it settles "
                "with a steady-state error")
    what = (f"{need:.1f} N per rotor" if need < 100 * v.lift_max else
            f"more lift than any rotor gives (cos(phi) cos(theta) = "
            f"{math.cos(op.phi) * math.cos(op.theta):.2g})")
    return (f"op {op.name!r} (roll {math.degrees(op.phi):g} deg, pitch "
            f"{math.degrees(op.theta):g} deg) has no equilibrium within the rotor limits: "
            f"holding it needs {what}, allowed (0, {v.lift_max:g}) N (trim residual "
            f"{tr.residual:.1e})")
