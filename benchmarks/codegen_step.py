"""Time per step of the generated C controller (``quadadrc codegen``), for each controller.

Usage: python benchmarks/codegen_step.py [--steps N]

The step is compiled with the system C compiler at -O2 and run N times in a loop on a fixed
hover measurement (the state still evolves); the figure is wall time / N. No assertion.
"""
# Measures what a flight computer would pay per sample: observer, network, adaptive laws,
# control law, allocation and saturation, all in one generated function.

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

from quadadrc.controllers import CONTROLLERS
from quadadrc.outdir import OutputDir
from quadadrc.sim.codegen import generate

TIMER = r"""
#include <stdio.h>
#include <string.h>
#include <time.h>
#include "quadadrc_controller.h"
#include "quadadrc_data.h"
int main(int argc, char **argv) {
    long n = atol(argv[1]);
    double xc[QUADADRC_NXC], xn[QUADADRC_NXC], y[4] = {6, 0, 0, 0}, ref[12] = {6}, t = 0;
    double lifts[4], u[4];
    const casadi_real *arg[QUADADRC_SZ_ARG]; casadi_real *res[QUADADRC_SZ_RES];
    casadi_int iw[QUADADRC_SZ_IW]; casadi_real w[QUADADRC_SZ_W];
    struct timespec a, b;
    memcpy(xc, QUADADRC_XC0, sizeof xc); xc[0] = 6.0; xc[2] = -9.8;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < n; ++k) {
        arg[0] = xc; arg[1] = y; arg[2] = ref; arg[3] = &t;
        res[0] = lifts; res[1] = xn; res[2] = u;
        quadadrc_step(arg, res, iw, w, 0);
        memcpy(xc, xn, sizeof xc); t += QUADADRC_TS;
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.3f\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n);
    return lifts[0] < -1;   /* keep the result alive */
}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=200_000)
    a = ap.parse_args()
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("no C compiler found")
    print(f"{'controller':<18}{'states':>8}{'ns/step':>10}{'steps/s':>12}")
    for name in CONTROLLERS:
        with tempfile.TemporaryDirectory() as d:
            info = generate(name, OutputDir(d), 0.001, "euler")
            Path(d, "timer.c").write_text("#include <stdlib.h>\n" + TIMER)
            exe = Path(d, "timer")
            subprocess.run([cc, "-O2", "-std=gnu99", "-o", str(exe), str(Path(d, "timer.c")),
                            str(Path(d, "quadadrc_controller.c")), "-lm"], check=True)
            ns = float(subprocess.run([str(exe), str(a.steps)], capture_output=True, text=True,
                                      check=True).stdout)
        print(f"{name:<18}{info['n_states']:>8}{ns:>10.1f}{1e9 / ns:>12.0f}")


if __name__ == "__main__":
    main()
