"""Linear ADRC (paper Section 4.1, the baseline of its ref. 30): a LESO and a PD law with
reference feed-forward per channel, u = (u_p - z3) / b0 (Eq. 20)."""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, TypeVar

import casadi as ca
import numpy as np

from ..model.params import VehicleParams, check_choice
from ..validation import InputError, check_types, checked
from .base import ALLOCATIONS, CHANNELS, ChannelTuning, ControlLaw, ControllerInputs
from .leso import leso_rhs

__all__ = ["LADRCParams", "LADRC", "LawContext", "default_tuning", "scaled_tuning"]

# LADRCParams or a subclass: ``resolved`` returns the class it is called on (``replace``)
_P = TypeVar("_P", bound="LADRCParams")


def default_tuning(vehicle: VehicleParams) -> dict[str, ChannelTuning]:
    """The toolkit's default bandwidths (docs/controllers.md explains the choice).

    One rule for every channel: observer bandwidth w0 = 5 wc; wc as high as the rotor lift
    budget allows for the Case-1 steps without long saturation. b0 is the nominal input gain of
    the channel at take-off (arm l for roll and pitch in the U2/U3 units of Eq. 12, which
    already carry b1, so phi'' = l U2; 1 for altitude with tilt compensation and for yaw).
    """
    return _default_tuning(vehicle.arm)


def _default_tuning(arm) -> dict[str, ChannelTuning]:
    # the vehicle's arm is all the default reads (scaled_tuning caches on it)
    return {
        "z": ChannelTuning(w0=15.0, wc=3.0, b0=1.0),
        "phi": ChannelTuning(w0=20.0, wc=4.0, b0=arm),
        "theta": ChannelTuning(w0=20.0, wc=4.0, b0=arm),
        "psi": ChannelTuning(w0=15.0, wc=3.0, b0=1.0),
    }


def scaled_tuning(vehicle: VehicleParams, w0_scale: float = 1.0, wc_scale: float = 1.0,
                  w0: float | None = None, wc: float | None = None) -> dict[str, ChannelTuning]:
    """The default tuning with every channel's w0 and wc scaled, or set (``w0``, ``wc``);
    b0 unchanged (``LADRCParams.w0_scale``/``wc_scale`` apply it to the vehicle being built).

    Examples
    --------
    >>> scaled_tuning(VehicleParams(), w0_scale=2.0)["phi"].w0
    40.0
    """
    args = (vehicle.arm, w0_scale, wc_scale, w0, wc)
    if all(type(a) is float or a is None for a in args):
        # a campaign resolves the same few tunings for every scenario: the eight validated
        # ChannelTunings once (frozen, so shared), a new dict each call
        return dict(_scaled_cached(*args))
    return dict(_scaled(*args))


def _scaled(arm, w0_scale, wc_scale, w0, wc) -> tuple:
    return tuple((ch, ChannelTuning(w0=(t.w0 * w0_scale) if w0 is None else w0,
                                    wc=(t.wc * wc_scale) if wc is None else wc, b0=t.b0))
                 for ch, t in _default_tuning(arm).items())


_scaled_cached = functools.lru_cache(maxsize=256)(_scaled)


@dataclass(frozen=True)
class LawContext:
    """What the LADRC template's hooks see, in one argument: the law's inputs, the named
    views of the controller state (``split_states``), and the observer gains, PD gains and
    mass value the template resolved from the other hooks (per channel lists)."""

    inp: ControllerInputs
    xs: dict
    betas: list | None      # None: the observer taken as exact (analysis/lyapunov.py)
    kp: list
    kd: list
    mass: Any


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
    # How the attitude controls reach the mixer (controllers/allocation.py): "paper" (Eq. 12,
    # as body accelerations) or "decoupled" (as Euler-angle accelerations, mapped through
    # W(eta))
    allocation: str = "paper"
    # decoupled only: add W' eta' and the gyroscopic term from the LESOs' rate estimates
    allocation_feedforward: bool = False
    # -, scale the default w0 and wc of the channels not given; b0 stays the vehicle's own
    # (campaigns and sweeps over bandwidth)
    w0_scale: float = 1.0
    wc_scale: float = 1.0

    def __post_init__(self) -> None:
        check_types(self)        # every subclass's fields too: a wrong type fails here

    def resolved(self: _P, vehicle: VehicleParams) -> _P:
        checked("w0_scale", self.w0_scale)
        checked("wc_scale", self.wc_scale)
        d = scaled_tuning(vehicle, self.w0_scale, self.wc_scale)
        kw: dict[str, Any] = {ch: getattr(self, ch) or d[ch] for ch in CHANNELS}
        mass = vehicle.total_mass if self.mass is None else self.mass
        checked("mass", mass)
        checked("tilt_floor", self.tilt_floor)
        check_choice("allocation", self.allocation, ALLOCATIONS)
        if not isinstance(self.allocation_feedforward, bool):
            raise InputError(f"allocation_feedforward = {self.allocation_feedforward!r} is not "
                             "allowed; allowed: True, False")
        if self.allocation_feedforward and self.allocation != "decoupled":
            raise InputError("allocation_feedforward = True needs allocation = 'decoupled'")
        return replace(self, mass=mass, **kw)


