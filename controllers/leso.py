"""Third-order linear extended state observer (LESO), paper Eqs. 16-19."""

from __future__ import annotations

import casadi as ca

__all__ = ["leso_rhs"]


def leso_rhs(zhat, y, u, b0, beta):
    """LESO dynamics for one channel.

    z1' = z2 + beta1 (y - z1),  z2' = z3 + beta2 (y - z1) + b0 u,  z3' = beta3 (y - z1).
    ``beta`` may be symbolic (an adaptive observer retunes it online).

    Examples
    --------
    >>> import casadi as ca
    >>> z = ca.SX.sym("z", 3)
    >>> leso_rhs(z, 0.0, 0.0, 1.0, [3.0, 3.0, 1.0]).shape
    (3, 1)
    """
    e = y - zhat[0]
    return ca.vertcat(zhat[1] + beta[0] * e,
                      zhat[2] + beta[1] * e + b0 * u,
                      beta[2] * e)

