"""Vehicle files: a user's quadrotor as TOML, read by ``--vehicle FILE`` (``vehicle=`` in the
API, ``fixed.vehicle`` in a campaign file) and written by ``quadadrc vehicle``.

The format (``format = "quadadrc-vehicle/1"``): the fields of
:class:`~quadadrc.model.params.VehicleParams` by name, SI units (not ``release``: the load's
release belongs to the case, Case 3's profile or ``--drop-time``)::

    format = "quadadrc-vehicle/1"
    vehicle_mass = 1.6      # kg, frame without load
    max_load = 0.8          # kg
    load_mass = 0.4         # kg, on board at take-off
    Ix = 0.021              # kg m^2
    ...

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
from dataclasses import fields
from pathlib import Path

from ..files import parse_toml, read_text
from ..validation import InputError
from .params import VEHICLE_NOTES, VEHICLE_UNITS, VehicleParams

__all__ = ["VEHICLE_FORMAT", "MAX_VEHICLE_BYTES", "load_vehicle", "as_vehicle", "vehicle_text",
           "vehicle_source"]

VEHICLE_FORMAT = "quadadrc-vehicle/1"
MAX_VEHICLE_BYTES = 1 << 20          # a vehicle file is about 3 kB with its comments

def load_vehicle(spec) -> VehicleParams:
    """A :class:`VehicleParams` from a vehicle file (a path), its text (a string with line
    breaks, as :func:`vehicle_text` writes it) or its table (a dict)."""
    where = "vehicle"
    if _is_text(spec):
        spec = parse_toml(spec, "vehicle text")
    elif isinstance(spec, (str, Path)):
        where = f"vehicle file {spec}"
        spec = parse_toml(read_text(spec, "vehicle file", MAX_VEHICLE_BYTES), where)
    if not isinstance(spec, dict):
        raise InputError(f"{where} must be a table of vehicle parameters")
    if spec.get("format") != VEHICLE_FORMAT:
        raise InputError(f"{where}: format = {spec.get('format')!r}; expected "
                         f"{VEHICLE_FORMAT!r} (`quadadrc vehicle` prints a template)")
    names = {f.name for f in fields(VehicleParams)}
    allowed = ", ".join(sorted(names - {"release"}))
    values = {k: v for k, v in spec.items() if k != "format"}
    unknown = sorted(set(values) - names)
    if unknown:
        raise InputError(f"{where}: {unknown[0]!r} is not a vehicle parameter; allowed: "
                         + allowed)
    if "release" in values:
        # Every case sets the release itself (none; Case 3's ramp; --drop-time): a profile in
        # the vehicle file would be replaced without a word, so it is refused.
        raise InputError(f"{where}: release is not a vehicle parameter here: the case sets "
                         "the load's release (Case 3's profile, --drop-time); leave it out")
    # An integer where a float is meant (vehicle_mass = 2) is that float: the file means 2 kg.
    floats = {f.name for f in fields(VehicleParams) if f.type in ("float", float)}
    values = {k: float(x) if k in floats and type(x) is int else x for k, x in values.items()}
    try:
        return VehicleParams(**values)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


_PAPER = VehicleParams()         # frozen: one object serves every call that asks for it


def as_vehicle(v) -> VehicleParams:
    """``v`` as a :class:`VehicleParams`: None is the paper's vehicle, an object is kept, a
    path or table is read by :func:`load_vehicle`; anything else is refused."""
    if v is None:
        return _PAPER
    if isinstance(v, VehicleParams):
        return v
    if isinstance(v, (str, Path, dict)):
        return load_vehicle(v)
    raise InputError("vehicle must be a VehicleParams or the path of a vehicle file, not "
                     f"{type(v).__name__}")


def _is_text(spec) -> bool:
    # A file's text (what vehicle_text writes) rather than a path: a path has no line break.
    return isinstance(spec, str) and "\n" in spec


def vehicle_source(spec) -> str | None:
    """The resolved path when ``spec`` names a vehicle file (None for an object, a table or a
    file's text): what a result records as ``vehicle_file``."""
    if isinstance(spec, Path) or (isinstance(spec, str) and not _is_text(spec)):
        return str(Path(spec).resolve())
    return None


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
        if f.name == "release":         # the case's, not the vehicle's (see load_vehicle)
            continue
        unit = VEHICLE_UNITS[f.name].replace("²", "^2")      # the file stays ASCII
        note = ", ".join(x for x in (unit, VEHICLE_NOTES.get(f.name)) if x)
        lines.append(f"{f.name} = {_value(getattr(v, f.name))}".ljust(34) + f"# {note}")
    return "\n".join(lines) + "\n"
