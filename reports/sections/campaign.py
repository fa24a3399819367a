"""A robustness campaign over the load and the observer bandwidth."""

from __future__ import annotations

import math
from importlib import resources as _res

from ...sim.campaign import load_campaign, read_rows, run_campaign, summary
from ..builder import ReportContext
from ..document import Figure, Paragraph, Section, Table, fmt
from ..figures import plot_robustness

__all__ = ['section_campaign']


def section_campaign(ctx: ReportContext) -> Section:
    f = _res.files("quadadrc.reports").joinpath("data/campaign_demo.toml")
    # load_campaign opens a file by its path: as_file gives one (from a zip, a temporary copy)
    with _res.as_file(f) as demo:
        c = load_campaign(demo)
    path = ctx.out.path(f"data/campaign/{c.name}.jsonl")
    if path.exists():
        path.unlink()          # the report reruns its own campaign from scratch
    info = run_campaign(c, path, workers=1, progress=False)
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
    rows_t = [[k, str(v["n"]), fmt(v["mean"]), fmt(v["std"]), fmt(v["min"]), fmt(v["max"])]
              for k, v in s["metrics"].items()]
    return Section("Campaign: robustness over load and observer bandwidth", [
        Paragraph(f"`quadadrc campaign` runs a TOML-described set of scenarios on local cores or "
                  f"on a Dask cluster and appends one row per scenario as it finishes (a rerun "
                  f"resumes). This report runs `reports/data/campaign_demo.toml`: "
                  f"{info['scenarios']} scenarios (load on board × observer-bandwidth scale, the "
                  f"load's centroid height drawn uniformly in [−0.3, 0] m), {s['ok']} ok, "
                  f"{len(s['failed'])} failed. Rows: `data/campaign/{c.name}.jsonl`."),
        Figure(f"{d}/robustness.png", "Mean metrics over the grid: load mass on board [kg] "
               "against the scale of every channel's ω0 (controller tuned for 3 kg, scale 1)."),
        Table(["metric (SI, rad)", "n", "mean", "std", "min", "max"], rows_t),
    ])
