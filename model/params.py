"""Vehicle and load parameters of the variable-mass quadrotor (paper Table 1 and Section 2).

Plain frozen data with SI units in the comments. Everything is validated on construction so
that a bad value fails where it is written, with the field name and the allowed range."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

from ..validation import RANGES, InputError, check_types, checked, choice, number
from .graph_parameters import structural

__all__ = ["LoadRelease", "VehicleParams", "check_range", "check_choice", "ARM_MODELS",
           "KINEMATICS", "RELEASE_KINDS", "PAYLOADS", "VEHICLE_UNITS", "VEHICLE_NOTES"]

ARM_MODELS = ("paper", "rigid")
RELEASE_KINDS = ("none", "ramp", "drop")
# The payload: "rigid" (the paper's load, on board, released by ``release``) or, in addition,
# "suspended": a point mass on a cable from the centre of mass (model/payload.py).
PAYLOADS = ("rigid", "suspended")
# "paper": Euler-angle rates stand in for the body rates (Eqs. 8-11, the reproduction);
# "rigid-body": body rates with Euler's equations and Z-Y-X kinematics (docs/model.md).
KINEMATICS = ("paper", "rigid-body")


def check_range(name: str, value: Any, lo: float | None = None, hi: float | None = None,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as float or raise ``InputError`` (a ``ValueError``) naming ``name``
    and the allowed range: :func:`quadadrc.validation.number`.

    Examples
    --------
    >>> check_range("arm", 0.15, 0.0, None, lo_open=True)
    0.15
    """
    return number(name, value, lo, hi, lo_open, hi_open)


