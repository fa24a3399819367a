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
