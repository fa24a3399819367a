"""Tuning from specifications: a settling time (or a closed-loop bandwidth) and a phase margin
per channel, to the LADRC bandwidths w0, wc and the input gain b0.

The design uses the closed-form loop of ``analysis/ladrc_sympy.py`` on each channel's plant as
linearised at hover, P(s) = b / (s (s + a)) (b and a read from ``quadadrc.linearize``):

- with b0 = b, the phase margin of L(s) depends on the ratio k = w0 / wc (and a little on
  a / wc); k is found for the target margin by bisection (PM grows with k);
- with the ratio given (``ratio=``), b0 is the free knob instead: b0 / b is found for the target
  margin (a larger b0 lowers the loop gain);
- wc then follows from the settling time (2 % band) of the closed-loop step T(s), or from its
  bandwidth, by bisection on log wc; the two searches alternate until both hold (they are
  nearly independent: the margin depends on wc only through a / wc).

The result is checked twice, independently of the design: on the full linearised loop
(``quadadrc.linearize`` with the new tuning, every channel closed, python-control's margins),
and in simulation (the hover case with a small step on each channel: 0.5 m, 5 deg), whose
settling times are measured from the trajectories.

:func:`tune` (``quadadrc.tune``) is ``quadadrc tune`` in Python: the command's options as
keywords, with its defaults and refusals, in SI units.

Examples
--------
>>> t = design_channel(b=0.125, a=0.026, settling_time=2.0, phase_margin_deg=45.0)
>>> round(t.phase_margin_deg, 1), round(t.settling_time, 2)
(45.0, 2.0)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import control
import numpy as np
from scipy.linalg import expm

from ..controllers import ChannelTuning, require
from ..controllers.base import ALLOCATIONS
from ..controllers.tuning_file import TUNING_FORMAT
from ..model.dynamics import CHANNELS
from ..model.params import KINEMATICS
from ..model.vehicle_file import as_vehicle
from ..sim.api import allowed_overrides, simulate
from ..sim.case_study import HOVER
from ..sim.references import ReferenceSet, Step
from ..sim.simulator import SETTING_NAMES
from ..validation import RANGES, InputError, boolean, checked, choice, number, unknown_name
from .ladrc_sympy import fast_tf
from .linear import analyse, hover_plant
from .robust_tuning import RobustTuning, tune_robust

__all__ = ["ChannelDesign", "SpecTuning", "design_channel", "tune_from_specs", "tune",
           "CLI_OPTIONS", "STEP_SIZES", "TUNING_FORMAT"]

STEP_SIZES = {"z": 0.5, "phi": math.radians(5.0), "theta": math.radians(5.0),
              "psi": math.radians(5.0)}          # the simulated check's steps [m, rad]


@dataclass(frozen=True)
class ChannelDesign:
    """One channel's design: the tuning and what the closed form predicts for it."""

    w0: float                     # rad/s
    wc: float                     # rad/s
    b0: float
    b: float                      # the plant's input gain at hover
    a: float                      # the plant's drag pole [1/s]
    phase_margin_deg: float       # of the closed-form loop
    settling_time: float | None   # s, of the closed-form T(s), 2 % band
    bandwidth_rad_s: float | None


