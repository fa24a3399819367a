"""What the benchmark scripts' options share (each script runs as ``python
benchmarks/NAME.py``: this folder is on its path)."""

from __future__ import annotations

import argparse


def repeats(text: str) -> int:
    """--repeat: a whole number of at least 1 (argparse's one-line error, exit 2, otherwise)."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: a whole number >= 1")
    return n
