"""Every controller against the disturbances beyond the paper's, each seen alone in hover.

The hover case (``quadadrc.sim.case_study.HOVER``) starts at the closed loop's equilibrium at
6 m, so what a run shows is the disturbance's effect alone. :data:`SCENARIOS` are the
report's set: moderate
Dryden turbulence and a gust (with the centre of pressure 5 cm above the centre of mass, so
that the wind also tilts the vehicle), a dropped load as it is and through lagging rotors or a
sensor delay, a step of sensor bias alone and through lag and delay together, sensor noise,
and a swinging payload hung at the centre of mass and below it. :func:`disturbance_study`
runs them and returns the peak and integrated deviations; :func:`rank_controllers` orders
the controllers by them (the rule is in its docstring), and :func:`robustness_map` runs a
campaign over wind speed and payload mass for the controllers it is given.

Examples
--------
>>> s = SCENARIOS["gust"]
>>> s.overrides["wind"], s.overrides["gust_amplitude"]
('gust', 4.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...deprecation import renamed
from ...model.dynamics import CHANNELS
from ..linear import analyse
from . import steps
from .campaign import campaign
from .cases import simulate

__all__ = ["DisturbanceCase", "SCENARIOS", "Deviation", "DisturbanceStudy", "disturbance_study",
           "rank_controllers", "RobustnessMap", "robustness_map", "CENTRE_OF_PRESSURE",
           "MARGIN_CASES", "lag_and_delay_margins"]

CENTRE_OF_PRESSURE = 0.05      # m above the centre of mass: the wind scenarios' drag arm


@dataclass(frozen=True)
class DisturbanceCase:
    """One disturbance on the hover case: a label and the ``simulate`` overrides. Named
    ``Scenario`` up to 0.1.0; a scenario is a campaign's member
    (``quadadrc.analysis.studies.campaign.Scenario``)."""

    label: str
    overrides: dict = field(default_factory=dict)


# Old names kept for one release (removed in 0.3.0): old -> new. Not in __all__; reading
# one warns.
_RENAMED = {"Scenario": "DisturbanceCase"}


__getattr__ = renamed(__name__, _RENAMED, globals(),
                      "Scenario is a campaign's member, "
                      "quadadrc.analysis.studies.campaign.Scenario")


_WIND = {"pressure_center_z": CENTRE_OF_PRESSURE}
SCENARIOS: dict[str, DisturbanceCase] = {
    "dryden": DisturbanceCase(
        "Dryden turbulence, W20 = 6 m/s (moderate)",
        {"wind": "dryden", "wind_speed": 6.0} | _WIND),
    "gust": DisturbanceCase(
        "1 − cos gust of 4 m/s over 1 s at 2 s, on a 2 m/s wind",
        {"wind": "gust", "wind_speed": 2.0, "gust_amplitude": 4.0, "gust_start": 2.0,
         "gust_duration": 1.0} | _WIND),
    "drop": DisturbanceCase(
        "3 kg load dropped at once at 5 s (ideal rotors, sensors)",
        {"drop_time": 5.0}),
    "drop-lag": DisturbanceCase(
        "the drop through rotors lagging with τ = 50 ms",
        {"drop_time": 5.0, "motor_tau": 0.05}),
    "drop-delay": DisturbanceCase(
        "the drop seen through a 30 ms sensor delay",
        {"drop_time": 5.0, "sensor_delay": 0.03}),
    "bias": DisturbanceCase(
        "0.5° roll sensor bias: a step of what the roll observer sees at 0 s",
        {"sensor_bias_phi": math.radians(0.5)}),
    "bias-lag-delay": DisturbanceCase(
        "the bias step through 50 ms rotor lag and a 30 ms sensor delay together",
        {"sensor_bias_phi": math.radians(0.5), "motor_tau": 0.05, "sensor_delay": 0.03}),
    "noise": DisturbanceCase(
        "sensor noise: 2 cm on z, 0.3° on each angle, held 10 ms",
        {"sensor_noise_z": 0.02, "sensor_noise_att": math.radians(0.3)}),
    "payload": DisturbanceCase(
        "1.5 kg payload on a 1 m cable, released from 20° swing, cut at 12 s",
        {"payload": "suspended", "payload_mass": 1.5, "cable_length": 1.0,
         "swing_angle": math.radians(20.0), "cable_cut_time": 12.0}),
    "payload-hook": DisturbanceCase(
        "the same payload hung from a hook 20 cm below the centre of mass",
        {"payload": "suspended", "payload_mass": 1.5, "cable_length": 1.0,
         "swing_angle": math.radians(20.0), "cable_cut_time": 12.0, "hook_z": -0.2}),
}


@dataclass(frozen=True)
class Deviation:
    """What one run did: peaks of |y - r| per channel (m, rad), the IAE of the altitude
    [m s] and of the three angles summed [rad s], the peak lift [N] and the exit status."""

    scenario: str
    controller: str
    status: str
    peak: dict
    iae_z: float
    iae_attitude: float
    peak_lift: float

    def as_dict(self) -> dict:
        return {"scenario": self.scenario, "controller": self.controller,
                "status": self.status, "peak": self.peak, "iae_z": self.iae_z,
                "iae_attitude": self.iae_attitude, "peak_lift": self.peak_lift}


@dataclass(frozen=True)
class DisturbanceStudy:
    """Every (scenario, controller) :class:`Deviation`, and the runs themselves."""

    deviations: list
    results: dict                 # (scenario, controller) -> SimResult
    t_final: float
    labels: dict                  # scenario -> its label

    def get(self, scenario: str, controller: str) -> Deviation:
        return next(d for d in self.deviations
                    if d.scenario == scenario and d.controller == controller)


def _deviation(scenario: str, controller: str, r) -> Deviation:
    """The peaks of |y - r| per channel, and the IAE and peak lift of ``r.metrics``."""
    peak = {}
    for ch in CHANNELS:
        e = np.abs(r[ch] - r[f"{ch}_ref"])
        peak[ch] = float(np.max(e)) if np.all(np.isfinite(e)) else math.nan
    m = r.metrics
    return Deviation(scenario, controller, r.status, peak, m["z"]["iae"],
                     sum(m[ch]["iae"] for ch in ("phi", "theta", "psi")), m["peak_lift"])


def disturbance_study(controllers=("bp-aladrc", "ladrc", "dsadrc"), scenarios=None,
                      t_final: float = 20.0, seed: int = 0,
                      progress=None) -> DisturbanceStudy:
    """Run every controller on the hover case under every scenario (``SCENARIOS`` by
    default; a dict name -> :class:`DisturbanceCase`). ``progress``: the runs passed through
    it (tqdm's signature, True for tqdm's bar; :func:`quadadrc.analysis.studies.steps`),
    default quiet."""
    scenarios = SCENARIOS if scenarios is None else scenarios
    devs, results = [], {}
    pairs = [(name, sc, c) for name, sc in scenarios.items() for c in controllers]
    for name, sc, c in steps(progress, pairs, "disturbance runs"):
        r = simulate("hover", c, t_final=t_final, seed=seed, **sc.overrides)
        results[(name, c)] = r
        devs.append(_deviation(name, c, r))
    return DisturbanceStudy(devs, results, t_final,
                            {n: sc.label for n, sc in scenarios.items()})


def rank_controllers(study: DisturbanceStudy, floor: float = 1e-6) -> list[tuple[str, float]]:
    """Controllers from best to worst with their score: the geometric mean, over the
    (scenario, IAE) pairs the disturbances reach (the altitude IAE and the summed attitude
    IAE of each scenario, where the largest is above ``floor``: a drop does not tilt the
    vehicle), of each controller's IAE divided by the best controller's there. 1 is best
    everywhere; a geometric mean keeps one extreme scenario from deciding alone; a failed run
    scores infinity."""
    names = list(dict.fromkeys(d.controller for d in study.deviations))
    scen = list(dict.fromkeys(d.scenario for d in study.deviations))
    logs: dict[str, list[float]] = {c: [] for c in names}
    for s in scen:
        for key in ("iae_z", "iae_attitude"):
            vals = {c: getattr(study.get(s, c), key) if study.get(s, c).status == "ok"
                    else math.inf for c in names}
            finite = [v for v in vals.values() if math.isfinite(v)]
            if finite and max(finite) <= floor:
                continue
            best = min(vals.values())
            for c in names:
                logs[c].append(math.log(vals[c] / best) if math.isfinite(vals[c])
                               else math.inf)
    score = {c: math.exp(sum(v) / len(v)) if v else 1.0 for c, v in logs.items()}
    return sorted(score.items(), key=lambda kv: kv[1])


@dataclass(frozen=True)
class RobustnessMap:
    """Campaign rows over (wind_speed, payload_mass) per controller."""

    wind_speeds: list
    payload_masses: list
    rows: dict                    # controller -> campaign rows
    spec: dict                    # the campaign specification (without the controller)


# The vehicles whose margins the report gives beside the runs: the rotor lag and the sensor
# delay of the scenarios enter the linearisation as states (docs/model.md).
MARGIN_CASES: dict[str, dict] = {"ideal rotors and sensors": {},
                                 "rotor lag τ = 50 ms": {"motor_tau": 0.05},
                                 "sensor delay 30 ms": {"sensor_delay": 0.03},
                                 "both": {"motor_tau": 0.05, "sensor_delay": 0.03}}


def lag_and_delay_margins(controllers, progress=None) -> dict:
    """{(controller, label of :data:`MARGIN_CASES`): the hover loop's linear analysis
    (``analyse(controller, "hover", **overrides)``)}: what the rotor lag and the sensor
    delay cost each controller's margins."""
    items = [(c, label) for c in controllers for label in MARGIN_CASES]
    return {(c, label): analyse(c, "hover", **MARGIN_CASES[label])
            for c, label in steps(progress, items, "margins with lag and delay",
                                  total=len(items))}


def robustness_map(controllers, wind_speeds=(1.0, 3.0, 5.0, 7.0, 9.0),
                   payload_masses=(0.25, 0.5, 1.0, 2.0, 3.0), t_final: float = 10.0,
                   workers: int = 1, progress=None) -> RobustnessMap:
    """A grid campaign per controller on the hover case: Dryden turbulence at each wind
    speed (centre of pressure as in :data:`SCENARIOS`) with a suspended payload of each mass
    on a 1 m cable, released from a 10° swing. ``progress``: the controllers' campaigns
    passed through it (as in :func:`disturbance_study`)."""
    spec = {"case": "hover", "seed": 0,
            "fixed": {"t_final": t_final, "wind": "dryden", "payload": "suspended",
                      "cable_length": 1.0, "swing_angle": math.radians(10.0)} | _WIND,
            "grid": {"wind_speed": list(wind_speeds), "payload_mass": list(payload_masses)}}
    rows = {}
    for c in steps(progress, controllers, "robustness map (a campaign per controller)"):
        run = campaign(spec | {"name": f"wind-payload-{c}", "controller": c}, workers=workers)
        rows[c] = run.rows
    return RobustnessMap(list(wind_speeds), list(payload_masses), rows, spec)
