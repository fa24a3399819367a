"""The variable-mass quadrotor: parameters, CasADi dynamics, and an independent sympy derivation.
"""

from .dynamics import (
                       LIFT_NAMES,
                       OUTPUT_NAMES,
                       STATE_NAMES,
                       centroid_offset,
                       current_mass,
                       hover_lifts,
                       mixer_matrix,
                       moment_arm,
                       plant_function,
                       plant_rhs,
                       released_mass,
)
from .params import LoadRelease, VehicleParams

__all__ = ["LIFT_NAMES", "OUTPUT_NAMES", "STATE_NAMES", "centroid_offset", "current_mass",
           "hover_lifts", "mixer_matrix", "moment_arm", "plant_function", "plant_rhs",
           "released_mass", "LoadRelease", "VehicleParams"]
