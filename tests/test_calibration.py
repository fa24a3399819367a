# The calibration of a channel's bandwidths to a settling time (analysis/studies/calibration.py):
# it finds a tuning whose time is known from an ordinary run, reports an unreachable target as an
# empty set, refuses bad input in one line, and its results are plain data. Reference values are
# computed here with quadadrc.simulate (interpreted, not the calibration's compiled path) or by
# hand, never copied from the calibration's own output.

from __future__ import annotations

import json
import math

import pytest

import quadadrc
from quadadrc.analysis.studies.calibration import (
    Calibration,
    calibrate,
    claims_under,
    settling_time,
)
from quadadrc.analysis.studies.claims import claims_for_case
from quadadrc.controllers import ChannelTuning
from quadadrc.model.params import VehicleParams
from quadadrc.sim.metrics import step_metrics
from quadadrc.validation import InputError

KNOWN = (20.0, 2.5)                           # ladrc's altitude (w0, wc), inside BOX
BOX = {"w0": (5.0, 80.0), "wc": (1.5, 4.0)}


def _simulated(controller, w0, wc, channel="z", b0=1.0):
    """The Case-1 settling time of ``channel`` from an ordinary (interpreted) run."""
    r = quadadrc.simulate(1, controller, **{channel: ChannelTuning(w0, wc, b0)})
    assert r.ok
    return step_metrics(r.t, r[channel], r[f"{channel}_ref"]).settling_time


@pytest.fixture(scope="module")
def known():
    target = _simulated("ladrc", *KNOWN)
    assert target is not None and 1.0 < target < 9.0       # a step that settles in the run
    return target, calibrate("ladrc", target, bounds=BOX, levels=3)


def _cheb(m, w0, wc):
    return max(abs(math.log10(m.w0 / w0)), abs(math.log10(m.wc / wc)))


@pytest.mark.slow
def test_calibration_finds_a_known_tuning(known):
    target, cal = known
    assert cal.reached and cal.reason is None
    assert abs(cal.best.settling_time - target) <= 0.02 * target
    # every member is within the tolerance, and so is an independent rerun of some of them
    assert all(abs(m.settling_time - target) <= 0.05 * target for m in cal.members)
    near = min(cal.members, key=lambda m: _cheb(m, *KNOWN))
    for m in {cal.members[0], cal.members[-1], near}:
        assert abs(_simulated("ladrc", m.w0, m.wc) - target) <= 0.05 * target + 1e-6
    # the known bandwidths lie in the set's ranges and within one coarse cell of a member
    assert cal.w0_range[0] <= KNOWN[0] <= cal.w0_range[1]
    assert cal.wc_range[0] <= KNOWN[1] <= cal.wc_range[1]
    coarse = max(c * 2 ** cal.levels for c in cal.cell)
    assert _cheb(near, *KNOWN) <= coarse + 1e-12
    # b0 is the default (1 for the altitude, docs: default_tuning), and so is the default run
    assert cal.b0 == 1.0
    assert (cal.default.w0, cal.default.wc) == (15.0, 3.0)
    assert cal.n_runs >= cal.n_grid + cal.n_polish and cal.n_grid >= cal.grid[0] * cal.grid[1]


def test_as_dict_is_json_and_repr_is_short():
    target = 2.3
    cal = calibrate("ladrc", target, bounds={"w0": (10.0, 40.0), "wc": (2.0, 4.0)},
                    per_decade=3, levels=1, polish=False, crosscheck=1)
    assert cal.reached
    d = json.loads(json.dumps(cal.as_dict(), allow_nan=False))
    assert d["target_s"] == target and d["n_members"] == len(cal.members) == len(d["members"])
    assert all(isinstance(m["w0"], float) and m["status"] == "ok" for m in d["members"])
    assert d["ranges"]["w0"] == list(cal.w0_range)
    assert d["band_s"] == pytest.approx([0.95 * target, 1.05 * target])
    text = repr(cal)
    assert "\n" not in text and len(text) < 200 and "ladrc" in text


def test_an_unreachable_target_is_an_empty_set_with_the_reason():
    cal = calibrate("ladrc", 0.05, bounds=BOX, per_decade=2, levels=1, polish=False,
                    crosscheck=0)
    assert not cal.reached and cal.members == () and cal.w0_range is None
    assert "0.05 s" in cal.reason and "no tuning" in cal.reason
    assert "nor can any controller" in cal.reason          # 0.05 s is below the lift bound
    assert cal.best is not None and cal.best.settling_time > 1.05 * 0.05
    d = json.loads(json.dumps(cal.as_dict()))
    assert d["reached"] is False and d["members"] == [] and d["reason"] == cal.reason


def test_a_target_beyond_the_run_is_unreachable_too():
    cal = calibrate("ladrc", 50.0, bounds=BOX, per_decade=2, levels=0, polish=False,
                    crosscheck=0)
    assert not cal.reached and "cannot show a settling time beyond it" in cal.reason


