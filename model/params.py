"""Vehicle and load parameters of the variable-mass quadrotor (paper Table 1 and Section 2).

Plain frozen data with SI units in the comments. Everything is validated on construction so
that a bad value fails where it is written, with the field name and the allowed range."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

from ..validation import InputError, check_types, choice, number

__all__ = ["LoadRelease", "VehicleParams", "check_range", "check_choice", "ARM_MODELS",
           "KINEMATICS"]

ARM_MODELS = ("paper", "rigid")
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
    ``kind="none"`` keeps the whole load on board.

    Examples
    --------
    >>> LoadRelease(kind="ramp", final_load=0.5, t_start=2.0, t_end=8.0).kind
    'ramp'
    """

    kind: str = "none"        # "none" | "ramp"
    final_load: float = 0.0   # kg, load still on board after t_end (ramp only)
    t_start: float = 2.0      # s, release starts
    t_end: float = 8.0        # s, release ends

    def __post_init__(self) -> None:
        if self.kind not in ("none", "ramp"):
            raise InputError(f"release.kind = {self.kind!r} is not known; allowed 'none', 'ramp'")
        check_range("release.final_load", self.final_load, 0.0, None)
        check_range("release.t_start", self.t_start, 0.0, None)
        t_end = check_range("release.t_end", self.t_end, 0.0, None)
        if self.kind == "ramp" and t_end <= self.t_start:
            raise InputError(f"release.t_end = {t_end:g} must be greater than "
                             f"release.t_start = {self.t_start:g}")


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

    def __post_init__(self) -> None:
        check_range("vehicle_mass", self.vehicle_mass, 0.0, None, lo_open=True)
        check_range("max_load", self.max_load, 0.0, None)
        check_range("load_mass", self.load_mass, 0.0, self.max_load)
        for name in ("Ix", "Iy", "Iz", "arm"):
            check_range(name, getattr(self, name), 0.0, None, lo_open=True)
        check_range("drag", self.drag, 0.0, None)
        check_range("g", self.g, 0.0, None, lo_open=True)
        check_range("load_centroid_z", self.load_centroid_z, -2.0, 2.0)
        check_range("lift_coeff", self.lift_coeff, 0.0, None, lo_open=True)
        check_range("yaw_coeff", self.yaw_coeff, 0.0, None, lo_open=True)
        # The rotors must at least hold the heaviest rated vehicle in hover.
        hover_min = (self.vehicle_mass + self.max_load) * self.g / 4.0
        check_range("lift_max", self.lift_max, hover_min, None, lo_open=True)
        check_choice("arm_model", self.arm_model, ARM_MODELS)
        check_choice("kinematics", self.kinematics, KINEMATICS)
        if not isinstance(self.release, LoadRelease):
            raise InputError("release must be a LoadRelease")
        check_types(self)            # the rest (after the ranges, whose messages say more)
        if self.release.kind == "ramp":
            check_range("release.final_load", self.release.final_load, 0.0, self.load_mass)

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
