"""Beyond the paper's disturbances (issue 13): wind, rotor lag, sensors, payloads, the hover case.

Every expected value is analytic (Dryden's formulas, the pendulum frequency, a drift velocity,
a steady-state lift, a Pade factor) or a second derivation (the sympy Lagrangian)."""

from __future__ import annotations

import math

import casadi as ca
import control
import numpy as np
import pytest

from quadadrc.analysis.studies.cases import simulate
from quadadrc.model import payload as pl
from quadadrc.model.params import VehicleParams
from quadadrc.sim.wind import (
    Wind,
    dryden_autocorrelation,
    dryden_parameters,
    dryden_psd,
    dryden_samples,
    wind_sequence,
)

# ---- Dryden turbulence ------------------------------------------------------------------

@pytest.mark.parametrize("axis", ["u", "v", "w"])
def test_dryden_variance_and_autocorrelation_match_the_formulas(axis):
    """A long record (2e5 samples at 0.5 s: about 3300 correlation lengths) has the Dryden
    variance and autocorrelation at lags 0.5 .. 10 s, within 5 % of sigma^2 (the standard
    error of such a record is about 2-3 % of sigma^2)."""
    w = Wind(model="dryden", speed=8.0)
    p = dryden_parameters(w)
    h, n = 0.5, 200_000
    x = dryden_samples(w, n, h, seed=7)[:, "uvw".index(axis)]
    sig, L = p[f"sigma_{axis}"], p[f"L_{axis}"]
    assert abs(x.var() - sig ** 2) < 0.05 * sig ** 2
    for lag in (1, 2, 4, 8, 20):
        r = np.mean(x[:-lag] * x[lag:])
        expected = dryden_autocorrelation(lag * h, sig, L, p["V"], axis)
        assert abs(r - expected) < 0.05 * sig ** 2, (lag, r, expected)


@pytest.mark.parametrize("axis", ["u", "v", "w"])
def test_dryden_spectrum_integrates_to_the_variance_and_is_the_autocorrelations_transform(axis):
    """The one-sided PSD integrates to sigma^2 and its cosine transform is R(tau): the two
    formulas of sim/wind.py agree with each other (quadrature, 1e-3)."""
    from scipy.integrate import quad
    p = dryden_parameters(Wind(model="dryden", speed=6.0))
    sig, L, V = p[f"sigma_{axis}"], p[f"L_{axis}"], p["V"]
    total = quad(lambda om: dryden_psd(om, sig, L, V, axis), 0, np.inf, limit=400)[0]
    assert total == pytest.approx(sig ** 2, rel=1e-3)
    tau = 0.7
    r = quad(lambda om: dryden_psd(om, sig, L, V, axis), 0, np.inf, weight="cos", wvar=tau,
             limit=400)[0]
    assert r == pytest.approx(float(dryden_autocorrelation(tau, sig, L, V, axis)), rel=1e-3)


def test_dryden_low_altitude_scales():
    """MIL-F-8785C low altitude at h = 20 ft (6.1 m): sigma_w = 0.1 W20, L_w = h and
    sigma_u / sigma_w = 1 / (0.177 + 0.000823 h)^0.4, L_u = h / (0.177 + 0.000823 h)^1.2."""
    p = dryden_parameters(Wind(model="dryden", speed=10.0, altitude=20 * 0.3048))
    s = 0.177 + 0.000823 * 20
    assert p["sigma_w"] == pytest.approx(1.0)
    assert p["sigma_u"] == pytest.approx(1.0 / s ** 0.4)
    assert p["L_w"] == pytest.approx(20 * 0.3048)
    assert p["L_u"] == pytest.approx(20 / s ** 1.2 * 0.3048)


def test_wind_is_reproducible_to_the_bit_and_seeded():
    w = Wind(model="dryden", speed=5.0)
    grid = np.arange(0, 10.001, 0.01)
    a, b = wind_sequence(w, grid, 3), wind_sequence(w, grid, 3)
    assert np.array_equal(a, b)
    assert not np.allclose(a, wind_sequence(w, grid, 4))


