"""quadadrc.compare: a case's controllers side by side and the paper's claims graded on them,
the library behind `quadadrc simulate --controller all` (comparison.json / comparison.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import quadadrc
from quadadrc.analysis.studies.claims import claims_for_case
from quadadrc.analysis.studies.comparison import compare
from quadadrc.reports.sections import comparison_markdown

ROOT = Path(__file__).resolve().parent.parent


def test_claims_are_those_of_single_runs_and_metrics_are_si():
    c = compare(3, t_final=4.0)
    assert list(c.results) == ["bp-aladrc", "bp-aladrc-nomass"] and c.graded
    alone = {n: quadadrc.simulate(3, n, t_final=4.0) for n in c.results}
    assert [x.as_dict() for x in c.claims] == [x.as_dict() for x in claims_for_case(3, alone)]
    for n, r in alone.items():
        assert c.metrics[n]["phi"]["iae"] == r.metrics["phi"]["iae"]      # rad s, unconverted
        assert c.metrics[n]["run"]["t_final"] == 4.0
    d = json.loads(json.dumps(c.as_dict()))
    assert d["case"] == 3 and len(d["claims"]) == len(c.claims) > 0
    tally = {v: sum(x.verdict == v for x in c.claims) for v in {x.verdict for x in c.claims}}
    assert all(f"{n} {v}" in repr(c) for v, n in tally.items())
    md = comparison_markdown(c)
    assert md.startswith("# Case Study 3: comparison") and "deg·s" in md


def test_on_a_user_s_vehicle_the_claims_are_not_graded():
    c = compare(1, ["ladrc"], t_final=1.0, vehicle=ROOT / "examples" / "light_quad.toml")
    assert not c.graded and c.claims == () and c.vehicle_file.endswith("light_quad.toml")
    assert "not graded on this one" in comparison_markdown(c)
    assert "not graded" in repr(c)


def test_without_every_controller_of_the_case_the_claims_are_not_graded():
    c = compare(1, ["ladrc"], t_final=1.0)
    assert not c.graded and c.claims == () and "without bp-aladrc, dsadrc" in c.not_graded
    assert "not graded: without" in comparison_markdown(c)


@pytest.mark.cli
def test_the_cli_writes_what_compare_returns(tmp_path):
    from quadadrc.cli import main
    assert main(["simulate", "--case", "3", "--controller", "all", "--t-final", "4",
                 "--out", str(tmp_path)]) == 0
    written = json.loads((tmp_path / "case3" / "comparison.json").read_text())
    c = compare(3, t_final=4.0)
    assert written == json.loads(json.dumps(c.as_dict()))
    assert (tmp_path / "case3" / "comparison.md").read_text() == comparison_markdown(c)
