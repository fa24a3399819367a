"""The verdicts on the paper's claims, collected."""

from __future__ import annotations

from ..builder import ReportContext
from ..document import Paragraph, Section, Table, tally

__all__ = ['section_claims']


def section_claims(ctx: ReportContext) -> Section:
    claims = ctx.claims()
    if not claims:        # never "0 claims checked": build_report brings the case studies
        raise RuntimeError("the claims' summary needs the case sections (case1, case2, "
                           "case3) built before it; reports.sections.with_needs adds them")
    counts = tally(c.verdict for c in claims)
    return Section("The paper's claims: summary", [
        Paragraph(f"On the paper's model: {len(claims)} claims checked: {counts['holds']} hold, "
                  f"{counts['does not hold']} do not hold, {counts['not comparable']} are not "
                  f"comparable. 'Significantly' is read as at least 10 % better than every rival "
                  "named; settling uses the 2 % band. The paper gives no gains, so its absolute "
                  "times (1 s, 1.2 s, 2.3 s) belong to its own tuning"
                  + ("; they are judged against the time-optimal bound of the vehicle ('What "
                     "the physics allows'): below it a time does not hold, above it it is not "
                     "comparable" if ctx.cache.get("time_claims") else "")
                  + "; the comparisons here are between controllers tuned by one rule."),
        Table(["case", "the paper says", "verdict"],
              [[str(c.case), c.paper, c.verdict.upper()] for c in claims]),
    ])