def check_choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise ``InputError`` naming ``name``.

    Examples
    --------
    >>> check_choice("kinematics", "paper", KINEMATICS)
    'paper'
    """
    return choice(name, value, allowed)


@dataclass(frozen=True)
class LoadRelease:
    """Load-release profile: the part of the load released by time t, Δm(t).

    The released mass goes from 0 at ``t_start`` to ``load_mass - final_load`` at ``t_end``
    along a quintic smoothstep (C2, so CVODES sees no kink in the acceleration).
    ``kind="drop"``: the same mass released at once at ``t_start`` (a step; ``t_end`` is not
    used). ``kind="none"`` keeps the whole load on board.

    Examples
    --------
    >>> LoadRelease(kind="ramp", final_load=0.5, t_start=2.0, t_end=8.0).kind
    'ramp'
    """

    kind: str = "none"        # "none" | "ramp" | "drop"
    final_load: float = 0.0   # kg, load still on board after the release (ramp, drop)
    t_start: float = 2.0      # s, release starts
    t_end: float = 8.0        # s, release ends

    def __post_init__(self) -> None:
        choice("release.kind", self.kind, RELEASE_KINDS)
        check_range("release.final_load", self.final_load, 0.0, None)
        check_range("release.t_start", self.t_start, 0.0, None)
        t_end = check_range("release.t_end", self.t_end, 0.0, None)
        if self.kind == "ramp" and t_end <= self.t_start:
            raise InputError(f"release.t_end = {t_end:g} must be greater than "
                             f"release.t_start = {self.t_start:g}")


_VALIDATED: set = set()       # value tuples of VehicleParams that passed the checks


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the load-carrying quadrotor.

    Defaults are the paper's Table 1 and Case Study 1; the values the paper does not give
    (load centroid height, yaw reaction coefficient, rotor lift limits) are documented choices,
    see ``docs/model.md``.

    Examples
    --------
    >>> p = VehicleParams()
    >>> p.total_mass
    8.0
    >>> VehicleParams(load_mass=-1.0)
    Traceback (most recent call last):
    ...
    quadadrc.validation.InputError: load_mass = -1 is out of range; allowed range [0, 6]
    """

    vehicle_mass: float = 5.0     # kg, M of Table 1 (frame, rotors, battery)
    load_mass: float = 3.0        # kg, load on board at t = 0 (Case Study 1)
    max_load: float = 6.0         # kg, largest load the vehicle is rated for
    Ix: float = 0.8               # kg m^2, Table 1
    Iy: float = 0.8               # kg m^2, Table 1
    Iz: float = 1.5               # kg m^2, Table 1
    arm: float = 0.15             # m, l of Table 1: lever arm of the rotor lifts about x and y
    drag: float = 0.21            # N s/m (translation), N m s/rad (yaw); k_f of Table 1, linear
    g: float = 9.8                # m/s^2, Table 1
    load_centroid_z: float = -0.20  # m, z_c: body-z of the released load's centroid (below frame)
    lift_coeff: float = 1.0       # -, b1 of Eqs. 9/12 (lifts are already forces)
    yaw_coeff: float = 0.06       # m, b2 of Eqs. 10/12: rotor reaction torque per newton of lift
    lift_max: float = 60.0        # N, largest lift of one rotor (lower limit is 0 N)
    arm_model: str = "paper"      # "paper": arm sqrt(l^2 + z_a^2) (Eq. 9); "rigid": arm l
    # "paper": Euler rates as body rates (Eqs. 8-11); "rigid-body": body rates p, q, r with
    # Euler's equations and eta' = W(eta)^-1 omega (Z-Y-X)
    kinematics: str = "paper"
    release: LoadRelease = field(default_factory=LoadRelease)
    # -- beyond the paper (issue 13; every default leaves the paper's model unchanged) --
    # Rotors: a first-order lag from the commanded to the actual lift when motor_tau > 0 (the
    # four lifts are then states), with each lift's rate limited to lift_rate_max.
    # s, lag time constant; 0: the lift is the command (a lag's states exist when > 0)
    motor_tau: float = structural(0.0, lambda tau: tau > 0.0)
    lift_rate_max: float = 1e4      # N/s, rate limit of each actual lift (lag only)
    lift_noise_std: float = 0.0     # N, std of white noise on each lift, held (noise_hold)
    # Sensors: what the observers see is the true output plus bias plus held white noise,
    # delayed by sensor_delay (a second-order Pade approximation; its states exist when > 0).
    sensor_noise_z: float = 0.0     # m, std on the measured altitude
    sensor_noise_att: float = 0.0   # rad, std on each measured angle
    sensor_bias_z: float = 0.0      # m
    sensor_bias_phi: float = 0.0    # rad
    sensor_bias_theta: float = 0.0  # rad
    sensor_bias_psi: float = 0.0    # rad
    sensor_delay: float = structural(0.0, lambda d: d > 0.0)   # s (> 0: Pade states)
    # Wind moments: the translational drag acts at the centre of pressure, pressure_center_z
    # above the centre of mass along body z; off the centre it tilts the vehicle (0: the
    # paper's model, where the drag has no moment).
    pressure_center_z: float = 0.0  # m
    # Suspended payload (payload = "suspended"): a point mass on a cable of cable_length from
    # the vehicle's centre of mass, swinging in two angles, cut at cable_cut_time.
    payload: str = "rigid"
    payload_mass: float = 1.0       # kg
    cable_length: float = 1.0       # m
    swing_angle: float = 0.0        # rad, initial cable angle in the x-z plane
    # m, the hook along body z from the centre of mass (< 0: below it; off the centre the
    # cable tilts the vehicle, a term of the graph only then)
    hook_z: float = structural(0.0, lambda h: h != 0.0)
    cable_cut_time: float = 1e9     # s, the cable is cut then (1e9: never)

    def __post_init__(self) -> None:
        # A loop of simulate() calls builds the same few vehicles again and again: a set of
        # values that passed once passes again (the key holds the exact types, so 1 and 1.0
        # or True are told apart).
        try:
            key = tuple((type(v), v) for v in (getattr(self, n) for n in _FIELD_NAMES))
            hash(key)
        except TypeError:              # an unhashable value: the checks below say what
            key = None
        if key is not None and key in _VALIDATED:
            return
        self._check()
        if key is not None:
            if len(_VALIDATED) > 1024:
                _VALIDATED.clear()
            _VALIDATED.add(key)

    def _check(self) -> None:
        checked("vehicle_mass", self.vehicle_mass)
        checked("max_load", self.max_load)
        check_range("load_mass", self.load_mass, 0.0, self.max_load)
        for name in ("Ix", "Iy", "Iz", "arm", "drag", "g", "lift_coeff", "yaw_coeff"):
            checked(name, getattr(self, name))
        check_range("load_centroid_z", self.load_centroid_z, -2.0, 2.0)
        # The rotors must at least hold the heaviest rated vehicle in hover.
        check_range("lift_max", self.lift_max, self.hover_lift(self.vehicle_mass + self.max_load),
                    RANGES["lift_max"].hi, lo_open=True)
        check_choice("arm_model", self.arm_model, ARM_MODELS)
        check_choice("kinematics", self.kinematics, KINEMATICS)
        for n in ("motor_tau", "lift_rate_max", "sensor_noise_z", "sensor_noise_att",
                  "sensor_bias_z", "sensor_bias_phi", "sensor_bias_theta", "sensor_bias_psi",
                  "sensor_delay", "pressure_center_z", "payload_mass", "cable_length",
                  "swing_angle", "hook_z",
                  "cable_cut_time"):
            checked(n, getattr(self, n))
        number("lift_noise_std", self.lift_noise_std, 0.0, self.lift_max, unit="N")
        check_choice("payload", self.payload, PAYLOADS)
        if not isinstance(self.release, LoadRelease):
            raise InputError("release must be a LoadRelease")
        check_types(self)            # the rest (after the ranges, whose messages say more)
        if self.release.kind != "none":   # a ramp or a drop cannot leave more than it had
            check_range("release.final_load", self.release.final_load, 0.0, self.load_mass)

    @property
    def rotor_lag(self) -> bool:
        """Whether the lifts are states (a structural fact: it decides the state vector)."""
        return self.motor_tau > 0.0

    def hover_lift(self, mass: float | None = None) -> float:
        """One rotor's lift in level hover, m g / 4 [N], at ``mass`` (default the take-off
        mass)."""
        return (self.total_mass if mass is None else mass) * self.g / 4.0

    @property
    def total_mass(self) -> float:
        """Take-off mass M_total = vehicle + load [kg] (the M of Eq. 6)."""
        return self.vehicle_mass + self.load_mass

    @property
    def released_mass_max(self) -> float:
        """Mass released by the end of the profile [kg]."""
        if self.release.kind == "none":
            return 0.0
        return self.load_mass - self.release.final_load

    def with_overrides(self, **overrides: Any) -> "VehicleParams":
        """Copy with fields replaced; unknown names raise ``ValueError`` listing the fields."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise InputError(f"unknown vehicle parameter {unknown[0]!r}; allowed: "
                             + ", ".join(sorted(names)))
        return replace(self, **overrides)


_FIELD_NAMES = tuple(f.name for f in fields(VehicleParams))

# The unit of every field (SI; "-" for pure numbers and choices): the report's vehicle table
# and the vehicle files' comments read it here.
VEHICLE_UNITS = {
    "vehicle_mass": "kg", "load_mass": "kg", "max_load": "kg", "Ix": "kg m²", "Iy": "kg m²",
    "Iz": "kg m²", "arm": "m", "drag": "N s/m", "g": "m/s²", "load_centroid_z": "m",
    "lift_coeff": "-", "yaw_coeff": "m", "lift_max": "N", "arm_model": "-", "kinematics": "-",
    "release": "-", "motor_tau": "s", "lift_rate_max": "N/s", "lift_noise_std": "N",
    "sensor_noise_z": "m", "sensor_noise_att": "rad", "sensor_bias_z": "m",
    "sensor_bias_phi": "rad", "sensor_bias_theta": "rad", "sensor_bias_psi": "rad",
    "sensor_delay": "s", "pressure_center_z": "m", "payload": "-", "payload_mass": "kg",
    "cable_length": "m", "swing_angle": "rad", "hook_z": "m", "cable_cut_time": "s",
}
# What the fields mean where the name and unit do not say it all: the comments of vehicle files
# (model/vehicle_file.py) and the Attributes of VehicleParams' docstring.
VEHICLE_NOTES = {
    "Ix": "moment of inertia about body x", "Iy": "moment of inertia about body y",
    "Iz": "moment of inertia about body z", "g": "gravity",
    "release": "the load's release (each case sets it; not in vehicle files)",
    "sensor_noise_z": "white noise on the measured altitude",
    "sensor_noise_att": "white noise on each measured angle",
    "sensor_bias_z": "constant bias of the measured altitude",
    "sensor_bias_phi": "constant bias of the measured roll",
    "sensor_bias_theta": "constant bias of the measured pitch",
    "sensor_bias_psi": "constant bias of the measured yaw",
    "vehicle_mass": "the frame without load", "load_mass": "load on board at take-off",
    "max_load": "the largest load the vehicle is rated for (sizes lift_max)",
    "arm": "lever arm of the rotor lifts about x and y",
    "drag": "k_f, linear (N m s/rad in yaw)",
    "load_centroid_z": "body z of the load's centroid (< 0: below the frame)",
    "lift_coeff": "lift gain b1 of the paper's mixer",
    "yaw_coeff": "yaw torque per N of lift", "lift_max": "one rotor's largest lift (the "
    "smallest is 0)",
    "arm_model": '"paper" (arm sqrt(l^2 + z_a^2), Eq. 9) or "rigid" (arm l)',
    "kinematics": '"paper" or "rigid-body"', "motor_tau": "rotor lag (0: ideal)",
    "lift_rate_max": "rotor lift rate limit (with the lag)",
    "lift_noise_std": "white noise on each lift", "sensor_delay": "Pade, 2nd order",
    "pressure_center_z": "centre of pressure above the centre of mass",
    "payload": '"rigid" or "suspended"', "payload_mass": "suspended",
    "cable_length": "suspended", "swing_angle": "initial cable angle",
    "hook_z": "hook along body z (< 0: below the centre of mass)",
    "cable_cut_time": "1e9: never",
}


def _attributes_doc() -> str:
    """VehicleParams' fields with their defaults, units and meaning, for ``help()``."""
    d = VehicleParams()
    out = ["    Attributes", "    ----------"]
    for f in fields(VehicleParams):
        v = getattr(d, f.name)
        unit = VEHICLE_UNITS[f.name]
        out.append(f"    {f.name} : {type(v).__name__}, default {v!r}"
                   + ("" if unit == "-" else f" [{unit}]"))
        if f.name in VEHICLE_NOTES:
            out.append(f"        {VEHICLE_NOTES[f.name]}")
    return "\n".join(out) + "\n\n"


if VehicleParams.__doc__ and "    Examples\n" in VehicleParams.__doc__:   # not under -OO
    VehicleParams.__doc__ = VehicleParams.__doc__.replace("    Examples\n",
                                                          _attributes_doc() + "    Examples\n", 1)
