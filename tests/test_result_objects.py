# SimResult as an object: a short repr with SI units, the stated unit convention, to_pandas
# and plot (headless, no pyplot state), for a run that finished and for runs that stopped.
import re
import sys

import numpy as np
import pytest

import quadadrc
from quadadrc.sim.result import CHANNEL_UNITS, SimResult, column_unit, metric_units
from quadadrc.validation import InputError


@pytest.fixture(scope="module")
def ok_run():
    return quadadrc.simulate(1, "ladrc", t_final=3.0)


@pytest.fixture(scope="module")
def failed_run():
    r = quadadrc.simulate(1, "ladrc", t_final=3.0, max_num_steps=2)
    assert r.status == "failed"
    return r


@pytest.fixture(scope="module")
def diverged_run():
    r = quadadrc.simulate(1, "ladrc", t_final=3.0, divergence_bound=3.0)
    assert r.status == "diverged" and 1 < len(r.t) < 601
    return r


# ---- repr ----

_LINE = re.compile(r"^\s+(\w+)\s+rise (\S+)(?: s)?, settling (\S+)(?: s)?, "
                   r"overshoot (\S+) %, IAE (\S+) (\S+)$")


def _metric_lines(text):
    return {m.group(1): m.groups()[1:] for line in text.splitlines()
            if (m := _LINE.match(line))}


def _number(s):
    return None if s == "n/a" else float(s)


def test_repr_is_a_short_summary(ok_run):
    text = repr(ok_run)
    lines = text.splitlines()
    assert len(lines) < 15 and max(map(len, lines)) <= 100
    assert "array(" not in text and "[" not in text
    assert "status ok" in lines[0] and "case 1" in lines[0] and "'ladrc'" in lines[0]
    assert "601 samples" in text and "t = 0 to 3 s" in text
    assert f"{len(ok_run.columns) - 1} columns" in text
    assert "settling" in text
    assert str(ok_run) == text


def test_repr_numbers_are_the_metrics_with_their_si_units(ok_run):
    rows = _metric_lines(repr(ok_run))
    assert list(rows) == list(CHANNEL_UNITS)
    for ch, (rise, settle, over, iae, unit) in rows.items():
        m = ok_run.metrics[ch]
        assert _number(rise) == pytest.approx(m["rise_time"], rel=1e-3)
        assert _number(settle) == pytest.approx(m["settling_time"], rel=1e-3)
        assert _number(over) == pytest.approx(m["overshoot"], rel=1e-3, abs=1e-12)
        assert _number(iae) == pytest.approx(m["iae"], rel=1e-3)
        assert unit == metric_units(ch)["iae"] == ("m·s" if ch == "z" else "rad·s")
    # the issue's example: the roll IAE is shown in rad·s, as result.metrics holds it
    assert _number(rows["phi"][3]) == pytest.approx(0.6525, abs=1e-4)
    assert "N²·s" in repr(ok_run)


def test_repr_of_a_stopped_run_says_why(failed_run, diverged_run):
    text = repr(failed_run)
    assert len(text.splitlines()) < 15 and "status failed" in text
    assert "failed at t = 0 s: CVODES stopped" in text and "1 sample," in text
    assert _metric_lines(text)["z"][1] == "n/a"      # no settling in a run that did not run
    text = repr(diverged_run)
    f = diverged_run.metadata["failure"]
    assert "status diverged" in text and f"{f['state']} = " in text and "bound" in text
    assert f"{len(diverged_run.t)} samples" in text


def test_repr_of_a_hand_made_result_has_no_metrics():
    r = SimResult(columns={"t": np.array([0.0, 1.0]), "z": np.array([0.0, 0.5])})
    assert repr(r).splitlines() == ["SimResult: status ok",
                                    "  2 samples, t = 0 to 1 s; 1 column of states and signals "
                                    "besides t"]


# ---- units ----

