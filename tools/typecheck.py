"""mypy on the library as it installs (``make check``).

The design card's folders (model/, sim/, ...) become ``quadadrc.*`` through setuptools'
package-dir mapping, which mypy cannot follow in the editable install (a meta-path finder).
So the package is installed non-editable into ``build/typecheck`` (``pip install --no-deps
--target``: the same files and layout a user gets) and mypy checks that copy; its messages
name the source files (the mapping read back from pyproject.toml), so an editor jumps to
the file to change. Exit status: mypy's.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:        # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "build" / "typecheck"


def _mapping() -> list[tuple[str, str]]:
    """(installed prefix, source prefix) pairs, the longest package first."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    dirs = cfg["tool"]["setuptools"]["package-dir"]
    pairs = [(pkg.replace(".", "/") + "/", src.rstrip("/") + "/") for pkg, src in dirs.items()]
    return sorted(pairs, key=lambda p: -len(p[0]))


def _to_source(line: str, pairs) -> str:
    m = re.match(r"^(quadadrc/[^:]+)(:.*)$", line)
    if not m:
        return line
    path, rest = m.groups()
    for inst, src in pairs:
        if path.startswith(inst):
            return src + path[len(inst):] + rest
    return line


def main() -> int:
    shutil.rmtree(TARGET, ignore_errors=True)
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--target", str(TARGET), str(ROOT)], check=True)
    # pip builds in ROOT/build too: the copy there is not what mypy checks
    proc = subprocess.run([sys.executable, "-m", "mypy", "--config-file",
                           str(ROOT / "pyproject.toml"), "-p", "quadadrc"],
                          cwd=TARGET, capture_output=True, text=True)
    pairs = _mapping()
    for line in (proc.stdout + proc.stderr).splitlines():
        print(_to_source(line, pairs))
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
