"""Vehicle files: a user's quadrotor as TOML, read by ``--vehicle FILE`` (``vehicle=`` in the
API, ``fixed.vehicle`` in a campaign file) and written by ``quadadrc vehicle``.

The format (``format = "quadadrc-vehicle/1"``): the fields of
:class:`~quadadrc.model.params.VehicleParams` by name, SI units, the release profile as a
``[release]`` table::

    format = "quadadrc-vehicle/1"
    vehicle_mass = 1.6      # kg, frame without load
    max_load = 0.8          # kg
    load_mass = 0.4         # kg, on board at take-off
    Ix = 0.021              # kg m^2
    ...
    [release]
    kind = "none"

Fields left out keep the paper's values (Table 1; ``quadadrc vehicle`` prints them all, the
template to start from). Nothing read is trusted: the file's size, the TOML, the format tag,
every key (a misspelt one is refused, never ignored) and every value (the types and ranges of
``VehicleParams``, the one validation layer) are checked, and an error names the file and the
field.

Examples
--------
>>> v = load_vehicle({"format": VEHICLE_FORMAT, "vehicle_mass": 1.6, "max_load": 0.8,
...                   "load_mass": 0.4, "lift_max": 12.0})
>>> v.total_mass
2.0
>>> load_vehicle(vehicle_text(v)) == v
True
"""

from __future__ import annotations

import math
import sys
from dataclasses import fields
from pathlib import Path

from ..validation import InputError
from .params import LoadRelease, VehicleParams

__all__ = ["VEHICLE_FORMAT", "MAX_VEHICLE_BYTES", "load_vehicle", "as_vehicle", "vehicle_text"]

VEHICLE_FORMAT = "quadadrc-vehicle/1"
MAX_VEHICLE_BYTES = 1 << 20          # a vehicle file is about 3 kB with its comments

# What each field means, with its unit: the comments of the file ``vehicle_text`` writes.
_UNITS = {
    "vehicle_mass": "kg, the frame without load", "load_mass": "kg, load on board at take-off",
    "max_load": "kg, the largest load the vehicle is rated for (sizes lift_max)",
    "Ix": "kg m^2", "Iy": "kg m^2", "Iz": "kg m^2", "arm": "m, lever arm of the rotor lifts about x and y",
    "drag": "N s/m (translation), N m s/rad (yaw): k_f, linear",
    "g": "m/s^2", "load_centroid_z": "m, body z of the load's centroid (< 0: below the frame)",
    "lift_coeff": "-, lift gain b1 of the paper's mixer", "yaw_coeff": "m, yaw torque per N of lift",
    "lift_max": "N, one rotor's largest lift (the smallest is 0)",
    "arm_model": '"paper" (arm sqrt(l^2 + z_a^2), Eq. 9) or "rigid" (arm l)',
    "kinematics": '"paper" or "rigid-body"', "motor_tau": "s, rotor lag (0: ideal)",
    "lift_rate_max": "N/s, rotor lift rate limit (with the lag)",
    "lift_noise_std": "N, white noise on each lift", "sensor_noise_z": "m",
    "sensor_noise_att": "rad", "sensor_bias_z": "m", "sensor_bias_phi": "rad",
    "sensor_bias_theta": "rad", "sensor_bias_psi": "rad", "sensor_delay": "s (Pade, 2nd order)",
    "pressure_center_z": "m, centre of pressure above the centre of mass",
    "payload": '"rigid" or "suspended"', "payload_mass": "kg (suspended)",
    "cable_length": "m (suspended)", "swing_angle": "rad, initial cable angle",
    "hook_z": "m, hook along body z (< 0: below the centre of mass)",
    "cable_cut_time": "s (1e9: never)",
}
_RELEASE_UNITS = {"kind": '"none", "ramp" or "drop"', "final_load": "kg, on board after it",
                  "t_start": "s", "t_end": "s (ramp)"}


