"""The fastest peer a user could write for the Case-1 LADRC loop: the closed loop by hand in
numba (the NumPy right-hand side of peers.py, ported) and an explicit Dormand-Prince 5(4)
loop in numba with dense output on the output grid, PI step control and the max norm of the
weighted error -- the method of quadadrc's compiled integrator, written the way a numba user
would. Benchmark-only (numba is the ``bench`` extra, never a dependency of the toolkit).

Usage: python benchmarks/numba_peer.py     (checks the peer against the CasADi graph and
prints one timing; benchmarks/peers.py and user_calls.py import it)
"""
# A deliberate second copy of the LADRC loop (what a user writes by hand): checked against
# the CasADi graph before it is timed (check_against_graph).

from __future__ import annotations

import math
import time

import numpy as np

try:
    import numba
except ImportError:            # the bench extra is not installed: the callers say so
    numba = None

ROLL = np.array([-1.0, 1.0, 1.0, -1.0])
PITCH = np.array([-1.0, -1.0, 1.0, 1.0])
YAW = np.array([1.0, -1.0, 1.0, -1.0])


def parameters(cl) -> np.ndarray:
    """The numbers the hand-written loop needs, from a quadadrc closed loop (ladrc)."""
    from quadadrc.model.dynamics import CHANNELS
    v, c = cl.vehicle, cl.controller
    tun = [c.tuning(ch) for ch in CHANNELS]
    r = [cl.reference.final_values()[ch] for ch in CHANNELS]
    par = [v.total_mass, v.g, v.drag, v.arm, v.Ix, v.Iy, v.Iz, v.lift_coeff, v.yaw_coeff,
           v.lift_max, c.params.tilt_floor]
    for t in tun:
        par += [*t.leso_gains, t.kp, t.kd, t.b0]
    return np.array(par + r, float)


def _make():
    nj = numba.njit(cache=False, fastmath=False)

    @nj
    def rhs(t, x, P, dx):
        m, g, kf, arm, Ix, Iy, Iz, b1, b2, lmax, floor = P[0:11]
        phi, th, psi = x[3], x[4], x[5]
        vx, vy, vz, p, q, rr = x[6], x[7], x[8], x[9], x[10], x[11]
        cph, sph = math.cos(phi), math.sin(phi)
        cth, sth = math.cos(th), math.sin(th)
        cps, sps = math.cos(psi), math.sin(psi)
        u = np.empty(4)
        for i in range(4):
            o = 11 + 6 * i
            kp, kd, b0 = P[o + 3], P[o + 4], P[o + 5]
            u[i] = (kp * (P[35 + i] - x[12 + 3 * i]) - kd * x[13 + 3 * i] - x[14 + 3 * i]) / b0
        cc = max(cph * cth, floor)
        U0, U1, U2, U3 = u[0] / cc, u[1], u[2], u[3]
        L = np.empty(4)
        Lt = 0.0
        R = 0.0
        Pt = 0.0
        Y = 0.0
        for j in range(4):
            lj = (m * U0 + Ix / b1 * ROLL[j] * U1 + Iy / b1 * PITCH[j] * U2
                  + Iz / b2 * YAW[j] * U3) / 4.0
            lj = min(max(lj, 0.0), lmax)
            L[j] = lj
            Lt += lj
            R += ROLL[j] * lj
            Pt += PITCH[j] * lj
            Y += YAW[j] * lj
        ua0 = Lt / m * cc
        ua = (ua0, b1 * R / Ix, b1 * Pt / Iy, b2 * Y / Iz)
        dx[0], dx[1], dx[2], dx[3], dx[4], dx[5] = vx, vy, vz, p, q, rr
        dx[6] = (-kf * vx + Lt * (cps * sth * cph + sps * sph)) / m
        dx[7] = (-kf * vy + Lt * (sps * sth * cph - cps * sph)) / m
        dx[8] = (-kf * vz + Lt * cph * cth) / m - g
        dx[9] = (-arm * kf * p + b1 * arm * R + (Iy - Iz) * q * rr) / Ix
        dx[10] = (-arm * kf * q + b1 * arm * Pt + (Iz - Ix) * p * rr) / Iy
        dx[11] = (-kf * rr + b2 * Y + (Ix - Iy) * p * q) / Iz
        ys = (x[2], x[3], x[4], x[5])
        for i in range(4):
            o = 11 + 6 * i
            b0 = P[o + 5]
            e = ys[i] - x[12 + 3 * i]
            dx[12 + 3 * i] = x[13 + 3 * i] + P[o] * e
            dx[13 + 3 * i] = x[14 + 3 * i] + P[o + 1] * e + b0 * ua[i]
            dx[14 + 3 * i] = P[o + 2] * e

    @nj
    def run(grid, x0, P, rtol, atol, X):
        n = x0.size
        a21 = 1 / 5
        a31, a32 = 3 / 40, 9 / 40
        a41, a42, a43 = 44 / 45, -56 / 15, 32 / 9
        a51, a52, a53, a54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
        a61, a62, a63, a64, a65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
        a71, a73, a74, a75, a76 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
        e1, e3, e4, e5, e6, e7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200,
                                  22 / 525, -1 / 40)
        d1, d3, d4 = -12715105075 / 11282082432, 87487479700 / 32700410799, \
            -10690763975 / 1880347072
        d5, d6, d7 = 701980252875 / 199316789632, -1453857185 / 822651844, \
            69997945 / 29380423
        k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        k5, k6, k7 = np.empty(n), np.empty(n), np.empty(n)
        y, ys, y5 = x0.copy(), np.empty(n), np.empty(n)
        t = grid[0]
        tend = grid[-1]
        X[0] = y
        nxt = 1
        nfev = 1
        rhs(t, y, P, k1)
        h = 1e-3
        errold = 1e-4
        while t < tend:
            if t + 1.01 * h >= tend:
                h = tend - t
            for i in range(n):
                ys[i] = y[i] + h * a21 * k1[i]
            rhs(t + 0.2 * h, ys, P, k2)
            for i in range(n):
                ys[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i])
            rhs(t + 0.3 * h, ys, P, k3)
            for i in range(n):
                ys[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i])
            rhs(t + 0.8 * h, ys, P, k4)
            for i in range(n):
                ys[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i])
            rhs(t + 8 / 9 * h, ys, P, k5)
            for i in range(n):
                ys[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i]
                                    + a65 * k5[i])
            rhs(t + h, ys, P, k6)
            for i in range(n):
                y5[i] = y[i] + h * (a71 * k1[i] + a73 * k3[i] + a74 * k4[i] + a75 * k5[i]
                                    + a76 * k6[i])
            rhs(t + h, y5, P, k7)
            nfev += 6
            err = 0.0
            for i in range(n):
                ei = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i]
                          + e7 * k7[i])
                sc = atol + rtol * max(abs(y[i]), abs(y5[i]))
                err = max(err, abs(ei) / sc)
            fac11 = max(err, 1e-10) ** 0.17
            if err <= 1.0:
                tn = t + h
                while nxt < grid.size and grid[nxt] <= tn + 1e-12:
                    th_ = (grid[nxt] - t) / h
                    for i in range(n):
                        d = y5[i] - y[i]
                        b = h * k1[i] - d
                        c4 = d - h * k7[i] - b
                        c5 = h * (d1 * k1[i] + d3 * k3[i] + d4 * k4[i] + d5 * k5[i]
                                  + d6 * k6[i] + d7 * k7[i])
                        X[nxt, i] = y[i] + th_ * (d + (1 - th_) * (b + th_ * (c4 + (1 - th_)
                                                                                 * c5)))
                    nxt += 1
                fac = max(0.1, min(5.0, fac11 / errold ** 0.04 / 0.9))
                errold = max(err, 1e-4)
                y[:] = y5
                k1[:] = k7
                t = tn
                h = h / fac
            else:
                h = h / min(5.0, fac11 / 0.9)
        return nfev

    return rhs, run


