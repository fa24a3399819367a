"""Step-response metrics per channel: rise and settling time, overshoot, steady-state error,
IAE, ITAE, and the control energy of the rotor lifts."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..model.dynamics import CHANNELS
__all__ = ["StepMetrics", "step_metrics", "trajectory_metrics", "iae_after", "METRIC_UNITS"]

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


def iae_after(r, t0: float, channel: str = "z") -> float:
    """IAE of ``channel`` from ``t0`` to the end of result ``r`` (SI units times s)."""
    sel = r.t >= t0
    return _trapz(np.abs(r[f"{channel}_ref"][sel] - r[channel][sel]), r.t[sel])


def _crossing(t, s, level):
    """First time the normalised response s crosses ``level`` (linear interpolation)."""
    idx = np.nonzero(s >= level)[0]
    if idx.size == 0:
        return None
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - s[k - 1]) * (t[k] - t[k - 1]) / (s[k] - s[k - 1]))


def step_metrics(t: np.ndarray, y: np.ndarray, r: np.ndarray, band: float = 0.02) -> StepMetrics:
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
    t, y, r = (np.asarray(a, float) for a in (t, y, r))
    step = r[-1] - y[0]
    e = r - y
    iae = _trapz(np.abs(e), t)
    itae = _trapz(t * np.abs(e), t)
    if step == 0.0:
        return StepMetrics(None, None, 0.0, float(e[-1]), iae, itae)
    s = (y - y[0]) / step
    t10, t90 = _crossing(t, s, 0.1), _crossing(t, s, 0.9)
    rise = None if t10 is None or t90 is None else t90 - t10
    dev = np.abs(e) / abs(step)
    outside = np.nonzero(dev > band)[0]
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == len(t) - 1:
        settle = None
    else:
        k = int(outside[-1])
        settle = float(t[k] + (dev[k] - band) * (t[k + 1] - t[k]) / (dev[k] - dev[k + 1]))
    overshoot = max(0.0, float(s.max()) - 1.0) * 100.0
    return StepMetrics(rise, settle, overshoot, float(e[-1]), iae, itae)


def trajectory_metrics(result) -> dict:
    """Per-channel :class:`StepMetrics` and the control energy of a :class:`SimResult`."""
    t = result.t
    out = {ch: asdict(step_metrics(t, result[ch], result[f"{ch}_ref"])) for ch in CHANNELS}
    lifts = np.vstack([result[n] for n in ("L1", "L2", "L3", "L4")])
    out["control_energy"] = _trapz((lifts ** 2).sum(axis=0), t)
    out["peak_lift"] = float(lifts.max())
    ver = result.metadata.get("verification")
    if ver:
        out["verification_deviation"] = ver.get("max_deviation")
    out["status"] = result.status
    out["units"] = METRIC_UNITS | {"peak_lift": "N"}
    return out
