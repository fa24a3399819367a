"""Wind: constant, Dryden turbulence and the discrete "1 - cosine" gust, as a world-frame air
velocity held over each output interval (the plant's drag acts on the velocity relative to
it, model/dynamics.py).

Dryden (MIL-F-8785C, low-altitude model, as in MIL-HDBK-1797). With W20 the wind speed at
20 ft (6.1 m) and h the altitude in feet (at least 10 ft):

    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h,             L_u = L_v = h / (0.177 + 0.000823 h)^1.2   [ft],

and the forming filters, for white noise of unit one-sided spectral density,

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s),
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2,

H_w as H_v with w. Spectra Phi(omega) = |H(j omega)|^2 over omega >= 0 integrate to sigma^2;
autocorrelations R_u(tau) = sigma_u^2 exp(-V tau / L_u), R_v(tau) = sigma_v^2 (1 - V tau /
(2 L_v)) exp(-V tau / L_v). u is along the mean wind, v across it (horizontal), w vertical. A
hovering vehicle has no airspeed of its own: the turbulence is frozen in the mean wind and
carried past at V = the mean wind speed (Taylor's hypothesis), so Dryden needs a mean wind
(``speed`` >= 0.5 m/s).

The filters are discretised exactly at the output step (docs/model.md says why): the samples
have the Dryden covariance at every lag that is a multiple of the step, start stationary, and
are held over each interval, so CVODES integrates a piecewise-constant wind, exactly the input
the CSV records.

Examples
--------
>>> w = Wind(model="dryden", speed=5.0)
>>> p = dryden_parameters(w)
>>> round(p["sigma_w"], 3), round(p["L_w"], 2)     # 0.1 W20; L_w = h (6 m)
(0.5, 6.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..validation import InputError, check_types, checked, choice

__all__ = ["Wind", "WIND_MODELS", "dryden_parameters", "dryden_autocorrelation",
           "dryden_psd", "dryden_samples", "wind_sequence", "FT"]

WIND_MODELS = ("none", "constant", "dryden", "gust")
FT = 0.3048     # m per foot


@dataclass(frozen=True)
class Wind:
    """The wind a run sees. ``speed`` is the mean wind at 6 m (W20 for Dryden), blowing
    towards ``direction`` (rad from world x, counter-clockwise). ``gust``: the mean wind plus
    a pulse (A/2)(1 - cos(2 pi (t - t0)/D)) along it for t0 <= t <= t0 + D."""

    model: str = "none"
    speed: float = 5.0              # m/s
    direction: float = 0.0          # rad
    altitude: float = 6.0           # m, altitude of the Dryden scales
    gust_amplitude: float = 3.0     # m/s, A
    gust_start: float = 2.0         # s, t0
    gust_duration: float = 1.0      # s, D

    def __post_init__(self) -> None:
        choice("wind", self.model, WIND_MODELS)
        for name, v in (("wind_speed", self.speed), ("wind_direction", self.direction),
                        ("wind_altitude", self.altitude), ("gust_amplitude", self.gust_amplitude),
                        ("gust_start", self.gust_start), ("gust_duration", self.gust_duration)):
            checked(name, v)
        if self.model == "dryden" and self.speed < 0.5:
            raise InputError(f"wind_speed = {self.speed:g} m/s is too low for Dryden turbulence "
                             "(it is carried past a hovering vehicle by the mean wind); allowed "
                             "range [0.5, 30] m/s")
        check_types(self)

    def describe(self) -> dict:
        out: dict[str, Any] = {"model": self.model}
        if self.model == "none":
            return out
        out |= {"speed_m_s": self.speed, "direction_rad": self.direction}
        if self.model == "dryden":
            out |= {"standard": "MIL-F-8785C low altitude (MIL-HDBK-1797)",
                    "reference_speed": "W20 = speed (wind at 6 m)",
                    "altitude_m": self.altitude} | dryden_parameters(self)
        if self.model == "gust":
            out |= {"shape": "1 - cos pulse along the mean wind",
                    "amplitude_m_s": self.gust_amplitude, "start_s": self.gust_start,
                    "duration_s": self.gust_duration}
        return out


def dryden_parameters(wind: Wind) -> dict:
    """sigma_u, sigma_v, sigma_w [m/s], L_u, L_v, L_w [m] and V [m/s] of the low-altitude
    model at ``wind.altitude`` for W20 = ``wind.speed``."""
    h = max(wind.altitude / FT, 10.0)                 # ft; the model's lower limit
    s = 0.177 + 0.000823 * h
    sigma_w = 0.1 * wind.speed
    sigma_uv = sigma_w / s ** 0.4
    L_uv = h / s ** 1.2 * FT
    return {"sigma_u": sigma_uv, "sigma_v": sigma_uv, "sigma_w": sigma_w,
            "L_u": L_uv, "L_v": L_uv, "L_w": h * FT, "V": wind.speed}


def dryden_autocorrelation(tau, sigma: float, L: float, V: float, axis: str):
    """R(tau) of one component (axis "u": longitudinal; "v", "w": the others)."""
    x = V * np.abs(np.asarray(tau, float)) / L
    if axis == "u":
        return sigma ** 2 * np.exp(-x)
    return sigma ** 2 * (1.0 - 0.5 * x) * np.exp(-x)


def dryden_psd(omega, sigma: float, L: float, V: float, axis: str):
    """One-sided spectral density over omega >= 0 [(m/s)^2 / (rad/s)]."""
    T = L / V
    w = np.asarray(omega, float)
    if axis == "u":
        return sigma ** 2 * 2 * T / math.pi / (1 + (T * w) ** 2)
    return sigma ** 2 * T / math.pi * (1 + 3 * (T * w) ** 2) / (1 + (T * w) ** 2) ** 2


def _filter(sigma: float, L: float, V: float, axis: str):
    """(A, B, C) of the forming filter driven by white noise of unit intensity."""
    T = L / V
    if axis == "u":
        K = sigma * math.sqrt(2 * L / (math.pi * V))
        return np.array([[-1 / T]]), np.array([[K / T * math.sqrt(math.pi)]]), np.array([[1.0]])
    K = sigma * math.sqrt(L / (math.pi * V))
    A = np.array([[0.0, 1.0], [-1 / T ** 2, -2 / T]])
    B = np.array([[0.0], [math.sqrt(math.pi)]])
    C = np.array([[K / T ** 2, K * math.sqrt(3) / T]])
    return A, B, C


def _discretise(A, B, h):
    """Phi = e^(A h) and the covariance of the noise one step adds (Van Loan)."""
    from scipy.linalg import expm
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * h)
    Phi = E[n:, n:].T
    return Phi, Phi @ E[:n, n:]


def dryden_samples(wind: Wind, n: int, h: float, seed: int) -> np.ndarray:
    """(n, 3) turbulence samples (u along the wind, v across, w vertical) at k h, k = 0..n-1:
    the exact discretisation of the three forming filters, started from their stationary
    distribution; reproducible to the bit from ``seed`` (its own stream).

    The recursion x[k+1] = Phi x[k] + G e[k], y[k] = C x[k] runs as linear filters (one per
    noise input, and the free response of x[0] as an impulse response), not as a Python
    loop over the samples."""
    from scipy.linalg import solve_continuous_lyapunov
    from scipy.signal import lfilter, ss2tf
    p = dryden_parameters(wind)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    out = np.empty((n, 3))
    impulse = np.zeros(n + 1)
    impulse[0] = 1.0
    for j, axis in enumerate("uvw"):
        A, B, C = _filter(p[f"sigma_{axis}"], p[f"L_{axis}"], p["V"], axis)
        Phi, Qd = _discretise(A, B, h)
        P = solve_continuous_lyapunov(A, -B @ B.T)
        G = np.linalg.cholesky(Qd + 1e-300 * np.eye(len(Qd)))
        x0 = np.linalg.cholesky(P) @ rng.standard_normal(len(P))
        e = rng.standard_normal((n, len(P)))
        num, den = ss2tf(Phi, x0[:, None], C, np.zeros((1, 1)))
        y = lfilter(num[0], den, impulse)[1:]            # C Phi^k x0
        for i in range(len(P)):                          # + sum_m C Phi^(k-1-m) G e[m]
            num, den = ss2tf(Phi, G[:, [i]], C, np.zeros((1, 1)))
            y = y + lfilter(num[0], den, e[:, i])
        out[:, j] = y
    return out


def wind_sequence(wind: Wind, grid: np.ndarray, seed: int) -> np.ndarray | None:
    """The world-frame wind (n - 1, 3) held over each interval of ``grid`` (its value at
    the interval's start), or None without wind."""
    if wind.model == "none":
        return None
    t = np.asarray(grid[:-1], float)
    n = len(t)
    along = np.full(n, wind.speed)
    across, up = np.zeros(n), np.zeros(n)
    if wind.model == "gust":
        s = (t - wind.gust_start) / wind.gust_duration
        pulse = np.where((s >= 0) & (s <= 1), 0.5 * wind.gust_amplitude
                         * (1 - np.cos(2 * math.pi * s)), 0.0)
        along = along + pulse
    elif wind.model == "dryden":
        h = float(grid[1] - grid[0])
        tur = dryden_samples(wind, n, h, seed)
        along, across, up = along + tur[:, 0], tur[:, 1], tur[:, 2]
    c, s_ = math.cos(wind.direction), math.sin(wind.direction)
    return np.column_stack([c * along - s_ * across, s_ * along + c * across, up])
