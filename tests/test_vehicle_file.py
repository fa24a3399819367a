# A user's vehicle in one file (model/vehicle_file.py): read back exactly, refused in one line
# when wrong, and reaching every capability (simulate, linearize, lyapunov, campaign, codegen,
# tune) through the same `vehicle=` the API takes and `--vehicle FILE` on the CLI.
import dataclasses
import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import quadadrc
from quadadrc.analysis.linear import linear_model
from quadadrc.cli import run as run_cli
from quadadrc.files import parse_toml as _toml
from quadadrc.model.params import LoadRelease, VehicleParams
from quadadrc.model.vehicle_file import (
    MAX_VEHICLE_BYTES,
    VEHICLE_FORMAT,
    load_vehicle,
    vehicle_text,
)
from quadadrc.validation import InputError

pytestmark = pytest.mark.cli

ROOT = Path(__file__).resolve().parents[1]
LIGHT = ROOT / "examples" / "light_quad.toml"


def _cli(*args, cwd=None):
    return run_cli(list(args), cwd=cwd)        # in process: no interpreter start per call


def _label(path) -> str:
    return f"{Path(path).stem.replace(' ', '_')}-" + hashlib.sha256(
        vehicle_text(load_vehicle(path)).encode()).hexdigest()[:8]


def test_the_written_file_holds_every_field_and_reads_back_exactly():
    from quadadrc.model.params import VEHICLE_UNITS
    assert set(VEHICLE_UNITS) == {f.name for f in dataclasses.fields(VehicleParams)}
    assert vehicle_text().isascii()
    keys = set(_toml(vehicle_text(), "t"))
    assert keys == {f.name for f in dataclasses.fields(VehicleParams)} - {"release"} | {"format"}
    assert load_vehicle(vehicle_text()) == VehicleParams()


@settings(max_examples=40, deadline=None)
@given(frame=st.floats(0.2, 50.0), load_frac=st.floats(0.0, 1.0), max_load=st.floats(0.0, 20.0),
       inertia=st.tuples(*[st.floats(1e-4, 10.0)] * 3), arm=st.floats(0.001, 10.0),
       margin=st.floats(1.01, 10.0), kin=st.sampled_from(["paper", "rigid-body"]),
       drag=st.floats(0.0, 100.0))
def test_any_valid_vehicle_round_trips_exactly(frame, load_frac, max_load, inertia, arm, margin,
                                               kin, drag):
    load = load_frac * max_load
    v = VehicleParams(vehicle_mass=frame, max_load=max_load, load_mass=load, Ix=inertia[0],
                      Iy=inertia[1], Iz=inertia[2], arm=arm, kinematics=kin, drag=drag,
                      lift_max=margin * (frame + max_load) * 9.8 / 4.0)
    assert load_vehicle(vehicle_text(v)) == v


def test_fields_left_out_keep_the_papers_and_integers_mean_floats():
    v = load_vehicle({"format": VEHICLE_FORMAT, "vehicle_mass": 2, "max_load": 1,
                      "load_mass": 0, "lift_max": 10})
    assert v == VehicleParams(vehicle_mass=2.0, max_load=1.0, load_mass=0.0, lift_max=10.0)
    assert type(v.vehicle_mass) is float


