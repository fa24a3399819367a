"""`quadadrc campaign`: a grid or Monte-Carlo campaign from a TOML file."""

from __future__ import annotations

import json
from pathlib import Path

from ..validation import InputError
from ._common import (
    _add_imports,
    _add_tuning,
    _out,
    _ranged,
)


def add_parser(sub) -> None:
    cp = sub.add_parser("campaign", help="run a Monte-Carlo / grid campaign from a TOML file")
    cp.add_argument("file", help="campaign TOML (docs/campaigns.md)")
    cp.add_argument("--out", type=_out, required=True,
                    help="output folder (results are appended there)")
    cp.add_argument("--workers", type=_ranged("--workers", "workers"), default=None,
                    help="local processes (default: cores)")
    cp.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://host:port")
    cp.add_argument("--limit", type=_ranged("--limit", "limit"), default=None,
                    help="stop after this many new rows")
    cp.add_argument("--vehicle", default=None, metavar="FILE",
                    help="a vehicle file for every scenario (instead of the campaign file's "
                         "fixed.vehicle)")
    cp.add_argument("--allow-imports", action="store_true",
                    help="run the Python files the campaign file's import = [...] names (they "
                         "are code that runs with your rights: only for a file you trust); "
                         "without it such a file is refused")
    cp.add_argument("--restart", action="store_true",
                    help="the results file holds another specification under this name: "
                         "move it aside (NAME.jsonl.TIMESTAMP) and start over")
    _add_tuning(cp)
    _add_imports(cp)


def run(a) -> int:
    from dataclasses import replace as _replace

    from ..analysis.studies.campaign import load_campaign, read_rows, run_campaign, summary
    from ..outdir import OutputDir
    c = load_campaign(a.file, allow_imports=a.allow_imports)
    if a.tuning is not None:
        from ..controllers.tuning_file import load_tuning
        load_tuning(a.tuning)                       # checked now, read again by each worker
        c = _replace(c, fixed=c.fixed | {"tuning": str(Path(a.tuning).resolve())})
    if a.vehicle_params is not None:
        if "vehicle" in c.fixed:
            raise InputError("--vehicle and the campaign file's fixed.vehicle both give the "
                             "vehicle; give one")
        c = _replace(c, fixed=c.fixed | {"vehicle": a.vehicle_params})
    out = OutputDir(a.out, force_option=None)
    res_rel, sum_rel = f"{c.name}.jsonl", f"{c.name}_summary.json"
    for rel in (res_rel, sum_rel):
        out.check(rel)
    res_path = out.path(res_rel)
    info = run_campaign(c, res_path, workers=a.workers, scheduler=a.scheduler, limit=a.limit,
                        restart=a.restart)
    if info.get("moved"):
        out.record(Path(info["moved"]).name)
    rows = read_rows(res_path)
    s = summary(rows)
    out.write_text(sum_rel, json.dumps(s, indent=2))
    print(f"campaign {c.name}: {info['scenarios']} scenarios, {info['skipped']} already done, "
          f"{info['ran']} run now; {s['ok']} ok, {len(s['failed'])} failed; rows in {res_path}")
    if info.get("moved"):
        print(f"moved the rows of the earlier specification to {info['moved']}")
    for k in ("z.settling_time", "phi.overshoot"):
        if k in s["metrics"]:
            m = s["metrics"][k]
            print(f"  {k}: mean {m['mean']:.3f}, std {m['std']:.3f}, min {m['min']:.3f}, "
                  f"max {m['max']:.3f} (n = {m['n']})")
    return 0