def test_gust_is_the_one_minus_cosine_pulse_along_the_wind():
    w = Wind(model="gust", speed=2.0, direction=math.pi / 2, gust_amplitude=4.0,
             gust_start=1.0, gust_duration=2.0)
    grid = np.arange(0, 5.001, 0.25)
    seq = wind_sequence(w, grid, 0)
    t = grid[:-1]
    s = (t - 1.0) / 2.0
    along = 2.0 + np.where((s >= 0) & (s <= 1), 2.0 * (1 - np.cos(2 * np.pi * s)), 0.0)
    np.testing.assert_allclose(seq[:, 1], along, atol=1e-12)      # towards +y
    np.testing.assert_allclose(seq[:, 0], 0.0, atol=1e-12)


def test_constant_wind_drifts_the_level_vehicle_at_the_analytic_rate():
    """Level hover in a constant wind: the only horizontal force is the drag on the
    air-relative velocity, so vx(t) = W (1 - exp(-k_f t / m)) exactly; the CSV carries the
    wind columns and the metadata the model."""
    r = simulate("hover", "ladrc", wind="constant", wind_speed=3.0, t_final=10.0)
    assert r.ok
    v = VehicleParams()
    expected = 3.0 * (1 - np.exp(-v.drag * r.t / v.total_mass))
    np.testing.assert_allclose(r["vx"], expected, atol=1e-6)
    np.testing.assert_allclose(r["vy"], 0.0, atol=1e-9)
    assert np.all(r["wind_u"] == 3.0) and r.metadata["wind"]["model"] == "constant"


def test_dryden_run_records_the_wind_and_its_parameters():
    r = simulate("hover", "ladrc", wind="dryden", wind_speed=6.0, t_final=4.0)
    assert r.ok
    p = r.metadata["wind"]
    assert p["sigma_w"] == pytest.approx(0.6) and p["reference_speed"].startswith("W20")
    assert np.std(r["wind_w"]) > 0.05 and abs(np.mean(r["wind_u"]) - 6.0) < 2.0
    assert np.std(r["z"]) > 0                          # the vertical gusts reach the altitude


# ---- suspended payload ----------------------------------------------------------------

def _payload_function():
    q = ca.SX.sym("q", 4)
    F = ca.SX.sym("F", 3)
    mv, mp, length = ca.SX.sym("mv"), ca.SX.sym("mp"), ca.SX.sym("l")
    cable, qdot, _ = pl.payload_accelerations(q, F, mv, mp, length, 1.0)
    acc = (F + cable) / mv - ca.vertcat(0, 0, 9.81)
    return ca.Function("pay", [q, F, mv, mp, length], [ca.vertcat(acc, qdot[2:]), cable])


@pytest.mark.slow
def test_payload_matches_the_sympy_lagrangian_on_random_states():
    from quadadrc.model.payload_sympy import derive
    lag = derive()
    f = _payload_function()
    rng = np.random.default_rng(11)
    for _ in range(100):
        ang, rate = rng.uniform(-1.2, 1.2, 2), rng.uniform(-3, 3, 2)
        F = rng.normal(0, 60, 3)
        mv, mp, length = rng.uniform(1, 10), rng.uniform(0.1, 5), rng.uniform(0.2, 3)
        a = lag(ang, rate, F, mv, mp, length, 9.81)
        b = np.asarray(f(np.r_[ang, rate], F, mv, mp, length)[0]).ravel()
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(a).max()))


def test_payload_hover_tension_is_its_weight():
    f = _payload_function()
    mv, mp = 8.0, 1.5
    acc, cable = f(np.zeros(4), [0, 0, (mv + mp) * 9.81], mv, mp, 1.0)
    np.testing.assert_allclose(np.asarray(cable).ravel(), [0, 0, -mp * 9.81], atol=1e-12)
    np.testing.assert_allclose(np.asarray(acc).ravel(), 0.0, atol=1e-12)


