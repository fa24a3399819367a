"""Write tests/golden/metrics.json: the metrics of Cases 1-3 for every controller of each
case's comparison set, on the paper's model. Run it only when a change of behaviour is
intended, and say why in the commit; tests/test_golden.py compares against this file.

Usage: python tests/golden/regenerate.py
"""

import json
from pathlib import Path

import quadadrc
from quadadrc.analysis.studies.cases import CASES


def golden() -> dict:
    out = {}
    for n, case in CASES.items():
        for name in case.controllers:
            r = quadadrc.simulate(n, name)
            out[f"case{n}/{name}"] = {"status": r.status} | {
                k: v for k, v in r.metrics.items() if k not in ("units", "status")}
    return out


if __name__ == "__main__":
    path = Path(__file__).with_name("metrics.json")
    data = {"about": "metrics of quadadrc.simulate(case, controller) with every default; "
                     "regenerate with tests/golden/regenerate.py only for an intended change",
            "quadadrc": quadadrc.__version__, "runs": golden()}
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {path} ({len(data['runs'])} runs)")
