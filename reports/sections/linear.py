"""The linear analysis at hover: margins, maps, the closed form, sampled data."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import control
import numpy as np

from ...analysis import ladrc_sympy as ls
from ...analysis.linear import (
    analyse,
    analyse_channel,
    discrete_model,
    linear_model,
    loop_transfer,
    sampled_limit,
)
from ...analysis.linear import margins as loop_margins
from ...analysis.studies.claims import LABELS
from ...model import dynamics as dyn
from ...model.dynamics import CHANNELS
from ...model.params import VehicleParams
from ..builder import ReportContext
from ..document import Figure, Finding, Math, Paragraph, Section, Table, fmt
from ..figures import (
    CHANNEL_LABELS,
    plot_bode,
    plot_discrete_limits,
    plot_maps,
    plot_margin_vs_ratio,
)

if TYPE_CHECKING:
    from ...controllers import LADRC

__all__ = ['section_linear', 'section_closed_form']

_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def section_linear(ctx: ReportContext) -> Section:
    d = "figures/linear"
    v = VehicleParams()
    rows, lms, margins, an = [], {}, {}, {}
    for name in ("ladrc", "dsadrc", "bp-aladrc"):
        lm = linear_model(name, "hover")
        lms[name] = lm
        for ch in CHANNELS:
            a = an[(name, ch)] = analyse_channel(lm, ch)
            if name == "ladrc":
                margins[ch] = a.as_dict()
            band = a.b_ratio_stable_band
            rows.append([LABELS[name], ch, fmt(a.b), fmt(a.gain_margin),
                         fmt(a.gain_margin_db), fmt(a.phase_margin_deg),
                         fmt(a.gain_crossover_rad_s), fmt(a.bandwidth_rad_s), fmt(a.ms),
                         fmt(a.disk_margin), fmt(band[0]), fmt(band[1])])
    lm = lms["ladrc"]
    loops = {ch: loop_transfer(lm, ch) for ch in CHANNELS}
    plot_bode(loops, margins, ctx.out.path(f"{d}/bode_ladrc.png"),
              "LADRC at hover: loop L(jω) of each channel broken at the plant input")
    curves = {}
    for ch in CHANNELS:
        lo, hi = margins[ch]["b_ratio_stable_band"]
        ks = np.logspace(np.log10((lo or 1e-2) * 1.001), np.log10((hi or 1e2) * 0.999), 200)
        curves[CHANNEL_LABELS[ch][0]] = (ks, [control.stability_margins(k * loops[ch])[1]
                                              for k in ks])
    # How far apart the altitude, roll and pitch curves are over b/b0 in [0.5, 2]
    spread_k = np.logspace(np.log10(0.5), np.log10(2.0), 25)
    spread = max(np.ptp([control.stability_margins(k * loops[ch])[1] for ch in ("z", "phi",
                                                                                   "theta")])
                 for k in spread_k)
    plot_margin_vs_ratio(curves, ctx.out.path(f"{d}/pm_vs_ratio.png"),
                         "LADRC at hover: phase margin against the input-gain ratio",
                         "b / b0 [-] (log scale)", marks={"b = b0": 1.0}, logx=True)
    loads = np.linspace(0.0, v.max_load, 61)
    k_z = v.total_mass / (v.vehicle_mass + loads)            # mass value 8 kg, true mass varies
    released = v.load_mass - np.minimum(loads, v.load_mass)   # load gone from the 3 kg on board
    k_att = np.array([float(dyn.moment_arm(dyn.centroid_offset(dm, v), v)) / v.arm
                      for dm in released])
    pm_load = {"altitude z (b/b0 = 8 kg / m)": (loads, [control.stability_margins(k * loops["z"])[1]
                                                       for k in k_z]),
               "roll φ (arm sqrt(l² + z_a²) / l as the 3 kg load is released)":
                   (loads, [control.stability_margins(k * loops["phi"])[1] for k in k_att])}
    plot_margin_vs_ratio(pm_load, ctx.out.path(f"{d}/pm_vs_load.png"),
                         "LADRC: phase margin against the load on board (controller tuned for "
                         "3 kg)",
                         "load mass on board [kg]", marks={"3 kg (tuning)": 3.0})
    w0s = np.linspace(5, 80, 16)
    wcs = np.linspace(1, 10, 13)
    for ch in ("z", "phi"):
        # lm is lms["ladrc"]; tuning() is an optional capability, not in the protocol
        t = cast("LADRC", lm.closed_loop.controller).tuning(ch)
        a_ = margins[ch]["plant_den"][1]
        PM = np.full((len(w0s), len(wcs)), np.nan)
        BW = np.full_like(PM, np.nan)
        for i, w0_ in enumerate(w0s):
            for j, wc_ in enumerate(wcs):
                L = ls.fast_tf("L", w0_, wc_, t.b0, t.b0, a_)
                pm = control.stability_margins(L)[1]
                PM[i, j] = pm if np.isfinite(pm) else np.nan
                BW[i, j] = control.bandwidth(ls.fast_tf("T", w0_, wc_, t.b0, t.b0, a_))
        plot_maps({"phase margin": (PM, "deg"), "closed-loop bandwidth": (BW, "rad/s")}, w0s, wcs,
                  ctx.out.path(f"{d}/maps_{ch}.png"),
                  f"LADRC {CHANNEL_LABELS[ch][0]}: margins over (ω0, ωc), b = b0, at hover")
    # Sampled data (Remark 3): the discrete loop's limit and margins.
    ratios = [2.0, 3.0, 5.0, 8.0, 12.0]
    searches = {disc: [sampled_limit("ladrc", "phi", 0.01, disc, ratio=k, iters=16)
                       for k in ratios] for disc in ("euler", "zoh")}
    limits = {disc: [s.w0_ts for s in found] for disc, found in searches.items()}
    top = max(s.searched[1] for found in searches.values() for s in found)
    plot_discrete_limits(ratios, {"forward Euler LESO": limits["euler"],
                                  "ZOH current-estimator LESO": limits["zoh"]},
                         ctx.out.path(f"{d}/discrete_limit.png"),
                         "LADRC roll, Ts = 0.01 s: largest stable ω0·Ts of the sampled closed loop",
                         top)
    drows = [["continuous", "—", fmt(margins["phi"]["phase_margin_deg"]),
              fmt(margins["phi"]["gain_margin_db"]), "—"]]
    for ts in (0.001, 0.01):
        for disc in ("euler", "zoh"):
            dm = discrete_model("ladrc", "hover", ts, disc)
            mm = loop_margins(dm.loop("phi"))
            drows.append([f"Ts = {ts:g} s", disc, fmt(mm["phase_margin_deg"]),
                          fmt(mm["gain_margin_db"]), f"{dm.spectral_radius():.5f}"])
    lim_txt = ", ".join(f"{disc} {fmt(limits[disc][ratios.index(5.0)])}" for disc in limits)
    zoh_wc = [x / k for x, k in zip(limits["zoh"], ratios, strict=True) if x is not None]
    euler_max = max(x for x in limits["euler"] if x is not None)
    # The paper's model at the Case-1 attitude against hover (LADRC, every channel)
    c1 = analyse("ladrc", "case1-final").channels
    c1_dpm = max(abs(c1[ch].phase_margin_deg - margins[ch]["phase_margin_deg"])
                 for ch in CHANNELS)
    ds_z = an[("dsadrc", "z")]
    e5 = limits["euler"][ratios.index(5.0)]
    findings = (Finding(
        "Sampled data (the paper's Remark 3): with a forward-Euler LESO the sampled LADRC roll "
        f"loop is stable up to ω0·Ts = {fmt(e5)} at ω0/ωc = 5, not the observer-alone 2; "
        "with the ZOH current estimator the limit moves to ωc·Ts "
        + (f"≈ {min(zoh_wc):.2f}" if f"{min(zoh_wc):.2f}" == f"{max(zoh_wc):.2f}"
           else f"between {min(zoh_wc):.2f} and {max(zoh_wc):.2f}") + ".", rank=70),) \
        if e5 is not None and zoh_wc else ()
    return Section("Linear analysis at hover", findings=findings, blocks=[
        Paragraph("The closed loop is trimmed (Gauss-Newton on the exact Jacobian, outputs pinned) "
                  "and linearised with CasADi's exact Jacobians of the graph the simulator "
                  "integrates; x, y, vx, vy are left out (they never feed back). Each channel's "
                  "loop is broken at the plant input with the other channels closed; the "
                  "controller stays whole (its observer sees its own command). On the paper's "
                  "model the figures at the Case-1 final attitude are those at hover (LADRC's "
                  f"phase margins differ by at most {c1_dpm:.1e}°): tilt compensation makes the "
                  "altitude gain exactly 1 at any tilt, and the gyroscopic couplings vanish at "
                  "rest (`quadadrc linearize --op case1-final`). "
                  "On the rigid body they are not: the loop held at the Case-1 attitude is "
                  "unstable with the paper's allocation (section 'The paper's model and the "
                  "rigid body')."),
        Table(["controller", "channel", "b", "GM (python-control)", "GM [dB]", "PM [deg]",
               "ω_gc [rad/s]", "bandwidth −3 dB [rad/s]", "Ms", "disk margin",
               "stable b/b0 from", "stable b/b0 to"], rows,
              caption="Stable b/b0 band: the range of the true input gain over b0 in which the "
                      "loop stays stable (—: beyond the range searched, 1e-3 to 1e3)."),
        Paragraph("python-control reports the gain margin at the phase crossover it finds first: "
                  "below 1 it is a gain reduction margin (DSADRC's altitude loop crosses −180° "
                  f"at {fmt(ds_z.phase_crossover_rad_s)} rad/s, gain margin "
                  f"{fmt(ds_z.gain_margin)}). The stable b/b0 band gives both ends; it is the "
                  "mass change "
                  "the altitude channel tolerates and the arm change the attitude channels "
                  "tolerate."),
        Figure(f"{d}/bode_ladrc.png", "LADRC at hover: Bode plots of the four loops, phase "
               "margin (green) at the gain crossover and gain margin (red) at the phase "
               "crossover."),
        Figure(f"{d}/pm_vs_ratio.png", "Phase margin of each LADRC loop across its stable band of "
               "b/b0 (b = b0 marked). Altitude, roll and pitch lie within "
               f"{spread:.2f}° of each other for b/b0 in [0.5, 2]: with ω0 = 5 ωc their "
               "normalised loops are the same up to the small drag term."),
        Figure(f"{d}/pm_vs_load.png", "Phase margin against the load on board: the altitude "
               "loop sees b/b0 = 8 kg / m; the roll loop sees the arm grow as the hanging load "
               "is released (the paper's arm reading). Controllers tuned for the 3 kg load."),
        Figure(f"{d}/maps_z.png", "Altitude: phase margin and bandwidth over (ω0, ωc), from the "
               "closed form below (tested against the CasADi linearisation)."),
        Figure(f"{d}/maps_phi.png", "Roll: the same maps."),
        Paragraph("The closed form of one channel, which the maps above come from, is in the "
                  "section 'One LADRC channel in closed form'."),
        Paragraph("Sampled data (the paper's Remark 3). The controller runs at Ts with its LESO "
                  "discretised by forward Euler or as the ZOH current estimator (error poles at "
                  "exp(−ω0 Ts)); the plant is integrated by CVODES between samples with the lifts "
                  "held (`quadadrc simulate --ts 0.001 --discretization zoh`). The limit below is "
                  "the spectral radius of the exact Jacobian of one sample of the whole loop "
                  "(plant flow through CVODES included) reaching 1, found by bisection on ω0 "
                  "with ωc = ω0 / ratio; a simulation test checks that a perturbation decays just "
                  f"below it and grows just above. At the default ratio 5: {lim_txt}. The search "
                  f"covers what the allowed bandwidths reach at this Ts (ω0, ωc ≤ 1000 rad/s: ω0 "
                  f"Ts ≤ {top:g}); a loop still stable there has no limit within the allowed "
                  f"range, drawn at {top:g}. The forward-Euler observer alone would allow ω0 "
                  f"Ts < 2; the closed loop allows at most {euler_max:.2f} over the ratios shown, "
                  "and it is the observer that limits it. With the ZOH current estimator the "
                  "observer is stable at any Ts and the limit moves to ωc·Ts between "
                  f"{min(zoh_wc):.2f} and {max(zoh_wc):.2f} (over the ratios with a limit within "
                  "the range): the PD loop sets it."),
        Figure(f"{d}/discrete_limit.png", "Largest stable ω0·Ts of the sampled LADRC roll loop "
               "against ω0/ωc, for both observer discretisations."),
        Table(["loop (roll, LADRC at hover)", "discretisation", "PM [deg]", "GM [dB]",
               "spectral radius"], drows),
    ])


def section_closed_form(ctx: ReportContext) -> Section:
    """One LADRC channel in closed form (sympy), rendered as MathML."""
    cf = ls.closed_form()
    return Section("One LADRC channel in closed form", [
        Paragraph("One LADRC channel in closed form (sympy, `quadadrc.analysis.ladrc_sympy`), "
                  "plant P(s) = b / (s (s + a)); u = C(s) (F(s) r − y). The tests compare it "
                  "with the CasADi linearisation; the maps of the linear analysis and the "
                  "tuning from specifications use it."),
        Math.of("C(s) =", cf["C"]),
        Math.of("F(s) =", cf["F"]),
        Paragraph("Characteristic polynomial, monic of degree "
                  f"{len(cf['charpoly_coeffs'])} in s; its other coefficients:"),
        *[Math.of(f"coefficient of s{str(k).translate(_SUPERSCRIPT)}:", c)
          for k, c in cf["charpoly_coeffs"]],
        Math.of("with b = b0 and a = 0 it factors as", cf["charpoly_nominal"]),
    ])
