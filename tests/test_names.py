# One name per concept: the renamed classes (the old names still resolve, warning, for one
# release), and the allocation beside its choices (controllers/allocation.py; sim/allocation.py
# a shim for one release).

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import quadadrc.analysis.studies.campaign as campaign
import quadadrc.analysis.studies.disturbances as dist
import quadadrc.controllers as controllers
import quadadrc.controllers.allocation as allocation
import quadadrc.controllers.base as base
import quadadrc.sim.api as api

# (module, old name, new name)
RENAMED = [(api, "Scenario", "PreparedRun"), (dist, "Scenario", "DisturbanceCase")]
IDS = [f"{m.__name__}.{old}" for m, old, _ in RENAMED]


@pytest.mark.parametrize("module, old, new", RENAMED, ids=IDS)
def test_an_old_name_is_the_new_class_and_warns(module, old, new):
    with pytest.warns(DeprecationWarning, match=rf"{module.__name__}\.{old} is now {new}"):
        got = getattr(module, old)
    assert got is getattr(module, new)
    with pytest.warns(DeprecationWarning, match=new):     # `from ... import Old` too
        ns: dict = {}
        exec(f"from {module.__name__} import {old} as got", ns)
    assert ns["got"] is getattr(module, new)


@pytest.mark.parametrize("module, old, new", RENAMED, ids=IDS)
def test_the_new_name_is_public_and_the_old_one_not(module, old, new):
    assert new in module.__all__ and old not in module.__all__
    assert old not in vars(module)             # only reachable through the warning
    star: dict = {}
    exec(f"from {module.__name__} import *", star)
    assert new in star and old not in star


@pytest.mark.parametrize("module", [api, dist], ids=lambda m: m.__name__)
def test_a_name_that_never_existed_is_still_an_attribute_error(module):
    with pytest.raises(AttributeError, match="no_such_name"):
        module.no_such_name  # noqa: B018


def test_scenario_is_the_campaigns_member_only():
    assert "Scenario" in campaign.__all__
    assert [f for f in campaign.Scenario.__dataclass_fields__] == ["id", "params", "seed"]
    assert campaign.Scenario is not api.PreparedRun
    assert campaign.Scenario is not dist.DisturbanceCase
    member = campaign.scenarios(campaign.Campaign(name="n", case=1, controller="ladrc",
                                                  grid={"load_mass": [1.0]}))[0]
    assert type(member) is campaign.Scenario


def test_the_renamed_classes_are_what_the_library_makes():
    assert all(type(d) is dist.DisturbanceCase for d in dist.SCENARIOS.values())
    assert type(api.prepare(api.STEPS, "ladrc", t_final=0.5)) is api.PreparedRun
    assert api.prepare.__annotations__["return"] in ("PreparedRun", api.PreparedRun)


def test_the_allocations_are_defined_beside_their_code():
    assert controllers.ALLOCATIONS is allocation.ALLOCATIONS
    assert base.ALLOCATIONS is allocation.ALLOCATIONS
    assert allocation.ALLOCATIONS == ("paper", "decoupled")
    assert "ALLOCATIONS" in allocation.__all__ and "ALLOCATIONS" in controllers.__all__
    assert "ALLOCATIONS" in base.__all__        # still named where it used to be defined


def test_the_closed_loop_uses_the_allocation_from_its_new_home():
    from quadadrc.sim import closed_loop
    assert closed_loop.allocate is allocation.allocate
    assert closed_loop.decoupling is allocation.decoupling


@pytest.mark.cli
def test_the_old_allocation_module_warns_and_is_its_new_home():
    new = "quadadrc.controllers.allocation"
    # the new home imports without a warning: the failure below is the shim's own
    ok = subprocess.run([sys.executable, "-W", "error", "-c", f"import {new}"],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    proc = subprocess.run([sys.executable, "-W", "error", "-c",
                           "import quadadrc.sim.allocation"], capture_output=True, text=True)
    assert proc.returncode != 0
    assert "DeprecationWarning" in proc.stderr and new in proc.stderr
    with pytest.warns(DeprecationWarning, match=new):
        shim = importlib.reload(importlib.import_module("quadadrc.sim.allocation"))
    assert shim.__all__ == allocation.__all__
    assert all(getattr(shim, n) is getattr(allocation, n) for n in allocation.__all__)


@pytest.mark.cli
def test_no_library_module_imports_the_old_allocation_path():
    code = ("import sys, quadadrc\n"
            "import quadadrc.sim.api, quadadrc.sim.closed_loop, quadadrc.analysis.limit_cycles\n"
            "quadadrc.simulate(1, 'ladrc', t_final=0.2)\n"
            "print('quadadrc.sim.allocation' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
