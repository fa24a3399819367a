"""The Python API mirrors the CLI: ``quadadrc.tune`` takes ``quadadrc tune``'s options as
keywords (defaults, refusals, SI units) and returns what the library computes; an unknown
override is refused with the closest allowed names ("did you mean"), the same way from the API,
a campaign and the CLI (quadadrc.validation.unknown_name)."""

from __future__ import annotations

import inspect
import json
import math
import re

import pytest

import quadadrc
from quadadrc.analysis.spec_tuning import CLI_OPTIONS, SpecTuning, tune_from_specs
from quadadrc.validation import InputError, close_names, unknown_name


@pytest.fixture(scope="module")
def z_design():
    return quadadrc.tune(settling_time=2.0, channels=("z",), check=False)


# -- quadadrc.tune ------------------------------------------------------------------------

def test_tune_is_exported_at_the_top_level():
    from quadadrc.analysis import spec_tuning
    assert "tune" in quadadrc.__all__ and quadadrc.tune is spec_tuning.tune


@pytest.mark.slow
def test_tune_designs_z_at_the_default_margin_as_tune_from_specs_does(z_design):
    r = z_design
    assert isinstance(r, SpecTuning) and list(r.channels) == ["z"]
    assert abs(r.linear_pm_deg["z"] - 45.0) < 1.0            # the CLI's default margin
    assert r.simulated_settling == {}                         # check=False: no simulation
    assert r.specs == {"z": {"phase_margin_deg": 45.0, "settling_time": 2.0}}
    ref = tune_from_specs({"z": {"settling_time": 2.0, "phase_margin_deg": 45.0}},
                          check=False)
    for k in ("w0", "wc", "b0"):
        assert r.tuning()["z"][k] == pytest.approx(ref.tuning()["z"][k], rel=1e-12)
    assert r.linear_pm_deg["z"] == pytest.approx(ref.linear_pm_deg["z"], abs=1e-9)


@pytest.mark.slow
def test_a_channel_settling_time_overrides_the_common_one(z_design):
    r = quadadrc.tune(settling_time=2.0, settling_time_z=3.0, channels=("z", "phi"),
                      check=False)
    assert r.specs["z"]["settling_time"] == 3.0 and r.specs["phi"]["settling_time"] == 2.0
    assert r.channels["z"].settling_time == pytest.approx(3.0, rel=1e-6)
    assert r.channels["phi"].settling_time == pytest.approx(2.0, rel=1e-6)
    # slower than the 2 s design of z: wc scales about as 1 / Ts
    assert r.channels["z"].wc < 0.75 * z_design.channels["z"].wc


@pytest.mark.parametrize("kw, named", [
    ({"settling_time": 2.0}, "settling_time"),
    ({"bandwidth": 3.0}, "bandwidth"),
    ({"ratio": 4.0}, "ratio"),
    ({"settling_time_phi": 1.0}, "settling_time_phi"),
    ({"channels": ("z",)}, "channels"),
    ({"kinematics": "rigid-body"}, "kinematics"),
    ({"allocation": "decoupled"}, "allocation"),
    ({"t_final": 3.0}, "t_final"),
])
def test_robust_refuses_what_does_not_apply_naming_the_keyword(kw, named):
    with pytest.raises(InputError) as e:
        quadadrc.tune(robust=True, **kw)
    assert str(e.value).startswith(f"{named} does not apply to robust=True")
    assert "--" not in str(e.value)                 # the keyword's spelling, not the option's


@pytest.mark.parametrize("kw, needle", [
    ({}, r"give settling_time \(or settling_time_CH\) or bandwidth"),
    ({"phase_margin_deg": 50.0}, "give settling_time"),
    ({"settling_time": 2.0, "bandwidth": 3.0}, "not both"),
    ({"settling_time": 200.0}, r"settling_time = 200 is out of range; allowed range "
                               r"\[0.05, 100\] s"),
    ({"settling_time_z": 0.01}, "settling_time_z = 0.01 is out of range"),
    ({"settling_time": 2.0, "phase_margin_deg": 90.0}, "phase_margin_deg = 90 is out of range"),
    ({"settling_time": 2.0, "ratio": 1.0}, "ratio = 1 is out of range"),
    ({"bandwidth": -1.0}, "bandwidth = -1 is out of range"),
    ({"settling_time": 2.0, "channels": ("z", "roll")}, "channels: 'roll' is not a channel"),
    ({"settling_time": 2.0, "channels": ()}, "channels: '' is not a channel"),
    ({"settling_time": 2.0, "robust": 1}, "robust = 1 is not allowed"),
    ({"settling_time": 2.0, "check": "no"}, "check = 'no' is not allowed"),
    ({"settling_time_phi": 1.0, "channels": ("z",)}, "settling_time_phi does nothing"),
])
def test_tune_refuses_bad_options_before_any_work(kw, needle):
    with pytest.raises(InputError, match=needle):
        quadadrc.tune(**kw)


