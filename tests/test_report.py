"""The full report, as `make report` builds it (`quadadrc report --out DIR`), built once per
test session in the background (tests/conftest.py: `full_report`)."""

from __future__ import annotations

import re

from quadadrc.reports.document import RESOLUTION


def test_report(full_report):
    html = (full_report / "index.html").read_text()
    md = (full_report / "report.md").read_text()
    for fig in ("outputs", "errors", "lifts"):
        png = full_report / "figures" / "case1" / f"{fig}.png"
        assert png.stat().st_size > 10_000
        # the page shows the SVG written beside the PNG; the Markdown links the PNG
        assert (full_report / "figures" / "case1" / f"{fig}.svg").stat().st_size > 10_000
        assert f"figures/case1/{fig}.svg" in html and f"figures/case1/{fig}.png" in md
    assert "settling time" in md and "Case Study 1" in html
    assert (full_report / "data" / "case1" / "ladrc.csv.gz").exists()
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


def _tables(md: str):
    """(section title, header cells, body rows) of every Markdown table of the report."""
    section, lines = "", md.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("## "):
            section = lines[i][3:]
        if lines[i].startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            j = i + 2
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            split = [[c.strip() for c in ln.strip().strip("|").split("|")]
                     for ln in [lines[i], *lines[i + 2:j]]]
            yield section, split[0], split[1:]
            i = j
        else:
            i += 1


# a column's unit (in its header) -> the resolution below which a value is noise, printed 0
_RES = {"[deg]": RESOLUTION["deg"], "[m]": RESOLUTION["m"], "[cm]": 100 * RESOLUTION["m"],
        "[m·s]": RESOLUTION["m"], "[deg·s]": RESOLUTION["deg"]}


def test_report_tables_one_quantity_per_cell_and_no_noise(full_report):
    md = (full_report / "report.md").read_text()
    tables = list(_tables(md))
    assert len(tables) > 30
    for section, header, rows in tables:
        for r in rows:
            # a cell '|' would split a row: every row has the header's cells (valid Markdown)
            assert len(r) == len(header), (section, header, r)
            for c in r:
                # several quantities in one cell ('2.112 / 1.676 / 1.963 / 2.119',
                # '1.655 s / 1.45', '[0.167, 5.125]') are columns now
                assert not re.fullmatch(r"[-\d.e+—]+( s)?( / [-\d.e+—]+)+", c), (section, c)
                assert not re.fullmatch(r"\[[-\d.e+—]+, [-\d.e+—]+\]", c), (section, c)
        for j, h in enumerate(header):
            res = next((v for unit, v in _RES.items() if h.endswith(unit)), None)
            if res is None:
                continue
            for r in rows:
                try:
                    v = float(r[j])
                except ValueError:
                    continue
                assert v == 0 or abs(v) >= res, (section, h, r[j])    # noise prints as 0
    # the tables that print noise as 0 say so in their caption
    dist = md.split("## Beyond the paper's disturbances", 1)[1].split("\n## ", 1)[0]
    assert "1e-6 deg" in dist and "print as 0 (numerical noise" in dist
    case1 = md.split("## Case Study 1", 1)[1].split("\n## ", 1)[0]
    assert "Steady-state errors below 1e-9 m print as 0" in case1
    assert "| controller | channel | rise 10-90 % [s] | settling 2 % [s] | overshoot [%] | " \
           "steady-state error [deg] | IAE [deg·s] |" in case1
    rigid = md.split("## The paper's model and the rigid body", 1)[1].split("\n## ", 1)[0]
    assert "| settling z [s] | settling φ [s] | settling θ [s] | settling ψ [s] |" in rigid
