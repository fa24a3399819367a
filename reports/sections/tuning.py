"""The tuning rule every controller shares, and the adaptive-rate grid search."""

from __future__ import annotations

import json
from importlib import resources

from ...analysis.studies.claims import LABELS
from ...analysis.studies.rate_search import MASS_TOLERANCE, cost
from ...controllers import default_params
from ...controllers.aladrc import ERROR_SCALES
from ...model.dynamics import CHANNELS
from ...model.params import VehicleParams
from ..builder import ReportContext
from ..document import Block, Finding, Paragraph, Section, Table, fmt

__all__ = ['section_tuning']


def _tuning_file() -> dict | None:
    try:
        text = resources.files("quadadrc.reports").joinpath("data/adaptive_rates.json").read_text()
    except (FileNotFoundError, ModuleNotFoundError):
        return None
    return json.loads(text)


def section_tuning(ctx: ReportContext) -> Section:
    v = VehicleParams()
    base = default_params("ladrc").resolved(v)
    rows = [[ch, fmt(base_t.w0), fmt(base_t.wc), fmt(base_t.b0), fmt(base_t.kp), fmt(base_t.kd)]
            for ch, base_t in ((ch, getattr(base, ch)) for ch in CHANNELS)]
    p = default_params("bp-aladrc")
    ds = default_params("dsadrc")
    blocks: list[Block] = [
        Paragraph("One rule for every controller: the same observer bandwidth ω0 and controller "
                  "bandwidth ωc per channel (ω0 = 5 ωc), the same input-gain estimates b0, the "
                  "same rotor lift limits (0 to 60 N) and the same allocation and tilt "
                  "compensation. LADRC uses kp = ωc², kd = 2ωc; DSADRC uses c1 = c2 = ωc; the "
                  "adaptive laws of BP-ALADRC start at LADRC's gains (ξ = μ = ωc makes them the "
                  "ideal gains of Eq. 46)."),
        Table(["channel", "ω0 [rad/s]", "ωc [rad/s]", "b0", "kp", "kd"], rows),
        Table(["parameter", "value", "unit", "used by"], [
            ["DSADRC filter time constant τ", f"{ds.filter_tau:g}", "s", "dsadrc"],
            ["BP network", "3-6-3, tansig, hidden weights N(0, 1/3) from the seed, output "
                           "weights 0", "", "bp-*"],
            ["BP learning rate η", f"{p.bp_learning_rate:g}", "1/s", "bp-*"],
            ["BP gain range δ (β in β0·[1-δ, 1+δ])", f"{p.bp_gain_range:g}", "", "bp-*"],
            ["BP regularisation λ", f"{p.bp_regularization:g}", "", "bp-*"],
            ["PD adaptation rate γ", f"{p.pd_rate:g}", "1/s", "bp-aladrc*"],
            ["PD gains' lower bound", f"{p.pd_lower:g}", "× nominal", "bp-aladrc*"],
            ["PD gains' upper bound", f"{p.pd_upper:g}", "× nominal", "bp-aladrc*"],
            ["mass adaptation rate γm", f"{p.mass_rate:g}", "1/s", "bp-aladrc"],
            ["mass estimate's lower bound", f"{v.vehicle_mass:g}", "kg", "bp-aladrc"],
            ["mass estimate's upper bound", f"{v.vehicle_mass + v.max_load:g}", "kg",
             "bp-aladrc"],
        ]),
        Table(["channel", "error scale e [m or rad]", "e' [m/s or rad/s]",
               "innovation [m or rad]"],
              [[ch, f"{a:g}", f"{b:g}", f"{c:g}"] for ch, (a, b, c) in ERROR_SCALES.items()],
              caption="The BP networks' input scales (bp-*): each input is divided by its "
                      "scale."),
    ]
    tune = _tuning_file()
    findings: list[Finding] = []
    if tune:
        best = tune["best"]
        best_rows = sorted(tune["rows"], key=lambda r: r["cost"])[:10]
        blocks.append(Paragraph(
            "The paper gives no adaptation rates. They were chosen by a grid search "
            "(`python -m quadadrc.analysis.studies.rate_search`, "
            f"{len(tune['rows'])} combinations of "
            + ", ".join(f"{k} ∈ {{{', '.join(f'{x:g}' for x in v)}}}"
                        for k, v in tune["grid"].items())
            + f"; rule: {tune['rule']}). Best admissible point: η = {best['bp_learning_rate']:g}, "
            f"γ = {best['pd_rate']:g}, γm = {best['mass_rate']:g} (cost {best['cost']:.3f})."))
        if best["bp_learning_rate"] == 0.0:
            findings.append(Finding(
                f"The BP network does not measurably help: of {len(tune['rows'])} "
                "combinations of adaptation rates, the best cost has the network switched off "
                "(η = 0); the defaults keep it on at the best non-zero rate.", rank=80))
            alt = min((r for r in tune["rows"] if r["bp_learning_rate"] > 0
                       and r.get("mass_error_case3", 0) <= MASS_TOLERANCE), key=lambda r: r["cost"])
            blocks.append(Paragraph(
                "Finding: the best admissible cost has the network switched off (η = 0). The "
                "defaults keep it on at the best non-zero rate, η = "
                f"{alt['bp_learning_rate']:g} (cost {alt['cost']:.3f}, "
                f"{100 * (alt['cost'] / best['cost'] - 1):.2f} % worse), since a network that "
                "never learns is not the paper's method: the BP retuning of the LESO gains does "
                "not measurably improve tracking in these cases."))
        totals = {n: sum(cost(ctx.result(c, n)) for c in (1, 2, 3))
                  for n in ("ladrc", "dsadrc", "bp-ladrc", "bp-aladrc")}
        blocks.append(Paragraph(
            "The same cost for every controller with its defaults, summed over Cases 1-3 (each "
            "run on all three cases for this comparison): " + ", ".join(
                f"{LABELS[n]} {v:.3f}" for n, v in totals.items()) + "."))
        blocks.append(Paragraph("The ten lowest costs on the grid (a row is admissible when its "
                                "Case-3 mass estimate ends within 1 % of the true mass):"))
        blocks.append(Table(
            ["η", "γ", "γm", "cost Case 1", "cost Case 2", "cost Case 3", "total",
             "Case-3 mass error [%]", "admissible"],
            [[fmt(r["bp_learning_rate"]), fmt(r["pd_rate"]), fmt(r["mass_rate"]),
              fmt(r["cost_case1"]), fmt(r["cost_case2"]), fmt(r["cost_case3"]), fmt(r["cost"]),
              f"{100 * r.get('mass_error_case3', 0):.2f}",
              "yes" if r.get("mass_error_case3", 0) <= MASS_TOLERANCE else "no"]
             for r in best_rows]))
    return Section("Controller tuning", blocks, findings=tuple(findings))
