"""Where each controller holds: the largest real part of the closed-loop poles over a grid of held
attitudes (roll, pitch), for a controller, kinematics and allocation, and the boundary along a
ray of attitudes (the Case-1 direction) where the loop loses stability. Every point is a trim
and an exact-Jacobian linearisation of the graph the simulator integrates (analysis/linear.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim.api import prepare
from ..sim.case_study import STEPS
from ..sim.closed_loop import ClosedLoop
from ..validation import InputError, checked
from .linear import OperatingPoint, loop_matrix, loop_poles, trim

__all__ = ["StabilityMap", "stability_map", "max_real_part", "boundary_along", "CASE1_ATTITUDE",
           "MAP_LIMIT"]

CASE1_ATTITUDE = (math.radians(45.0), math.radians(35.0), math.radians(55.0))  # phi, theta, psi
MAP_LIMIT = math.radians(60.0)      # rad, default half-width of the map in roll and pitch
PITCH_SAFE = math.radians(80.0)     # rad, largest half-width allowed (the singularity is at 90)


def _closed_loop(controller, kinematics, allocation, **overrides):
    """``controller`` as a ClosedLoop: a ClosedLoop is taken as it is (its own kinematics and
    allocation), a name is built with ``kinematics``, ``allocation`` and ``overrides``."""
    if isinstance(controller, ClosedLoop):
        if overrides:
            raise InputError("overrides need a controller name, not a ClosedLoop: "
                             + ", ".join(sorted(overrides)))
        return controller
    if kinematics is not None:          # None: the vehicle's own (the paper's: "paper")
        overrides["kinematics"] = kinematics
    return prepare(STEPS, controller, allocation=allocation, **overrides).closed_loop


def _held(cl, phi: float, theta: float, psi: float, z: float, near=None):
    """(largest real part of the poles [1/s] or NaN where the attitude has no equilibrium
    within the rotor limits, the trim)."""
    tr = trim(cl, OperatingPoint("map", z, phi, theta, psi), near=near)
    if not tr.admissible:
        return math.nan, None
    lp = loop_poles(cl, loop_matrix(cl, tr), tr.kept)
    if not lp.stable and lp.max_real < 0.0:     # a growing parameter mode: report it
        return lp.parameter_max_real, tr
    return lp.max_real, tr


def max_real_part(cl, phi: float, theta: float, psi: float = 0.0, z: float = 6.0) -> float:
    """Largest real part of the poles of closed loop ``cl`` held at (phi, theta, psi, z)
    [1/s]; NaN where the attitude has no equilibrium within the rotor limits.

    Parameters
    ----------
    cl : ClosedLoop
    phi, theta, psi : float
        Held attitude [rad].
    z : float
        Held altitude [m].

    Returns
    -------
    float

    Examples
    --------
    >>> cl = _closed_loop("ladrc", "rigid-body", "paper")
    >>> max_real_part(cl, 0.0, 0.0) < 0 < max_real_part(cl, *CASE1_ATTITUDE)
    True
    """
    return _held(cl, phi, theta, psi, z)[0]


@dataclass(frozen=True)
class StabilityMap:
    """Largest real part of the closed-loop poles over held attitudes.

    ``max_real[i, j]`` belongs to ``theta[i]``, ``phi[j]`` (rad); NaN marks an attitude
    with no equilibrium within the rotor limits (the lifts that hold it exceed ``lift_max``).
    Yaw is held at ``psi``: neither model's attitude dynamics depend on it.
    """

    controller: str
    kinematics: str
    allocation: str
    phi: np.ndarray
    theta: np.ndarray
    psi: float
    max_real: np.ndarray

    @property
    def admissible(self) -> np.ndarray:
        return np.isfinite(self.max_real)

    @property
    def stable(self) -> np.ndarray:
        return self.admissible & (self.max_real < 0.0)

    @property
    def stable_fraction(self) -> float:
        """Share of the admissible attitudes where the loop is stable."""
        return float(self.stable.sum() / max(self.admissible.sum(), 1))

    def stable_square(self) -> float | None:
        """The largest half-width r [rad] such that every admissible grid attitude with
        max(|phi|, |theta|) <= r is stable; None when no grid attitude is unstable."""
        P, T = np.meshgrid(self.phi, self.theta)
        r = np.maximum(np.abs(P), np.abs(T))
        bad = self.admissible & ~self.stable
        if not bad.any():
            return None
        first = r[bad].min()
        inside = r[r < first]
        return float(inside.max()) if inside.size else 0.0

    def as_dict(self) -> dict:
        sq = self.stable_square()
        return {"controller": self.controller, "kinematics": self.kinematics,
                "allocation": self.allocation, "psi": self.psi,
                "phi_deg": np.degrees(self.phi).tolist(),
                "theta_deg": np.degrees(self.theta).tolist(),
                "max_real_part": [[None if not math.isfinite(v) else float(v) for v in row]
                                  for row in self.max_real],
                "stable_fraction": self.stable_fraction,
                "stable_square_deg": None if sq is None else math.degrees(sq),
                "units": {"max_real_part": "1/s", "phi_deg": "deg", "theta_deg": "deg"}}


def stability_map(controller: str | ClosedLoop = "ladrc", kinematics: str | None = None,
                  allocation: str = "paper", limit: float = MAP_LIMIT, n: int = 25,
                  psi: float = 0.0, z: float = 6.0, **overrides) -> StabilityMap:
    """:class:`StabilityMap` on an ``n`` x ``n`` grid of (phi, theta) in [-limit, limit]^2.

    ``controller`` is a name (built with ``kinematics``, default the vehicle's, ``allocation``
    and ``overrides``) or a :class:`~quadadrc.sim.closed_loop.ClosedLoop`. One closed loop is
    built; each grid point is a trim and a linearisation of it.

    Examples
    --------
    >>> m = stability_map("ladrc", "rigid-body", "decoupled", n=3)
    >>> bool(m.stable[1, 1])      # hover
    True
    """
    checked("limit", limit, "map_limit")
    n = int(checked("n", n, "map_points"))     # a whole range: checked() gives an int
    cl = _closed_loop(controller, kinematics, allocation, **overrides)
    phis = np.linspace(-limit, limit, int(n))
    thetas = np.linspace(-limit, limit, int(n))
    M = np.full((len(thetas), len(phis)), np.nan)
    # Each row outwards from its middle, every trim started from its neighbour's equilibrium
    # (one or two Newton steps instead of a search from the controller's initial state).
    mid = len(phis) // 2
    for i, th in enumerate(thetas):
        M[i, mid], centre = _held(cl, phis[mid], th, psi, z)
        for order in (range(mid + 1, len(phis)), range(mid - 1, -1, -1)):
            near = centre
            for j in order:
                M[i, j], tr = _held(cl, phis[j], th, psi, z, near)
                near = tr or near
    return StabilityMap(cl.controller.name, cl.vehicle.kinematics, cl.controller.allocation,
                        phis, thetas, psi, M)


def boundary_along(controller: str | ClosedLoop = "ladrc", kinematics: str = "rigid-body",
                   allocation: str = "paper", direction=CASE1_ATTITUDE, s_max: float = 1.5,
                   iters: int = 30, **overrides) -> float | None:
    """The smallest scale s at which the loop held at s x ``direction`` (phi, theta, psi) is
    unstable: scanned in steps of 0.05 up to ``s_max`` (or the last admissible scale), then
    bisected. None when it is stable at every admissible scale scanned. ``controller`` as in
    :func:`stability_map`.

    Examples
    --------
    >>> s = boundary_along("ladrc", "rigid-body", "paper")
    >>> 0.5 < s < 1.0
    True
    """
    cl = _closed_loop(controller, kinematics, allocation, **overrides)
    ph, th, ps = direction

    def alpha(s: float) -> float:
        return max_real_part(cl, s * ph, s * th, s * ps)

    prev = 0.0
    for s in np.arange(0.05, s_max + 1e-9, 0.05):
        a = alpha(float(s))
        if not math.isfinite(a):
            return None                  # the rotors cannot hold this scale or beyond
        if a >= 0.0:
            lo, hi = prev, float(s)
            for _ in range(iters):
                mid = 0.5 * (lo + hi)
                am = alpha(mid)
                if not math.isfinite(am):    # between two held scales: cannot happen
                    raise RuntimeError(f"no equilibrium found at {mid:g} x the direction, "
                                       f"between the held scales {lo:g} and {hi:g}")
                lo, hi = (mid, hi) if am < 0.0 else (lo, mid)
            return 0.5 * (lo + hi)
        prev = float(s)
    return None
