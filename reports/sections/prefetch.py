"""What the report can do ahead of its sections, on the second core: the time-optimal solves
of "What the physics allows" (about 60 s of IPOPT on one core on a fresh machine) and the
compiled libraries of the reproducibility section, built in a spawned process while the
sections that need neither are built (``BUILT_LAST``: the report builds those after the
rest). Both land in caches the sections read (the solve cache's per-problem lock and the
compile cache's checks: whichever process gets to a problem or a library first makes it, the
other waits or builds it itself); nothing here changes a number of the report."""

from __future__ import annotations

import multiprocessing
import sys
import warnings

from ...analysis.studies.cases import CASES, simulate
from ...analysis.studies.limits import warm_cache
from ...sim.native import native_available
from .physics import physics_solves

__all__ = ["prefetch"]


def _work(case: int) -> None:
    warm_cache(physics_solves(case), workers=1)
    if not native_available():
        return
    warnings.simplefilter("ignore")
    for c in (1, 2, 3):
        for name in CASES[c].controllers:
            try:
                simulate(c, name, compiled=True, t_final=0.05)
            except Exception as exc:  # noqa: BLE001 -- the section meets it and says so
                print(f"report prefetch: compiled Case {c} {name}: {exc}", file=sys.stderr)


def prefetch(case: int = 1):
    """Start the prefetch (a daemon process, spawned); the caller ends it when the report is
    done (``terminate``: what it finished stays in the caches, whole)."""
    proc = multiprocessing.get_context("spawn").Process(
        target=_work, args=(case,), daemon=True, name="quadadrc-report-prefetch")
    proc.start()
    return proc