def test_payload_energy_is_conserved_with_drag_and_rotors_off():
    """Lifts zero and drag zero: the vehicle and the swinging payload fall freely and their
    total energy (the Lagrangian's T + V) is conserved by the CasADi model under CVODES."""
    from quadadrc.model.payload_sympy import energy
    from quadadrc.sim.closed_loop import N_DIST, plant_dynamics, plant_state_names
    v = VehicleParams(drag=0.0, payload="suspended", payload_mass=2.0, cable_length=1.5)
    names = plant_state_names(v)
    x = ca.SX.sym("x", len(names))
    t = ca.SX.sym("t")
    xdot, _, _ = plant_dynamics(t, x, ca.DM.zeros(4), ca.DM.zeros(N_DIST), v, v)
    F = ca.integrator("free", "cvodes", {"x": x, "t": t, "ode": xdot}, 0.0,
                      np.linspace(0, 4, 41), {"abstol": 1e-12, "reltol": 1e-12})
    x0 = np.zeros(len(names))
    ix = {n: i for i, n in enumerate(names)}
    x0[ix["z"]], x0[ix["vx"]], x0[ix["vz"]] = 50.0, 1.0, 2.0
    x0[ix["cable_alpha"]], x0[ix["cable_beta"]] = 0.3, 0.8
    x0[ix["cable_alpha_dot"]], x0[ix["cable_beta_dot"]] = -0.5, 1.0
    X = np.asarray(F(x0=x0)["xf"])
    mv = v.total_mass

    def e(col):
        return energy(col[[ix["x"], ix["y"], ix["z"]]], col[[ix["vx"], ix["vy"], ix["vz"]]],
                      col[[ix["cable_alpha"], ix["cable_beta"]]],
                      col[[ix["cable_alpha_dot"], ix["cable_beta_dot"]]], mv, 2.0, 1.5, v.g)
    e0 = e(x0)
    drift = max(abs(e(X[:, k]) - e0) for k in range(X.shape[1]))
    assert drift < 1e-7 * abs(e0)
    assert np.ptp(X[ix["cable_beta"]]) > 0.5         # it did swing


def test_swing_frequency_in_hover_is_the_coupled_pendulums():
    """Level hover held, drag off: the vehicle and the payload swing together at
    sqrt((g / l)(M + m) / M); measured from the zero crossings of the cable angle."""
    M, m, ell = VehicleParams().total_mass, 2.0, 1.2
    r = simulate("hover", "ladrc", payload="suspended", payload_mass=m, cable_length=ell,
                 swing_angle=0.05, drag=0.0, t_final=20.0)
    assert r.ok
    b = r["cable_beta"]
    t = r.t
    i = np.nonzero((b[:-1] < 0) & (b[1:] >= 0))[0]
    tc = t[i] - b[i] * (t[i + 1] - t[i]) / (b[i + 1] - b[i])
    w = 2 * np.pi / np.mean(np.diff(tc))
    assert w == pytest.approx(math.sqrt(9.81 / ell * (M + m) / M), rel=2e-3)
    assert np.all(np.isfinite(r["payload_x"])) and "cable_tension" in r.columns


def test_cable_cut_frees_the_vehicle():
    r = simulate("hover", "ladrc", payload="suspended", payload_mass=1.0, cable_cut_time=5.0,
                 t_final=15.0)
    assert r.ok
    after = r.t > 5.0 + 1e-9
    assert np.all(np.isnan(r["payload_x"][after])) and np.all(r["cable_tension"][after] == 0)
    # Without the payload's weight the lifts end at the vehicle's own hover lift.
    v = VehicleParams()
    np.testing.assert_allclose(r["L1"][-1], v.total_mass * v.g / 4, rtol=1e-3)


# ---- payload drop, rotors, sensors ----------------------------------------------------

def test_drop_is_a_step_in_mass_and_the_lifts_settle_at_the_new_weight():
    r = simulate("hover", "ladrc", drop_time=5.0)
    assert r.ok
    v = VehicleParams()
    lifts = r["L1"] + r["L2"] + r["L3"] + r["L4"]
    assert lifts[r.t < 5.0][-1] == pytest.approx(v.total_mass * v.g, rel=1e-6)
    assert lifts[-1] == pytest.approx(v.vehicle_mass * v.g, rel=1e-3)
    k = np.searchsorted(r.t, 5.0) + 1
    assert r["vz"][k] > 0 > -1e-9                    # lighter at once: it climbs
    assert r.metadata["vehicle"]["release"]["kind"] == "drop"


def test_rotor_lag_enters_the_loop_as_one_over_tau_s_plus_one():
    """The margins of the vehicle with rotor lag: L_lag(jw) = L(jw) / (1 + jw tau) exactly
    (the four lifts lag alike, so the lag commutes with the mixer)."""
    from quadadrc.analysis.linear import linear_model, loop_transfer
    tau = 0.04
    w = np.array([0.5, 3.0, 10.0, 40.0])
    for ch in ("z", "phi"):
        L0 = loop_transfer(linear_model("ladrc", "hover"), ch)
        L1 = loop_transfer(linear_model("ladrc", "hover", motor_tau=tau), ch)
        np.testing.assert_allclose(L1(1j * w), L0(1j * w) / (1 + 1j * w * tau), rtol=1e-6)


