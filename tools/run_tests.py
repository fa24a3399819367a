"""``make test``: the suite on both cores of the machine.

Two pytest processes at once: the library's tests, which build the whole report in a
background process as soon as they are collected (the tests that read it run last,
tests/conftest.py), and the command line's tests (marker ``cli``: mostly subprocesses),
which otherwise wait for the library's on the same core while the report's core idles after
it is built. Arguments go to both (``python tools/run_tests.py -k linear``). The second
process's output is printed after the first's; the exit status is the first failure's.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def main(argv: list[str]) -> int:
    py = sys.executable
    if "-m" in argv:                 # the caller's own marker expression: one process, as asked
        return subprocess.call([py, "-m", "pytest", "-q", *argv])
    # The report's tests stay with the process that builds the report (one build).
    library = [py, "-m", "pytest", "-q", "-m", "not cli or report", *argv]
    cli = [py, "-m", "pytest", "-q", "-m", "cli and not report", "-p", "no:cacheprovider",
           *argv]
    # One thread per process: the two groups, the background report and its helpers already
    # fill both cores, and threaded BLAS or OpenMP beside them only contends for them.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    t0 = time.monotonic()
    with tempfile.TemporaryFile("w+") as out:
        # below the background report's priority, as the library's tests put themselves
        # (tests/conftest.py): the report is the longest chain
        second = subprocess.Popen(cli, stdout=out, stderr=subprocess.STDOUT,
                                  preexec_fn=lambda: os.nice(5))
        try:
            rc_library = subprocess.call(library)
        finally:
            rc_cli = second.wait()
        out.seek(0)
        print("\n--- the command line's tests (-m 'cli and not report'), run beside the "
              "library's ---")
        sys.stdout.write(out.read())
    # pytest's 5: no test selected (a -k that matches only one group's tests)
    rcs = [rc for rc in (rc_library, rc_cli) if rc not in (0, 5)]
    if rc_library == 5 and rc_cli == 5:
        rcs = [5]
    print(f"make test: both groups in {time.monotonic() - t0:.0f} s; library exit "
          f"{rc_library}, command line exit {rc_cli}")
    return rcs[0] if rcs else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
