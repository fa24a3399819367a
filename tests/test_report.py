"""The full report, as `make report` builds it (`quadadrc report --out DIR`), built once per
test session in the background (tests/conftest.py: `full_report`)."""

from __future__ import annotations

import re


def test_report(full_report):
    html = (full_report / "index.html").read_text()
    md = (full_report / "report.md").read_text()
    for fig in ("outputs", "errors", "lifts"):
        png = full_report / "figures" / "case1" / f"{fig}.png"
        assert png.stat().st_size > 10_000
        assert f"figures/case1/{fig}.png" in html and f"figures/case1/{fig}.png" in md
    assert "settling time" in md and "Case Study 1" in html
    assert (full_report / "data" / "case1" / "ladrc.csv").exists()
    # every section of the report, and the claims' verdicts counted
    from quadadrc.reports.sections import SECTION_IDS
    assert md.count("\n## ") >= len(SECTION_IDS)
    m = re.search(r"(\d+) claims checked: (\d+) hold, (\d+) do not hold, (\d+) are not "
                  r"comparable", md)
    assert m and int(m[1]) == int(m[2]) + int(m[3]) + int(m[4]) > 0
    # What the physics allows: the bounds stated, the paper's times judged against them in the
    # section and in the claims' summary alike, the figure drawn
    phys = md.split("## What the physics allows", 1)[1].split("\n## ", 1)[0]
    assert (full_report / "figures" / "physics" / "case1_time_optimal.png").stat().st_size \
        > 10_000
    row = re.search(r"\| altitude z alone \| paper \| ([\d.]+) \| ([\d.]+) \|", phys)
    assert row and 1.0 < float(row[2]) < float(row[1])      # the bound: settling before rest
    verdicts = dict(re.findall(r"\| (BP-ALADRC|DSADRC|LADRC) \| [\d.]+ \| [\d.]+ \| [^|]+ \| "
                               r"[^|]+ \| (DOES NOT HOLD|NOT COMPARABLE) \|", phys))
    assert set(verdicts) == {"BP-ALADRC", "DSADRC", "LADRC"}
    summary = md.split("## The paper's claims: summary", 1)[1]
    for name, claimed in (("BP-ALADRC", "1 s"), ("DSADRC", "1.2 s")):
        line = next(ln for ln in summary.splitlines() if f"{name} ... reach" in ln
                    and claimed in ln)
        assert verdicts[name] in line
    assert "## Calibration to the paper's times" in md
