"""What the benchmark scripts share: their options' checks and their timing rule (each script
runs as ``python benchmarks/NAME.py``: this folder is on its path)."""

from __future__ import annotations

import argparse
import time

import numpy as np


def repeats(text: str) -> int:
    """--repeat: a whole number of at least 1 (argparse's one-line error, exit 2, otherwise)."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: a whole number >= 1")
    return n


def rounds(fns: dict, repeat: int, calls: int = 3) -> dict:
    """Median over ``repeat`` rounds of each callable's best of ``calls`` calls in a row
    [s]. The rounds interleave the candidates, so a drift of the machine hits all of them;
    the calls in a row run each warm, as in a user's loop (a millisecond's run right after
    another candidate's otherwise pays for that one's cache evictions: the compiled Case-1
    run measured 0.45 ms interleaved call by call against 0.33 ms in a loop, one moment)."""
    times: dict = {k: [] for k in fns}
    for _ in range(repeat):
        for k, f in fns.items():
            best = np.inf
            for _ in range(calls):
                t0 = time.perf_counter()
                f()
                best = min(best, time.perf_counter() - t0)
            times[k].append(best)
    return {k: float(np.median(v)) for k, v in times.items()}


def per_call_ns(loop, n: int, repeat: int = 5) -> float:
    """The best of ``repeat`` timings of ``loop(n)`` (a compiled loop of ``n`` calls) [ns a
    call]."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        loop(n)
        best = min(best, time.perf_counter() - t0)
    return 1e9 * best / n


def equal_accuracy(error_at, target: float, floor: float = 1e-13) -> float:
    """The tolerance (halved from 1e-8, not below ``floor``) at which ``error_at(tol)``, a
    run's error at rtol ``tol``, is at most ``target``: where a peer is as accurate as the
    run it is compared with. The caller checks the error there (the floor may not reach it)."""
    tol = 1e-8
    while not error_at(tol) <= target and tol > floor:
        tol /= 2
    return tol
