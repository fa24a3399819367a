"""The vehicle's parameters with their units and sources."""

from __future__ import annotations

import json
import math
from dataclasses import fields
from importlib import resources

from ...analysis.claims import LABELS, claims_for_case
from ...analysis.metrics import trajectory_metrics
from ...analysis.tuning import MASS_TOLERANCE
from ...controllers import default_params
from ...controllers.aladrc import ERROR_SCALES
from ...model.dynamics import CHANNELS
from ...model.params import VehicleParams
from ...sim.cases import CASES
from ..builder import ReportContext
from ..document import Code, Figure, Paragraph, Section, Table, fmt
from ..figures import (CHANNEL_LABELS, plot_errors, plot_gains, plot_leso_gains, plot_lifts,
                       plot_mass, plot_noise, plot_outputs)

__all__ = ['section_vehicle']


_VEHICLE_UNITS = {"vehicle_mass": "kg", "load_mass": "kg", "max_load": "kg", "Ix": "kg m²",
                  "Iy": "kg m²", "Iz": "kg m²", "arm": "m", "drag": "N s/m", "g": "m/s²",
                  "load_centroid_z": "m", "lift_coeff": "-", "yaw_coeff": "m", "lift_max": "N",
                  "arm_model": "-", "kinematics": "-"}
_VEHICLE_SOURCE = {"vehicle_mass": "Table 1 (M)", "load_mass": "Case Study 1", "Ix": "Table 1",
                   "Iy": "Table 1", "Iz": "Table 1", "arm": "Table 1 (l)", "drag": "Table 1 (k)",
                   "g": "Table 1"}


def section_vehicle(ctx: ReportContext) -> Section:
    v = VehicleParams()
    rows = []
    for f in fields(v):
        if f.name == "release":
            continue
        val = getattr(v, f.name)
        rows.append([f.name, val if isinstance(val, str) else fmt(val),
                     _VEHICLE_UNITS.get(f.name, ""),
                     _VEHICLE_SOURCE.get(f.name, "toolkit choice (docs/model.md)")])
    return Section("Vehicle parameters", [Table(["parameter", "value", "unit", "source"], rows)])
