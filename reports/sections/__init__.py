"""The report's sections, one module per topic, listed in one place (``SECTIONS``): each a
function of the shared :class:`~quadadrc.reports.builder.ReportContext` returning a
:class:`~quadadrc.reports.document.Section`. Computation lives in ``quadadrc.analysis``;
the sections format its results and quote their numbers."""

from __future__ import annotations

from .campaign import section_campaign
from .cases import comparison_markdown, metrics_table, section_case
from .claims import section_claims
from .disturbances import section_disturbances
from .limit_cycles import section_limit_cycles
from .linear import section_closed_form, section_linear
from .lyapunov import section_lyapunov
from .overview import section_overview
from .reproducibility import section_reproducibility
from .rigid_body import section_rigid_body
from .robust_tuning import section_robust_tuning
from .spec_tuning import section_spec_tuning
from .tuning import section_tuning
from .vehicle import section_vehicle

__all__ = ["SECTIONS", "comparison_markdown", "metrics_table", "section_overview",
           "section_vehicle",
           "section_tuning", "section_case", "section_linear", "section_rigid_body",
           "section_lyapunov", "section_campaign", "section_disturbances", "section_spec_tuning",
           "section_limit_cycles", "section_closed_form", "section_robust_tuning",
           "SECTION_IDS", "SECTION_NEEDS", "with_needs", "section_claims",
           "section_reproducibility"]

# The report, in order, by the ids `quadadrc report --sections` takes. The claims' summary
# comes after every section that judges claims.
SECTION_IDS = {
    "overview": section_overview, "vehicle": section_vehicle, "tuning": section_tuning,
    "case1": section_case(1), "case2": section_case(2), "case3": section_case(3),
    "linear": section_linear, "closed-form": section_closed_form,
    "rigid-body": section_rigid_body, "lyapunov": section_lyapunov,
    "campaign": section_campaign, "disturbances": section_disturbances,
    "spec-tuning": section_spec_tuning, "robust-tuning": section_robust_tuning,
    "limit-cycles": section_limit_cycles,
    "claims": section_claims, "reproducibility": section_reproducibility,
}
SECTIONS = list(SECTION_IDS.values())
# Sections that read what others leave in the report's context: the claims' summary collects
# the verdicts the case studies judge. ``report --sections claims`` builds these too.
SECTION_NEEDS = {"claims": ("case1", "case2", "case3")}


def with_needs(ids) -> tuple[list[str], dict]:
    """The section ids ``ids`` with the sections they need (``SECTION_NEEDS``), in the
    report's order, and {section: [the ids it brought]}.

    Examples
    --------
    >>> with_needs(["claims", "overview"])
    (['overview', 'case1', 'case2', 'case3', 'claims'], {'claims': ['case1', 'case2', 'case3']})
    """
    ids = list(ids)
    added = {}
    for name in list(ids):
        missing = [d for d in SECTION_NEEDS.get(name, ()) if d not in ids]
        if missing:
            added[name] = missing
            ids += missing
    order = list(SECTION_IDS)
    return sorted(set(ids), key=order.index), added
