"""The Lyapunov conditions of Section 5, sampled."""

from __future__ import annotations

import json

from ...analysis import lyapunov as ly
from ...analysis.studies.tool_checks import lyapunov_check
from ..builder import ReportContext
from ..document import Figure, Finding, Paragraph, Section, Table
from ..figures import plot_hist, plot_roa, plot_V
from ._common import fmt_to, noise_note, progress_bars

__all__ = ['section_lyapunov']


# The claim margin V' + Σμσ² is evaluated in double precision on states of order 1-10 (V'
# of order 1-100): what is left below this is round-off, printed as 0.
MARGIN_RESOLUTION = 1e-9


def _pct(x: float | None, digits: int, unit: str = " %") -> str:
    """A fraction as a percentage ("unit" after it); "n/a" where there was nothing to count
    (no unsaturated sample)."""
    return "n/a" if x is None else f"{100 * x:.{digits}f}{unit}"


def section_lyapunov(ctx: ReportContext) -> Section:
    d = "figures/lyapunov"
    study = lyapunov_check({c: ctx.result(c, "bp-aladrc") for c in (1, 2, 3)},
                           progress=progress_bars("lyapunov"))
    res, series, q, terms = study.checks, study.series, study.quadratic, study.terms
    rows = []
    for k, r in res.items():
        u = r.unsaturated
        rows.append([k, str(r.samples), f"{100 * r.fraction_saturated:.1f}",
                     f"{100 * r.fraction_claim_holds:.2f}",
                     _pct(u.fraction_vdot_nonpositive, 2, ""),
                     _pct(u.fraction_claim_holds, 2, ""),
                     "n/a" if u.worst_claim_margin is None
                     else fmt_to(u.worst_claim_margin, ".3g", MARGIN_RESOLUTION),
                     f"{r.certified_level:.4g}"])
    plot_hist(study.margins, ctx.out.path(f"{d}/margin_hist.png"),
              "V' minus the claimed bound −Σμσ² over samples (≤ 0: the claim holds)",
              "claim margin V' + Σμσ²")
    plot_V(series, ctx.out.path(f"{d}/V_t.png"), "V(t) of Eq. 46 along trajectories of BP-ALADRC")
    # the figure's data (V needs all 213 states of a run, which data/ does not keep)
    ctx.out.write_text("data/lyapunov/V_t.json", json.dumps(
        {k: {"t_s": [float(x) for x in t_], "V": [float(x) for x in v_]}
         for k, (t_, v_) in series.items()}))
    e = q.roa_largest_error_deg
    assert q.roa_level is not None and e is not None     # hover's loop is stable: P exists
    plot_roa(q.plane_phi_theta, q.roa_level, ctx.out.path(f"{d}/roa.png"),
             "Roll-pitch plane: sign of the nonlinear V_P' and the region estimate")
    incr = study.largest_increase
    ex, z0 = res["exact-observer"], res["full, observer exact (errors 0)"]
    full, low = res["full"], res["full, ω0 × 0.2"]
    findings = (Finding(
        f"Lyapunov (Eq. 46): the claimed V' ≤ −Σμσ² holds on {100 * ex.fraction_claim_holds:.2f} % "
        "of the samples with an exact observer (the proof's setting) and on only "
        f"{_pct(full.unsaturated.fraction_claim_holds, 1)} of the unsaturated samples once "
        "observer errors are sampled: the proof's neglect of the observer error is not "
        "harmless.", rank=60),)
    return Section("Lyapunov conditions (Section 5)", findings=findings, blocks=[
        Paragraph("V of Eq. 46 is summed over the four channels (the altitude channel's σ is "
                  "χz) with the adaptation gains as implemented, V' = ∇V·f is exact (CasADi), and "
                  "the claim is V' ≤ −Σ μσ² (μ = α = ξ = ωc). `exact-observer` is the proof's "
                  "setting (observer states equal the plant states, disturbance cancelled); "
                  "`full` is the loop as simulated (plant + LESO + network + adaptive states, "
                  "σ from the observer's estimates). Samples: uniform in a box around hover "
                  "(errors ±0.5 m, ±10°, rates ±0.5 m/s, ±0.5 rad/s; in the full setting the "
                  "observer errors ±0.02, ±0.2, ±2 in z1, z2, z3 around the values they estimate, "
                  "z3 around the true total disturbance at that state), adapted gains anywhere "
                  "in [0.5, 2] × nominal, mass estimate and true mass in [5, 11] kg. The proof "
                  "assumes the command reaches the plant; samples whose lifts leave [0, 60] N "
                  "are counted apart. Rows without 'rigid body' use the paper's model; on the "
                  "rigid body the rates sampled are the body rates p, q, r in the same box. "
                  "Sampled, not certified; "
                  f"{ly.samples_needed(1e-3, 1e-3)} passing samples bound the violation "
                  "probability by 1e-3 at confidence 0.999."),
        Table(["setting", "samples", "saturated [%]", "claim holds, all [%]",
               "V' ≤ 0, unsaturated [%]", "claim holds, unsaturated [%]",
               "worst margin, unsaturated", "all pass below V ="], rows,
              caption="Worst margin: the largest V' + Σμσ² over the unsaturated samples (≤ 0 "
                      "where the claim holds). " + noise_note((MARGIN_RESOLUTION, ""),
                                                              what="Margins")
                      + " All pass below V = c: every sample with V ≤ c passes (the largest "
                        "such c)."),
        Paragraph("In the proof's setting the claim holds on "
                  f"{100 * ex.fraction_claim_holds:.2f} % "
                  f"of the samples (worst margin {ex.worst.claim_margin:.1e}, round-off), "
                  f"including the {100 * ex.fraction_saturated:.0f} % whose lifts leave the "
                  "rotor range, which the proof's algebra does not see. The full loop with zero "
                  f"observer error gives {100 * z0.fraction_claim_holds:.2f} % (a cross-check "
                  "of the two graphs). With observer errors of the stated size the claim holds "
                  f"on only {_pct(full.unsaturated.fraction_claim_holds, 1)} of the "
                  "unsaturated samples: the proof's neglect of the observer error is not "
                  "harmless. The observer-correction terms in σ' grow with the gains β: for the "
                  "same error box, V' ≤ 0 holds on "
                  f"{_pct(full.unsaturated.fraction_vdot_nonpositive, 1)} "
                  f"of the unsaturated samples at the nominal ω0 and on "
                  f"{_pct(low.unsaturated.fraction_vdot_nonpositive, 1)} at ω0 × 0.2 "
                  "(in practice a higher ω0 also makes the errors smaller). The sublevel "
                  "sets are dominated by the gain-error terms (k̃²/(2φ) with small φ), so 'all "
                  "pass below V = c' is a weak statement. Near hover (errors within 10°) the "
                  "rigid body changes little: the claim holds on "
                  + ", ".join(f"{_pct(res[k].unsaturated.fraction_claim_holds, 2)} "
                              f"({k})" for k in ("full", "full, rigid body, paper allocation",
                                                 "full, rigid body, decoupled allocation"))
                  + " of the unsaturated samples; the rigid body's trouble is at large "
                  "attitudes (previous section), outside this region."),
        Figure(f"{d}/margin_hist.png", "Distribution of V' + Σμσ² (5000 samples each; "
               "≤ 0 where the claim holds)."),
        Figure(f"{d}/V_t.png", "V(t) along the three case studies (full setting) and along an "
               "exact-observer trajectory (data: `data/lyapunov/V_t.json`). Largest one-step "
               "increase: " + ", ".join(
                   f"{k} {v:.3g}" for k, v in incr.items()) + "."),
        Paragraph(f"Quadratic Lyapunov function of the linearised full loop at hover (network "
                  f"weights and adapted gains set aside: they do not act on the loop there; the "
                  f"mass estimate kept, it does): P from `control.lyap`, min eigenvalue "
                  f"{q.P_min_eig:.3g} > 0, relative residual {q.lyap_residual_relative:.1e}. "
                  f"Largest level of xᵀPx on which the nonlinear V_P' < 0 on {q.roa_samples} "
                  f"samples: {q.roa_level:.3g}, i.e. an error in one output alone (every other "
                  f"state at the equilibrium) of up to roll {e['phi']:.1f}°, pitch "
                  f"{e['theta']:.1f}°, yaw {e['psi']:.1f}° or altitude {e['z']:.2f} m is "
                  "recovered (sampled estimate; the figure shows that the roll-pitch plane alone "
                  "passes much further out: the estimate is set by other directions)."),
        Figure(f"{d}/roa.png", "The region-of-attraction estimate cut in the roll-pitch plane."),
        Table(["term of Eq. 49", "with the printed laws (Eqs. 41-45)", "with the implemented laws"],
              [[t["term"], t["printed"], t["implemented"]] for t in terms]),
    ])