def test_metric_units_name_every_key_the_metrics_hold(ok_run):
    for ch in CHANNEL_UNITS:
        assert set(metric_units(ch)) == set(ok_run.metrics[ch])
        assert ok_run.metric_units(ch) == SimResult.metric_units(ch) == metric_units(ch)
    run_wide = set(ok_run.metrics) - set(CHANNEL_UNITS) - {"status", "units"}
    assert run_wide <= set(metric_units())
    assert metric_units("theta")["itae"] == "rad·s²" and metric_units("z")["settling_time"] == "s"
    with pytest.raises(InputError, match="allowed channels: z, phi, theta, psi"):
        metric_units("roll")


def test_column_units_are_si(ok_run):
    assert column_unit("t") == "s" and column_unit("psi_ref") == "rad"
    assert column_unit("phi_dot") == "rad/s" and column_unit("z3_phi") == "rad/s²"
    assert column_unit("u_phi") is None and column_unit("no such column") is None
    # every plant state and reference of the run has one
    for n in ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "L1", "total_mass"):
        assert n in ok_run.columns and column_unit(n) is not None


# ---- to_pandas ----

def test_to_pandas_is_the_trajectory_indexed_by_t(ok_run):
    df = ok_run.to_pandas()
    assert len(df) == len(ok_run.t) == 601
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), ok_run.t)
    assert list(df.columns) == [n for n in ok_run.columns if n != "t"]
    np.testing.assert_array_equal(df["z"].to_numpy(), ok_run["z"])
    np.testing.assert_array_equal(df["phi_ref"].to_numpy(), ok_run["phi_ref"])
    assert df.attrs["case"] == 1 and df.attrs["controller"] == "ladrc"
    assert df.attrs["status"] == "ok" and df.attrs["failure"] is None
    units = df.attrs["units"]
    assert units["t"] == "s" and units["z"] == "m" and units["phi"] == "rad"
    assert units["vz"] == "m/s" and "u_z" not in units
    assert set(units) - {"t"} <= set(df.columns)


def test_to_pandas_is_a_copy(ok_run):
    df = ok_run.to_pandas()
    before = float(ok_run["z"][10])
    df.loc[df.index[10], "z"] = -99.0
    assert float(ok_run["z"][10]) == before


def test_to_pandas_of_a_stopped_run(failed_run):
    df = failed_run.to_pandas()
    assert len(df) == 1 and df.attrs["status"] == "failed"
    assert "CVODES" in df.attrs["failure"]["reason"]


def test_to_pandas_without_pandas_names_the_extra(ok_run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError) as info:
        ok_run.to_pandas()
    msg = str(info.value)
    assert msg == "SimResult.to_pandas needs pandas: pip install 'quadadrc[pandas]'"
    assert "\n" not in msg


# ---- plot ----

def _reference_line(ax):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == "reference"]
    assert len(lines) == 1 and lines[0].get_linestyle() == "--"
    return lines[0]


def test_plot_is_a_figure_with_one_axes_per_channel(ok_run):
    from matplotlib.figure import Figure
    plt = sys.modules.get("matplotlib.pyplot")
    open_before = plt.get_fignums() if plt is not None else []
    fig = ok_run.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "altitude z [m]", "roll φ [deg]", "pitch θ [deg]", "yaw ψ [deg]"]
    assert fig.axes[-1].get_xlabel() == "t [s]"
    assert all(ax.get_legend() is not None for ax in fig.axes)
    assert fig.get_suptitle() == "case 1, ladrc: ok"
    np.testing.assert_allclose(_reference_line(fig.axes[1]).get_ydata(),
                               np.degrees(ok_run["phi_ref"]))
    np.testing.assert_array_equal(_reference_line(fig.axes[0]).get_ydata(), ok_run["z_ref"])
    out = [ln for ln in fig.axes[1].get_lines() if ln.get_label() == "ladrc"]
    np.testing.assert_allclose(out[0].get_ydata(), np.degrees(ok_run["phi"]))
    # not registered with pyplot: nothing leaks into its global list of figures
    plt = sys.modules.get("matplotlib.pyplot")
    assert (plt.get_fignums() if plt is not None else []) == open_before


def test_plot_in_radians(ok_run):
    fig = ok_run.plot(("theta", "z"), degrees=False)
    assert len(fig.axes) == 2
    assert [ax.get_ylabel() for ax in fig.axes] == ["pitch θ [rad]", "altitude z [m]"]
    np.testing.assert_array_equal(_reference_line(fig.axes[0]).get_ydata(),
                                  ok_run["theta_ref"])
    np.testing.assert_array_equal(_reference_line(fig.axes[0]).get_xdata(), ok_run.t)
    assert len(ok_run.plot("psi").axes) == 1


