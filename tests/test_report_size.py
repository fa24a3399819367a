"""The full report's folder (tests/conftest.py: `full_report`, built once in the background) is
small enough to share (issue 24): at most 20 MB in all, its runs' data gzip-compressed and
loadable with the same checks as a CSV."""

from __future__ import annotations

import json

from quadadrc.sim.result import SimResult

MAX_REPORT_BYTES = 20_000_000       # 20 MB, every file of the folder (figures, data, pages)


def test_report_folder_is_at_most_20_mb(full_report):
    files = [p for p in full_report.rglob("*") if p.is_file()]
    sizes = {p.relative_to(full_report).as_posix(): p.stat().st_size for p in files}
    total = sum(sizes.values())
    by_folder: dict[str, int] = {}
    for rel, n in sizes.items():
        top = rel.split("/", 1)[0] if "/" in rel else "(pages)"
        by_folder[top] = by_folder.get(top, 0) + n
    biggest = sorted(sizes.items(), key=lambda kv: -kv[1])[:8]
    assert total <= MAX_REPORT_BYTES, (
        f"the report is {total / 1e6:.1f} MB, more than {MAX_REPORT_BYTES / 1e6:g} MB: "
        + ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in sorted(by_folder.items()))
        + "; biggest: " + ", ".join(f"{k} {v / 1e6:.2f} MB" for k, v in biggest))
    # the runs are saved compressed, none as plain CSV, and each loads, checked
    data = full_report / "data"
    assert not list(data.rglob("*.csv"))
    runs = sorted(data.rglob("*.csv.gz"))
    assert runs and (data / "case1" / "ladrc.csv.gz") in runs
    r = SimResult.load(data / "case1" / "ladrc.csv.gz")
    assert r.ok and {"t", "z", "z_ref", "L1", "total_mass"} <= set(r.columns)
    meta = json.loads((data / "case1" / "ladrc.json").read_text())
    assert meta["csv"]["compression"] == "gzip" and "z1_z" in meta["csv"]["omitted"]
