"""Tuning from specifications (analysis/spec_tuning.py) and tuning files
(controllers/tuning_file.py): the design is checked against python-control's margins of the
full linearised loop and against simulated settling times, which the design never sees."""

from __future__ import annotations

import json

import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.spec_tuning import design_channel, tune_from_specs
from quadadrc.controllers import ChannelTuning
from quadadrc.controllers.tuning_file import load_tuning


@pytest.mark.slow
def test_double_integrator_design_scales_with_the_settling_time():
    """With a = 0 and b0 = b the loop is scale-free: the ratio w0/wc that gives a margin is
    the same for every settling time, and wc scales as 1 / Ts."""
    d1 = design_channel(b=2.0, a=0.0, settling_time=1.0, phase_margin_deg=50.0)
    d2 = design_channel(b=2.0, a=0.0, settling_time=2.0, phase_margin_deg=50.0)
    assert d1.phase_margin_deg == pytest.approx(50.0, abs=1e-6)
    assert d1.w0 / d1.wc == pytest.approx(d2.w0 / d2.wc, rel=1e-6)
    assert d1.wc == pytest.approx(2 * d2.wc, rel=1e-5)
    assert d1.b0 == 2.0 and d1.settling_time == pytest.approx(1.0, rel=1e-6)


@pytest.mark.slow
def test_bandwidth_specification_and_a_fixed_ratio():
    d = design_channel(b=1.0, a=0.03, bandwidth=3.0, phase_margin_deg=35.0, ratio=4.0)
    assert d.w0 / d.wc == pytest.approx(4.0)
    assert d.bandwidth_rad_s == pytest.approx(3.0, rel=1e-4)
    assert d.phase_margin_deg == pytest.approx(35.0, abs=1e-4) and d.b0 >= 1.0
    with pytest.raises(ValueError, match="out of reach at ratio"):
        design_channel(b=1.0, a=0.03, settling_time=2.0, phase_margin_deg=60.0, ratio=4.0)


@pytest.mark.slow
def test_specs_met_on_the_full_linear_loop_and_in_simulation():
    specs = {"z": {"settling_time": 2.5, "phase_margin_deg": 50.0},
             "phi": {"settling_time": 1.2, "phase_margin_deg": 45.0}}
    r = tune_from_specs(specs)
    for ch, sp_ in specs.items():
        assert abs(r.linear_pm_deg[ch] - sp_["phase_margin_deg"]) < 1.0
        assert r.simulated_settling[ch] == pytest.approx(sp_["settling_time"], rel=0.02)
    # The tuning differs from the default (a real change was checked).
    assert r.channels["phi"].wc != pytest.approx(quadadrc.controller("ladrc").params.phi.wc)


@pytest.mark.slow
def test_tuning_file_round_trip(tmp_path):
    r = tune_from_specs({"theta": {"settling_time": 1.0, "phase_margin_deg": 40.0}},
                        check=False)
    f = tmp_path / "t.json"
    f.write_text(json.dumps(r.as_dict()))
    a = quadadrc.simulate(1, "ladrc", tuning=f, t_final=2.0)
    d = r.channels["theta"]
    b = quadadrc.simulate(1, "ladrc", theta=ChannelTuning(w0=d.w0, wc=d.wc, b0=d.b0),
                          t_final=2.0)
    np.testing.assert_array_equal(a["theta"], b["theta"])
    assert not np.array_equal(a["theta"], quadadrc.simulate(1, "ladrc", t_final=2.0)["theta"])
    with pytest.raises(ValueError, match="both"):
        quadadrc.simulate(1, "ladrc", tuning=f, theta=ChannelTuning(w0=10, wc=2, b0=0.15))


@pytest.mark.parametrize("content, needle", [
    ('{"format": "other", "channels": {}}', "format"),
    ('{"format": "quadadrc-tuning/1", "channels": {"roll": {"w0": 1, "wc": 1, "b0": 1}}}',
     "channels.roll"),
    ('{"format": "quadadrc-tuning/1", "channels": {"z": {"w0": 1, "wc": 1}}}', "channels.z"),
    ('{"format": "quadadrc-tuning/1", "channels": {"z": {"w0": 1e9, "wc": 1, "b0": 1}}}',
     "channels.z.w0"),
    ('{"format": "quadadrc-tuning/1", "channels": {"z": {"w0": "9", "wc": 1, "b0": 1}}}',
     "channels.z.w0"),
    ("not json", "not readable JSON"),
    ("[1, 2]", "JSON object"),
])
def test_bad_tuning_files_are_refused_naming_the_file_and_field(tmp_path, content, needle):
    f = tmp_path / "bad.json"
    f.write_text(content)
    with pytest.raises(ValueError, match=needle) as e:
        load_tuning(f)
    assert str(f) in str(e.value)


@pytest.mark.cli
def test_cli_tune_json_then_linearize_with_it(tmp_path, capsys):
    from quadadrc.cli import main
    assert main(["tune", "--settling-time", "1.5", "--phase-margin-deg", "50", "--channels",
                 "phi", "--no-check", "--json"]) == 0
    f = tmp_path / "t.json"
    f.write_text(capsys.readouterr().out)
    assert main(["linearize", "--tuning", str(f), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert abs(res["channels"]["phi"]["phase_margin_deg"] - 50.0) < 1.0
    assert abs(res["channels"]["z"]["phase_margin_deg"] - 50.0) > 5.0     # z kept its tuning
    assert main(["tune", "--phase-margin-deg", "50"]) == 2                  # no time scale
    assert "--settling-time" in capsys.readouterr().err


@pytest.mark.slow
def test_ratio_search_where_the_margin_is_not_monotonic_in_the_ratio():
    # A plant pole a near wc (a light vehicle's yaw: a = drag / Iz = 1.25 1/s) makes the
    # margin dip and rise again with w0/wc (56.6 deg at 1, 49.5 at 4, 69.7 at 200): bisecting
    # [1, 200] alone called 45 and 52 deg "out of reach" although every ratio, or every ratio
    # above about 5, meets them.
    from quadadrc.analysis.spec_tuning import DEFAULT_RATIO, _loop, _pm
    d = design_channel(b=1.0, a=1.25, settling_time=2.0, phase_margin_deg=52.0)
    assert d.phase_margin_deg == pytest.approx(52.0, abs=0.05)
    k = d.w0 / d.wc
    for kk in np.geomspace(k * 1.001, 200.0, 40):   # every faster observer keeps the margin
        assert _pm(_loop(kk * d.wc, d.wc, d.b0, 1.0, 1.25)[0]) >= 52.0 - 0.05
    d45 = design_channel(b=1.0, a=1.25, settling_time=2.0, phase_margin_deg=45.0)
    assert d45.w0 / d45.wc == pytest.approx(DEFAULT_RATIO) and d45.phase_margin_deg > 45.0
    with pytest.raises(ValueError, match=r"out of reach with b0 = b .*at most 69"):
        design_channel(b=1.0, a=1.25, settling_time=2.0, phase_margin_deg=75.0)
