"""The report's build order: the sections of ``BUILT_LAST`` (the time-optimal bounds and the
sections that read them) are built after the rest while a background process prefetches the
solves, and the report keeps its own order all the same (fake sections: no analysis runs)."""

from __future__ import annotations

from quadadrc.reports import builder
from quadadrc.reports import sections as S
from quadadrc.reports.document import Finding, Paragraph, Section


class _FakeProcess:
    def __init__(self):
        self.terminated = self.joined = False

    def terminate(self):
        self.terminated = True

    def join(self):
        self.joined = True


def test_physics_is_built_last_and_prefetched_but_shown_in_order(tmp_path, monkeypatch):
    built, procs = [], []

    def fake(sid, title):
        def f(ctx):
            built.append(sid)
            return Section(title, [Paragraph(f"{title} text")],
                           findings=(Finding(f"{title} finding", rank=len(built)),))
        return f
    ids = dict(S.SECTION_IDS)
    ids["physics"] = fake("physics", "What the physics allows")
    ids["linear"] = fake("linear", "Linear analysis at hover")
    monkeypatch.setattr(S, "SECTION_IDS", ids)
    monkeypatch.setattr(S, "prefetch", lambda case=1: procs.append(_FakeProcess()) or procs[-1])
    out = builder.build_report(tmp_path / "r", sections=["physics", "linear"])
    assert built == ["linear", "physics"]                 # built: the rest first
    assert out["sections"] == ["What the physics allows", "Linear analysis at hover"]
    md = out["markdown"].read_text()
    assert md.index("## What the physics allows") < md.index("## Linear analysis at hover")
    assert len(procs) == 1 and procs[0].terminated and procs[0].joined
    # the first screen lists the findings by rank (here: the build order)
    assert md.index("Linear analysis at hover finding") < md.index("What the physics allows "
                                                                   "finding")


def test_no_prefetch_when_physics_is_built_first(tmp_path, monkeypatch):
    procs = []
    ids = dict(S.SECTION_IDS)
    ids["physics"] = lambda ctx: Section("What the physics allows", [Paragraph("x")])
    monkeypatch.setattr(S, "SECTION_IDS", ids)
    monkeypatch.setattr(S, "prefetch", lambda case=1: procs.append(1))
    builder.build_report(tmp_path / "r", sections=["physics"])
    assert procs == []


def test_the_verdict_box_counts_badges_and_links_each_finding():
    from quadadrc.reports.document import (
        VERDICTS,
        Table,
        Verdict,
        to_html,
        verdict_html,
        verdict_markdown,
    )
    secs = [Section("Case Study 1", [Table(["claim", "verdict"], [["a", "HOLDS"],
                                                                  ["b", "does not hold"]])],
                    findings=(Finding("second", rank=20), Finding("first", rank=10))),
            Section("The paper's claims: summary", [Paragraph("x")])]
    v = Verdict({"holds": 1, "does not hold": 2, "not comparable": 0},
                "The paper's claims: summary")
    box = verdict_html(v, secs)
    assert v.total == 3 and "Of the paper's 3 claims" in box
    assert [b for b in VERDICTS if f'data-verdict="{b}"' in box] == list(VERDICTS)
    assert box.index("first") < box.index("second")
    assert box.count('href="#case-study-1"') == 2
    assert 'href="#the-paper-s-claims-summary"' in box
    md = verdict_markdown(v, secs)
    assert "**1 holds**, **2 do not hold**, **0 not comparable**" in md
    page = to_html(secs)
    assert page.count('class="badge"') == 2          # both verdict cells, whatever the case


def test_a_rebuild_removes_the_plain_csv_an_earlier_report_wrote(tmp_path):
    import json

    from quadadrc.outdir import MANIFEST, OutputDir
    root = tmp_path / "r"
    (root / "data" / "case1").mkdir(parents=True)
    old = root / "data" / "case1" / "ladrc.csv"
    old.write_text("t,z\n0,0\n")
    mine = root / "data" / "case1" / "mine.csv"            # not quadadrc's: stays
    mine.write_text("user data\n")
    (root / MANIFEST).write_text(json.dumps({"generator": "quadadrc",
                                             "files": ["data/case1/ladrc.csv"]}))
    ctx = builder.ReportContext(out=OutputDir(root, force=True))
    ctx.result(1, "ladrc")
    assert (root / "data" / "case1" / "ladrc.csv.gz").is_file()
    assert not old.exists() and mine.read_text() == "user data\n"
