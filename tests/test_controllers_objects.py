# Controller objects wherever names are accepted, registration of a user's class, and the
# capabilities a function needs named when a controller lacks them.

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

import quadadrc
from quadadrc.analysis.studies.campaign import load_imports
from quadadrc.cli import run as run_cli
from quadadrc.controllers import CONTROLLERS, LADRC, controller, has_capability, register_controller

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "custom_controller.py"
QUADADRC = [str(Path(sys.executable).with_name("quadadrc"))]


@pytest.fixture(scope="module")
def pid(registry_per_module):
    # registered for this module's tests, gone after them (tests/conftest.py)
    load_imports([EXAMPLE])
    return quadadrc.controller("pid")


def test_an_object_runs_as_its_name():
    a = quadadrc.simulate(1, "bp-aladrc", t_final=3.0, load_mass=2.0)
    b = quadadrc.simulate(1, controller("bp-aladrc"), t_final=3.0, load_mass=2.0)
    assert a.metrics == b.metrics and b.metadata["controller_name"] == "bp-aladrc"


def test_an_object_is_rebuilt_for_the_case_s_vehicle_and_overrides():
    c = controller("ladrc", wc_scale=1.2)
    r = quadadrc.simulate(3, c, t_final=3.0, phi=None)      # Case 3 releases the load
    assert r.metadata["vehicle"]["release"]["kind"] == "ramp"
    assert r.metadata["controller"]["phi"]["wc"] == pytest.approx(4.8)
    with pytest.raises(ValueError, match="unknown override 'gain'"):
        quadadrc.simulate(1, c, gain=2.0)


def test_linearize_and_lyapunov_and_codegen_take_objects(tmp_path):
    c = controller("ladrc", w0_scale=2.0)
    sys_ = quadadrc.linearize(c, "hover")
    assert sys_.nstates == 20
    r = quadadrc.lyapunov("exact-observer", 200, controller=controller("bp-aladrc"))
    assert r["fraction_claim_holds"] == 1.0
    with pytest.raises(ValueError, match="'ladrc' has no 'lyapunov' capability"):
        quadadrc.lyapunov("exact-observer", 200, controller=c)
    from quadadrc.outdir import OutputDir
    from quadadrc.sim.codegen import generate
    assert generate(c, OutputDir(tmp_path), 0.01)["n_states"] == 12


@pytest.mark.slow
def test_a_user_s_controller_gets_every_capability_it_has(pid):
    assert not has_capability(pid, "tuning") and has_capability(pid, "rebuild")
    r = quadadrc.simulate(1, pid, t_final=4.0)
    assert r.ok and abs(r["z"][-1] - 6.0) < 0.02 * 6.0
    assert quadadrc.simulate(1, pid, t_final=2.0, ts=0.01).ok
    from quadadrc.analysis.linear import analyse
    res = analyse(pid, "hover")
    assert res["stable"] and res["channels"]["phi"]["w0"] is None
    assert res["channels"]["phi"]["phase_margin_deg"] > 30
    with pytest.raises(ValueError, match="'pid' has no 'leso' capability.*'zoh'"):
        quadadrc.simulate(1, pid, t_final=1.0, ts=0.01, discretization="zoh")
    with pytest.raises(ValueError, match="'pid' has no 'tuning' capability.*decoupled"):
        quadadrc.simulate(1, pid, t_final=1.0, allocation="decoupled")


def test_campaign_of_a_user_s_controller_has_single_call_rows(pid, tmp_path):
    run = quadadrc.campaign({"name": "u", "controller": "pid", "fixed": {"t_final": 3.0},
                             "grid": {"load_mass": [1.0, 5.0]}, "imports": (str(EXAMPLE),),
                             "allow_imports": True},
                            tmp_path / "r.jsonl", workers=2)
    for row in run.rows:
        single = quadadrc.simulate(1, "pid", seed=row["seed"], t_final=3.0, **row["params"])
        expected = {k: v for k, v in single.metrics.items() if k != "units"}
        assert json.dumps(row["metrics"], sort_keys=True) == json.dumps(expected, sort_keys=True)


