# The rigid-body study (analysis/studies/rigid_body.py): what it returns equals what the tools
# it stands on give for independent runs and loops, it uses the runs it is handed, its
# as_dict() is plain JSON, and the report's section renders it without simulating.

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest

from quadadrc.analysis.linear import analyse, linear_model
from quadadrc.analysis.stability_map import CASE1_ATTITUDE, boundary_along, stability_map
from quadadrc.analysis.studies.cases import CASES, prepare, simulate
from quadadrc.analysis.studies.claims import claims_for_case
from quadadrc.analysis.studies.rate_search import cost
from quadadrc.analysis.studies.rigid_body import (
    CLAIM_PHYSICS,
    PHYSICS,
    RigidBodyStudy,
    input_gain_eigenvalues,
    rigid_body_study,
    summarise,
)

SMALL = {"cases": (1,), "controllers": ("ladrc",), "map_points": 3, "verify": False,
         "cause": None}


@pytest.fixture(scope="module")
def small():
    """The study of LADRC on Case 1, its runs made through a hook that counts its calls."""
    calls: Counter = Counter()

    def run(case, name, kinematics, allocation):
        calls[(case, name, kinematics, allocation)] += 1
        return simulate(case, name, kinematics=kinematics, allocation=allocation)

    return rigid_body_study(runs=run, **SMALL), calls


def test_the_runs_hook_is_called_once_per_run(small):
    study, calls = small
    keys = {(1, "ladrc", k, a) for k, a in PHYSICS}
    assert set(calls) == keys and set(calls.values()) == {1}
    assert set(study.runs) == set(study.summaries) == keys


def test_summaries_equal_those_of_independent_runs(small):
    study, _ = small
    for k, a in PHYSICS:
        s = study.summaries[(1, "ladrc", k, a)]
        assert s == summarise(simulate(1, "ladrc", kinematics=k, allocation=a))
        assert (s.kinematics, s.allocation) == (k, a)
    assert study.total == 1
    assert study.converged("rigid-body", "paper") == 0       # lost at the Case-1 attitude
    assert study.converged("rigid-body", "decoupled") == 1
    assert study.verification == {}                          # verify=False: nothing verified


def test_held_loops_and_maps_equal_the_tools(small):
    study, _ = small
    for k, a in PHYSICS:
        lp = linear_model("ladrc", "case1-final", kinematics=k, allocation=a).loop_poles()
        p = study.poles[("ladrc", k, a)]
        assert (p.stable, p.max_real) == (lp.stable, lp.max_real)
        assert p.dominant.real == lp.max_real
        np.testing.assert_array_equal(np.array(p.poles), lp.poles)
        cl = prepare(1, "ladrc", kinematics=k, allocation=a).closed_loop
        m = study.maps[("ladrc", k, a)]
        np.testing.assert_array_equal(m.map.max_real, stability_map(cl, n=3).max_real)
        assert m.case1_boundary == boundary_along(cl)
    assert study.poles[("ladrc", "rigid-body", "paper")].stable is False
    assert study.map_difference() is None                    # BP-LADRC was not mapped
    ev = input_gain_eigenvalues(*CASE1_ATTITUDE[:2])
    np.testing.assert_array_equal(np.array(study.input_gain.eigenvalues), ev)
    assert study.input_gain.phase_margins_deg is None        # cause=None


def test_feedforward_costs_equal_independent_runs(small):
    study, _ = small
    f = study.feedforward[(1, "ladrc")]
    base = simulate(1, "ladrc", kinematics="rigid-body", allocation="decoupled")
    ff = simulate(1, "ladrc", kinematics="rigid-body", allocation="decoupled",
                  allocation_feedforward=True)
    assert (f.cost_without, f.cost_with) == (cost(base), cost(ff))
    assert study.feedforward_range() == (f.change_pct, f.change_pct)


def test_as_dict_is_plain_json(small):
    study, _ = small
    d = study.as_dict()
    text = json.dumps(d, allow_nan=False)            # no SimResult, array, complex or NaN
    assert json.loads(text) == d
    assert len(d["runs"]) == 4 and "t" not in d["runs"][0]
    assert d["runs"][0]["controller"] == "ladrc"
    assert {p["kinematics"] for p in d["poles"]} == {"paper", "rigid-body"}
    assert len(d["maps"][0]["map"]["max_real_part"]) == 3
    assert d["converged"][1] == {"kinematics": "rigid-body", "allocation": "paper",
                                 "converged": 0, "of": 1}
    r = repr(study)
    assert r.startswith("RigidBodyStudy(") and len(r) < 300 and "SimResult" not in r


def test_claims_are_graded_only_with_the_whole_comparison_set(small):
    study, _ = small
    assert study.claims == {}                # Case 1 compares three controllers, not one
    assert study.claims_graded("rigid-body", "paper") == 0


