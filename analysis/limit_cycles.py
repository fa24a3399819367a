"""Saturation and limit cycles: a describing-function analysis of the rotor-lift saturation in
each channel's loop, checked against simulations.

Between the controller's output u and what the plant receives stands the allocation: u through
the mixer to four lifts, each clipped to [0, lift_max], and back
(``controllers/allocation.py``); the observer sees the control that was applied, u_app = F(u),
not the command (so an ADRC does not wind up). The linear part the nonlinearity sees is
therefore u_app -> u: with the controller u = G_y(s) y_meas + G_u(s) u_app (linearised from its
own law, the observer driven by u_app) and the plant y_meas = P(s) u_app (every loop open; the
linearisation's outputs are what the controller measures, so a sensor delay is in P), the loop
is u = (G_y P + G_u) F(u), i.e. 1 + H N(A) = 0 with H = -(G_y P + G_u). For N = 1 its roots are
the channel's closed-loop poles (tested against the full linearisation). At hover with the
other channels at rest, this is a static nonlinearity u -> F(u) of the channel alone, taken
here from the allocation itself (not a textbook saturation): for the attitude channels one pair
of rotors reaches 0 N first and the moment then grows at half the slope until the other pair
reaches lift_max; for the altitude channel all four reach 0 N (down) or lift_max (up) together.
python-control's ``describing_function`` gives N(A) of that function (the first harmonic; an
asymmetric F's mean is neglected, the standard approximation) and
``describing_function_response`` the intersections L(jw) = -1 / N(A): predicted limit cycles of
amplitude A (in u, at the nonlinearity's input) and frequency w. Since N(A) <= 1, a loop whose
linear gain margin is above 1 has none.

A cycle is checked by simulating the hover case started with an attitude (or altitude) error
that puts u near the predicted amplitude; the amplitude and frequency of u over the last
seconds are measured from the trajectory.

Examples
--------
>>> a = analyse_limit_cycles("ladrc", channels=("phi",))
>>> a["phi"].cycles                      # the nominal loop has a gain margin of 5: none
[]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import control
import numpy as np

from ..controllers.allocation import allocate
from ..model.dynamics import CHANNELS
from ..sim.api import prepare
from ..sim.case_study import HOVER
from .linear import controller_paths, linear_model, margins, plant_transfer

__all__ = ["LimitCycle", "ChannelLimitCycles", "analyse_limit_cycles", "simulate_cycle",
           "allocation_nonlinearity", "nonlinearity_loop", "CycleCheck", "check_limit_cycles"]


@dataclass(frozen=True)
class LimitCycle:
    """A predicted limit cycle: amplitude of u [the channel's u units] and frequency."""

    amplitude: float
    frequency_rad_s: float


@dataclass(frozen=True)
class ChannelLimitCycles:
    """One channel: where the saturation starts, the linear gain margin, the predicted
    cycles, and the loop and nonlinearity they came from (for figures)."""

    channel: str
    threshold: float              # |u| at which the first lift saturates
    gain_margin: float | None     # of the linear loop (None: infinite)
    cycles: list
    loop: object = field(repr=False, compare=False, default=None)
    nonlinearity: object = field(repr=False, compare=False, default=None)
    u_hover: float = 0.0


def allocation_nonlinearity(cl, ch: str, u_hover: np.ndarray):
    """F(du): the change of the channel's applied control for a change du of its command
    at hover (the mixer, the lift clipping and back), and the |du| at which the first lift
    clips.

    At a fixed attitude the commanded lifts are affine in du and the clipping is the only
    nonlinearity, so F is piecewise linear with its kinks where a lift reaches 0 or lift_max:
    it is evaluated through the allocation at those kinks and interpolated between them
    (exact, and cheap enough for the describing function's thousands of scalar calls)."""
    i = CHANNELS.index(ch)
    du = ca.SX.sym("du")
    u = ca.DM(u_hover) + du * ca.DM(np.eye(4)[i])
    ctrl = cl.controller
    mass = getattr(ctrl.params, "mass", None) or cl.vehicle.total_mass
    cmd, _, app = allocate(u, mass, ca.DM([6.0, 0, 0, 0]), cl.vehicle,
                           getattr(ctrl.params, "tilt_compensation", True))
    f0 = ca.Function("f0", [du], [app[i], cmd, ca.jacobian(cmd, du)])
    base, L0, c = (np.asarray(v, float).ravel() for v in f0(0.0))
    lmax = cl.vehicle.lift_max
    kinks = sorted({float(b / ck) for ck, l0 in zip(c, L0, strict=True) if abs(ck) > 1e-12
                    for b in (-l0, lmax - l0)})
    threshold = float(min(abs(k) for k in kinks))
    far = 2.0 * max(abs(k) for k in kinks) + 1.0
    bp = np.array(sorted(set(kinks) | {0.0, -far, far}))
    vals = np.array([float(f0(b)[0]) for b in bp]) - float(base[0])

    def F(x):
        return np.interp(x, bp, vals)       # flat beyond the last kink: every lift clipped
    # python-control: no internal state to warm up. It looks the attribute up on the
    # function, which mypy does not let a function have.
    F._isstatic = lambda: True  # type: ignore[attr-defined]
    return F, threshold


def _hover_u(cl, tr) -> np.ndarray:
    """The controller's outputs at the trim (the hover command)."""
    out = cl.core(0.0, tr.x, np.zeros(4), tr.ref, np.zeros(4), np.ones(4))
    return np.asarray(out[2]).ravel()


def nonlinearity_loop(lm, ch: str) -> control.StateSpace:
    """H(s) = -(G_y P + G_u): the linear part seen by the allocation's nonlinearity in
    channel ``ch`` (module docstring; G_y, G_u from ``linear.controller_paths``)."""
    Gy, Gu = controller_paths(lm, ch)
    return -(Gy * plant_transfer(lm, ch) + Gu)


def analyse_limit_cycles(controller="ladrc", channels=CHANNELS, amplitudes=None,
                         **overrides) -> dict:
    """{channel: ChannelLimitCycles} at hover (module docstring); ``overrides`` as in
    ``quadadrc.linearize`` (for example ``motor_tau``, ``sensor_delay``)."""
    lm = linear_model(controller, "hover", **overrides)
    cl = lm.closed_loop
    u0 = _hover_u(cl, lm.trim)
    out = {}
    for ch in channels:
        L = nonlinearity_loop(lm, ch)
        F, thr = allocation_nonlinearity(cl, ch, u0)
        A = np.geomspace(1.001 * thr, 200 * thr, 300) if amplitudes is None else amplitudes
        omega = np.geomspace(0.05, 500, 4000)
        resp = control.describing_function_response(L, F, A, omega, warn_nyquist=False)
        cyc = [LimitCycle(float(a), float(w)) for a, w in (resp.intersections or [])]
        gm = margins(L)["gain_margin"]
        out[ch] = ChannelLimitCycles(ch, thr, gm, cyc, L, F, float(u0[CHANNELS.index(ch)]))
    return out


def simulate_cycle(controller, ch: str, amplitude: float, t_final: float = 20.0,
                   **overrides) -> dict:
    """Start the hover case with an error in ``ch`` that makes its u start at about
    ``amplitude`` (u = kp e / b0) and measure u's oscillation over the last quarter of the
    run: amplitude (half the peak-to-peak), frequency (from zero crossings of u minus its
    mean), and whether it is still oscillating (amplitude above 1 % of the start's)."""
    sc = prepare(HOVER, controller, t_final=t_final, **overrides)
    cl = sc.closed_loop
    x0 = np.asarray(cl.x0, float).copy()
    # Any: params is an optional attribute, not in the Controller protocol.
    ctrl: Any = cl.controller
    tune = getattr(ctrl.params, ch)
    kp, b0 = tune.kp, tune.b0
    # An error of A b0 / kp that the observer already sees (its z1 moved with the output), so
    # that u = kp (r - z1) / b0 starts at A instead of the observer's transient.
    e = amplitude * b0 / kp
    for name in (ch, f"z1_{ch}"):
        x0[cl.state_names.index(name)] -= e
    d = cl.vehicle.sensor_delay
    if d > 0:                                  # the delay's filter at rest at the new output
        x0[cl.state_names.index(f"delay1_{ch}")] -= e * d ** 2 / 12.0
    r = replace(sc, closed_loop=replace(cl, x0=x0)).run()
    u = r[f"u_{ch}"]
    t = r.t
    w = t >= 0.75 * t[-1]
    seg = u[w] - u[w].mean()
    amp = 0.5 * float(np.ptp(u[w]))
    zc = np.nonzero((seg[:-1] < 0) & (seg[1:] >= 0))[0]
    freq = (2 * math.pi / float(np.mean(np.diff(t[w][zc])))) if len(zc) >= 3 else None
    osc = amp > 0.01 * amplitude
    return {"status": r.status, "amplitude": amp, "frequency_rad_s": freq if osc else None,
            "start_amplitude": float(np.abs(u - u[-1]).max()),
            "oscillating": osc, "result": r}


@dataclass(frozen=True)
class CycleCheck:
    """A prediction checked in simulation: each start (as a fraction of the predicted
    amplitude, or of the saturation threshold when none is predicted) and what u did."""

    label: str
    channel: str
    predicted: list               # LimitCycle
    threshold: float
    starts: list                  # (start amplitude, measured amplitude, frequency, oscillating)
    results: list = field(repr=False, compare=False, default_factory=list)


def check_limit_cycles(controller="ladrc", cases=None, channels=("z", "phi", "psi"),
                       t_final: float = 20.0) -> list:
    """For each (label, overrides) of ``cases`` (default: the nominal vehicle, and rotor lag
    50 ms with a 30 ms sensor delay), the predictions of every channel in ``channels`` and
    simulations started at 0.3, 0.7 and 1.0 times each predicted amplitude; when none is
    predicted, at 0.6 and 1.2 times the saturation threshold (0.6 and 0.9 for roll and pitch,
    whose threshold is already an error of about 53 deg)."""
    cases = cases or {"nominal": {}, "rotor lag 50 ms + sensor delay 30 ms":
                      {"motor_tau": 0.05, "sensor_delay": 0.03}}
    out = []
    for label, kw in cases.items():
        pred = analyse_limit_cycles(controller, channels, **kw)
        for ch in channels:
            p = pred[ch]
            if p.cycles:
                amps = [f * p.cycles[0].amplitude for f in (0.3, 0.7, 1.0)]
            else:
                amps = [f * p.threshold for f in ((0.6, 0.9) if ch in ("phi", "theta")
                                                  else (0.6, 1.2))]
            starts, results = [], []
            for a in amps:
                r = simulate_cycle(controller, ch, a, t_final, **kw)
                starts.append((a, r["amplitude"], r["frequency_rad_s"], r["oscillating"]))
                results.append(r["result"])
            out.append(CycleCheck(label, ch, p.cycles, p.threshold, starts, results))
    return out
