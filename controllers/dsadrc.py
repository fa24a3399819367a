"""Dynamic-surface ADRC (the paper's ref. 23, Zhang, Chen and Sun 2020), per channel: the same
LESO as LADRC for the total disturbance, and a dynamic-surface law on the tracking error."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.params import check_range
from .base import CHANNELS, ControllerInputs
from .ladrc import LADRC, LADRCParams

__all__ = ["DSADRCParams", "DSADRC"]


@dataclass(frozen=True)
class DSADRCParams(LADRCParams):
    """DSADRC parameters: LADRC's channel tunings (w0 for the LESO; c1 = c2 = wc) and the
    time constant of the first-order filter of the virtual control."""

    filter_tau: float = 0.02   # s, tau of the dynamic-surface filter (1/tau = 50 rad/s > 5 wc)

    def resolved(self, vehicle):
        out = super().resolved(vehicle)
        check_range("filter_tau", self.filter_tau, 0.0, 1.0, lo_open=True)
        return out


class DSADRC(LADRC):
    """Dynamic-surface ADRC.

    Per channel, with the LESO estimates z1, z2, z3:

    - first surface s1 = z1 - r, virtual rate alpha1 = r' - c1 s1;
    - the dynamic surface: alpha1 passes a first-order filter, tau xf' + xf = alpha1, so the
      derivative xf' needed by the next step is available without differentiating alpha1;
    - second surface s2 = z2 - xf, control u = (xf' - c2 s2 - z3) / b0.

    With exact estimates and r' = 0 the error dynamics are s2' = -c2 s2 and
    s1' = s2 + xf, tau xf' = -c1 s1 - xf: the characteristic polynomial is
    (s + c2)(s^2 + s/tau + c1/tau), roots -c2 and ~ -c1, ~ -1/tau for small tau (-3.21 and -46.8
    for c1 = 3, tau = 0.02). Fair tuning: c1 = c2 = wc of the channel (LADRC's double pole -wc)
    and the same LESO bandwidth w0.

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> DSADRC(VehicleParams()).state_names()[-1]
    'xf_psi'
    """

    name = "dsadrc"
    params_class = DSADRCParams

    def state_names(self) -> tuple[str, ...]:
        return super().state_names() + tuple(f"xf_{ch}" for ch in CHANNELS)

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        return np.concatenate([super().initial_state(y0), np.zeros(len(CHANNELS))])

    def split_states(self, xc) -> dict:
        out = super().split_states(xc)
        out["xf"] = xc[3 * len(CHANNELS):]
        return out

    def _surface(self, i: int, inp: ControllerInputs, xs: dict):
        t = self.tuning(CHANNELS[i])
        z = xs["leso"][i]
        s1 = z[0] - inp.ref[i, 0]
        alpha1 = inp.ref[i, 1] - t.wc * s1
        xf = xs["xf"][i]
        return alpha1, xf, (alpha1 - xf) / self.params.filter_tau

    def channel_command(self, i: int, ctx):
        t = self.tuning(CHANNELS[i])
        z = ctx.xs["leso"][i]
        _, xf, xf_dot = self._surface(i, ctx.inp, ctx.xs)
        s2 = z[1] - xf
        return (xf_dot - t.wc * s2 - z[2]) / t.b0

    def extra_dynamics(self, ctx, u, u_applied):
        return ca.vertcat(*[self._surface(i, ctx.inp, ctx.xs)[2] for i in range(len(CHANNELS))])

    def describe(self):
        return super().describe() | {"c1": "wc", "c2": "wc"}
