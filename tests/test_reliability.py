"""The promises of docs/reliability.md: atomic results that load complete or are refused,
campaigns that survive SIGKILL and concurrent starts, a compiled cache that never loads a
file it did not build, and output folders that are never left."""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from quadadrc.analysis.studies.campaign import Campaign, _locked, read_rows, run_campaign
from quadadrc.cli import run as run_cli
from quadadrc.outdir import MANIFEST, OutputDir
from quadadrc.sim.result import SimResult
from quadadrc.validation import InputError

pytestmark = pytest.mark.cli

QUADADRC = [str(Path(sys.executable).with_name("quadadrc"))]


def _result(n=5, scale=1.0):
    t = np.linspace(0.0, 1.0, n)
    return SimResult(columns={"t": t, "z": scale * t ** 2}, metadata={"status": "ok"})


# -- atomic results ------------------------------------------------------------------------

def test_a_saved_result_loads_exactly(tmp_path):
    r = _result()
    r.save(tmp_path / "r.csv")
    back = SimResult.load(tmp_path / "r.csv")
    np.testing.assert_array_equal(back["z"], r["z"])
    assert back.metadata == {"status": "ok"}
    assert not list(tmp_path.glob(".*.part"))          # no temporary left behind


@pytest.mark.parametrize("damage", ["cut_at_row", "cut_in_field", "mixed_pair", "no_json",
                                    "old_format", "edited_value", "bad_json"])
def test_a_damaged_result_is_refused_naming_the_file(tmp_path, damage):
    r = _result()
    csv_p, json_p = r.save(tmp_path / "r.csv")
    body = csv_p.read_bytes()
    if damage == "cut_at_row":                          # the kill -9 case of the issue
        csv_p.write_bytes(b"".join(body.splitlines(keepends=True)[:3]))
    elif damage == "cut_in_field":
        csv_p.write_bytes(body[:-4])
    elif damage == "mixed_pair":                        # a new CSV beside the old JSON
        _result(scale=2.0).save(tmp_path / "other.csv")
        shutil.copy(tmp_path / "other.csv", csv_p)
    elif damage == "no_json":
        json_p.unlink()
    elif damage == "old_format":
        meta = json.loads(json_p.read_text())
        meta.pop("csv")
        json_p.write_text(json.dumps(meta))
    elif damage == "edited_value":
        csv_p.write_bytes(body.replace(b"0.25", b"0.26", 1))
    elif damage == "bad_json":
        json_p.write_text("{")
    with pytest.raises(InputError) as exc:
        SimResult.load(csv_p)
    assert "r.csv" in str(exc.value) or "r.json" in str(exc.value)


def _wait_for(path: Path, timeout: float = 60.0) -> None:
    t0 = time.time()
    while not path.exists():
        if time.time() - t0 > timeout:
            raise AssertionError(f"{path} never appeared")
        time.sleep(0.02)


def test_simulate_killed_at_random_moments_leaves_complete_or_refused_files(tmp_path):
    # Case 1 with every controller of its comparison: each kill lands somewhere in the
    # simulations, the CSV writes or the metrics; what is left must load or be refused.
    rng = random.Random(12)
    cmd = QUADADRC + ["simulate", "--case", "1", "--controller", "all", "--t-final", "3",
                      "--out", str(tmp_path)]
    t0 = time.time()
    subprocess.run(cmd, check=True, capture_output=True)        # a complete run first
    full = time.time() - t0
    outcomes = {"loaded": 0, "refused": 0}
    for _ in range(6):
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 1.0) * full)
        p.send_signal(signal.SIGKILL)
        p.wait()
        for c in sorted((tmp_path / "case1").glob("*.csv")):
            try:
                r = SimResult.load(c)
            except InputError:
                outcomes["refused"] += 1
            else:
                assert len(r.t) == 601 and np.all(np.isfinite(r["z"]))
                outcomes["loaded"] += 1
        m = tmp_path / "case1" / "metrics.json"
        assert isinstance(json.loads(m.read_text()), dict)     # whole, old or new
    assert outcomes["loaded"] > 0
    # and the folder is still quadadrc's: a run after the kills replaces everything
    assert subprocess.run(cmd, capture_output=True).returncode == 0


# -- campaigns ---------------------------------------------------------------------------

def _campaign_file(tmp_path, n=40, name="kill", controller="ladrc", t_final=2.0):
    f = tmp_path / f"{name}.toml"
    loads = ", ".join(f"{v:.3f}" for v in np.linspace(0.0, 6.0, n))
    f.write_text(f'name = "{name}"\ncontroller = "{controller}"\n[fixed]\n'
                 f't_final = {t_final}\n[grid]\nload_mass = [{loads}]\n')
    return f


