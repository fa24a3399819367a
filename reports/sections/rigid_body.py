"""The paper's model beside the exact rigid body."""

from __future__ import annotations

import math

from ...analysis.studies.claims import LABELS, claims_for_case
from ...model.dynamics import CHANNELS
from ...model.params import VehicleParams
from ...sim.cases import CASES
from ..builder import ReportContext
from ..document import Block, Figure, Paragraph, Section, Table, fmt
from ..figures import plot_outputs

__all__ = ['section_rigid_body']


def section_rigid_body(ctx: ReportContext) -> Section:
    """The paper's model beside the exact rigid body: every controller on Cases 1-3 under
    both kinematics and both allocations, the poles at the Case-1 attitude, the stability
    maps, and the paper's claims judged again on the rigid body."""
    import numpy as np

    from ...analysis.linear import analyse, hold_lift, linear_model
    from ...analysis.stability_map import CASE1_ATTITUDE, boundary_along, stability_map
    from ...analysis.studies.rate_search import cost
    from ...analysis.studies.rigid_body import (
        PHYSICS,
        input_gain_eigenvalues,
        input_gain_phase_deg,
        summarise,
    )
    from ...controllers import CONTROLLERS
    from ...sim.api import prepare, simulate
    from ..figures import plot_stability_maps

    d = "figures/rigid_body"
    names = list(CONTROLLERS)
    phys_label = {("paper", "paper"): "paper model, paper allocation",
                  ("rigid-body", "paper"): "rigid body, paper allocation",
                  ("rigid-body", "decoupled"): "rigid body, decoupled allocation",
                  ("paper", "decoupled"): "paper model, decoupled allocation"}
    # Saved to data/ where plotted (Case 1 on the rigid body, the paper's comparison set);
    # the rest is one `quadadrc simulate` away.
    runs = {(c, n, k, a): ctx.result(c, n, k, a, save=(c == 1 and k == "rigid-body"
                                                          and n in CASES[1].controllers))
            for c in (1, 2, 3) for n in names for k, a in PHYSICS}
    summ = {key: summarise(r) for key, r in runs.items()}

    def settle_cell(s):
        return " / ".join(fmt(s.settling[ch]) for ch in CHANNELS)

    def status_cell(s):
        if s.converged:
            return "yes"
        if s.status != "ok":
            return f"no: {s.status} at {s.t_end:.2f} s"
        return "no: not within 2 % at the end"

    # (c, n) + k, not (c, n, *k): mypy takes the latter for the a[*b] of Python 3.11
    conv = {k: sum(summ[(c, n) + k].converged for c in (1, 2, 3) for n in names) for k in PHYSICS}
    total = 3 * len(names)
    ver = {key: r.metadata["verification"]["max_deviation"] for key, r in runs.items()
           if r.metadata.get("verification", {}).get("max_deviation") is not None}
    ver_conv = [v for key, v in ver.items() if summ[key].converged]
    ver_rest = [v for key, v in ver.items() if not summ[key].converged]
    blocks: list[Block] = [Paragraph(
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
        f"{total} (5 controllers × Cases 1-3): " + "; ".join(
            f"{phys_label[k]} {conv[k]}" for k in PHYSICS) + "."
        + (f" Each of the {len(ver)} runs that reached its end was verified against a 100x "
           f"tighter integration: largest scaled deviation {max(ver_conv):.1e} among the "
           f"{len(ver_conv)} that converged"
           + (f", {max(ver_rest):.1e} among the {len(ver_rest)} that did not (a loop that "
              "tumbles or oscillates without end amplifies the integration error)"
              if ver_rest else "") + "." if ver_conv else ""))]

    # Case-1 outputs on the rigid body, both allocations, for the paper's comparison set.
    for alloc in ("paper", "decoupled"):
        plot_outputs({LABELS[n]: runs[(1, n, "rigid-body", alloc)]
                      for n in CASES[1].controllers},
                     ctx.out.path(f"{d}/case1_rigid_{alloc}.png"),
                     f"Case Study 1 on the rigid body, {alloc} allocation")
    blocks += [Figure(f"{d}/case1_rigid_paper.png", "Case 1 on the rigid body with the paper's "
                      "allocation: outputs (solid) against the references (dashed); a run "
                      "whose pitch passes 85° ends just before (× , status singular)."),
               Figure(f"{d}/case1_rigid_decoupled.png", "Case 1 on the rigid body with the "
                      "decoupled allocation.")]
    for case in (1, 2, 3):
        rows = []
        for n in names:
            for k, a in PHYSICS:
                s = summ[(case, n, k, a)]
                rows.append([LABELS[n], phys_label[(k, a)], status_cell(s), settle_cell(s),
                             fmt(s.iae["z"]),
                             fmt(sum(s.iae[ch] for ch in CHANNELS[1:]) * 180 / math.pi)])
        blocks.append(Paragraph(f"Case Study {case} on every model and allocation (settling "
                                "times in the 2 % band, — where a channel never settles; IAE "
                                "over the run as far as it got):"))
        blocks.append(Table(["controller", "model, allocation", "converged",
                             "settling z / φ / θ / ψ [s]", "IAE z [m·s]",
                             "IAE φ + θ + ψ [deg·s]"], rows))

    # The cause: the input gain rotation at the Case-1 attitude against the phase margin.
    ph, th, ps = CASE1_ATTITUDE
    ev = input_gain_eigenvalues(ph, th)
    phase = input_gain_phase_deg(ph, th)
    pm = {ch: a["phase_margin_deg"] for ch, a in analyse("ladrc", "hover")["channels"].items()}
    pole_rows = []
    for n in names:
        for k, a in PHYSICS:
            lp = linear_model(n, "case1-final", kinematics=k, allocation=a).loop_poles()
            lead = lp.poles[np.lexsort((-np.abs(lp.poles.imag), lp.poles.real))[-1]]
            pole_rows.append([LABELS[n], phys_label[(k, a)], "yes" if lp.stable else "NO",
                              f"{lp.max_real:.3f}",
                              f"{lead.real:.3f} ± {abs(lead.imag):.3f}j"])
    blocks += [
        Paragraph("Why: with the paper's allocation the attitude channels of the rigid body see "
                  "their inputs multiplied by W(η)⁻¹ (relative to b0). At the Case-1 attitude "
                  f"(φ 45°, θ 35°) its eigenvalues are {', '.join(_cplx(v) for v in ev)}: a "
                  f"phase of {phase:.1f}°, against LADRC's phase margins at hover of "
                  + ", ".join(f"{pm[ch]:.1f}° ({ch})" for ch in CHANNELS[1:]) + ". For a pure "
                  "roll W⁻¹ rotates the pitch and yaw inputs by φ itself, so the loop is lost "
                  "once |φ| exceeds the phase margin, whatever the pitch (maps below). The "
                  "decoupled allocation makes that gain the identity. Poles of the whole "
                  "linearised loop held at the Case-1 attitude (x, y, vx, vy left out; network "
                  "weights and adapted gains set aside, their modes are neutral):"),
        Table(["controller", "model, allocation", "stable", "largest real part [1/s]",
               "dominant pole [1/s, rad/s]"], pole_rows)]

    # Stability maps over held attitudes.
    maps, map_rows = {}, []
    for n in names:
        for k, a in PHYSICS:
            cl = prepare(1, n, kinematics=k, allocation=a).closed_loop
            m = stability_map(cl, n=21)
            maps[(LABELS[n], phys_label[(k, a)])] = m
            sq = m.stable_square()
            b = boundary_along(cl)
            map_rows.append([LABELS[n], phys_label[(k, a)], f"{100 * m.stable_fraction:.1f} %",
                             "all" if sq is None else f"{math.degrees(sq):.0f}°",
                             "stable" if b is None else f"{b:.3f}"])
    plot_stability_maps(maps, ctx.out.path(f"{d}/stability_maps.png"),
                        "Largest real part of the closed-loop poles over held roll and pitch "
                        "(yaw 0, z 6 m); ★ the Case-1 attitude")
    lim = hold_lift(VehicleParams(), math.radians(60), math.radians(60))
    same = max(float(np.nanmax(np.abs(maps[(LABELS["bp-ladrc"], phys_label[k])].max_real
                                      - maps[(LABELS["ladrc"], phys_label[k])].max_real)))
               for k in PHYSICS)
    roll_only = boundary_along("ladrc", "rigid-body", "paper", direction=(math.radians(1), 0, 0),
                               s_max=80)
    blocks += [
        Figure(f"{d}/stability_maps.png", "Stability maps: each panel one controller (rows) on "
               "one model and allocation (columns), roll and pitch from −60° to 60° in 6° "
               "steps. Black: the boundary where the loop loses stability; hatched: no "
               f"equilibrium within the rotor limits (at ±60°/±60° a rotor would need "
               f"{lim:.0f} N). BP-LADRC's maps equal LADRC's (largest difference "
               f"{same:.1e} 1/s): at an equilibrium the network's weights do not act and its "
               "sensitivities add only observer poles. Along a pure roll, LADRC on the rigid "
               f"body with the paper's allocation is lost from φ = {roll_only:.2f}°."),
        Table(["controller", "model, allocation", "stable (share of admissible attitudes)",
               "stable for |φ|, |θ| ≤", "unstable from × the Case-1 angles"], map_rows)]

    # The paper's claims again, on the rigid body.
    claim_rows = []
    for case in (1, 2, 3):
        cs = CASES[case]
        verdicts = {k: claims_for_case(case, {n: runs[(case, n) + k] for n in cs.controllers})
                    for k in PHYSICS[:3]}
        for i, c in enumerate(verdicts[PHYSICS[0]]):
            claim_rows.append([str(case), c.paper] + [verdicts[k][i].verdict.upper()
                                                      for k in PHYSICS[:3]])
    counts = {k: sum(r[2 + i] == "HOLDS" for r in claim_rows) for i, k in enumerate(PHYSICS[:3])}
    blocks += [
        Paragraph("The paper's claims judged on each model (a claim about a run that did not "
                  "reach the end is not comparable). Holds: " + "; ".join(
                      f"{phys_label[k]} {counts[k]} of {len(claim_rows)}" for k in PHYSICS[:3])
                  + "."),
        Table(["case", "the paper says", "paper model", "rigid body, paper allocation",
               "rigid body, decoupled allocation"], claim_rows)]

    # Feed-forward of W' eta' and the gyroscopic term in the decoupled allocation.
    ff_rows = []
    for case in (1, 2, 3):
        for n in names:
            base = runs[(case, n, "rigid-body", "decoupled")]
            ffr = simulate(case, n, kinematics="rigid-body", allocation="decoupled",
                           allocation_feedforward=True)
            c0, c1 = cost(base), cost(ffr)
            ff_rows.append([str(case), LABELS[n], fmt(c0), fmt(c1),
                            f"{100 * (c1 / c0 - 1):+.1f} %"])
    changes = [float(r[-1].rstrip(" %")) for r in ff_rows]
    blocks += [
        Paragraph("The decoupled allocation can also feed forward W'(η) η̇ and the gyroscopic "
                  "term ω × Iω from the observers' rate estimates (`allocation_feedforward="
                  "True`). Summed ITAE / |step| over the channels (the tuning cost), rigid body, "
                  f"without and with it: the change ranges from {min(changes):+.1f} % to "
                  f"{max(changes):+.1f} %. The observers already estimate these terms as part "
                  "of the total disturbance, so the default leaves them out "
                  "(docs/controllers.md)."),
        Table(["case", "controller", "cost without", "cost with", "change"], ff_rows)]
    return Section("The paper's model and the rigid body", blocks)


def _cplx(v: complex) -> str:
    if abs(v.imag) < 1e-12:
        return f"{v.real:.3f}"
    return f"{v.real:.3f} {'+' if v.imag > 0 else '−'} {abs(v.imag):.3f}j"
