"""The report's sections, one module per topic, listed in one place (``SECTIONS``): each a
function of the shared :class:`~quadadrc.reports.builder.ReportContext` returning a
:class:`~quadadrc.reports.document.Section`. Computation lives in ``quadadrc.analysis``;
the sections format its results and quote their numbers."""

from __future__ import annotations

from .campaign import section_campaign
from .cases import metrics_table, section_case
from .disturbances import section_disturbances
from .claims import section_claims
from .linear import section_linear
from .lyapunov import section_lyapunov
from .overview import section_overview
from .reproducibility import section_reproducibility
from .rigid_body import section_rigid_body
from .tuning import section_tuning
from .vehicle import section_vehicle

__all__ = ["SECTIONS", "metrics_table", "section_overview", "section_vehicle",
           "section_tuning", "section_case", "section_linear", "section_rigid_body",
           "section_lyapunov", "section_campaign", "section_disturbances", "section_claims", "section_reproducibility"]

# The report, in order. The claims' summary comes after every section that judges claims.
SECTIONS = [section_overview, section_vehicle, section_tuning, section_case(1),
            section_case(2), section_case(3), section_linear, section_rigid_body,
            section_lyapunov, section_campaign, section_disturbances, section_claims,
            section_reproducibility]
