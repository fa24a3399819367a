"""The closed loop as an object (``quadadrc.closed_loop``): simulated and checked as it was
built, with the same arrays as the run of its controller by name, and refused where an
override or a case would change it."""

from __future__ import annotations

import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.lyapunov import check, quadratic
from quadadrc.analysis.studies.cases import closed_loop, simulate
from quadadrc.model.params import LoadRelease
from quadadrc.sim.api import allowed_overrides
from quadadrc.sim.closed_loop import build_closed_loop
from quadadrc.sim.native import native_available

REFUSED = r"given with a ClosedLoop: simulate uses it as it was built \(build it with that " \
          r"value instead\)$"
compiled_too = [False, pytest.param(True, marks=pytest.mark.skipif(
    not native_available(), reason="compiled=True needs a C compiler"))]


def _same_arrays(a, b) -> bool:
    return a.columns.keys() == b.columns.keys() and all(
        np.array_equal(a[k], b[k], equal_nan=True) for k in b.columns)


@pytest.mark.parametrize("compiled", compiled_too)
@pytest.mark.parametrize("case, name, t_final", [(1, "ladrc", 2.0), (3, "bp-aladrc", 3.0)])
def test_a_loop_runs_as_its_controller_on_its_case(case, name, t_final, compiled):
    loop = closed_loop(name, case)
    assert loop.case.number == case and loop.controller.name == name
    ref = simulate(case, name, t_final=t_final, compiled=compiled)
    given = simulate(case, loop, t_final=t_final, compiled=compiled)
    alone = simulate(loop, t_final=t_final, compiled=compiled)
    assert ref.status == "ok" and given.metadata["case"] == alone.metadata["case"] == case
    assert _same_arrays(given, ref) and _same_arrays(alone, ref)
    assert given.metrics == ref.metrics
    if case == 3:                 # the release acted within the run: the load went down
        assert given["load_mass"][-1] < given["load_mass"][0] == 3.0


def test_the_case_gives_its_noise_and_the_hover_start_the_run_s_overrides_are_taken():
    # A Case-1 loop on Case 2 (the same reference and release): the case adds its noise.
    run = {"t_final": 0.3, "noise_variance": 1.0, "wind_speed": 2.0, "seed": 0}
    a = simulate(2, closed_loop("ladrc", 1), **run)
    b = simulate(2, "ladrc", **run)
    assert a.metadata["noise"]["variance"] == 1.0 and _same_arrays(a, b)
    # A loop built directly records no case: the hover case starts it at its equilibrium.
    hover = closed_loop("ladrc", "hover")
    raw = build_closed_loop(hover.vehicle, hover.controller, hover.reference)
    assert raw.case is None and not np.array_equal(raw.x0, hover.x0)
    c = simulate("hover", raw, t_final=0.3)
    d = simulate("hover", "ladrc", t_final=0.3)
    assert _same_arrays(c, d) and abs(c["z"][0] - 6.0) < 1e-12
    assert _same_arrays(simulate(hover, t_final=0.3), d)          # already started there
    assert set(allowed_overrides(hover)) >= {"t_final", "noise_variance", "wind", "seed"}
    assert "load_mass" not in allowed_overrides(hover)


@pytest.mark.parametrize("override", [
    {"load_mass": 1.0}, {"kinematics": "rigid-body"}, {"sensor_noise_z": 0.01},
    {"phi": None}, {"wc_scale": 1.2}, {"vehicle": quadadrc.VehicleParams()},
    {"reference": None}, {"tuning": {}}, {"drop_time": 1.0}])
def test_what_would_change_the_loop_is_refused_naming_it(override):
    loop = closed_loop("ladrc", 1)
    name = next(iter(override))
    with pytest.raises(ValueError, match=f"^{name} {REFUSED}"):
        simulate(1, loop, t_final=0.2, **override)
    with pytest.raises(ValueError, match=f"^{name} {REFUSED}"):
        simulate(loop, **override, t_final=0.2)            # the first such one is named


def test_a_seed_is_refused_only_where_it_would_reseed_the_controller():
    loop = closed_loop("bp-aladrc", 1, seed=4)
    assert loop.controller.seed == 4
    a = simulate(loop, seed=4, t_final=0.2)                    # the seed it was built with
    assert _same_arrays(a, simulate(1, "bp-aladrc", seed=4, t_final=0.2))
    with pytest.raises(ValueError, match=r"^seed = 5 given with a ClosedLoop whose controller "
                                         r"was built with seed 4: .*with that value instead\)$"):
        simulate(loop, seed=5, t_final=0.2)