def test_sensor_delay_enters_the_loop_as_its_pade_factor():
    from quadadrc.analysis.linear import linear_model, loop_transfer
    d = 0.02
    w = np.array([0.5, 3.0, 10.0, 40.0])
    s = 1j * w
    pade = (1 - s * d / 2 + (s * d) ** 2 / 12) / (1 + s * d / 2 + (s * d) ** 2 / 12)
    L0 = loop_transfer(linear_model("ladrc", "hover"), "theta")
    L1 = loop_transfer(linear_model("ladrc", "hover", sensor_delay=d), "theta")
    np.testing.assert_allclose(L1(s), L0(s) * pade, rtol=1e-6)
    pm0 = control.stability_margins(L0)[1]
    pm1 = control.stability_margins(L1)[1]
    assert pm1 < pm0 - 5                              # the delay costs phase margin


def test_rotor_lag_rate_limit_and_commands_in_the_csv():
    r = simulate("hover", "ladrc", motor_tau=0.05, lift_rate_max=20.0, drop_time=2.0,
                 t_final=6.0)
    assert r.ok and "L1_cmd" in r.columns
    rate = np.diff(r["L1"]) / np.diff(r.t)
    assert np.abs(rate).max() <= 20.0 * (1 + 1e-6)
    assert np.abs(r["L1_cmd"] - r["L1"]).max() > 0.5   # the lifts lag their commands


def test_sensor_bias_moves_the_true_altitude_by_minus_the_bias():
    """The observers track the measured altitude, so the vehicle settles at 6 - bias."""
    r = simulate("hover", "ladrc", sensor_bias_z=0.3, t_final=20.0)
    assert r.ok
    assert r["z"][-1] == pytest.approx(5.7, abs=1e-3)
    assert r["z_meas"][-1] == pytest.approx(6.0, abs=1e-3)


def test_sensor_noise_is_what_the_observers_see_and_the_truth_stays():
    r = simulate("hover", "ladrc", sensor_noise_z=0.02, sensor_noise_att=0.005, t_final=10.0)
    assert r.ok
    e = r["z_meas"] - r["z"]
    assert np.std(e) == pytest.approx(0.02, rel=0.1)
    assert np.std(r["phi_meas"] - r["phi"]) == pytest.approx(0.005, rel=0.1)


def test_sensor_delay_delays_the_measurement():
    """Case 1's smooth altitude rise, measured through a 20 ms delay: z_meas(t) follows
    z(t - 0.02) (the Pade approximation, to 1 % of the step)."""
    d = 0.02
    r = simulate(1, "ladrc", sensor_delay=d, t_final=4.0)
    assert r.ok
    zd = np.interp(r.t - d, r.t, r["z"])
    late = r.t > 0.5
    assert np.abs(r["z_meas"][late] - zd[late]).max() < 0.01 * 6.0
    assert np.abs(r["z_meas"][late] - r["z"][late]).max() > 0.02


def test_sampled_data_mode_samples_the_measured_outputs():
    r = simulate("hover", "ladrc", ts=0.002, sensor_noise_z=0.02, motor_tau=0.03,
                 sensor_delay=0.01, t_final=3.0)
    assert r.ok
    assert np.std(r["z_meas"] - r["z"]) > 0.01


def test_hover_case_starts_at_equilibrium():
    r = simulate("hover", "bp-aladrc", t_final=5.0)
    assert r.ok
    assert np.abs(r["z"] - 6.0).max() < 1e-6
    v = VehicleParams()
    np.testing.assert_allclose(r["L1"], v.total_mass * v.g / 4, rtol=1e-6)


# ---- bad input -------------------------------------------------------------------------

@pytest.mark.parametrize("kw, needle", [
    ({"motor_tau": -0.1}, "motor_tau"),
    ({"cable_length": 0.0, "payload": "suspended"}, "cable_length"),
    ({"drop_time": 30.0}, "drop_time"),
    ({"wind": "hurricane"}, "wind"),
    ({"wind_speed": 0.1, "wind": "dryden"}, "wind_speed"),
    ({"sensor_delay": 2.0}, "sensor_delay"),
    ({"payload": "sling"}, "payload"),
])
def test_bad_disturbance_input_is_refused_naming_the_field(kw, needle):
    with pytest.raises(ValueError, match=needle):
        simulate("hover", "ladrc", **kw)


