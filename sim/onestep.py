"""A one-step integrator for held inputs: Dormand-Prince 5(4) over each hold interval (or
controller sample), with the interval bisected until the embedded error estimate meets
rtol/atol. CVODES is a multistep method, so a zero-order-hold input makes it restart at every
interval (order 1, tiny first step): measured on the 2-core machine, a restart of CasADi's
CVODES costs about 10 us even for a one-state ODE, which alone caps a 10 s run at a 1 kHz hold
at 100x real time. A one-step method has no history to lose at an input jump. It is built as
CasADi Functions from the same right-hand side the CVODES path integrates (the closed loop's
``rhs`` or the plant's), so it can be mapped over the holds and compiled to C in one piece."""

from __future__ import annotations

import casadi as ca

__all__ = ["MAX_HALVINGS", "dopri_step", "interval_solver"]

# An interval of length h is split down to h / 2**MAX_HALVINGS at most (1 ms -> 6e-11 s); a
# step that still misses the tolerance there (a jump of the right-hand side in the state, such
# as a projection switching on) is accepted and counted as "unmet" in the run's statistics.
MAX_HALVINGS = 24

# Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae", Table 2 (RK5(4)7M).
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = ((),
      (1 / 5,),
      (3 / 40, 9 / 40),
      (44 / 45, -56 / 15, 32 / 9),
      (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
      (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
      (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
_B5 = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_B4 = (5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40)


def dopri_step(f: ca.Function, rtol: float, atol: float) -> ca.Function:
    """One Dormand-Prince 5(4) step of ``f(t, x, p) -> xdot`` as an SX Function
    ``(x, k1, p, t, h) -> (x5, k7, err)``, with ``k1 = f(t, x, p)`` given (first same as last:
    ``k7 = f(t + h, x5, p)`` is the next step's ``k1``, so a step costs six evaluations).
    ``err`` is the largest weighted component of the embedded error estimate (weights
    1 / (rtol |x| + atol) at the step start), so a step is good when err <= 1. The max norm
    rather than CVODES' RMS norm: in a 213-state loop the RMS hides an error confined to one
    state (the mass estimate at its projection bound) by a factor sqrt(213).

    Examples
    --------
    >>> import casadi as ca, numpy as np
    >>> x, t, p = ca.SX.sym("x"), ca.SX.sym("t"), ca.SX.sym("p")
    >>> step = dopri_step(ca.Function("f", [t, x, p], [-p * x]), 1e-8, 1e-10)
    >>> x5, k7, err = step(1.0, -2.0, 2.0, 0.0, 0.01)
    >>> bool(abs(float(x5) - np.exp(-0.02)) < 1e-12 and abs(float(k7) + 2 * float(x5)) < 1e-15)
    True
    """
    nx, n_p = f.size1_in(1), f.size1_in(2)
    x, k1, p = ca.SX.sym("x", nx), ca.SX.sym("k1", nx), ca.SX.sym("p", n_p)
    t, h = ca.SX.sym("t"), ca.SX.sym("h")
    # The stage sums over 213 states cost more than the six right-hand sides: the step sizes
    # go into the scalar coefficients, and the last stage's argument is the fifth-order
    # solution itself (row 7 of A is b5), so it is not summed twice.
    k, xi = [k1], x
    for i in range(1, 7):
        xi = x + sum(((a * h) * kj for a, kj in zip(_A[i], k, strict=False) if a != 0.0),
                     ca.SX.zeros(nx))
        k.append(f(t + _C[i] * h, xi, p))
    x5 = xi
    e = sum((((b5 - b4) * h) * kj for b5, b4, kj in zip(_B5, _B4, k, strict=True) if b5 != b4),
            ca.SX.zeros(nx))
    err = _max_abs(e / (rtol * ca.fabs(x) + atol))    # weights at the step start (CVODES)
    return ca.Function("dopri_step", [x, k1, p, t, h], [x5, k[6], err],
                       ["x", "k1", "p", "t", "h"], ["x5", "k7", "err"])


def _max_abs(v: ca.SX) -> ca.SX:
    """max_i |v_i| as a pairwise tree of (a + b + |a - b|) / 2: no libm fmax calls (213 per
    step otherwise, compiled code cannot inline them), exact to rounding, and a NaN anywhere
    gives NaN (fmax would drop it)."""
    terms = [ca.fabs(v[i]) for i in range(v.numel())]
    while len(terms) > 1:
        pairs = [0.5 * (a + b + ca.fabs(a - b))
                 for a, b in zip(terms[::2], terms[1::2], strict=False)]
        terms = pairs + ([terms[-1]] if len(terms) % 2 else [])
    return terms[0]


def _levels(f: ca.Function, rtol: float, atol: float, max_halvings: int, name: str
            ) -> ca.Function:
    """``(x, k1, p, t, h) -> (x_next, k_end, stats)``: one step over h, or (where its error
    is above 1) the two halves recursively; only the branch taken is evaluated (CasADi
    conditionals). ``stats`` = [steps taken (accepted and rejected), steps accepted above the
    tolerance at the smallest size]."""
    step = dopri_step(f, rtol, atol)
    nx, n_p = f.size1_in(1), f.size1_in(2)
    x, k1, y, ky = (ca.MX.sym(n, nx) for n in ("x", "k1", "y", "ky"))
    p, t, hh = ca.MX.sym("p", n_p), ca.MX.sym("t"), ca.MX.sym("h")
    # The deepest level always accepts its step and counts whether it met the tolerance.
    y5, k7, err = step(x, k1, p, t, hh)
    level = ca.Function(f"{name}_L{max_halvings}", [x, k1, p, t, hh],
                        [y5, k7, ca.vertcat(1, err > 1)])
    for depth in range(max_halvings - 1, -1, -1):
        accept = ca.Function(f"{name}_accept{depth}", [x, k1, y, ky, p, t, hh],
                             [y, ky, ca.DM([1, 0])])
        xa, ka, sa = level(x, k1, p, t, hh / 2)
        xb, kb, sb = level(xa, ka, p, t + hh / 2, hh / 2)
        refine = ca.Function(f"{name}_refine{depth}", [x, k1, y, ky, p, t, hh],
                             [xb, kb, sa + sb + ca.DM([1, 0])])
        choose = ca.Function.conditional(f"{name}_choose{depth}", [accept], refine)
        y5, k7, err = step(x, k1, p, t, hh)
        # A NaN error compares false, so the step is kept as it is: the simulator reports the
        # non-finite state as divergence (no pointless bisection down to the deepest level).
        xn, kn, st = choose(err > 1, x, k1, y5, k7, p, t, hh)
        level = ca.Function(f"{name}_L{depth}", [x, k1, p, t, hh], [xn, kn, st])
    return level


def interval_solver(f: ca.Function, h: float, rtol: float, atol: float,
                    max_halvings: int = MAX_HALVINGS, name: str = "hold_interval"
                    ) -> ca.Function:
    """``(x, q) -> (x_next, stats)`` over one interval [t0, t0 + h] with q = [p; t0]:
    ``f(t, x, p)`` integrated by Dormand-Prince 5(4) with first-same-as-last stages, the
    interval bisected recursively where the error estimate is above 1. ``stats`` = [steps
    taken (accepted and rejected), steps accepted above the tolerance at the smallest size].

    Examples
    --------
    >>> import casadi as ca, numpy as np
    >>> x, t, p = ca.SX.sym("x"), ca.SX.sym("t"), ca.SX.sym("p")
    >>> F = interval_solver(ca.Function("f", [t, x, p], [-p * x]), 1.0, 1e-8, 1e-10)
    >>> xn, st = F(1.0, ca.vertcat(5.0, 0.0))
    >>> bool(abs(float(xn) - np.exp(-5.0)) < 1e-7 and float(st[0]) > 1)
    True
    """
    level = _levels(f, rtol, atol, max_halvings, name)
    n_p = f.size1_in(2)
    x, q = ca.MX.sym("x", f.size1_in(1)), ca.MX.sym("q", n_p + 1)
    xn, _, st = level(x, f(q[n_p], x, q[:n_p]), q[:n_p], q[n_p], h)
    return ca.Function(name, [x, q], [xn, st], ["x", "q"], ["x_next", "stats"])
