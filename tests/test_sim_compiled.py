import shutil

import numpy as np
import pytest

from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.simulator import integrate

pytestmark = pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")),
                                reason="no C compiler")


def test_compiled_rhs_gives_the_same_trajectory_and_is_cached(tmp_path, monkeypatch):
    # CVODES on the compiled right-hand side (native=False: compiled=True alone runs the
    # whole-run integrator of sim/native.py) is CVODES on the graph, to rounding.
    from collections import OrderedDict

    from quadadrc.sim import closed_loop
    monkeypatch.setenv("QUADADRC_CACHE", str(tmp_path))
    # as in a new process: no graph (and so no library) loaded by an earlier test
    monkeypatch.setattr(closed_loop, "_GRAPHS", OrderedDict())
    c = prepare(1, "ladrc", compiled=True)
    a = integrate(c.closed_loop, c.settings, native=False)
    libs = list(tmp_path.glob("*.so"))
    assert len(libs) == 1
    sc = prepare(1, "ladrc")
    b = integrate(sc.closed_loop, sc.settings)
    np.testing.assert_allclose(a.X, b.X, rtol=1e-12, atol=1e-12)
    assert a.stats["nfevals"] == b.stats["nfevals"]
    mtime = libs[0].stat().st_mtime
    integrate(prepare(1, "ladrc", compiled=True).closed_loop, c.settings, native=False)
    assert list(tmp_path.glob("*.so")) == libs and libs[0].stat().st_mtime == mtime   # reused


@pytest.mark.slow
def test_compiled_bdf_carries_its_jacobian(tmp_path, monkeypatch):
    # Adams needs only forward derivatives in the library; BDF's Newton iteration needs the
    # Jacobian as well. The library's Jacobian is not the one CVODES builds itself from the
    # graph (its Newton matrices differ in rounding), so the runs agree to the tolerance.
    monkeypatch.setenv("QUADADRC_CACHE", str(tmp_path))
    kw = {"t_final": 1.0, "method": "bdf"}
    a = prepare(1, "ladrc", compiled=True, **kw)
    b = prepare(1, "ladrc", **kw)
    ra, rb = integrate(a.closed_loop, a.settings), integrate(b.closed_loop, b.settings)
    assert ra.stats["nlinsetups"] > 0 and rb.stats["nlinsetups"] > 0
    np.testing.assert_allclose(ra.X, rb.X, rtol=1e-6, atol=1e-8)
    assert len(list(tmp_path.glob("*.so"))) == 1
