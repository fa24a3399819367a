"""Reference signals with their first two derivatives, as CasADi expressions of time.

LADRC uses r, r' and r'' (feed-forward of Eq. 20), so every reference carries them exactly."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import casadi as ca

from ..model.dynamics import CHANNELS
from ..model.params import check_range

__all__ = ["Step", "SmoothStep", "ReferenceSet"]


def _evaluate(signal, t: float) -> tuple[float, float, float]:
    """Numeric r, r', r'' at time t, from the same expression the closed loop uses."""
    ts = ca.SX.sym("t")
    f = ca.Function("r", [ts], list(signal.expr(ts)))
    # f has the three outputs of signal.expr (r, r', r''); the stubs type a call as one value
    return cast(tuple[float, float, float], tuple(float(v) for v in f(t)))


@dataclass(frozen=True)
class Step:
    """Step from ``initial`` to ``value`` at ``t0`` [SI units, rad for angles].

    Derivatives are zero (a step has no finite derivative; the paper's Case 1 uses steps).

    Examples
    --------
    >>> Step(6.0).evaluate(1.0)
    (6.0, 0.0, 0.0)
    """

    value: float
    t0: float = 0.0
    initial: float = 0.0

    def __post_init__(self) -> None:
        check_range("step value", self.value)
        check_range("step t0", self.t0, 0.0, None)

    def expr(self, t):
        if self.t0 <= 0.0:
            return ca.SX(self.value), ca.SX(0.0), ca.SX(0.0)
        return ca.if_else(t >= self.t0, self.value, self.initial), ca.SX(0.0), ca.SX(0.0)

    def evaluate(self, t: float) -> tuple[float, float, float]:
        return _evaluate(self, t)


@dataclass(frozen=True)
class SmoothStep:
    """Quintic transition from ``initial`` to ``value`` over [t0, t0 + duration].

    r, r' and r'' are continuous (r'' is C0), so the feed-forward of Eq. 20 is exact.

    Examples
    --------
    >>> SmoothStep(6.0, t0=0.0, duration=2.0).evaluate(1.0)[0]
    3.0
    """

    value: float
    t0: float = 0.0
    duration: float = 1.0
    initial: float = 0.0

    def __post_init__(self) -> None:
        check_range("smooth step value", self.value)
        check_range("smooth step t0", self.t0, 0.0, None)
        check_range("smooth step duration", self.duration, 0.0, None, lo_open=True)

    def expr(self, t):
        T, a = self.duration, self.value - self.initial
        s = ca.fmin(ca.fmax((t - self.t0) / T, 0.0), 1.0)
        inside = ca.logic_and(t > self.t0, t < self.t0 + T)
        r = self.initial + a * s ** 3 * (10 - 15 * s + 6 * s ** 2)
        rd = ca.if_else(inside, a / T * 30 * s ** 2 * (1 - s) ** 2, 0.0)
        rdd = ca.if_else(inside, a / T ** 2 * 60 * s * (1 - s) * (1 - 2 * s), 0.0)
        return r, rd, rdd

    def evaluate(self, t: float) -> tuple[float, float, float]:
        return _evaluate(self, t)


@dataclass(frozen=True)
class ReferenceSet:
    """References of the four controlled channels (z [m], phi, theta, psi [rad])."""

    z: Step | SmoothStep
    phi: Step | SmoothStep
    theta: Step | SmoothStep
    psi: Step | SmoothStep

    def expr(self, t) -> ca.SX:
        """4x3 matrix: rows z, phi, theta, psi; columns r, r', r''."""
        rows = [ca.horzcat(*getattr(self, ch).expr(t)) for ch in CHANNELS]
        return ca.vertcat(*rows)

    def final_values(self) -> dict[str, float]:
        return {ch: float(getattr(self, ch).value) for ch in CHANNELS}

    def initial_values(self) -> dict[str, float]:
        return {ch: float(getattr(self, ch).initial) for ch in CHANNELS}

    @staticmethod
    def case1() -> "ReferenceSet":
        """Case Study 1: z_d = 6 m, phi_d = 45 deg, theta_d = 35 deg, psi_d = 55 deg, steps."""
        return ReferenceSet(z=Step(6.0), phi=Step(math.radians(45.0)),
                            theta=Step(math.radians(35.0)), psi=Step(math.radians(55.0)))