def test_drag_at_the_centre_of_pressure_tilts_the_vehicle():
    """A wind W along world x on the level vehicle at rest: the drag k_f W acts h above the
    centre of mass, so the pitch acceleration at t = 0 is h k_f W / I_y (and roll 0)."""
    from quadadrc.model.dynamics import plant_rhs
    v = VehicleParams(pressure_center_z=0.1)
    x = np.zeros(12)
    x[2] = 6.0
    f = plant_rhs(0.0, ca.DM(x), ca.DM([v.total_mass * v.g / 4] * 4), ca.DM.zeros(4), v,
                  wind=ca.DM([5.0, 0.0, 0.0]))
    f = np.asarray(f).ravel()
    assert f[10] == pytest.approx(0.1 * v.drag * 5.0 / v.Iy, rel=1e-12)
    assert f[9] == pytest.approx(0.0, abs=1e-15)
    r = simulate("hover", "ladrc", wind="dryden", wind_speed=6.0, pressure_center_z=0.05,
                 t_final=4.0)
    assert r.ok and np.abs(r["theta"]).max() > 1e-5


# ---- the CLI ---------------------------------------------------------------------------

@pytest.mark.parametrize("args, needle", [
    (["--motor-tau", "-0.1"], "--motor-tau"),
    (["--payload", "suspended", "--cable-length", "0"], "--cable-length"),
    (["--case", "hover", "--drop-time", "30"], "--drop-time"),
    (["--wind", "hurricane"], "--wind"),
    (["--case", "hover", "--wind", "dryden", "--wind-speed", "0.2"], "--wind-speed"),
    (["--wind-dir-deg", "400"], "--wind-dir-deg"),
    (["--sensor-delay", "nan"], "--sensor-delay"),
    (["--cable-length", "2"], "--cable-length"),          # without --payload suspended
    (["--case", "hover", "--payload", "suspended", "--cut-time", "25"], "--cut-time"),
    (["--case", "4"], "--case"),
])
@pytest.mark.cli
def test_cli_bad_disturbance_options_exit_2_naming_the_option(tmp_path, capsys, args, needle):
    from quadadrc.cli import main
    with pytest.raises(SystemExit) as e:       # argparse's own refusals
        rc = main(["simulate", "--out", str(tmp_path)] + args)
        raise SystemExit(rc)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "Traceback" not in err[0]
    assert not any(tmp_path.iterdir())         # nothing computed, nothing written


@pytest.mark.cli
def test_cli_hover_with_disturbances_writes_their_columns(tmp_path, capsys):
    from quadadrc.cli import main
    from quadadrc.sim.result import SimResult
    rc = main(["simulate", "--case", "hover", "--out", str(tmp_path), "--t-final", "3",
               "--wind", "gust", "--wind-speed", "2", "--wind-dir-deg", "90",
               "--motor-tau", "0.03", "--sensor-noise", "0.01", "--sensor-noise-deg", "0.2",
               "--sensor-delay", "0.01", "--payload", "suspended", "--swing-deg", "10",
               "--cut-time", "2", "--drop-time", "1.5"])
    assert rc == 0
    r = SimResult.load(tmp_path / "hover" / "ladrc.csv")
    for col in ("wind_u", "wind_v", "wind_w", "L1_cmd", "z_meas", "psi_meas", "payload_x",
                "payload_z", "cable_alpha", "cable_beta", "cable_tension", "rotor_L1"):
        assert col in r.columns, col
    assert r["wind_v"][0] == pytest.approx(2.0) and abs(r["wind_u"][0]) < 1e-12
    assert r["cable_beta"][0] == pytest.approx(math.radians(10))
    m = r.metadata
    assert m["wind"]["model"] == "gust" and m["rotors"]["tau_s"] == 0.03
    assert m["sensors"]["noise_std"]["angles_rad"] == pytest.approx(math.radians(0.2))
    assert m["payload"]["cut_s"] == 2.0 and m["vehicle"]["release"]["t_start"] == 1.5
    assert "hover" in capsys.readouterr().out


