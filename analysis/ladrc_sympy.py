"""One LADRC channel in closed form (sympy): controller C(s), prefilter F(s), loop L(s) and the
characteristic polynomial, for the plant P(s) = b / (s (s + a)) of a channel at rest.
An independent path to the numbers the CasADi linearisation gives."""

from __future__ import annotations

from functools import lru_cache

import control
import sympy as sp

from ..validation import InputError

__all__ = ["SYMBOLS", "ladrc_channel", "numeric", "fast_tf", "latex", "closed_form"]

s, w0, wc, b0, b, a = sp.symbols("s omega_0 omega_c b_0 b a", positive=True)
r, y = sp.symbols("r y")
SYMBOLS = {"s": s, "w0": w0, "wc": wc, "b0": b0, "b": b, "a": a}


@lru_cache(maxsize=1)
def ladrc_channel() -> dict:
    """C, F, P, L, T and the characteristic polynomial of one LADRC channel.

    The LESO s z = A z + B b0 u + l (y - z1) with l = [3w0, 3w0^2, w0^3] and the law
    u = (kp (r - z1) - kd z2 - z3) / b0 (steps: r' = r'' = 0), kp = wc^2, kd = 2 wc, solved for
    u = C(s) (F(s) r - y).

    Examples
    --------
    >>> tf = ladrc_channel()
    >>> sp.factor(tf["charpoly"].subs({b: b0, a: 0}))
    (omega_0 + s)**3*(omega_c + s)**2
    """
    A = sp.Matrix([[0, 1, 0], [0, 0, 1], [0, 0, 0]])
    Bv = sp.Matrix([0, b0, 0])
    lg = sp.Matrix([3 * w0, 3 * w0 ** 2, w0 ** 3])
    Cm = sp.Matrix([[1, 0, 0]])
    kp, kd = wc ** 2, 2 * wc
    u = sp.symbols("u")
    M = (s * sp.eye(3) - A + lg * Cm).adjugate() / (s * sp.eye(3) - A + lg * Cm).det()
    z = M * (Bv * u + lg * y)
    rhs = sp.expand((kp * (r - z[0]) - kd * z[1] - z[2]) / b0)
    g = sp.cancel(sp.diff(rhs, u))                       # u = alpha r + beta y + g u
    Fr = sp.cancel(sp.diff(rhs, r) / (1 - g))
    Cy = sp.cancel(-sp.diff(rhs, y) / (1 - g))
    P = b / (s * (s + a))
    L = sp.cancel(Cy * P)
    T = sp.cancel(Fr * P / (1 + L))
    num, den = sp.fraction(sp.together(1 + L))
    num = sp.Poly(num, s).monic().as_expr()
    return {"C": sp.factor(Cy), "F": sp.factor(sp.cancel(Fr / Cy)), "P": P, "L": L, "T": T,
            "charpoly": sp.expand(num)}      # monic in s


def numeric(name: str, **values) -> control.TransferFunction:
    """``ladrc_channel()[name]`` as a python-control transfer function for numeric values
    of the symbols it contains (keywords w0, wc, b0, b, a)."""
    free = {k for k, sym in SYMBOLS.items() if sym in ladrc_channel()[name].free_symbols
            and k != "s"}
    missing = sorted(free - set(values))
    if missing:
        raise InputError(f"{name} needs values for: " + ", ".join(missing))
    v = {k: 0.0 for k in ("w0", "wc", "b0", "b", "a")} | values
    return fast_tf(name, v["w0"], v["wc"], v["b0"], v["b"], v["a"])


def closed_form() -> dict:
    """The expressions the report shows: C(s), F(s), the characteristic polynomial collected
    in s and its coefficients below the leading 1 (highest power first), and its factored form
    with b = b0, a = 0."""
    tf = ladrc_channel()
    poly = sp.Poly(tf["charpoly"], s)
    coeffs = [(k, sp.factor(poly.coeff_monomial(s ** k))) for k in range(poly.degree() - 1, -1, -1)]
    return {"C": tf["C"], "F": tf["F"], "charpoly_collected": sp.collect(tf["charpoly"], s),
            "charpoly_coeffs": coeffs,
            "charpoly_nominal": sp.factor(tf["charpoly"].subs({b: b0, a: 0}))}


def latex() -> dict[str, str]:
    """LaTeX of C(s), F(s) and the characteristic polynomial (for the report)."""
    tf = ladrc_channel()
    return {"C": sp.latex(tf["C"]), "F": sp.latex(tf["F"]),
            "charpoly": sp.latex(sp.collect(tf["charpoly"], s)),
            "charpoly_nominal": sp.latex(sp.factor(tf["charpoly"].subs({b: b0, a: 0})))}


@lru_cache(maxsize=4)
def _coeff_functions(name: str):
    tf = ladrc_channel()[name]
    num, den = sp.fraction(sp.together(tf))
    args = [w0, wc, b0, b, a]
    pn = sp.Poly(sp.expand(num), s).all_coeffs()
    pd = sp.Poly(sp.expand(den), s).all_coeffs()
    return sp.lambdify(args, pn, "numpy"), sp.lambdify(args, pd, "numpy")


def fast_tf(name: str, w0_, wc_, b0_, b_, a_) -> control.TransferFunction:
    """Like :func:`numeric` but from lambdified coefficients (for sweeps over w0, wc)."""
    fn, fd = _coeff_functions(name)
    return control.tf([float(c) for c in fn(w0_, wc_, b0_, b_, a_)],
                      [float(c) for c in fd(w0_, wc_, b0_, b_, a_)])
