"""Step-response metrics per channel: rise and settling time, overshoot, steady-state error,
IAE, ITAE, and the control energy of the rotor lifts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.dynamics import CHANNELS

__all__ = ["StepMetrics", "step_metrics", "step_metrics_rows", "run_metrics",
           "trajectory_metrics", "iae_after", "metrics_of_vector", "METRIC_UNITS",
           "SETTLING_BAND", "STEP_METRICS", "N_RUN_METRICS"]

SETTLING_BAND = 0.02    # -, the settling band as a fraction of the step size

METRIC_UNITS = {
    "rise_time": "s (10-90 %)", "settling_time": "s (2 % band of the step)",
    "overshoot": "% of the step", "steady_state_error": "m or rad (reference - output at t_final)",
    "iae": "m s or rad s", "itae": "m s^2 or rad s^2", "control_energy": "N^2 s (sum of L_i^2)",
}


@dataclass(frozen=True)
class StepMetrics:
    rise_time: float | None           # s; None if 90 % is never reached
    settling_time: float | None       # s; None if the output is outside the band at t_final
    overshoot: float                  # % of the step size
    steady_state_error: float         # reference - output at t_final (SI, rad)
    iae: float
    itae: float


def _trapz(y, t) -> float:
    """Trapezoidal integral (0 for fewer than two samples, e.g. a run that failed at once)."""
    y, t = np.asarray(y, float), np.asarray(t, float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if len(t) > 1 else 0.0


def _trapz_rows(Y, t) -> np.ndarray:
    """:func:`_trapz` of every row of ``Y`` (shape (..., n)) over ``t``."""
    if len(t) < 2:
        return np.zeros(Y.shape[:-1])
    return (0.5 * (Y[..., 1:] + Y[..., :-1]) * np.diff(t)).sum(axis=-1)


def iae_after(r, t0: float, channel: str = "z") -> float:
    """IAE of ``channel`` from ``t0`` to the end of result ``r`` (SI units times s)."""
    sel = r.t >= t0
    return _trapz(np.abs(r[f"{channel}_ref"][sel] - r[channel][sel]), r.t[sel])


def _crossings(t, S, level) -> np.ndarray:
    """First time each row of the normalised responses S crosses ``level`` (linear
    interpolation); NaN where it never does."""
    hit = S >= level
    k = hit.argmax(axis=-1)
    rows = np.arange(S.shape[0])
    km = np.maximum(k - 1, 0)
    s0, s1 = S[rows, km], S[rows, k]
    with np.errstate(divide="ignore", invalid="ignore"):
        tc = t[km] + (level - s0) * (t[k] - t[km]) / (s1 - s0)
    tc = np.where(k == 0, t[0], tc)
    return np.where(hit.any(axis=-1), tc, np.nan)


def step_metrics_rows(t: np.ndarray, Y: np.ndarray, R: np.ndarray,
                      band: float = SETTLING_BAND) -> dict[str, np.ndarray]:
    """:func:`step_metrics` of every row of ``Y`` against the same row of ``R`` (shape (B, n),
    one time axis ``t``): a dict of arrays of B values, NaN where :class:`StepMetrics` has
    None. What a campaign's batch of rows and a single run's metrics both compute."""
    t = np.asarray(t, float)
    Y, R = np.atleast_2d(np.asarray(Y, float)), np.atleast_2d(np.asarray(R, float))
    n = Y.shape[-1]
    step = R[:, -1] - Y[:, 0]
    E = R - Y
    iae = _trapz_rows(np.abs(E), t)
    itae = _trapz_rows(t * np.abs(E), t)
    moving = step != 0.0
    safe = np.where(moving, step, 1.0)[:, None]
    S = (Y - Y[:, :1]) / safe
    t10, t90 = _crossings(t, S, 0.1), _crossings(t, S, 0.9)
    rise = t90 - t10
    dev = np.abs(E) / np.abs(safe)
    outside = dev > band
    last = n - 1 - outside[:, ::-1].argmax(axis=-1)
    rows = np.arange(Y.shape[0])
    nxt = np.minimum(last + 1, n - 1)
    d0, d1 = dev[rows, last], dev[rows, nxt]
    with np.errstate(divide="ignore", invalid="ignore"):
        settle = t[last] + (d0 - band) * (t[nxt] - t[last]) / (d0 - d1)
    settle = np.where(~outside.any(axis=-1), 0.0, np.where(last == n - 1, np.nan, settle))
    overshoot = np.maximum(0.0, S.max(axis=-1) - 1.0) * 100.0
    return {"rise_time": np.where(moving, rise, np.nan),
            "settling_time": np.where(moving, settle, np.nan),
            "overshoot": np.where(moving, overshoot, 0.0),
            "steady_state_error": E[:, -1], "iae": iae, "itae": itae}


def _value(v: float) -> float | None:
    return None if np.isnan(v) else float(v)


def step_metrics(t: np.ndarray, y: np.ndarray, r: np.ndarray,
                 band: float = SETTLING_BAND) -> StepMetrics:
    """Metrics of a step response ``y`` to the reference ``r`` (arrays over ``t``).

    The step size is r(t_final) - y(0). Settling time is the last time the error is outside
    ``band`` times the step size (interpolated), 0 if it never is.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 10, 10001)
    >>> m = step_metrics(t, 1 - np.exp(-t), np.ones_like(t))
    >>> round(m.rise_time, 3), round(m.settling_time, 2)
    (2.197, 3.91)
    """
    m = step_metrics_rows(t, y, r, band)
    # Any: only the rise and settling times may be None; the other fields are finite for a
    # finite response (NaN, hence None, only if the response itself holds NaN).
    fields: dict[str, Any] = {k: _value(v[0]) for k, v in m.items()}
    return StepMetrics(**fields)


_CHUNK = 16       # runs per step_metrics_rows call in run_metrics


def run_metrics(t: np.ndarray, ys: np.ndarray, rs: np.ndarray, lifts: np.ndarray
                ) -> list[dict[str, Any]]:
    """The metrics of B runs on one time axis: ``ys`` and ``rs`` the outputs and references
    of the four channels (B, 4, n), ``lifts`` the rotor lifts (B, 4, n); per run the dict
    :func:`trajectory_metrics` gives (without status and units). Every run's numbers are
    those of the run alone (the work is row by row), computed for the batch at once."""
    B, _, n = ys.shape
    # In chunks of runs whose temporaries stay in the cache (a batch of 500 Case-1 runs at
    # once: 0.36 ms a run; in chunks of 16: measured below 0.1 ms); row by row, the numbers
    # do not depend on the chunk.
    parts = [step_metrics_rows(t, ys[a:a + _CHUNK].reshape(-1, n),
                               rs[a:a + _CHUNK].reshape(-1, n)) for a in range(0, B, _CHUNK)]
    if not parts:
        return []
    # (B, channels, STEP_METRICS): each run's vector as the compiled batch writes it
    per = np.stack([np.concatenate([p[k] for p in parts]) for k in STEP_METRICS], axis=-1)
    per = per.reshape(B, len(CHANNELS), len(STEP_METRICS))
    return [metrics_of_vector(np.r_[per[b].ravel(), _trapz((lifts[b] ** 2).sum(axis=0), t),
                                    lifts[b].max()]) for b in range(B)]


# A run's metrics as one vector (the compiled batch's, sim/native_dopri.c qa_run_metrics):
# per channel of CHANNELS these six, then the control energy and the peak lift.
STEP_METRICS = ("rise_time", "settling_time", "overshoot", "steady_state_error", "iae", "itae")
N_RUN_METRICS = len(CHANNELS) * len(STEP_METRICS) + 2


def metrics_of_vector(v) -> dict[str, Any]:
    """:func:`run_metrics`' dict of one run from its vector (``N_RUN_METRICS`` values in the
    order of ``STEP_METRICS`` per channel, then control energy and peak lift; NaN is None
    where :class:`StepMetrics` has None).

    >>> v = np.arange(N_RUN_METRICS, dtype=float); v[1] = np.nan
    >>> m = metrics_of_vector(v)
    >>> m["z"]["settling_time"], m["phi"]["rise_time"], m["peak_lift"]
    (None, 6.0, 25.0)
    """
    vals = [float(x) for x in v]
    k = len(STEP_METRICS)
    out: dict[str, Any] = {ch: {name: None if x != x else x
                                for name, x in zip(STEP_METRICS, vals[k * i:k * (i + 1)],
                                                   strict=True)}
                           for i, ch in enumerate(CHANNELS)}
    out["control_energy"] = vals[-2]
    out["peak_lift"] = vals[-1]
    return out


def trajectory_metrics(result) -> dict:
    """Per-channel :class:`StepMetrics` and the control energy of a :class:`SimResult`."""
    t = result.t
    ys = np.vstack([result[ch] for ch in CHANNELS])
    rs = np.vstack([result[f"{ch}_ref"] for ch in CHANNELS])
    lifts = np.vstack([result[n] for n in ("L1", "L2", "L3", "L4")])
    out = run_metrics(t, ys[None], rs[None], lifts[None])[0]
    ver = result.metadata.get("verification")
    if ver:
        out["verification_deviation"] = ver.get("max_deviation")
    out["status"] = result.status
    out["units"] = METRIC_UNITS | {"peak_lift": "N"}
    return out