@dataclass(frozen=True)
class SpecTuning:
    """The result of :func:`tune_from_specs`: per channel the specification, the design and
    the two checks (full linearised loop, simulation)."""

    controller: str               # the controller's name (an object's ``name``)
    # channel -> {"settling_time"|"bandwidth", "phase_margin_deg", "ratio"}
    specs: dict
    channels: dict                # channel -> ChannelDesign
    linear_pm_deg: dict = field(default_factory=dict)        # full loop, every channel closed
    simulated_settling: dict = field(default_factory=dict)   # s, hover step, 2 % band
    vehicle: dict | None = None   # the vehicle tuned for (VehicleParams fields; for the reader)

    def __repr__(self) -> str:
        def one(ch: str) -> str:
            d = self.channels[ch]
            pm = self.linear_pm_deg.get(ch)
            ts = self.simulated_settling.get(ch)
            checks = "".join([f", PM {pm:.1f} deg (full loop)" if pm is not None else "",
                              f", Ts {ts:.3g} s (simulated)" if ts is not None else ""])
            return f"  {ch}: w0 {d.w0:.4g}, wc {d.wc:.4g} rad/s, b0 {d.b0:.4g}{checks}"
        return "\n".join([f"SpecTuning of {self.controller!r} ({len(self.channels)} channels):"]
                         + [one(ch) for ch in self.channels])

    def tuning(self) -> dict:
        """{channel: {"w0", "wc", "b0"}}: the overrides of ``simulate`` (``tuning=``)."""
        return {ch: {"w0": d.w0, "wc": d.wc, "b0": d.b0} for ch, d in self.channels.items()}

    def as_dict(self) -> dict:
        """The tuning file (``--tuning FILE``, ``tuning=``)."""
        return {"format": TUNING_FORMAT, "controller": self.controller,
                "channels": self.tuning(), "specs": self.specs,
                "design": {ch: asdict(d) for ch, d in self.channels.items()},
                "checks": {"linear_phase_margin_deg": self.linear_pm_deg,
                           "simulated_settling_time_s": self.simulated_settling},
                "vehicle": self.vehicle}


def _settling(T) -> float | None:
    """2 % settling time of the step response of T: the last band crossing found on a grid,
    then refined by bisection on the exact response x(t) = int_0^t e^(A s) B ds."""
    poles = control.poles(T)
    if np.max(poles.real) >= 0:
        return None
    ss = control.ss(T)
    A, B, C, D = (np.asarray(M, float) for M in (ss.A, ss.B, ss.C, ss.D))
    n = A.shape[0]
    final = float((D - C @ np.linalg.solve(A, B))[0, 0])

    def dev(t):
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n:] = A * t, B * t
        y = float((C @ expm(M)[:n, n:] + D)[0, 0])
        return abs(y - final) / abs(final)
    tf = 12.0 / -np.max(poles.real) + 1.0
    t = np.linspace(0.0, tf, 2500)
    _, y = control.step_response(T, t)
    d = np.abs(np.squeeze(y) - final) / abs(final)
    out = np.nonzero(d > 0.02)[0]
    if out.size == 0:
        return 0.0
    k = int(out[-1])
    if k >= len(t) - 1:
        return None
    lo, hi = t[k], t[k + 1]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if dev(mid) > 0.02:
            lo = mid
        else:
            hi = mid
    return float(0.5 * (lo + hi))


def _loop(w0, wc, b0, b, a):
    return fast_tf("L", w0, wc, b0, b, a), fast_tf("T", w0, wc, b0, b, a)


def _pm(L) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pm = control.stability_margins(L)[1]
    return float(pm) if np.isfinite(pm) else 180.0


def _bisect(f, lo, hi, iters=60, log=True):
    """x in [lo, hi] with f(x) = 0 for f increasing (bisection, on log x when ``log``)."""
    flo, fhi = f(lo), f(hi)
    if flo > 0 or fhi < 0:
        return None
    for _ in range(iters):
        mid = math.sqrt(lo * hi) if log else 0.5 * (lo + hi)
        if f(mid) < 0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi) if log else 0.5 * (lo + hi)


