# Every docstring example of the package runs (imported by its quadadrc.* name).
import doctest
import importlib
import importlib.util
import pkgutil

import pytest

import quadadrc

# The packages themselves too: quadadrc's and quadadrc.controllers' __init__ hold the
# top-level functions (controller, register_controller) and their examples; and every
# module of their subpackages.
PACKAGES = ("model", "controllers", "sim", "analysis", "reports", "cli")
MODULES = sorted({"quadadrc"} | {f"quadadrc.{sub}" for sub in PACKAGES}
                 | {m.name for m in pkgutil.walk_packages(quadadrc.__path__, "quadadrc.")
                    if not m.name.endswith("__main__")}
                 | {m.name for sub in PACKAGES       # subpackages too (analysis.studies, ...)
                    for m in pkgutil.walk_packages(
                        importlib.import_module(f"quadadrc.{sub}").__path__,
                        f"quadadrc.{sub}.")})


# examples that run a study (a second or more): left out of make test-fast
SLOW = {"quadadrc.analysis.limit_cycles", "quadadrc.analysis.spec_tuning",
        "quadadrc.analysis.robust_tuning", "quadadrc.model.newton_euler_sympy",
        "quadadrc.analysis.studies.rigid_body", "quadadrc.analysis.studies.comparison"}




def _moved(name: str) -> bool:
    """A module kept where it used to live (it re-exports its new home and warns on import;
    tests/test_layers.py checks that): its examples are its new home's."""
    spec = importlib.util.find_spec(name)
    with open(spec.origin) as fh:
        return fh.read(12) == '"""Moved to '


@pytest.mark.parametrize("name", [pytest.param(m, marks=pytest.mark.slow) if m in SLOW else m
                                  for m in MODULES if not _moved(m)])
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0
