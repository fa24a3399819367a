"""The report's tables (issue 24): one quantity per column, numerical noise printed as 0 with
the caption saying below what, Markdown that stays a table; and the long sections' progress,
silent off a terminal. Fast: no section is built, the tables come from fake results."""

from __future__ import annotations

import io
import math
import re

import pytest

from quadadrc.analysis.studies import steps
from quadadrc.reports.document import RESOLUTION, Section, Table, markdown
from quadadrc.reports.sections._common import fmt_to, noise_note, progress_bars
from quadadrc.reports.sections.cases import metrics_tables

DEG = 180 / math.pi


def _channel(sse: float, iae: float = 1.0) -> dict:
    return {"rise_time": 1.0456, "settling_time": 1.6551, "overshoot": 1.94,
            "steady_state_error": sse, "iae": iae}


def _metrics() -> dict:
    # LADRC's steady-state errors are integration noise (1e-12 m, 1e-13 rad); DSADRC's are
    # values (3.04e-8 m is above 1e-9 m, 2e-7 rad = 1.15e-5 deg above 1e-6 deg)
    return {"ladrc": {"z": _channel(-2.06e-12), "phi": _channel(1.84e-13 / DEG),
                      "theta": _channel(-5.52e-12 / DEG), "psi": _channel(2.85e-10 / DEG),
                      "status": "ok", "control_energy": 4.33e4},
            "dsadrc": {"z": _channel(-3.04e-8), "phi": _channel(2e-7),
                       "theta": _channel(0.0), "psi": _channel(-0.002 / DEG),
                       "status": "ok", "control_energy": 4.32e4}}


def _cells(t: Table) -> list[list[str]]:
    return [*t.rows, *t.summary]


def test_noise_prints_as_0_and_the_caption_says_below_what():
    altitude, attitude, runs = metrics_tables(_metrics())
    assert altitude.header[4] == "steady-state error [m]"
    assert [r[4] for r in altitude.rows] == ["0", "-3.04e-08"]
    assert "below 1e-9 m print as 0" in altitude.caption
    assert attitude.header[5] == "steady-state error [deg]"
    ladrc = [r[5] for r in attitude.rows if r[0] == "LADRC"]
    assert ladrc == ["0", "0", "0"]
    dsadrc = [r[5] for r in attitude.rows if r[0] == "DSADRC"]
    assert dsadrc == ["1.15e-05", "0", "-0.002"]
    assert "below 1e-6 deg print as 0" in attitude.caption
    # the other numbers keep their formatting
    assert altitude.rows[0][1:4] == ["1.046", "1.655", "1.94"]
    assert runs.rows == [["LADRC", "ok", "4.33e+04"], ["DSADRC", "ok", "4.32e+04"]]


def test_one_quantity_per_cell_and_valid_markdown():
    for t in metrics_tables(_metrics()):
        for r in _cells(t):
            assert len(r) == len(t.header)
            for c in r:
                assert "|" not in c and not re.search(r"\d / \d", c)
                # a number with its unit in the cell: the unit belongs in the header
                assert not re.fullmatch(r"-?[\d.e+-]+ (m|deg|s|%|m·s|deg·s)", c), c
        lines = t.markdown().split("\n\n")[0].splitlines()
        assert {ln.count("|") for ln in lines} == {len(t.header) + 1}
    md = markdown([Section("x", metrics_tables(_metrics()))])
    assert md.count("print as 0") == 2


def test_the_caption_helpers():
    assert noise_note("deg") == "Values below 1e-6 deg print as 0 (numerical noise, not a value)."
    assert noise_note("relative", (1e-7, "cm"), what="Errors") == (
        "Errors below 1e-9 of a relative error and 1e-7 cm print as 0 (numerical noise, not a "
        "value).")
    assert fmt_to(5.31e-24, ".3g", "deg") == "0" and fmt_to(-2.5e-6, ".2e", "deg") == "-2.50e-06"
    assert fmt_to(RESOLUTION["m"], ".1e", "m") == "1.0e-09"        # at the resolution: a value


def test_the_lyapunov_and_physics_resolutions_are_stated():
    from quadadrc.reports.sections.lyapunov import MARGIN_RESOLUTION
    from quadadrc.reports.sections.physics import RESIDUAL_RESOLUTION
    assert fmt_to(2.79e-13, ".3g", MARGIN_RESOLUTION) == "0"
    assert fmt_to(53.41, ".3g", MARGIN_RESOLUTION) == "53.4"
    assert fmt_to(1.2e-7, ".1e", RESIDUAL_RESOLUTION) == "1.2e-07"


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_silent_off_a_terminal(monkeypatch):
    err = io.StringIO()                   # not a terminal: tqdm's disable=None turns it off
    monkeypatch.setattr("sys.stderr", err)
    bars = progress_bars("rigid-body")
    assert list(steps(bars, range(3), "runs")) == [0, 1, 2]
    bar = bars(None, desc="stages", total=2)
    bar.set_postfix_str("a stage")
    bar.update(2)
    bar.close()
    assert err.getvalue() == ""


def test_progress_on_a_terminal_is_one_line_per_group_and_cleared(monkeypatch):
    term = _Terminal()
    monkeypatch.setattr("sys.stderr", term)
    bars = progress_bars("disturbances")
    assert list(steps(bars, ["a", "b"], "disturbance runs")) == ["a", "b"]
    out = term.getvalue()
    # on one line (carriage returns, no newline), blanked when the group is done
    assert "disturbances: disturbance runs" in out and "0/2" in out and "\n" not in out
    assert out.endswith("\r") and out.rsplit("\r", 2)[-2].strip() == ""


@pytest.mark.parametrize("progress", [None, False])
def test_a_study_is_quiet_by_default(progress, capsys):
    assert list(steps(progress, iter("ab"), "x", total=2)) == ["a", "b"]
    assert capsys.readouterr() == ("", "")


def test_progress_follows_the_builders_quiet(monkeypatch):
    """`quadadrc report --quiet` (build_report without a progress callback): the sections'
    progress lines are off too, even on a terminal."""
    from quadadrc.reports.sections._common import SHOW_PROGRESS
    term = _Terminal()
    monkeypatch.setattr("sys.stderr", term)
    token = SHOW_PROGRESS.set(False)
    try:
        assert list(steps(progress_bars("rigid-body"), ["a", "b"], "runs")) == ["a", "b"]
    finally:
        SHOW_PROGRESS.reset(token)
    assert term.getvalue() == ""
