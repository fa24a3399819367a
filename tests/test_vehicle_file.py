# A user's vehicle in one file (model/vehicle_file.py): read back exactly, refused in one line
# when wrong, and reaching every capability (simulate, linearize, lyapunov, campaign, codegen,
# tune) through the same `vehicle=` the API takes and `--vehicle FILE` on the CLI.
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import quadadrc
from quadadrc.analysis.linear import linear_model
from quadadrc.model.params import LoadRelease, VehicleParams
from quadadrc.model.vehicle_file import (MAX_VEHICLE_BYTES, VEHICLE_FORMAT, load_vehicle,
                                         vehicle_text)
from quadadrc.validation import InputError

ROOT = Path(__file__).resolve().parents[1]
LIGHT = ROOT / "examples" / "light_quad.toml"


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "quadadrc", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def test_paper_vehicle_round_trips_exactly():
    assert load_vehicle(vehicle_text()) == VehicleParams()


@settings(max_examples=40, deadline=None)
@given(frame=st.floats(0.2, 50.0), load_frac=st.floats(0.0, 1.0), max_load=st.floats(0.0, 20.0),
       inertia=st.tuples(*[st.floats(1e-4, 10.0)] * 3), arm=st.floats(0.001, 10.0),
       margin=st.floats(1.01, 10.0), kin=st.sampled_from(["paper", "rigid-body"]),
       release=st.sampled_from(["none", "ramp", "drop"]))
def test_any_valid_vehicle_round_trips_exactly(frame, load_frac, max_load, inertia, arm, margin,
                                               kin, release):
    load = load_frac * max_load
    g = 9.8
    v = VehicleParams(vehicle_mass=frame, max_load=max_load, load_mass=load, Ix=inertia[0],
                      Iy=inertia[1], Iz=inertia[2], arm=arm, kinematics=kin,
                      lift_max=margin * (frame + max_load) * g / 4.0,
                      release=LoadRelease(kind=release, final_load=0.5 * load))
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
    (f'format = "{VEHICLE_FORMAT}"\n[release]\nkind = "ramp"\nt_end = 1.0\n', "release.t_end"),
    (f'format = "{VEHICLE_FORMAT}"\n[release]\nstart = 1.0\n', "release.start is not known"),
    (f'format = "{VEHICLE_FORMAT}"\nrelease = 3\n', "release must be a table"),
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
    rigid.write_text(LIGHT.read_text() + '')
    text = LIGHT.read_text().replace('[release]', 'kinematics = "rigid-body"\n\n[release]')
    rigid.write_text(text)
    p = _cli("simulate", "--case", "1", "--controller", "ladrc", "--t-final", "2",
             "--vehicle", rigid, "--allocation", "decoupled", "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    folder = tmp_path / "o" / "case1_vehicle-rigid_quad_rigid-body_decoupled"
    meta = json.loads((folder / "ladrc.json").read_text())
    assert meta["vehicle"]["kinematics"] == "rigid-body" and meta["vehicle"]["Ix"] == 0.021
    p = _cli("simulate", "--case", "1", "--controller", "ladrc", "--t-final", "2",
             "--vehicle", rigid, "--kinematics", "paper", "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "o" / "case1_vehicle-rigid_quad" / "ladrc.json").exists()
    for args in (("linearize", "--controller", "ladrc", "--json"),
                 ("lyapunov", "--samples", "100", "--json"),
                 ("codegen", "--controller", "ladrc", "--out", tmp_path / "cg"),
                 ("tune", "--settling-time", "2", "--channels", "z", "--no-check")):
        p = _cli(*args, "--vehicle", LIGHT)
        assert p.returncode == 0, (args, p.stderr)
    lin = json.loads(_cli("linearize", "--controller", "ladrc", "--json", "--vehicle",
                          LIGHT).stdout)
    assert lin["stable"]


@pytest.mark.parametrize("args, says", [
    (("simulate", "--out", "o", "--vehicle", "nope.toml"), "vehicle file nope.toml does not exist"),
    (("linearize", "--vehicle", "."), "is a folder"),
    (("tune", "--robust", "--vehicle", str(LIGHT)), "--vehicle does not apply to --robust"),
])
def test_cli_bad_vehicle_is_one_line_exit_2(tmp_path, args, says):
    p = _cli(*args, cwd=tmp_path)
    assert p.returncode == 2 and says in p.stderr, p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_cli_vehicle_prints_a_complete_file_that_reads_back(tmp_path):
    p = _cli("vehicle", "--vehicle", LIGHT)
    assert p.returncode == 0, p.stderr
    assert load_vehicle(p.stdout) == load_vehicle(LIGHT)
    v = load_vehicle(LIGHT)
    assert f"hover needs {v.total_mass * v.g / 4:.4g} N a rotor" in p.stdout
    paper = _cli("vehicle").stdout
    assert load_vehicle(paper) == VehicleParams()
    assert math.isclose(VehicleParams().total_mass, 8.0)
