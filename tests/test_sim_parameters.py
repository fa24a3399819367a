# Parameters as inputs: one graph per structure, a scenario a vector of numbers. The cached,
# parametric path against an independent one (the numbers substituted into the graph and a
# fresh CVODES integrator), and the structure key against numbers baked into a controller.

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import quadadrc
from quadadrc.analysis.studies.cases import prepare
from quadadrc.controllers import LADRC, make_controller
from quadadrc.model import graph_parameters as parameters
from quadadrc.model.params import LoadRelease, VehicleParams
from quadadrc.sim.closed_loop import build_closed_loop
from quadadrc.sim.references import ReferenceSet


def test_parameter_split_of_a_dataclass():
    v = VehicleParams(release=LoadRelease(kind="ramp", final_load=0.5))
    names = parameters.parameter_names(v, "vehicle")
    assert "vehicle.release.final_load" in names and "vehicle.kinematics" not in names
    assert len(parameters.values(v)) == len(names)
    assert ("kinematics", "'paper'") in parameters.structure(v)
    # numbers do not change the structure; a string or a bool does
    assert parameters.structure(v) == parameters.structure(v.with_overrides(Ix=2.0))
    assert parameters.structure(v) != parameters.structure(v.with_overrides(arm_model="rigid"))
    sym, theta = parameters.symbolic(v, "vehicle")
    f = ca.Function("m", [theta], [sym.total_mass, sym.released_mass_max])
    np.testing.assert_allclose(np.asarray(f(parameters.values(v))).ravel(), [8.0, 2.5])


@pytest.mark.parametrize("name, kw", [("ladrc", {"load_mass": 1.2, "Ix": 0.7}),
                                      ("bp-aladrc", {"load_mass": 4.0, "pd_rate": 0.05}),
                                      ("dsadrc", {"kinematics": "rigid-body",
                                                  "allocation": "decoupled", "arm": 0.2})])
def test_parametric_graph_equals_numbers_substituted(name, kw):
    """The shared graph with this scenario's numbers as inputs against the same numbers
    substituted into it (constants folded): the right-hand sides agree on random states to
    rounding, and the simulated trajectory is within the integration tolerance of a tight
    integration of the substituted graph by a CVODES integrator built for this run alone."""
    sc = prepare(1, name, t_final=3.0, **kw)
    cl = sc.closed_loop
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = cl.x0 + rng.normal(0.0, 0.3, cl.n_states)
        t, d = rng.uniform(0, 3), rng.normal(0, 1, 4)
        a = np.asarray(cl.graph.rhs(t, x, cl.p(d))).ravel()
        b = np.asarray(cl.rhs(t, x, d)).ravel()
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    r = sc.run()
    grid = sc.settings.grid()
    F = ca.integrator("independent", "cvodes", cl.dae, 0.0, grid[1:],
                      {"reltol": 1e-11, "abstol": 1e-13})
    X = np.asarray(F(x0=cl.x0, p=np.zeros(4))["xf"]).T
    got = np.column_stack([r[n] for n in cl.state_names])[1:]
    scale = np.maximum(1.0, np.abs(X).max(axis=0))
    assert (np.abs(got - X) / scale).max() < 1e-5          # rtol 1e-8 over 3 s


def test_one_graph_per_structure():
    v1, v2 = VehicleParams(load_mass=1.0), VehicleParams(load_mass=5.0, Iz=2.0)
    ref = ReferenceSet.case1()
    a = build_closed_loop(v1, LADRC(v1), ref)
    b = build_closed_loop(v2, LADRC(v2), ref)
    assert a.graph is b.graph and not np.array_equal(a.theta, b.theta)
    c = build_closed_loop(v1, make_controller("ladrc", v1, LADRC.params_class(
        allocation="decoupled")), ref)
    d = build_closed_loop(v1.with_overrides(kinematics="rigid-body"), LADRC(v1), ref)
    assert c.graph is not a.graph and d.graph is not a.graph


def test_a_number_kept_outside_params_is_structure_not_shared():
    """A controller that copies a number into an attribute must not get another scenario's
    graph with that number baked in: the attribute is part of the structure key."""
    v = VehicleParams()

    class Baked(LADRC):
        def __init__(self, vehicle, params=None, seed=None, gain=1.0):
            super().__init__(vehicle, params, seed)
            self.gain = gain

        def channel_command(self, i, ctx):
            return self.gain * super().channel_command(i, ctx)

    ref = ReferenceSet.case1()
    a = build_closed_loop(v, Baked(v, gain=1.0), ref)
    b = build_closed_loop(v, Baked(v, gain=0.5), ref)
    assert a.graph is not b.graph
    ua = np.asarray(a.core(0, a.x0 + 0.1, np.zeros(4), np.ones((4, 3)), np.zeros(4),
                           np.ones(4))[2])
    ub = np.asarray(b.core(0, b.x0 + 0.1, np.zeros(4), np.ones((4, 3)), np.zeros(4),
                           np.ones(4))[2])
    np.testing.assert_allclose(ub, 0.5 * ua, rtol=1e-12)


