"""`quadadrc limits`: the time-optimal bounds of a case from the command line (the library is
analysis/min_time.py, tested in tests/test_min_time.py): its JSON is the API's, the paper's
times are judged, bad input is one line and exit 2 before any solve.

Every solve goes to one cache folder of this module (QUADADRC_CACHE), none to the user's: the
tests after the first solve of a problem read it from there."""

from __future__ import annotations

import json
import time

import pytest

from quadadrc.cli import main

pytestmark = pytest.mark.cli

# One cold altitude-alone solve (both problems) serves the JSON, the API and the table.
COMBINED = ["limits", "--kinematics", "rigid-body", "--channels", "z", "--lift-max", "80"]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("limits_cache")


@pytest.fixture(autouse=True)
def _private_cache(cache, monkeypatch):
    monkeypatch.setenv("QUADADRC_CACHE", str(cache))
    monkeypatch.delenv("QUADADRC_NO_SOLVE_CACHE", raising=False)


def test_options_in_combination_give_the_apis_json(capsys):
    from quadadrc.analysis.min_time import minimum_time
    from quadadrc.analysis.studies.cases import get_case
    assert main(COMBINED + ["--json"]) == 0
    out = capsys.readouterr().out
    d = json.loads(out)                                 # JSON only on stdout
    assert list(d)[:3] == ["case", "channels", "kinematics"]
    for k in ("minimum_time", "settling_time_bound", "lifts", "ok", "arrival", "settling"):
        assert k in d
    assert d["ok"] is True and d["channels"] == ["z"] and d["kinematics"] == "rigid-body"
    assert d["lift_max_N"] == 80.0
    lifts = d["lifts"]
    assert len(lifts) > 10 and all(len(row) == 4 for row in lifts)
    assert all(-1e-9 <= x <= 80.0 + 1e-9 for row in lifts for x in row)
    api = minimum_time(get_case(1), ["z"], kinematics="rigid-body", lift_max=80.0)
    assert d["minimum_time"] == api.minimum_time
    assert d["settling_time_bound"] == api.settling_time_bound
    assert 0 < d["settling_time_bound"] < d["minimum_time"]


def test_the_table_names_the_vehicle_times_check_and_cache(capsys):
    assert main(COMBINED) == 0                          # solved above: from the cache
    out = capsys.readouterr().out
    assert "Case 1, channels z; kinematics rigid-body" in out
    assert "lift_max 80 N per rotor" in out and "thrust-to-weight 4.08" in out
    assert "8 kg at t = 0" in out
    assert "minimum time" in out and "settling-time bound" in out and "residual" in out
    assert "+-0.12 m" in out and "from the cache: yes" in out


@pytest.mark.parametrize("args, needle", [
    (["--channels", ""], "--channels"),
    (["--channels", "x"], "--channels"),
    (["--channels", "z,roll"], "--channels"),
    (["--lift-max", "10"], "--lift-max"),                # below hover with the largest load
    (["--lift-max", "abc"], "--lift-max"),
    (["--lift-max", "1e5"], "--lift-max"),
    (["--case", "9"], "--case"),
    (["--claim", "--case", "3"], "--claim"),
    (["--claim", "--channels", "phi"], "--claim"),
    (["--load-mass", "7"], "--load-mass"),
    (["--case", "3", "--load-mass", "0.2"], "--load-mass"),
    (["--motor-tau", "-1"], "--motor-tau"),
    (["--kinematics", "rigid"], "--kinematics"),
])
def test_bad_input_is_one_line_exit_2_before_any_solve(capsys, args, needle):
    t0 = time.perf_counter()
    assert main(["limits"] + args) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err and "internal error" not in err and out == ""
    assert "allowed" in lines[0] or "choose from" in lines[0] or "takes" in lines[0]
    assert time.perf_counter() - t0 < 3                  # refused before any solve


def test_lift_below_hover_says_the_range(capsys):
    assert main(["limits", "--lift-max", "10"]) == 2
    err = capsys.readouterr().err
    assert "--lift-max = 10 N is below hover" in err and "(26.95, 10000] N" in err


def test_claim_for_another_case_names_the_timed_cases(capsys):
    assert main(["limits", "--claim", "--case", "3"]) == 2
    err = capsys.readouterr().err
    assert "Case 1 only, not Case 3" in err and "allowed with --claim: --case 1" in err


def test_a_failed_solve_is_a_result_with_exit_1(capsys, monkeypatch):
    """Not a crash: the result as JSON with ok false, the reason on stderr, exit 1."""
    from dataclasses import replace

    from quadadrc.analysis import min_time as mt
    real = mt.minimum_time

    def failing(*args, **kw):
        r = real(*args, **kw)
        bad = replace(r.settling, ok=False, status="Maximum_Iterations_Exceeded",
                      message="IPOPT: Maximum_Iterations_Exceeded on 40 intervals")
        return replace(r, settling=bad)
    monkeypatch.setattr(mt, "minimum_time", failing)
    assert main(COMBINED + ["--json"]) == 1              # solved by the first test: cached
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert d["ok"] is False and d["settling"]["ok"] is False
    assert err.strip().splitlines()[-1] == ("quadadrc: limits: the settling solve failed: "
                                            "IPOPT: Maximum_Iterations_Exceeded on 40 "
                                            "intervals")
    assert "Traceback" not in err and "internal error" not in err
    assert main(COMBINED) == 1
    out, err = capsys.readouterr()
    assert "NO" in out and "Maximum_Iterations_Exceeded" in err


def test_claim_json_judges_the_papers_three_times(capsys, monkeypatch):
    # The inverse question itself (three solves, about 25 s cold) is tested in
    # tests/test_min_time.py and, end to end, in the report's physics section
    # (tests/test_report.py); here a stand-in answers (more lift for a shorter time, never
    # below the smallest allowed limit), so that what the command does with the answers is
    # what is checked.
    from quadadrc.analysis.min_time import minimum_time
    from quadadrc.analysis.studies import limits
    from quadadrc.analysis.studies.cases import get_case
    asked = []

    def fake_lift(time, case, channels, *, vehicle=None, use_cache=True):
        asked.append((time, case, tuple(channels), vehicle.lift_max))
        L = max(limits.mt.smallest_lift_max(vehicle), 60.0 + 100.0 * (1.138 - time))
        return L, 4 * L / (vehicle.total_mass * vehicle.g)
    monkeypatch.setattr(limits, "implied_lift", fake_lift)
    bound = minimum_time(get_case(1), ["z"]).settling_time_bound      # the altitude alone, 60 N
    assert main(["limits", "--claim", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["settling_time_bound"] == bound and d["ok"] is True
    claims = {c["controller"]: c for c in d["claims"]}
    assert set(claims) == {"bp-aladrc", "dsadrc", "ladrc"}
    assert all(c["verdict"] in ("does not hold", "not comparable") for c in claims.values())
    bp = claims["bp-aladrc"]
    assert bp["claimed"] == 1.0 and bp["bound"] == bound and 1.0 < bound
    assert bp["verdict"] == "does not hold" and bp["lift_needed"] > 60.0
    assert bp["thrust_to_weight_needed"] > d["thrust_to_weight"]
    assert claims["ladrc"]["verdict"] == "not comparable"        # 2.3 s is above the bound
    assert sorted(asked) == [(1.0, 1, ("z",), 60.0), (1.2, 1, ("z",), 60.0),
                             (2.3, 1, ("z",), 60.0)]
    assert bp["lift_needed"] == pytest.approx(60.0 + 100.0 * 0.138)
