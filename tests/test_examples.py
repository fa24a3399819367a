# Every example runs from a clean process and finishes (each checks its own results).
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.cli

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path, tmp_path):
    p = subprocess.run([sys.executable, str(path), "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().endswith("done")


def test_there_are_examples():
    assert any(p.name == "custom_controller.py" for p in EXAMPLES)
