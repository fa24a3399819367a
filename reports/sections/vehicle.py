"""The vehicle's parameters with their units and sources."""

from __future__ import annotations

from dataclasses import fields

from ...model.params import VEHICLE_UNITS, VehicleParams
from ..builder import ReportContext
from ..document import Section, Table, fmt

__all__ = ['section_vehicle']


_VEHICLE_SOURCE = {"vehicle_mass": "Table 1 (M)", "load_mass": "Case Study 1", "Ix": "Table 1",
                   "Iy": "Table 1", "Iz": "Table 1", "arm": "Table 1 (l)", "drag": "Table 1 (k)",
                   "g": "Table 1"}


# The fields added beyond the paper's disturbances (rotors, sensors, wind moments, payload).
_BEYOND = {"motor_tau", "lift_rate_max", "lift_noise_std", "sensor_noise_z", "sensor_noise_att",
           "sensor_bias_z", "sensor_bias_phi", "sensor_bias_theta", "sensor_bias_psi",
           "sensor_delay", "pressure_center_z", "payload", "payload_mass", "cable_length",
           "swing_angle", "hook_z", "cable_cut_time"}


def section_vehicle(ctx: ReportContext) -> Section:
    v = VehicleParams()
    rows = []
    for f in fields(v):
        if f.name == "release":
            continue
        val = getattr(v, f.name)
        rows.append([f.name, val if isinstance(val, str) else fmt(val),
                     VEHICLE_UNITS[f.name],
                     _VEHICLE_SOURCE.get(f.name, "beyond the paper; this default leaves its "
                                                 "model unchanged (docs/model.md)"
                                         if f.name in _BEYOND else
                                         "toolkit choice (docs/model.md)")])
    return Section("Vehicle parameters", [Table(["parameter", "value", "unit", "source"], rows)])
