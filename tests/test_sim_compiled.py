import shutil

import numpy as np
import pytest

from quadadrc.sim.api import prepare
from quadadrc.sim.simulator import integrate

pytestmark = pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")),
                                reason="no C compiler")


def test_compiled_rhs_gives_the_same_trajectory_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("QUADADRC_CACHE", str(tmp_path))
    a = integrate(prepare(1, "ladrc", compiled=True).closed_loop,
                  prepare(1, "ladrc", compiled=True).settings)
    libs = list(tmp_path.glob("*.so"))
    assert len(libs) == 1
    sc = prepare(1, "ladrc")
    b = integrate(sc.closed_loop, sc.settings)
    np.testing.assert_allclose(a.X, b.X, rtol=1e-12, atol=1e-12)
    assert a.stats["nfevals"] == b.stats["nfevals"]
    mtime = libs[0].stat().st_mtime
    integrate(prepare(1, "ladrc", compiled=True).closed_loop, sc.settings.__class__(compiled=True))
    assert list(tmp_path.glob("*.so")) == libs and libs[0].stat().st_mtime == mtime   # reused
