import pytest

from quadadrc.sim.api import simulate


@pytest.fixture(scope="session")
def case1_ladrc():
    """Case Study 1 with LADRC, verified (shared: the suite simulates it once)."""
    return simulate(case=1, controller="ladrc", verify=True)
