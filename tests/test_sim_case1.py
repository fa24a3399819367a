import json
import math

import numpy as np
import pytest

from quadadrc.analysis.studies.cases import prepare, simulate
from quadadrc.controllers.base import CHANNELS
from quadadrc.sim.result import LEADING_COLUMNS, SimResult
from quadadrc.sim.simulator import SimSettings, run


def test_case1_reaches_all_references_within_2_percent(case1_ladrc):
    r = case1_ladrc
    assert r.status == "ok"
    final = {"z": 6.0, "phi": math.radians(45), "theta": math.radians(35), "psi": math.radians(55)}
    for ch in CHANNELS:
        assert r[f"{ch}_ref"][-1] == pytest.approx(final[ch], rel=1e-15)
        late = r.t >= 5.0
        assert np.all(np.abs(r[ch][late] - final[ch]) <= 0.02 * abs(final[ch])), ch


def test_case1_final_lift_holds_the_tilted_vehicle(case1_ladrc):
    r = case1_ladrc
    c = math.cos(r["phi"][-1]) * math.cos(r["theta"][-1])
    total = sum(r[n][-1] for n in ("L1", "L2", "L3", "L4"))
    assert total == pytest.approx(8.0 * 9.8 / c, rel=0.01)
    assert r["load_mass"][-1] == 3.0


def test_case1_lifts_respect_rotor_limits(case1_ladrc):
    r = case1_ladrc
    L = np.vstack([r[n] for n in ("L1", "L2", "L3", "L4")])
    Lc = np.vstack([r[f"{n}_cmd"] for n in ("L1", "L2", "L3", "L4")])
    assert L.min() >= 0.0 and L.max() <= 60.0
    assert Lc.max() > 60.0          # the Case-1 steps do saturate: the limits are exercised


def test_verify_deviation_below_1e_6(case1_ladrc):
    ver = case1_ladrc.metadata["verification"]
    assert ver["rtol"] == pytest.approx(1e-10) and ver["atol"] == pytest.approx(1e-12)
    assert ver["max_deviation"] < 1e-6


def test_metadata_records_run(case1_ladrc):
    m = case1_ladrc.metadata
    assert m["controller"]["name"] == "ladrc"
    assert m["controller"]["z"]["w0"] > 0
    assert m["integrator"]["plugin"] == "cvodes" and m["integrator"]["stats"]["nsteps"] > 0
    assert m["versions"]["casadi"]
    assert "seed" in m and m["status"] == "ok"


def test_columns_lead_with_the_documented_order(case1_ladrc):
    names = list(case1_ladrc.columns)
    assert tuple(names[:len(LEADING_COLUMNS)]) == LEADING_COLUMNS
    for n in ("vx", "psi_dot", "z1_z", "z3_psi"):
        assert n in names


def test_save_load_round_trip_is_lossless(case1_ladrc, tmp_path):
    case1_ladrc.save(tmp_path / "ladrc.csv")
    back = SimResult.load(tmp_path / "ladrc.csv")
    assert list(back.columns) == list(case1_ladrc.columns)
    for n, v in case1_ladrc.columns.items():
        np.testing.assert_array_equal(back[n], v)
    assert back.metadata == json.loads(json.dumps(case1_ladrc.metadata))


def test_load_mass_override_changes_final_lift():
    r = simulate(1, "ladrc", load_mass=1.0, t_final=6.0)
    c = math.cos(r["phi"][-1]) * math.cos(r["theta"][-1])
    total = sum(r[n][-1] for n in ("L1", "L2", "L3", "L4"))
    # The controller's mass value follows the take-off mass; the LESO removes any residue.
    assert total == pytest.approx(6.0 * 9.8 / c, rel=0.01)


def test_unknown_override_is_rejected():
    with pytest.raises(ValueError, match="unknown override 'masss'"):
        simulate(1, "ladrc", masss=3.0)


def test_solver_failure_keeps_trajectory_and_says_where():
    sc = prepare(1, "ladrc", t_final=1.0)
    r = run(sc.closed_loop, SimSettings(t_final=1.0, max_num_steps=3), metadata=sc.metadata)
    assert r.status == "failed"
    f = r.metadata["failure"]
    assert 0.0 <= f["t"] < 1.0 and "CV_TOO_MUCH_WORK" in f["reason"]
    assert len(r.t) >= 1 and r.t[-1] == pytest.approx(f["t"])
    assert np.all(np.isfinite(r["z"]))


def test_divergence_bound_stops_the_result_at_the_first_violation():
    # A deliberately small bound trips during the Case-1 transient; the kept trajectory ends
    # before the first violation and the failure names the state that crossed it.
    sc = prepare(1, "ladrc")
    cl, meta = sc.closed_loop, sc.metadata
    full = run(cl, SimSettings(), metadata=meta)
    r = run(cl, SimSettings(divergence_bound=5.0), metadata=meta)
    assert r.status == "diverged"
    f = r.metadata["failure"]
    bounded = [n for n in cl.state_names if n not in ("x", "y", "vx", "vy")]
    X = np.column_stack([full[n] for n in bounded])
    k = int(np.argmax((np.abs(X) > 5.0).any(axis=1)))
    assert f["t"] == pytest.approx(full.t[k])
    assert abs(full[f["state"]][k]) > 5.0
    kept = np.column_stack([r[n] for n in bounded])
    assert len(r.t) == k and np.abs(kept).max() <= 5.0


def test_horizontal_drift_is_not_divergence():
    # Holding the Case-1 attitude for long drives x past any bound while tracking is perfect.
    r = simulate(1, "ladrc", t_final=600.0, dt_out=1.0, divergence_bound=1e4)
    assert r.status == "ok" and abs(r["x"][-1]) > 1e4
    assert abs(r["z"][-1] - 6.0) < 1e-9


def test_t_final_must_fit_the_output_grid():
    with pytest.raises(ValueError, match="t_final = 1.0025 is not a whole number"):
        simulate(1, "ladrc", t_final=1.0025)
    with pytest.raises(ValueError, match="t_final = 0.001 is shorter"):
        simulate(1, "ladrc", t_final=0.001)


def test_observers_see_the_saturated_lifts(case1_ladrc):
    # Independent numpy path: from the saturated lifts of the result, rebuild the applied U2
    # and check the LESO's z2' of the roll channel in the closed-loop graph at that instant.
    cl = prepare(1, "ladrc").closed_loop
    r = case1_ladrc
    k = int(np.argmax(r["L1_cmd"] > 60.0 + 1.0))       # a saturated instant
    assert r["L1_cmd"][k] > 61.0 and r["L1"][k] == 60.0
    x = np.array([r[n][k] for n in cl.state_names])
    xdot = np.asarray(cl.rhs(r.t[k], x, np.zeros(4))).ravel()
    L = np.array([r[n][k] for n in ("L1", "L2", "L3", "L4")])
    u2_applied = (-L[0] + L[1] + L[2] - L[3]) / 0.8
    u2_commanded = r["u_phi"][k]
    assert abs(u2_applied - u2_commanded) > 1.0      # saturation really changed the input
    t = cl.controller.tuning("phi")
    i = cl.state_names.index
    e = x[i("phi")] - x[i("z1_phi")]
    expected = x[i("z3_phi")] + t.leso_gains[1] * e + t.b0 * u2_applied
    assert xdot[i("z2_phi")] == pytest.approx(expected, rel=1e-12, abs=1e-9)
