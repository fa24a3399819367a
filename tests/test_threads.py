"""Simulations from several threads at once (a Dask worker with several threads, a user's
thread pool) give what the same calls give one after another: the function buffers the
simulator evaluates through are per thread (sim/stepping.py ``FunctionBuffers``). Before,
two threads wrote their arrays into one buffer: runs failed (CV_ILL_INPUT) or the process
aborted with a corrupted heap."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np

import quadadrc
from quadadrc.sim.stepping import FunctionBuffers

LOADS = np.linspace(0.0, 3.0, 8)


def _run(m: float):
    r = quadadrc.simulate(1, "ladrc", load_mass=float(m), t_final=2.0)
    return r.status, np.array(r["z"]), np.array(r["phi"])


def test_threads_give_the_serial_runs():
    serial = [_run(m) for m in LOADS]
    with ThreadPoolExecutor(4) as ex:
        threaded = list(ex.map(_run, LOADS))
    for (s0, z0, p0), (s1, z1, p1) in zip(serial, threaded, strict=True):
        assert s0 == s1 == "ok"
        assert np.array_equal(z0, z1) and np.array_equal(p0, p1)


def test_each_thread_has_its_own_buffer():
    x = ca.SX.sym("x")
    F = ca.Function("F", [x], [2 * x])
    fb = FunctionBuffers()
    mine = fb.buffer(F)
    other = []
    t = threading.Thread(target=lambda: other.append(fb.buffer(F)))
    t.start()
    t.join()
    assert fb.buffer(F) is mine and other[0] is not mine
