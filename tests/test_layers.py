"""The package's layer order, read from the source (``make check`` runs this file).

validation, files, outdir < model < controllers < sim < analysis < analysis.studies < reports
< cli: a module
imports only from its own layer or below, at module level or inside a function alike (a
function-level import is still a dependency; it only hides it). ``quadadrc/__init__.py`` is
the facade over all of them and is not in the order. And the first ``simulate()`` stays
light: none of the analysis libraries is imported by it.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# installed subpackage -> source folder (pyproject.toml's package-dir)
FOLDERS = {"model": "model", "controllers": "controllers", "sim": "sim", "analysis": "analysis",
           "reports": "reports", "": "src/quadadrc"}
ORDER = {"validation": 0, "files": 0, "outdir": 0, "deprecation": 0, "model": 1,
         "controllers": 2, "sim": 3, "analysis": 4, "reports": 5, "cli": 6, "__main__": 6}
# Modules kept for one release where they used to live: each re-exports its new home
# (elsewhere in the order) and warns (CHANGELOG.md has the table).
SHIMS = {"quadadrc.analysis.metrics": "quadadrc.sim.metrics",
         "quadadrc.controllers.codegen": "quadadrc.sim.codegen",
         "quadadrc.analysis.claims": "quadadrc.analysis.studies.claims",
         "quadadrc.analysis.tuning": "quadadrc.analysis.studies.rate_search",
         "quadadrc.analysis.rigid_body": "quadadrc.analysis.studies.rigid_body",
         "quadadrc.analysis.disturbance_study": "quadadrc.analysis.studies.disturbances",
         "quadadrc.sim.allocation": "quadadrc.controllers.allocation",
         "quadadrc.model.parameters": "quadadrc.model.graph_parameters",
         "quadadrc.sim.cases": "quadadrc.analysis.studies.cases",
         "quadadrc.sim.campaign": "quadadrc.analysis.studies.campaign"}


def _modules():
    """(dotted module name, path) of every library module."""
    for sub, folder in FOLDERS.items():
        base = ROOT / folder
        for p in sorted(base.rglob("*.py")):
            parts = list(p.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(["quadadrc", *([sub] if sub else []), *parts]), p


def _imports(name: str, path: Path):
    """(imported quadadrc module, line) for every import statement of the module."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if node.module is None:        # from . import x: x is a module of the package
                for a in node.names:
                    yield f"{target}.{a.name}", node.lineno
            else:
                yield target, node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and node.args[0].value.startswith("quadadrc")):
            yield node.args[0].value, node.lineno     # an import by name is an import too


def _layer(module: str) -> float | None:
    parts = module.split(".")
    if len(parts) < 2 or parts[0] != "quadadrc":
        return None
    if parts[1:3] == ["analysis", "studies"]:
        return ORDER["analysis"] + 0.5    # the studies stand on the generic analyses
    return ORDER.get(parts[1])


def _upward(name: str, path: Path):
    """(line, target) of each import of the module against the order; one exception: a
    deprecated path that reaches a moved module's new home (a value of SHIMS) on a line
    marked ``# shim:``, kept for one release like the shim itself."""
    own = _layer(name)
    if own is None or name in SHIMS:
        return
    lines = path.read_text().splitlines()
    for target, line in _imports(name, path):
        other = _layer(target)
        if "# shim:" in lines[line - 1] and target in SHIMS.values():
            continue
        if other is not None and other > own:
            yield line, target


def upward_imports() -> list[str]:
    return [f"{path.relative_to(ROOT)}:{line}: {name} imports {target}"
            for name, path in _modules() for line, target in _upward(name, path)]


def test_a_shim_marked_import_may_reach_only_a_moved_modules_home(tmp_path):
    p = tmp_path / "api.py"
    p.write_text("import importlib\n\n\ndef f():\n"
                 "    importlib.import_module('quadadrc.analysis.studies.cases')  # shim: x\n"
                 "    importlib.import_module('quadadrc.analysis.linear')  # shim: not a home\n"
                 "    importlib.import_module('quadadrc.analysis.studies.cases')\n")
    assert list(_upward("quadadrc.sim.api", p)) == [(6, "quadadrc.analysis.linear"),
                                                    (7, "quadadrc.analysis.studies.cases")]


# Third-party modules a function may import when it needs them: they take a second or more to
# load and a first simulate() never needs them (test below).
HEAVY = {"control", "scipy", "matplotlib", "sympy", "pandas", "dask", "distributed", "tqdm",
         "numba"}
# ... and the one standard-library module that costs a first simulate() as much (about 95 ms
# with what it imports; only a run's recorded versions need it)
HEAVY_STDLIB = {"importlib.metadata"}


