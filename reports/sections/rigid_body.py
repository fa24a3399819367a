"""The paper's model beside the exact rigid body: renders
:func:`~quadadrc.analysis.studies.rigid_body.rigid_body_study`."""

from __future__ import annotations

import math

from ...analysis.studies.cases import CASES
from ...analysis.studies.claims import LABELS
from ...analysis.studies.rigid_body import CLAIM_PHYSICS, RigidBodyStudy, rigid_body_study
from ...model.dynamics import CHANNELS
from ..builder import ReportContext
from ..document import Block, Figure, Finding, Paragraph, Section, Table, fmt
from ..figures import CHANNEL_LABELS, plot_outputs, plot_stability_maps
from ._common import progress_bars

__all__ = ['section_rigid_body']

PHYS_LABEL = {("paper", "paper"): "paper model, paper allocation",
              ("rigid-body", "paper"): "rigid body, paper allocation",
              ("rigid-body", "decoupled"): "rigid body, decoupled allocation",
              ("paper", "decoupled"): "paper model, decoupled allocation"}
FIGURES = "figures/rigid_body"


def section_rigid_body(ctx: ReportContext) -> Section:
    """The paper's model beside the exact rigid body: every controller on Cases 1-3 under
    both kinematics and both allocations, the poles at the Case-1 attitude, the stability
    maps, and the paper's claims judged again on the rigid body."""
    # The runs come from the report's cache; saved to data/ where plotted (Case 1 on the rigid
    # body, the paper's comparison set); the rest is one `quadadrc simulate` away.
    def run(c: int, n: str, k: str, a: str):
        return ctx.result(c, n, k, a, save=(c == 1 and k == "rigid-body"
                                            and n in CASES[1].controllers))

    study = rigid_body_study(runs=run, verify=ctx.verify, progress=progress_bars("rigid-body"))
    blocks: list[Block] = [_summary(study)]
    blocks += _outputs(ctx, study)
    for case in study.cases:
        blocks += _case_table(study, case)
    blocks += _poles(study)
    blocks += _maps(ctx, study)
    blocks += _claims(study)
    blocks += _feedforward(study)
    return Section("The paper's model and the rigid body", blocks, findings=_findings(study))


def _findings(study: RigidBodyStudy) -> tuple:
    """The first screen's line: what the exact rigid body does to the paper's controllers."""
    c1 = {k: sum(s.converged for (c, _, kk, aa), s in study.summaries.items()
                 if c == 1 and (kk, aa) == k) for k in study.physics}
    n = len(study.controllers)
    held = study.poles.get(("ladrc", "rigid-body", "paper"))
    pole = (f"; LADRC's loop held at the Case-1 attitude has its dominant pole at "
            f"{held.dominant.real:+.2f} ± {abs(held.dominant.imag):.1f}j"
            if held is not None and not held.stable else "")
    paper, decoupled = (c1.get(("rigid-body", a), 0) for a in ("paper", "decoupled"))
    paper, decoupled = (c1.get(("rigid-body", a), 0) for a in ("paper", "decoupled"))
    text = (f"On the exact rigid body with the paper's allocation, {paper} of {n} controllers "
            f"reach the Case-1 references{pole}; with the decoupled allocation {decoupled} of "
            f"{n} do.")
    return (Finding(text, model="the exact rigid body", rank=30),)


