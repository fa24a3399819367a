"""The simulation layer takes case objects; the paper's numbers are resolved with its cases
(analysis/studies/cases.py). The numbered entry points are thin: a run through them is the
run of the object-taking core, bit for bit, and the old number paths still work for one
release with a warning."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.studies import campaign as cmp
from quadadrc.analysis.studies.cases import CASES, get_case, with_case_numbers
from quadadrc.sim import api
from quadadrc.sim.case_study import HOVER, STEPS, CaseStudy
from quadadrc.sim.references import ReferenceSet, Step
from quadadrc.validation import InputError


def _same(a, b) -> bool:
    return list(a.columns) == list(b.columns) and all(np.array_equal(a[k], b[k])
                                                      for k in a.columns)


def test_a_numbered_run_is_the_object_run():
    a = quadadrc.simulate(3, "ladrc", t_final=3.0)
    b = api.simulate(CASES[3], "ladrc", t_final=3.0)
    meta = [{k: v for k, v in r.metadata.items() if k != "integrator"} for r in (a, b)]
    assert _same(a, b) and meta[0] == meta[1] and a.metadata["case"] == 3     # not timings


def test_a_case_of_ones_own_runs_and_is_recorded():
    climb = CaseStudy("climb", "a 2 m climb", ReferenceSet(z=Step(2.0), phi=Step(0.0),
                                                          theta=Step(0.0), psi=Step(0.0)), 4.0)
    r = quadadrc.simulate(climb, "ladrc")
    assert r.status == "ok" and r.metadata["case"] == "climb" and r["t"][-1] == 4.0
    assert abs(r["z"][-1] - 2.0) < 0.02
    loop = quadadrc.closed_loop("ladrc", climb)
    assert loop.case is climb and _same(quadadrc.simulate(loop), r)


def test_the_analyses_stage_builds_case_1s_loop():
    # the generic analyses' loop of a name (STEPS) is Case 1's loop: every number they
    # report is the one they reported on Case 1
    a = api.closed_loop("bp-aladrc", STEPS, load_mass=2.0)
    b = quadadrc.closed_loop("bp-aladrc", 1, load_mass=2.0)
    assert a.graph is b.graph and np.array_equal(a.theta, b.theta)
    assert np.array_equal(a.x0, b.x0) and a.reference == b.reference
    assert a.vehicle == b.vehicle and a.case is STEPS and b.case is CASES[1]
    assert CASES["hover"] is HOVER
    # and a run of it on Case 1 is Case 1's run (same reference and release: accepted)
    assert _same(quadadrc.simulate(1, a, t_final=1.0),
                 quadadrc.simulate(1, "bp-aladrc", load_mass=2.0, t_final=1.0))


def test_numbers_given_to_the_sim_layer_warn_and_still_work():
    from quadadrc.analysis import nlsys
    with pytest.warns(DeprecationWarning, match="a case number .case = 2. given to quadadrc.sim"):
        s = api.prepare(2, "ladrc", t_final=1.0)
    assert s.metadata["case"] == 2
    # each warning names the caller's line, however deep in the package the number arrives
    # (the default filters show only those attributed to the user's code)
    for call in (lambda: api.simulate(1, "ladrc", t_final=0.1),
                 lambda: nlsys.to_nlsys("ladrc", case=1)):
        with pytest.warns(DeprecationWarning, match="a case number") as got:
            call()
        assert {w.filename for w in got if "a case number" in str(w.message)} == {__file__}
    with pytest.warns(DeprecationWarning, match=r"quadadrc\.sim\.CASES moved"):
        import quadadrc.sim as sim
        assert sim.CASES is CASES
    with pytest.raises(InputError, match="case must be a CaseStudy"):
        api.prepare(1.5, "ladrc")
    # a deprecated path does not leave the old module imported silently: it still warns
    with pytest.warns(DeprecationWarning, match=r"quadadrc\.sim\.cases moved"):
        import importlib
        import sys
        sys.modules.pop("quadadrc.sim.cases", None)
        importlib.import_module("quadadrc.sim.cases")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quadadrc.prepare(2, "ladrc", t_final=1.0)        # the numbered path does not warn


def test_unknown_numbers_are_one_line_errors():
    for bad in (0, "1", 1.0, True):
        with pytest.raises(InputError, match="is not known; allowed: 1, 2, 3, 'hover'"):
            get_case(bad)
    with pytest.raises(InputError, match="case = 7 is not known"):
        quadadrc.simulate(7, "ladrc")
    for call in (lambda: quadadrc.simulate(1.0), lambda: quadadrc.closed_loop("ladrc", 1.0),
                 lambda: quadadrc.minimum_time(1.5)):
        with pytest.raises(InputError, match=r"^case = 1\.[05] is not known; allowed: 1, 2, "
                                             r"3, 'hover', a CaseStudy or a ClosedLoop$"):
            call()
    assert get_case(CASES[2]) is CASES[2]       # the paper's studies take their objects too
    with pytest.raises(InputError, match="^case = the steps case is not one of the paper's"):
        get_case(STEPS)


def test_functions_below_take_numbers_at_the_top_level():
    def horizon(case: CaseStudy, scale: float = 1.0) -> float:
        return case.t_final * scale
    wrapped = with_case_numbers(horizon, default=1)
    assert wrapped() == 10.0 and wrapped(3, 2.0) == 24.0 and wrapped(case="hover") == 20.0
    assert wrapped(HOVER) == 20.0
    assert str(__import__("inspect").signature(wrapped)) == "(case: 'CaseStudy' = 1, " \
        "scale: 'float' = 1.0) -> 'float'"
    assert quadadrc.to_nlsys("ladrc", case=2).nstates == 24


def test_a_campaigns_case_object_is_part_of_its_specification():
    a = cmp.Campaign(name="a", case=1, grid={"load_mass": [1.0]}, fixed={"t_final": 1.0})
    b = cmp.Campaign(name="b", case=CASES[1], grid={"load_mass": [1.0]}, fixed={"t_final": 1.0})
    moved = replace(CASES[1], reference=replace(CASES[1].reference, z=Step(5.0)))
    c = cmp.Campaign(name="c", case=moved, grid={"load_mass": [1.0]}, fixed={"t_final": 1.0})
    assert cmp.spec_hash(b) != cmp.spec_hash(c)       # one number, another case
    assert cmp.spec_hash(a) == cmp.spec_hash(b)       # Case 1 named either way: one campaign
    assert cmp.scenarios(a) == cmp.scenarios(b)
    assert cmp._case_of(a) is CASES[1] and cmp._case_of(c) is moved
    row_a = cmp.run_scenario(a, cmp.scenarios(a)[0])
    row_c = cmp.run_scenario(c, cmp.scenarios(c)[0])
    assert row_a["status"] == row_c["status"] == "ok"
    assert row_a["metrics"] != row_c["metrics"]
    with pytest.raises(InputError, match=r"^case = 1\.0 is not known; allowed: 1, 2, 3, 'hover'$"):
        cmp.Campaign(name="d", case=1.0)


def test_a_loop_and_a_case_print_what_they_are():
    loop = quadadrc.closed_loop("bp-aladrc", 3, load_mass=2.0)
    text = repr(loop)
    assert text.startswith("<ClosedLoop 'bp-aladrc' on Case 3: 213 states") and len(text) < 200
    assert "2 kg load" in text and "release ramp" in text
    assert repr(HOVER).startswith("<CaseStudy 'hover': Hover") and "from equilibrium" in repr(HOVER)
