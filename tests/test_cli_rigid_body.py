# The kinematics and allocation options at the CLI edge: outputs name the physics they used,
# runs on different physics never overwrite each other, the stability map, and bad input.

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from quadadrc.analysis.studies.campaign import Campaign, read_rows, run_campaign
from quadadrc.cli import main
from quadadrc.cli import run as run_cli
from quadadrc.sim.result import SimResult

pytestmark = pytest.mark.cli

QUADADRC = [str(Path(sys.executable).with_name("quadadrc"))]


def _run(args):
    return run_cli(args)                      # in process: no interpreter start per call


def test_simulate_names_the_physics_and_keeps_runs_apart(tmp_path, capsys):
    out = str(tmp_path)
    assert main(["simulate", "--out", out, "--t-final", "3"]) == 0
    assert main(["simulate", "--out", out, "--t-final", "3", "--kinematics", "rigid-body",
                 "--allocation", "decoupled"]) == 0
    assert "kinematics rigid-body, allocation decoupled" in capsys.readouterr().out
    paper = SimResult.load(tmp_path / "case1" / "ladrc.csv")
    rigid = SimResult.load(tmp_path / "case1_rigid-body_decoupled" / "ladrc.csv")
    assert paper.metadata["vehicle"]["kinematics"] == "paper" and "phi_dot" in paper.columns
    assert rigid.metadata["vehicle"]["kinematics"] == "rigid-body"
    assert rigid.metadata["controller"]["allocation"] == "decoupled"
    assert {"p", "q", "r"} <= set(rigid.columns) and "phi_dot" not in rigid.columns
    run = json.loads((tmp_path / "case1_rigid-body_decoupled" / "metrics.json").read_text())
    assert run["ladrc"]["run"]["kinematics"] == "rigid-body"
    assert run["ladrc"]["run"]["allocation"] == "decoupled"


def test_simulate_singular_run_exits_1_and_keeps_its_trajectory(tmp_path):
    p = _run(["simulate", "--out", str(tmp_path), "--kinematics", "rigid-body"])
    assert p.returncode == 1 and "Traceback" not in p.stderr
    r = SimResult.load(tmp_path / "case1_rigid-body" / "ladrc.csv")
    f = r.metadata["failure"]
    assert r.status == "singular" and r.t[-1] < 10.0
    assert p.stderr.strip() == f"quadadrc: ladrc singular at t = {f['t']} s: {f['reason']}"


def test_linearize_json_has_the_whole_loop(tmp_path):
    p = _run(["linearize", "--op", "case1-final", "--kinematics", "rigid-body", "--json"])
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["kinematics"] == "rigid-body" and res["allocation"] == "paper"
    assert res["stable"] is False and res["max_real_part"] > 0
    assert all(len(pair) == 2 for pair in res["closed_loop_poles"])
    p = _run(["linearize", "--op", "case1-final", "--kinematics", "rigid-body", "--allocation",
              "decoupled"])
    assert p.returncode == 0 and "whole loop stable" in p.stdout
    p = _run(["linearize", "--op", "case1-final", "--kinematics", "rigid-body"])
    assert p.returncode == 0 and "whole loop UNSTABLE" in p.stdout


def test_linearize_map_prints_and_writes(tmp_path):
    p = _run(["linearize", "--map", "--map-points", "7", "--kinematics", "rigid-body",
              "--out", str(tmp_path)])
    assert p.returncode == 0, p.stderr
    assert "'#' unstable" in p.stdout and "#" in p.stdout.split("\n", 3)[3]
    name = "stability_map_ladrc_rigid-body_paper"
    assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    res = json.loads((tmp_path / f"{name}.json").read_text())
    assert len(res["max_real_part"]) == 7 and res["kinematics"] == "rigid-body"
    # hover is stable and the Case-1 attitude is not (test_rigid_body_loop), so the boundary
    # along the Case-1 direction lies between them; the printout quotes the same number
    s = res["case1_direction_boundary_scale"]
    assert 0 < s < 1 and f"unstable from {s:.3f} x the Case-1 angles" in p.stdout


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--out", "X", "--kinematics", "euler"], "--kinematics"),
    (["simulate", "--out", "X", "--allocation", "body"], "--allocation"),
    (["linearize", "--op", "custom", "--pitch-deg", "88"], "singular at pitch +-90"),
    (["linearize", "--op", "custom", "--pitch-deg", "91"], "allowed range (-85, 85) deg"),
    (["linearize", "--op", "custom", "--pitch-deg", "nan"], "allowed range (-85, 85) deg"),
    (["linearize", "--op", "custom", "--roll-deg", "90"], "more lift than any rotor gives"),
    (["linearize", "--map", "--discretization", "zoh"], "--map"),
    (["linearize", "--map", "--force"], "--force applies to --out"),
    (["linearize", "--force"], "--out and --force apply to --map"),
    (["simulate", "--out", "X", "--discretization", "zoh"], "give --ts too"),
    (["linearize", "--op", "custom", "--roll-deg", "70", "--pitch-deg", "20"],
     "no equilibrium within the rotor limits"),
    (["linearize", "--map", "--op", "case1-final"], "--map"),
    (["linearize", "--out", "X"], "--out and --force apply to --map"),
    (["linearize", "--map", "--map-points", "1"], "--map-points"),
    (["linearize", "--map", "--map-limit-deg", "85"], "--map-limit-deg"),
    (["lyapunov", "--kinematics", "rigid"], "--kinematics"),
    (["codegen", "--out", "X", "--allocation", "x"], "--allocation"),
])
def test_bad_physics_input_one_line_exit_2(tmp_path, args, needle):
    args = [str(tmp_path / "o") if a == "X" else a for a in args]
    p = _run(args)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr


def test_codegen_carries_the_allocation(tmp_path):
    assert main(["codegen", "--out", str(tmp_path), "--allocation", "decoupled"]) == 0
    assert 'QUADADRC_ALLOCATION "decoupled"' in (tmp_path / "quadadrc_data.h").read_text()
    assert "Allocation: decoupled" in (tmp_path / "README.md").read_text()


def test_lyapunov_on_the_rigid_body():
    p = _run(["lyapunov", "--setting", "full", "--samples", "500", "--kinematics",
              "rigid-body", "--allocation", "decoupled", "--json"])
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert (res["kinematics"], res["allocation"]) == ("rigid-body", "decoupled")
    assert {"p", "q", "r"} <= set(res["worst"]["state"])
    assert res["quadratic"]["kinematics"] == "rigid-body"
    # in the proof's setting the claim holds on the rigid body too (exact cancellation)
    p = _run(["lyapunov", "--samples", "500", "--kinematics", "rigid-body", "--json"])
    assert json.loads(p.stdout)["fraction_claim_holds"] == 1.0


def test_campaign_overrides_kinematics_and_allocation(tmp_path):
    c = Campaign(name="phys", fixed={"t_final": 4.0, "kinematics": "rigid-body"},
                 grid={"allocation": ["paper", "decoupled"]})
    run_campaign(c, tmp_path / "r.jsonl", workers=1, progress=False)
    rows = {r["params"]["allocation"]: r for r in read_rows(tmp_path / "r.jsonl")}
    assert rows["paper"]["status"] == "singular"
    assert rows["decoupled"]["status"] == "ok"
    assert all(rows["decoupled"]["metrics"][ch]["settling_time"] is not None
               for ch in ("z", "phi", "theta", "psi"))
    assert {(r["kinematics"], r["allocation"]) for r in rows.values()} == {
        ("rigid-body", "paper"), ("rigid-body", "decoupled")}