def _summary(study: RigidBodyStudy) -> Paragraph:
    ver_conv, ver_rest = study.verification_split()
    return Paragraph(
        "Every other section uses the paper's model (Eqs. 8-11), where the Euler-angle rates "
        "stand in for the body rates. The rigid body obeys I ω̇ + ω × Iω = τ in the body rates "
        "ω = (p, q, r), and the Euler angles follow η̇ = W(η)⁻¹ ω (Z-Y-X; `--kinematics "
        "rigid-body`, docs/model.md); the moments, drag coefficients and the translational "
        "and variable-mass parts are the same. The controllers are unchanged; `--allocation "
        "decoupled` maps their attitude commands, read as Euler-angle accelerations, to body "
        "accelerations through W(η) before the mixer and maps the applied control back "
        "through W(η)⁻¹ for the observers (docs/controllers.md). Runs of the rigid body end "
        "with status `singular` when |θ| passes 85° (the Euler angles are singular at 90°). "
        "Runs converged (every channel within 2 % of its step at the end), of "
        f"{study.total} ({len(study.controllers)} controllers × "
        f"Cases {min(study.cases)}-{max(study.cases)}): " + "; ".join(
            f"{PHYS_LABEL[k]} {study.converged(*k)}" for k in study.physics) + "."
        + (f" Each of the {len(study.verification)} runs that reached its end was verified "
           f"against a 100x tighter integration: largest scaled deviation {max(ver_conv):.1e} "
           f"among the {len(ver_conv)} that converged"
           + (f", {max(ver_rest):.1e} among the {len(ver_rest)} that did not (a loop that "
              "tumbles or oscillates without end amplifies the integration error)"
              if ver_rest else "") + "." if ver_conv else ""))


def _outputs(ctx: ReportContext, study: RigidBodyStudy) -> list[Block]:
    """Case-1 outputs on the rigid body, both allocations, for the paper's comparison set."""
    for alloc in ("paper", "decoupled"):
        plot_outputs({LABELS[n]: study.runs[(1, n, "rigid-body", alloc)]
                      for n in CASES[1].controllers},
                     ctx.out.path(f"{FIGURES}/case1_rigid_{alloc}.png"),
                     f"Case Study 1 on the rigid body, {alloc} allocation")
    return [Figure(f"{FIGURES}/case1_rigid_paper.png", "Case 1 on the rigid body with the "
                   "paper's allocation: outputs against the references (black, dashed); a run "
                   "whose pitch passes 85° ends just before (× , status singular)."),
            Figure(f"{FIGURES}/case1_rigid_decoupled.png", "Case 1 on the rigid body with the "
                   "decoupled allocation.")]


def _status_cell(s) -> str:
    if s.converged:
        return "yes"
    if s.status != "ok":
        return f"no: {s.status} at {s.t_end:.2f} s"
    return "no: not within 2 % at the end"


_ALL_NOTE = ("Summary rows ('all N'): for each model and allocation, how many of the N "
             "controllers {what}")


def _all(study: RigidBodyStudy) -> str:
    return f"all {len(study.controllers)}"


def _case_table(study: RigidBodyStudy, case: int) -> list[Block]:
    rows, summary = [], []
    for n in study.controllers:
        for k, a in study.physics:
            s = study.summaries[(case, n, k, a)]
            rows.append([LABELS[n], PHYS_LABEL[(k, a)], _status_cell(s),
                         *(fmt(s.settling[ch]) for ch in CHANNELS), fmt(s.iae["z"]),
                         fmt(sum(s.iae[ch] for ch in CHANNELS[1:]) * 180 / math.pi)])
    for k, a in study.physics:
        conv = [s for n in study.controllers
                if (s := study.summaries[(case, n, k, a)]).converged]
        # the largest settling times and IAE among the runs that converged
        cols = [[s.settling[ch] for s in conv] for ch in CHANNELS] + [
            [s.iae["z"] for s in conv],
            [sum(s.iae[ch] for ch in CHANNELS[1:]) * 180 / math.pi for s in conv]]
        summary.append([_all(study), PHYS_LABEL[(k, a)],
                        f"{len(conv)} of {len(study.controllers)}",
                        *(fmt(max(c)) if c else "—" for c in cols)])
    return [Paragraph(f"Case Study {case} on every model and allocation (settling times in the "
                      "2 % band, — where a channel never settles; IAE over the run as far as it "
                      "got):"),
            Table(["controller", "model, allocation", "converged",
                   *(f"settling {CHANNEL_LABELS[ch][0].split()[-1]} [s]" for ch in CHANNELS),
                   "IAE z [m·s]", "IAE φ + θ + ψ [deg·s]"], rows,
                  caption=_ALL_NOTE.format(what="converged, and the largest settling time and "
                                                "IAE among those (—: none converged)."),
                  summary=tuple(summary))]


