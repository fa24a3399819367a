"""What stands between the controller and the rigid body beyond the paper: rotor dynamics,
sensors, and the held inputs (disturbance, wind and noise samples) the closed loop reads.

- Rotors: with ``motor_tau > 0`` each actual lift follows its command through a first-order
  lag, L' = clip((L_cmd + n_L - L) / tau, -r, r), with r = ``lift_rate_max``; the four actual
  lifts are states (``ROTOR_STATE_NAMES``). n_L is held white noise of std ``lift_noise_std``
  (with ideal rotors it is added to the lift itself).
- Sensors: the observers see y_meas = delay(y + bias + n_y): bias per output, held white
  noise, and a delay of ``sensor_delay`` s as a second-order Pade approximation
  (1 - sd/2 + (sd)^2/12) / (1 + sd/2 + (sd)^2/12) per output (two states each,
  ``SENSOR_STATE_NAMES``; exact phase to about 1 % at 1/d rad/s). In sampled-data mode the
  controller samples y_meas at its rate.
- Held inputs: the closed loop's ``d`` is ``HELD_NAMES``: the paper's four acceleration
  disturbances, the wind [m/s, world frame], the rotor-lift noise [N] and the sensor noise
  [m, rad], each held over its interval (sim/disturbances.py, sim/wind.py).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .dynamics import CHANNELS, DISTURBANCE_NAMES, LIFT_NAMES

__all__ = ["WIND_NAMES", "LIFT_NOISE_NAMES", "SENSOR_NOISE_NAMES", "HELD_NAMES", "N_HELD",
           "ROTOR_STATE_NAMES", "SENSOR_STATE_NAMES", "held_parts", "rotor_rhs",
           "sensor_delay_rhs", "sensor_delay_output", "sensor_delay_initial"]

WIND_NAMES = ("wind_u", "wind_v", "wind_w")                          # m/s, world x, y, z
LIFT_NOISE_NAMES = tuple(f"noise_{n}" for n in LIFT_NAMES)           # N
SENSOR_NOISE_NAMES = tuple(f"noise_{ch}_meas" for ch in CHANNELS)    # m, rad
HELD_NAMES = DISTURBANCE_NAMES + WIND_NAMES + LIFT_NOISE_NAMES + SENSOR_NOISE_NAMES
N_HELD = len(HELD_NAMES)
ROTOR_STATE_NAMES = tuple(f"rotor_{n}" for n in LIFT_NAMES)
SENSOR_STATE_NAMES = tuple(f"delay{k}_{ch}" for ch in CHANNELS for k in (1, 2))


def held_parts(d):
    """(accelerations (4), wind (3), lift noise (4), sensor noise (4)) of a held vector."""
    return d[0:4], d[4:7], d[7:11], d[11:15]


def rotor_rhs(lifts_state, lifts_cmd, tau, rate_max):
    """The actual lifts' derivative: a first-order lag towards the command, rate limited."""
    return ca.fmin(ca.fmax((lifts_cmd - lifts_state) / tau, -rate_max), rate_max)


def sensor_delay_rhs(xs, u, delay):
    """Derivative of the Pade states of the four outputs (xs: 8, ordered as
    ``SENSOR_STATE_NAMES``) driven by the undelayed measurement u (4)."""
    out = []
    for i in range(4):
        x1, x2 = xs[2 * i], xs[2 * i + 1]
        out += [x2, -12.0 / delay ** 2 * x1 - 6.0 / delay * x2 + u[i]]
    return ca.vertcat(*out)


def sensor_delay_output(xs, u, delay):
    """The delayed measurement: u - (12 / d) x2 per output (the Pade filter's output)."""
    return ca.vertcat(*[u[i] - 12.0 / delay * xs[2 * i + 1] for i in range(4)])


def sensor_delay_initial(y0, delay):
    """The Pade states at rest with measurement y0 (the output then equals y0)."""
    out = []
    for v in np.asarray(y0, float):
        out += [v * delay ** 2 / 12.0, 0.0]
    return np.array(out)
