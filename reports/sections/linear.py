"""The linear analysis at hover: margins, maps, the closed form, sampled data."""

from __future__ import annotations

from ...analysis import ladrc_sympy as ls
from ...analysis.studies.claims import LABELS
from ...analysis.studies.hover_linear import RATIOS, hover_linear_study
from ...model.dynamics import CHANNELS
from ..builder import ReportContext
from ..document import Figure, Finding, Math, Paragraph, Section, Table, fmt
from ..figures import (
    CHANNEL_LABELS,
    plot_bode,
    plot_discrete_limits,
    plot_maps,
    plot_margin_vs_ratio,
)

__all__ = ['section_linear', 'section_closed_form']

_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def section_linear(ctx: ReportContext) -> Section:
    d = "figures/linear"
    study = hover_linear_study()
    an, margins, loops = study.channels, study.margins(), study.loops
    rows = []
    for name in study.models:
        for ch in CHANNELS:
            a = an[(name, ch)]
            band = a.b_ratio_stable_band
            rows.append([LABELS[name], ch, fmt(a.b), fmt(a.gain_margin),
                         fmt(a.gain_margin_db), fmt(a.phase_margin_deg),
                         fmt(a.gain_crossover_rad_s), fmt(a.bandwidth_rad_s), fmt(a.ms),
                         fmt(a.disk_margin), fmt(band[0]), fmt(band[1])])
    plot_bode(loops, margins, ctx.out.path(f"{d}/bode_ladrc.png"),
              "LADRC at hover: loop L(jω) of each channel broken at the plant input")
    curves = {CHANNEL_LABELS[ch][0]: c for ch, c in study.pm_vs_ratio.items()}
    spread = study.ratio_spread_deg
    plot_margin_vs_ratio(curves, ctx.out.path(f"{d}/pm_vs_ratio.png"),
                         "LADRC at hover: phase margin against the input-gain ratio",
                         "b / b0 [-] (log scale)", marks={"b = b0": 1.0}, logx=True)
    pm_load = {"altitude z (b/b0 = 8 kg / m)": study.pm_vs_load["z"],
               "roll φ (arm sqrt(l² + z_a²) / l as the 3 kg load is released)":
                   study.pm_vs_load["phi"]}
    plot_margin_vs_ratio(pm_load, ctx.out.path(f"{d}/pm_vs_load.png"),
                         "LADRC: phase margin against the load on board (controller tuned for "
                         "3 kg)",
                         "load mass on board [kg]", marks={"3 kg (tuning)": 3.0})
    for ch, (w0s, wcs, PM, BW) in study.maps.items():
        plot_maps({"phase margin": (PM, "deg"), "closed-loop bandwidth": (BW, "rad/s")}, w0s, wcs,
                  ctx.out.path(f"{d}/maps_{ch}.png"),
                  f"LADRC {CHANNEL_LABELS[ch][0]}: margins over (ω0, ωc), b = b0, at hover")
    # Sampled data (Remark 3): the discrete loop's limit and margins.
    ratios = RATIOS
    limits = study.limits()
    top = max(s.searched[1] for found in study.sampled_limits.values() for s in found)
    plot_discrete_limits(ratios, {"forward Euler LESO": limits["euler"],
                                  "ZOH current-estimator LESO": limits["zoh"]},
                         ctx.out.path(f"{d}/discrete_limit.png"),
                         "LADRC roll, Ts = 0.01 s: largest stable ω0·Ts of the sampled closed loop",
                         top)
    drows = [["continuous", "—", fmt(margins["phi"]["phase_margin_deg"]),
              fmt(margins["phi"]["gain_margin_db"]), "—"]]
    drows += [[f"Ts = {ts:g} s", disc, fmt(pm), fmt(gm), f"{rho:.5f}"]
              for ts, disc, pm, gm, rho in study.discrete_margins]
    lim_txt = ", ".join(f"{disc} {fmt(limits[disc][ratios.index(5.0)])}" for disc in limits)
    zoh_wc = [x / k for x, k in zip(limits["zoh"], ratios, strict=True) if x is not None]
    euler_max = max(x for x in limits["euler"] if x is not None)
    # The paper's model at the Case-1 attitude against hover (LADRC, every channel)
    c1_dpm = study.case1_final_pm_difference_deg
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
