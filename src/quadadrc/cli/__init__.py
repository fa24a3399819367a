"""Command-line interface: `quadadrc simulate`, `report`, `linearize`, `lyapunov`, `codegen`,
`campaign`, `tune`, `limits` and `vehicle` (`quadadrc COMMAND --help` for each).

Bad input ends with one line naming the option and the allowed values, exit code 2 and no
traceback. Degrees appear only here and in the report; the library works in radians."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

from ..validation import InputError, UserCodeError, one_line
from . import campaign, codegen, limits, linearize, lyapunov, report, simulate, tune, vehicle
from ._common import (
    EXIT_FAILED,
    EXIT_USAGE,
    _check_controller,
    _Parser,
    _resolve_vehicle,
)
from ._common import (
    _section_ids as _section_ids,  # the report's ids for --help (a test keeps them in step)
)

__all__ = ["main", "run", "CliResult"]

# The commands in the order of --help; each module adds its parser and runs it.
COMMANDS = {"simulate": simulate, "linearize": linearize, "lyapunov": lyapunov,
            "codegen": codegen, "campaign": campaign, "tune": tune, "limits": limits,
            "vehicle": vehicle, "report": report}


def _parser() -> argparse.ArgumentParser:

    p = _Parser(prog="quadadrc", description="Model, simulate and analyse ADRC controllers of a "
                "load-carrying quadrotor (BP-ALADRC reproduction).")
    from .. import __version__
    p.add_argument("--version", action="version", version=f"quadadrc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for mod in COMMANDS.values():
        mod.add_parser(sub)
    return p


def _run(argv: list[str]) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:   # argparse: --help, --version (0) and its refusals (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    # The files of --import run only now: after the whole command line parsed, for a
    # command that takes them (never for --help, --version or a refused command line).
    if getattr(args, "imports", None):
        from ..analysis.studies.campaign import load_imports
        load_imports(args.imports)
    _check_controller(args)
    _resolve_vehicle(args)
    return COMMANDS[args.command].run(args)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status: 0 done, 1 a run that did not finish ("failed",
    "diverged", "singular"), a disk error or an internal error, 2 bad input or an error in
    the user's own code, 130 interrupted."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        return _run(argv)
    except SystemExit as exc:    # after the parse only a user's code calls sys.exit
        sys.stderr.write(f"quadadrc: error in your code: sys.exit({exc.code!r}) was called "
                         "(quadadrc itself never calls it)\n")
        return EXIT_USAGE
    except InputError as exc:
        sys.stderr.write(f"quadadrc: error: {one_line(exc)}\n")
        return EXIT_USAGE
    except UserCodeError as exc:    # the user's own file or class, not quadadrc, not an option
        where = f"file {exc.file}" if exc.file else "code"
        sys.stderr.write(f"quadadrc: error in your {where}: {one_line(exc)}\n")
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        why = one_line(exc) if str(exc) else ""
        sys.stderr.write("quadadrc: interrupted" + (f" ({why})" if why else "") + "\n")
        return 130
    except BrokenPipeError:       # `quadadrc ... | head`: the reader left; nothing to say
        try:
            sys.stdout = open(__import__("os").devnull, "w")
        except OSError:
            pass
        return 0
    except OSError as exc:  # the disk, not the input: full, read-only, removed under us
        where = f": {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"quadadrc: error: {exc.strerror or exc}{where}\n")
        return EXIT_FAILED
    except Exception as exc:  # a bug of quadadrc's: never blamed on an option
        sys.stderr.write(f"quadadrc: internal error: {type(exc).__name__}: {one_line(exc)} "
                         "(a bug in quadadrc, not in your input; please report it with the "
                         "command line)\n")
        return EXIT_FAILED


@dataclass(frozen=True)
class CliResult:
    """What :func:`run` returns: the exit status and what the command wrote (the fields of
    ``subprocess.CompletedProcess`` that a caller reads)."""

    args: list
    returncode: int
    stdout: str
    stderr: str


def run(argv, cwd=None) -> CliResult:
    """Run a ``quadadrc`` command in this process, its output captured: what ``quadadrc
    ARGS`` prints and returns, without a new interpreter's start (about 2.6 s of imports).

    Parameters
    ----------
    argv : list of str
        The command line after ``quadadrc`` (``["linearize", "--json"]``).
    cwd : path, optional
        The folder to run it in (the process's, restored after).

    Returns
    -------
    CliResult

    Examples
    --------
    >>> r = run(["--version"])
    >>> r.returncode, r.stdout.startswith("quadadrc ")
    (0, True)
    """
    import contextlib
    import io
    import os
    argv = [str(a) for a in argv]
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    finally:
        os.chdir(here)
    return CliResult(argv, rc, out.getvalue(), err.getvalue())