@pytest.mark.parametrize("text, says", [
    ('vehicle_mass = 2.0\n', "format = None"),
    ('format = "quadadrc-vehicle/0"\n', "expected 'quadadrc-vehicle/1'"),
    (f'format = "{VEHICLE_FORMAT}"\nmass = 2.0\n', "'mass' is not a vehicle parameter"),
    (f'format = "{VEHICLE_FORMAT}"\nvehicle_mass = -1.0\n', "vehicle_mass = -1 is out of range"),
    (f'format = "{VEHICLE_FORMAT}"\nvehicle_mass = true\n', "vehicle_mass = True is not a number"),
    (f'format = "{VEHICLE_FORMAT}"\nvehicle_mass = nan\n', "vehicle_mass"),
    (f'format = "{VEHICLE_FORMAT}"\nlift_max = 5.0\n', "lift_max = 5 is out of range"),
    (f'format = "{VEHICLE_FORMAT}"\nkinematics = "rigid"\n', "kinematics = 'rigid' is not known"),
    (f'format = "{VEHICLE_FORMAT}"\n[release]\nkind = "drop"\n', "the case sets the load's "
                                                                     "release"),
    (f'format = "{VEHICLE_FORMAT}"\nrelease = 3\n', "release is not a vehicle parameter here"),
    (f'format = "{VEHICLE_FORMAT}"\nvehicle_mass = 1e308\n', "allowed range [0.01, 50] kg"),
    (f'format = "{VEHICLE_FORMAT}"\nIx = 1e-300\n', "Ix = 1e-300 is out of range"),
    (f'format = "{VEHICLE_FORMAT}"\nmax_load = 1.0\n', "load_mass = 3 is out of range"),
    ('format = "quadadrc-vehicle/1\n', "is not valid TOML"),
])
def test_a_bad_file_is_refused_naming_the_file_and_the_field(tmp_path, text, says):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError) as e:
        load_vehicle(f)
    assert str(f) in str(e.value) and says in str(e.value), str(e.value)