def _poles(study: RigidBodyStudy) -> list[Block]:
    """The cause: the input gain rotation at the Case-1 attitude against the phase margin."""
    g = study.input_gain
    margins = ""
    if g.controller is not None and g.phase_margins_deg is not None:
        margins = (f", against {LABELS[g.controller]}'s phase margins at hover of "
                   + ", ".join(f"{g.phase_margins_deg[ch]:.1f}° ({ch})" for ch in CHANNELS[1:]))
    rows = []
    for (n, k, a), p in study.poles.items():
        rows.append([LABELS[n], PHYS_LABEL[(k, a)], "yes" if p.stable else "NO",
                     f"{p.max_real:.3f}", f"{abs(p.dominant.imag):.3f}"])
    summary = []
    for k, a in study.physics:
        held = [p for (_, k_, a_), p in study.poles.items() if (k_, a_) == (k, a)]
        if held:
            worst = max(held, key=lambda p: p.max_real)
            summary.append([f"all {len(held)}", PHYS_LABEL[(k, a)],
                            f"{sum(p.stable for p in held)} of {len(held)}",
                            f"{worst.max_real:.3f}", f"{abs(worst.dominant.imag):.3f}"])
    return [
        Paragraph("Why: with the paper's allocation the attitude channels of the rigid body see "
                  "their inputs multiplied by W(η)⁻¹ (relative to b0). At the Case-1 attitude "
                  f"(φ {math.degrees(g.phi):.0f}°, θ {math.degrees(g.theta):.0f}°) its "
                  f"eigenvalues are {', '.join(_cplx(v) for v in g.eigenvalues)}: a phase of "
                  f"{g.phase_deg:.1f}°{margins}. For a pure "
                  "roll W⁻¹ rotates the pitch and yaw inputs by φ itself, so the loop is lost "
                  "once |φ| exceeds the phase margin, whatever the pitch (maps below). The "
                  "decoupled allocation makes that gain the identity. Poles of the whole "
                  "linearised loop held at the Case-1 attitude (x, y, vx, vy left out; network "
                  "weights and adapted gains set aside, their modes are neutral):"),
        Table(["controller", "model, allocation", "stable", "largest real part [1/s]",
               "its imaginary part ± [rad/s]"], rows,
              caption="The dominant pole (the largest real part; of a pair, ± its imaginary "
                      "part). " + _ALL_NOTE.format(what="are stable, and the dominant pole "
                                                        "of the least stable."),
              summary=tuple(summary))]


def _maps(ctx: ReportContext, study: RigidBodyStudy) -> list[Block]:
    """Stability maps over held attitudes."""
    maps, rows = {}, []
    for (n, k, a), m in study.maps.items():
        maps[(LABELS[n], PHYS_LABEL[(k, a)])] = m.map
        sq, b = m.stable_square, m.case1_boundary
        rows.append([LABELS[n], PHYS_LABEL[(k, a)], f"{100 * m.stable_fraction:.1f}",
                     "all" if sq is None else f"{math.degrees(sq):.0f}",
                     "stable" if b is None else f"{b:.3f}"])
    summary = []
    for k, a in study.physics:
        held = [m for (_, k_, a_), m in study.maps.items() if (k_, a_) == (k, a)]
        if not held:
            continue
        worst = min(held, key=lambda m: m.stable_fraction)
        squares = [m.stable_square for m in held if m.stable_square is not None]
        bounds = [m.case1_boundary for m in held if m.case1_boundary is not None]
        summary.append([f"all {len(held)}", PHYS_LABEL[(k, a)],
                        f"{100 * worst.stable_fraction:.1f}",
                        f"{math.degrees(min(squares)):.0f}" if squares else "all",
                        f"{min(bounds):.3f}" if bounds else "stable"])
    plot_stability_maps(maps, ctx.out.path(f"{FIGURES}/stability_maps.png"),
                        "Largest real part of the closed-loop poles over held roll and pitch "
                        "(yaw 0, z 6 m); ★ the Case-1 attitude")
    lim = math.degrees(study.map_limit)
    step = 2 * lim / (study.map_points - 1)
    same = study.map_difference("bp-ladrc", "ladrc")
    g = study.input_gain
    text = (f"Stability maps: each panel one controller (rows) on one model and allocation "
            f"(columns), roll and pitch from −{lim:.0f}° to {lim:.0f}° in {step:.0f}° steps. "
            "Black: the boundary where the loop loses stability; hatched: no equilibrium "
            f"within the rotor limits (at ±{lim:.0f}°/±{lim:.0f}° a rotor would need "
            f"{study.hold_lift_at_limit:.0f} N).")
    if same is not None:
        text += (f" BP-LADRC's maps equal LADRC's (largest difference {same:.1e} 1/s): at an "
                 "equilibrium the network's weights do not act and its sensitivities add only "
                 "observer poles.")
    if g.controller is not None:
        text += (f" Along a pure roll, {LABELS[g.controller]} on the rigid body with the "
                 "paper's allocation is "
                 + ("not lost up to φ = 80°." if g.roll_boundary_deg is None
                    else f"lost from φ = {g.roll_boundary_deg:.2f}°."))
    return [Figure(f"{FIGURES}/stability_maps.png", text),
            Table(["controller", "model, allocation", "stable share of admissible attitudes [%]",
                   "stable for roll and pitch both within [deg]",
                   "unstable from × the Case-1 angles"], rows,
                  caption="Summary rows ('all N'): for each model and allocation, the least "
                          "stable of the N controllers in each column.",
                  summary=tuple(summary))]


