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


# -- bad input of compare: an InputError naming controllers (before anything runs)

@pytest.mark.parametrize("controllers, says", [
    ([], "controllers = [] is empty"),
    ((), "controllers = [] is empty"),
    (5, "controllers = 5 is not allowed; allowed: a controller's name, a controller object"),
    (["ladrc", "ladrc"], "controllers: 'ladrc' is given twice"),
    (["ladrx"], "controllers[0] = 'ladrx' is not a known controller; did you mean 'ladrc'?"),
    ([5], "controllers[0] = 5 is not allowed"),
])
def test_bad_controllers_are_refused_naming_controllers(controllers, says):
    from quadadrc.validation import InputError
    with pytest.raises(InputError) as e:
        compare(1, controllers, t_final=0.5)
    assert says in str(e.value) and "\n" not in str(e.value)


def test_a_controller_override_is_refused_pointing_at_controllers():
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match="controller is not an override of compare: give "
                                         "the controllers to compare as controllers"):
        compare(1, controller="ladrc")


def test_a_single_name_or_object_is_a_list_of_one():
    c = compare(1, "ladrc", t_final=0.5)
    assert list(c.results) == ["ladrc"] and not c.graded
    c = compare(1, quadadrc.controller("ladrc"), t_final=0.5)
    assert list(c.results) == ["ladrc"]


def test_controller_objects_are_keyed_by_name_and_graded():
    objs = [quadadrc.controller(n) for n in ("ladrc", "bp-aladrc", "dsadrc")]
    c = compare(1, objs, t_final=1.0)
    assert list(c.results) == ["ladrc", "bp-aladrc", "dsadrc"]
    assert c.graded and len(c.claims) > 0
    assert json.loads(json.dumps(c.as_dict()))["metrics"].keys() == c.results.keys()
    from quadadrc.validation import InputError
    with pytest.raises(InputError, match="controllers: 'ladrc' is given twice"):
        compare(1, [objs[0], "ladrc"], t_final=0.5)


def test_the_hover_case_says_it_has_no_claims_and_the_default_vehicle_is_the_paper_s():
    c = compare("hover", ["ladrc"], t_final=0.5)
    assert c.graded and c.claims == ()
    assert repr(c).endswith("claims: no claims (the paper has none for this case))")
    c = compare(1, ["ladrc"], t_final=0.5, vehicle=quadadrc.VehicleParams())
    assert c.not_graded.startswith("without bp-aladrc")          # not "not the paper's vehicle"
    c = compare(1, ["ladrc"], t_final=0.5, vehicle=quadadrc.VehicleParams(arm=0.3))
    assert c.not_graded == "not the paper's vehicle"
