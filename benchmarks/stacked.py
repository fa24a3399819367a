"""Would stacking scenarios into one ODE beat CVODES' per-scenario floor? (issue 11)

Usage: python benchmarks/stacked.py [--sizes 1,10,20,50] [--repeat N] [--interpreted]

The one route past the integration floor of a campaign (2 cores x one CVODES call per
scenario) is to integrate N scenarios as one ODE of N x 24 states, so that CasADi's and
CVODES' cost per step is shared. This builds that ODE from the same graph ``simulate()``
integrates (``ClosedLoopGraph.dae``, its right-hand side called once per scenario on its own
slice of the state and parameter vectors) for N Case-1 LADRC scenarios over the load mass
(0-6 kg, neighbours in the grid: as alike as a campaign's scenarios get) and prints, per N:

- the integration time per scenario, compiled (``sim/compiled.py``; ``--interpreted`` adds
  the SX virtual machine), beside one scenario's own CVODES call;
- CVODES' steps and error-test failures for the whole stack;
- with the tolerances as ``simulate()`` has them, and divided by sqrt(N), the scaling that
  keeps each scenario's local error test at least as strict as when it runs alone (CVODES'
  RMS norm over the stack is sqrt(mean of the scenarios' squared norms));
- the largest scaled deviation (``simulator.scaled_deviation``) of any stacked scenario from
  its own ``integrate()`` and from a reference at tolerances 1e4 x tighter.

No assertion on time: this prints what it measures (docs/performance.md quotes it).
"""

from __future__ import annotations

import argparse

import casadi as ca
import numpy as np
from _common import repeats  # benchmarks/ is this script's own folder on sys.path
from user_calls import _median

from quadadrc.analysis.studies.cases import prepare
from quadadrc.sim.closed_loop import N_DIST
from quadadrc.sim.compiled import compiled_dae
from quadadrc.sim.simulator import integrate, scaled_deviation
from quadadrc.sim.stepping import cvodes_options


def stacked_dae(dae: dict, n: int) -> dict:
    """``dae`` (x, p, t, ode) for n independent copies: states and parameters stacked."""
    f = ca.Function("f", [dae["t"], dae["x"], dae["p"]], [dae["ode"]])
    nx, npar = dae["x"].numel(), dae["p"].numel()
    X, P, t = ca.SX.sym("X", nx * n), ca.SX.sym("P", npar * n), ca.SX.sym("t")
    ode = ca.vertcat(*[f(t, X[i * nx:(i + 1) * nx], P[i * npar:(i + 1) * npar])
                       for i in range(n)])
    return {"x": X, "p": P, "t": t, "ode": ode}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", default="1,10,20,50")
    ap.add_argument("--repeat", type=repeats, default=10)
    ap.add_argument("--interpreted", action="store_true")
    a = ap.parse_args()
    sizes = [int(v) for v in a.sizes.split(",")]
    runs = [prepare(1, "ladrc", load_mass=float(m)) for m in np.linspace(0.0, 6.0, max(sizes))]
    s0 = runs[0]
    g, st, grid = s0.closed_loop.graph, s0.settings, s0.settings.grid()
    alone = {}
    for i, s in enumerate(runs):       # each scenario's own integration and a tight reference
        x = integrate(s.closed_loop, s.settings).X
        tight = integrate(s.closed_loop, s.settings, rtol=st.rtol * 1e-4, atol=st.atol * 1e-4).X
        alone[i] = (x, tight)
    one = _median(lambda: integrate(s0.closed_loop, st), a.repeat)
    print(f"one scenario alone (integrate(), interpreted): {1e3 * one:.2f} ms")
    modes = [("compiled", True)] + ([("interpreted", False)] if a.interpreted else [])
    print(f"{'N':>4}{'mode':>13}{'tol / ':>8}{'ms per scenario':>17}{'steps':>8}"
          f"{'err-test fails':>16}{'dev vs alone':>14}{'dev vs tight':>14}{'alone vs tight':>16}")
    for n in sizes:
        base = stacked_dae(g.dae, n)
        x0 = np.concatenate([s.closed_loop.x0 for s in runs[:n]])
        p = np.concatenate([s.closed_loop.p(np.zeros(N_DIST)) for s in runs[:n]])
        for mode, compiled in modes:
            dae = compiled_dae(base, name=f"stacked{n}") if compiled else base
            for scale in sorted({1.0, float(np.sqrt(n))}):
                F = ca.integrator("stacked", "cvodes", dae, 0.0, grid[1:],
                                  cvodes_options(st.rtol / scale, st.atol / scale,
                                                 st.max_num_steps, st.method))
                xf = np.array(F(x0=x0, p=p)["xf"])
                dt = _median(lambda F=F, x0=x0, p=p: F(x0=x0, p=p), a.repeat)
                stats = F.stats()
                nx = len(s0.closed_loop.x0)
                dev_alone = dev_tight = own = 0.0
                for i in range(n):
                    Xi = np.vstack([x0[i * nx:(i + 1) * nx], xf[i * nx:(i + 1) * nx].T])
                    x, tight = alone[i]
                    dev_alone = max(dev_alone, scaled_deviation(Xi, x).max())
                    dev_tight = max(dev_tight, scaled_deviation(Xi, tight).max())
                    own = max(own, scaled_deviation(x, tight).max())
                print(f"{n:>4}{mode:>13}{f'{scale:.3g}':>8}{1e3 * dt / n:>17.3f}"
                      f"{stats['nsteps']:>8}{stats['netfails']:>16}{dev_alone:>14.2e}"
                      f"{dev_tight:>14.2e}{own:>16.2e}")
    print("dev: the largest scaled deviation of any stacked scenario; alone vs tight: the same "
          "for the scenarios' own integrate() (what simulate() returns)")


if __name__ == "__main__":
    main()