def _gain_for_margin(k, wc, b, a, pm_t) -> float:
    """b0 / b >= the best one that gives the margin ``pm_t`` at ratio k (the margin peaks
    near b0 = b and falls on both sides; the side b0 >= b is the one a lighter vehicle, whose
    true b grows, moves towards the peak)."""
    gs = np.geomspace(0.05, 50.0, 61)
    pms = [_pm(_loop(k * wc, wc, g_ * b, b, a)[0]) for g_ in gs]
    j = int(np.argmax(pms))
    if pms[j] < pm_t:
        raise InputError(f"phase_margin = {pm_t:g} deg is out of reach at ratio w0/wc = {k:g} "
                         f"(at most {pms[j]:.1f} deg, at b0/b = {gs[j]:.2f}); give a larger "
                         "ratio, or none (then the ratio is tuned)")
    g = _bisect(lambda gg: pm_t - _pm(_loop(k * wc, wc, gg * b, b, a)[0]), gs[j], 50.0,
                iters=40)
    return gs[j] if g is None else g


# The ratio w0/wc the default tuning uses (controllers/ladrc.py), kept where any ratio meets
# the margin.
DEFAULT_RATIO = 5.0


def _ratio_for_margin(wc, b, a, pm_t) -> float:
    """w0/wc in [1.01, 200] with b0 = b giving the margin ``pm_t``: the smallest ratio from
    which every larger one meets it (a faster observer, the usual retuning direction, keeps
    the margin), refined by bisection on its crossing. The margin is not monotonic in the
    ratio when the plant's own pole a is near wc (it dips, then rises): a scan finds the
    crossing where bisecting [1.01, 200] alone would not. Where every ratio meets the margin,
    ``DEFAULT_RATIO``."""
    ks = np.geomspace(1.01, 200.0, 33)
    pms = np.array([_pm(_loop(k * wc, wc, b, b, a)[0]) for k in ks])
    ok = pms >= pm_t
    if not ok[-1]:
        j = int(np.argmax(pms))
        raise InputError(f"phase_margin = {pm_t:g} deg is out of reach with b0 = b at any "
                         f"ratio w0/wc in [1, 200] (at most {pms[j]:.1f} deg, at "
                         f"{ks[j]:.3g}); give a ratio (then b0 is tuned)")
    if ok.all():
        return DEFAULT_RATIO
    j = int(np.flatnonzero(~ok)[-1])
    return _bisect(lambda kk: _pm(_loop(kk * wc, wc, b, b, a)[0]) - pm_t, ks[j], ks[j + 1],
                   iters=40)


def design_channel(b: float, a: float, settling_time: float | None = None,
                   bandwidth: float | None = None, phase_margin_deg: float = 45.0,
                   ratio: float | None = None) -> ChannelDesign:
    """w0, wc, b0 for one channel with plant b / (s (s + a)) (module docstring).

    Exactly one of ``settling_time`` [s] (2 % band) and ``bandwidth`` [rad/s] of the
    closed-loop step; ``ratio`` = w0 / wc fixes the ratio and frees b0 instead.
    """
    if (settling_time is None) == (bandwidth is None):
        raise InputError("give one of settling_time and bandwidth for each channel")
    pm_t = number("phase_margin", phase_margin_deg, 10.0, 80.0, unit="deg")
    if settling_time is not None:
        settling_time = number("settling_time", settling_time, 0.05, 100.0, unit="s")
    else:
        bandwidth = number("bandwidth", bandwidth, 0.05, 200.0, unit="rad/s")
    if ratio is not None:
        ratio = number("ratio", ratio, 1.5, 50.0)
    # First guess: the nominal loop (s + wc)^2 settles in 5.83 / wc, its bandwidth 0.64 wc.
    if settling_time is not None:
        wc = 5.8335 / settling_time
    else:
        assert bandwidth is not None       # exactly one of the two is given (checked above)
        wc = bandwidth / 0.6436
    k, g = (ratio, 1.0) if ratio is not None else (4.0, 1.0)       # g = b0 / b
    for _ in range(12):
        if ratio is None:
            k = _ratio_for_margin(wc, b, a, pm_t)
        else:
            g = _gain_for_margin(k, wc, b, a, pm_t)
        # The time and frequency scales follow 1/wc and wc (exactly when a = 0): rescale.
        T = _loop(k * wc, wc, g * b, b, a)[1]
        if settling_time is not None:
            got = _settling(T)
            if got is None:
                raise InputError("the designed loop does not settle; relax the phase margin")
            new = wc * got / settling_time
        else:
            assert bandwidth is not None   # exactly one of the two is given (checked above)
            new = wc * bandwidth / float(control.bandwidth(T))
        done = abs(new - wc) < 1e-6 * wc
        wc = new
        if done:
            break
    if ratio is None:
        k = _ratio_for_margin(wc, b, a, pm_t)
    else:
        g = _gain_for_margin(k, wc, b, a, pm_t)
    L, T = _loop(k * wc, wc, g * b, b, a)
    return ChannelDesign(w0=k * wc, wc=wc, b0=g * b, b=b, a=a, phase_margin_deg=_pm(L),
                         settling_time=_settling(T),
                         bandwidth_rad_s=float(control.bandwidth(T)))


