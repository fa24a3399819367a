"""The per-structure caches are typed objects owned by the modules that fill them."""

from __future__ import annotations

from quadadrc.analysis.linear import LinearCache, analyse, linear_model, loop_matrix
from quadadrc.sim.api import prepare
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
