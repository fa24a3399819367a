"""The function-buffer path (sim/stepping.py) against CasADi's own evaluation, and the
trajectory layout the simulator and the signal map share."""

import casadi as ca
import numpy as np
import pytest

import quadadrc
from quadadrc.sim.stepping import FunctionBuffers, numpy_call, trajectory


def _f():
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    y = ca.vertcat(ca.sin(x[0]) * p[0], x[1] * x[2] + p[1], ca.exp(-x[2]))
    return ca.Function("f", [x, p], [y, ca.jacobian(y, x)], ["x", "p"], ["y", "J"])


def test_buffer_call_equals_casadi_call_with_sparse_jacobian_dense():
    f = _f()
    x, p = np.array([0.3, -1.2, 0.7]), np.array([2.0, 0.5])
    y, J = numpy_call(f, {"x": x, "p": p}, ["y", "J"], FunctionBuffers())
    y_ref, J_ref = f(x, p)
    assert f.sparsity_out(1).nnz() < 9          # the Jacobian is structurally sparse
    np.testing.assert_array_equal(y.ravel(), np.asarray(y_ref).ravel())
    np.testing.assert_array_equal(J, np.asarray(ca.densify(J_ref)))


def test_into_writes_the_callers_array_and_refuses_a_wrong_layout():
    f = _f().map(5)
    X = np.random.default_rng(0).normal(size=(3, 5))
    P = np.ones((2, 5))
    out = np.full((3, 5), np.nan, order="F")
    fb = FunctionBuffers()
    res = numpy_call(f, {0: X, 1: P}, "y", fb, into={"y": out})
    assert np.shares_memory(res, out)
    np.testing.assert_array_equal(out, np.asarray(f(X, P)[0]))
    with pytest.raises(RuntimeError, match="Fortran-contiguous"):
        numpy_call(f, {0: X, 1: P}, "y", fb, into={"y": np.empty((3, 5))})   # C order
    with pytest.raises(RuntimeError, match="dense"):
        numpy_call(f, {0: X, 1: P}, "y", fb, into={"J": np.empty((3, 15), order="F")})
    with pytest.raises(RuntimeError, match="takes 15"):
        numpy_call(f, {0: X[:, :4], 1: P}, "y", fb)


def test_trajectory_layout_is_what_the_signal_map_reads():
    x0 = np.arange(4.0)
    XT = np.arange(12.0).reshape(4, 3)
    X = trajectory(x0, XT)
    assert X.shape == (4, 4) and X.T.flags.f_contiguous
    np.testing.assert_array_equal(X[0], x0)
    np.testing.assert_array_equal(X[1:], XT.T)


def test_a_result_is_not_overwritten_by_the_next_call():
    # The buffers are reused from call to call; a result's arrays must not be.
    a = quadadrc.simulate(1, "ladrc", load_mass=1.0, t_final=2.0)
    za = a.columns["z"].copy()
    b = quadadrc.simulate(1, "ladrc", load_mass=5.0, t_final=2.0)
    np.testing.assert_array_equal(a.columns["z"], za)
    assert not np.allclose(a.columns["z"], b.columns["z"])
