import contextlib
import os
import sys

import pytest
from hypothesis import settings

from quadadrc.analysis.studies.cases import simulate

# The property tests draw the same examples on every run ("repeatable", the default), so that
# CI passes or fails on the code, not on the draw; `QUADADRC_HYPOTHESIS=explore pytest` draws
# fresh random examples (and more of them) to look for new failures.
settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False, max_examples=600)
settings.load_profile(os.environ.get("QUADADRC_HYPOTHESIS", "repeatable"))


@contextlib.contextmanager
def _registry_restored():
    """The controller registry (``quadadrc.controllers.CONTROLLERS``) and the files
    ``--import`` loaded (``analysis.studies.campaign._LOADED``, the modules they became) as
    they were before: a test that registers a controller (``--import
    examples/custom_controller.py`` registers ``pid``) leaves no name behind for the tests
    after it. Both together: a file still counted as loaded is not loaded again, so its
    controller would stay unregistered."""
    from quadadrc.analysis.studies import campaign
    from quadadrc.controllers import CONTROLLERS
    registered, loaded = dict(CONTROLLERS), dict(campaign._LOADED)
    modules = {n for n in sys.modules if n.startswith("quadadrc_user_")}
    try:
        yield
    finally:
        CONTROLLERS.clear()
        CONTROLLERS.update(registered)
        campaign._LOADED.clear()
        campaign._LOADED.update(loaded)
        for name in [n for n in sys.modules if n.startswith("quadadrc_user_")
                     and n not in modules]:
            del sys.modules[name]


@pytest.fixture(autouse=True)
def _controller_registry_per_test():
    """Every test starts with the registry the one before it started with (a dict copy)."""
    with _registry_restored():
        yield


@pytest.fixture(scope="module")
def registry_per_module():
    """For a module-scoped fixture that registers a controller for its module's tests (it
    asks for this one): undone when the module's tests are done."""
    with _registry_restored():
        yield


@pytest.fixture(scope="session")
def case1_ladrc():
    """Case Study 1 with LADRC, verified (shared: the suite simulates it once)."""
    return simulate(case=1, controller="ladrc", verify=True)


@pytest.fixture
def hover_channel_blocks():
    """Linearise a controller's closed loop at hover (no drag, so b0 = b exactly) and return
    (controller, {channel: (A block of the channel's states, largest coupling to the rest)}).

    The channel's states are its output, rate, LESO and any ``<prefix>_<ch>`` extras."""
    import numpy as np

    from quadadrc.analysis.jacobian import state_jacobian
    from quadadrc.controllers import CHANNELS
    from quadadrc.model.params import VehicleParams
    from quadadrc.sim.closed_loop import build_closed_loop
    from quadadrc.sim.references import ReferenceSet, Step

    def build(cls, extra=()):
        v = VehicleParams(drag=0.0)
        c = cls(v)
        ref = ReferenceSet(z=Step(6.0), phi=Step(0.0), theta=Step(0.0), psi=Step(0.0))
        xp = np.zeros(12)
        xp[2] = 6.0
        cl = build_closed_loop(v, c, ref, x0_plant=xp)
        x = cl.x0.copy()
        x[cl.state_names.index("z3_z")] = -v.g     # observer at the equilibrium: f_z = -g
        assert np.abs(np.asarray(cl.rhs(0.0, x, np.zeros(4)))).max() < 1e-12
        A = np.asarray(state_jacobian(cl)(0.0, x, np.zeros(4)))
        blocks = {}
        for ch in CHANNELS:
            dot = {"z": "vz"}.get(ch, f"{ch}_dot")
            names = ((ch, dot, f"z1_{ch}", f"z2_{ch}", f"z3_{ch}")
                     + tuple(f"{e}_{ch}" for e in extra))
            idx = [cl.state_names.index(n) for n in names]
            rest = [k for k in range(A.shape[0]) if k not in idx]
            blocks[ch] = (A[np.ix_(idx, idx)], np.abs(A[np.ix_(idx, rest)]).max())
        return c, blocks

    return build


# -- the full report, built once in the background ------------------------------------------
# `make report`'s report takes about 4 minutes on one core: the suite starts it in a second
# process as soon as the tests are collected (when a selected test asks for it) and runs the
# tests that read it last, so that it is built on the second core while the rest runs.

@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    # a test that reads the whole report waits for it: slow, whatever its own cost
    for it in items:
        if "full_report" in getattr(it, "fixturenames", ()):
            it.add_marker(pytest.mark.slow)
            it.add_marker(pytest.mark.report)   # tools/run_tests.py keeps these together


@pytest.hookimpl(trylast=True)
def pytest_collection_finish(session):
    import subprocess
    import sys
    import tempfile
    from pathlib import Path
    wanted = [it for it in session.items if "full_report" in getattr(it, "fixturenames", ())]
    if not wanted:
        return
    session.items[:] = [it for it in session.items if it not in wanted] + wanted
    out = Path(tempfile.mkdtemp(prefix="quadadrc-report-"))
    log = open(out.parent / f"{out.name}.log", "w")
    session.config._quadadrc_report = (out, log, subprocess.Popen(
        [sys.executable, "-m", "quadadrc", "report", "--out", str(out / "report")],
        stdout=log, stderr=subprocess.STDOUT))
    # and the compiled libraries the compiled-path tests use, on the same second core: on a
    # fresh machine (an empty compile cache) they cost the tests' core about 45 s otherwise
    # (the report solves its time-optimal problems in a process of its own, ahead of its
    # physics section: reports.sections.prefetch_solves)
    session.config._quadadrc_prewarm = [subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name(script))],
        stdout=log, stderr=subprocess.STDOUT)
        for script in ("prewarm_compiled.py",)]
    # The report is the session's longest chain (about 4.5 minutes of one core, cold) and the
    # tests that read it wait for it: the tests give way to it (a lower priority for this
    # process and the command line's, tools/run_tests.py), and use what it leaves.
    os.nice(5)


def pytest_sessionfinish(session, exitstatus):
    import shutil
    for warm in getattr(session.config, "_quadadrc_prewarm", ()):
        if warm.poll() is None:
            warm.kill()
    job = getattr(session.config, "_quadadrc_report", None)
    if job is not None:
        out, log, proc = job
        if proc.poll() is None:
            proc.kill()
        log.close()
        shutil.rmtree(out, ignore_errors=True)


@pytest.fixture(scope="session")
def full_report(pytestconfig):
    """The folder of the full report (`quadadrc report --out`), built in the background."""
    job = getattr(pytestconfig, "_quadadrc_report", None)
    assert job is not None, "the background report was not started"
    out, log, proc = job
    rc = proc.wait(timeout=3600)
    log.flush()
    text = open(log.name).read()
    assert rc == 0, text[-3000:]
    return out / "report"
