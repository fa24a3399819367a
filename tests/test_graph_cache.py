"""The per-structure caches are typed objects owned by the modules that fill them."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from quadadrc.analysis.linear import LinearCache, analyse, linear_model, loop_matrix
from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.stepping import FunctionBuffers, numpy_call
from quadadrc.sim.trim import TrimCache


def test_each_module_s_cache_is_one_object_per_structure_and_filled_by_its_module():
    cl = prepare(1, "ladrc", load_mass=1.0).closed_loop
    other = prepare(1, "ladrc", load_mass=2.0).closed_loop       # the same structure
    rigid = prepare(1, "ladrc", kinematics="rigid-body").closed_loop
    assert other.graph is cl.graph and rigid.graph is not cl.graph
    analyse(cl, ts=0.01)
    loop_matrix(cl, linear_model(cl).trim)
    trim, lin = cl.graph.cache.owned(TrimCache), cl.graph.cache.owned(LinearCache)
    assert trim is other.graph.cache.owned(TrimCache)
    assert trim.newton is not None and lin.jacobians is not None and lin.loop_A is not None
    assert (0.01, "euler") in lin.sampled_jac          # keyed by (ts, discretization)
    assert rigid.graph.cache.owned(LinearCache) is not lin           # its own structure's


def test_function_buffers_are_one_per_function_reused_and_never_shared():
    x = ca.SX.sym("x", 2)
    F = ca.Function("F", [x], [2 * x])
    G = ca.Function("G", [x], [ca.vertcat(x, -x)])          # another output size
    fb = FunctionBuffers()
    np.testing.assert_array_equal(numpy_call(F, {0: [1.0, 2.0]}, 0, fb).ravel(), [2, 4])
    buf = fb.buffer(F)
    np.testing.assert_array_equal(numpy_call(F, {0: [3.0, 1.0]}, 0, fb).ravel(), [6, 2])
    assert fb.buffer(F) is buf and len(fb) == 1                    # reused, not rebuilt
    np.testing.assert_array_equal(numpy_call(G, {0: [1.0, 2.0]}, 0, fb).ravel(), [1, 2, -1, -2])
    assert len(fb) == 2 and fb.buffer(G) is not buf and F in fb and G in fb
    # An entry left at G's id by another function (as when a freed Function's id is reused)
    # is never handed to G: the entry must hold G itself.
    fb._entries[id(G)] = fb._entries[id(F)]
    assert G not in fb
    np.testing.assert_array_equal(numpy_call(G, {0: [1.0, 2.0]}, 0, fb).ravel(), [1, 2, -1, -2])
    assert fb.buffer(G) is not buf and fb.buffer(F) is buf


def test_a_structure_s_function_buffers_are_its_owned_object():
    run = prepare(1, "ladrc", load_mass=1.0, t_final=1.0)
    run.run()
    cache = run.closed_loop.graph.cache
    assert len(cache.owned(FunctionBuffers)) >= 2      # the integrator's and the signal map's
    other = prepare(1, "ladrc", load_mass=2.0).closed_loop      # the same structure
    assert other.graph.cache.owned(FunctionBuffers) is cache.owned(FunctionBuffers)
    assert not hasattr(cache, "buffers")                        # no untyped dict left
    with pytest.raises(ValueError, match="cache = dict is not allowed; allowed: a "
                                         "FunctionBuffers"):
        numpy_call(ca.Function("F", [ca.SX.sym("x")], [ca.SX(1)]), {}, 0, {})


def test_the_simulator_s_caches_are_owned_objects_and_the_graph_s_holds_only_those():
    import dataclasses

    from quadadrc.sim.closed_loop import GraphCache
    from quadadrc.sim.sampled import SampledCache
    from quadadrc.sim.simulator import SimulatorCache
    from quadadrc.sim.stepping import BlockMaps
    assert [f.name for f in dataclasses.fields(GraphCache)] == ["_owned"]
    run = prepare(1, "ladrc", load_mass=1.0, t_final=1.0)
    run.run()
    held = prepare(2, "ladrc", t_final=0.5)          # noise holds: the one-interval steps
    held.run()
    sampled = prepare(1, "ladrc", ts=0.01, t_final=0.5)
    sampled.run()
    cache = run.closed_loop.graph.cache
    sim = cache.owned(SimulatorCache)
    assert len(sim.integrators) >= 1 and len(sim.signal_maps) >= 1
    assert len(held.closed_loop.graph.cache.owned(SimulatorCache).hold_steps) >= 1
    assert len(held.closed_loop.graph.cache.owned(BlockMaps).blocks) >= 1
    steps = sampled.closed_loop.graph.cache.owned(SampledCache).steps
    n = len(steps)
    # this run's step is there (other tests of the process may have added other samplings)
    assert any(k[:2] == (0.01, "euler") for k in steps)
    again = prepare(1, "ladrc", ts=0.01, t_final=0.5, load_mass=2.0)      # another number
    again.run()
    assert again.closed_loop.graph.cache.owned(SampledCache).steps is steps and len(steps) == n