def test_campaign_over_wind_and_payload(tmp_path):
    from quadadrc.analysis.studies.campaign import campaign
    run = campaign({"name": "wp", "case": "hover", "controller": "ladrc",
                    "fixed": {"t_final": 2.0, "wind": "dryden", "payload": "suspended"},
                    "grid": {"wind_speed": [2.0, 6.0], "payload_mass": [0.5, 2.0]},
                    "random": {"motor_tau": {"dist": "uniform", "low": 0.005, "high": 0.05}},
                    "samples": 1}, workers=1)
    assert len(run.rows) == 4 and all(r["status"] == "ok" for r in run.rows)
    one = run.rows[0]
    r = simulate("hover", "ladrc", seed=one["seed"], t_final=2.0, wind="dryden",
                 payload="suspended", **one["params"])
    assert r.metrics["z"]["iae"] == pytest.approx(one["metrics"]["z"]["iae"], rel=1e-12)


def test_rank_controllers_rule():
    from quadadrc.analysis.studies.disturbances import Deviation, DisturbanceStudy, rank_controllers
    z = dict.fromkeys(("z", "phi", "theta", "psi"), 0.0)
    devs = [Deviation("a", "p", "ok", z, 1.0, 0.0, 0), Deviation("a", "q", "ok", z, 2.0, 0.0, 0),
            Deviation("b", "p", "ok", z, 8.0, 1.0, 0), Deviation("b", "q", "ok", z, 1.0, 1.0, 0),
            Deviation("c", "p", "ok", z, 1.0, 1.0, 0), Deviation("c", "q", "failed", z, 0, 0, 0)]
    ranks = dict(rank_controllers(DisturbanceStudy(devs, {}, 1.0, {})))
    # p: ratios 1, 8, 1 (b att.), 1, 1 -> (8)^(1/5); q: 2, 1, 1, inf, inf -> inf; a's
    # attitude pair is skipped (nothing tilts)
    assert ranks["p"] == pytest.approx(8 ** (1 / 5))
    assert ranks["q"] == math.inf


def test_lift_noise_is_per_rotor_and_seeded():
    """Ideal rotors: each actual lift is its (clipped) command plus held noise of the stated
    std, independent between rotors; the noise has its own seeded stream."""
    r = simulate("hover", "ladrc", lift_noise_std=0.5, t_final=10.0)
    assert r.ok
    n = np.column_stack([r[f"L{i}"] - np.clip(r[f"L{i}_cmd"], 0, 60.0) for i in range(1, 5)])
    n = n[:-1]                                 # the last sample has no interval of its own
    np.testing.assert_allclose(n.std(axis=0), 0.5, rtol=0.1)
    assert np.abs(np.corrcoef(n.T)[0, 1:]).max() < 0.1
    again = simulate("hover", "ladrc", lift_noise_std=0.5, t_final=10.0)
    assert np.array_equal(again["L1"], r["L1"])


def test_sampled_data_lifts_are_the_actual_lifts():
    """Sampled data with lagging rotors: L1..L4 are the rotor states and L1_cmd.. the held
    commands; with ideal rotors and lift noise, L1 is the held lift plus its noise."""
    r = simulate("hover", "ladrc", ts=0.005, motor_tau=0.05, drop_time=1.0, t_final=2.0)
    assert r.ok
    np.testing.assert_array_equal(r["L1"], r["rotor_L1"])
    assert np.abs(r["L1_cmd"] - r["L1"]).max() > 0.5
    q = simulate("hover", "ladrc", ts=0.01, lift_noise_std=0.3, t_final=5.0)
    assert q.ok and "L1_cmd" not in q.columns
    assert np.std(np.diff(q["L1"])) > 0.2


