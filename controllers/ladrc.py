# Linear ADRC (paper Section 4.1, the baseline of its ref. 30): a LESO and a PD law with
# reference feed-forward per channel, u = (u_p - z3) / b0 (Eq. 20).

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import casadi as ca
import numpy as np

from ..model.params import VehicleParams, check_range
from .base import CHANNELS, ChannelTuning, ControlLaw, ControllerInputs
from .leso import leso_rhs

__all__ = ["LADRCParams", "LADRC", "default_tuning"]


def default_tuning(vehicle: VehicleParams) -> dict[str, ChannelTuning]:
    """The toolkit's default bandwidths (docs/controllers.md explains the choice).

    One rule for every channel: observer bandwidth w0 = 5 wc; wc as high as the rotor lift
    budget allows for the Case-1 steps without long saturation. b0 is the nominal input gain of
    the channel at take-off (arm l for roll and pitch in the U2/U3 units of Eq. 12, 1 for
    altitude with tilt compensation and for yaw).
    """
    return {
        "z": ChannelTuning(w0=15.0, wc=3.0, b0=1.0),
        "phi": ChannelTuning(w0=20.0, wc=4.0, b0=vehicle.lift_coeff * vehicle.arm),
        "theta": ChannelTuning(w0=20.0, wc=4.0, b0=vehicle.lift_coeff * vehicle.arm),
        "psi": ChannelTuning(w0=15.0, wc=3.0, b0=1.0),
    }


@dataclass(frozen=True)
class LADRCParams:
    """LADRC parameters; ``None`` channels take ``default_tuning(vehicle)``."""

    z: ChannelTuning | None = None
    phi: ChannelTuning | None = None
    theta: ChannelTuning | None = None
    psi: ChannelTuning | None = None
    mass: float | None = None          # kg, mass value converting U1 to lift; None: take-off mass
    tilt_compensation: bool = True     # divide U1 by cos(phi)cos(theta) (clamped below)
    tilt_floor: float = 0.2            # -, lower clamp of cos(phi)cos(theta)

    def resolved(self, vehicle: VehicleParams) -> "LADRCParams":
        d = default_tuning(vehicle)
        kw = {ch: getattr(self, ch) or d[ch] for ch in CHANNELS}
        mass = vehicle.total_mass if self.mass is None else self.mass
        check_range("mass", mass, 0.0, None, lo_open=True)
        check_range("tilt_floor", self.tilt_floor, 0.0, 1.0, lo_open=True)
        return replace(self, mass=mass, **kw)


class LADRC:
    """Linear ADRC on the four channels z, phi, theta, psi.

    Parameters
    ----------
    vehicle : VehicleParams
        The vehicle (for the default tuning and the take-off mass).
    params : LADRCParams, optional
        Tuning; missing channels take ``default_tuning``.

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> c = LADRC(VehicleParams())
    >>> c.state_names()[:3]
    ('z1_z', 'z2_z', 'z3_z')
    >>> c.params.z.kp
    9.0
    """

    name = "ladrc"

    def __init__(self, vehicle: VehicleParams, params: LADRCParams | None = None):
        self.vehicle = vehicle
        self.params = (params or LADRCParams()).resolved(vehicle)
        self.tilt_compensation = self.params.tilt_compensation
        self.tilt_floor = self.params.tilt_floor

    def tuning(self, ch: str) -> ChannelTuning:
        return getattr(self.params, ch)

    def state_names(self) -> tuple[str, ...]:
        return tuple(f"z{k}_{ch}" for ch in CHANNELS for k in (1, 2, 3))

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        # Observer starts at the measured output, at rest, with no disturbance estimate.
        return np.concatenate([[y0[i], 0.0, 0.0] for i in range(len(CHANNELS))])

    def pd_gains(self, inp: ControllerInputs) -> tuple[list, list]:
        """kp, kd per channel (constant here; adaptive controllers override)."""
        return ([self.tuning(ch).kp for ch in CHANNELS], [self.tuning(ch).kd for ch in CHANNELS])

    def observer_gains(self, inp: ControllerInputs) -> list:
        """[beta1, beta2, beta3] per channel (constant here; BP-tuned controllers override)."""
        return [self.tuning(ch).leso_gains for ch in CHANNELS]

    def law(self, inp: ControllerInputs) -> ControlLaw:
        kp, kd = self.pd_gains(inp)
        betas = self.observer_gains(inp)
        zs = [inp.xc[3 * i:3 * i + 3] for i in range(len(CHANNELS))]
        u = []
        for i, ch in enumerate(CHANNELS):
            z = zs[i]
            r, rd, rdd = inp.ref[i, 0], inp.ref[i, 1], inp.ref[i, 2]
            u_p = kp[i] * (r - z[0]) + kd[i] * (rd - z[1]) + rdd   # Eq. 20
            u.append((u_p - z[2]) / self.tuning(ch).b0)
        u = ca.vertcat(*u)

        def xc_dot(u_applied):
            return ca.vertcat(*[leso_rhs(zs[i], inp.y[i], u_applied[i], self.tuning(ch).b0, betas[i])
                                for i, ch in enumerate(CHANNELS)])

        return ControlLaw(u=u, mass=self.params.mass, xc_dot=xc_dot)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name}
        for f in fields(self.params):
            v = getattr(self.params, f.name)
            out[f.name] = asdict(v) | {"kp": v.kp, "kd": v.kd} if isinstance(v, ChannelTuning) else v
        return out