@pytest.mark.cli
def test_cli_imports_a_user_s_file(tmp_path):
    p = run_cli(["simulate", "--import", str(EXAMPLE), "--controller", "pid",
                                   "--out", str(tmp_path), "--t-final", "2"])
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "case1" / "pid.csv").exists()
    toml = tmp_path / "c.toml"
    toml.write_text(f'name = "c"\ncontroller = "pid"\nimport = ["{EXAMPLE}"]\n'
                    '[fixed]\nt_final = 2.0\n[grid]\nload_mass = [1.0, 2.0]\n')
    p = run_cli(["campaign", str(toml), "--out", str(tmp_path / "c"),
                                   "--allow-imports"])
    assert p.returncode == 0, p.stderr
    rows = [json.loads(x) for x in (tmp_path / "c" / "c.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["ok", "ok"]


def test_register_controller_checks_what_it_is_given():
    with pytest.raises(ValueError, match="built in"):
        register_controller("ladrc", LADRC)
    with pytest.raises(ValueError, match="does not implement the controller interface"):
        register_controller("thing", dict)
    with pytest.raises(ValueError, match="not allowed"):
        register_controller("../x", LADRC)
    assert "thing" not in CONTROLLERS


def test_top_level_names():
    for name in ("simulate", "linearize", "lyapunov", "campaign", "controller",
                 "register_controller", "VehicleParams", "SimResult"):
        obj = getattr(quadadrc, name)
        assert obj.__doc__ and "Examples" in (obj.__doc__ or "") or isinstance(obj, type)


def test_lyapunov_capability_needs_the_adaptive_laws_switched_on():
    """bp-ladrc and bp-aladrc-nomass have the methods but not the adaptive PD and mass laws
    whose terms V of Eq. 46 holds: the check is refused naming the capability, not crashed."""
    assert has_capability(controller("bp-aladrc"), "lyapunov")
    for name in ("bp-ladrc", "bp-aladrc-nomass"):
        assert not has_capability(controller(name), "lyapunov")
        with pytest.raises(ValueError, match=f"'{name}' has no 'lyapunov' capability"):
            quadadrc.lyapunov("full", 50, controller=name)
    p = run_cli(["lyapunov", "--controller", "bp-ladrc", "--samples", "50"])
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "'lyapunov' capability" in p.stderr


@pytest.mark.slow
def test_per_channel_tunings_need_the_tuning_capability(pid, tmp_path):
    """A tuning file, --w0/--wc (ChannelTuning values), a tuning design and the sampled-data
    stability limit set LESO bandwidths: a controller without them is refused naming the
    capability; the sampled-data margins it has are still given."""
    from quadadrc.analysis.linear import analyse, max_stable_w0_ts
    from quadadrc.analysis.spec_tuning import tune_from_specs
    from quadadrc.controllers import ChannelTuning
    tuning = {"format": "quadadrc-tuning/1",
              "channels": {"phi": {"w0": 20.0, "wc": 4.0, "b0": 0.15}}}
    cap = "'pid' has no 'tuning' capability"
    with pytest.raises(ValueError, match=cap + ".*a tuning file"):
        quadadrc.simulate(1, "pid", tuning=tuning, t_final=1.0)
    with pytest.raises(ValueError, match=cap + ".*phi = ChannelTuning"):
        quadadrc.linearize("pid", phi=ChannelTuning(w0=20.0, wc=4.0, b0=0.15))
    with pytest.raises(ValueError, match=cap + ".*tuning design"):
        tune_from_specs({"z": {"settling_time": 2.0, "phase_margin_deg": 45.0}}, "pid")
    with pytest.raises(ValueError, match=cap + ".*stability limit"):
        max_stable_w0_ts(pid, "phi", 0.01)
    res = analyse(pid, "hover", ts=0.01)
    assert "max_stable_w0_ts" not in res["channels"]["phi"]
    assert res["channels"]["phi"]["discrete"]["phase_margin_deg"] > 30
    p = run_cli(["linearize", "--import", str(EXAMPLE), "--controller", "pid",
                                   "--w0", "30"])
    assert p.returncode == 2 and cap in p.stderr and "Traceback" not in p.stderr


def test_an_error_in_a_user_s_law_is_blamed_on_it(tmp_path):
    """A law that branches in Python on a number of its params meets a CasADi symbol: the
    error names the user's controller and says why, exit 2 -- not "a bug in quadadrc"."""
    src = tmp_path / "branchy.py"
    src.write_text(
        "import quadadrc\n"
        "from quadadrc.controllers import LADRC\n"
        "class Branchy(LADRC):\n"
        "    name = 'branchy'\n"
        "    def law(self, inp):\n"
        "        if self.params.tilt_floor > 0.1:\n"
        "            pass\n"
        "        return super().law(inp)\n"
        "quadadrc.register_controller('branchy', Branchy)\n")
    p = run_cli(["simulate", "--import", str(src), "--controller", "branchy",
                                   "--t-final", "1", "--out", str(tmp_path / "o")])
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "error in your code: controller 'branchy'" in p.stderr
    assert "casadi.if_else" in p.stderr and "bug in quadadrc" not in p.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").rglob("*.csv"))


def test_linearize_refuses_simulator_settings():
    for kw in ({"ts": 0.01}, {"method": "bdf"}, {"t_final": 3.0}):
        with pytest.raises(ValueError, match=f"{next(iter(kw))} is a simulator setting"):
            quadadrc.linearize("ladrc", "hover", **kw)


def test_what_a_user_s_controller_returns_is_checked_and_blamed_on_it(pid, tmp_path):
    """A wrong number of initial states, of state derivatives or of controls, and a
    describe() that raises: errors naming the user's class (before they shift states, reach
    CasADi's assertions or overflow the generated C code's state buffer)."""
    from quadadrc.validation import UserCodeError
    base = type(pid)

    class ShortInit(base):
        def initial_state(self, y0):
            return super().initial_state(y0)[:-1]

    class ShortXcDot(base):
        def law(self, inp):
            law = super().law(inp)
            return type(law)(u=law.u, mass=law.mass, xc_dot=lambda u: law.xc_dot(u)[:-1],
                             rates=law.rates)

    class NoDescribe(base):
        def describe(self):
            raise KeyError("boom")

    v = pid.vehicle
    for cls, match in ((ShortInit, "returned 7 values for 8 state names"),
                       (ShortXcDot, r"returned xc_dot\(u\) with 7 elements; the loop needs 8"),
                       (NoDescribe, "raised KeyError while asked to describe itself")):
        c = cls(v, pid.params)
        with pytest.raises(UserCodeError, match=f"{cls.__qualname__}.*{match}"):
            quadadrc.simulate(1, c, t_final=0.5)
    from quadadrc.outdir import OutputDir
    from quadadrc.sim.codegen import generate
    for call in (lambda c: quadadrc.linearize(c),
                 lambda c: generate(c, OutputDir(tmp_path / "cg"), 0.01)):
        with pytest.raises(UserCodeError, match="returned 7 values"):
            call(ShortInit(v, pid.params))
    assert not any((tmp_path / "cg").rglob("*.c"))


def test_quadadrc_s_own_error_is_not_blamed_on_a_user_s_subclass(monkeypatch):
    """The user's frames decide, not the class: a subclass that changes nothing, whose law
    fails inside quadadrc's code alone, gets the internal error as it is."""
    import operator

    from quadadrc.validation import UserCodeError

    class Mine(LADRC):
        name = "mine"
        not_in_law = ("spec",)

    # A C callable (no Python frame of this file on the stack) stands in for a bug.
    monkeypatch.setattr(LADRC, "channel_command", operator.itemgetter(99))
    with pytest.raises(TypeError) as info:
        quadadrc.simulate(1, Mine(quadadrc.VehicleParams()), t_final=0.5)
    assert not isinstance(info.value, UserCodeError)


def test_a_law_reading_what_its_class_declares_not_in_law_is_stopped():
    """LADRC's spec is left out of the structure; a subclass whose law reads it would share
    one graph between two values, so building it stops and says what to read instead."""
    from quadadrc.validation import UserCodeError

    class SpecReader(LADRC):
        def channel_command(self, i, ctx):
            return self.spec.tilt_floor * super().channel_command(i, ctx)

    with pytest.raises(UserCodeError, match=r"read self\.spec\.tilt_floor.*read self\.params"):
        quadadrc.simulate(1, SpecReader(quadadrc.VehicleParams()), t_final=0.5)


@pytest.mark.slow
def test_tuning_paths_name_an_unknown_controller_and_refuse_one_without_tuning(pid):
    from quadadrc.analysis.linear import max_stable_w0_ts
    from quadadrc.analysis.robust_tuning import RobustProblem
    from quadadrc.analysis.spec_tuning import tune_from_specs
    for call in (lambda: max_stable_w0_ts("nope", "phi", 0.01),
                 lambda: tune_from_specs({"z": {"settling_time": 2.0}}, "nope")):
        with pytest.raises(ValueError, match="controller = 'nope' is not known; allowed: ladrc"):
            call()
    with pytest.raises(ValueError, match="'pid' has no 'tuning' capability.*robust tuning"):
        RobustProblem.build(controller="pid")
    # A simulator setting goes to the simulated check, not to the linear design.
    r = tune_from_specs({"z": {"settling_time": 2.0}}, "ladrc", method="bdf")
    assert abs(r.linear_pm_deg["z"] - 45.0) < 1.0 and r.simulated_settling["z"] is not None
