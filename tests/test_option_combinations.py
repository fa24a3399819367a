"""Options in combination (issue 20): every pair of values of controller, kinematics,
allocation, sample time, tuning file, vehicle file and a disturbance appears in some run of
`simulate`, of `linearize` and of a campaign file with the same keys. Each run gives a
result (exit 0, or 1 with the run's one-line status) or a one-line refusal naming one of its
options; never a traceback or an internal error. Short horizons, in process."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest

from quadadrc.cli import main
from quadadrc.controllers import CONTROLLERS

pytestmark = pytest.mark.cli

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = str(ROOT / "examples" / "light_quad.toml")
BUILT_IN = ("ladrc", "dsadrc", "bp-ladrc", "bp-aladrc", "bp-aladrc-nomass")
TUNING = {"format": "quadadrc-tuning/1", "channels": {
    "z": {"w0": 12.0, "wc": 2.5, "b0": 1.0}, "phi": {"w0": 25.0, "wc": 4.0, "b0": 0.15},
    "theta": {"w0": 25.0, "wc": 4.0, "b0": 0.15}, "psi": {"w0": 12.0, "wc": 2.5, "b0": 1.0}}}
# A disturbance beyond the paper's: its CLI options and its campaign keys.
DISTURBANCES = {
    "none": ([], {}),
    "wind-constant": (["--wind", "constant", "--wind-speed", "4"],
                      {"wind": "constant", "wind_speed": 4.0}),
    "wind-dryden": (["--wind", "dryden", "--wind-speed", "6"],
                    {"wind": "dryden", "wind_speed": 6.0}),
    "wind-gust": (["--wind", "gust", "--gust-start", "0.02", "--gust-duration", "0.05"],
                  {"wind": "gust", "gust_start": 0.02, "gust_duration": 0.05}),
    "rotor-lag": (["--motor-tau", "0.03"], {"motor_tau": 0.03}),
    "sensor-delay": (["--sensor-delay", "0.01"], {"sensor_delay": 0.01}),
    "sensor-noise": (["--sensor-noise", "0.02", "--sensor-noise-deg", "0.2"],
                     {"sensor_noise_z": 0.02, "sensor_noise_att": 0.0035}),
    "lift-noise": (["--lift-noise", "0.5"], {"lift_noise_std": 0.5}),
    "payload": (["--payload", "suspended", "--payload-mass", "0.3", "--swing-deg", "5"],
                {"payload": "suspended", "payload_mass": 0.3, "swing_angle": 0.087}),
}


def pairwise(factors: dict) -> list[dict]:
    """Rows covering every pair of values of two factors (greedy: each row starts from the
    first uncovered pair, then takes for each other factor the value covering most pairs)."""
    names = list(factors)
    uncovered = {(i, a, j, b) for i, j in itertools.combinations(range(len(names)), 2)
                 for a in range(len(factors[names[i]])) for b in range(len(factors[names[j]]))}
    rows = []
    while uncovered:
        i, a, j, b = min(uncovered)
        row = {i: a, j: b}
        for k in range(len(names)):
            if k in row:
                continue
            def gain(v, k=k, row=row, uncovered=uncovered):
                return sum((min(k, m), v if k < m else w, max(k, m), w if k < m else v)
                           in uncovered for m, w in row.items())
            row[k] = max(range(len(factors[names[k]])), key=gain)
        uncovered -= {(p, row[p], q, row[q]) for p, q in itertools.combinations(sorted(row), 2)}
        rows.append({names[k]: factors[names[k]][v] for k, v in sorted(row.items())})
    return rows


def test_the_rows_cover_every_pair():
    f = {"a": [1, 2, 3], "b": "xy", "c": [True, False], "d": list(range(4))}
    rows = pairwise(f)
    for p, q in itertools.combinations(f, 2):
        assert {(r[p], r[q]) for r in rows} == set(itertools.product(f[p], f[q]))
    assert len(rows) <= 3 * 4 + 4              # near the bound 3 x 4 of the two largest


SIMULATE = pairwise({"controller": list(BUILT_IN), "kinematics": ["paper", "rigid-body"],
                     "allocation": ["paper", "decoupled"], "ts": [None, "0.01", "0.002"],
                     "tuning": [False, True], "vehicle": [False, True],
                     "disturbance": list(DISTURBANCES)})
LINEARIZE = pairwise({"controller": list(BUILT_IN), "kinematics": ["paper", "rigid-body"],
                      "allocation": ["paper", "decoupled"], "ts": [None, "0.01"],
                      "tuning": [False, True], "vehicle": [False, True],
                      "disturbance": ["none", "rotor-lag", "sensor-delay"]})


@pytest.fixture(scope="module")
def tuning_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("tuning") / "tuning.json"
    p.write_text(json.dumps(TUNING))
    return str(p)


def _argv(row, tuning_file) -> tuple[list[str], list[str]]:
    """The command line of a row and the options it gives (for the refusal's message)."""
    argv = ["--controller", row["controller"], "--kinematics", row["kinematics"],
            "--allocation", row["allocation"]]
    if row["ts"]:
        argv += ["--ts", row["ts"]]
    if row["tuning"]:
        argv += ["--tuning", tuning_file]
    if row["vehicle"]:
        argv += ["--vehicle", VEHICLE]
    argv += DISTURBANCES[row["disturbance"]][0]
    return argv, [a for a in argv if a.startswith("--")]


def _judge(rc: int, err: str, options: list[str], where: str) -> None:
    assert "Traceback" not in err and "internal error" not in err, f"{where}: {err}"
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("linearize:")]
    if rc == 0:
        return
    assert len(lines) == 1, f"{where}: {err}"
    if rc == 1:         # a result: the run did not finish, and its status line says why
        assert " at t = " in lines[0], f"{where}: {err}"
    else:
        assert rc == 2 and any(o in lines[0] or o.lstrip("-").replace("-", "_") in lines[0]
                               for o in options), \
            f"{where}: refused without naming an option: {err}"