def tune_from_specs(specs: dict, controller: str = "ladrc", check: bool = True,
                    **overrides) -> SpecTuning:
    """Design every channel of ``specs`` ({channel: {"settling_time" or "bandwidth",
    "phase_margin_deg", "ratio"}}; channels left out keep their tuning) and check the result
    on the full linearised loop (always) and in simulation (``check``).

    Examples
    --------
    >>> r = tune_from_specs({"z": {"settling_time": 2.0, "phase_margin_deg": 45.0}})
    >>> abs(r.linear_pm_deg["z"] - 45.0) < 1.0
    True
    """
    return _tune_from_specs(specs, controller, check, overrides)


def _tune_from_specs(specs: dict, controller, check: bool, overrides: dict,
                     spelled: dict[str, str] | None = None) -> SpecTuning:
    """:func:`tune_from_specs`; ``spelled`` names each channel's settling time as the caller
    gave it (``settling_time_z``) for the messages (default ``settling_time``)."""
    require(controller, "tuning", "a tuning design (w0, wc, b0 from specifications)")
    for ch in specs:
        if ch not in CHANNELS:
            raise InputError(f"channel {ch!r} is not known; allowed: " + ", ".join(CHANNELS))
    # The linear design and check take the model's overrides; the simulated check all of them.
    model = {k: v for k, v in overrides.items() if k not in SETTING_NAMES}
    designs = {}
    for ch, sp_ in specs.items():
        b, a = hover_plant(controller, ch, **model)
        designs[ch] = design_channel(b, a, sp_.get("settling_time"), sp_.get("bandwidth"),
                                     sp_.get("phase_margin_deg", 45.0), sp_.get("ratio"))
        _within_ranges(ch, sp_, designs[ch], (spelled or {}).get(ch, "settling_time"))
    tuned = {ch: ChannelTuning(w0=d.w0, wc=d.wc, b0=d.b0) for ch, d in designs.items()}
    lin = analyse(controller, "hover", **(model | tuned))
    pm = {ch: lin.channels[ch].phase_margin_deg for ch in designs}
    sim = simulated_settling(controller, tuned, list(designs), **overrides) if check else {}
    # The name, not the object: as_dict() is the tuning file (JSON), as the CLI writes it.
    name = controller if isinstance(controller, str) else getattr(controller, "name",
                                                                  type(controller).__name__)
    return SpecTuning(name, {ch: dict(v) for ch, v in specs.items()}, designs, pm, sim,
                      lin.vehicle)


