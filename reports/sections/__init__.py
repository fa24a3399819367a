"""The report's sections, one module per topic, listed in one place (``SECTION_IDS``): each a
function of the shared :class:`~quadadrc.reports.builder.ReportContext` returning a
:class:`~quadadrc.reports.document.Section`. Computation lives in ``quadadrc.analysis``;
the sections format its results and quote their numbers.

The section modules are loaded on first use (``SECTION_IDS``, ``SECTIONS`` or a name
below): ``quadadrc simulate`` takes :func:`comparison_markdown` from here and must not
import python-control and SymPy, which the other sections need (three seconds).
"""

from __future__ import annotations

import importlib
import warnings

__all__ = ["SECTIONS", "comparison_markdown", "metrics_tables", "section_overview",
           "section_vehicle",
           "section_tuning", "section_case", "section_linear", "section_rigid_body",
           "section_lyapunov", "section_campaign", "section_disturbances", "section_spec_tuning",
           "section_limit_cycles", "section_closed_form", "section_robust_tuning",
           "SECTION_IDS", "SECTION_NEEDS", "with_needs", "section_claims",
           "section_reproducibility", "section_physics", "section_calibration",
           "BUILT_LAST", "physics_solves", "prefetch"]

# name -> the module that defines it
_WHERE = {"section_campaign": ".campaign", "comparison_markdown": ".cases",
          "metrics_tables": ".cases", "section_case": ".cases", "section_claims": ".claims",
          "section_disturbances": ".disturbances", "section_limit_cycles": ".limit_cycles",
          "section_closed_form": ".linear", "section_linear": ".linear",
          "section_lyapunov": ".lyapunov", "section_overview": ".overview",
          "section_reproducibility": ".reproducibility", "section_rigid_body": ".rigid_body",
          "section_robust_tuning": ".robust_tuning", "section_spec_tuning": ".spec_tuning",
          "section_tuning": ".tuning", "section_vehicle": ".vehicle",
          "section_physics": ".physics", "section_calibration": ".physics",
          "physics_solves": ".physics", "prefetch": ".prefetch"}

# The report, in order, by the ids `quadadrc report --sections` takes: id -> the section
# function's name (and its argument, for the case studies). The claims' summary comes after
# every section that judges claims.
_ORDER: dict[str, tuple] = {
    "overview": ("section_overview",), "vehicle": ("section_vehicle",),
    "tuning": ("section_tuning",), "physics": ("section_physics",),
    "calibration": ("section_calibration",),
    "case1": ("section_case", 1),
    "case2": ("section_case", 2), "case3": ("section_case", 3),
    "linear": ("section_linear",), "closed-form": ("section_closed_form",),
    "rigid-body": ("section_rigid_body",), "lyapunov": ("section_lyapunov",),
    "campaign": ("section_campaign",), "disturbances": ("section_disturbances",),
    "spec-tuning": ("section_spec_tuning",), "robust-tuning": ("section_robust_tuning",),
    "limit-cycles": ("section_limit_cycles",),
    "claims": ("section_claims",), "reproducibility": ("section_reproducibility",),
}
# Sections that read what others leave in the report's context: the claims' summary collects
# the verdicts the case studies judge. ``report --sections claims`` builds these too.
SECTION_NEEDS = {"claims": ("physics", "case1", "case2", "case3")}
# Built after every other section (shown in the report's order all the same): the time-optimal
# solves (IPOPT, about 60 s of one core on a fresh machine) run in a background process
# meanwhile (reports.builder), and these read them or what the physics section leaves in the
# context (the case studies judge the paper's times against its bounds).
BUILT_LAST = ("physics", "calibration", "case1", "case2", "case3", "claims", "reproducibility")


def _get(name: str):
    return globals()[name] if name in globals() else __getattr__(name)


def _section_ids() -> dict:
    """{id: section function}, in the report's order (``SECTION_IDS``)."""
    ids = {}
    for sid, (name, *args) in _ORDER.items():
        f = _get(name)
        ids[sid] = f(*args) if args else f
    return ids


def _metrics_table(metrics: dict):
    """The old ``metrics_table``: the tables of ``metrics_tables`` (one quantity per column,
    so three tables now, not one)."""
    warnings.warn("quadadrc.reports.sections.metrics_table is now metrics_tables (it returns "
                  "a list of three tables: altitude, attitude, run; one quantity per column); "
                  "the old name is removed in 0.3.0", DeprecationWarning, stacklevel=2)
    return _get("metrics_tables")(metrics)


def __getattr__(name: str):
    if name == "metrics_table":         # renamed in 0.2.0; not cached, so it warns each time
        return _metrics_table
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name], __name__), name)
    elif name == "SECTION_IDS":
        value = _section_ids()
    elif name == "SECTIONS":
        value = list(_get("SECTION_IDS").values())
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value             # found once: later lookups do not come here
    return value


def __dir__():
    return sorted(list(globals()) + __all__)


def with_needs(ids) -> tuple[list[str], dict]:
    """The section ids ``ids`` with the sections they need (``SECTION_NEEDS``), in the
    report's order, and {section: [the ids it brought]}.

    Examples
    --------
    >>> with_needs(["claims", "overview"])  # doctest: +NORMALIZE_WHITESPACE
    (['overview', 'physics', 'case1', 'case2', 'case3', 'claims'],
     {'claims': ['physics', 'case1', 'case2', 'case3']})
    """
    ids = list(ids)
    added = {}
    for name in list(ids):
        missing = [d for d in SECTION_NEEDS.get(name, ()) if d not in ids]
        if missing:
            added[name] = missing
            ids += missing
    order = list(_ORDER)
    return sorted(set(ids), key=order.index), added