@pytest.fixture(scope="module")
def case1_set():
    """Case 1's comparison set on the claims' physics, the runs handed in as a mapping that
    lacks one of them (the study makes that one itself)."""
    names = CASES[1].controllers
    given = {(1, n, k, a): simulate(1, n, kinematics=k, allocation=a)
             for n in names for k, a in CLAIM_PHYSICS}
    missing = (1, names[0], *CLAIM_PHYSICS[0])
    handed = {key: r for key, r in given.items() if key != missing}
    study = rigid_body_study(runs=handed, cases=(1,), controllers=names, physics=CLAIM_PHYSICS,
                             map_points=3, verify=False, cause=None)
    return study, given, handed, missing


@pytest.mark.slow
def test_claims_equal_claims_for_case_on_the_runs(case1_set):
    study, given, handed, missing = case1_set
    assert all(study.runs[key] is r for key, r in handed.items())
    assert study.runs[missing] is not given[missing]
    assert study.summaries[missing] == summarise(given[missing])
    names = CASES[1].controllers
    for k, a in CLAIM_PHYSICS:
        expected = claims_for_case(1, {n: given[(1, n, k, a)] for n in names})
        assert list(study.claims[(1, k, a)]) == expected and expected
        assert study.claims_held(k, a) == sum(c.verdict == "holds" for c in expected)
        assert study.claims_graded(k, a) == len(expected)
    # the comparison set's claims differ between the models (the rigid body loses Case 1)
    assert study.claims_held("paper", "paper") > study.claims_held("rigid-body", "paper")


@pytest.mark.slow
def test_the_cause_is_the_controllers_own_margins_and_roll_boundary():
    s = rigid_body_study(cases=(1,), controllers=("ladrc",), physics=(("rigid-body", "paper"),),
                         map_points=2, verify=False, cause="ladrc")
    g = s.input_gain
    chans = analyse("ladrc", "hover")["channels"]
    assert g.controller == "ladrc"
    assert g.phase_margins_deg == {ch: chans[ch]["phase_margin_deg"]
                                   for ch in ("z", "phi", "theta", "psi")}
    assert g.roll_boundary_deg == boundary_along("ladrc", "rigid-body", "paper",
                                                 direction=(math.radians(1), 0, 0), s_max=80)
    # the loop is lost where the roll reaches the phase margin of the pitch and yaw channels
    pm = [g.phase_margins_deg[ch] for ch in ("theta", "psi")]
    assert min(pm) - 0.5 < g.roll_boundary_deg < max(pm) + 0.5
    assert s.feedforward == {}               # ("rigid-body", "decoupled") not in the physics


@pytest.mark.slow
def test_the_section_renders_the_study_and_simulates_nothing(case1_set, tmp_path, monkeypatch):
    from quadadrc.outdir import OutputDir
    from quadadrc.reports.builder import ReportContext
    from quadadrc.reports.document import Table
    from quadadrc.reports.sections import rigid_body as section

    study, _, _, _ = case1_set
    seen = []

    def fake_study(**kw) -> RigidBodyStudy:
        seen.append(kw)
        return study

    def no_simulate(*a, **kw):
        raise AssertionError("the section simulated a run itself")

    monkeypatch.setattr(section, "rigid_body_study", fake_study)
    # every name simulate() is bound to on the way: the builder's ReportContext.result and
    # the study import it at load, so patching sim.api alone would not reach them
    for where in ("quadadrc.sim.api.simulate", "quadadrc.reports.builder.simulate",
                  "quadadrc.analysis.studies.rigid_body.simulate"):
        monkeypatch.setattr(where, no_simulate)
    ctx = ReportContext(out=OutputDir(tmp_path), verify=False)
    sec = section.section_rigid_body(ctx)
    assert len(seen) == 1 and callable(seen[0]["runs"]) and seen[0]["verify"] is False
    assert ctx.cache == {}                   # nothing simulated through the report's cache
    with pytest.raises(AssertionError, match="simulated a run"):   # the patch reaches it
        seen[0]["runs"](1, "ladrc", "paper", "paper")
    tables = [b for b in sec.blocks if isinstance(b, Table)]
    # Case 1's table, the poles, the maps, the claims, the feed-forward
    assert len(tables) == 5 and len(tables[0].rows) == 3 * len(CLAIM_PHYSICS)
    assert tables[3].rows[0][2:] == [c.verdict.upper() for c in
                                     (study.claims[(1, k, a)][0] for k, a in CLAIM_PHYSICS)]
    for f in ("case1_rigid_paper", "case1_rigid_decoupled", "stability_maps"):
        assert (tmp_path / "figures" / "rigid_body" / f"{f}.png").is_file()
