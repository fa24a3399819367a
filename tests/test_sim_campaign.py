
from pathlib import Path

import pytest

from quadadrc.analysis.studies.campaign import (
    Campaign,
    load_campaign,
    read_rows,
    run_campaign,
    scenarios,
    summary,
)

SMALL = Campaign(name="t", case=1, controller="ladrc", fixed={"t_final": 2.0},
                 grid={"load_mass": [1.0, 3.0], "w0_scale": [0.7, 1.0]},
                 random={"load_centroid_z": {"dist": "uniform", "low": -0.3, "high": 0.0}},
                 samples=1, seed=5)


def _by_id(path):
    return sorted(read_rows(path), key=lambda r: r["id"])


def test_scenarios_are_stable_and_seeded():
    a, b = scenarios(SMALL), scenarios(SMALL)
    assert [s.id for s in a] == [s.id for s in b] and len(a) == 4
    assert len({s.id for s in a}) == 4 and len({s.seed for s in a}) == 4
    assert all(-0.3 <= s.params["load_centroid_z"] <= 0.0 for s in a)


@pytest.mark.slow
def test_local_pool_and_dask_cluster_give_identical_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    run_campaign(SMALL, tmp_path / "seq.jsonl", workers=1, progress=False)
    run_campaign(SMALL, tmp_path / "pool.jsonl", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as lc, distributed.Client(lc) as cl:
        run_campaign(SMALL, tmp_path / "dask.jsonl", scheduler=cl, progress=False)
    seq = _by_id(tmp_path / "seq.jsonl")
    assert len(seq) == 4 and all(r["status"] == "ok" for r in seq)
    assert _by_id(tmp_path / "pool.jsonl") == seq
    assert _by_id(tmp_path / "dask.jsonl") == seq


def test_interrupted_campaign_resumes_without_recomputing(tmp_path):
    path = tmp_path / "r.jsonl"
    first = run_campaign(SMALL, path, workers=1, progress=False, limit=3)
    assert first["ran"] == 3
    with open(path, "a") as fh:          # the interruption cut the next row half-way
        fh.write('{"id": "deadbeef", "par')
    kept = {r["id"]: r for r in read_rows(path)}
    second = run_campaign(SMALL, path, workers=1, progress=False)
    assert second["ran"] == 1 and second["skipped"] == 3
    rows = read_rows(path)
    assert len(rows) == 4 and len({r["id"] for r in rows}) == 4
    for i, r in kept.items():                    # the rows already there were not redone
        assert next(x for x in rows if x["id"] == i) == r
    assert run_campaign(SMALL, path, workers=1, progress=False)["ran"] == 0


def test_a_bad_value_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match=r"grid.load_mass\[1\]: load_mass = 7.5 is out of range"):
        Campaign(name="bad", fixed={"t_final": 1.0}, grid={"load_mass": [2.0, 7.5]})
    assert not (tmp_path / "b.jsonl").exists()


@pytest.mark.parametrize("grid, where", [
    # a long axis of a vehicle number is probed at its ends: the bad one is an end
    ({"load_mass": [2.0, 1.0, 7.5, 3.0, 0.5]}, r"grid.load_mass\[2\]: load_mass = 7.5"),
    ({"load_mass": [2.0, -0.5, 3.0, 4.0]}, r"grid.load_mass\[1\]: load_mass = -0.5"),
    # and every value against its own range: 0 and [1 ms, 1 s] are allowed, 0.5 ms is not
    ({"motor_tau": [0.0, 0.02, 0.0005, 0.05]}, r"grid.motor_tau\[2\]: motor_tau = 0.0005"),
    # a value that is not a number takes the value-by-value path (and its message)
    ({"load_mass": [1.0, 2.0, "heavy", 3.0]}, r"grid.load_mass\[2\]"),
])
def test_a_long_grid_axis_of_a_vehicle_number_is_checked_whole(grid, where):
    with pytest.raises(ValueError, match=where):
        Campaign(name="bad", fixed={"t_final": 1.0}, grid=grid)


def test_a_long_grid_axis_is_checked_without_a_dry_run_per_value(monkeypatch):
    from quadadrc.analysis.studies import campaign as campaign_module
    calls = []
    real = campaign_module.prepare
    monkeypatch.setattr(campaign_module, "prepare",
                        lambda *a, **k: calls.append(k) or real(*a, **k))
    Campaign(name="long", fixed={"t_final": 1.0},
             grid={"load_mass": [round(0.006 * i, 6) for i in range(1000)]})
    assert sorted(k["load_mass"] for k in calls if "load_mass" in k) == [0.0, 5.994]


def test_failed_scenarios_are_recorded_with_their_reason(tmp_path):
    # Each value is fine alone; one combination is not (6 kg on a vehicle rated for 3 kg):
    # the scenario is a row with its reason, never dropped.
    c = Campaign(name="bad", fixed={"t_final": 1.0},
                 grid={"load_mass": [1.0, 6.0], "max_load": [6.0, 3.0]})
    run_campaign(c, tmp_path / "b.jsonl", workers=1, progress=False)
    rows = read_rows(tmp_path / "b.jsonl")
    bad = [r for r in rows if r["status"] != "ok"]
    assert len(rows) == 4 and len(bad) == 1
    assert "load_mass = 6 is out of range" in bad[0]["reason"]
    s = summary(rows)
    assert s["ok"] == 3 and s["failed"][0]["params"] == {"load_mass": 6.0, "max_load": 3.0}


