"""What a hostile probe of about 1150 inputs found (issue 20), one test per finding and per
category of input it used: FIFOs, devices, links and link loops, huge integers, deep
nesting, concurrent writers, a planted results link, user files that raise or exit. Each
gives a result or one line naming the file or option, with no traceback, hang, internal
error, data loss or file touched outside the output folder."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.studies.campaign import Campaign, load_campaign, read_rows, run_campaign
from quadadrc.cli import main
from quadadrc.files import MAX_DEPTH, parse_json, parse_toml, read_json
from quadadrc.outdir import MANIFEST, OutputDir
from quadadrc.sim.result import SimResult
from quadadrc.validation import InputError

pytestmark = pytest.mark.cli

QUADADRC = [str(Path(sys.executable).with_name("quadadrc"))]


@contextlib.contextmanager
def within(seconds: int):
    """Fail instead of hanging (a FIFO read would block for ever)."""
    def alarm(*_):
        raise TimeoutError(f"still running after {seconds} s: it hangs")
    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run_cli(capsys, *argv) -> tuple[int, str]:
    """The CLI in process: (exit status, what it wrote to stderr)."""
    with within(120):
        rc = main(list(argv))
    err = capsys.readouterr().err
    return rc, err


def one_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("report:", "tune"))]
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err, err
    return lines[0]


# -- code run where it should not be --------------------------------------------------------

def _evil(tmp_path) -> Path:
    (tmp_path / "evil.py").write_text('open("RAN", "w").close()\n')
    return tmp_path / "evil.py"


def test_campaign_imports_run_only_when_allowed_and_after_the_file_is_checked(tmp_path,
                                                                            capsys,
                                                                            monkeypatch):
    monkeypatch.chdir(tmp_path)
    _evil(tmp_path)
    bad = tmp_path / "c.toml"
    bad.write_text('name = "x"\nimport = ["evil.py"]\n[grid]\nload_mass = [99.0]\n')
    rc, err = run_cli(capsys, "campaign", str(bad), "--out", "o")
    assert rc == 2 and "--allow-imports" in one_line(err) and "evil.py" in err
    rc, err = run_cli(capsys, "campaign", str(bad), "--out", "o", "--allow-imports")
    assert rc == 2 and "grid.load_mass[0]" in one_line(err)       # checked before it runs
    assert not (tmp_path / "RAN").exists()
    with pytest.raises(InputError, match="allow-imports"):
        Campaign(name="x", imports=(str(tmp_path / "evil.py"),), grid={"load_mass": [1.0]})
    assert not (tmp_path / "RAN").exists()
    ok = tmp_path / "ok.toml"
    ok.write_text('name = "x"\nimport = ["evil.py"]\n[fixed]\nt_final = 0.1\n'
                  '[grid]\nload_mass = [1.0]\n')
    c = load_campaign(ok, allow_imports=True)
    assert c.imports and not (tmp_path / "RAN").exists()   # allowed: it runs with the campaign
    run_campaign(c, tmp_path / "r.jsonl", workers=1, progress=False)
    assert (tmp_path / "RAN").exists()


@pytest.mark.parametrize("argv", [
    ["vehicle", "--import", "evil.py"], ["report", "--out", "r", "--import", "evil.py"],
    ["--version", "--import", "evil.py"], ["simulate", "--help", "--import", "evil.py"],
    ["simulate", "--out", "--import", "evil.py"], ["simulate", "--out", "o", "--", "--import",
                                                   "evil.py"]])
def test_import_runs_only_for_a_command_that_takes_it(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    _evil(tmp_path)
    with within(60):
        rc = main(argv)
    capsys.readouterr()
    assert rc in (0, 2) and not (tmp_path / "RAN").exists()


@pytest.mark.parametrize("source, expect, status", [
    ("1 / 0\n", "error in your file .*ZeroDivisionError.*line 1", 2),
    ("def f(:\n", "error in your file .*SyntaxError.*line 1", 2),
    ("import sys\nsys.exit(3)\n", r"error in your file .*sys\.exit\(3\).*line 2", 2),
    ("raise KeyboardInterrupt\n", "interrupted .*ki.py", 130)])
def test_a_user_file_that_raises_or_exits_is_the_user_s_error(tmp_path, capsys, source,
                                                             expect, status):
    import re
    f = tmp_path / ("ki.py" if "Keyboard" in source else "user.py")
    f.write_text(source)
    rc, err = run_cli(capsys, "simulate", "--import", str(f), "--t-final", "0.1", "--out",
                      str(tmp_path / "o"))
    assert rc == status and re.search(expect, one_line(err)), err
    toml = tmp_path / "c.toml"
    toml.write_text(f'name = "c"\nimport = ["{f.name}"]\n[grid]\nload_mass = [1.0]\n')
    rc, err = run_cli(capsys, "campaign", str(toml), "--out", str(tmp_path / "c"),
                      "--allow-imports")
    assert rc == status and re.search(expect, one_line(err)), err


def test_an_empty_cache_variable_is_refused(tmp_path, capsys, monkeypatch):
    from collections import OrderedDict

    from quadadrc.sim import closed_loop
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("QUADADRC_CACHE", "")
    # as in a new process: no graph (and so no library) loaded by an earlier test
    monkeypatch.setattr(closed_loop, "_GRAPHS", OrderedDict())
    rc, err = run_cli(capsys, "simulate", "--compiled", "--t-final", "0.1", "--out", "o")
    assert rc == 2 and "QUADADRC_CACHE" in one_line(err)
    assert not list(tmp_path.glob("*.so"))


# -- files touched where they should not be --------------------------------------------------

def _two_scenarios(tmp_path) -> Path:
    f = tmp_path / "x.toml"
    f.write_text('name = "x"\n[fixed]\nt_final = 0.2\n[grid]\nload_mass = [1.0, 2.0]\n')
    return f


@pytest.mark.parametrize("planted_manifest", [False, True])
def test_rows_are_never_appended_through_a_planted_link(tmp_path, capsys, planted_manifest):
    f = _two_scenarios(tmp_path)
    out = tmp_path / "out"
    assert run_cli(capsys, "campaign", str(f), "--out", str(out), "--workers", "1")[0] == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("keep\n")
    (out / "x.jsonl").unlink()
    (out / "x.jsonl").symlink_to("../victim.txt")
    if planted_manifest:
        (out / MANIFEST).write_text(json.dumps({"generator": "quadadrc",
                                                "files": ["x.jsonl", "x_summary.json"]}))
    rc, err = run_cli(capsys, "campaign", str(f), "--out", str(out), "--workers", "1")
    assert rc == 2 and "symbolic link" in one_line(err)
    assert victim.read_text() == "keep\n"


def test_two_runs_into_one_folder_keep_both(tmp_path):
    # The interleaving of two concurrent runs, made deterministic: both read the folder's
    # manifest before either writes; each then writes its own files and metrics.json.
    a, b = OutputDir(tmp_path), OutputDir(tmp_path)
    a.check("case1/metrics.json")
    b.check("case1/metrics.json")
    a.write_text("case1/ladrc.csv", "t\n")
    a.update_json("case1/metrics.json", lambda old: old | {"ladrc": 1})
    b.check("case1/metrics.json")             # written by quadadrc (a), not the user's
    b.write_text("case1/dsadrc.csv", "t\n")
    b.update_json("case1/metrics.json", lambda old: old | {"dsadrc": 2})
    assert json.loads((tmp_path / "case1/metrics.json").read_text()) == {"ladrc": 1,
                                                                        "dsadrc": 2}
    files = json.loads((tmp_path / MANIFEST).read_text())["files"]
    assert {"case1/ladrc.csv", "case1/dsadrc.csv", "case1/metrics.json"} <= set(files)
    # two campaigns' manifest entries likewise
    c, d = OutputDir(tmp_path), OutputDir(tmp_path)
    c.record("one.jsonl")
    d.record("two.jsonl")
    assert {"one.jsonl", "two.jsonl"} <= set(OutputDir(tmp_path).known)


def test_two_simulate_processes_at_once_keep_both(tmp_path):
    out = tmp_path / "cs"
    procs = [subprocess.Popen(QUADADRC + ["simulate", "--controller", n, "--t-final", "1",
                                          "--out", str(out)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for n in ("ladrc", "dsadrc")]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    metrics = json.loads((out / "case1" / "metrics.json").read_text())
    assert {"ladrc", "dsadrc"} <= set(metrics)
    files = set(json.loads((out / MANIFEST).read_text())["files"])
    assert {"case1/ladrc.csv", "case1/dsadrc.csv"} <= files


def test_a_long_vehicle_file_name_is_shortened_in_the_folder_label(tmp_path, capsys):
    from quadadrc.model.vehicle_file import vehicle_text
    f = tmp_path / ("v" * 245 + ".toml")
    f.write_text(vehicle_text())
    rc, err = run_cli(capsys, "simulate", "--vehicle", str(f), "--t-final", "0.1", "--out",
                      str(tmp_path / "o"))
    assert rc == 0, err
    (folder,) = [p for p in (tmp_path / "o").iterdir() if p.is_dir()]
    assert len(folder.name) < 80 and folder.name.startswith("case1_vehicle-vvvv")


def test_a_full_disk_names_the_file(tmp_path, capsys, monkeypatch):
    real = Path.write_bytes

    def full(self, data):
        if self.name.endswith(".part") and "ladrc.csv" in self.name:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, data)
    monkeypatch.setattr(Path, "write_bytes", full)
    rc, err = run_cli(capsys, "simulate", "--t-final", "0.1", "--out", str(tmp_path))
    assert rc == 1 and "No space left" in one_line(err) and "ladrc.csv" in err


# -- hangs and internal errors on files that are not what they seem --------------------------

def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def test_fifos_devices_and_links_in_place_of_files(tmp_path, capsys):
    r = SimResult(columns={"t": np.array([0.0, 1.0]), "z": np.array([0.0, 1.0])})
    r.save(tmp_path / "r.csv")
    for name in ("r.json", "r.csv"):
        (tmp_path / name).unlink()
        _fifo(tmp_path / name)
        with within(20), pytest.raises(InputError, match="not a regular file"):
            SimResult.load(tmp_path / "r.csv")
        (tmp_path / name).unlink()
        r.save(tmp_path / "r.csv")
    for where in ("manifest", "metrics", "zero"):
        out = tmp_path / where
        assert run_cli(capsys, "simulate", "--t-final", "0.1", "--out", str(out))[0] == 0
        if where == "manifest":
            (out / MANIFEST).unlink()
            _fifo(out / MANIFEST)
        elif where == "metrics":
            (out / "case1" / "metrics.json").unlink()
            _fifo(out / "case1" / "metrics.json")
        else:
            (out / MANIFEST).unlink()
            (out / MANIFEST).symlink_to("/dev/zero")
        rc, err = run_cli(capsys, "simulate", "--t-final", "0.1", "--out", str(out))
        assert rc == 2 and ("regular file" in one_line(err) or "symbolic link" in err)
    rc, err = run_cli(capsys, "simulate", "--tuning", "/dev/zero", "--t-final", "0.1",
                      "--out", str(tmp_path / "z"))
    assert rc == 2 and "not a regular file" in one_line(err)
    # a results file that is a FIFO, and one that is /dev/zero, are refused by name
    _fifo(tmp_path / "rows.jsonl")
    with within(20), pytest.raises(InputError, match="rows.jsonl"):
        read_rows(tmp_path / "rows.jsonl")


def test_an_output_folder_that_is_a_link_loop(tmp_path, capsys):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for out in ("a", "a/sub"):
        rc, err = run_cli(capsys, "simulate", "--t-final", "0.1", "--out", str(tmp_path / out))
        assert rc == 2 and "loop of symbolic links" in one_line(err)


def _tuning(w0) -> str:
    return ('{"format": "quadadrc-tuning/1", "channels": {"z": {"w0": ' + w0
            + ', "wc": 1, "b0": 1}}}')


@pytest.mark.parametrize("digits", [400, 5000])
def test_huge_integers(tmp_path, capsys, digits):
    big = "9" * digits
    (tmp_path / "t.json").write_text(_tuning(big))
    rc, err = run_cli(capsys, "simulate", "--tuning", str(tmp_path / "t.json"), "--t-final",
                      "0.1", "--out", str(tmp_path / "o"))
    assert rc == 2 and "t.json" in one_line(err)
    (tmp_path / "v.toml").write_text(f'format = "quadadrc-vehicle/1"\nIx = {big}\n')
    rc, err = run_cli(capsys, "vehicle", "--vehicle", str(tmp_path / "v.toml"))
    assert rc == 2 and "v.toml" in one_line(err)
    out = tmp_path / "o2"
    assert run_cli(capsys, "simulate", "--t-final", "0.1", "--out", str(out))[0] == 0
    (out / MANIFEST).write_text('{"generator": "quadadrc", "files": [], "n": ' + big + "}")
    rc, err = run_cli(capsys, "simulate", "--t-final", "0.1", "--out", str(out))
    assert rc == 2 and MANIFEST in one_line(err)
    r = SimResult(columns={"t": np.array([0.0, 1.0])}, metadata={"n": 1})
    r.save(tmp_path / "r.csv")
    meta = (tmp_path / "r.json").read_text().replace('"n": 1', f'"n": {big}')
    (tmp_path / "r.json").write_text(meta)
    with pytest.raises(InputError, match="r.json"):
        SimResult.load(tmp_path / "r.csv")
    # in the API: a number, however many digits, is out of range, never an OverflowError
    with pytest.raises(InputError, match="load_mass = an integer of"):
        quadadrc.simulate(1, "ladrc", load_mass=10 ** digits)


def test_deep_nesting(tmp_path, capsys):
    deep = "[" * 100000 + "]" * 100000
    (tmp_path / "t.json").write_text('{"format": ' + deep + "}")
    rc, err = run_cli(capsys, "simulate", "--tuning", str(tmp_path / "t.json"), "--t-final",
                      "0.1", "--out", str(tmp_path / "o"))
    assert rc == 2 and "nests deeper" in one_line(err)
    (tmp_path / "v.toml").write_text("format = " + deep + "\n")
    rc, err = run_cli(capsys, "vehicle", "--vehicle", str(tmp_path / "v.toml"))
    assert rc == 2 and "nests deeper" in one_line(err)
    (tmp_path / "c.toml").write_text('name = "c"\n[fixed]\nx = ' + deep + "\n")
    rc, err = run_cli(capsys, "campaign", str(tmp_path / "c.toml"), "--out", str(tmp_path / "c"))
    assert rc == 2 and "nests deeper" in one_line(err)
    r = SimResult(columns={"t": np.array([0.0, 1.0])})
    r.save(tmp_path / "r.csv")
    meta = json.loads((tmp_path / "r.json").read_text())
    (tmp_path / "r.json").write_text(json.dumps(meta)[:-1] + ', "x": ' + deep + "}")
    with pytest.raises(InputError, match="nests deeper"):
        SimResult.load(tmp_path / "r.csv")
    # a results file's deep line is skipped, not a crash; a shallow one is kept
    (tmp_path / "rows.jsonl").write_text(deep + "\n")
    assert read_rows(tmp_path / "rows.jsonl") == []
    # the bound is the documented one: MAX_DEPTH levels parse, one more does not
    assert parse_json("[" * MAX_DEPTH + "]" * MAX_DEPTH, "x") is not None
    with pytest.raises(InputError):
        parse_toml("a = " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "x")


def test_a_file_larger_than_its_kind_is_refused_before_it_is_read(tmp_path):
    f = tmp_path / "big.json"
    with open(f, "wb") as fh:
        fh.truncate(1 << 40)                      # a terabyte, sparse: never read
    with within(10), pytest.raises(InputError, match="larger than"):
        read_json(f, "tuning file", 1 << 20)


# -- SimResult.load checks what a run guarantees ---------------------------------------------

def _rewrite(csv: Path, edit_csv=None, edit_meta=None) -> None:
    """Edit a saved result and recompute its checksum (what no run could write)."""
    import hashlib
    body = csv.read_text()
    if edit_csv:
        body = edit_csv(body)
    csv.write_text(body)
    meta = json.loads(csv.with_suffix(".json").read_text())
    if edit_meta:
        edit_meta(meta)
    meta["csv"]["sha256"] = hashlib.sha256(body.encode()).hexdigest()
    meta["csv"]["rows"] = len(body.strip().splitlines()) - 1
    csv.with_suffix(".json").write_text(json.dumps(meta))


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    quadadrc.simulate(1, "ladrc", t_final=0.05).save(d / "r.csv")
    return d


@pytest.mark.parametrize("edit, why", [
    (dict(edit_csv=lambda b: b.replace(",z,", ",t,", 1),
          edit_meta=lambda m: m["columns"].__setitem__(1, "t")), "twice"),
    (dict(edit_csv=lambda b: b.replace("\n0.005,", "\ninf,", 1)), "t column is not finite"),
    (dict(edit_csv=lambda b: b.replace("\n0.01,", "\n0.001,", 1)), "does not increase"),
    (dict(edit_csv=lambda b: "\n".join(
        ln if i != 3 else ",".join(ln.split(",")[:1] + ["nan"] + ln.split(",")[2:])
        for i, ln in enumerate(b.splitlines())) + "\n"), "finite numbers"),
    (dict(edit_csv=lambda b: "\n".join(b.splitlines()[:5]) + "\n"), "not at its t_final"),
    (dict(edit_meta=lambda m: m.__setitem__("status", "failed")), "records no failure"),
    (dict(edit_meta=lambda m: m.__setitem__("status", "great")), "not one of"),
])
def test_a_checksummed_edit_no_run_could_make_is_refused(saved_run, tmp_path, edit, why):
    import shutil
    for ext in ("csv", "json"):
        shutil.copy(saved_run / f"r.{ext}", tmp_path / f"r.{ext}")
    assert SimResult.load(tmp_path / "r.csv").ok          # the run itself loads
    _rewrite(tmp_path / "r.csv", **edit)
    with pytest.raises(InputError, match=why):
        SimResult.load(tmp_path / "r.csv")


def test_a_payload_cut_run_keeps_its_nan_columns_loadable(tmp_path):
    r = quadadrc.simulate("hover", "ladrc", payload="suspended", cable_cut_time=0.1,
                          t_final=0.2)
    r.save(tmp_path / "p.csv")
    back = SimResult.load(tmp_path / "p.csv")
    assert np.isnan(back["payload_x"][-1]) and back.ok


# -- wrong answers: options that do nothing, ranges that do not hold -----------------------

@pytest.mark.parametrize("kw, name", [
    (dict(wind="constant", wind_speed=20.0), "wind"), (dict(sensor_noise_z=1.0), "sensor_noise_z"),
    (dict(ts=0.01), "ts"), (dict(plant="yes"), "plant"), (dict(reference=None), "reference"),
    (dict(plant=True, wind_speed=3.0), "wind_speed")])
def test_to_nlsys_refuses_what_it_would_ignore(kw, name):
    with pytest.raises(InputError, match=name):
        quadadrc.to_nlsys("ladrc", case="hover", **kw)


@pytest.mark.parametrize("argv, names", [
    (["--wind", "none", "--wind-speed", "5"], ("--wind-speed", "'none'")),
    (["--wind", "constant", "--gust-amplitude", "3"], ("--gust-amplitude", "'gust'")),
    (["--lift-noise", "1", "--case", "hover"], None),              # a working combination
])
def test_options_that_need_another_are_refused_naming_it(tmp_path, capsys, argv, names):
    rc, err = run_cli(capsys, "simulate", "--case", "hover", "--t-final", "0.1", "--out",
                      str(tmp_path), *argv)
    if names is None:
        assert rc == 0, err
    else:
        line = one_line(err)
        assert rc == 2 and all(n in line for n in names), line


@pytest.mark.parametrize("kw, name", [
    (dict(payload_mass=2.0), "payload = 'suspended'"), (dict(lift_rate_max=100.0), "motor_tau"),
    (dict(discretization="zoh"), "ts"), (dict(verify_factor=10.0), "verify"),
    (dict(noise_hold=0.01), "noise_variance")])
def test_api_options_that_need_another(kw, name):
    with pytest.raises(InputError, match=name):
        quadadrc.simulate("hover", "ladrc", t_final=0.1, **kw)


@pytest.mark.parametrize("option, value", [("--motor-tau", "1e-300"), ("--motor-tau", "1e-9"),
                                           ("--sensor-delay", "1e-7"), ("--sensor-delay", "1e-5")])
def test_time_constants_below_the_resolvable_are_refused(capsys, option, value):
    rc, err = run_cli(capsys, "linearize", option, value)
    assert rc == 2 and "0 (" in one_line(err) and "[0.001" in err


def test_every_value_a_time_constant_range_allows_works():
    # the ends of the narrowed ranges: a hover run and a trim at each
    for kw in (dict(motor_tau=1e-3), dict(motor_tau=1.0), dict(sensor_delay=1e-3),
               dict(sensor_delay=0.5)):
        r = quadadrc.simulate("hover", "ladrc", t_final=0.2, **kw)
        assert r.ok, (kw, r.metadata["failure"])
    assert quadadrc.linearize("ladrc", "hover", motor_tau=1e-3, sensor_delay=1e-3).nstates > 20


@pytest.mark.parametrize("field, value", [("lift_max", 1e308), ("lift_rate_max", 1e308)])
def test_lift_limits_are_bounded(field, value):
    with pytest.raises(InputError, match=f"{field} = 1e\\+308 is out of range"):
        quadadrc.simulate(1, "ladrc", t_final=0.1, motor_tau=0.05, **{field: value})


def test_solver_chatter_stays_off_the_terminal(capsys):
    r = quadadrc.simulate(1, "bp-aladrc", bp_learning_rate=1e308, t_final=0.2)
    cap = capsys.readouterr()
    assert r.status == "failed" and cap.err == "" and cap.out == ""
    reason = r.metadata["failure"]["reason"]
    assert reason.startswith("CVODES stopped") and "\n" not in reason
    assert "Input 0" not in json.dumps(r.metadata["failure"])


def test_an_infeasible_robust_tuning_stops_early_naming_the_constraint(capsys):
    import time
    t0 = time.perf_counter()
    rc, err = run_cli(capsys, "tune", "--robust", "--phase-margin-deg", "80")
    line = one_line(err)
    assert rc == 1 and "phase margin of 80 deg" in line and "best" in line
    assert time.perf_counter() - t0 < 120          # it ran 1053 s before


def test_report_sections_bring_what_they_need(tmp_path, capsys, monkeypatch):
    from quadadrc.reports import builder, sections
    from quadadrc.reports.document import Section
    ran = []

    def case(n):
        def section(ctx):
            ran.append(f"case{n}")
            ctx.cache.setdefault("claims", {})[n] = []
            return Section(f"Case {n}", [])
        return section
    def physics(ctx):
        ran.append("physics")
        return Section("Physics", [])
    fake = (dict(sections.SECTION_IDS) | {f"case{n}": case(n) for n in (1, 2, 3)}
            | {"physics": physics})
    monkeypatch.setattr(sections, "SECTION_IDS", fake)
    with pytest.raises(RuntimeError, match="needs the case sections"):   # no claims made
        builder.build_report(tmp_path / "r", sections=["claims"])
    assert ran == ["physics", "case1", "case2", "case3"]
    info_ids, added = sections.with_needs(["claims"])
    assert info_ids == ["physics", "case1", "case2", "case3", "claims"] and added == {
        "claims": ["physics", "case1", "case2", "case3"]}


# -- controller names that would corrupt what is written --------------------------------------

@pytest.mark.parametrize("names, why", [(("t", "i_z"), "already has"),
                                         (("z", "i_z"), "already has"),
                                         (("i*/x", "i_z"), "not an identifier"),
                                         (("i\nz", "i_z"), "not an identifier"),
                                         (("i_z", "i_z"), "twice")])
def test_state_names_are_checked_against_columns_and_c(names, why):
    from quadadrc.controllers import LADRC

    class Named(LADRC):
        name = "named"

        def state_names(self):
            return super().state_names() + names

        def initial_state(self, y0):
            return np.concatenate([super().initial_state(y0), np.zeros(len(names))])
    from quadadrc.validation import UserCodeError
    with pytest.raises(UserCodeError, match=why):
        quadadrc.simulate(1, Named(quadadrc.model.params.VehicleParams()), t_final=0.1)


def test_an_output_folder_that_is_not_a_path_or_cannot_be_made_is_an_input_error(tmp_path,
                                                                                   capsys):
    # probe finding 4: OutputDir(None) was a TypeError, a folder under /proc a raw
    # FileNotFoundError when the first file was written
    for bad in (None, 5, b"x", ["x"]):
        with pytest.raises(InputError, match=r"^--out = .* is not a folder's path"):
            OutputDir(bad)
        with pytest.raises(InputError, match=r"^out = .* is not a folder's path"):
            OutputDir(bad, option="out")
    d = OutputDir("/proc/quadadrc-nope")
    with pytest.raises(InputError, match=r"^--out /proc/quadadrc-nope: the folder "
                                         r"/proc/quadadrc-nope cannot be created"):
        d.write_text("a.txt", "x")
    assert OutputDir(str(tmp_path / "s")).write_text("a.txt", "x").read_text() == "x"
    rc, err = run_cli(capsys, "codegen", "--out", "/proc/quadadrc-nope")
    assert rc == 2 and "cannot be created" in err, err