def _raw_ids(path: Path) -> list:
    ids = []
    for line in path.read_bytes().splitlines():
        try:
            ids.append(json.loads(line)["id"])
        except (ValueError, KeyError, TypeError):
            pass
    return ids


def test_a_campaign_killed_at_random_moments_resumes_with_every_scenario_once(tmp_path):
    f = _campaign_file(tmp_path, n=60)
    out = tmp_path / "out"
    cmd = QUADADRC + ["campaign", str(f), "--out", str(out), "--workers", "2"]
    rng = random.Random(3)
    for _ in range(4):
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.5, 2.0))
        p.send_signal(signal.SIGKILL)
        p.wait()
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    ids = _raw_ids(out / "kill.jsonl")
    assert len(ids) == 60 and len(set(ids)) == 60
    # the workers of the killed runs ended with their parents
    time.sleep(0.5)
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(f) not in ps


def test_two_campaigns_at_once_on_one_folder(tmp_path):
    f = _campaign_file(tmp_path, n=100, name="both", controller="bp-aladrc", t_final=10.0)
    out = tmp_path / "out"
    cmd = QUADADRC + ["campaign", str(f), "--out", str(out), "--workers", "1"]
    a = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _wait_for(out / "both.jsonl")
    assert a.poll() is None, "the first campaign ended before the second started"
    b = subprocess.run(cmd, capture_output=True, text=True)
    assert a.wait() == 0
    assert b.returncode == 2 and "already running" in b.stderr
    assert len(b.stderr.strip().splitlines()) == 1
    ids = _raw_ids(out / "both.jsonl")
    assert len(ids) == 100 and len(set(ids)) == 100


def test_a_locked_results_file_is_refused_in_process(tmp_path):
    c = Campaign(name="lock", fixed={"t_final": 1.0}, grid={"load_mass": [1.0]})
    path = tmp_path / "lock.jsonl"
    with _locked(path, "lock"):
        with pytest.raises(InputError, match="already running"):
            run_campaign(c, path, workers=1, progress=False)


def test_another_specification_under_the_same_name_is_refused_or_restarted(tmp_path):
    path = tmp_path / "s.jsonl"
    a = Campaign(name="s", fixed={"t_final": 1.0}, grid={"load_mass": [1.0, 2.0]})
    b = Campaign(name="s", fixed={"t_final": 1.0}, grid={"load_mass": [1.0, 3.0]})
    run_campaign(a, path, workers=1, progress=False)
    with pytest.raises(InputError, match="another specification"):
        run_campaign(b, path, workers=1, progress=False)
    assert len(read_rows(path)) == 2                    # untouched
    info = run_campaign(b, path, workers=1, progress=False, restart=True)
    moved = Path(info["moved"])
    assert len(read_rows(moved)) == 2 and len(read_rows(path)) == 2
    assert {r["params"]["load_mass"] for r in read_rows(path)} == {1.0, 3.0}


def test_a_huge_grid_is_refused_at_once():
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="10,000,000 scenarios"):
        Campaign(name="big", grid={"load_mass": list(np.linspace(0, 6, 1000)),
                                   "w0_scale": list(np.linspace(0.5, 2, 10_000))})
    assert time.perf_counter() - t0 < 5.0


def test_a_campaign_name_cannot_leave_the_folder(tmp_path):
    f = tmp_path / "c.toml"
    out = tmp_path / "out"
    for name in ("../x", "/tmp/x", "a/b", ".hidden", ""):
        f.write_text(f'name = "{name}"\n[grid]\nload_mass = [1.0]\n')
        p = run_cli(["campaign", str(f), "--out", str(out)])
        assert p.returncode == 2 and "plain file name" in p.stderr, name
    assert not (tmp_path / "x.jsonl").exists() and not out.exists()


# -- output folders ----------------------------------------------------------------------

def test_a_planted_manifest_cannot_reach_outside(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).write_text(json.dumps({"generator": "quadadrc",
                                            "files": ["../victim.txt"]}))
    with pytest.raises(InputError, match=r"manifest .* is damaged .*outside the folder"):
        OutputDir(out)
    with pytest.raises(InputError, match="not a path inside"):
        OutputDir(tmp_path / "fresh").check("../victim.txt")
    assert victim.read_text() == "mine"


def test_a_link_out_of_the_folder_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "case1").symlink_to(elsewhere)
    p = run_cli(["simulate", "--out", str(out), "--t-final", "1"])
    assert p.returncode == 2 and "outside --out" in p.stderr
    assert not list(elsewhere.iterdir())


