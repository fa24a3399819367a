"""Every Python block (```python) that README.md and docs/*.md show runs, in order, each in a
fresh namespace in an empty folder (files it writes go there). A name the text defines
elsewhere is given: ``PID``, the controller class of examples/custom_controller.py, which
docs/controllers.md registers. The command lines are tests/test_doc_commands.py's."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _blocks():
    out = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for m in BLOCK.finditer(text):
            line = text[:m.start()].count("\n") + 2
            out.append(pytest.param(path, line, m.group(1), id=f"{path.name}:{line}"))
    return out


def _given() -> dict:
    """What the documents take as defined: the example's PID class, loaded the way
    ``--import`` loads it (the suite's fixture restores the registry after the test)."""
    from quadadrc.analysis.studies.campaign import load_imports
    from quadadrc.controllers import CONTROLLERS
    load_imports([ROOT / "examples" / "custom_controller.py"])
    return {"PID": CONTROLLERS["pid"].cls}


def test_there_are_python_blocks():
    assert len(_blocks()) >= 4


@pytest.mark.slow          # 6 s (a tuning, a campaign, a stability map): make test runs it
@pytest.mark.parametrize("path, line, code", _blocks())
def test_the_documents_python_runs(path, line, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__doc_block__"}
    if re.search(r"\bPID\b", code) and "class PID" not in code:
        namespace |= _given()
    exec(compile(code, f"{path.name}:{line}", "exec"), namespace)
