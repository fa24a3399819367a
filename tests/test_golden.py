"""Golden results: the metrics of Cases 1-3 for every controller of each case's comparison
set, stored in tests/golden/metrics.json (written by tests/golden/regenerate.py). This is a
regression guard, not a proof of correctness (the other tests are): an unintended change of
behaviour fails here loudly. Tolerance: |now - stored| <= 1e-6 + 1e-5 |stored| for every
metric (times in s, overshoot in %, IAE in the channel's units times s); a change of the
integrator's step sequence moves metrics by about 1e-9, a change of the model or of a
controller by 1e-3 or more."""

import json
import math
from pathlib import Path

import pytest

from tests.golden.regenerate import golden

STORED = json.loads((Path(__file__).parent / "golden" / "metrics.json").read_text())["runs"]
RTOL, ATOL = 1e-5, 1e-6


@pytest.fixture(scope="module")
def now():
    return golden()


def _leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


@pytest.mark.slow
@pytest.mark.parametrize("run", sorted(STORED))
def test_metrics_equal_the_stored_ones(now, run):
    assert run in now, f"{run} is no longer simulated"
    stored, got = dict(_leaves(STORED[run])), dict(_leaves(now[run]))
    assert set(stored) == set(got)
    bad = []
    for k, s in stored.items():
        g = got[k]
        if isinstance(s, (int, float)) and not isinstance(s, bool) and s is not None:
            if g is None or not math.isclose(g, s, rel_tol=RTOL, abs_tol=ATOL):
                bad.append(f"{k}: stored {s!r}, now {g!r}")
        elif g != s:
            bad.append(f"{k}: stored {s!r}, now {g!r}")
    assert not bad, f"{run} changed: " + "; ".join(bad)