@functools.lru_cache(maxsize=512)
def _resolved_cached(spec, vehicle):
    return spec.resolved(vehicle)


def _resolved(spec, vehicle):
    """``spec.resolved(vehicle)``, remembered (both frozen: a loop of runs resolves the same
    parameters for the same few vehicles); unhashable ones are resolved each time."""
    try:
        return _resolved_cached(spec, vehicle)
    except TypeError:
        return spec.resolved(vehicle)


def _short(v) -> str:
    """A parameter value for a repr: numbers to 4 significant digits, the rest by repr."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        return repr(v)
    return f"{float(v):.4g}"


def _differs(a, b) -> bool:
    try:
        return bool(a != b)
    except Exception:     # values that do not compare (symbols): shown
        return True


@functools.lru_cache(maxsize=512)
def _described(name: str, params) -> dict:
    """What ``LADRC.describe`` gives for a name and its resolved parameters (plain data;
    remembered: every result's metadata carries it)."""
    out: dict[str, Any] = {"name": name}
    for f in fields(params):
        v = getattr(params, f.name)
        out[f.name] = asdict(v) | {"kp": v.kp, "kd": v.kd} if isinstance(v, ChannelTuning) else v
    return out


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
    params_class = LADRCParams
    # The parameters as given (channels left to the vehicle's defaults), kept for rebuild();
    # the law reads the resolved ``params`` only, so ``spec`` is not part of the graph's
    # structure and a new bandwidth or rate reuses the graph.
    not_in_law = ("spec",)

    def __init__(self, vehicle: VehicleParams, params: LADRCParams | None = None,
                 seed: int | None = None):
        if params is not None and not isinstance(params, self.params_class):
            raise InputError(f"params must be a {self.params_class.__name__}, not "
                             f"{type(params).__name__}")
        self.vehicle = vehicle
        self.seed = seed
        # What the user gave (channels left None follow the vehicle), kept for rebuild().
        self.spec = params or self.params_class()
        self.params = _resolved(self.spec, vehicle)

    def rebuild(self, vehicle: VehicleParams | None = None, seed: int | None = None,
                **params) -> "LADRC":
        """The same controller for another ``vehicle``, ``seed`` or parameter values (the
        channels left to the defaults follow the new vehicle). Unknown names raise."""
        names = {f.name for f in fields(self.spec)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise InputError(f"unknown {self.name} parameter {unknown[0]!r}; allowed: "
                             + ", ".join(sorted(names)))
        return self._make(self.vehicle if vehicle is None else vehicle,
                          replace(self.spec, **params), self.seed if seed is None else seed)

    def _make(self, vehicle, spec, seed):
        return type(self)(vehicle, spec, seed)

    # Read through ``params``, never copied: the graph is built once with the parameters as
    # symbols (model/graph_parameters.py), so a number kept elsewhere would be baked into it.
    @property
    def tilt_compensation(self) -> bool:
        return self.params.tilt_compensation

    @property
    def tilt_floor(self):
        return self.params.tilt_floor

    @property
    def allocation(self) -> str:
        return self.params.allocation

    @property
    def allocation_feedforward(self) -> bool:
        return self.params.allocation_feedforward

    def tuning(self, ch: str) -> ChannelTuning:
        return getattr(self.params, ch)

    def state_names(self) -> tuple[str, ...]:
        return tuple(f"z{k}_{ch}" for ch in CHANNELS for k in (1, 2, 3))

    def initial_state(self, y0: np.ndarray) -> np.ndarray:
        # Observer starts at the measured output, at rest, with no disturbance estimate.
        return np.concatenate([[y0[i], 0.0, 0.0] for i in range(len(CHANNELS))])

    # The law is a template: the BP-tuned and adaptive controllers (controllers/aladrc.py)
    # override the hooks below and add states; the LESO and Eq. 20 stay in one place.

    def split_states(self, xc) -> dict:
        """Named views of the controller state; here only the four LESOs."""
        return {"leso": [xc[3 * i:3 * i + 3] for i in range(len(CHANNELS))]}

    def observer_gains(self, inp: ControllerInputs, xs: dict) -> list:
        """[beta1, beta2, beta3] per channel (constant here; BP-tuned controllers override)."""
        return [self.tuning(ch).leso_gains for ch in CHANNELS]

    def pd_gains(self, inp: ControllerInputs, xs: dict) -> tuple[list, list]:
        """kp, kd per channel (constant here; adaptive controllers override)."""
        return ([self.tuning(ch).kp for ch in CHANNELS], [self.tuning(ch).kd for ch in CHANNELS])

    def mass_value(self, inp: ControllerInputs, xs: dict):
        """Mass [kg] converting U1 into total lift (constant here; mass-adaptive overrides)."""
        return self.params.mass

    def channel_command(self, i: int, ctx: LawContext):
        """Virtual control of channel i: u = (u_p - z3) / b0 (Eq. 20)."""
        z = ctx.xs["leso"][i]
        r, rd, rdd = ctx.inp.ref[i, 0], ctx.inp.ref[i, 1], ctx.inp.ref[i, 2]
        u_p = ctx.kp[i] * (r - z[0]) + ctx.kd[i] * (rd - z[1]) + rdd
        return (u_p - z[2]) / self.tuning(CHANNELS[i]).b0

    def extra_dynamics(self, ctx: LawContext, u, u_applied):
        """Derivatives of the states after the LESOs (none here), given the commanded ``u``
        and the applied ``u_applied`` controls."""
        return ca.SX(0, 1)

    def extra_signals(self, ctx: LawContext) -> dict:
        return {}

    def law(self, inp: ControllerInputs) -> ControlLaw:
        xs = self.split_states(inp.xc)
        kp, kd = self.pd_gains(inp, xs)
        ctx = LawContext(inp=inp, xs=xs, betas=self.observer_gains(inp, xs), kp=kp, kd=kd,
                         mass=self.mass_value(inp, xs))
        u = ca.vertcat(*[self.channel_command(i, ctx) for i in range(len(CHANNELS))])

        def xc_dot(u_applied):
            leso = [leso_rhs(xs["leso"][i], inp.y[i], u_applied[i], self.tuning(ch).b0,
                             ctx.betas[i]) for i, ch in enumerate(CHANNELS)]
            return ca.vertcat(*leso, self.extra_dynamics(ctx, u, u_applied))

        return ControlLaw(u=u, mass=ctx.mass, xc_dot=xc_dot, signals=self.extra_signals(ctx),
                          rates=ca.vertcat(*[z[1] for z in xs["leso"]]))

    def _repr_baseline(self):
        """The parameters a repr leaves unsaid (their values are the name's defaults)."""
        return self.params_class()

    def __repr__(self) -> str:
        """One line: class, name, each channel's w0/wc/b0, mass and allocation, the other
        parameters that differ from the name's defaults, and the seed if any."""
        p, cls = self.params, type(self).__name__
        try:
            chans = ", ".join(f"{ch} " + "/".join(_short(getattr(self.tuning(ch), k))
                                                  for k in ("w0", "wc", "b0"))
                              for ch in CHANNELS)
            shown = {*CHANNELS, "mass", "allocation", "w0_scale", "wc_scale"}
            base = self._repr_baseline()
            other = [f"{f.name}={_short(getattr(p, f.name))}" for f in fields(p)
                     if f.name not in shown and _differs(getattr(p, f.name),
                                                         getattr(base, f.name, None))]
            text = (f"<{cls} {self.name!r} w0/wc/b0: {chans}; mass {_short(p.mass)} kg, "
                    f"allocation {p.allocation!r}")
        except Exception:     # a half-built object, or parameters as symbols: say less
            return f"<{cls} {getattr(self, 'name', '?')!r}>"
        seed = getattr(self, "seed", None)
        tail = other + ([f"seed={seed}"] if seed is not None else [])
        return text + ("; " + ", ".join(tail) if tail else "") + ">"

    def describe(self) -> dict[str, Any]:
        try:
            d = _described(self.name, self.params)
        except TypeError:                 # unhashable parameters: not remembered
            d = _described.__wrapped__(self.name, self.params)
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in d.items()}
