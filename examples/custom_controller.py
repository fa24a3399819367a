"""A user's own controller in one file, and every capability of the toolkit run on it.

The controller: a PID per channel (z, phi, theta, psi) with the derivative taken on a
first-order filtered measurement and reference feed-forward, tuned by pole placement on the
channel's double integrator y'' = b0 u: the characteristic polynomial
(s + wc)^3 = s^3 + 3 wc s^2 + 3 wc^2 s + wc^3 gives kd = 3 wc, kp = 3 wc^2, ki = wc^3. Altitude
adds gravity; the tilt compensation and the Eq.-12 allocation are the toolkit's.

It implements the controller interface (``quadadrc.controllers.Controller``) directly, not by
inheriting LADRC: a frozen parameter dataclass (whose numbers become parameters of the graph
the toolkit builds once), ``state_names``, ``initial_state``, ``law``, ``describe`` and
``rebuild``. It has no ``tuning`` or ``leso`` capability: the toolkit's ZOH observer
discretisation and the decoupled allocation refuse it with a message naming what is missing.

Run it (``python examples/custom_controller.py [--out DIR]``): Case 1 in continuous time and
sampled at 100 Hz, the linearisation at hover with the loops' margins, a small campaign over the
load, and the generated C of its discrete step. From the CLI::

    quadadrc simulate --import examples/custom_controller.py --controller pid --out out
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import casadi as ca
import numpy as np

import quadadrc
from quadadrc.controllers import CHANNELS, ControlLaw, ControllerInputs
from quadadrc.model.params import VehicleParams, check_range


@dataclass(frozen=True)
class PIDGains:
    """One channel: closed-loop bandwidth wc [rad/s] (triple pole at -wc) and the input gain
    b0 the law divides by (the plant's y'' = b0 u)."""

    wc: float
    b0: float

    def __post_init__(self) -> None:
        check_range("wc", self.wc, 0.0, None, lo_open=True)
        check_range("b0", self.b0, 0.0, None, lo_open=True)

    @property
    def kp(self):
        return 3.0 * self.wc ** 2

    @property
    def ki(self):
        return self.wc ** 3

    @property
    def kd(self):
        return 3.0 * self.wc


@dataclass(frozen=True)
class PIDParams:
    """The PID's numbers (each a parameter of the toolkit's graph) and its options."""

    z: PIDGains = field(default_factory=lambda: PIDGains(2.0, 1.0))
    phi: PIDGains = field(default_factory=lambda: PIDGains(2.5, 0.15))
    theta: PIDGains = field(default_factory=lambda: PIDGains(2.5, 0.15))
    psi: PIDGains = field(default_factory=lambda: PIDGains(2.0, 1.0))
    filter_tau: float = 0.02          # s, first-order filter of the measured output
    windup_tau: float = 0.1           # s, back-calculation anti-windup time constant
    mass: float = 8.0                 # kg, mass converting the altitude command into lift
    tilt_compensation: bool = True
    tilt_floor: float = 0.2
    allocation: str = "paper"

    def __post_init__(self) -> None:
        check_range("filter_tau", self.filter_tau, 0.0, 1.0, lo_open=True)
        check_range("windup_tau", self.windup_tau, 0.0, 10.0, lo_open=True)
        check_range("mass", self.mass, 0.0, None, lo_open=True)


class PID:
    """PID with a filtered derivative on every channel.

    States per channel: the integral of the error and the filtered output yf
    (yf' = (y - yf) / tau, so (y - yf) / tau estimates y'). Anti-windup by back-calculation:
    while a rotor saturates, the integral is driven by b0 (u_applied - u) / (ki tau_aw) as
    well, so it stops growing (the law sees the control the rotors really applied).
    """

    name = "pid"
    params_class = PIDParams

    def __init__(self, vehicle: VehicleParams, params: PIDParams | None = None,
                 seed: int | None = None):
        self.vehicle, self.seed = vehicle, seed
        self.params = params or PIDParams(mass=vehicle.total_mass)

    # Options read through params (never copied: the toolkit builds the graph once with the
    # numbers of params as symbols).
    @property
    def tilt_compensation(self):
        return self.params.tilt_compensation

    @property
    def tilt_floor(self):
        return self.params.tilt_floor

    @property
    def allocation(self):
        return self.params.allocation

    def rebuild(self, vehicle=None, seed=None, **params) -> "PID":
        return PID(vehicle or self.vehicle, replace(self.params, **params),
                   self.seed if seed is None else seed)

    def state_names(self):
        return tuple(f"{k}_{ch}" for ch in CHANNELS for k in ("int", "yf"))

    def initial_state(self, y0):
        return np.ravel([[0.0, y0[i]] for i in range(len(CHANNELS))])

    def law(self, inp: ControllerInputs) -> ControlLaw:
        p = self.params
        u, rates, err = [], [], []
        for i, ch in enumerate(CHANNELS):
            gains = getattr(p, ch)
            integral, yf = inp.xc[2 * i], inp.xc[2 * i + 1]
            r, rd, rdd = inp.ref[i, 0], inp.ref[i, 1], inp.ref[i, 2]
            e = r - inp.y[i]
            y_dot = (inp.y[i] - yf) / p.filter_tau
            a = rdd + gains.kp * e + gains.ki * integral + gains.kd * (rd - y_dot)
            if ch == "z":
                a = a + self.vehicle.g          # the altitude command holds gravity
            u.append(a / gains.b0)
            rates.append(y_dot)
            err.append(e)
        u = ca.vertcat(*u)

        def xc_dot(u_applied):
            dx = []
            for i, ch in enumerate(CHANNELS):
                gains = getattr(p, ch)
                yf = inp.xc[2 * i + 1]
                back = gains.b0 * (u_applied[i] - u[i]) / (gains.ki * p.windup_tau)
                dx += [err[i] + back, (inp.y[i] - yf) / p.filter_tau]
            return ca.vertcat(*dx)

        return ControlLaw(u=u, mass=p.mass, xc_dot=xc_dot, rates=ca.vertcat(*rates))

    def describe(self):
        return {"name": self.name} | asdict(self.params)


quadadrc.register_controller("pid", PID)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=None, help="folder for the generated C (default: temporary)")
    a = ap.parse_args()
    pid = quadadrc.controller("pid")

    print("1. Case 1 in continuous time (the object and the registered name alike)")
    r = quadadrc.simulate(1, pid)
    assert r.ok and quadadrc.simulate(1, "pid").metrics == r.metrics
    for ch in CHANNELS:
        m = r.metrics[ch]
        print(f"   {ch:<6} settling {m['settling_time']:.2f} s, overshoot {m['overshoot']:.1f} %")

    print("2. sampled at 100 Hz (forward Euler of its states)")
    rs = quadadrc.simulate(1, pid, ts=0.01)
    print(f"   status {rs.status}, altitude settles in {rs.metrics['z']['settling_time']:.2f} s")
    try:
        quadadrc.simulate(1, pid, ts=0.01, discretization="zoh", t_final=1.0)
    except ValueError as exc:
        print(f"   zoh refused: {exc}")

    print("3. linearised at hover")
    from quadadrc.analysis.linear import analyse
    res = analyse(pid, "hover")
    print(f"   whole loop stable: {res.stable} (largest real part "
          f"{res.max_real_part:.3f} 1/s)")
    for ch, c in res.channels.items():
        print(f"   {ch:<6} phase margin {c.phase_margin_deg:.1f} deg, gain margin "
              f"{c.gain_margin_db:.1f} dB, crossover {c.gain_crossover_rad_s:.2f} rad/s")

    print("4. a campaign over the load on board")
    run = quadadrc.campaign({"name": "pid-load", "controller": "pid",
                             "grid": {"load_mass": [0.0, 1.5, 3.0, 4.5, 6.0]},
                             "imports": (str(Path(__file__).resolve()),),
                             "allow_imports": True}, workers=2)   # this file: code
    st = sorted((row["params"]["load_mass"], row["metrics"]["z"]["settling_time"])
                for row in run.rows)
    print("   altitude settling [s] by load [kg]: "
          + ", ".join(f"{m:g} kg {t:.2f}" for m, t in st))

    print("5. the generated C of its 100 Hz step")
    from quadadrc.outdir import OutputDir
    from quadadrc.sim.codegen import generate
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out or tmp)
        info = generate(pid, OutputDir(out), 0.01)
        print(f"   {len(info['files'])} files in {out if a.out else 'a temporary folder'}, "
              f"{info['n_states']} states, {info['n_instructions']} operations per step")
    print("done")


if __name__ == "__main__":
    main()
