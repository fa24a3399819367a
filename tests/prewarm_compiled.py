"""Build the compiled libraries the suite's compiled-path tests use, in a background process.

On a fresh machine the compile cache is empty and the suite's compiled runs build about 20
libraries (1.5-3.5 s each at -O3) one after the other on the tests' core, about 45 s of the
suite. conftest.py starts this script next to the background report, on the second core,
which the report leaves idle for its last minute or so. It only fills the cache: every
library is built and checked by the same ``build_library`` a test would call, a test that
gets there first builds it itself, and a structure missing from this list costs time, not
correctness.

Usage: python tests/prewarm_compiled.py
"""

from __future__ import annotations

import sys
import warnings

import quadadrc
from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.simulator import assemble, integrate

# (case, controller, options), in about the order the tests reach them
RUNS = [
    (1, "ladrc", {}), (1, "ladrc", {"ts": 0.01}), (1, "ladrc", {"kinematics": "rigid-body"}),
    (1, "ladrc", {"kinematics": "rigid-body", "ts": 0.01}), (1, "ladrc", {"ts": 0.001}),
    (1, "bp-aladrc", {}), (2, "ladrc", {}), (3, "bp-aladrc", {}),
    (1, "dsadrc", {"kinematics": "rigid-body", "allocation": "decoupled"}),
    ("hover", "ladrc", {"wind": "dryden", "wind_speed": 6.0}),
    ("hover", "ladrc", {"motor_tau": 0.05, "sensor_delay": 0.02, "sensor_noise_z": 0.01}),
    ("hover", "bp-aladrc", {"payload": "suspended", "cable_cut_time": 5.0, "swing_angle": 0.3,
                            "t_final": 5.5}),
    (1, "bp-ladrc", {"ts": 0.01}), (2, "ladrc", {"ts": 0.002, "discretization": "zoh"}),
    (1, "dsadrc", {}), (3, "bp-aladrc", {"t_final": 3.0}), (1, "ladrc", {"drop_time": 4.0,
                                                                      "t_final": 4.5}),
]


def main() -> int:
    warnings.simplefilter("ignore")
    for case, name, kw in RUNS:
        try:
            opts = {"t_final": 0.05} | kw
            quadadrc.simulate(case, name, compiled=True, **opts)
        except Exception as exc:  # noqa: BLE001 -- a test will meet it and say so; keep warming
            print(f"prewarm: {case} {name} {kw}: {exc}", file=sys.stderr)
    for case, name in ((1, "ladrc"), (3, "bp-aladrc")):
        try:                                 # compiled CVODES: right-hand side and signals
            sc = prepare(case, name, compiled=True, t_final=0.05)
            run = integrate(sc.closed_loop, sc.settings, native=False)
            assemble(sc.closed_loop, sc.settings, run, sc.disturbance, sc.metadata)
        except Exception as exc:  # noqa: BLE001 -- as above
            print(f"prewarm: compiled CVODES {case} {name}: {exc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
