"""A robustness campaign over the load and the observer bandwidth."""

from __future__ import annotations

import math
import sys
from importlib import resources as _res

from ...analysis.studies.campaign import load_campaign, read_rows, run_campaign, summary
from ..builder import ReportContext
from ..document import Figure, Paragraph, Section, Table, fmt
from ..figures import CHANNEL_LABELS, plot_robustness

__all__ = ['section_campaign']

# metric -> (its name in the table, its unit); the IAE's unit is the channel's times s
_METRICS = {"overshoot": ("overshoot", "%"), "settling_time": ("settling time (2 %)", "s"),
            "iae": ("IAE", "")}


def section_campaign(ctx: ReportContext) -> Section:
    f = _res.files("quadadrc.reports").joinpath("data/campaign_demo.toml")
    # load_campaign opens a file by its path: as_file gives one (from a zip, a temporary copy)
    with _res.as_file(f) as demo:
        c = load_campaign(demo)
    path = ctx.out.path(f"data/campaign/{c.name}.jsonl")
    if path.exists():
        path.unlink()          # the report reruns its own campaign from scratch
    # its bar on stderr when that is a terminal (one line, as the sections' own bars)
    info = run_campaign(c, path, workers=1, progress=sys.stderr.isatty())
    rows = read_rows(path)
    s = summary(rows)
    d = "figures/campaign"
    plot_robustness(rows, "load_mass", "w0_scale",
                    {"roll overshoot": ("phi", "overshoot", 1.0, "%"),
                     "altitude settling time": ("z", "settling_time", 1.0, "s"),
                     "roll IAE": ("phi", "iae", 180 / math.pi, "deg·s")},
                    ctx.out.path(f"{d}/robustness.png"),
                    f"Campaign {c.name}: LADRC, Case 1, mean over the draws",
                    xlabel="load mass on board [kg]", ylabel="ω0 scale (every channel) [-]")
    rows_t = []
    for k, v in s["metrics"].items():
        ch, metric = k.split(".", 1)
        label, unit = _METRICS.get(metric, (metric, ""))
        if metric == "iae":
            unit = "m·s" if ch == "z" else "rad·s"
        rows_t.append([CHANNEL_LABELS[ch][0] if ch in CHANNEL_LABELS else ch, label, unit,
                       str(v["n"]), fmt(v["mean"]), fmt(v["std"]), fmt(v["min"]),
                       fmt(v["max"])])
    return Section("Campaign: robustness over load and observer bandwidth", [
        Paragraph(f"`quadadrc campaign` runs a TOML-described set of scenarios on local cores or "
                  f"on a Dask cluster and appends one row per scenario as it finishes (a rerun "
                  f"resumes). This report runs `reports/data/campaign_demo.toml`: "
                  f"{info['scenarios']} scenarios (load on board × observer-bandwidth scale, the "
                  f"load's centroid height drawn uniformly in [−0.3, 0] m), {s['ok']} ok, "
                  f"{len(s['failed'])} failed. Rows: `data/campaign/{c.name}.jsonl`."),
        Figure(f"{d}/robustness.png", "Mean metrics over the grid: load mass on board [kg] "
               "against the scale of every channel's ω0 (controller tuned for 3 kg, scale 1)."),
        Table(["channel", "metric", "unit", "n", "mean", "std", "min", "max"], rows_t,
              caption="Over the scenarios that ran ok (n)."),
    ])