_FUNCS = None


def funcs():
    """The compiled (rhs, run), built on first use (numba's JIT: about a second)."""
    global _FUNCS
    if numba is None:
        raise RuntimeError("numba is not installed: pip install 'quadadrc[bench]'")
    if _FUNCS is None:
        _FUNCS = _make()
    return _FUNCS


def check_against_graph(cl, n: int = 50, seed: int = 0) -> float:
    """The largest relative difference between the hand-written right-hand side and the
    CasADi graph's at n random states near the Case-1 trajectory (a copy must be right
    before it is timed)."""
    rhs, _ = funcs()
    P = parameters(cl)
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n):
        x = np.asarray(cl.x0, float) + rng.normal(0.0, 0.3, cl.n_states)
        ref = np.asarray(cl.rhs(0.5, x, np.zeros(4))).ravel()
        got = np.empty_like(ref)
        rhs(0.5, x, P, got)
        worst = max(worst, float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref)))))
    return worst


def run_peer(cl, settings, rtol: float, atol: float) -> tuple[np.ndarray, int]:
    """The whole Case-1 run by the numba peer: (trajectory on the output grid, evaluations)."""
    _, run = funcs()
    grid = settings.grid()
    X = np.empty((len(grid), cl.n_states))
    nfev = run(grid, np.asarray(cl.x0, float), parameters(cl), rtol, atol, X)
    return X, int(nfev)


def rhs_ns(cl, n: int = 200_000) -> float:
    """The hand-written right-hand side's cost [ns] (one call from numba, in a loop)."""
    rhs, _ = funcs()

    @numba.njit
    def loop(x, P, out, n):
        acc = 0.0
        for i in range(n):
            x[0] = 1e-12 * (i & 7)
            rhs(0.3, x, P, out)
            acc += out[0]
        return acc
    x, P, out = np.asarray(cl.x0, float).copy(), parameters(cl), np.empty(cl.n_states)
    loop(x, P, out, 10)
    t0 = time.perf_counter()
    loop(x, P, out, n)
    return 1e9 * (time.perf_counter() - t0) / n


if __name__ == "__main__":
    from quadadrc.analysis.studies.cases import prepare
    sc = prepare(1, "ladrc")
    print(f"hand-written loop against the graph: largest relative difference "
          f"{check_against_graph(sc.closed_loop):.1e}")
    run_peer(sc.closed_loop, sc.settings, 1e-8, 1e-10)
    t0 = time.perf_counter()
    X, nfev = run_peer(sc.closed_loop, sc.settings, 1e-8, 1e-10)
    print(f"numba Dormand-Prince, Case 1 ladrc: {1e3 * (time.perf_counter() - t0):.2f} ms, "
          f"{nfev} evaluations; its right-hand side {rhs_ns(sc.closed_loop):.0f} ns")