def test_a_new_parameter_set_costs_no_build(monkeypatch):
    """New numbers -- the vehicle's and the controller's (a bandwidth scale, one channel's
    tuning, the BP learning rate) -- reuse the graph: nothing is built after the first call."""
    from quadadrc.sim import closed_loop as clm
    built = []
    real = clm._build_graph
    monkeypatch.setattr(clm, "_build_graph", lambda *a: built.append(a[-1]) or real(*a))
    phi = quadadrc.controller("ladrc").params.phi
    for name, values in [("ladrc", [{"load_mass": 2.3}, {"w0_scale": 1.3},
                                    {"phi": type(phi)(w0=25.0, wc=4.0, b0=phi.b0)}]),
                         ("bp-aladrc", [{"pd_rate": 0.05}, {"pd_rate": 0.02}]),
                         ("dsadrc", [{"wc_scale": 0.8}, {"load_mass": 1.0}])]:
        prepare(1, name, t_final=0.5)
        n = len(built)
        for kw in values:
            prepare(1, name, t_final=0.5, **kw)
        assert len(built) == n, (name, values)


@pytest.mark.parametrize("name, kw", [("ladrc", {"w0_scale": 1.4, "wc_scale": 0.8}),
                                      ("bp-aladrc", {"pd_rate": 0.02, "load_mass": 3.0})])
def test_controller_numbers_on_a_warm_graph_equal_a_cold_one(name, kw):
    """The graph built for the default numbers and then given new controller numbers gives
    the trajectory a graph built afresh for those numbers gives."""
    from quadadrc.sim import closed_loop as clm
    warm = quadadrc.simulate(1, name, t_final=2.0)
    warm = quadadrc.simulate(1, name, t_final=2.0, **kw)
    clm._GRAPHS.clear()
    cold = quadadrc.simulate(1, name, t_final=2.0, **kw)
    default = quadadrc.simulate(1, name, t_final=2.0)
    for s in ("z", "phi", "theta", "psi"):
        np.testing.assert_allclose(warm[s], cold[s], rtol=1e-12, atol=1e-12)
    assert np.abs(warm["z"] - default["z"]).max() > 1e-3     # the numbers did change the run


@pytest.mark.parametrize("change", ["one element of 2000", "the ninth digit"])
def test_an_array_kept_outside_params_is_keyed_by_its_values(change):
    """Arrays a controller keeps are keyed by their bytes, not their repr (which elides
    beyond 1000 elements and rounds to 8 digits): two controllers that differ only there
    never share a graph."""
    v = VehicleParams()

    class Table(LADRC):
        def __init__(self, vehicle, params=None, seed=None, gain=1.0):
            super().__init__(vehicle, params, seed)
            self.table = np.ones(2000) if change.startswith("one") else np.ones(3)
            self.table[len(self.table) // 2] = gain

        def channel_command(self, i, ctx):
            return self.table[len(self.table) // 2] * super().channel_command(i, ctx)

    g = 0.5 if change.startswith("one") else 1.0 + 1e-10    # elided / rounded away
    a, b = Table(v), Table(v, gain=g)
    assert repr(a.table) == repr(b.table)                 # what the key used to compare
    ref = ReferenceSet.case1()
    assert build_closed_loop(v, a, ref).graph is not build_closed_loop(v, b, ref).graph


def test_metrics_are_the_result_s_and_computed_once():
    from quadadrc.sim.metrics import trajectory_metrics
    r = quadadrc.simulate(1, "ladrc", t_final=3.0)
    assert r.metrics is r.metrics and r.metrics == trajectory_metrics(r)


def test_structure_exceptions_are_field_metadata_and_the_old_dunders_warn():
    import dataclasses
    import warnings

    from quadadrc.model.graph_parameters import parameter_names, structural, structure
    from quadadrc.model.params import VehicleParams

    # the vehicle's: a rotor lag, a sensor delay, a hook offset decide states and terms
    assert structure(VehicleParams(motor_tau=0.05)) == structure(VehicleParams(motor_tau=0.2))
    assert structure(VehicleParams(motor_tau=0.05)) != structure(VehicleParams())
    assert structure(VehicleParams(hook_z=-0.2)) != structure(VehicleParams())
    assert "motor_tau" in parameter_names(VehicleParams())       # still a graph parameter

    @dataclasses.dataclass(frozen=True)
    class Order:
        n: int = structural(2)               # whole number, structure
        k: float = 1.0
    assert "n" not in parameter_names(Order()) and "k" in parameter_names(Order())
    assert structure(Order(n=3)) != structure(Order(n=2))

    @dataclasses.dataclass(frozen=True)
    class Old:
        __structural__ = ("n",)
        n: int = 2
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert "n" not in parameter_names(Old())
    assert any("field metadata" in str(x.message) for x in w)
