"""Solve the report's time-optimal problems into the solve cache, in a background process.

The report's "What the physics allows" section solves about 45 s of IPOPT problems on a
fresh machine; conftest.py starts this script beside the background report, so that most of
them are solved before the report reaches that section (the cache's per-problem lock makes
the two share the work: whichever process takes a problem first solves it, the other waits
and reads it). It only fills the cache, in the reverse of the section's order (the section's
own workers start from the longest).

Usage: python tests/prewarm_physics.py
"""

from __future__ import annotations

from quadadrc.analysis.studies.limits import warm_cache
from quadadrc.reports.sections.physics import physics_solves

if __name__ == "__main__":
    warm_cache(physics_solves(1)[::-1], workers=1)