def test_toml_campaign_and_bad_keys(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('name = "x"\ncontroller = "dsadrc"\n[grid]\nload_mass = [1.0]\n')
    c = load_campaign(f)
    assert c.controller == "dsadrc" and c.grid == {"load_mass": [1.0]}
    f.write_text('name = "x"\ncolour = 1\n')
    with pytest.raises(ValueError, match="c.toml: key 'colour' is not known"):
        load_campaign(f)
    with pytest.raises(ValueError, match="controller = 'no-such'"):
        Campaign(name="x", controller="no-such")


def test_a_misspelt_parameter_is_refused_before_anything_runs():
    with pytest.raises(ValueError, match="unknown override 'load_mas'"):
        Campaign(name="typo", grid={"load_mas": [1.0, 2.0]})


def test_an_import_linked_to_a_file_that_is_not_python_is_refused_naming_it(tmp_path):
    from quadadrc.analysis.studies.campaign import load_imports
    from quadadrc.validation import InputError
    real = tmp_path / "real.txt"
    real.write_text("x = 1\n")
    link = tmp_path / "plug.py"
    link.symlink_to(real)
    with pytest.raises(InputError, match=r"import .*plug\.py: not a Python file .*real\.txt"):
        load_imports([str(link)])


def _user_file(tmp_path, register: bool = False):
    """A user's file that leaves a marker (and prints) when it runs; ``register`` makes it
    register a controller of its own, "marked"."""
    marker = tmp_path / "RAN"
    body = f"open({str(marker)!r}, 'w').close()\nprint('the user file ran')\n"
    if register:
        body += ("import quadadrc\nfrom quadadrc.controllers import LADRC\n\n\n"
                 "class Marked(LADRC):\n    name = 'marked'\n\n\n"
                 "quadadrc.register_controller('marked', Marked)\n")
    f = tmp_path / "user.py"
    f.write_text(body)
    return str(f), marker


def test_constructing_a_campaign_runs_none_of_its_imports(tmp_path, capsys):
    import dataclasses
    f, marker = _user_file(tmp_path)
    c = Campaign(name="imp", fixed={"t_final": 0.2}, grid={"load_mass": [1.0]},
                 imports=(f,), allow_imports=True)
    toml = tmp_path / "c.toml"
    toml.write_text(f'name = "imp"\nimport = ["{Path(f).name}"]\n[fixed]\nt_final = 0.2\n'
                    '[grid]\nload_mass = [1.0]\n')
    assert load_campaign(toml, allow_imports=True).imports == (f,)
    dataclasses.replace(c, fixed={"t_final": 0.3})       # constructed again: still nothing
    assert not marker.exists() and capsys.readouterr().out == ""
    info = run_campaign(c, tmp_path / "r.jsonl", workers=1, progress=False)
    assert marker.exists() and "the user file ran" in capsys.readouterr().out
    assert info["ran"] == 1 and read_rows(tmp_path / "r.jsonl")[0]["status"] == "ok"


def test_a_controller_of_the_imports_is_checked_when_the_campaign_runs(tmp_path):
    from quadadrc.controllers import CONTROLLERS
    f, marker = _user_file(tmp_path, register=True)
    try:
        # Not known yet (its file has not run), and not refused for that: checked at the run,
        # once the file has registered it, with the messages of a built-in controller's.
        bad = Campaign(name="u", controller="marked", fixed={"t_final": 0.2},
                       grid={"load_mass": [1.0, 99.0]}, imports=(f,), allow_imports=True)
        typo = Campaign(name="u", controller="marked", grid={"load_mas": [1.0]},
                        imports=(f,), allow_imports=True)
        unknown = Campaign(name="u", controller="no-such", imports=(f,), allow_imports=True)
        assert not marker.exists()
        with pytest.raises(ValueError, match=r"grid.load_mass\[1\]: load_mass = 99"):
            run_campaign(bad, tmp_path / "b.jsonl", workers=1, progress=False)
        assert marker.exists() and not (tmp_path / "b.jsonl").exists()   # no row, no file
        with pytest.raises(ValueError, match="unknown override 'load_mas'"):
            run_campaign(typo, tmp_path / "t.jsonl", workers=1, progress=False)
        with pytest.raises(ValueError, match="controller = 'no-such' is not known; allowed: "
                                             ".*marked"):
            run_campaign(unknown, tmp_path / "n.jsonl", workers=1, progress=False)
        ok = Campaign(name="u", controller="marked", fixed={"t_final": 0.2},
                      grid={"load_mass": [1.0]}, imports=(f,), allow_imports=True)
        assert run_campaign(ok, tmp_path / "ok.jsonl", workers=1, progress=False)["ran"] == 1
    finally:
        CONTROLLERS.pop("marked", None)
