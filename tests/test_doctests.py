# Every docstring example of the package runs (imported by its quadadrc.* name).
import doctest
import importlib
import pkgutil

import pytest

import quadadrc

# The packages themselves too: quadadrc's and quadadrc.controllers' __init__ hold the
# top-level functions (controller, register_controller) and their examples.
PACKAGES = ("model", "controllers", "sim", "analysis", "reports")
MODULES = sorted({"quadadrc"} | {f"quadadrc.{sub}" for sub in PACKAGES}
                 | {m.name for m in pkgutil.walk_packages(quadadrc.__path__, "quadadrc.")
                    if not m.name.endswith("__main__")}
                 | {f"quadadrc.{sub}.{m.name}" for sub in PACKAGES
                    for m in pkgutil.iter_modules(
                        importlib.import_module(f"quadadrc.{sub}").__path__)})


# examples that run a study (a second or more): left out of make test-fast
SLOW = {"quadadrc.analysis.limit_cycles", "quadadrc.analysis.spec_tuning",
        "quadadrc.analysis.robust_tuning", "quadadrc.model.newton_euler_sympy"}


@pytest.mark.parametrize("name", [pytest.param(m, marks=pytest.mark.slow) if m in SLOW else m
                                  for m in MODULES])
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0