def _function_level_imports(name: str, path: Path):
    """(line, what, why it is not allowed) for each import inside a function of the module
    that the rule below refuses: a quadadrc module (unless the line says ``# cycle:``, or
    ``# shim:`` for a deprecated name reaching its new home through the old module's shim), a
    third-party module that is not heavy, or a name the module already imports at the top."""
    source = path.read_text()
    lines = source.splitlines()
    tree = ast.parse(source, str(path))
    top = set()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            top |= {(node.level, node.module, a.name) for a in node.names}
        elif isinstance(node, ast.Import):
            top |= {(0, a.name, a.name) for a in node.names}
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    inside = {id(node): node for fn in ast.walk(tree)
              if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
              for node in ast.walk(fn)}      # a nested function's imports counted once
    for node in sorted(inside.values(), key=lambda n: getattr(n, "lineno", 0)):
        if isinstance(node, ast.ImportFrom):
            names = [(node.level, node.module, a.name) for a in node.names]
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
        elif isinstance(node, ast.Import):
            names = [(0, a.name, a.name) for a in node.names]
            target = node.names[0].name
        else:
            continue
        here = lines[node.lineno - 1] + (lines[node.end_lineno - 1] if node.end_lineno
                                         else "")
        root = target.split(".")[0]
        # from . import x: the module imported is the package's x
        modules = ([f"{target}.{a.name}" for a in node.names]
                   if isinstance(node, ast.ImportFrom) and node.module is None else [target])
        if any(n in top for n in names):
            yield node.lineno, target, "already imported at the top"
        elif root == "quadadrc":
            if "# cycle:" not in here and not ("# shim:" in here
                                               and all(m in SHIMS for m in modules)):
                yield node.lineno, target, "a quadadrc module (or say '# cycle: ...')"
        elif root not in HEAVY and target not in HEAVY_STDLIB:
            yield node.lineno, target, ("a standard-library module that is not heavy"
                                        if root in sys.stdlib_module_names else
                                        "a third-party module that is not heavy")


def test_functions_import_only_heavy_modules_and_cycles():
    found = []
    for name, path in _modules():
        if name.startswith("quadadrc.cli") or name in SHIMS:
            continue            # the CLI imports the library late: its start-up stays fast
        for line, what, why in _function_level_imports(name, path):
            found.append(f"{path.relative_to(ROOT)}:{line}: {what}: {why}")
    assert not found, "function-level imports:\n" + "\n".join(found)


def test_the_function_level_rule_sees_what_it_refuses(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("import numpy as np\nfrom .api import prepare\n\n\ndef f():\n"
                 "    import numpy as np\n    from .closed_loop import ClosedLoop\n"
                 "    from .native import x  # cycle: native imports m at load\n"
                 "    import casadi\n    import scipy.linalg\n    import json\n"
                 "    from .api import prepare\n"
                 "    from . import cases  # shim: a moved module's shim\n"
                 "    from . import wind  # shim: not a shim\n")
    got = [(line, why.split(" (")[0]) for line, _, why in
           _function_level_imports("quadadrc.sim.m", p)]
    assert got == [(6, "already imported at the top"), (7, "a quadadrc module"),
                   (9, "a third-party module that is not heavy"),
                   (11, "a standard-library module that is not heavy"),
                   (12, "already imported at the top"), (14, "a quadadrc module")]


def test_the_walk_sees_every_library_module():
    names = {n for n, _ in _modules()}
    assert {"quadadrc.cli", "quadadrc.cli.simulate", "quadadrc.sim.api", "quadadrc.analysis.linear",
            "quadadrc.reports.sections.cases", "quadadrc.model.params"} <= names
    assert len(names) > 60


def test_the_walk_resolves_relative_imports(tmp_path):
    # a check that cannot see an upward import would pass for the wrong reason
    p = tmp_path / "api.py"
    p.write_text("from ..analysis.linear import trim\n\ndef f():\n    from . import wind\n"
                 "    importlib.import_module('quadadrc.analysis.lyapunov')\n")
    assert list(_imports("quadadrc.sim.api", p)) == [("quadadrc.analysis.linear", 1),
                                                      ("quadadrc.sim.wind", 4),
                                                      ("quadadrc.analysis.lyapunov", 5)]
    assert _layer("quadadrc.analysis.linear") > _layer("quadadrc.sim.api")


def test_no_module_imports_from_a_layer_above_its_own():
    found = upward_imports()
    assert not found, "imports against the layer order:\n" + "\n".join(found)


@pytest.mark.cli
@pytest.mark.parametrize("compiled", [False, True])
def test_a_first_simulate_imports_no_analysis_library(compiled):
    code = ("import sys, quadadrc\n"
            f"quadadrc.simulate(1, 'ladrc', t_final=0.5, compiled={compiled})\n"
            "print(' '.join(m for m in ('control', 'sympy', 'matplotlib', 'scipy', 'pandas',"
            " 'dask') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


@pytest.fixture(scope="module")
def shim_warnings() -> dict:
    """What importing each moved module says in a fresh interpreter with warnings as errors
    (one interpreter for all: a shim whose warning raised is not left half imported)."""
    code = ("import warnings\nwarnings.simplefilter('error')\n"
            f"for old in {sorted(SHIMS)!r}:\n"
            "    try:\n        __import__(old)\n"
            "    except DeprecationWarning as exc:\n        print(old, '|', exc)\n"
            "    else:\n        print(old, '|', 'NO WARNING')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return dict(line.split(" | ", 1) for line in out.splitlines())


@pytest.mark.cli
@pytest.mark.parametrize("old, new", sorted(SHIMS.items()))
def test_a_moved_module_warns_and_is_its_new_home(old, new, shim_warnings):
    import importlib
    assert new in shim_warnings[old] and "removed in 0.3.0" in shim_warnings[old]
    with pytest.warns(DeprecationWarning):
        shim = importlib.reload(importlib.import_module(old))
    home = importlib.import_module(new)
    assert shim.__all__ == home.__all__
    assert all(getattr(shim, n) is getattr(home, n) for n in home.__all__)
