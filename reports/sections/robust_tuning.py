"""Robust tuning of the altitude loop over the load range and the release, with exact
gradients through CVODES, against the default tuning and a grid search of the same budget."""

from __future__ import annotations

import json

from ...analysis.robust_tuning import BOX, LIFT_TOLERANCE
from ...analysis.studies.tool_checks import robust_tuning_check
from ..builder import ReportContext
from ..document import Figure, Paragraph, Section, Table, fmt
from ..figures import plot_channel_runs
from ._common import progress_bars

__all__ = ["section_robust_tuning"]


def section_robust_tuning(ctx: ReportContext) -> Section:
    check = robust_tuning_check(progress=progress_bars("robust-tuning"))
    prob, r = check.problem, check.solver
    opt, dflt, grid, short = check.optimum, check.default, check.grid, check.short_loads
    runs, runs_r = check.step_runs, check.release_runs
    ctx.out.write_text("data/robust_tuning/result.json", json.dumps(
        {"default": dflt.as_dict(), "gradient": opt.as_dict(), "grid": grid.as_dict(),
         "solver": {k: r[k] for k in ("status", "iterations", "calls")},
         "pm_target_deg": prob.pm_target, "loads_kg": list(prob.loads), "box": BOX}, indent=2))
    rows = [[x.label, fmt(x.w0), fmt(x.wc), fmt(x.b0), fmt(x.itae),
             fmt(x.min_phase_margin_deg), "yes" if x.feasible else "no",
             str(x.evaluations), fmt(x.seconds)] for x in (dflt, grid, opt)]
    scen = list(opt.itae_by_scenario)
    rows_s = [[s, fmt(dflt.itae_by_scenario[s]), fmt(grid.itae_by_scenario.get(s)),
               fmt(opt.itae_by_scenario[s])] for s in scen]
    d = "figures/robust_tuning"
    plot_channel_runs({f"0.5 m step, {max(prob.loads):g} kg on board": runs,
                       "release 3 -> 0.5 kg (2-8 s), constant reference": runs_r}, "z",
                      ctx.out.path(f"{d}/altitude.png"),
                      "Altitude with the default and the robust tuning (controller's mass 8 kg)")
    return Section("Robust tuning over the load range", [
        Paragraph(
            "`quadadrc tune --robust` (`analysis/robust_tuning.py`) tunes the altitude loop's "
            "ω0 and ωc (b0 stays at the take-off mass's value, and the controller's mass at "
            "8 kg whatever the load) to minimise the summed ITAE of "
            f"{len(scen)} hover scenarios: a 0.5 m step with "
            + ", ".join(f"{m:g}" for m in prob.loads) + " kg on board, and the Case-3 release at "
            f"constant reference; subject to a phase margin of at least {prob.pm_target:g}° at "
            "every load, imposed as |1 + L(jω)| ≥ 2 sin(PM/2) over a frequency grid (a "
            "sufficient condition that also bounds the sensitivity peak), and the commanded "
            f"lifts within their limits (squared excess at most {LIFT_TOLERANCE:g} N²·s). Each "
            "scenario is a CasADi integrator of the same closed-loop graph with the two "
            "bandwidths as symbols; IPOPT gets exact gradients through CVODES (forward "
            "sensitivities; tested against central differences) and a limited-memory Hessian. "
            f"Search box ω0 ∈ [{BOX[0][0]:g}, {BOX[1][0]:g}], ωc ∈ [{BOX[0][1]:g}, "
            f"{BOX[1][1]:g}] rad/s (the model has no sensor noise, which is what limits ω0 in "
            "practice)."),
        Table(["tuning", "ω0 [rad/s]", "ωc [rad/s]", "b0", "summed ITAE [m·s²]",
               "smallest PM over loads [deg]", "meets the constraints",
               "cost evaluations", "time [s]"], rows),
        Paragraph(
            f"IPOPT ({r['status']}, {r['iterations']} iterations, {r['calls']['f']} cost and "
            f"{r['calls']['grad_f']} gradient evaluations) reaches a summed ITAE of "
            f"{opt.itae:.3g} at ω0 = {opt.w0:.3g}, ωc = {opt.wc:.3g} rad/s; the best of a grid "
            f"search spending the same {grid.evaluations} cost evaluations on points that meet "
            f"the margin constraint reaches {grid.itae:.3g}; the default tuning has "
            f"{dflt.itae:.3g} and "
            + ("meets" if dflt.feasible else "does not meet") + " the constraint (its smallest "
            f"phase margin is {dflt.min_phase_margin_deg:.1f}°; "
            + (f"its loop enters the circle at {', '.join(f'{m:g}' for m in short)} kg"
               if short else "its loop stays outside the circle at every load")
            + "). A gradient evaluation integrates "
            "the sensitivities too, so the times differ more than the counts."),
        Table(["scenario", "ITAE default [m·s²]", "ITAE grid [m·s²]",
               "ITAE gradient [m·s²]"], rows_s),
        Figure(f"{d}/altitude.png", "The heaviest load's altitude step and the release in "
               "hover, default and robust tuning."),
    ])
