"""Every `quadadrc ...` command line that README.md and docs/*.md show runs (issue 20): the
README's code block line by line, in order, in one folder (a line may use what an earlier
one wrote: `tune ... --json > tuning.json`), and every command in an inline code span.

- A `simulate` runs 1 s (`--t-final` shortened, or added) unless the shortened run is refused
  (an event after 1 s): then as shown.
- Lines with placeholders (FILE, DIR, N, `[...]`, `tcp://host:port`) are skipped, and say so;
  so is the full report (`quadadrc report --out DIR` alone: tests/test_report.py builds it).
- Inline spans that only name a command (`quadadrc simulate`, `quadadrc linearize
  --load-mass`) are listed in FRAGMENTS: a new one fails the test until it is listed or
  made a complete command.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
from pathlib import Path

import pytest

from quadadrc.cli import _parser, main

pytestmark = pytest.mark.cli

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
T_SHORT = "1"
PLACEHOLDER = re.compile(r"(?<![\w.-])[A-Z][A-Z0-9_]*(?:\.toml|,[A-Z]+)?(?![\w-])|\[|\.\.\.|"
                         r"tcp://host|<|\|")
# Inline spans that name a command or an option in prose, not a command line to run.
FRAGMENTS = {"quadadrc simulate", "quadadrc linearize --load-mass", "quadadrc report",
             "quadadrc codegen --allocation decoupled", "quadadrc tune"}


def _commands():
    """(where, command line) of every command line the documents show, in order."""
    out = []
    for doc in DOCS:
        text = doc.read_text()
        in_block = False
        pending, start = "", 0
        for i, line in enumerate(text.splitlines(), 1):
            if line.lstrip().startswith("```"):
                in_block = not in_block
                continue
            if in_block:
                if pending:
                    pending += " " + line.strip()
                else:
                    pending, start = line.strip(), i
                if pending.endswith("\\"):
                    pending = pending[:-1].rstrip()
                    continue
                cmd = re.sub(r"^(\.venv/bin/)?", "", pending)
                pending = ""
                if cmd.startswith("quadadrc "):
                    out.append((f"{doc.name}:{start}", cmd.split(" #")[0].strip(), "block"))
                continue
            for span in re.findall(r"`(quadadrc [^`]*)`", line):
                out.append((f"{doc.name}:{i}", span.strip(), "inline"))
    return out


def _params():
    seen = set()
    params = []
    for where, cmd, kind in _commands():
        if cmd in seen:                      # the same command shown twice runs once
            continue
        seen.add(cmd)
        reason = None
        if PLACEHOLDER.search(cmd.split(">")[0].replace("quadadrc ", "", 1)):
            reason = f"placeholder in {cmd!r}"
        elif re.fullmatch(r"quadadrc report --out \S+", cmd):
            reason = "the full report: tests/test_report.py builds it"
        elif kind == "inline" and cmd in FRAGMENTS:
            reason = f"names a command in prose: {cmd!r}"
        marks = [pytest.mark.skip(reason=reason)] if reason else []
        params.append(pytest.param(cmd, kind, id=where, marks=marks))
    return params


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """One folder for every line, with the repository's files the lines name."""
    d = tmp_path_factory.mktemp("docs")
    shutil.copytree(ROOT / "examples", d / "examples")
    shutil.copytree(ROOT / "reports" / "data", d / "reports" / "data")
    old = os.getcwd()
    os.chdir(d)
    yield d
    os.chdir(old)


def _shortened(argv: list[str]) -> list[str] | None:
    if argv[:1] != ["simulate"] or "--help" in argv:
        return None
    argv = list(argv)
    if "--t-final" in argv:
        k = argv.index("--t-final") + 1
        if float(argv[k]) <= float(T_SHORT):
            return None
        argv[k] = T_SHORT
    else:
        argv += ["--t-final", T_SHORT]
    return argv


@pytest.mark.parametrize("cmd, kind", _params())
def test_the_documents_command_lines_run(workdir, capsys, cmd, kind):
    line, _, target = cmd.partition(">")
    argv = shlex.split(line)[1:]
    if kind == "inline":
        try:
            _parser().parse_args(argv)
        except SystemExit:
            pytest.fail(f"the inline command {cmd!r} does not parse: make it a complete "
                        "command or list it in FRAGMENTS")
    short = _shortened(argv)
    rc = main(short) if short else 2
    out, err = capsys.readouterr()
    if short and rc == 2 and "before the end of the run" in err:
        short = None                          # an event after the shortened end
    if not short:
        rc = main(argv)
        out, err = capsys.readouterr()
    assert rc == 0, f"{cmd}\n{err[-2000:]}"
    assert "Traceback" not in err and "internal error" not in err
    if target.strip():
        Path(target.strip()).write_text(out)


def test_fragments_are_still_in_the_documents():
    spans = {cmd for _, cmd, kind in _commands() if kind == "inline"}
    assert FRAGMENTS <= spans, FRAGMENTS - spans
