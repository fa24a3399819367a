"""The BP network of Section 4.3 (Eqs. 30-35) that retunes the LESO gains online, with the
training rule the paper leaves out: continuous-time gradient descent on the observer's
innovation, with forward sensitivities of the LESO (docs/controllers.md, "BP network")."""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["N_IN", "N_HIDDEN", "N_OUT", "n_weights", "forward", "tansig", "init_weights",
           "sensitivity_rhs", "weight_rhs"]

N_IN = 3       # [e2, e2', bias] (Eq. 30 and the text below Eq. 34)
N_HIDDEN = 6   # tansig hidden units (Eq. 31)
N_OUT = 3      # one output per LESO gain beta1..beta3 (Eq. 34)


def n_weights() -> int:
    return N_HIDDEN * N_IN + N_OUT * N_HIDDEN


def _unpack(w):
    W1 = ca.reshape(w[:N_HIDDEN * N_IN], N_HIDDEN, N_IN)
    W2 = ca.reshape(w[N_HIDDEN * N_IN:], N_OUT, N_HIDDEN)
    return W1, W2


def forward(w, v):
    """Network outputs O in (-1, 1)^3 for weights ``w`` and input ``v`` = [e2, e2', 1] (scaled).

    tansig(k) = 2 / (1 + exp(-2k)) - 1 (Eq. 32, equal to tanh k) on both layers (Eq. 34).
    """
    W1, W2 = _unpack(w)
    H = tansig(ca.mtimes(W1, v))
    return tansig(ca.mtimes(W2, H))


# |k| beyond which tansig is +-1 in double precision (1 - tanh(20) = 8.5e-18 < eps/2).
_TANSIG_CLIP = 20.0


def tansig(k):
    """Eq. 32 as printed. Equal to tanh(k) to rounding (|difference| < 3e-16), and cheaper to
    evaluate: one exp instead of libm's tanh (expm1 and a division), which was 45 % of a
    compiled bp-aladrc hold step (perf, 36 tansig per right-hand side).

    The argument is clipped to +-20, where the value is already +-1 to rounding: unclipped,
    exp(-2k) overflows for k < -355 and the derivative 4 e^(-2k) / (1 + e^(-2k))^2 the weight
    law uses becomes inf/inf = NaN (seen when a tumbling vehicle drives the network's inputs
    far out)."""
    k = ca.fmin(ca.fmax(k, -_TANSIG_CLIP), _TANSIG_CLIP)
    return 2 / (1 + ca.exp(-2 * k)) - 1


def init_weights(rng: np.random.Generator) -> np.ndarray:
    """Hidden weights ~ N(0, 1/N_IN) from ``rng``; output weights zero, so that the network
    starts at the nominal gains (and stays there with a zero learning rate)."""
    W1 = rng.normal(0.0, 1.0 / np.sqrt(N_IN), (N_HIDDEN, N_IN))
    W2 = np.zeros((N_OUT, N_HIDDEN))
    return np.concatenate([W1.ravel(order="F"), W2.ravel(order="F")])


def sensitivity_rhs(S, beta, innovation):
    """Forward sensitivities S_k = d zhat / d beta_k of a LESO with frozen gains (3 x 3, column k).

    From zhat' = A(beta) zhat + ..., with A = [[-b1, 1, 0], [-b2, 0, 1], [-b3, 0, 0]] and the
    term beta_k * innovation in row k: S_k' = A(beta) S_k + e_k * innovation. The plant output
    and the control are treated as given (their dependence on beta is neglected).
    """
    A = ca.vertcat(ca.horzcat(-beta[0], 1, 0), ca.horzcat(-beta[1], 0, 1),
                   ca.horzcat(-beta[2], 0, 0))
    return ca.mtimes(A, S) + ca.diag(ca.SX.ones(3)) * innovation


def weight_rhs(w, v, S, innovation, beta0, delta, eta, lam, scale):
    """w' = -eta dJ/dw for J = 1/2 (innovation/scale)^2 + lam/2 |O|^2.

    dJ/dbeta_k = -(innovation / scale^2) S[0, k] (from the sensitivities, held fixed), and
    beta_k = beta0_k (1 + delta O_k); the rest of the chain rule is CasADi's exact gradient.
    """
    out = forward(w, v)
    dJ_dbeta = -(innovation / scale ** 2) * S[0, :].T   # held fixed: no w inside
    surrogate = ca.dot(dJ_dbeta, beta0 * (1 + delta * out)) + 0.5 * lam * ca.sumsqr(out)
    return -eta * ca.gradient(surrogate, w)