def test_plot_saves_headless(ok_run, tmp_path):
    p = tmp_path / "r.png"
    ok_run.plot(("z",)).savefig(p)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("channels", [("z", "roll"), ("x",), (), ("Z",), (3,)])
def test_plot_refuses_unknown_channels(ok_run, channels):
    with pytest.raises(InputError, match="allowed channels: z, phi, theta, psi"):
        ok_run.plot(channels)


def test_plot_refuses_a_non_bool_degrees(ok_run):
    with pytest.raises(InputError, match="degrees"):
        ok_run.plot(degrees="yes")


def test_plot_of_a_stopped_run(failed_run, diverged_run):
    fig = failed_run.plot()
    assert len(fig.axes) == 4 and fig.get_suptitle() == "case 1, ladrc: failed at t = 0 s"
    fig = diverged_run.plot(degrees=False)
    f = diverged_run.metadata["failure"]
    assert fig.get_suptitle() == f"case 1, ladrc: diverged at t = {f['t']:.4g} s"
    ax = fig.axes[0]
    np.testing.assert_array_equal(_reference_line(ax).get_ydata(), diverged_run["z_ref"])
    marks = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    assert len(marks) == 1 and marks[0].get_xdata()[0] == diverged_run.t[-1]
    assert any("(diverged)" in ln.get_label() for ln in ax.get_lines())


def test_plot_and_column_unit_refuse_bad_arguments_with_an_input_error():
    # probe finding 6: plot(None), plot(5) and column_unit(["z"]) were TypeErrors
    r = SimResult(columns={"t": np.array([0.0, 1.0]), "z": np.array([0.0, 0.5]),
                           "z_ref": np.array([6.0, 6.0])}, metadata={"status": "ok"})
    for bad in (None, 5, {"z"}, b"z"):
        with pytest.raises(InputError, match=r"^plot: channels = .*allowed channels: z, phi, "
                                             r"theta, psi$"):
            r.plot(bad)
    with pytest.raises(InputError, match=r"^plot: channels names 'z' twice"):
        r.plot(("z", "z"))
    assert len(r.plot(["z"]).axes) == 1
    for bad in (["z"], None, 5):
        with pytest.raises(InputError, match=r"^column_unit: name = .*allowed: text"):
            column_unit(bad)
    assert r.column_unit("phi") == SimResult.column_unit("phi") == column_unit("phi") == "rad"
    assert r.column_unit("u_z") is None
    assert "column_unit" in (SimResult.__doc__ or "")


def test_tuning_results_print_their_design_and_checks():
    from quadadrc.analysis.robust_tuning import RobustResult, RobustTuning
    r = quadadrc.tune("ladrc", settling_time=2, check=False)
    text = repr(r)
    assert text.splitlines()[0] == "SpecTuning of 'ladrc' (4 channels):" and len(text) < 600
    z = r.channels["z"]
    assert f"z: w0 {z.w0:.4g}, wc {z.wc:.4g} rad/s" in text
    assert f"PM {r.linear_pm_deg['z']:.1f} deg (full loop)" in text
    point = RobustResult("default", 15.0, 3.0, 1.0, 1.21, {}, 36.29, 0.0, 0, 0.0, False)
    best = RobustResult("gradient", 60.0, 3.451, 1.0, 0.593, {}, 48.6, 0.0, 13, 1.5, True)
    rt = RobustTuning("ladrc", 45.0, (0.0, 3.0, 6.0), (), point, best, best, "Solve_Succeeded",
                      None, 9, {}, None, None)
    lines = repr(rt).splitlines()
    assert lines[0] == ("RobustTuning of 'ladrc' (altitude, PM >= 45 deg over 3 loads; "
                        "converged)")
    assert lines[1].startswith("  default: w0 15, wc 3 rad/s, b0 1; summed ITAE 1.21, "
                               "smallest PM 36.3 deg, infeasible")
    assert lines[2].endswith("feasible, 13 evaluations")