def test_missing_empty_folder_and_oversized_files_are_refused(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("#" * (MAX_VEHICLE_BYTES + 1))
    for spec, says in ((tmp_path / "none.toml", "does not exist"), ("", "is empty"),
                       (tmp_path, "is a folder"), (big, "larger than")):
        with pytest.raises(InputError, match=says):
            load_vehicle(spec)
    with pytest.raises(InputError, match="vehicle must be a VehicleParams or the path"):
        quadadrc.simulate(1, "ladrc", vehicle=3.0)


def test_the_vehicle_reaches_the_plant_trim_lifts_carry_its_weight():
    # Steady-state thrust: at hover each rotor carries m g / 4 of the user's vehicle (an
    # analytic value the trim does not know), and the same through the file and the object.
    v = load_vehicle(LIGHT)
    for spec in (LIGHT, v):
        lm = linear_model("ladrc", "hover", vehicle=spec)
        np.testing.assert_allclose(lm.trim.lifts, v.total_mass * v.g / 4.0, rtol=1e-9)
    paper = linear_model("ladrc", "hover").trim.lifts
    np.testing.assert_allclose(paper, VehicleParams().total_mass * 9.8 / 4.0, rtol=1e-9)


def test_file_and_object_give_the_same_run_and_another_than_the_papers():
    v = load_vehicle(LIGHT)
    a = quadadrc.simulate(1, "ladrc", vehicle=LIGHT, t_final=3.0)
    b = quadadrc.simulate(1, "ladrc", vehicle=v, t_final=3.0)
    p = quadadrc.simulate(1, "ladrc", t_final=3.0)
    np.testing.assert_array_equal(a["z"], b["z"])
    assert a.metadata["vehicle"] == dataclasses.asdict(v)
    assert a.metadata["vehicle_file"] == str(LIGHT) and "vehicle_file" not in b.metadata
    assert np.abs(a["phi"] - p["phi"]).max() > 1e-3


def test_lyapunov_samples_the_vehicles_own_mass_range():
    v = load_vehicle(LIGHT)
    r = quadadrc.lyapunov("exact-observer", samples=200, vehicle=LIGHT)
    lo, hi = v.vehicle_mass, v.vehicle_mass + v.max_load
    assert r["region"]["mass_estimate_kg"] == pytest.approx([lo, hi])
    assert r["region"]["true_mass_kg"] == pytest.approx(list(np.linspace(lo, hi, 5)))
    assert r["fraction_claim_holds"] == 1.0
    # the paper's default is unchanged: 5 to 11 kg
    assert quadadrc.lyapunov("exact-observer", samples=50)["region"]["true_mass_kg"] == \
        [5.0, 6.5, 8.0, 9.5, 11.0]


def test_campaign_reads_the_vehicle_file_beside_it_and_ties_rows_to_its_contents(tmp_path):
    veh = tmp_path / "quad.toml"
    veh.write_text(LIGHT.read_text())
    spec = tmp_path / "c.toml"
    spec.write_text('name = "veh"\ncontroller = "ladrc"\n[fixed]\nvehicle = "quad.toml"\n'
                    't_final = 2.0\n[grid]\nload_mass = [0.0, 0.8]\n')
    out = tmp_path / "out"
    p = _cli("campaign", spec, "--out", out, "--workers", "1", cwd=ROOT)
    assert p.returncode == 0, p.stderr
    rows = [json.loads(line) for line in (out / "veh.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    direct = quadadrc.simulate(1, "ladrc", vehicle=veh, load_mass=0.8, t_final=2.0).metrics
    assert rows[1]["metrics"]["z"]["iae"] == direct["z"]["iae"]
    # The file's contents changed: the rows on disk are of another specification.
    veh.write_text(LIGHT.read_text().replace("Ix = 0.021", "Ix = 0.025"))
    p = _cli("campaign", spec, "--out", out, "--workers", "1", cwd=ROOT)
    assert p.returncode == 2 and "another specification" in p.stderr
    assert p.stderr.count("\n") == 1
    with pytest.raises(InputError, match="vehicle can only be fixed"):
        quadadrc.campaign({"name": "g", "grid": {"vehicle": [str(veh)]}})


def test_cli_vehicle_everywhere_with_its_own_folder_and_kinematics(tmp_path):
    rigid = tmp_path / "rigid quad.toml"
    rigid.write_text(LIGHT.read_text() + 'kinematics = "rigid-body"\n')
    p = _cli("simulate", "--case", "1", "--controller", "all", "--t-final", "2",
             "--vehicle", rigid, "--allocation", "decoupled", "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    folder = tmp_path / "o" / f"case1_vehicle-{_label(rigid)}_rigid-body_decoupled"
    meta = json.loads((folder / "ladrc.json").read_text())
    assert meta["vehicle"]["kinematics"] == "rigid-body" and meta["vehicle"]["Ix"] == 0.021
    assert meta["vehicle_file"] == str(rigid) and "a user's vehicle" in meta["case_title"]
    # the paper's claims are about its vehicle: not graded on this one
    assert "not graded on this one" in (folder / "comparison.md").read_text()
    assert json.loads((folder / "comparison.json").read_text())["claims"] == []
    p = _cli("simulate", "--case", "1", "--controller", "ladrc", "--t-final", "2",
             "--vehicle", rigid, "--kinematics", "paper", "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "o" / f"case1_vehicle-{_label(rigid)}" / "ladrc.json").exists()


def test_two_vehicles_of_one_name_never_share_a_folder(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    a, b = tmp_path / "a" / "quad.toml", tmp_path / "b" / "quad.toml"
    a.write_text(LIGHT.read_text())
    b.write_text(LIGHT.read_text().replace("Ix = 0.021", "Ix = 0.025"))
    for f in (a, b):
        p = _cli("simulate", "--controller", "ladrc", "--t-final", "1", "--vehicle", f,
                 "--out", tmp_path / "o")
        assert p.returncode == 0, p.stderr
    runs = sorted((tmp_path / "o").glob("case1_vehicle-quad-*/ladrc.json"))
    assert len(runs) == 2
    assert {json.loads(r.read_text())["vehicle"]["Ix"] for r in runs} == {0.021, 0.025}


def test_cli_analyses_run_on_the_vehicle_and_say_so(tmp_path):
    v = load_vehicle(LIGHT)
    lin = _cli("linearize", "--controller", "ladrc", "--json", "--vehicle", LIGHT)
    assert lin.returncode == 0, lin.stderr
    lin = json.loads(lin.stdout)
    assert lin["stable"] and lin["vehicle"]["vehicle_mass"] == v.vehicle_mass
    assert lin["trim_lifts"] == pytest.approx([v.hover_lift()] * 4, rel=1e-9)
    ly = _cli("lyapunov", "--samples", "100", "--json", "--vehicle", LIGHT)
    assert ly.returncode == 0, ly.stderr
    ly = json.loads(ly.stdout)
    assert ly["region"]["mass_estimate_kg"] == pytest.approx([1.6, 2.4])
    assert ly["vehicle"]["Ix"] == v.Ix and ly["quadratic"]["vehicle"]["Ix"] == v.Ix
    tu = _cli("tune", "--settling-time", "2", "--channels", "z", "--no-check", "--json",
              "--vehicle", LIGHT)
    assert tu.returncode == 0, tu.stderr
    assert json.loads(tu.stdout)["vehicle"]["vehicle_mass"] == v.vehicle_mass
    p = _cli("codegen", "--controller", "ladrc", "--out", tmp_path / "cg", "--vehicle", LIGHT)
    assert p.returncode == 0, p.stderr
    assert "1.6 kg frame" in (tmp_path / "cg" / "README.md").read_text()
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc:   # the generated step holds this vehicle's numbers: hover at its m g / 4
        exe = tmp_path / "example"
        subprocess.run([cc, "-O2", "-std=c99", "-o", str(exe), str(tmp_path / "cg" / "main.c"),
                        str(tmp_path / "cg" / "quadadrc_controller.c"), "-lm"], check=True)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
        lifts = [float(x) for x in out.split(":")[1].split()[:4]]
        assert lifts == pytest.approx([v.hover_lift()] * 4, rel=1e-9)


def test_campaign_vehicle_option(tmp_path):
    spec = tmp_path / "c.toml"
    spec.write_text('name = "cv"\ncontroller = "ladrc"\n[fixed]\nt_final = 1.0\n'
                    '[grid]\nload_mass = [0.8]\n')
    p = _cli("campaign", spec, "--out", tmp_path / "o", "--workers", "1", "--vehicle", LIGHT)
    assert p.returncode == 0, p.stderr
    row = json.loads((tmp_path / "o" / "cv.jsonl").read_text())
    direct = quadadrc.simulate(1, "ladrc", vehicle=LIGHT, load_mass=0.8, t_final=1.0).metrics
    assert row["metrics"]["z"]["iae"] == direct["z"]["iae"]
    both = tmp_path / "both.toml"
    both.write_text(spec.read_text().replace("[fixed]\n", f'[fixed]\nvehicle = "{LIGHT}"\n'))
    p = _cli("campaign", both, "--out", tmp_path / "o2", "--vehicle", LIGHT)
    assert p.returncode == 2 and "both give the vehicle" in p.stderr


def test_case3_on_a_light_vehicle_names_where_the_load_came_from():
    with pytest.raises(InputError, match=r"the vehicle's load \(0.4 kg, not given here\) is "
                                         r"below Case 3's final load 0.5 kg"):
        quadadrc.simulate(3, "ladrc", vehicle=LIGHT)
    # with a load the release can start from, Case 3 runs on it (the release is the case's)
    r = quadadrc.simulate(3, "ladrc", vehicle=LIGHT, load_mass=0.8, t_final=3.0)
    assert r.ok and r.metadata["vehicle"]["release"]["final_load"] == 0.5


def test_no_quadratic_function_for_a_loop_that_is_not_stable():
    from quadadrc.analysis.lyapunov import quadratic
    q = quadratic("bp-aladrc", op="case1-final", kinematics="rigid-body")
    assert q["exists"] is False and q["max_real_part"] > 0
    assert quadratic("bp-aladrc")["exists"] is True
    with pytest.raises(InputError, match="needs max_load > 0 kg"):
        quadadrc.lyapunov("exact-observer", samples=50,
                          vehicle=VehicleParams(max_load=0.0, load_mass=0.0))


def test_a_release_cannot_leave_more_load_than_there_was():
    with pytest.raises(InputError, match=r"release.final_load = 9 is out of range"):
        VehicleParams(release=LoadRelease(kind="drop", final_load=9.0))


@pytest.mark.parametrize("args, says", [
    (("simulate", "--out", "o", "--vehicle", "nope.toml"), "vehicle file nope.toml does not exist"),
    (("linearize", "--vehicle", "."), "is a folder"),
    (("tune", "--robust", "--vehicle", str(LIGHT), "--kinematics", "rigid-body"),
     "--kinematics does not apply to --robust"),
])
def test_cli_bad_vehicle_is_one_line_exit_2(tmp_path, args, says):
    p = _cli(*args, cwd=tmp_path)
    assert p.returncode == 2 and says in p.stderr, p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_cli_vehicle_prints_a_complete_file_that_reads_back(tmp_path):
    p = _cli("vehicle", "--vehicle", LIGHT)
    assert p.returncode == 0, p.stderr
    assert load_vehicle(p.stdout) == load_vehicle(LIGHT)
    assert set(_toml(p.stdout, "t")) == set(_toml(vehicle_text(), "t"))     # every field
    v = load_vehicle(LIGHT)
    assert f"hover needs {v.total_mass * v.g / 4:.4g} N a rotor" in p.stdout
    assert load_vehicle(_cli("vehicle").stdout) == VehicleParams()


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="POSIX FIFOs")
@pytest.mark.parametrize("what", ["vehicle", "tuning", "campaign"])
def test_a_fifo_or_dev_zero_is_refused_not_read_forever(tmp_path, what):
    # Before the shared reader, a FIFO named as a tuning or campaign file blocked the CLI for
    # ever and /dev/zero filled the memory.
    import os
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    zero = tmp_path / "z.toml"
    zero.symlink_to("/dev/zero")
    for f in (fifo, zero):
        args = {"vehicle": ("simulate", "--out", tmp_path / "o", "--vehicle", f),
                "tuning": ("simulate", "--out", tmp_path / "o", "--tuning", f),
                "campaign": ("campaign", f, "--out", tmp_path / "o")}[what]
        p = _cli(*args)
        assert p.returncode == 2, p.stderr
        assert f"{what} file {f} is not a regular file" in p.stderr


def test_robust_tuning_on_the_vehicle_over_its_own_loads():
    from quadadrc.analysis.robust_tuning import RobustProblem, robust_tune
    v = load_vehicle(LIGHT)
    prob = RobustProblem.build(vehicle=LIGHT, t_final=6.0)
    assert prob.loads == pytest.approx(tuple(np.linspace(0.0, v.max_load, 4)))
    assert prob.vehicle == dataclasses.asdict(v)
    assert [lab for lab, _ in prob.scenarios][-1] == "release 0.4 -> 0.0666667 kg (2-8 s)"
    r = robust_tune(prob)
    opt = r["optimum"]
    # the optimum meets the same strict check as the grid, inside the box, and its margin
    # (closed form, python-control) at every load
    assert opt.feasible and opt.min_phase_margin_deg >= prob.pm_target
    assert 2.0 <= opt.w0 <= 60.0 and 0.5 <= opt.wc <= 10.0
    assert opt.itae < r["default"].itae


def test_help_lists_every_vehicle_field_with_its_unit_and_default():
    from quadadrc.model.params import VEHICLE_UNITS
    doc = VehicleParams.__doc__
    assert doc.index("Attributes") < doc.index("Examples")
    for f in dataclasses.fields(VehicleParams):
        line = next(x for x in doc.splitlines() if x.startswith(f"    {f.name} : "))
        assert f"default {getattr(VehicleParams(), f.name)!r}" in line
        assert VEHICLE_UNITS[f.name] == "-" or f"[{VEHICLE_UNITS[f.name]}]" in line
