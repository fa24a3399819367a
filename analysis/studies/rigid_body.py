"""The paper's model beside the rigid body: what the attitude channels see under each allocation,
a one-line summary of a run (converged or not, settling times, IAE), and the physics
combinations the report compares. Numbers, not prose: the report quotes these."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from ...controllers.base import CHANNELS
from ...model import dynamics as dyn
from ...sim.metrics import step_metrics

__all__ = ["PHYSICS", "RunSummary", "summarise", "input_gain_eigenvalues",
           "input_gain_phase_deg"]

# (kinematics, allocation) pairs, the reproduction first. The paper's allocation on the rigid
# body is what a user gets by switching the plant alone; the decoupled allocation is the
# structure that restores the channels; the paper's model with the decoupled allocation shows
# that the decoupling is not free where the paper's physics held.
PHYSICS = (("paper", "paper"), ("rigid-body", "paper"), ("rigid-body", "decoupled"),
           ("paper", "decoupled"))


def input_gain_eigenvalues(phi: float, theta: float, allocation: str = "paper") -> np.ndarray:
    """Eigenvalues of the rigid body's attitude input gain relative to the controllers' b0.

    With the paper's allocation the Euler accelerations are W(eta)^-1 times the body
    accelerations the mixer produces, so the three attitude channels see diag(b0)^-1 W^-1
    diag(b0) (similar to W^-1) instead of the identity; the decoupled allocation applies W
    first and they see I. The eigenvalues' phase is what eats the loops' phase margin.

    Examples
    --------
    >>> import math
    >>> ev = input_gain_eigenvalues(math.radians(30), 0.0)   # a pure roll rotates by phi
    >>> round(max(abs(math.degrees(math.atan2(v.imag, v.real))) for v in ev), 6)
    30.0
    """
    from ...controllers.base import ALLOCATIONS
    from ...model.params import check_choice
    if check_choice("allocation", allocation, ALLOCATIONS) == "decoupled":
        return np.ones(3, complex)
    Wi = np.asarray(ca.DM(dyn.euler_rate_matrix_inverse(phi, theta)))
    return np.linalg.eigvals(Wi)


def input_gain_phase_deg(phi: float, theta: float, allocation: str = "paper") -> float:
    """The largest |phase| [deg] of :func:`input_gain_eigenvalues`."""
    ev = input_gain_eigenvalues(phi, theta, allocation)
    return float(np.degrees(np.abs(np.angle(ev))).max())


@dataclass(frozen=True)
class RunSummary:
    """One run in a line: exit status, whether every channel ends within the 2 % band of its
    step, settling times [s] (None: not settled by the end) and IAE per channel (SI, rad)."""

    case: int
    controller: str
    kinematics: str
    allocation: str
    status: str
    t_end: float             # s, where the trajectory ends (the failure time if not "ok")
    converged: bool
    settling: dict
    iae: dict

    def as_dict(self) -> dict:
        return asdict(self)


def summarise(result) -> RunSummary:
    """:class:`RunSummary` of a :class:`~quadadrc.sim.result.SimResult`.

    Parameters
    ----------
    result : SimResult

    Returns
    -------
    RunSummary

    Examples
    --------
    >>> from quadadrc.sim.api import simulate
    >>> s = summarise(simulate(1, "ladrc", t_final=4.0))
    >>> s.converged, s.kinematics, s.allocation
    (True, 'paper', 'paper')
    """
    m = {ch: step_metrics(result.t, result[ch], result[f"{ch}_ref"]) for ch in CHANNELS}
    t_final = result.metadata["settings"]["t_final"]
    reached = result.ok and math.isclose(float(result.t[-1]), t_final)
    return RunSummary(
        case=int(result.metadata.get("case", 0)),
        controller=result.metadata.get("controller_name", result.metadata["controller"]["name"]),
        kinematics=result.metadata["vehicle"]["kinematics"],
        allocation=result.metadata["controller"]["allocation"],
        status=result.status, t_end=float(result.t[-1]),
        converged=bool(reached and all(m[ch].settling_time is not None for ch in CHANNELS)),
        settling={ch: m[ch].settling_time for ch in CHANNELS},
        iae={ch: m[ch].iae for ch in CHANNELS})
