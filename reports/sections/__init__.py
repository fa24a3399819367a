"""The report's sections, one module per topic, listed in one place (``SECTIONS``): each a
function of the shared :class:`~quadadrc.reports.builder.ReportContext` returning a
:class:`~quadadrc.reports.document.Section`. Computation lives in ``quadadrc.analysis``;
the sections format its results and quote their numbers."""

from __future__ import annotations

from .campaign import section_campaign
from .cases import metrics_table, section_case
from .disturbances import section_disturbances
from .limit_cycles import section_limit_cycles
from .claims import section_claims
from .linear import section_closed_form, section_linear
from .lyapunov import section_lyapunov
from .overview import section_overview
from .reproducibility import section_reproducibility
from .rigid_body import section_rigid_body
from .robust_tuning import section_robust_tuning
from .spec_tuning import section_spec_tuning
from .tuning import section_tuning
from .vehicle import section_vehicle

__all__ = ["SECTIONS", "metrics_table", "section_overview", "section_vehicle",
           "section_tuning", "section_case", "section_linear", "section_rigid_body",
           "section_lyapunov", "section_campaign", "section_disturbances", "section_spec_tuning",
           "section_limit_cycles", "section_closed_form", "section_robust_tuning",
           "SECTION_IDS", "section_claims", "section_reproducibility"]

# The report, in order, by the ids `quadadrc report --sections` takes. The claims' summary
# comes after every section that judges claims.
SECTION_IDS = {
    "overview": section_overview, "vehicle": section_vehicle, "tuning": section_tuning,
    "case1": section_case(1), "case2": section_case(2), "case3": section_case(3),
    "linear": section_linear, "closed-form": section_closed_form, "rigid-body": section_rigid_body, "lyapunov": section_lyapunov,
    "campaign": section_campaign, "disturbances": section_disturbances,
    "spec-tuning": section_spec_tuning, "robust-tuning": section_robust_tuning,
    "limit-cycles": section_limit_cycles,
    "claims": section_claims, "reproducibility": section_reproducibility,
}
SECTIONS = list(SECTION_IDS.values())
