"""The claims' grading on edge cases (analysis/studies/claims.py)."""

from __future__ import annotations

from quadadrc.analysis.studies.cases import simulate
from quadadrc.analysis.studies.claims import claims_for_case


def test_no_controller_rising_is_no_ranking_of_speed():
    # 0.3 s: no altitude reaches 90 % of its 6 m step; min() over the rise times used to name
    # the first controller (BP-ALADRC) the fastest and grade the claim "holds"
    runs = {n: simulate(1, n, t_final=0.3) for n in ("bp-aladrc", "dsadrc", "ladrc")}
    assert all(r.metrics["z"]["rise_time"] is None for r in runs.values())
    claim = next(c for c in claims_for_case(1, runs) if "fastest tracking" in c.paper)
    assert claim.verdict == "not comparable" and "rises to 90 %" in claim.note


def test_the_rate_search_returns_its_rows_and_best_as_an_object():
    from quadadrc.analysis.studies.rate_search import RateSearch, cost, grid_search
    grid = {"bp_learning_rate": (0.0, 5.0), "pd_rate": (0.01,), "mass_rate": (1.0,)}
    res = grid_search(grid, cases=(1,), progress=False)
    assert isinstance(res, RateSearch) and len(res.rows) == 2
    assert res.best is min(res.rows, key=lambda r: r["cost"])   # no Case 3: no mass filter
    again = cost(simulate(1, "bp-aladrc", bp_learning_rate=res.best["bp_learning_rate"],
                          pd_rate=0.01, mass_rate=1.0))
    assert res.best["cost_case1"] == again == res.best["cost"]
    assert set(res.as_dict()) == {"rule", "grid", "rows", "best"}
    assert repr(res).startswith("RateSearch over 2 combinations: best bp_learning_rate")


def test_the_mass_law_context_is_the_iae_after_the_release_of_each_run():
    from quadadrc.analysis.studies.comparison import MASS_LAW_ABLATION, mass_law_context
    from quadadrc.sim.metrics import iae_after
    runs = {n: simulate(3, n) for n in ("bp-aladrc", "bp-aladrc-nomass")}
    ctx = mass_law_context(runs)
    assert ctx.iae == {n: iae_after(r, 2.0) for n, r in runs.items()}
    label = MASS_LAW_ABLATION[0]
    assert ctx.context[label] == iae_after(simulate(3, "bp-aladrc-nomass", altitude_law="leso"),
                                           2.0)
    assert ctx.plain_leso_at_least_as_good == (ctx.context["LADRC"] <= ctx.iae["bp-aladrc"])