def _claims(study: RigidBodyStudy) -> list[Block]:
    """The paper's claims again, on the rigid body."""
    rows = []
    for case in study.cases:
        if (case,) + CLAIM_PHYSICS[0] not in study.claims:
            continue
        graded = {k: study.claims[(case,) + k] for k in CLAIM_PHYSICS}
        for i, c in enumerate(graded[CLAIM_PHYSICS[0]]):
            rows.append([str(case), c.paper] + [graded[k][i].verdict.upper()
                                                for k in CLAIM_PHYSICS])
    if not rows:
        return []
    held = ["all", "claims that hold"] + [f"{study.claims_held(*k)} of {study.claims_graded(*k)}"
                                          for k in CLAIM_PHYSICS]
    return [
        Paragraph("The paper's claims judged on each model (a claim about a run that did not "
                  "reach the end is not comparable). Holds: " + "; ".join(
                      f"{PHYS_LABEL[k]} {study.claims_held(*k)} of {study.claims_graded(*k)}"
                      for k in CLAIM_PHYSICS) + "."),
        Table(["case", "the paper says", "paper model", "rigid body, paper allocation",
               "rigid body, decoupled allocation"], rows, summary=(held,))]


def _feedforward(study: RigidBodyStudy) -> list[Block]:
    """Feed-forward of W' eta' and the gyroscopic term in the decoupled allocation."""
    span = study.feedforward_range()
    if span is None:
        return []

    def row(f, case=None):
        return [case or str(f.case), LABELS[f.controller], fmt(f.cost_without),
                fmt(f.cost_with), f"{f.change_pct:+.1f}"]
    ffs = list(study.feedforward.values())
    lo, hi = (min(ffs, key=lambda f: f.change_pct), max(ffs, key=lambda f: f.change_pct))
    return [
        Paragraph("The decoupled allocation can also feed forward W'(η) η̇ and the gyroscopic "
                  "term ω × Iω from the observers' rate estimates (`allocation_feedforward="
                  "True`). Summed ITAE / |step| over the channels (the tuning cost), rigid body, "
                  f"without and with it: the change ranges from {span[0]:+.1f} % to "
                  f"{span[1]:+.1f} %. The observers already estimate these terms as part "
                  "of the total disturbance, so the default leaves them out "
                  "(docs/controllers.md)."),
        Table(["case", "controller", "cost without", "cost with", "change [%]"],
              [row(f) for f in ffs],
              summary=(row(lo, f"smallest change (case {lo.case})"),
                       row(hi, f"largest change (case {hi.case})")))]


def _cplx(v: complex) -> str:
    if abs(v.imag) < 1e-12:
        return f"{v.real:.3f}"
    return f"{v.real:.3f} {'+' if v.imag > 0 else '−'} {abs(v.imag):.3f}j"
