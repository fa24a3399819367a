"""Independent derivation of the suspended payload from Lagrange's equations, in SymPy.

The second path for ``model/payload.py``, which eliminates the cable constraint in Newton's
form and writes the tension in closed form. Here nothing of that is used: the generalised
coordinates are the vehicle's position r = (x, y, z) and the cable angles (alpha, beta); the
payload sits at r + l e(alpha, beta) with

    e(alpha, beta) = (sin(beta) cos(alpha), -sin(alpha), -cos(alpha) cos(beta)),

the Lagrangian is

    L = m_v |r'|^2 / 2 + m_p |r' + l e'|^2 / 2 - m_v g z - m_p g (z + l e_z),

and the force F on the vehicle other than gravity and the cable (lift, drag, ...) is the
generalised force on r (its virtual work is F . dr). The Euler-Lagrange equations
d/dt dL/dq' - dL/dq = Q are linear in the accelerations, M(q) q'' = f(q, q', F), and are solved
numerically at each sample. The tests compare the accelerations with the CasADi model on random
states, and the energy of this Lagrangian is the conserved quantity the energy test checks.
The rotation of the vehicle does not enter: the hook is at its centre of mass.

Examples
--------
>>> import numpy as np
>>> f = derive()
>>> acc = f(np.zeros(2), np.zeros(2), np.array([0.0, 0.0, 9.0 * 9.81]), 8.0, 1.0, 1.0, 9.81)
>>> bool(np.allclose(acc, 0.0))            # hover: (m_v + m_p) g balances gravity
True
"""

from __future__ import annotations

from functools import lru_cache
from typing import Callable

import numpy as np
import sympy as sp

__all__ = ["derive", "energy"]


def _symbols():
    t = sp.Symbol("t")
    x, y, z, al, be = (sp.Function(n)(t) for n in ("x", "y", "z", "alpha", "beta"))
    mv, mp, ell, g = sp.symbols("m_v m_p l g", positive=True)
    F = sp.Matrix(sp.symbols("F_x F_y F_z"))
    return t, (x, y, z, al, be), mv, mp, ell, g, F


def _cable(al, be):
    return sp.Matrix([sp.sin(be) * sp.cos(al), -sp.sin(al), -sp.cos(al) * sp.cos(be)])


@lru_cache(maxsize=1)
def derive() -> Callable:
    """A numeric function ``(angles (2,), rates (2,), F (3,), m_v, m_p, l, g) ->`` the
    accelerations (x'', y'', z'', alpha'', beta'') of the vehicle and the cable angles, from
    the Euler-Lagrange equations of the two-body system."""
    t, q, mv, mp, ell, g, F = _symbols()
    r = sp.Matrix(q[:3])
    pos_p = r + ell * _cable(q[3], q[4])
    v_v, v_p = r.diff(t), pos_p.diff(t)
    lag = (mv * v_v.dot(v_v) + mp * v_p.dot(v_p)) / 2 - mv * g * q[2] - mp * g * pos_p[2]
    Q = list(F) + [0, 0]
    eqs = [sp.diff(lag.diff(qi.diff(t)), t) - lag.diff(qi) - Qi
           for qi, Qi in zip(q, Q, strict=True)]
    # Plain symbols for the coordinates, rates and accelerations (the order matters:
    # accelerations first, then rates, then coordinates).
    acc = sp.symbols("ddx ddy ddz ddalpha ddbeta")
    rate = sp.symbols("dx dy dz dalpha dbeta")
    pos = sp.symbols("px py pz alpha_ beta_")
    subs = {}
    for qi, a, _v, _c in zip(q, acc, rate, pos, strict=True):
        subs[qi.diff(t, 2)] = a
    eqs = [e.subs(subs) for e in eqs]
    subs = {qi.diff(t): v for qi, v in zip(q, rate, strict=True)}
    eqs = [e.subs(subs) for e in eqs]
    subs = {qi: c for qi, c in zip(q, pos, strict=True)}
    eqs = [sp.expand(e.subs(subs)) for e in eqs]
    M, rhs = sp.linear_eq_to_matrix(eqs, acc)
    args = (pos[3], pos[4], rate[3], rate[4], *F, mv, mp, ell, g)
    fM = sp.lambdify(args, M, "numpy")
    frhs = sp.lambdify(args, rhs, "numpy")

    def accelerations(angles, rates, force, m_v, m_p, length, grav):
        a = (*np.asarray(angles, float), *np.asarray(rates, float),
             *np.asarray(force, float), m_v, m_p, length, grav)
        return np.linalg.solve(np.asarray(fM(*a), float), np.asarray(frhs(*a), float).ravel())

    return accelerations


def energy(r, v, angles, rates, m_v, m_p, length, g) -> float:
    """Kinetic plus potential energy of vehicle and payload [J] (the Lagrangian's
    T + V, written out here for the energy test)."""
    al, be = angles
    dal, dbe = rates
    e = np.array([np.sin(be) * np.cos(al), -np.sin(al), -np.cos(al) * np.cos(be)])
    e_a = np.array([-np.sin(be) * np.sin(al), -np.cos(al), np.sin(al) * np.cos(be)])
    e_b = np.array([np.cos(be) * np.cos(al), 0.0, np.cos(al) * np.sin(be)])
    v = np.asarray(v, float)
    v_p = v + length * (e_a * dal + e_b * dbe)
    z_p = r[2] + length * e[2]
    return float(0.5 * m_v * v @ v + 0.5 * m_p * v_p @ v_p + m_v * g * r[2] + m_p * g * z_p)
