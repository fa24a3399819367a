"""The linear analysis of the paper's controllers at hover, as the report shows it: each
channel's loop and margins for ladrc, dsadrc and bp-aladrc; LADRC's phase margin across the
input-gain ratio and the load on board; its margin and bandwidth maps over (w0, wc) from the
closed form; the sampled-data limit (the paper's Remark 3) for both observer
discretisations; and the Case-1 final attitude against hover.

:func:`hover_linear_study` returns a :class:`HoverLinearStudy`, which the report's section
renders (``quadadrc linearize`` and ``quadadrc.linearize`` are the tools it uses).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import control
import numpy as np

from ...model import dynamics as dyn
from ...model.dynamics import CHANNELS
from ...model.params import VehicleParams
from .. import ladrc_sympy as ls
from ..linear import (
    ChannelAnalysis,
    LinearModel,
    SampledLimit,
    analyse,
    analyse_channel,
    discrete_model,
    linear_model,
    loop_transfer,
    sampled_limit,
)
from ..linear import margins as loop_margins

if TYPE_CHECKING:
    from ...controllers import LADRC

__all__ = ["CONTROLLERS", "RATIOS", "HoverLinearStudy", "hover_linear_study"]

CONTROLLERS = ("ladrc", "dsadrc", "bp-aladrc")
RATIOS = [2.0, 3.0, 5.0, 8.0, 12.0]          # w0 / wc of the sampled-data limit's search


@dataclass(frozen=True)
class HoverLinearStudy:
    """What :func:`hover_linear_study` computes (LADRC's unless a controller is named):

    - ``models``: controller -> its LinearModel at hover; ``channels``: (controller,
      channel) -> ChannelAnalysis; ``loops``: LADRC's loop transfer per channel;
    - ``pm_vs_ratio``: channel -> (b/b0 over its stable band, phase margin [deg]);
      ``ratio_spread_deg``: how far apart z, phi and theta are over b/b0 in [0.5, 2];
    - ``pm_vs_load``: "z" / "phi" -> (load on board [kg], phase margin [deg]);
    - ``maps``: "z" / "phi" -> (w0 grid, wc grid [rad/s], PM [deg], bandwidth [rad/s]);
    - ``sampled_limits``: "euler" / "zoh" -> a SampledLimit per ratio of :data:`RATIOS`
      (roll, Ts 0.01 s); ``discrete_margins``: (ts, discretisation, PM [deg], GM [dB],
      spectral radius) of the roll loop;
    - ``case1_final``: channel -> ChannelAnalysis at the Case-1 final attitude.
    """

    models: dict
    channels: dict
    loops: dict
    pm_vs_ratio: dict
    ratio_spread_deg: float
    pm_vs_load: dict
    maps: dict
    sampled_limits: dict
    discrete_margins: list
    case1_final: dict

    def margins(self, controller: str = "ladrc") -> dict:
        """channel -> the controller's channel analysis as a dict."""
        return {ch: self.channels[(controller, ch)].as_dict() for ch in CHANNELS}

    def limits(self) -> dict:
        """discretisation -> the largest stable w0 Ts per ratio (None: none within reach)."""
        return {disc: [s.w0_ts for s in found] for disc, found in self.sampled_limits.items()}

    @property
    def case1_final_pm_difference_deg(self) -> float:
        """LADRC's largest |phase margin at the Case-1 attitude - at hover| [deg]."""
        m = self.margins()
        return max(abs(self.case1_final[ch].phase_margin_deg - m[ch]["phase_margin_deg"])
                   for ch in CHANNELS)

    def __repr__(self) -> str:
        return (f"HoverLinearStudy of {', '.join(c for c, _ in self.models.items())}: "
                f"{len(self.channels)} channel loops, sampled-data limits for "
                f"{', '.join(self.sampled_limits)} over {len(RATIOS)} ratios")


def _pm(L) -> float:
    return control.stability_margins(L)[1]


def hover_linear_study() -> HoverLinearStudy:
    """The study of :class:`HoverLinearStudy` (about a minute: the sampled-data limit's
    bisections integrate one sample of the whole loop through CVODES at each step)."""
    v = VehicleParams()
    models: dict[str, LinearModel] = {}
    channels: dict[tuple[str, str], ChannelAnalysis] = {}
    for name in CONTROLLERS:
        lm = models[name] = linear_model(name, "hover")
        for ch in CHANNELS:
            channels[(name, ch)] = analyse_channel(lm, ch)
    lm = models["ladrc"]
    margins = {ch: channels[("ladrc", ch)].as_dict() for ch in CHANNELS}
    loops = {ch: loop_transfer(lm, ch) for ch in CHANNELS}
    pm_vs_ratio = {}
    for ch in CHANNELS:
        lo, hi = margins[ch]["b_ratio_stable_band"]
        ks = np.logspace(np.log10((lo or 1e-2) * 1.001), np.log10((hi or 1e2) * 0.999), 200)
        pm_vs_ratio[ch] = (ks, [_pm(k * loops[ch]) for k in ks])
    # How far apart the altitude, roll and pitch curves are over b/b0 in [0.5, 2]
    spread_k = np.logspace(np.log10(0.5), np.log10(2.0), 25)
    spread = max(np.ptp([_pm(k * loops[ch]) for ch in ("z", "phi", "theta")])
                 for k in spread_k)
    loads = np.linspace(0.0, v.max_load, 61)
    k_z = v.total_mass / (v.vehicle_mass + loads)            # mass value 8 kg, true mass varies
    released = v.load_mass - np.minimum(loads, v.load_mass)   # load gone from the 3 kg on board
    k_att = np.array([float(dyn.moment_arm(dyn.centroid_offset(dm, v), v)) / v.arm
                      for dm in released])
    pm_vs_load = {"z": (loads, [_pm(k * loops["z"]) for k in k_z]),
                  "phi": (loads, [_pm(k * loops["phi"]) for k in k_att])}
    w0s = np.linspace(5, 80, 16)
    wcs = np.linspace(1, 10, 13)
    maps = {}
    for ch in ("z", "phi"):
        # tuning() is an optional capability, not in the protocol
        t = cast("LADRC", lm.closed_loop.controller).tuning(ch)
        a_ = margins[ch]["plant_den"][1]
        PM = np.full((len(w0s), len(wcs)), np.nan)
        BW = np.full_like(PM, np.nan)
        for i, w0_ in enumerate(w0s):
            for j, wc_ in enumerate(wcs):
                L = ls.fast_tf("L", w0_, wc_, t.b0, t.b0, a_)
                pm = _pm(L)
                PM[i, j] = pm if np.isfinite(pm) else np.nan
                BW[i, j] = control.bandwidth(ls.fast_tf("T", w0_, wc_, t.b0, t.b0, a_))
        maps[ch] = (w0s, wcs, PM, BW)
    searches: dict[str, list[SampledLimit]] = {
        disc: [sampled_limit("ladrc", "phi", 0.01, disc, ratio=k, iters=16) for k in RATIOS]
        for disc in ("euler", "zoh")}
    discrete = []
    for ts in (0.001, 0.01):
        for disc in ("euler", "zoh"):
            dm = discrete_model("ladrc", "hover", ts, disc)
            mm = loop_margins(dm.loop("phi"))
            discrete.append((ts, disc, mm["phase_margin_deg"], mm["gain_margin_db"],
                             dm.spectral_radius()))
    return HoverLinearStudy(models=models, channels=channels, loops=loops,
                            pm_vs_ratio=pm_vs_ratio, ratio_spread_deg=float(spread),
                            pm_vs_load=pm_vs_load, maps=maps, sampled_limits=searches,
                            discrete_margins=discrete,
                            case1_final=analyse("ladrc", "case1-final").channels)
