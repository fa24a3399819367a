"""
Writing your own controller
===========================

A user's own controller in one file, and every capability of the toolkit run on it.

The controller: a PID per channel (z, φ, θ, ψ) with the derivative taken on a first-order
filtered measurement and reference feed-forward, tuned by pole placement on the channel's
double integrator y'' = b0 u: the characteristic polynomial
(s + wc)³ = s³ + 3 wc s² + 3 wc² s + wc³ gives kd = 3 wc, kp = 3 wc², ki = wc³. Altitude adds
gravity; the tilt compensation and the Eq.-12 allocation are the toolkit's.

It implements the controller interface (``quadadrc.controllers.Controller``) directly, not by
inheriting LADRC: a frozen parameter dataclass (whose numbers become parameters of the graph
the toolkit builds once), ``state_names``, ``initial_state``, ``law``, ``describe`` and
``rebuild``. It has no ``tuning`` or ``leso`` capability: the toolkit's ZOH observer
discretisation and the decoupled allocation refuse it with a message naming what is missing.

Run it (``python examples/custom_controller.py [--out DIR]``): Case 1 in continuous time and
sampled at 100 Hz, the linearisation at hover with the loops' margins, a small campaign over
the load, and the generated C of its discrete step. The same file is what the command line
imports::

    quadadrc simulate --import examples/custom_controller.py --controller pid --out out

Imported (``--import``, a campaign's ``import``), the file defines and registers the
controller and nothing more: everything that runs it sits under
``if __name__ == "__main__":``.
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

# %%
# The parameters
# --------------
# One frozen dataclass per channel and one for the controller. Every number in them becomes
# a parameter of the CasADi graph the toolkit builds once per structure, so a campaign over
# ``wc`` or the load costs no rebuild. ``check_range`` refuses a bad value with a message
# naming the field.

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


# %%
# The controller
# --------------
# ``law`` receives CasADi symbols (time, the controller's own states ``xc``, the measured
# outputs ``y`` and the references with their two derivatives) and returns a ``ControlLaw``:
# the virtual control per channel, the mass converting the altitude command into lift, the
# state derivative given the control the rotors really applied (for the anti-windup), and
# the rate estimates.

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


# %%
# Registering it
# --------------
# After ``register_controller`` the name works wherever a built-in does: ``simulate``,
# ``linearize``, ``campaign``, the command line (with ``--import``).

quadadrc.register_controller("pid", PID)

# %%
# Case 1 in continuous time
# -------------------------
# The object and the registered name give the same run.

if __name__ == "__main__":
    import matplotlib.pyplot as plt  # to run the example, not to import the file

    ap = argparse.ArgumentParser(description="A user's PID controller through the toolkit")
    ap.add_argument("--out", type=Path, default=None,
                    help="folder for the generated C and the figures (default: temporary)")
    args, _ = ap.parse_known_args()
    _tmp = tempfile.TemporaryDirectory()
    out = args.out or Path(_tmp.name)
    out.mkdir(parents=True, exist_ok=True)
    try:
        HERE = Path(__file__).resolve().parent
    except NameError:          # sphinx-gallery runs it without __file__, in its folder
        HERE = Path.cwd()

    pid = quadadrc.controller("pid")
    r = quadadrc.simulate(1, pid)
    assert r.ok and quadadrc.simulate(1, "pid").metrics == r.metrics
    for ch in CHANNELS:
        m = r.metrics[ch]
        print(f"{ch:<6} settling {m['settling_time']:.2f} s, overshoot {m['overshoot']:.1f} %")
    assert abs(r["z"][-1] - 6.0) < 0.02 * 6.0        # the altitude ends in its 2 % band

    ladrc = quadadrc.simulate(1, "ladrc")
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained")
    for ax, ch, unit, k in ((axes[0], "z", "m", 1.0), (axes[1], "phi", "deg", 180 / np.pi)):
        ax.plot(r.t, k * r[ch], label="pid (this file)")
        ax.plot(ladrc.t, k * ladrc[ch], label="ladrc")
        ax.plot(r.t, k * r[f"{ch}_ref"], "k--", lw=1, label="reference")
        ax.set_ylabel(f"{'altitude z' if ch == 'z' else 'roll φ'} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right")
    axes[1].set_xlabel("t [s]")
    axes[1].set_xlim(0, 6)
    fig.suptitle("Case 1: the user's PID beside LADRC (first 6 s)")
    fig.savefig(out / "pid_case1.png")

# %%
# Sampled at 100 Hz
# -----------------
# ``ts`` runs the controller as a sampled-data loop, its states by forward Euler. The ZOH
# observer discretisation needs an observer (the ``leso`` capability) and is refused.

if __name__ == "__main__":
    rs = quadadrc.simulate(1, pid, ts=0.01)
    print(f"status {rs.status}, altitude settles in {rs.metrics['z']['settling_time']:.2f} s")
    assert rs.ok
    try:
        quadadrc.simulate(1, pid, ts=0.01, discretization="zoh", t_final=1.0)
        raise AssertionError("zoh was not refused")
    except ValueError as exc:
        print(f"zoh refused: {exc}")

# %%
# Linearised at hover
# -------------------
# The loop analysis needs nothing of the controller but its law. The gain margin is
# python-control's, at the first phase crossover it finds: below 0 dB it is a gain-reduction
# margin (the loop stays stable down to that factor of its gain; upwards it has no limit).

if __name__ == "__main__":
    from quadadrc.analysis.linear import analyse
    res = analyse(pid, "hover")
    print(f"whole loop stable: {res.stable} (largest real part {res.max_real_part:.3f} 1/s)")
    for ch, c in res.channels.items():
        print(f"{ch:<6} phase margin {c.phase_margin_deg:.1f} deg, gain margin "
              f"{c.gain_margin_db:.1f} dB, crossover {c.gain_crossover_rad_s:.2f} rad/s")
    assert res.stable

# %%
# A campaign over the load
# ------------------------
# The campaign's workers import this file (``imports``), which is code: it runs only with
# ``allow_imports``. Imported, the file registers ``pid`` and stops there.

if __name__ == "__main__":
    loads = [0.0, 1.5, 3.0, 4.5, 6.0]
    run = quadadrc.campaign({"name": "pid-load", "controller": "pid",
                             "grid": {"load_mass": loads},
                             "imports": (str(HERE / "custom_controller.py"),),
                             "allow_imports": True}, workers=2)
    assert len(run.rows) == len(loads) and all(row["status"] == "ok" for row in run.rows)
    st = sorted((row["params"]["load_mass"], row["metrics"]["z"]["settling_time"])
                for row in run.rows)
    print("altitude settling [s] by load [kg]: " + ", ".join(f"{m:g} kg {t:.2f}" for m, t in st))
    fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    ax.plot([m for m, _ in st], [t for _, t in st], "o-")
    ax.set_xlabel("load on board [kg]")
    ax.set_ylabel("altitude settling time (2 %) [s]")
    ax.set_title("Case 1 with the PID: settling against the load")
    ax.grid(alpha=0.3)
    fig.savefig(out / "pid_campaign.png")

# %%
# The generated C of its 100 Hz step
# ----------------------------------
# Observer-free here: the step holds the PID's integrals and filters, the allocation and the
# rotor saturation.

if __name__ == "__main__":
    from quadadrc.sim.codegen import generate
    info = generate(pid, out / "pid_c", 0.01)
    assert all(Path(f).is_file() for f in info["files"])
    print(f"{len(info['files'])} files in {out / 'pid_c'}, {info['n_states']} states, "
          f"{info['n_instructions']} operations per step")
    print("done")