def test_a_misspelt_tune_keyword_gets_the_keyword_suggested():
    with pytest.raises(InputError, match=r"unknown keyword 'settling_tim' .*did you mean "
                                         r"'settling_time'"):
        quadadrc.tune(settling_tim=2.0)


def test_every_option_of_quadadrc_tune_is_a_keyword_of_tune():
    """The mirror is complete: each option of `quadadrc tune` (but --json and --import, the
    command's own) is a keyword of quadadrc.tune or one of its overrides."""
    import argparse

    from quadadrc.cli import _parser
    from quadadrc.sim.api import allowed_overrides
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    options = {o for a in sub.choices["tune"]._actions for o in a.option_strings
               if o.startswith("--")} - {"--help", "--json", "--import"}
    assert options == set(CLI_OPTIONS.values())
    params = set(inspect.signature(quadadrc.tune).parameters)
    for kw in CLI_OPTIONS:
        assert kw in params or kw in allowed_overrides("ladrc"), kw


@pytest.mark.cli
@pytest.mark.slow
def test_the_cli_gives_the_tuning_of_the_api(capsys):
    from quadadrc.cli import main
    assert main(["tune", "--settling-time", "2", "--settling-time-z", "2.5",
                 "--phase-margin-deg", "50", "--channels", "z,phi", "--no-check",
                 "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    api = quadadrc.tune(settling_time=2.0, settling_time_z=2.5, phase_margin_deg=50.0,
                        channels=("z", "phi"), check=False)
    assert set(cli["channels"]) == {"z", "phi"}
    for ch in ("z", "phi"):
        for k in ("w0", "wc", "b0"):
            assert cli["channels"][ch][k] == pytest.approx(api.tuning()[ch][k], rel=1e-12)
    assert cli["specs"] == api.specs
    assert cli == json.loads(json.dumps(api.as_dict()))


@pytest.mark.cli
@pytest.mark.slow
def test_robust_tuning_that_cannot_meet_the_margin_is_the_same_result_in_both(capsys):
    """The robust result object (quickly, on a margin no tuning of the box meets): its
    fields, the keys of robust_tune's dict, and the JSON the CLI prints."""
    from quadadrc.analysis.robust_tuning import RobustTuning
    from quadadrc.cli import main
    lines = []
    r = quadadrc.tune(robust=True, phase_margin_deg=75.0, progress=lines.append)
    assert isinstance(r, RobustTuning) and not r.ok and r.optimum is None
    assert r["infeasible"] is r.infeasible and r.infeasible.target == 75.0
    assert r.pm_target_deg == 75.0 and r.loads_kg == (0.0, 2.0, 4.0, 6.0)
    assert lines and lines[0].startswith("building the scenarios")
    assert main(["tune", "--robust", "--phase-margin-deg", "75", "--json"]) == 1
    cli = json.loads(capsys.readouterr().out)
    assert cli == json.loads(json.dumps(r.as_dict())) and set(cli) == {"robust"}


# -- "did you mean" ----------------------------------------------------------------------

def test_simulate_suggests_the_close_override_on_one_line():
    with pytest.raises(InputError) as e:
        quadadrc.simulate(1, "ladrc", load_mas=2.0)
    msg = str(e.value)
    assert "did you mean 'load_mass'" in msg
    assert msg.startswith("unknown override 'load_mas' for ladrc;")   # still named first
    assert "allowed: " in msg and "t_final" in msg and "\n" not in msg


def test_a_campaign_grid_name_gets_the_suggestion(tmp_path):
    from quadadrc.analysis.studies.campaign import Campaign, load_campaign
    with pytest.raises(InputError, match="unknown override 'load_mas'.*did you mean "
                                         "'load_mass'"):
        Campaign(name="typo", grid={"load_mas": [1.0, 2.0]})
    f = tmp_path / "c.toml"
    f.write_text('name = "typo"\ncontroller = "ladrc"\n[grid]\nload_mas = [1.0, 2.0]\n')
    with pytest.raises(InputError, match="did you mean 'load_mass'"):
        load_campaign(f)


@pytest.mark.cli
def test_the_campaign_command_prints_the_suggestion(tmp_path, capsys):
    from quadadrc.cli import main
    f = tmp_path / "c.toml"
    f.write_text('name = "typo"\ncontroller = "ladrc"\n[grid]\nload_mas = [1.0, 2.0]\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'load_mass'" in err and len(err.strip().splitlines()) == 1


def test_a_name_with_no_close_match_gets_no_suggestion():
    with pytest.raises(InputError) as e:
        quadadrc.simulate(1, "ladrc", xyzzy_plugh=2.0)
    msg = str(e.value)
    assert msg.startswith("unknown override 'xyzzy_plugh' for ladrc; allowed: ")
    assert "did you mean" not in msg


def test_close_names_ignore_case_and_the_cli_dash():
    allowed = ["load_mass", "max_load", "mass", "t_final"]
    assert close_names("Load-Mass", allowed)[0] == "load_mass"
    assert close_names("t_finl", allowed) == ["t_final"]
    assert close_names("zzz", allowed) == [] and close_names(3, allowed) == []
    assert len(close_names("mas", ["mass", "masss", "mast", "mash", "max"])) == 3
    msg = str(unknown_name("key", "colr", ["color", "colour", "size"]))
    assert msg == ("unknown key 'colr'; did you mean 'color' or 'colour'? "
                   "(allowed: color, colour, size)")


def test_every_top_level_name_resolves_and_the_loop_is_ready_for_margin():
    import control as ct

    import quadadrc
    from quadadrc.analysis.linear import analyse
    for name in quadadrc.__all__:
        assert getattr(quadadrc, name) is not None, name
    L = quadadrc.loop_transfer("ladrc", "theta", quadadrc.OperatingPoint(pitch_deg=10.0))
    gm, pm, _, _ = ct.margin(L)
    table = analyse("ladrc", quadadrc.OperatingPoint(theta=math.radians(10.0)))
    assert pm == pytest.approx(table["channels"]["theta"]["phase_margin_deg"], abs=1e-6)


@pytest.mark.cli
@pytest.mark.parametrize("argv, named", [
    (["--settling-time", "2", "--robust"], "--settling-time does not apply to --robust"),
    ([], "give --settling-time (or --settling-time-CH) or --bandwidth"),
    (["--settling-time", "2", "--bandwidth", "3"], "give --settling-time or --bandwidth"),
    (["--channels", "z", "--settling-time", "1", "--settling-time-phi", "2"],
     "--settling-time-phi does nothing"),
    (["--channels", "q", "--settling-time", "2"], "--channels: 'q' is not a channel"),
    (["--robust", "--no-check"], "--no-check does not apply to --robust"),
])
def test_the_cli_s_tune_refusals_name_its_options_not_the_keywords(argv, named):
    from quadadrc.cli import run
    r = run(["tune", *argv])
    assert r.returncode == 2 and named in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not re.search(r"\b(settling_time|phase_margin_deg|robust=)", r.stderr), r.stderr


# -- tune: what it was given, in the caller's terms

def test_tune_with_a_controller_object_keeps_its_name_in_the_tuning_file():
    r = quadadrc.tune(quadadrc.controller("ladrc"), settling_time=2, channels="z", check=False)
    d = json.loads(json.dumps(r.as_dict()))
    assert d["controller"] == "ladrc" and r.controller == "ladrc"


@pytest.mark.parametrize("kw, says", [
    ({"bandwidth": 100}, "bandwidth = 100 rad/s (channel z, ratio 7.01 tuned for the phase "
                         "margin) needs w0 = 1091 rad/s, beyond the allowed range "
                         "[0.001, 1000] rad/s: ask for a lower bandwidth, or give a lower ratio"),
    ({"settling_time": 0.05, "ratio": 50}, "settling_time = 0.05 s (channel z, ratio 50) needs "
                                           "w0 = 6310 rad/s, beyond the allowed range [0.001, "
                                           "1000] rad/s: ask for a longer settling_time or a "
                                           "lower ratio"),
    ({"settling_time": 2, "settling_time_z": 0.05, "ratio": 50},
     "settling_time_z = 0.05 s (channel z, ratio 50) needs w0 = 6310 rad/s"),
])
def test_tune_says_a_too_fast_specification_in_its_own_terms_not_w0s(kw, says):
    with pytest.raises(InputError) as e:
        quadadrc.tune(channels="z", check=False, **kw)
    assert str(e.value) == says or str(e.value).startswith(says)
    assert not str(e.value).startswith("w0 = ")


def test_tune_refuses_check_false_with_robust_and_progress_without():
    with pytest.raises(InputError, match=r"^check=False does not apply to robust=True"):
        quadadrc.tune(robust=True, check=False)
    with pytest.raises(InputError, match=r"^progress applies to robust=True only"):
        quadadrc.tune(settling_time=2, channels="z", check=False, progress=print)


@pytest.mark.cli
def test_the_cli_says_a_too_fast_bandwidth_with_its_options():
    from quadadrc.cli import run
    r = run(["tune", "--bandwidth", "150", "--channels", "z", "--no-check"])
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "--bandwidth = 150 rad/s (channel z" in r.stderr
    assert "ask for a lower --bandwidth, or give a lower --ratio" in r.stderr