def _within_ranges(ch: str, spec: dict, d: ChannelDesign, spelled: str) -> None:
    """An :class:`InputError` in the terms of what was asked (the settling time or the
    bandwidth, the ratio) when the design of channel ``ch`` needs a w0 or wc beyond the
    controllers' ranges (``RANGES``): w0 grows as ratio / settling time."""
    for what, value in (("w0", d.w0), ("wc", d.wc)):
        r = RANGES[what]
        if r.contains(value):
            continue
        if spec.get("settling_time") is not None:
            asked = f"{spelled} = {spec['settling_time']:g} s"
            fix = f"a longer {spelled}"
        else:
            asked = f"bandwidth = {spec['bandwidth']:g} rad/s"
            fix = "a lower bandwidth"
        if spec.get("ratio") is not None:
            at, fix = f"ratio {spec['ratio']:g}", f"{fix} or a lower ratio"
        else:
            at, fix = (f"ratio {d.w0 / d.wc:.3g} tuned for the phase margin",
                       f"{fix}, or give a lower ratio")
        raise InputError(f"{asked} (channel {ch}, {at}) needs {what} = {value:.4g} rad/s, "
                         f"beyond the allowed range {r.text()}: ask for {fix}")


def simulated_settling(controller: str, tuned: dict, channels, **overrides) -> dict:
    """The 2 % settling time of a small step on each channel in the hover case (one run per
    channel, the others held), measured from the trajectory."""
    out = {}
    for ch in channels:
        refs = {c: Step(6.0, initial=6.0) if c == "z" else Step(0.0) for c in CHANNELS}
        refs[ch] = (Step(6.0 + STEP_SIZES[ch], initial=6.0) if ch == "z"
                    else Step(STEP_SIZES[ch]))
        r = simulate(HOVER, controller, reference=ReferenceSet(**refs), t_final=20.0,
                     **(overrides | tuned))
        out[ch] = r.metrics[ch]["settling_time"] if r.ok else None
    return out


# The keywords of tune() and the options of `quadadrc tune` they mirror (--json and --import
# are the command's own; vehicle, kinematics and allocation are overrides of tune).
CLI_OPTIONS = {"controller": "--controller", "settling_time": "--settling-time",
               **{f"settling_time_{ch}": f"--settling-time-{ch}" for ch in CHANNELS},
               "bandwidth": "--bandwidth", "phase_margin_deg": "--phase-margin-deg",
               "ratio": "--ratio", "channels": "--channels", "robust": "--robust",
               "check": "--no-check", "vehicle": "--vehicle", "kinematics": "--kinematics",
               "allocation": "--allocation"}
_KEYWORDS = ("controller", "settling_time", "bandwidth", "phase_margin_deg", "ratio",
             "channels", *(f"settling_time_{ch}" for ch in CHANNELS), "robust", "check",
             "progress")
_ROBUST_NOTE = ("(it tunes the altitude loop over the loads; only phase_margin_deg, controller "
                "and vehicle are taken)")


def _channels(channels) -> tuple[str, ...]:
    """``channels`` (a tuple or list of channel names, or one comma-separated string as on
    the command line) checked, repeats dropped, in the order given."""
    if isinstance(channels, str):
        chans: list = [c.strip() for c in channels.split(",") if c.strip()]
    elif isinstance(channels, (tuple, list)):
        chans = list(channels)
    else:
        raise InputError(f"channels = {channels!r} is not allowed; allowed: a tuple of "
                         "channels (" + ", ".join(CHANNELS) + ")")
    bad = [c for c in chans if c not in CHANNELS]
    if bad or not chans:
        raise InputError(f"channels: {(bad or [''])[0]!r} is not a channel; allowed: "
                         + ", ".join(CHANNELS))
    return tuple(dict.fromkeys(chans))