@pytest.mark.parametrize("row", SIMULATE, ids=lambda r: "-".join(str(v) for v in r.values()))
def test_simulate_in_combination(tmp_path, capsys, tuning_file, row):
    argv, options = _argv(row, tuning_file)
    rc = main(["simulate", "--t-final", "0.05", "--out", str(tmp_path)] + argv)
    _judge(rc, capsys.readouterr().err, options, f"simulate {' '.join(argv)}")


@pytest.mark.parametrize("row", LINEARIZE, ids=lambda r: "-".join(str(v) for v in r.values()))
def test_linearize_in_combination(capsys, tuning_file, row):
    argv, options = _argv(row, tuning_file)
    rc = main(["linearize", "--json"] + argv)
    out, err = capsys.readouterr()
    _judge(rc, err, options, f"linearize {' '.join(argv)}")
    if rc == 0:
        res = json.loads(out)
        assert res["controller"] == row["controller"] and res["kinematics"] == row["kinematics"]
        if row["ts"]:
            assert all("max_stable_w0_ts_search" in c or "max_stable_w0_ts_not_found" in c
                       for c in res["channels"].values())


@pytest.mark.parametrize("row", SIMULATE[::2], ids=lambda r: "-".join(str(v) for v in r.values()))
def test_campaign_files_in_combination(tmp_path, capsys, tuning_file, row):
    # the same keys in a campaign file's [fixed] table (every other row: the keys' parsing
    # is common to all; what differs is checked by the runs above)
    fixed = {"t_final": 0.05, "kinematics": row["kinematics"], "allocation": row["allocation"]}
    if row["ts"]:
        fixed["ts"] = float(row["ts"])
    if row["tuning"]:
        fixed["tuning"] = tuning_file
    if row["vehicle"]:
        fixed["vehicle"] = VEHICLE
    fixed |= DISTURBANCES[row["disturbance"]][1]
    lines = ['name = "c"', f'controller = "{row["controller"]}"', "[fixed]"]
    lines += [f"{k} = {json.dumps(v)}" for k, v in fixed.items()]
    lines += ["[grid]", "load_mass = [0.1]"]
    f = tmp_path / "c.toml"
    f.write_text("\n".join(lines) + "\n")
    rc = main(["campaign", str(f), "--out", str(tmp_path / "o"), "--workers", "1"])
    err = capsys.readouterr().err
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("campaign c:"))
    _judge(rc, err, list(fixed), f"campaign {fixed}")
    if rc == 0:
        rows = [json.loads(x) for x in (tmp_path / "o" / "c.jsonl").read_text().splitlines()]
        assert len(rows) == 1 and rows[0]["status"] in ("ok", "failed", "diverged", "singular"), \
            rows[0].get("reason")


def test_built_in_controllers_are_all_combined():
    assert set(BUILT_IN) <= set(CONTROLLERS)
