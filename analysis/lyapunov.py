"""Numerical check of the paper's Lyapunov claim (Section 5, Eqs. 46-52) for the adaptive laws as
implemented, in the proof's setting (exact observer) and for the full closed loop (plant +
LESO + adaptive states, as simulated), plus a quadratic Lyapunov function of the linearised
loop and a sampled region-of-attraction estimate. Sampled, not certified."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

import casadi as ca
import control
import numpy as np

from ..controllers import ControllerInputs, require
from ..controllers.base import CHANNELS
from ..controllers.ladrc import LawContext
from ..controllers.tuning_file import load_tuning
from ..model import dynamics as dyn
from ..model.params import LoadRelease, VehicleParams, check_range
from ..model.vehicle_file import as_vehicle
from ..sim.api import resolve_controller
from ..sim.closed_loop import ClosedLoop, build_closed_loop
from ..sim.references import ReferenceSet, Step
from ..sim.simulator import numpy_call
from ..sim.stepping import FunctionBuffers
from ..validation import InputError, checked, number
from .linear import _loop_states, linear_model

__all__ = ["Region", "SETTINGS", "LyapunovGraph", "exact_observer_graph", "full_graph",
           "check", "lyapunov", "sample", "evaluate", "quadratic", "samples_needed",
           "printed_law_terms", "LyapunovCheck", "WorstSample", "UnsaturatedSummary",
           "SampleBound", "QuadraticLyapunov"]

SETTINGS = ("exact-observer", "full")
TOLERANCE = 1e-9          # absolute + relative slack of the claimed bound (round-off)
# The tolerance's allowed range: a slack for round-off, not for the claim. At 1 every sample
# passes whatever V' is (V' - bound <= 1 + |bound| + |V'| always), and well before that it
# hides real violations: 1e-3 (0.1 % of the terms' size) is far above any round-off.
TOLERANCE_MAX = 1e-3


@dataclass(frozen=True)
class Region:
    """Where samples are drawn, around the reference equilibrium (hover at 6 m), SI / rad.

    Half-widths of a box (``kind="box"``) or semi-axes of an ellipsoid (``kind="ball"``):
    tracking errors and rates per channel; adapted gains anywhere in their projection bounds;
    mass estimate and true mass anywhere in [vehicle mass, vehicle + max load]. The ``full``
    setting adds observer errors (z1, z2, z3 estimate minus the true value).
    """

    kind: str = "box"
    e_z: float = 0.5          # m
    e_att: float = 0.175      # rad (10 deg)
    rate_z: float = 0.5       # m/s
    rate_att: float = 0.5     # rad/s
    obs_pos: float = 0.02     # m or rad, z1 error
    obs_rate: float = 0.2     # m/s or rad/s, z2 error
    obs_dist: float = 2.0     # m/s^2 or rad/s^2, z3 error
    excluded: float = 1e-3    # normalised radius around the equilibrium left out

    def __post_init__(self) -> None:
        if self.kind not in ("box", "ball"):
            raise InputError(f"region.kind = {self.kind!r} is not known; allowed 'box', 'ball'")
        for f in ("e_z", "e_att", "rate_z", "rate_att", "obs_pos", "obs_rate", "obs_dist"):
            check_range(f"region.{f}", getattr(self, f), 0.0, None)
        check_range("region.excluded", self.excluded, 0.0, 1.0)

    def scaled(self, factor: float) -> "Region":
        check_range("region scale", factor, 0.0, None, lo_open=True)
        kw = {f: getattr(self, f) * factor for f in ("e_z", "e_att", "rate_z", "rate_att",
                                                     "obs_pos", "obs_rate", "obs_dist")}
        return Region(kind=self.kind, excluded=self.excluded, **kw)


def samples_needed(eps: float, beta: float) -> int:
    """N >= ln(1/beta)/eps: with N passing i.i.d. samples, the violation probability is below
    eps with confidence 1 - beta."""
    return int(math.ceil(math.log(1.0 / beta) / eps))


class _DictView:
    """Read access by the old dict's keys, for one release (the transitional form).

    ``res["worst"]`` is ``res.as_dict()["worst"]`` (plain data: nested results come back as
    dicts); ``get``, ``keys``, ``in`` and iteration follow that dict too, so ``dict(res)``
    is ``res.as_dict()``. New code reads the attributes (``res.worst.vdot``) and calls
    ``as_dict()`` for JSON; the item access goes in the release after next.
    """

    def as_dict(self) -> dict[str, Any]:          # pragma: no cover - every subclass has one
        raise NotImplementedError

    def __getitem__(self, key: str) -> Any:
        return self.as_dict()[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.as_dict().get(key, default)

    def keys(self):
        return self.as_dict().keys()

    def __contains__(self, key: object) -> bool:
        return key in self.as_dict()

    def __iter__(self):
        return iter(self.as_dict())


@dataclass(frozen=True)
class WorstSample(_DictView):
    """The sample with the largest claim margin V' - bound (the worst for the claim).

    Examples
    --------
    >>> w = WorstSample({"z": 6.1}, true_mass=8.0, vdot=-1.5, claim_margin=2e-13, V=3.0)
    >>> w.as_dict()
    {'state': {'z': 6.1}, 'true_mass': 8.0, 'vdot': -1.5, 'claim_margin': 2e-13, 'V': 3.0}
    >>> w
    WorstSample(vdot=-1.5, claim_margin=2e-13, V=3, true_mass=8; 1 states, outputs z=6.1)
    """

    state: dict[str, float]   # state name -> value (SI units; angles in rad, rates in rad/s)
    true_mass: float          # kg, the plant's mass at that sample
    vdot: float               # V' (units of V per s)
    claim_margin: float       # V' minus the claimed bound -sum mu sigma^2: > 0 violates it
    V: float                  # V of Eq. 46 there

    def as_dict(self) -> dict[str, Any]:
        """The old ``"worst"`` dict: state, true_mass, vdot, claim_margin, V."""
        return {"state": dict(self.state), "true_mass": self.true_mass, "vdot": self.vdot,
                "claim_margin": self.claim_margin, "V": self.V}

    def __repr__(self) -> str:
        outs = ", ".join(f"{n}={self.state[n]:.4g}" for n in CHANNELS if n in self.state)
        return (f"WorstSample(vdot={self.vdot:.4g}, claim_margin={self.claim_margin:.4g}, "
                f"V={self.V:.4g}, true_mass={self.true_mass:g}; {len(self.state)} states, "
                f"outputs {outs})")


@dataclass(frozen=True)
class UnsaturatedSummary(_DictView):
    """The samples whose commanded lifts stay in [0, lift_max] (the proof assumes the command
    reaches the plant). The fractions and the margin are None when there is no such sample
    (they stay in ``as_dict()`` as ``null``).

    Examples
    --------
    >>> UnsaturatedSummary(0, None, None, None).as_dict()["fraction_claim_holds"] is None
    True
    """

    samples: int                                # how many of the samples are unsaturated
    fraction_vdot_nonpositive: float | None     # of those, with V' <= 0 (within tolerance)
    fraction_claim_holds: float | None          # of those, with V' <= -sum mu sigma^2
    worst_claim_margin: float | None            # their largest V' - bound (> 0: violated)

    def as_dict(self) -> dict[str, Any]:
        """The old ``"unsaturated"`` dict (every key always there)."""
        return {"samples": self.samples,
                "fraction_vdot_nonpositive": self.fraction_vdot_nonpositive,
                "fraction_claim_holds": self.fraction_claim_holds,
                "worst_claim_margin": self.worst_claim_margin}


@dataclass(frozen=True)
class SampleBound(_DictView):
    """N >= ln(1/beta)/eps passing samples bound the violation probability by ``eps`` at
    confidence 1 - ``beta`` (:func:`samples_needed`).

    Examples
    --------
    >>> SampleBound(1e-3, 1e-3, samples_needed(1e-3, 1e-3)).as_dict()
    {'eps': 0.001, 'beta': 0.001, 'N': 6908}
    """

    eps: float      # violation probability bounded
    beta: float     # 1 - confidence
    N: int          # passing samples needed

    def as_dict(self) -> dict[str, Any]:
        return {"eps": self.eps, "beta": self.beta, "N": self.N}


@dataclass(frozen=True)
class LyapunovCheck(_DictView):
    """The result of :func:`check` (and of :func:`lyapunov`, ``quadadrc.lyapunov``): the
    paper's claim V' <= -sum mu sigma^2 sampled in one setting. Sampled, not certified.

    Every field is always there; ``as_dict()`` is the plain data ``quadadrc lyapunov
    --json`` prints (with the quadratic function under ``"quadratic"``). Reading it as
    ``res["fraction_claim_holds"]`` (the old dict's keys) still works for one release.

    Examples
    --------
    >>> r = check("exact-observer", samples=100, masses=(8.0,))
    >>> r.holds, r.violations, r.samples, r.worst.true_mass
    (True, 0, 100, 8.0)
    >>> r["fraction_claim_holds"] == r.fraction_claim_holds    # transitional dict access
    True
    >>> print(r)                                                # doctest: +ELLIPSIS
    LyapunovCheck: exact-observer setting, bp-aladrc, sampled, not certified
      kinematics paper, allocation paper; 100 samples (uniform in the box ..., seed 0)
      ...
      verdict: the claim holds on every sample
    """

    setting: str                # "exact-observer" (the proof's) or "full" (as simulated)
    samples: int                # samples evaluated (outside the excluded radius)
    seed: int                   # seeds numpy's PCG64
    controller: str             # the controller's name
    kinematics: str             # the plant's: "paper" or "rigid-body"
    allocation: str             # the controller's: "paper" or "decoupled"
    vehicle: VehicleParams      # the vehicle checked (with those kinematics)
    region: Region              # the sampling region's half-widths (m, rad, m/s, rad/s, ...)
    true_masses_kg: tuple       # kg: the true mass's values, an equal share of samples each
    gain_bounds: tuple[float, float]          # adapted gains' range, x nominal
    mass_estimate_kg: tuple[float, float]     # kg: the mass estimate's range
    fraction_vdot_nonpositive: float          # of the samples, with V' <= 0
    fraction_claim_holds: float               # of the samples, with V' <= -sum mu sigma^2
    tolerance: float            # slack: tolerance * (1 + |bound| + |V'|)
    worst: WorstSample          # the sample with the largest claim margin
    certified_level: float      # largest c with every sample of V <= c passing
    fraction_saturated: float   # of the samples, with a commanded lift outside [0, lift_max]
    unsaturated: UnsaturatedSummary
    samples_needed: SampleBound
    w0_scale: float = 1.0       # the observers' bandwidths times this (full setting)

    label: ClassVar[str] = "sampled, not certified"
    certified_level_note: ClassVar[str] = (
        "largest c with every sample of V <= c passing (no violation: the largest V sampled)")

    @property
    def sampler(self) -> str:
        """How the samples were drawn."""
        return f"uniform in the {self.region.kind} (numpy PCG64)"

    @property
    def excluded_radius(self) -> float:
        """Normalised radius around the equilibrium left out of the samples."""
        return self.region.excluded

    @property
    def violations(self) -> int:
        """How many samples violate the claim (beyond the tolerance)."""
        return int(round(self.samples * (1.0 - self.fraction_claim_holds)))

    @property
    def holds(self) -> bool:
        """Whether the claim holds on every sample (sampled, not certified)."""
        return self.violations == 0

    @property
    def verdict(self) -> str:
        """One line: the claim holds on every sample, or on how many it fails."""
        if self.holds:
            return "the claim holds on every sample"
        return f"the claim fails on {self.violations} of {self.samples} samples"

    def as_dict(self) -> dict[str, Any]:
        """The plain data (JSON-serialisable) that :func:`check` returned as a dict before
        this class: the same keys in the same order (``quadadrc lyapunov --json``)."""
        lo, hi = self.gain_bounds
        return {
            "setting": self.setting, "samples": self.samples, "seed": self.seed,
            "controller": self.controller, "kinematics": self.kinematics,
            "allocation": self.allocation, "vehicle": asdict(self.vehicle),
            "region": asdict(self.region) | {"true_mass_kg": list(self.true_masses_kg),
                                             "gains": f"[{lo:g}, {hi:g}] x nominal",
                                             "mass_estimate_kg": list(self.mass_estimate_kg)},
            "sampler": self.sampler,
            "excluded_radius": self.excluded_radius,
            "fraction_vdot_nonpositive": self.fraction_vdot_nonpositive,
            "fraction_claim_holds": self.fraction_claim_holds,
            "tolerance": self.tolerance,
            "worst": self.worst.as_dict(),
            "certified_level": self.certified_level,
            "fraction_saturated": self.fraction_saturated,
            "unsaturated": self.unsaturated.as_dict(),
            "certified_level_note": self.certified_level_note,
            "label": self.label,
            "samples_needed": self.samples_needed.as_dict(),
            "w0_scale": self.w0_scale,
        }

    def __repr__(self) -> str:
        w, u = self.worst, self.unsaturated
        masses = f"{min(self.true_masses_kg):g}-{max(self.true_masses_kg):g} kg" \
            if len(self.true_masses_kg) > 1 else f"{self.true_masses_kg[0]:g} kg"
        lines = [
            f"LyapunovCheck: {self.setting} setting, {self.controller}, {self.label}",
            f"  kinematics {self.kinematics}, allocation {self.allocation}; {self.samples} "
            f"samples ({self.sampler}, seed {self.seed})",
            f"  true mass {masses}, {100 * self.fraction_saturated:.1f} % of the samples "
            "saturate a rotor",
            f"  V' <= -sum mu sigma^2 (tolerance {self.tolerance:g}) on "
            f"{100 * self.fraction_claim_holds:.2f} % ({self.violations} violations); "
            f"V' <= 0 on {100 * self.fraction_vdot_nonpositive:.2f} %",
            ("  unsaturated: none" if u.fraction_claim_holds is None else
             f"  unsaturated ({u.samples} samples): claim on {100 * u.fraction_claim_holds:.2f}"
             f" %, V' <= 0 on {100 * (u.fraction_vdot_nonpositive or 0.0):.2f} %, worst margin "
             f"{u.worst_claim_margin:.4g}"),
            f"  worst sample: V' = {w.vdot:.4g}, claim margin {w.claim_margin:.4g}, "
            f"V = {w.V:.4g}, true mass {w.true_mass:g} kg",
            f"  every sample with V <= {self.certified_level:.4g} passes",
            f"  verdict: {self.verdict}",
        ]
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class QuadraticLyapunov(_DictView):
    """The result of :func:`quadratic`: a quadratic Lyapunov function x^T P x of the
    linearised loop and a sampled region-of-attraction estimate (sampled, not certified).

    When the linearised loop is not asymptotically stable no such P exists (``exists`` is
    False): the fields from ``A`` on are None then, and ``as_dict()`` leaves their keys out,
    as :func:`quadratic`'s dict always did. ``q["P"]`` (the old dict's keys, and
    ``q["_plane_phi_theta"]``) still works for one release.

    Examples
    --------
    >>> q = quadratic(samples=100)
    >>> q.exists, q.P.shape == (len(q.state_names),) * 2, q.P_min_eig > 0
    (True, True, True)
    >>> sorted(q.roa_largest_error_deg)
    ['phi', 'psi', 'theta', 'z']
    """

    controller: str                  # the controller's name
    op: str                          # the operating point's name ("hover", ...)
    state_names: tuple[str, ...]     # the loop states kept in A (parameter states set aside)
    kinematics: str                  # the plant's
    allocation: str                  # the controller's
    vehicle: VehicleParams
    exists: bool                     # whether the linearised loop is asymptotically stable
    max_real_part: float             # 1/s, the largest real part of A's eigenvalues
    A: np.ndarray | None = None      # n x n, the linearised loop (SI units, rad)
    P: np.ndarray | None = None      # n x n, solves A^T P + P A = -Q
    Q: np.ndarray | None = None      # n x n, diagonal: 1 / (physical size)^2
    lyap_residual_relative: float | None = None   # max |A^T P + P A + Q| / max |Q|
    P_min_eig: float | None = None                # smallest eigenvalue of P (> 0)
    roa_level: float | None = None   # c: the estimate is x^T P x <= c (x from the equilibrium)
    roa_samples: int | None = None   # samples of the nonlinear V_P' behind roa_level
    # output -> the largest error in it alone inside the estimate (m for z, rad for angles)
    roa_largest_error: dict[str, float] | None = None
    # the roll-pitch plane for the figure: (grid points (k x 2, rad), V_P' < 0 there (k,),
    # P's 2 x 2 block); not in as_dict()
    plane_phi_theta: tuple | None = field(default=None, repr=False)

    @property
    def roa_largest_error_deg(self) -> dict[str, float] | None:
        """:attr:`roa_largest_error` with the angles in degrees (z stays in m)."""
        if self.roa_largest_error is None:
            return None
        return {k: (math.degrees(v) if k != "z" else v)
                for k, v in self.roa_largest_error.items()}

    def as_dict(self) -> dict[str, Any]:
        """The plain data (JSON-serialisable; the CLI's ``"quadratic"``): :func:`quadratic`'s
        old dict without its private ``"_plane_phi_theta"``; without a P only the head,
        ``exists`` and ``max_real_part``."""
        d: dict[str, Any] = {"controller": self.controller, "op": self.op,
                             "state_names": list(self.state_names),
                             "kinematics": self.kinematics, "allocation": self.allocation,
                             "vehicle": asdict(self.vehicle), "exists": self.exists,
                             "max_real_part": self.max_real_part}
        if not self.exists:
            return d
        assert self.A is not None and self.P is not None and self.Q is not None
        return d | {"A": self.A.tolist(), "P": self.P.tolist(), "Q": self.Q.tolist(),
                    "lyap_residual_relative": self.lyap_residual_relative,
                    "P_min_eig": self.P_min_eig, "roa_level": self.roa_level,
                    "roa_samples": self.roa_samples,
                    "roa_largest_error": self.roa_largest_error,
                    "roa_largest_error_deg": self.roa_largest_error_deg}

    def __getitem__(self, key: str) -> Any:
        if key == "_plane_phi_theta" and self.plane_phi_theta is not None:
            return self.plane_phi_theta     # the old dict's private figure data (transitional)
        return self.as_dict()[key]

    def __repr__(self) -> str:
        head = (f"QuadraticLyapunov: {self.controller} at {self.op}, kinematics "
                f"{self.kinematics}, allocation {self.allocation}; "
                f"{len(self.state_names)} loop states")
        if not self.exists:
            return (f"{head}\n  none exists: the linearised loop is not asymptotically stable "
                    f"(largest real part {self.max_real_part:.4g} 1/s)")
        e = self.roa_largest_error_deg or {}
        reach = ", ".join(f"{k} {v:.2f} m" if k == "z" else f"{k} {v:.1f} deg"
                          for k, v in e.items())
        return "\n".join([
            head,
            f"  P > 0 (min eig {self.P_min_eig:.3g}), relative residual "
            f"{self.lyap_residual_relative:.1e}; largest real part {self.max_real_part:.4g} 1/s",
            f"  region of attraction on {self.roa_samples} samples: x^T P x <= "
            f"{self.roa_level:.3g}",
            f"  an error in one output alone up to: {reach}",
            "  verdict: a quadratic Lyapunov function exists (sampled region, not certified)"])


@dataclass(frozen=True)
class LyapunovGraph:
    """V, V' and the claimed bound as CasADi Functions of (x, ref, m_true), with names."""

    setting: str
    state_names: tuple[str, ...]
    V: ca.Function           # (x, ref, m) -> V
    Vdot: ca.Function        # (x, ref, m) -> V'
    bound: ca.Function       # (x, ref, m) -> -sum mu sigma^2 (the paper's right-hand side)
    x_eq: np.ndarray         # the reference equilibrium
    ref: np.ndarray          # 4 x 3
    sample_spec: list        # per state: (kind, half-width) used by the sampler
    rhs: ca.Function | None = None   # (x, ref, m) -> xdot, for trajectories
    lifts: ca.Function | None = None  # (x, ref, m) -> commanded lifts (saturation check)
    lift_max: float = 60.0
    beta2: tuple = ()                 # nominal LESO beta2 per channel (full setting)
    kinematics: str = "paper"
    allocation: str = "paper"
    rates: ca.Function | None = None  # (x, ref, m) -> true output rates [z', eta'] (full)
    accel: ca.Function | None = None  # (x, ref, m) -> their derivative along the flow (full)
    # n -> (the functions mapped over n samples, the FunctionBuffers they are called through)
    cache: dict = field(default_factory=dict, compare=False, repr=False)


def _V_terms(ctrl, e1, e1dot, khat_p, khat_d, m_hat, m_true):
    """V of Eq. 46 summed over the channels (altitude's sigma is chi_z), and the claimed
    bound -sum mu sigma^2 (mu = alpha = xi = wc of each channel)."""
    V, bound = 0, 0
    for i, ch in enumerate(CHANNELS):
        t = ctrl.tuning(ch)
        xi = ctrl.xi(ch)
        sigma = xi * e1[i] + e1dot[i]
        phi, zeta = ctrl.adaptation_gains(ch)
        kp_t, kd_t = t.kp - khat_p[i], t.kd - khat_d[i]   # ideal minus estimate
        V = V + 0.5 * sigma ** 2 + kp_t ** 2 / (2 * phi) + kd_t ** 2 / (2 * zeta)
        bound = bound - xi * sigma ** 2
    V = V + (m_hat - m_true) ** 2 / (2 * ctrl.mass_gain() * m_true)
    return V, bound


def _vehicle(m_true: float, kinematics: str | None = None, base=None) -> VehicleParams:
    """The vehicle (the paper's 5 kg frame, or ``base``) with a load making the total
    ``m_true`` (5 to 11 kg for the paper's: frame to frame plus its largest load)."""
    v0 = as_vehicle(base)
    v0 = v0.with_overrides(kinematics=kinematics or v0.kinematics)
    check_range("true mass", m_true, v0.vehicle_mass, v0.vehicle_mass + v0.max_load)
    # clamped: m_true - frame can round past the largest load (2.4 - 1.6 > 0.8)
    return v0.with_overrides(load_mass=min(max(m_true - v0.vehicle_mass, 0.0), v0.max_load))


def _controller(w0_scale: float = 1.0, vehicle=None, controller="bp-aladrc", **params):
    """The controller the check runs: a name or an object, for ``vehicle`` and ``params``;
    it must have the adaptive laws of Eq. 46 (the ``lyapunov`` capability)."""
    v = as_vehicle(vehicle)
    if params.get("tuning") is not None:
        params = {k: x for k, x in params.items() if k != "tuning"} | load_tuning(
            params["tuning"])
    params.pop("tuning", None)
    if w0_scale != 1.0:
        params = params | {"w0_scale": w0_scale}
    ctrl = resolve_controller(controller, v, None, params)
    require(ctrl, "lyapunov", "the Lyapunov check of Eq. 46")
    return v, ctrl


def _euler_accelerations(xp, L, v: VehicleParams):
    """The outputs' true rates [z', phi', theta', psi'] and the attitude's accelerations
    eta'' (affine in the lifts L): the rates' derivative along the plant's flow, so the same
    expression serves both kinematics (for the rigid body eta'' = d/dt (W^-1 omega))."""
    rates = dyn.output_rates(xp, v)
    xp_dot = dyn.plant_rhs(0.0, xp, L, ca.DM.zeros(4), v)
    return rates, ca.jtimes(rates[1:4], xp, xp_dot)


def exact_observer_graph(m_true: float, kinematics: str | None = None, controller="bp-aladrc",
                         vehicle=None, **params) -> LyapunovGraph:
    """The proof's setting: the observer states are the plant states and the total
    disturbance is cancelled exactly, so each attitude channel obeys y'' = u_p (for the rigid
    body: the Euler-angle accelerations, whatever the body rates do). The adaptive laws, the
    altitude law (Eq. 37) and the mass law are the controller's own (its methods). The lifts
    are solved for the demanded accelerations, so the allocation plays no part here.

    States: the 12 plant states (``kinematics``), then the adapted gains' states per channel
    and the mass estimate's, named as the controller names them (``gain_states(ch)``,
    ``mass_state()``).
    """
    v0 = as_vehicle(vehicle)
    v = _vehicle(m_true, kinematics, v0)
    _, ctrl = _controller(vehicle=v, controller=controller, bp_enabled=False,
                          mass=v0.total_mass, **params)
    plant_names = dyn.state_names(v)
    n_p = len(plant_names)
    xp = ca.SX.sym("xp", n_p)
    k = ca.SX.sym("k", 8)
    mh = ca.SX.sym("mh")
    ref = ca.SX.sym("ref", 4, 3)
    y = dyn.outputs(xp)
    L = ca.SX.sym("L", 4)
    ydot, acc = _euler_accelerations(xp, L, v)
    # The controller's state view with exact estimates: z1 = y, z2 = y' (z3 unused here).
    xs = {"leso": [ca.vertcat(y[i], ydot[i], 0) for i in range(4)],
          **{f"k_{ch}": k[2 * i:2 * i + 2] for i, ch in enumerate(CHANNELS)}, "mass": mh}
    inp = ControllerInputs(t=ca.SX.sym("t"), xc=ca.SX.sym("unused", 0), y=y, ref=ref)
    kp, kd = ctrl.pd_gains(inp, xs)
    mass = ctrl.mass_value(inp, xs)
    ctx = LawContext(inp=inp, xs=xs, betas=None, kp=kp, kd=kd, mass=mass)
    u_z = ctrl.channel_command(0, ctx)                                # Eq. 37
    u_p = [ctrl.accel_demand(i, inp, xs, kp[i], kd[i]) for i in (1, 2, 3)]
    # Exact cancellation: lifts that give the demanded angular accelerations (the plant is
    # affine in the lifts) and the Eq.-37 total lift m_hat u_z / (cos phi cos theta).
    Bm = ca.jacobian(acc, L)
    a0 = ca.substitute(acc, L, ca.DM.zeros(4))
    c = ca.fmax(ca.cos(y[1]) * ca.cos(y[2]), ctrl.tilt_floor)
    M = ca.vertcat(ca.DM.ones(1, 4), Bm)
    lifts = ca.solve(M, ca.vertcat(mass * u_z / c, ca.vertcat(*u_p) - a0))
    xp_dot = dyn.plant_rhs(0.0, xp, lifts, ca.DM.zeros(4), v)
    u = ca.vertcat(u_z, *u_p)
    adapt = ctrl.extra_dynamics(ctx, u, u)                           # gates = 1: no saturation
    x = ca.vertcat(xp, k, mh)
    xdot = ca.vertcat(xp_dot, adapt)
    e1 = ref[:, 0] - y
    e1dot = ref[:, 1] - ydot
    m = ca.SX.sym("m")
    V, bound = _V_terms(ctrl, e1, e1dot, k[0::2], k[1::2], mh, m)
    Vdot = ca.dot(ca.gradient(V, x), xdot)
    names = tuple(plant_names) + tuple(n for ch in CHANNELS for n in ctrl.gain_states(ch)) + \
        (ctrl.mass_state(),)
    refv = np.zeros((4, 3))
    refv[0, 0] = 6.0
    x_eq = np.zeros(len(names))
    x_eq[2] = 6.0
    x_eq[n_p:n_p + 8] = np.ravel([[ctrl.tuning(ch).kp, ctrl.tuning(ch).kd] for ch in CHANNELS])
    x_eq[-1] = m_true
    spec = _plant_spec(plant_names) + [("gain", ctrl.tuning(ch).kp if j == 0 else
                                        ctrl.tuning(ch).kd)
                                       for ch in CHANNELS for j in (0, 1)] + [("mass", None)]
    args = [x, ref, m]
    return LyapunovGraph("exact-observer", names, ca.Function("V", args, [V]),
                         ca.Function("Vdot", args, [Vdot]), ca.Function("bound", args, [bound]),
                         x_eq, refv, spec, ca.Function("rhs", args, [xdot]),
                         ca.Function("lifts", args, [lifts]), v.lift_max,
                         kinematics=v.kinematics, allocation=ctrl.allocation)


def _plant_spec(names) -> list:
    """Per plant state: what the sampler draws (rates: Euler or body rates alike)."""
    spec: list[tuple[str, float | None]] = []
    for n in names:
        if n in ("x", "y", "vx", "vy"):
            spec.append(("fixed", 0.0))
        elif n == "z":
            spec.append(("e_z", None))
        elif n in ("phi", "theta", "psi"):
            spec.append(("e_att", None))
        elif n == "vz":
            spec.append(("rate_z", None))
        else:
            spec.append(("rate_att", None))
    return spec


def full_graph(m_true: float | None = None, w0_scale: float = 1.0,
               kinematics: str | None = None,
               controller="bp-aladrc", vehicle=None, **params) -> LyapunovGraph:
    """The full closed loop as simulated (plant + LESO + network + adaptive states), with V
    built from the observer-based errors the laws use (e1 = r - z1, e1' = r' - z2); the
    plant's ``kinematics`` and the controller's ``allocation`` (in ``params``) as simulated."""
    v0 = as_vehicle(vehicle)
    v = v0.with_overrides(kinematics=kinematics or v0.kinematics) if m_true is None else \
        _vehicle(m_true, kinematics, v0)
    _, ctrl = _controller(w0_scale, vehicle=v, controller=controller, mass=v0.total_mass,
                          **params)
    hover = ReferenceSet(z=Step(6.0), phi=Step(0.0), theta=Step(0.0), psi=Step(0.0))
    xp0 = np.zeros(12)
    xp0[2] = 6.0
    cl = build_closed_loop(v, ctrl, hover, x0_plant=xp0)
    x = ca.SX.sym("x", cl.n_states)
    ref = ca.SX.sym("ref", 4, 3)
    xdot = cl.core(0.0, x, ca.DM.zeros(4), ref, ca.DM.zeros(4), ca.DM.ones(4))[0]
    names = cl.state_names
    idx = {n: i for i, n in enumerate(names)}
    e1 = ca.vertcat(*[ref[i, 0] - x[idx[f"z1_{ch}"]] for i, ch in enumerate(CHANNELS)])
    e1dot = ca.vertcat(*[ref[i, 1] - x[idx[f"z2_{ch}"]] for i, ch in enumerate(CHANNELS)])
    # The adapted gains' and the mass estimate's states, as the controller names them.
    gains = {ch: ctrl.gain_states(ch) for ch in CHANNELS}
    role = {n: (ch, j) for ch, pair in gains.items() for j, n in enumerate(pair)}
    mass_name = ctrl.mass_state()
    kp = [x[idx[gains[ch][0]]] for ch in CHANNELS]
    kd = [x[idx[gains[ch][1]]] for ch in CHANNELS]
    m = ca.SX.sym("m")
    V, bound = _V_terms(ctrl, e1, e1dot, kp, kd, x[idx[mass_name]], m)
    Vdot = ca.dot(ca.gradient(V, x), xdot)
    # Equilibrium: the observer holds gravity in z3_z; everything else at its initial value.
    x_eq = cl.x0.copy()
    x_eq[idx["z3_z"]] = -v.g
    x_eq[idx[mass_name]] = v.total_mass
    plant_names = dyn.state_names(v)
    plant_spec = _plant_spec(plant_names)
    spec = []
    for n in names:
        if n in plant_names:
            spec.append(plant_spec[plant_names.index(n)])
        elif n.startswith(("z1_", "z2_", "z3_")):
            spec.append((f"obs{n[1]}", n))
        elif n in role:
            ch, j = role[n]
            t = ctrl.tuning(ch)
            spec.append(("gain", t.kp if j == 0 else t.kd))
        elif n == mass_name:
            spec.append(("mass", None))
        else:                                   # network weights and sensitivities: as initial
            spec.append(("fixed", x_eq[idx[n]]))
    refv = np.zeros((4, 3))
    refv[0, 0] = 6.0
    args = [x, ref, m]
    sig = cl.signals(0.0, x, ca.DM.zeros(4))
    lifts = ca.vertcat(*[sig[cl.signal_names.index(f"L{i}_cmd")] for i in (1, 2, 3, 4)])
    # The outputs' true rates and accelerations along the loop's own flow (the observer
    # errors are sampled around them: _consistent_observer).
    xp = x[:cl.n_plant]
    rates = dyn.output_rates(xp, v)
    accel = ca.jtimes(rates, xp, xdot[:cl.n_plant])
    return LyapunovGraph("full", names, ca.Function("V", args, [V]),
                         ca.Function("Vdot", args, [Vdot]), ca.Function("bound", args, [bound]),
                         x_eq, refv, spec, ca.Function("rhs", args, [xdot]),
                         ca.Function("lifts", args, [lifts]), v.lift_max,
                         tuple(ctrl.tuning(ch).leso_gains[1] for ch in CHANNELS),
                         kinematics=v.kinematics, allocation=ctrl.allocation,
                         rates=ca.Function("rates", args, [rates]),
                         accel=ca.Function("accel", args, [accel]))


def sample(g: LyapunovGraph, region: Region, n: int, rng, m_true: float,
           bounds: tuple[float, float] = (5.0, 11.0), pd_bounds: tuple[float, float] = (0.5, 2.0)
           ) -> tuple[np.ndarray, np.ndarray]:
    """n states of graph ``g`` drawn in ``region`` around its equilibrium (``rng`` a NumPy
    Generator, ``m_true`` the true mass [kg], the mass estimate in ``bounds`` and the adapted
    gains in ``pd_bounds`` x nominal), and each one's normalised distance from it."""
    X = np.tile(g.x_eq, (n, 1))
    width = {"e_z": region.e_z, "e_att": region.e_att, "rate_z": region.rate_z,
             "rate_att": region.rate_att, "obs1": region.obs_pos, "obs2": region.obs_rate,
             "obs3": region.obs_dist}
    cols = [j for j, (kind, _) in enumerate(g.sample_spec) if kind in width]
    if region.kind == "box":
        U = rng.uniform(-1.0, 1.0, (n, len(cols)))
    else:
        D = rng.standard_normal((n, len(cols)))
        D /= np.linalg.norm(D, axis=1, keepdims=True)
        U = D * rng.uniform(0, 1, (n, 1)) ** (1.0 / len(cols))
    for c, j in enumerate(cols):
        kind, _ = g.sample_spec[j]
        X[:, j] += width[kind] * U[:, c]
    for j, (kind, nominal) in enumerate(g.sample_spec):
        if kind == "gain":
            X[:, j] = nominal * rng.uniform(*pd_bounds, n)
        elif kind == "mass":
            X[:, j] = rng.uniform(*bounds, n)
    radius = np.max(np.abs(U), axis=1) if region.kind == "box" else np.linalg.norm(U, axis=1)
    if any(kind.startswith("obs") for kind, _ in g.sample_spec):
        X = _consistent_observer(g, X, m_true)
    return X, radius


def _consistent_observer(g: LyapunovGraph, X: np.ndarray, m_true: float) -> np.ndarray:
    """Put the observer errors around the state they estimate: z1 = y + d1, z2 = y' + d2,
    z3 = f + d3 with f the true total disturbance at that state (f = y'' - b0 u_applied, a
    fixed point since u depends on z3: iterated to round-off)."""
    idx = {n: i for i, n in enumerate(g.state_names)}
    n = X.shape[0]
    d = {ch: [X[:, idx[f"z{k}_{ch}"]] - g.x_eq[idx[f"z{k}_{ch}"]] for k in (1, 2, 3)]
         for ch in CHANNELS}
    maps, cache = _maps(g, n)
    args = {1: _refs(g, n), 2: np.full(n, float(m_true))}
    rates = numpy_call(maps["rates"], args | {0: X.T}, 0, cache).T   # plant part only
    for i, ch in enumerate(CHANNELS):
        X[:, idx[f"z1_{ch}"]] = X[:, idx[ch]] + d[ch][0]
        X[:, idx[f"z2_{ch}"]] = rates[:, i] + d[ch][1]
    beta2 = dict(zip(CHANNELS, g.beta2, strict=True))
    for _ in range(60):
        Xd, acc = (v.T for v in (numpy_call(maps[k], args | {0: X.T}, 0, cache)
                                 for k in ("rhs", "accel")))
        step = 0.0
        for i, ch in enumerate(CHANNELS):
            i3 = idx[f"z3_{ch}"]
            e = X[:, idx[ch]] - X[:, idx[f"z1_{ch}"]]
            f_true = acc[:, i] - Xd[:, idx[f"z2_{ch}"]] + X[:, i3] + beta2[ch] * e
            new = f_true + d[ch][2]
            step = max(step, float(np.abs(new - X[:, i3]).max()))
            X[:, i3] = new
        if step < 1e-12:
            break
    return X



def _maps(g: LyapunovGraph, n: int, threads: int = 2):
    """The graph's functions mapped over n samples (threaded, built once per n) and the
    buffer cache they are called through."""
    if n not in g.cache:
        g.cache[n] = ({k: getattr(g, k).map(n, "thread", threads)
                       for k in ("V", "Vdot", "bound", "lifts", "rhs", "rates", "accel")
                       if getattr(g, k) is not None}, FunctionBuffers())
    return g.cache[n]


def _refs(g: LyapunovGraph, n: int) -> np.ndarray:
    """The 4 x 3 reference repeated n times side by side (the maps' second input)."""
    return np.tile(g.ref.reshape(-1, 1, order="F"), (1, n)).reshape(4, 3 * n, order="F")


def evaluate(g: LyapunovGraph, X: np.ndarray, m_true: float, threads: int = 2):
    """V, V', the claimed bound and the commanded lifts on the rows of ``X`` (one mapped,
    threaded CasADi call each, results written straight into NumPy through function
    buffers)."""
    maps, cache = _maps(g, n := X.shape[0], threads)
    args = {0: X.T, 1: _refs(g, n), 2: np.full(n, float(m_true))}
    V, D, B = (numpy_call(maps[k], args, 0, cache).ravel() for k in ("V", "Vdot", "bound"))
    L = numpy_call(maps["lifts"], args, 0, cache).T
    return V, D, B, L


def check(setting: str = "exact-observer", samples: int = 20000, seed: int = 0,
          region: Region | None = None, masses=None, w0_scale: float = 1.0,
          tolerance: float = TOLERANCE, kinematics: str | None = None,
          controller="bp-aladrc", vehicle=None, **params) -> LyapunovCheck:
    """Sample V' and the claimed bound -sum mu sigma^2 (Eqs. 46-50) in one setting.

    The true mass takes each of ``masses`` for an equal share of the samples (the graph is
    built once per mass and evaluated in one mapped call). The rates sampled are the plant's
    rate states (Euler rates or body rates, within the same box).

    Parameters
    ----------
    setting : {"exact-observer", "full"}
        The proof's setting (observer states equal the plant's) or the loop as simulated.
    samples : int
        Number of samples drawn (those within ``region.excluded`` of the equilibrium are
        left out).
    seed : int
        Seeds numpy's PCG64.
    region : Region, optional
        Where the samples are drawn (SI, rad): a :class:`Region`; default ``Region()``.
    masses : sequence of float, optional
        The true masses [kg], a non-empty sequence, each between the frame alone and the
        frame with its largest load ([5, 11] kg for the paper's vehicle); default five over
        that range.
    w0_scale : float
        The observers' bandwidths times this (full setting).
    tolerance : float
        Slack of the claimed bound for round-off, absolute and relative: a sample passes when
        V' - bound <= tolerance * (1 + |bound| + |V'|); in [0, 1e-3] (default 1e-9; a larger
        one would pass violations, at 1 every sample).
    kinematics : {"paper", "rigid-body"}, optional
        The plant's; default the vehicle's.
    controller : str or Controller or ClosedLoop
        A controller with the ``lyapunov`` capability (the BP-ALADRC family), or a
        ``ClosedLoop`` (``quadadrc.closed_loop``): its controller on its vehicle, as built
        (less the load release: the true masses are ``masses``); ``vehicle``,
        ``kinematics``, ``w0_scale`` and controller parameters are refused beside it.
    vehicle : VehicleParams or path, optional
        The paper's (default), or a user's ``VehicleParams`` or vehicle file
        (model/vehicle_file.py).
    **params
        The controller's parameters (``allocation``, ``pd_rate``, ``tuning``, ...).

    Returns
    -------
    LyapunovCheck
        The fractions of samples with V' <= 0 and with the claim, the worst sample, the
        unsaturated samples apart, a sublevel every sample of which passes.
        ``.as_dict()`` is the plain data of ``quadadrc lyapunov --json``. Sampled, not
        certified.

    Examples
    --------
    >>> r = check("exact-observer", samples=100, masses=(8.0,))
    >>> r.verdict, r.worst.claim_margin < 1e-9
    ('the claim holds on every sample', True)
    """
    if setting not in SETTINGS:
        raise InputError(f"setting = {setting!r} is not known; allowed: " + ", ".join(SETTINGS))
    # Both ranges are whole: checked() gives ints.
    samples = int(checked("samples", samples))
    seed = int(checked("seed", seed))
    tolerance = number("tolerance", tolerance, 0.0, TOLERANCE_MAX)
    if region is None:
        region = Region()
    elif not isinstance(region, Region):
        raise InputError(f"region = {region!r} is not allowed; allowed: a "
                         "quadadrc.analysis.lyapunov.Region (Region(kind='ball'), "
                         "Region().scaled(2.0), ...) or None (the default Region())")
    if isinstance(controller, ClosedLoop):
        controller, vehicle = _loop_parts(controller, vehicle, kinematics, w0_scale, params)
    v = as_vehicle(vehicle)
    kinematics = kinematics or v.kinematics        # None: the vehicle's ("paper" for the paper's)
    if v.max_load <= 0.0:
        raise InputError(f"max_load = {v.max_load:g} kg: the check samples the mass estimate "
                         "between the frame alone and the frame with its largest load, so "
                         "it needs max_load > 0 kg (a vehicle that carries something)")
    mass_bounds = (v.vehicle_mass, v.vehicle_mass + v.max_load)
    if masses is None:      # five, from the frame alone to the largest load (5 to 11 kg)
        masses = tuple(round(float(m), 12) for m in np.linspace(*mass_bounds, 5))
    else:
        masses = _masses(masses, *mass_bounds)
    _, ctrl0 = _controller(w0_scale, v.with_overrides(kinematics=kinematics), controller,
                           **params)
    p = ctrl0.params
    rng = np.random.default_rng(seed)
    per = [samples // len(masses) + (1 if i < samples % len(masses) else 0)
           for i in range(len(masses))]
    rows = []
    names = None
    for m_true, n in zip(masses, per, strict=True):
        if n == 0:
            continue
        g = (exact_observer_graph(m_true, kinematics, controller, v, **params)
             if setting == "exact-observer"
             else full_graph(m_true, w0_scale, kinematics, controller, v, **params))
        names = g.state_names
        X, rad = sample(g, region, n, rng, m_true, mass_bounds, (p.pd_lower, p.pd_upper))
        Vs, Ds, Bs, Ls = evaluate(g, X, m_true)
        sat = (Ls < 0).any(axis=1) | (Ls > g.lift_max).any(axis=1)
        rows.append((X, rad, Vs, Ds, Bs, np.full(n, m_true), sat))
    assert names is not None        # samples >= 10: some mass gets a share
    X, rad, Vs, Ds, Bs, Ms, Sat = (np.concatenate(c) for c in zip(*rows, strict=True))
    keep = rad >= region.excluded
    X, Vs, Ds, Bs, Ms, Sat = X[keep], Vs[keep], Ds[keep], Bs[keep], Ms[keep], Sat[keep]
    slack = tolerance * (1.0 + np.abs(Bs) + np.abs(Ds))
    margin = Ds - Bs                    # > 0 where the claimed bound is violated
    holds = margin <= slack
    nonpos = Ds <= slack
    w = int(np.argmax(margin))
    bad_V = Vs[~holds]
    level = float(bad_V.min()) if bad_V.size else float(Vs.max())
    uns = ~Sat
    unsat = UnsaturatedSummary(
        int(uns.sum()),
        float(nonpos[uns].mean()) if uns.any() else None,
        float(holds[uns].mean()) if uns.any() else None,
        float(margin[uns].max()) if uns.any() else None)
    return LyapunovCheck(
        setting=setting, samples=int(keep.sum()), seed=seed, controller=ctrl0.name,
        kinematics=kinematics, allocation=p.allocation,
        vehicle=v.with_overrides(kinematics=kinematics), region=region,
        true_masses_kg=tuple(masses), gain_bounds=(p.pd_lower, p.pd_upper),
        mass_estimate_kg=(round(mass_bounds[0], 12), round(mass_bounds[1], 12)),
        fraction_vdot_nonpositive=float(nonpos.mean()),
        fraction_claim_holds=float(holds.mean()),
        tolerance=tolerance,
        worst=WorstSample(dict(zip(names, (float(x) for x in X[w]), strict=True)),
                          true_mass=float(Ms[w]), vdot=float(Ds[w]),
                          claim_margin=float(margin[w]), V=float(Vs[w])),
        certified_level=level,
        fraction_saturated=float(Sat.mean()),
        unsaturated=unsat,
        samples_needed=SampleBound(1e-3, 1e-3, samples_needed(1e-3, 1e-3)),
        w0_scale=w0_scale)


def _loop_parts(loop: ClosedLoop, vehicle, kinematics, w0_scale: float, params: dict):
    """(controller, vehicle) of a ClosedLoop given as :func:`check`'s controller; what would
    change either, given beside it, is refused (the first one named). The vehicle comes
    without its load release: the check sets the true mass itself, from the frame alone to
    the largest load (a release to 0.5 kg would refuse the frame alone), at t = 0."""
    beside = ([("vehicle", vehicle is not None), ("kinematics", kinematics is not None),
               ("w0_scale", w0_scale != 1.0)] + [(k, True) for k in params])
    for name, given in beside:
        if given:
            raise InputError(f"{name} given with a ClosedLoop: the Lyapunov check uses it as it "
                             "was built (build it with that value instead)")
    return loop.controller, loop.vehicle.with_overrides(release=LoadRelease())


def _masses(masses, lo: float, hi: float) -> tuple[float, ...]:
    """``masses`` of :func:`check` as a tuple of numbers, each in [lo, hi] kg (the frame alone
    to the frame with its largest load), or an :class:`InputError` naming ``masses``."""
    allowed = (f"a non-empty sequence of true masses in [{lo:g}, {hi:g}] kg (the frame alone "
               "to the frame with its largest load)")
    if not isinstance(masses, (list, tuple, np.ndarray)) or np.ndim(masses) != 1 and \
            isinstance(masses, np.ndarray):
        raise InputError(f"masses = {masses!r} is not allowed; allowed: {allowed}")
    if len(masses) == 0:
        raise InputError(f"masses = {masses!r} is empty; allowed: {allowed}")
    checked_ = tuple(number(f"masses[{i}]", m, lo, hi, unit="kg") for i, m in enumerate(masses))
    # as given where that is plain data (8 stays 8 in as_dict), NumPy's numbers as floats
    return tuple(m if type(m) in (int, float) else c
                 for m, c in zip(masses, checked_, strict=True))


def quadratic(controller="bp-aladrc", op="hover", samples: int = 4000, seed: int = 0,
              **overrides) -> QuadraticLyapunov:
    """Quadratic Lyapunov function of the linearised loop and a sampled region of attraction.

    The network weights and adapted PD gains are set aside: at the equilibrium they do not act
    on the rest of the loop (checked) and their own modes are neutral. Everything else stays in
    A: plant, observers, filters, the network's sensitivities and the mass estimate (coupled
    at first order: m_hat' = kappa chi (a + g) with a + g = g there). P solves
    A^T P + P A = -Q in coordinates scaled by the physical sizes of the states; the
    region-of-attraction estimate is the largest level of x^T P x on which the nonlinear
    V_P' = 2 dx^T P f(x* + dx) stays negative on samples.

    Parameters
    ----------
    controller : str or Controller or ClosedLoop
        The controller of the loop, by name or as an object; or a ``ClosedLoop``
        (``quadadrc.closed_loop``), linearised as built (no overrides then).
    op : str or OperatingPoint
        The operating point linearised at (``"hover"``, ``"case1-final"``, ...).
    samples : int
        Samples of the nonlinear V_P' behind the region estimate, in [10, 1e6] (as
        :func:`check`'s).
    seed : int
        Seeds the sampled directions and levels, in [0, 2^63 - 1].
    **overrides
        Those of :func:`quadadrc.analysis.linear.linear_model` (``kinematics``,
        ``allocation``, ``vehicle``, ``tuning``, ...).

    Returns
    -------
    QuadraticLyapunov
        P, its residual and smallest eigenvalue, the region estimate; ``exists`` False
        (and no P) for a linearised loop that is not asymptotically stable.
        ``.as_dict()`` is the ``"quadratic"`` of ``quadadrc lyapunov --json``.

    Examples
    --------
    >>> q = quadratic(samples=100)
    >>> q.exists, q.roa_level > 0, q.lyap_residual_relative < 1e-9
    (True, True, True)
    """
    samples = int(checked("samples", samples))      # whole ranges: ints
    seed = int(checked("seed", seed))
    lm = linear_model(controller, op, **overrides)
    cl = lm.closed_loop
    names = [cl.state_names[i] for i in lm.trim.kept]
    # the parameter states the controller declares (network weights, adapted gains) set aside
    sel, _ = _loop_states(cl, lm.trim.kept, lm.sys.A)
    A = lm.sys.A[np.ix_(sel, sel)]
    snames = [names[j] for j in sel]
    head: dict[str, Any] = {"controller": cl.controller.name, "op": lm.op.name,
                            "state_names": tuple(snames), "kinematics": cl.vehicle.kinematics,
                            "allocation": cl.controller.allocation, "vehicle": cl.vehicle}
    lead = lm.loop_poles().max_real       # the same loop states as A here (_loop_states)
    if lead >= -1e-9:
        # No quadratic Lyapunov function exists for a loop that is not asymptotically stable:
        # A^T P + P A = -Q would give an indefinite P (a result, not an error).
        return QuadraticLyapunov(**head, exists=False, max_real_part=lead)
    scale = np.array([_phys_scale(n) for n in snames])
    S, Si = np.diag(scale), np.diag(1 / scale)
    At = Si @ A @ S
    Pt = control.lyap(At.T, np.eye(len(sel)))
    P = Si @ Pt @ Si
    Q = Si @ Si
    resid = np.abs(A.T @ P + P @ A + Q).max() / np.abs(Q).max()
    eigP = np.linalg.eigvalsh(0.5 * (P + P.T))
    # Region of attraction on samples: directions uniform in scaled coordinates.
    full_idx = [lm.trim.kept[j] for j in sel]
    x = ca.SX.sym("x", cl.n_states)
    f = cl.core(0.0, x, ca.DM.zeros(4), ca.DM(lm.trim.ref), ca.DM.zeros(4), ca.DM.ones(4))[0]
    F = ca.Function("f", [x], [f[full_idx]]).map(samples)
    rng = np.random.default_rng(seed)
    D = rng.standard_normal((samples, len(sel)))
    D /= np.sqrt(np.einsum("ij,jk,ik->i", D @ S, P, D @ S))[:, None]   # x^T P x = 1
    levels = np.exp(rng.uniform(np.log(1e-6), np.log(1e3), samples))
    dX = (D @ S) * np.sqrt(levels)[:, None]
    Xs = np.tile(lm.trim.x, (samples, 1))
    Xs[:, full_idx] += dX
    fx = np.asarray(F(Xs.T)).T
    vdot = 2 * np.einsum("ij,jk,ik->i", dX, P, fx)
    bad = vdot >= 0
    roa = float(levels[bad].min()) if bad.any() else float(levels.max())
    # The largest error in one output alone (every other state at the equilibrium) inside
    # the estimate: sqrt(c / P_jj).
    reach = {n: float(math.sqrt(roa / P[j, j])) for j, n in enumerate(snames)
             if n in CHANNELS}
    # The roll-pitch plane (every other state at the equilibrium): a grid for the figure.
    ai, bi = snames.index("phi"), snames.index("theta")
    Ps = P[np.ix_([ai, bi], [ai, bi])]
    ext = 3 * math.sqrt(roa / np.linalg.eigvalsh(Ps).min())
    gx = np.linspace(-ext, ext, 61)
    G = np.array([(a, b) for a in gx for b in gx if a or b])   # not the equilibrium itself
    dP = np.zeros((len(G), len(sel)))
    dP[:, ai], dP[:, bi] = G[:, 0], G[:, 1]
    Xp = np.tile(lm.trim.x, (len(G), 1))
    Xp[:, full_idx] += dP
    fp = np.asarray(ca.Function("f", [x], [f[full_idx]]).map(len(G))(Xp.T)).T
    plane_ok = 2 * np.einsum("ij,jk,ik->i", dP, P, fp) < 0
    for M in (A, P, Q):
        M.setflags(write=False)          # the result is frozen: so are its matrices
    return QuadraticLyapunov(**head, exists=True, max_real_part=lead, A=A, P=P, Q=Q,
                             lyap_residual_relative=float(resid), P_min_eig=float(eigP.min()),
                             roa_level=roa, roa_samples=samples, roa_largest_error=reach,
                             plane_phi_theta=(G, plane_ok, Ps))


def _phys_scale(name: str) -> float:
    base = name.split("_")[0]
    if name == "mass_state":
        return 1.0
    if name in ("x", "y", "z"):
        return 1.0
    if name in ("phi", "theta", "psi"):
        return 0.1
    if name in ("vx", "vy", "vz") or name.endswith("_dot"):
        return 1.0
    if base in ("z1",):
        return 1.0 if name.endswith("_z") else 0.1
    if base in ("z2",):
        return 1.0
    if base in ("z3",):
        return 10.0
    return 1.0


def printed_law_terms() -> list[dict]:
    """Which terms of Eq. 49 cancel with the printed laws (Eqs. 41-43) and with the implemented
    ones, term by term (symbolic bookkeeping of V' = sigma sigma' + ... in the exact setting)."""
    return [
        {"term": "sigma * (kp~ e1 + kd~ e1')  (from sigma' = -mu sigma + kp~ e1 + kd~ e1')",
         "printed": "not cancelled: the printed law makes kp~ phi^-1 kp~' = -delta kp e1, which "
                    "carries the unknown ideal kp, not kp~, so the cross term stays",
         "implemented": "cancelled exactly by kp_hat' = phi sigma e1, kd_hat' = zeta sigma e1'"},
        {"term": "division by kp~ = kp - kp_hat (Eqs. 41-42, 44-45)",
         "printed": "cannot be evaluated: kp is unknown and the rate is infinite when the "
                    "estimate is right",
         "implemented": "no division"},
        {"term": "chi_z * kf z' (M_hat_g - M_g) (Eq. 40)",
         "printed": "cancelled by Eq. 43 only with the sign the extraction lost; the mass enters "
                    "only a drag term there",
         "implemented": "the mass enters the lift (L = m_hat u_z / cos phi cos theta); "
                        "chi_z (m~/m)(a + g) cancelled by m_hat' = kappa chi_z (a + g)"},
        {"term": "-mu sigma^2 - alpha chi_z^2",
         "printed": "claimed", "implemented": "remains; V' equals it where no projection bound "
                                              "is active (checked on samples)"},
        {"term": "observer error (z != x)",
         "printed": "ignored by the proof",
         "implemented": "the 'full' setting samples it: V' can be positive there"},
    ]


def trajectory(g: LyapunovGraph, x0: np.ndarray, t_final: float = 5.0, n: int = 501,
               m_true: float = 8.0) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the setting's own closed loop (CVODES, one call) from ``x0`` and return
    (t, V(t)) for the hover reference."""
    x = ca.SX.sym("x", len(g.state_names))
    assert g.rhs is not None        # both settings' graphs have one
    xdot = g.rhs(x, ca.DM(g.ref), m_true)
    grid = np.linspace(0, t_final, n)
    F = ca.integrator("lyap_traj", "cvodes", {"x": x, "ode": xdot}, 0.0, grid[1:],
                      {"reltol": 1e-10, "abstol": 1e-12})
    X = np.hstack([x0[:, None], np.asarray(F(x0=x0)["xf"])])
    V = np.asarray(g.V.map(n)(X, ca.repmat(ca.DM(g.ref), 1, n), m_true)).ravel()
    return grid, V


def along_result(result) -> np.ndarray:
    """V(t) of the full setting along a simulated bp-aladrc trajectory (its own states)."""
    m = result["total_mass"]
    g = full_graph(float(m[0]), kinematics=result.metadata["vehicle"]["kinematics"],
                   allocation=result.metadata["controller"]["allocation"])
    X = np.vstack([result[n] for n in g.state_names])
    n = X.shape[1]
    R = np.zeros((4, 3 * n))
    for i, ch in enumerate(CHANNELS):
        R[i, 0::3] = result[f"{ch}_ref"]
        R[i, 1::3] = result[f"{ch}_ref_dot"]
        R[i, 2::3] = result[f"{ch}_ref_ddot"]
    return np.asarray(g.V.map(n)(X, R, m)).ravel()


def lyapunov(setting: str = "exact-observer", samples: int = 20000, seed: int = 0,
             controller="bp-aladrc", kinematics: str | None = None,
             **options) -> LyapunovCheck:
    """Sample the paper's Lyapunov claim (Eq. 46-50: V' <= -sum mu sigma^2) for the adaptive
    laws as implemented.

    Parameters
    ----------
    setting : {"exact-observer", "full"}
        The proof's setting (observer states equal the plant's, disturbance cancelled) or the
        loop as simulated (plant, observers, network and adaptive states).
    samples : int
        Number of samples, drawn uniformly in a box (or ball) around hover.
    seed : int
        Seeds the draws.
    controller : str or Controller or ClosedLoop
        A controller with the adaptive laws of Eq. 46 (the ``lyapunov`` capability: the
        BP-ALADRC family), by name or as an object; or a ``ClosedLoop``
        (``quadadrc.closed_loop``), whose controller and vehicle are used as built.
    kinematics : {"paper", "rigid-body"}, optional
        The plant's; default the vehicle's (``"paper"`` for the paper's vehicle).
    **options
        ``region``, ``masses``, ``w0_scale``, ``tolerance``, ``vehicle`` of :func:`check`, or the
        controller's parameters (``allocation``, ``pd_rate``, ...).

    Returns
    -------
    LyapunovCheck
        The fractions of samples where V' <= 0 and where the claim holds (all and
        unsaturated), the worst sample, a certified sublevel, ...; ``.as_dict()`` is what
        ``quadadrc lyapunov --json`` prints (``res["key"]``, the old dict's access, still
        works for one release). Sampled, not certified.

    Examples
    --------
    >>> r = lyapunov("exact-observer", samples=500)
    >>> r.fraction_claim_holds, r.controller
    (1.0, 'bp-aladrc')
    >>> r.unsaturated.samples + round(r.fraction_saturated * r.samples) == r.samples
    True
    """
    return check(setting, samples, seed, kinematics=kinematics, controller=controller,
                 **options)