def test_hook_below_the_centre_of_mass_conserves_energy_momentum_and_angular_momentum():
    """The rigid body, lifts and drag off, with the payload hung 0.3 m below the centre of
    mass and everything spinning: total energy (translation, rotation, payload, gravity),
    the total momentum's rate (m g) and the angular momentum about the system's centre of
    mass are conserved -- three invariants the hook's coupling must respect."""
    from quadadrc.model.dynamics import rotation
    from quadadrc.sim.closed_loop import N_DIST, plant_dynamics, plant_state_names
    v = VehicleParams(kinematics="rigid-body", drag=0.0, payload="suspended", payload_mass=2.0,
                      cable_length=1.2, hook_z=-0.3)
    names = plant_state_names(v)
    ix = {n: i for i, n in enumerate(names)}
    x = ca.SX.sym("x", len(names))
    t = ca.SX.sym("t")
    xdot, _, _ = plant_dynamics(t, x, ca.DM.zeros(4), ca.DM.zeros(N_DIST), v, v)
    grid = np.linspace(0, 3, 31)
    F = ca.integrator("free", "cvodes", {"x": x, "t": t, "ode": xdot}, 0.0, grid,
                      {"abstol": 1e-12, "reltol": 1e-12})
    x0 = np.zeros(len(names))
    x0[ix["z"]], x0[ix["vx"]] = 50.0, 0.5
    x0[ix["phi"]], x0[ix["theta"]] = 0.2, -0.1
    x0[ix["p"]], x0[ix["q"]], x0[ix["r"]] = 0.8, -0.5, 0.3
    x0[ix["cable_alpha"]], x0[ix["cable_beta"]], x0[ix["cable_beta_dot"]] = 0.3, 0.6, 0.7
    X = np.asarray(F(x0=x0)["xf"])
    M, m, ell, g = v.total_mass, 2.0, 1.2, v.g
    J = np.diag([v.Ix, v.Iy, v.Iz])

    def parts(c):
        R = np.asarray(ca.DM(rotation(c[ix["phi"]], c[ix["theta"]], c[ix["psi"]])))
        w = c[[ix["p"], ix["q"], ix["r"]]]
        al, be, dal, dbe = (c[ix[n]] for n in pl.PAYLOAD_STATE_NAMES)
        e = np.array([np.sin(be) * np.cos(al), -np.sin(al), -np.cos(al) * np.cos(be)])
        de = (np.array([-np.sin(be) * np.sin(al), -np.cos(al), np.sin(al) * np.cos(be)]) * dal
              + np.array([np.cos(be) * np.cos(al), 0.0, np.cos(al) * np.sin(be)]) * dbe)
        rh = R @ np.array([0, 0, -0.3])
        r = c[[ix["x"], ix["y"], ix["z"]]]
        v_ = c[[ix["vx"], ix["vy"], ix["vz"]]]
        p_pos = r + rh + ell * e
        p_vel = v_ + R @ np.cross(w, [0, 0, -0.3]) + ell * de
        E = (0.5 * M * v_ @ v_ + 0.5 * w @ J @ w + 0.5 * m * p_vel @ p_vel
             + M * g * r[2] + m * g * p_pos[2])
        com = (M * r + m * p_pos) / (M + m)
        Lam = (np.cross(r - com, M * v_) + np.cross(p_pos - com, m * p_vel) + R @ (J @ w))
        return E, M * v_ + m * p_vel, Lam
    E0, P0, L0 = parts(X[:, 0])
    for k in range(X.shape[1]):
        E, P, L = parts(X[:, k])
        assert abs(E - E0) < 1e-7 * abs(E0)
        np.testing.assert_allclose(P, P0 + (M + m) * np.array([0, 0, -g]) * grid[k], atol=1e-7)
        np.testing.assert_allclose(L, L0, atol=1e-7)
    assert np.ptp(X[ix["p"]]) > 0.1                  # the cable's moment did act


def test_hook_below_the_centre_of_mass_tilts_the_vehicle():
    r = simulate("hover", "ladrc", payload="suspended", payload_mass=1.5, hook_z=-0.2,
                 swing_angle=0.3, t_final=5.0)
    assert r.ok and np.abs(r["theta"]).max() > 1e-3
    z_p = r["z"] - 0.2 - 1.0 * np.cos(r["cable_beta"]) * np.cos(r["cable_alpha"])
    np.testing.assert_allclose(r["payload_z"], z_p, atol=0.02)    # attitude small: ~hook below


def test_the_lag_and_delay_margins_are_the_linear_analyses_of_those_vehicles():
    from quadadrc.analysis.linear import analyse
    from quadadrc.analysis.studies.disturbances import MARGIN_CASES, lag_and_delay_margins
    m = lag_and_delay_margins(["ladrc"])
    assert set(m) == {("ladrc", label) for label in MARGIN_CASES}
    pm = {label: m[("ladrc", label)]["channels"]["phi"]["phase_margin_deg"]
          for label in MARGIN_CASES}
    # a first-order lag and a delay only take phase away
    assert pm["both"] < pm["rotor lag τ = 50 ms"] < pm["ideal rotors and sensors"]
    assert pm["both"] < pm["sensor delay 30 ms"] < pm["ideal rotors and sensors"]
    assert pm["both"] == analyse("ladrc", "hover", motor_tau=0.05,
                                 sensor_delay=0.03)["channels"]["phi"]["phase_margin_deg"]