@pytest.mark.parametrize("kwargs, name", [
    ({"controller": "no-such"}, "controller"),
    ({"controller": 3}, "controller"),
    ({"controller": "ladrc", "target": 0.0}, "target"),
    ({"controller": "ladrc", "target": -1.0}, "target"),
    ({"controller": "ladrc", "target": math.nan}, "target"),
    ({"controller": "ladrc", "target": math.inf}, "target"),
    ({"controller": "ladrc", "target": "2"}, "target"),
    ({"controller": "ladrc", "channel": "x"}, "channel"),
    ({"controller": "ladrc", "channel": "Z"}, "channel"),
    ({"controller": "ladrc", "target": 2.0, "channel": None}, "channel"),
    ({"controller": "ladrc", "target": None, "channel": "phi"}, "target"),
    ({"controller": "bp-ladrc"}, "target"),
    ({"controller": "ladrc", "tolerance": 0.0}, "tolerance"),
    ({"controller": "ladrc", "bounds": {"w0": (1e-4, 10.0)}}, "bounds['w0']"),
    ({"controller": "ladrc", "bounds": {"wc": (5.0, 2.0)}}, "bounds['wc']"),
    ({"controller": "ladrc", "bounds": {"b0": (1.0, 2.0)}}, "bounds"),
    ({"controller": "ladrc", "levels": -1}, "levels"),
])
def test_bad_input_is_refused_in_one_line_naming_the_parameter(kwargs, name):
    with pytest.raises(InputError) as e:
        calibrate(**kwargs)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(name) and "allowed" in msg


def test_settling_time_refuses_bad_names_too():
    for kw, name in (({"controller": "nope"}, "controller"), ({"channel": "yaw"}, "channel")):
        args = {"controller": "ladrc", "w0": 15.0, "wc": 3.0} | kw
        with pytest.raises(InputError, match=f"^{name} = "):
            settling_time(**args)


def test_a_failed_run_is_counted_and_never_a_member():
    # bp-aladrc diverges with wc_z near the top of the allowed range (a 1000 rad/s PD)
    cal = calibrate("bp-aladrc", 1.5, bounds={"w0": (10.0, 20.0), "wc": (300.0, 1000.0)},
                    per_decade=2, levels=0, polish=False, crosscheck=0)
    assert cal.failed and all(not f.ok for f in cal.failed)
    assert not set(cal.failed) & set(cal.members)
    assert cal.as_dict()["n_failed"] == len(cal.failed)


def test_compiled_and_interpreted_runs_agree():
    for name, w0, wc in (("ladrc", 15.0, 3.0), ("dsadrc", 8.0, 4.4), ("bp-aladrc", 12.0, 3.5)):
        a = settling_time(name, w0, wc, compiled=True)
        b = settling_time(name, w0, wc, compiled=False)
        assert a.settled and b.settled
        assert abs(a.settling_time - b.settling_time) < 1e-6


def test_a_roll_calibration_keeps_the_roll_b0():
    arm = VehicleParams().arm                    # the roll b0 of the default tuning
    target = _simulated("ladrc", 30.0, 5.0, channel="phi", b0=arm)
    cal = calibrate("ladrc", target, "phi", bounds={"w0": (10.0, 60.0), "wc": (2.0, 8.0)},
                    per_decade=4, levels=2, crosscheck=0)
    assert cal.b0 == arm and cal.channel == "phi" and cal.lower_bound is None
    assert cal.reached and abs(cal.best.settling_time - target) <= 0.02 * target


@pytest.mark.slow
def test_claims_under_grades_the_runs_it_says_it_ran():
    box = {"w0": (10.0, 30.0), "wc": (3.0, 4.0)}
    cals = [calibrate(n, t, bounds=box, per_decade=4, levels=1, polish=False, crosscheck=0)
            for n, t in (("bp-aladrc", 1.6), ("dsadrc", 1.8), ("ladrc", 2.0))]
    cu = claims_under(cals, per_controller=2)
    assert all(cu.reached.values())
    # the primary combination's claims, regraded here on ordinary runs of those tunings
    runs = {n: quadadrc.simulate(1, n, z=ChannelTuning(v[0].w0, v[0].wc, 1.0))
            for n, v in cu.tried.items()}
    assert [c.verdict for c in cu.calibrated] == [c.verdict for c in claims_for_case(1, runs)]
    default = claims_for_case(1, {n: quadadrc.simulate(1, n) for n in cu.tried})
    assert [c.verdict for c in cu.default] == [c.verdict for c in default]
    assert {c for c, _, _ in cu.changed} == {d.paper for d, c in zip(default, cu.calibrated,
                                                                       strict=True)
                                              if d.verdict != c.verdict}
    n = math.prod(len(v) for v in cu.tried.values())
    assert cu.n_combinations == n
    assert all(sum(t.values()) == n for t in cu.tally.values())
    assert all(cu.tally[c].get("does not hold") == n for c in cu.fail_for_all)
    json.dumps(cu.as_dict())
    assert "\n" not in repr(cu)


def test_claims_under_needs_the_three_case1_controllers():
    cal = Calibration.__new__(Calibration)        # never read: refused before any run
    with pytest.raises(InputError, match="^calibrations must be exactly"):
        claims_under({"ladrc": cal})
    with pytest.raises(InputError, match="^per_controller = 0"):
        claims_under({}, per_controller=0)