def tune(controller="ladrc", *, settling_time: float | None = None,
         bandwidth: float | None = None, phase_margin_deg: float | None = None,
         ratio: float | None = None, channels=CHANNELS,
         settling_time_z: float | None = None, settling_time_phi: float | None = None,
         settling_time_theta: float | None = None, settling_time_psi: float | None = None,
         robust: bool = False, check: bool = True,
         progress: Callable[[str], None] | None = None,
         **overrides: Any) -> SpecTuning | RobustTuning:
    """Tune w0, wc and b0 from specifications: ``quadadrc tune`` in Python, its options as
    keywords (``--settling-time-z`` is ``settling_time_z``, ``--no-check`` is
    ``check=False``), with its defaults and its refusals, in SI units.

    Parameters
    ----------
    controller : str or Controller
        A controller with the tuning capability (default ``"ladrc"``).
    settling_time : float, optional
        Target 2 % settling time of every channel [s], in [0.05, 100].
    bandwidth : float, optional
        Target closed-loop bandwidth of every channel [rad/s], in [0.05, 200] (instead of a
        settling time; not with ``settling_time``).
    phase_margin_deg : float, optional
        Target phase margin [deg], in [10, 80]; default 45, with ``robust`` 35.
    ratio : float, optional
        Fix w0/wc, in [1.5, 50] (then b0 is tuned for the margin); default: the ratio is
        tuned and b0 = b.
    channels : tuple of str, or str
        The channels to tune (default all four: ``("z", "phi", "theta", "psi")``; a
        comma-separated string as on the command line is taken too). Channels left out keep
        their tuning.
    settling_time_z, settling_time_phi, settling_time_theta, settling_time_psi : float, optional
        Target settling time of one channel [s] (overrides ``settling_time``; the channel
        must be among ``channels``).
    robust : bool
        Robust altitude tuning over the loads and the release instead
        (:func:`quadadrc.analysis.robust_tuning.tune_robust`): only ``phase_margin_deg``,
        ``controller`` and ``vehicle`` apply.
    check : bool
        Run the simulated check (the linear check always runs); spec tuning only
        (``check=False`` with ``robust`` is refused: it has no such check to skip).
    progress : callable, optional
        Called with a line before each stage of the robust tuning (with ``robust`` only).
    **overrides
        The model's overrides, as for :func:`quadadrc.simulate`: ``vehicle`` (a vehicle
        file or ``VehicleParams``), ``kinematics``, ``allocation``, ...

    Returns
    -------
    SpecTuning or RobustTuning
        :class:`SpecTuning` (what :func:`tune_from_specs` returns); with ``robust``, a
        :class:`~quadadrc.analysis.robust_tuning.RobustTuning`. Both have ``as_dict()``,
        the tuning file of ``quadadrc tune --json`` (``simulate(..., tuning=r)`` takes
        either).

    Raises
    ------
    InputError
        A value out of its range, a keyword that does not apply (``settling_time`` with
        ``robust``, ``progress`` without), no time scale, a settling time or bandwidth that
        needs a w0 beyond its range (1000 rad/s), or an unknown keyword (with the closest
        names).

    Examples
    --------
    >>> import quadadrc
    >>> r = quadadrc.tune(settling_time=2.0, channels=("z",), check=False)
    >>> round(r.linear_pm_deg["z"], 1), round(r.channels["z"].settling_time, 3)
    (45.0, 2.0)
    >>> quadadrc.tune(robust=True, settling_time=2.0)
    Traceback (most recent call last):
    ...
    quadadrc.validation.InputError: settling_time does not apply to robust=True ...
    """
    per = {"z": settling_time_z, "phi": settling_time_phi, "theta": settling_time_theta,
           "psi": settling_time_psi}
    robust, check = boolean("robust", robust), boolean("check", check)
    for name, v, key in ([("settling_time", settling_time, "tune.settling_time")]
                         + [(f"settling_time_{ch}", per[ch], "tune.settling_time")
                            for ch in CHANNELS]
                         + [("bandwidth", bandwidth, "tune.bandwidth"),
                            ("phase_margin_deg", phase_margin_deg, "tune.phase_margin_deg"),
                            ("ratio", ratio, "tune.ratio")]):
        if v is not None:
            checked(name, v, key)
    if progress is not None and not callable(progress):
        raise InputError(f"progress = {progress!r} is not callable; allowed: a function of "
                         "one line of text, or None")
    chans = _channels(channels)
    known = set(allowed_overrides(controller))
    for k in overrides:
        if k not in known:
            label = controller if isinstance(controller, str) else \
                getattr(controller, "name", type(controller).__name__)
            raise unknown_name("keyword", k, known | set(_KEYWORDS), f" of tune with {label}")
    if robust:
        return _tune_robust(controller, chans, phase_margin_deg, progress, overrides,
                            [o for o, v in (("settling_time", settling_time),
                                            ("bandwidth", bandwidth), ("ratio", ratio))
                             + tuple((f"settling_time_{c}", per[c]) for c in CHANNELS)
                             if v is not None] + ([] if check else ["check=False"]))
    if progress is not None:        # only the robust tuning has stages to report
        raise InputError("progress applies to robust=True only (it reports the stages of the "
                         "robust tuning; the spec tuning has none): drop it, or give "
                         "robust=True")
    pm = 45.0 if phase_margin_deg is None else float(phase_margin_deg)
    if settling_time is not None and bandwidth is not None:
        raise InputError("give settling_time or bandwidth, not both (settling_time_CH sets "
                         "one channel's)")
    unused = [ch for ch in CHANNELS if per[ch] is not None and ch not in chans]
    if unused:
        raise InputError(f"settling_time_{unused[0]} does nothing: channels = {chans!r} "
                         f"leaves {unused[0]} out; add it to channels or drop "
                         f"settling_time_{unused[0]}")
    specs: dict[str, dict[str, float]] = {}
    for ch in chans:
        ts = settling_time if per[ch] is None else per[ch]
        if ts is None and bandwidth is None:
            raise InputError("give settling_time (or settling_time_CH) or bandwidth")
        sp_ = {"phase_margin_deg": pm}
        if ts is not None:
            sp_["settling_time"] = float(ts)
        else:
            assert bandwidth is not None
            sp_["bandwidth"] = float(bandwidth)
        if ratio is not None:
            sp_["ratio"] = float(ratio)
        specs[ch] = sp_
    spelled = {ch: f"settling_time_{ch}" for ch in chans if per[ch] is not None}
    try:
        return _tune_from_specs(specs, controller, check, overrides, spelled)
    except InputError as exc:           # the library's names, as the keywords
        raise InputError(str(exc).replace("phase_margin = ", "phase_margin_deg = ")
                         .replace("ratio w0/wc", "ratio")) from None