def test_a_loop_built_for_another_case_is_refused_saying_which_and_how():
    one = closed_loop("ladrc", 1)
    with pytest.raises(ValueError, match=r"load release \(none\) is not Case 3's \(a ramp to "
                                         r"0\.5 kg from 2 s to 8 s\) \(it was built for Case "
                                         r"1\); build the loop for it: quadadrc\.closed_loop"
                                         r"\(controller, 3\)$"):
        simulate(3, one, t_final=0.2)
    with pytest.raises(ValueError, match=r"reference is not the hover case's .*"
                                         r"closed_loop\(controller, 'hover'\)$"):
        simulate("hover", one, t_final=0.2)
    # Built for Case 1 with a drop: runs as Case 1 (its own), not as Case 2.
    dropped = closed_loop("ladrc", 1, drop_time=0.1)
    assert simulate(dropped, t_final=0.2)["load_mass"][-1] == 0.0
    with pytest.raises(ValueError, match=r"load release \(a drop to 0 kg at 0\.1 s\) is not "
                                         r"Case 2's \(none\)"):
        simulate(2, dropped, t_final=0.2)


def test_a_loop_alone_needs_its_case_and_takes_no_controller():
    loop = closed_loop("ladrc", 1)
    raw = build_closed_loop(loop.vehicle, loop.controller, loop.reference)
    with pytest.raises(ValueError, match=r"records none .*give the case first, "
                                         r"simulate\(case, loop\)$"):
        simulate(raw, t_final=0.2)
    for other in ("ladrc", "bp-aladrc", loop):
        with pytest.raises(ValueError, match="^controller given with a ClosedLoop as the case"):
            simulate(loop, other, t_final=0.2)
    with pytest.raises(ValueError, match="unknown override 'load_mas' with a ClosedLoop"):
        simulate(loop, load_mas=1.0)


def test_closed_loop_refuses_a_run_s_options_and_is_the_top_level_name():
    assert quadadrc.closed_loop is closed_loop and "closed_loop" in quadadrc.__all__
    for k, v in (("t_final", 2.0), ("noise_variance", 1.0), ("wind", "constant"),
                 ("compiled", True)):
        with pytest.raises(ValueError, match=f"^{k} is an option of a run, not of its closed "
                                             rf"loop: give it to simulate\(loop, {k}=\.\.\.\)$"):
            closed_loop("ladrc", 1, **{k: v})
    with pytest.raises(ValueError, match="controller is a ClosedLoop already"):
        closed_loop(closed_loop("ladrc", 1))
    with pytest.raises(ValueError, match="case = 9 is not known"):
        closed_loop("ladrc", 9)
    with pytest.raises(ValueError, match="did you mean 'load_mass'"):
        closed_loop("ladrc", 1, load_mas=1.0)
    loop = closed_loop("ladrc", 3, load_mass=2.0)
    assert loop.vehicle.load_mass == 2.0 and loop.vehicle.release.kind == "ramp"


def test_the_lyapunov_check_takes_a_loop_s_controller_and_vehicle():
    loop = closed_loop("bp-aladrc", 3, load_mass=2.0)       # a release: not the check's
    kw = {"samples": 60, "masses": (6.0,)}
    a = check("exact-observer", controller=loop, **kw)
    b = check("exact-observer", controller=loop.controller,
              vehicle=loop.vehicle.with_overrides(release=LoadRelease()), **kw)
    assert a.worst.vdot == b.worst.vdot and a.fraction_claim_holds == b.fraction_claim_holds
    assert a.vehicle.load_mass == 2.0 and a.vehicle.release.kind == "none"
    assert quadadrc.lyapunov(controller=loop, **kw).worst.vdot == a.worst.vdot
    for name, value in (("vehicle", loop.vehicle), ("kinematics", "paper"), ("w0_scale", 2.0),
                        ("pd_rate", 1.0)):
        with pytest.raises(ValueError, match=f"^{name} given with a ClosedLoop: the Lyapunov "
                                             "check uses it as it was built"):
            check("exact-observer", controller=loop, **{name: value}, **kw)
    with pytest.raises(ValueError, match="'ladrc' has no 'lyapunov' capability"):
        check("exact-observer", controller=closed_loop("ladrc", 1), **kw)


def test_the_quadratic_lyapunov_function_takes_a_loop_as_built():
    loop = closed_loop("ladrc", 1, load_mass=2.0)
    a = quadratic(loop, samples=40)
    b = quadratic("ladrc", samples=40, load_mass=2.0)
    assert a.exists and np.array_equal(a.P, b.P) and a.roa_level == b.roa_level
    assert a.vehicle.load_mass == 2.0
    with pytest.raises(ValueError, match="^load_mass given with a ClosedLoop"):
        quadratic(loop, samples=40, load_mass=1.0)
