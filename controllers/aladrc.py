"""BP-LADRC and BP-ALADRC (paper Sections 4.2-5): LADRC whose LESO gains are retuned online by
the BP network, plus the adaptive PD law and the mass-adaptive altitude law, all as states of
the same CasADi ODE. The printed laws (Eqs. 41-45) divide by the unknown gain error; what is
implemented is the well-posed gradient law with projection whose Lyapunov function is Eq. 46
(derivation in docs/controllers.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..model.params import VehicleParams, check_range
from ..validation import InputError
from . import bp_network as bp
from .base import CHANNELS, ControllerInputs
from .ladrc import LADRC, LADRCParams

__all__ = ["BPALADRCParams", "BPALADRC", "ERROR_SCALES", "VARIANTS"]

# Normalisation of the errors per channel (the paper: "the BP network normalises its inputs"):
# (tracking error [m or rad], its rate [m/s or rad/s], observer innovation [m or rad]).
ERROR_SCALES = {"z": (1.0, 2.0, 0.01), "phi": (0.5, 2.0, 0.01), "theta": (0.5, 2.0, 0.01),
                "psi": (0.5, 2.0, 0.01)}


@dataclass(frozen=True)
class BPALADRCParams(LADRCParams):
    """Parameters of the BP-tuned and adaptive LADRC family (defaults: ``bp-aladrc``)."""

    # BP network (Section 4.3)
    bp_enabled: bool = True
    bp_learning_rate: float = 5.0      # 1/s, eta of w' = -eta dJ/dw
    bp_gain_range: float = 0.5         # -, delta: beta_k in beta0_k [1 - delta, 1 + delta]
    bp_regularization: float = 0.01    # -, lambda of the |O|^2 term of J
    # Adaptive PD law (Sections 4.2 and 5)
    adaptive_pd: bool = True
    pd_rate: float = 0.03              # 1/s, gamma: normalised adaptation rate of kp, kd
    pd_lower: float = 0.5              # -, kp_hat, kd_hat >= pd_lower * nominal
    pd_upper: float = 2.0              # -, kp_hat, kd_hat <= pd_upper * nominal
    # Altitude law: "leso" (Eq. 20 as in LADRC) or "eq37" (certainty-equivalence, Eq. 37,
    # with the mass estimate converting U1 into lift)
    altitude_law: str = "eq37"
    mass_adaptive: bool = True         # adapt the mass estimate (Section 4.4)
    mass_rate: float = 3.0             # 1/s, gamma_m: normalised adaptation rate of m_hat

    def resolved(self, vehicle: VehicleParams) -> "BPALADRCParams":
        out = super().resolved(vehicle)
        check_range("bp_learning_rate", self.bp_learning_rate, 0.0, None)
        # delta < 0.58 keeps s^3 + b1 s^2 + b2 s + b3 Hurwitz for every network output.
        check_range("bp_gain_range", self.bp_gain_range, 0.0, 0.55)
        check_range("bp_regularization", self.bp_regularization, 0.0, None)
        check_range("pd_rate", self.pd_rate, 0.0, None)
        check_range("pd_lower", self.pd_lower, 0.0, 1.0, lo_open=True)
        check_range("pd_upper", self.pd_upper, 1.0, None)
        check_range("mass_rate", self.mass_rate, 0.0, None)
        if self.altitude_law not in ("leso", "eq37"):
            raise InputError(f"altitude_law = {self.altitude_law!r} is not known; allowed "
                             "'leso', 'eq37'")
        return out


# CLI name -> (description, parameter defaults). One class, four configurations.
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "bp-ladrc": ("LADRC with BP-tuned LESO gains", dict(adaptive_pd=False, altitude_law="leso",
                                                       mass_adaptive=False)),
    "bp-aladrc": ("BP-ALADRC: BP network + adaptive PD + mass-adaptive altitude law", {}),
    "bp-aladrc-nomass": ("BP-ALADRC with the mass law off (nominal mass kept)",
                         dict(mass_adaptive=False)),
}


def _column(v):
    """A NumPy vector or an SX column (the gains as parameters) as a CasADi column."""
    return v if isinstance(v, ca.SX) else ca.DM(v)


def _clamp(value, lo, hi):
    return ca.fmin(ca.fmax(value, lo), hi)


def _project(rate, value, lo, hi):
    """Projection of an adaptation rate onto [lo, hi]: stop at a bound moving outwards."""
    blocked = ca.logic_or(ca.logic_and(value >= hi, rate > 0), ca.logic_and(value <= lo, rate < 0))
    return ca.if_else(blocked, 0.0, rate)


class BPALADRC(LADRC):
    """BP-LADRC / BP-ALADRC on the four channels.

    Parameters
    ----------
    vehicle : VehicleParams
    params : BPALADRCParams, optional
    seed : int, optional
        Seeds the network's hidden weights (numpy PCG64); 0 when None.
    name : str
        One of ``VARIANTS`` (sets the configuration defaults when ``params`` is None).

    Examples
    --------
    >>> from quadadrc.model.params import VehicleParams
    >>> c = BPALADRC(VehicleParams(), seed=1)
    >>> len(c.state_names())
    201
    """

    def __init__(self, vehicle: VehicleParams, params: BPALADRCParams | None = None,
                 seed: int | None = None, name: str = "bp-aladrc"):
        if params is None:
            params = BPALADRCParams(**VARIANTS.get(name, VARIANTS["bp-aladrc"])[1])
        super().__init__(vehicle, params, seed)
        self.name = name
        p = self.params
        self.seed = 0 if seed is None else int(seed)
        self.nw = bp.n_weights() if p.bp_enabled else 0
        self.eq37 = p.altitude_law == "eq37"
        self.adapt_mass = self.eq37 and p.mass_adaptive

    @property
    def eq46_laws(self) -> bool:
        """Whether the adaptive laws whose Lyapunov function Eq. 46 is run here: the adaptive
        PD gains and the mass law (bp-ladrc and bp-aladrc-nomass lack them, and with them the
        terms of V; the check does not apply to them)."""
        return bool(self.params.adaptive_pd and self.adapt_mass)

    # ---- state layout -------------------------------------------------------------------
    def _blocks(self) -> list[tuple[str, int]]:
        blocks = [(f"leso_{ch}", 3) for ch in CHANNELS]
        if self.nw:
            blocks += [(f"w_{ch}", self.nw) for ch in CHANNELS]
            blocks += [(f"S_{ch}", 9) for ch in CHANNELS]
        if self.params.adaptive_pd:
            blocks += [(f"k_{ch}", 2) for ch in CHANNELS]
        if self.adapt_mass:
            blocks += [("mass", 1)]
        return blocks

    def state_names(self) -> tuple[str, ...]:
        names = list(super().state_names())
        if self.nw:
            names += [f"w{k}_{ch}" for ch in CHANNELS for k in range(self.nw)]
            names += [f"S{r}{c}_{ch}" for ch in CHANNELS for c in (1, 2, 3) for r in (1, 2, 3)]
        if self.params.adaptive_pd:
            # Integrator states of the laws; the gains used (clamped) are the signals kp_hat_*.
            names += [n for ch in CHANNELS for n in self.gain_states(ch)]
        if self.adapt_mass:
            names += [self.mass_state()]
        return tuple(names)

    def parameter_states(self) -> tuple[str, ...]:
        """The network weights and the adapted PD gains' states: at an equilibrium (zero
        errors and innovation) their laws are at rest and they do not act on the rest of the
        loop, so their modes are neutral. The sensitivities and the mass estimate are not
        among them (the mass acts on the lift: L = m_hat u_z)."""
        names = []
        if self.nw:
            names += [f"w{k}_{ch}" for ch in CHANNELS for k in range(self.nw)]
        if self.params.adaptive_pd:
            names += [n for ch in CHANNELS for n in self.gain_states(ch)]
        return tuple(names)

    def gain_states(self, ch: str) -> tuple[str, str]:
        """Names of channel ``ch``'s adapted-gain states (the integrators of kp_hat, kd_hat;
        present with ``adaptive_pd``)."""
        return f"kp_state_{ch}", f"kd_state_{ch}"

    def mass_state(self) -> str:
        """Name of the mass estimate's state (present with the mass law)."""
        return "mass_state"

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        parts = [super().initial_state(y0)]
        if self.nw:
            rng = np.random.default_rng(self.seed)
            parts += [bp.init_weights(rng) for _ in CHANNELS]
            parts += [np.zeros(9 * len(CHANNELS))]
        if self.params.adaptive_pd:
            parts += [np.array([self.tuning(ch).kp, self.tuning(ch).kd]) for ch in CHANNELS]
        if self.adapt_mass:
            parts += [np.array([self.params.mass])]
        return np.concatenate(parts)

    def split_states(self, xc) -> dict:
        out, k = {}, 0
        for name, n in self._blocks():
            out[name] = xc[k:k + n]
            k += n
        out["leso"] = [out[f"leso_{ch}"] for ch in CHANNELS]
        return out

    # ---- hooks of the LADRC template ----------------------------------------------------
    def _net_input(self, i: int, inp: ControllerInputs, xs: dict):
        ch = CHANNELS[i]
        s_e, s_ed, _ = ERROR_SCALES[ch]
        e2 = inp.ref[i, 0] - inp.y[i]                 # Eq. 28: measured output
        e2_dot = inp.ref[i, 1] - xs["leso"][i][1]     # Eq. 29 with the LESO's rate estimate
        return ca.vertcat(e2 / s_e, e2_dot / s_ed, 1.0)

    def observer_gains(self, inp: ControllerInputs, xs: dict) -> list:
        base = super().observer_gains(inp, xs)
        if not self.nw:
            return base
        d = self.params.bp_gain_range
        return [_column(base[i]) * (1 + d * bp.forward(xs[f"w_{ch}"], self._net_input(i, inp, xs)))
                for i, ch in enumerate(CHANNELS)]

    # The projection stops a bound-crossing rate, but an integration step can still carry a
    # state a hair past the bound; the value *used* is clamped, so it is exactly inside.
    def pd_gains(self, inp: ControllerInputs, xs: dict):
        if not self.params.adaptive_pd:
            return super().pd_gains(inp, xs)
        kp = [_clamp(xs[f"k_{ch}"][0], *self._pd_bounds(ch)[0]) for ch in CHANNELS]
        kd = [_clamp(xs[f"k_{ch}"][1], *self._pd_bounds(ch)[1]) for ch in CHANNELS]
        return kp, kd

    def _pd_bounds(self, ch: str):
        """((kp_lo, kp_hi), (kd_lo, kd_hi)): the projection box around the nominal gains."""
        p, t = self.params, self.tuning(ch)
        return ((p.pd_lower * t.kp, p.pd_upper * t.kp), (p.pd_lower * t.kd, p.pd_upper * t.kd))

    def _mass_bounds(self) -> tuple[float, float]:
        return self.vehicle.vehicle_mass, self.vehicle.vehicle_mass + self.vehicle.max_load

    def mass_value(self, inp: ControllerInputs, xs: dict):
        if not self.adapt_mass:
            return self.params.mass
        return _clamp(xs["mass"][0], *self._mass_bounds())

    def adaptation_gains(self, ch: str) -> tuple[float, float]:
        """phi and zeta of Eq. 46 for channel ``ch``: k_hat_p' = phi sigma e1,
        k_hat_d' = zeta sigma e1' (normalised by the channel's error scale)."""
        t, xi, s_e = self.tuning(ch), self.xi(ch), ERROR_SCALES[ch][0]
        return (self.params.pd_rate * t.kp / (xi * s_e ** 2),
                self.params.pd_rate * t.kd / (xi ** 2 * s_e ** 2))

    def mass_gain(self) -> float:
        """kappa of the mass law m_hat' = kappa chi_z (a + g)."""
        p = self.params
        return p.mass_rate * p.mass / (self.xi("z") * ERROR_SCALES["z"][0] * self.vehicle.g)

    def xi(self, ch: str) -> float:
        """xi of channel ``ch``'s sliding variable sigma = xi e1 + e1' (Eq. 46; chi_z for the
        altitude): the channel's wc, so that the ideal gains mu xi = wc^2, mu + xi = 2 wc are
        LADRC's and the adaptive laws start at the ideal point (xi = mu = wc)."""
        return self.tuning(ch).wc

    def _errors(self, i: int, inp: ControllerInputs, xs: dict):
        z = xs["leso"][i]
        e1 = inp.ref[i, 0] - z[0]
        e1_dot = inp.ref[i, 1] - z[1]
        return e1, e1_dot, self.xi(CHANNELS[i]) * e1 + e1_dot

    def accel_demand(self, i: int, inp: ControllerInputs, xs: dict, kp, kd):
        """The acceleration channel ``i`` demands, r'' + kp e1 + kd e1' (e1 = r - z1,
        e1' = r' - z2 from its LESO), with the gains ``kp``, ``kd`` given: the u_p of Eq. 20
        before the disturbance estimate, and the a of Eq. 37 and of the mass law."""
        e1, e1_dot, _ = self._errors(i, inp, xs)
        return inp.ref[i, 2] + kp * e1 + kd * e1_dot

    def _repr_baseline(self):
        return BPALADRCParams(**VARIANTS.get(self.name, VARIANTS["bp-aladrc"])[1])

    def _make(self, vehicle, spec, seed):
        return type(self)(vehicle, spec, seed, name=self.name)

    def channel_command(self, i: int, ctx):
        if i == 0 and self.eq37:
            # Eq. 37: U1 cos(phi)cos(theta) = a + g + k_f z' / m_hat (tilt division in allocate)
            a = self.accel_demand(i, ctx.inp, ctx.xs, ctx.kp[i], ctx.kd[i])
            return a + self.vehicle.g + self.vehicle.drag * ctx.xs["leso"][0][1] / ctx.mass
        return super().channel_command(i, ctx)

    def extra_dynamics(self, ctx, u, u_applied):
        inp, xs, betas, kp, kd = ctx.inp, ctx.xs, ctx.betas, ctx.kp, ctx.kd
        p = self.params
        parts = []
        # Adaptation runs only while the channel's command reaches the plant: the Lyapunov
        # argument of Section 5 assumes no saturation, and a gradient law fed by errors that
        # saturation keeps large winds the gains up (conditional adaptation, a documented
        # departure from the paper).
        # The gate is smooth (1 / (1 + (du / eps)^2), eps = 0.1 rad/s^2 or m/s^2 of demand) so
        # CVODES does not chatter on it.
        live = [1.0 / (1.0 + ((u_applied[i] - u[i]) * self.tuning(ch).b0 / 0.1) ** 2)
                for i, ch in enumerate(CHANNELS)]
        if self.nw:
            dw, dS = [], []
            for i, ch in enumerate(CHANNELS):
                S = ca.reshape(xs[f"S_{ch}"], 3, 3)
                innov = inp.y[i] - xs["leso"][i][0]
                beta0 = _column(self.tuning(ch).leso_gains)
                dw.append(bp.weight_rhs(xs[f"w_{ch}"], self._net_input(i, inp, xs), S, innov,
                                        beta0, p.bp_gain_range, p.bp_learning_rate,
                                        p.bp_regularization, ERROR_SCALES[ch][2]))
                dS.append(ca.reshape(bp.sensitivity_rhs(S, betas[i], innov), 9, 1))
            parts += dw + dS
        if p.adaptive_pd:
            for i, ch in enumerate(CHANNELS):
                e1, e1_dot, sigma = self._errors(i, inp, xs)
                phi_rate, zeta_rate = self.adaptation_gains(ch)
                k = xs[f"k_{ch}"]
                kp_box, kd_box = self._pd_bounds(ch)
                dkp = _project(live[i] * phi_rate * sigma * e1, k[0], *kp_box)
                dkd = _project(live[i] * zeta_rate * sigma * e1_dot, k[1], *kd_box)
                parts.append(ca.vertcat(dkp, dkd))
        if self.adapt_mass:
            _, _, chi = self._errors(0, inp, xs)
            a_plus_g = self.accel_demand(0, inp, xs, kp[0], kd[0]) + self.vehicle.g
            kappa = self.mass_gain()
            parts.append(_project(live[0] * kappa * chi * a_plus_g, xs["mass"][0],
                                  *self._mass_bounds()))
        return ca.vertcat(*parts) if parts else ca.SX(0, 1)

    def extra_signals(self, ctx) -> dict:
        betas, kp, kd = ctx.betas, ctx.kp, ctx.kd
        sig = {}
        for i, ch in enumerate(CHANNELS):
            for k in range(3):
                sig[f"beta{k + 1}_{ch}"] = betas[i][k]
            sig[f"kp_hat_{ch}"] = kp[i]
            sig[f"kd_hat_{ch}"] = kd[i]
        return sig

    def describe(self) -> dict[str, Any]:
        return super().describe() | {"seed": self.seed, "error_scales": ERROR_SCALES}
