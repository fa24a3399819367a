# Every example runs from a clean process and finishes (each checks its own results), and is
# a sphinx-gallery script (docs/conf.py builds the gallery from examples/).
import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
EXAMPLES = sorted(EXAMPLES_DIR.glob("*.py"))


@pytest.mark.cli
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path, tmp_path):
    # MPLBACKEND: no display needed; one thread for BLAS (the suite fills both cores already)
    env = os.environ | {"MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, str(path), "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=180, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().endswith("done")


def test_there_are_examples():
    names = {p.name for p in EXAMPLES}
    assert {"custom_controller.py", "custom_vehicle.py", "plot_case_study.py"} <= names
    assert (EXAMPLES_DIR / "README.rst").is_file()      # the gallery's header


def _title(text: str) -> tuple[str, str]:
    lines = text.strip("\n").splitlines()
    return lines[0], lines[1] if len(lines) > 1 else ""


def test_the_gallery_header_has_a_title():
    title, rule = _title((EXAMPLES_DIR / "README.rst").read_text(encoding="utf-8"))
    assert title and re.fullmatch(r"=+", rule) and len(rule) >= len(title)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_is_a_gallery_script(path):
    """A module docstring whose first line is an RST title underlined with '=' (the page's
    title), text cells after '# %%', an ``--out`` option (sphinx-gallery runs the script
    without arguments), ``done`` printed last."""
    source = path.read_text(encoding="utf-8")
    doc = ast.get_docstring(ast.parse(source), clean=False)
    assert doc, "no module docstring"
    title, rule = _title(doc)
    assert re.fullmatch(r"=+", rule) and len(rule) >= len(title), (title, rule)
    assert "# %%" in source
    assert '"--out"' in source and "parse_known_args" in source
    assert 'print("done")' in source.split("# %%")[-1]          # in the last cell


def test_the_controller_file_only_registers_when_imported(capsys):
    # --import examples/custom_controller.py and a campaign's workers load the file: the
    # demo below its `if __name__ == "__main__":` guards must not run then
    from quadadrc.analysis.studies.campaign import load_imports
    from quadadrc.controllers import CONTROLLERS
    load_imports([EXAMPLES_DIR / "custom_controller.py"])
    assert "pid" in CONTROLLERS
    assert capsys.readouterr().out == ""
