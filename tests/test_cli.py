import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from quadadrc.cli import main
from quadadrc.cli import run as run_cli
from quadadrc.sim.result import LEADING_COLUMNS, SimResult

pytestmark = pytest.mark.cli

QUADADRC = [str(Path(sys.executable).with_name("quadadrc"))]


def test_simulate_writes_csv_and_metrics(tmp_path, capsys):
    rc = main(["simulate", "--case", "1", "--controller", "ladrc", "--out", str(tmp_path),
               "--verify", "--t-final", "4"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "altitude z" in out and "roll φ" in out and "verification" in out
    csv_path = tmp_path / "case1" / "ladrc.csv"
    with open(csv_path) as fh:
        header = next(csv.reader(fh))
    assert tuple(header[:len(LEADING_COLUMNS)]) == LEADING_COLUMNS
    metrics = json.loads((tmp_path / "case1" / "metrics.json").read_text())["ladrc"]
    for ch in ("z", "phi", "theta", "psi"):
        assert set(metrics[ch]) == {"rise_time", "settling_time", "overshoot",
                                    "steady_state_error", "iae", "itae"}
    assert metrics["control_energy"] > 0 and metrics["verification_deviation"] < 1e-6
    r = SimResult.load(csv_path)
    assert r.t[-1] == pytest.approx(4.0) and r.metadata["settings"]["verify"] is True


def test_load_mass_option(tmp_path):
    assert main(["simulate", "--out", str(tmp_path), "--load-mass", "1.5", "--t-final", "1"]) == 0
    r = SimResult.load(tmp_path / "case1" / "ladrc.csv")
    assert r["load_mass"][0] == 1.5 and r.metadata["vehicle"]["load_mass"] == 1.5


@pytest.mark.parametrize("args, needle", [
    (["--load-mass", "-1"], "--load-mass"),
    (["--load-mass", "abc"], "--load-mass"),
    (["--load-mass", "7"], "--load-mass"),
    (["--case", "9"], "--case"),
    (["--controller", "pid"], "--controller"),
    (["--t-final", "0"], "--t-final"),
    (["--t-final", "-3"], "--t-final"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, needle):
    p = run_cli(["simulate", "--out", str(tmp_path)] + args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr
    assert "allowed" in lines[0] or "choose from" in lines[0]


def test_user_file_is_not_overwritten(tmp_path):
    mine = tmp_path / "case1" / "ladrc.csv"
    mine.parent.mkdir(parents=True)
    mine.write_text("my data\n")
    p = run_cli(["simulate", "--out", str(tmp_path), "--t-final", "1"])
    assert p.returncode == 2 and "--force" in p.stderr and "Traceback" not in p.stderr
    assert mine.read_text() == "my data\n"
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "1", "--force"]) == 0
    assert mine.read_text() != "my data\n"


def test_rerun_overwrites_own_output_and_says_so(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "1"]) == 0
    assert main(["simulate", "--out", str(tmp_path), "--t-final", "1"]) == 0
    assert "overwrote" in capsys.readouterr().out


def test_console_script_version():
    p = subprocess.run(QUADADRC + ["--version"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("quadadrc ")


def test_one_version_string():
    """The version is written once (src/quadadrc/__init__.py); the installed metadata, the
    CLI and the changelog's latest release or its "Unreleased (X)" heading agree with it."""
    import importlib.metadata as md
    import re
    from pathlib import Path

    import quadadrc
    root = Path(__file__).resolve().parents[1]
    assert md.version("quadadrc") == quadadrc.__version__
    assert "version =" not in root.joinpath("pyproject.toml").read_text().split("[project]")[1] \
        .split("[")[0], "pyproject.toml must not write the version again (dynamic)"
    out = subprocess.run(QUADADRC + ["--version"], capture_output=True, text=True).stdout
    assert out.strip() == f"quadadrc {quadadrc.__version__}"
    heads = re.findall(r"^## (?:Unreleased \((\S+)\)|(\S+))", root.joinpath(
        "CHANGELOG.md").read_text(), flags=re.M)
    released = [b for a, b in heads if b]
    assert quadadrc.__version__ in released, (quadadrc.__version__, heads)


def test_controller_all_writes_comparison(tmp_path):
    rc = main(["simulate", "--case", "3", "--controller", "all", "--out", str(tmp_path),
               "--seed", "2"])
    assert rc == 0
    comp = json.loads((tmp_path / "case3" / "comparison.json").read_text())
    assert set(comp["metrics"]) == {"bp-aladrc", "bp-aladrc-nomass"}
    assert comp["claims"] and {c["verdict"] for c in comp["claims"]} <= {
        "holds", "does not hold", "not comparable"}
    md = (tmp_path / "case3" / "comparison.md").read_text()
    assert "BP-ALADRC without mass law" in md and "| the paper says |" in md
    for n in ("bp-aladrc", "bp-aladrc-nomass"):
        r = SimResult.load(tmp_path / "case3" / f"{n}.csv")
        assert r.metadata["seed"] == 2 and "mass_hat" in r.columns and "kp_hat_phi" in r.columns


@pytest.mark.parametrize("args", [["--seed", "-1"], ["--seed", "x"], ["--controller", "nope"]])
def test_bad_seed_and_controller(tmp_path, args):
    p = run_cli(["simulate", "--out", str(tmp_path)] + args)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    if "--controller" in args:
        assert "bp-aladrc" in p.stderr and "dsadrc" in p.stderr   # the valid names are listed


def test_report_shows_a_failed_run_instead_of_crashing(tmp_path):
    from quadadrc.analysis.studies.cases import prepare
    from quadadrc.outdir import OutputDir
    from quadadrc.reports.builder import ReportContext
    from quadadrc.reports.document import markdown as _md
    from quadadrc.reports.sections import section_case
    from quadadrc.sim.simulator import SimSettings, run

    ctx = ReportContext(out=OutputDir(tmp_path), verify=False)
    sc = prepare(3, "bp-aladrc-nomass")
    ctx.cache[(3, "bp-aladrc-nomass", "paper", "paper")] = run(
        sc.closed_loop, SimSettings(t_final=12.0, max_num_steps=2), metadata=sc.metadata)
    sec = section_case(3)(ctx)
    text = _md([sec])
    assert "FAILED runs" in text and "run failed: bp-aladrc-nomass" in text
    assert (tmp_path / "figures" / "case3" / "outputs.png").exists()


def test_linearize_json_has_the_documented_fields():
    p = run_cli(["linearize", "--controller", "ladrc", "--op", "case1-final",
                                   "--json"])
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["trim_residual"] < 1e-9 and res["op"]["name"] == "case1-final"
    fields = {"w0", "wc", "b0", "b", "plant_num", "plant_den", "kp", "kd", "gain_margin",
              "gain_margin_db", "phase_margin_deg", "gain_crossover_rad_s",
              "phase_crossover_rad_s", "bandwidth_rad_s", "ms", "disk_margin",
              "closed_loop_poles", "b_ratio_stable_band"}
    for ch in ("z", "phi", "theta", "psi"):
        assert fields <= set(res["channels"][ch])
        assert all(re < 0 for re, _ in res["channels"][ch]["closed_loop_poles"])


@pytest.mark.parametrize("args", [["--op", "moon"], ["--w0", "0"], ["--w0", "-5"],
                                  ["--op", "custom", "--roll-deg", "80"]])
def test_linearize_bad_input(args):
    p = run_cli(["linearize"] + args)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr


def test_out_below_a_regular_file_is_a_clean_error(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    p = run_cli(["simulate", "--out", str(f / "sub"), "--t-final", "1"])
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--out" in p.stderr


def test_blocked_target_refuses_before_writing(tmp_path):
    mine = tmp_path / "case1" / "dsadrc.csv"
    mine.parent.mkdir(parents=True)
    mine.write_text("mine\n")
    assert main(["simulate", "--case", "1", "--controller", "all", "--out", str(tmp_path),
                 "--t-final", "1"]) == 2
    assert mine.read_text() == "mine\n"
    # refused before anything was simulated or written
    assert not (tmp_path / "case1" / "bp-aladrc.csv").exists()
    assert main(["simulate", "--case", "1", "--controller", "bp-aladrc", "--out", str(tmp_path),
                 "--t-final", "1"]) == 0


def test_case3_load_below_final_load_names_the_option(tmp_path):
    p = run_cli(["simulate", "--case", "3", "--load-mass", "0.2", "--out",
                                   str(tmp_path)])
    assert p.returncode == 2 and "--load-mass = 0.2 is below Case 3's final load" in p.stderr


def test_lyapunov_json_fields():
    p = run_cli(["lyapunov", "--samples", "10000", "--seed", "4", "--json"])
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    for k in ("setting", "samples", "seed", "region", "excluded_radius",
              "fraction_vdot_nonpositive", "fraction_claim_holds", "tolerance", "worst",
              "certified_level"):
        assert k in res
    assert {"state", "vdot", "claim_margin"} <= set(res["worst"])
    assert {"A", "P", "Q", "state_names", "roa_level"} <= set(res["quadratic"])
    assert res["seed"] == 4 and res["fraction_claim_holds"] == 1.0


@pytest.mark.parametrize("args", [["--setting", "proof"], ["--samples", "0"],
                                  ["--region-scale", "-1"]])
def test_lyapunov_bad_input(args):
    p = run_cli(["lyapunov"] + args)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1


def test_codegen_cli_writes_the_files(tmp_path):
    assert main(["codegen", "--controller", "dsadrc", "--out", str(tmp_path), "--ts", "0.002"]) == 0
    for f in ("quadadrc_controller.c", "quadadrc_controller.h", "quadadrc_data.h", "main.c",
              "replay.c", "README.md"):
        assert (tmp_path / f).stat().st_size > 0
    assert "#define QUADADRC_TS 0.002" in (tmp_path / "quadadrc_data.h").read_text()
    p = run_cli(["codegen", "--controller", "bp-ladrc", "--discretization",
                                   "zoh", "--out", str(tmp_path / "x")])
    assert p.returncode == 2 and "use 'euler'" in p.stderr
