"""Exact Jacobians of the closed-loop graph (CasADi algorithmic differentiation, no finite
differences). The linearisation tools of quadadrc.analysis build on these."""

from __future__ import annotations

import casadi as ca

__all__ = ["state_jacobian"]


def state_jacobian(cl) -> ca.Function:
    """``A(t, x, p) = d xdot / d x`` of a :class:`~quadadrc.sim.closed_loop.ClosedLoop`.

    Examples
    --------
    >>> from quadadrc import prepare
    >>> cl = prepare(1, "ladrc").closed_loop
    >>> state_jacobian(cl)(0.0, cl.x0, 0).shape
    (24, 24)
    """
    dae = cl.dae
    A = ca.jacobian(dae["ode"], dae["x"])
    return ca.Function("A", [dae["t"], dae["x"], dae["p"]], [A], ["t", "x", "p"], ["A"])