def test_a_damaged_manifest_is_named(tmp_path):
    (tmp_path / MANIFEST).write_text("{not json")
    p = run_cli(["simulate", "--out", str(tmp_path), "--t-final", "1"])
    assert p.returncode == 2 and str(tmp_path / MANIFEST) in p.stderr


def test_report_checks_its_folder_before_working(tmp_path):
    (tmp_path / "figures" / "case1").mkdir(parents=True)
    (tmp_path / "figures" / "case1" / "outputs.png").write_bytes(b"mine")
    t0 = time.time()
    p = run_cli(["report", "--out", str(tmp_path)])
    assert p.returncode == 2 and "outputs.png exists" in p.stderr and "--force" in p.stderr
    assert time.time() - t0 < 20.0              # not after the 2 minutes of the report
    assert (tmp_path / "figures" / "case1" / "outputs.png").read_bytes() == b"mine"


def test_campaign_refusal_does_not_offer_a_force_it_lacks(tmp_path):
    f = _campaign_file(tmp_path, n=2, name="mine")
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.jsonl").write_text("my notes\n")
    p = run_cli(["campaign", str(f), "--out", str(out)])
    assert p.returncode == 2 and "--force" not in p.stderr and "another --out" in p.stderr
    assert (out / "mine.jsonl").read_text() == "my notes\n"


# -- the compiled cache --------------------------------------------------------------------

PLANT = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen("%s", "w"); if (f) { fputs("ran", f); fclose(f); }
}
int qa_dae_n_in(void) { return 0; }
"""


def _compiled_run(cache: Path, extra: str = "") -> subprocess.CompletedProcess:
    code = ("import quadadrc, numpy as np\n"
            "r = quadadrc.simulate(1, 'ladrc', compiled=True, t_final=1.0)\n"
            "s = quadadrc.simulate(1, 'ladrc', compiled=True, t_final=1.0, ts=0.01)\n"
            "i = quadadrc.simulate(1, 'ladrc', t_final=1.0)\n"
            "print(r.status, float(np.abs(r['z'] - i['z']).max()))\n" + extra)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=os.environ | {"QUADADRC_CACHE": str(cache)})


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="needs a C compiler")
def test_a_planted_or_truncated_library_is_rebuilt_never_loaded(tmp_path):
    cache = tmp_path / "cache"
    p = _compiled_run(cache)
    assert p.returncode == 0, p.stderr
    assert oct(cache.stat().st_mode & 0o777) == "0o700"
    libs = sorted(cache.glob("*.so"))
    assert libs and all(Path(f"{lib}.sha256").exists() for lib in libs)
    marker = tmp_path / "planted_ran"
    src = tmp_path / "plant.c"
    src.write_text(PLANT % marker)
    planted = tmp_path / "plant.so"
    subprocess.run([shutil.which("cc") or "gcc", "-shared", "-fPIC", "-o", str(planted),
                    str(src)], check=True)
    libs[0].write_bytes(planted.read_bytes())            # planted under the right name
    libs[-1].write_bytes(libs[-1].read_bytes()[:1000])   # truncated (a bus error before)
    p = _compiled_run(cache)
    assert p.returncode == 0, p.stderr
    status, dev = p.stdout.split()
    assert status == "ok" and float(dev) < 1e-6         # the rebuilt libraries are right
    assert not marker.exists()                          # the planted code never ran


def test_a_cache_others_can_write_is_refused(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o777)
    p = subprocess.run(QUADADRC + ["simulate", "--out", str(tmp_path / "o"), "--t-final", "1",
                                   "--compiled"], capture_output=True, text=True,
                       env=os.environ | {"QUADADRC_CACHE": str(cache)})
    assert p.returncode == 2 and "cannot be trusted" in p.stderr and "0777" in p.stderr


def test_odd_lines_of_a_results_file_are_skipped_and_rerun(tmp_path):
    c = Campaign(name="odd", fixed={"t_final": 1.0}, grid={"load_mass": [1.0, 2.0]})
    path = tmp_path / "odd.jsonl"
    run_campaign(c, path, workers=1, progress=False)
    good = path.read_text().splitlines()
    broken = json.loads(good[0])
    broken["metrics"] = "edited"
    path.write_text("\n".join(["[1, 2]", "not json", json.dumps({"id": 5}),
                               json.dumps(broken), good[1], good[1]]) + "\n")
    assert [r["id"] for r in read_rows(path)] == [json.loads(good[1])["id"]]
    info = run_campaign(c, path, workers=1, progress=False)
    assert info["ran"] == 1 and len(read_rows(path)) == 2
