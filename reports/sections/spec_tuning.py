"""Tuning from specifications: settling time and phase margin to w0, wc, b0, checked on the
linear model and in simulation, beside the default tuning."""

from __future__ import annotations

import json

from ...analysis.studies.tool_checks import SPECS, spec_tuning_check
from ...model.dynamics import CHANNELS
from ..builder import ReportContext
from ..document import Figure, Paragraph, Section, Table, fmt
from ..figures import CHANNEL_LABELS, plot_outputs
from ._common import progress_bars

__all__ = ["section_spec_tuning", "SPECS"]


def section_spec_tuning(ctx: ReportContext) -> Section:
    check = spec_tuning_check(SPECS, progress=progress_bars("spec-tuning"))
    res, base, base_ts, runs = check.result, check.default, check.default_settling, check.runs
    ctx.out.write_text("data/spec_tuning/tuning.json", json.dumps(res.as_dict(), indent=2))
    rows, rows_d = [], []
    for ch in CHANNELS:
        dsg = res.channels[ch]
        sp_ = SPECS[ch]
        rows.append([CHANNEL_LABELS[ch][0], fmt(sp_["settling_time"]),
                     fmt(sp_["phase_margin_deg"]), fmt(dsg.w0), fmt(dsg.wc), fmt(dsg.b0),
                     fmt(dsg.phase_margin_deg), fmt(res.linear_pm_deg[ch]),
                     fmt(res.simulated_settling[ch])])
        rows_d.append([CHANNEL_LABELS[ch][0], fmt(base[ch].w0), fmt(base[ch].wc),
                       fmt(base[ch].phase_margin_deg), fmt(base_ts[ch])])
    worst_pm, worst_ts = check.worst_pm_error_deg, check.worst_settling_error
    d = "figures/spec_tuning"
    plot_outputs(runs, ctx.out.path(f"{d}/steps.png"),
                 "LADRC in hover: 0.5 m and 5° steps, default and tuned")
    return Section("Tuning from specifications", [
        Paragraph(
            "`quadadrc tune --settling-time-z 2.5 --settling-time 1.2 ... --phase-margin-deg "
            "50 --json > tuning.json` turns a 2 % settling time (or a bandwidth) and a phase "
            "margin per channel into ω0, ωc and b0 (`analysis/spec_tuning.py`): the closed-form "
            "LADRC loop of `analysis/ladrc_sympy.py` on each channel's plant b/(s(s + a)) as "
            "linearised at hover; the ratio ω0/ωc is chosen for the margin (with b0 = b), or, "
            "with `--ratio`, b0 is. The file is accepted by `simulate`, `linearize`, "
            "`lyapunov`, `campaign` and `codegen` (`--tuning FILE`; `tuning=` in the API). "
            "Each design is checked twice, by paths the design does not use: the phase margin "
            "of the full linearised loop (every channel closed) and the settling time of a "
            "simulated hover step (0.5 m, 5°). Here the largest phase-margin error is "
            f"{worst_pm:.2g}° and the largest settling-time error {100 * worst_ts:.2g} %."),
        Table(["channel", "Ts target [s]", "PM target [deg]", "ω0 [rad/s]", "ωc [rad/s]",
               "b0", "PM design [deg]", "PM linear [deg]", "Ts simulated [s]"], rows,
              caption="Tuned from the specifications: the design, and its checks on the full "
                      "linearised loop (PM linear) and in simulation (Ts simulated)."),
        Table(["channel", "default ω0 [rad/s]", "default ωc [rad/s]", "PM linear [deg]",
               "Ts simulated [s]"], rows_d,
              caption="The default tuning, checked the same way."),
        Figure(f"{d}/steps.png", "Hover steps with the default and the specified tuning "
               "(tuning: data/spec_tuning/tuning.json)."),
    ])