def load_vehicle(spec) -> VehicleParams:
    """A :class:`VehicleParams` from a vehicle file (a path), its text (a string holding a
    ``format`` line) or its table (a dict)."""
    where = "vehicle"
    if isinstance(spec, str) and "\n" in spec and "format" in spec:
        spec = _toml(spec, "vehicle text")
    elif isinstance(spec, (str, Path)):
        where = f"vehicle file {spec}"
        if not str(spec).strip():
            raise InputError("vehicle file '' is empty; give the path of a vehicle file")
        p = Path(spec)
        if p.is_dir():
            raise InputError(f"{where} is a folder; give the path of a vehicle file")
        try:
            if p.stat().st_size > MAX_VEHICLE_BYTES:
                raise InputError(f"{where} is larger than {MAX_VEHICLE_BYTES} bytes: not a "
                                 "vehicle file")
            text = p.read_text()
        except FileNotFoundError:
            raise InputError(f"{where} does not exist") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{where} cannot be read ({type(exc).__name__})") from None
        spec = _toml(text, where)
    if not isinstance(spec, dict):
        raise InputError(f"{where} must be a table of vehicle parameters")
    if spec.get("format") != VEHICLE_FORMAT:
        raise InputError(f"{where}: format = {spec.get('format')!r}; expected "
                         f"{VEHICLE_FORMAT!r} (`quadadrc vehicle` prints a template)")
    names = {f.name for f in fields(VehicleParams)}
    values = {k: v for k, v in spec.items() if k != "format"}
    unknown = sorted(set(values) - names)
    if unknown:
        raise InputError(f"{where}: {unknown[0]!r} is not a vehicle parameter; allowed: "
                         + ", ".join(sorted(names)))
    if "release" in values:
        rel = values["release"]
        allowed = {f.name for f in fields(LoadRelease)}
        if not isinstance(rel, dict):
            raise InputError(f"{where}: release must be a table with "
                             + ", ".join(sorted(allowed)))
        bad = sorted(set(rel) - allowed)
        if bad:
            raise InputError(f"{where}: release.{bad[0]} is not known; allowed: "
                             + ", ".join(sorted(allowed)))
        rel = {k: float(x) if k != "kind" and type(x) is int else x for k, x in rel.items()}
        try:
            values["release"] = LoadRelease(**rel)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    # An integer where a float is meant (vehicle_mass = 2) is that float: the file means 2 kg.
    floats = {f.name for f in fields(VehicleParams) if f.type in ("float", float)}
    values = {k: float(x) if k in floats and type(x) is int else x for k, x in values.items()}
    try:
        return VehicleParams(**values)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def as_vehicle(v) -> VehicleParams | None:
    """``v`` as a :class:`VehicleParams`: None stays None (the caller's default), an object
    is kept, a path or table is read by :func:`load_vehicle`; anything else is refused."""
    if v is None or isinstance(v, VehicleParams):
        return v
    if isinstance(v, (str, Path, dict)):
        return load_vehicle(v)
    raise InputError(f"vehicle must be a VehicleParams or the path of a vehicle file, not "
                     f"{type(v).__name__}")


def _toml(text: str, where: str) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where} is not valid TOML: {exc}") from None


def _value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float) and not math.isfinite(v):      # never valid, never written
        raise InputError(f"vehicle value {v!r} is not finite")
    return repr(float(v)) if isinstance(v, float) else repr(v)


def vehicle_text(v: VehicleParams | None = None) -> str:
    """The vehicle file of ``v`` (default: the paper's vehicle), every field written with its
    unit, so that :func:`load_vehicle` reads back the same vehicle exactly (floats by
    ``repr``)."""
    v = VehicleParams() if v is None else v
    lines = [f'format = "{VEHICLE_FORMAT}"', ""]
    for f in fields(VehicleParams):
        if f.name == "release":
            continue
        lines.append(f"{f.name} = {_value(getattr(v, f.name))}".ljust(34)
                     + f"# {_UNITS.get(f.name, '')}".rstrip())
    lines += ["", "[release]                         # the load's release profile"]
    for f in fields(LoadRelease):
        lines.append(f"{f.name} = {_value(getattr(v.release, f.name))}".ljust(34)
                     + f"# {_RELEASE_UNITS.get(f.name, '')}")
    return "\n".join(lines) + "\n"