def _tune_robust(controller, chans, phase_margin_deg, progress, overrides: dict,
                 given: list) -> RobustTuning:
    """tune(robust=True): the refusals of ``quadadrc tune --robust``, then
    :func:`~quadadrc.analysis.robust_tuning.tune_robust`."""
    if chans != CHANNELS:
        given.append("channels")
    # It tunes the altitude loop on the paper's physics (the vehicle may be a user's).
    vehicle = overrides.get("vehicle")
    base = as_vehicle(vehicle)
    kin, alloc = overrides.get("kinematics"), overrides.get("allocation")
    if kin is not None:
        choice("kinematics", kin, KINEMATICS)
    if alloc is not None:
        choice("allocation", alloc, ALLOCATIONS)
    if (base.kinematics if kin is None else kin) != "paper":
        given.append("kinematics" if kin is not None else
                     f"kinematics = {base.kinematics!r} (the vehicle's)")
    if alloc not in (None, "paper"):
        given.append("allocation")
    given += [k for k in overrides if k not in ("vehicle", "kinematics", "allocation")]
    if given:
        raise InputError(f"{given[0]} does not apply to robust=True {_ROBUST_NOTE}")
    if base.kinematics != "paper":       # kinematics = "paper" given for a rigid-body vehicle
        vehicle = base.with_overrides(kinematics="paper")
    pm = 35.0 if phase_margin_deg is None else float(phase_margin_deg)
    return tune_robust(pm_target=pm, controller=controller, vehicle=vehicle, progress=progress)
