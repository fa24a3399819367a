"""Versions, settings, and two independent integrators on Case Study 2."""

from __future__ import annotations

from ..builder import ReportContext
from ..document import Code, Paragraph, Section, Table, fmt

__all__ = ['section_reproducibility']


def section_reproducibility(ctx: ReportContext) -> Section:
    r = ctx.result(1, "ladrc")
    v = r.metadata["versions"]
    s = r.metadata["settings"]
    return Section("Reproducibility", [
        Table(["package", "version"], [[k, str(val)] for k, val in v.items()]),
        Paragraph(f"Simulator: CVODES, method {s['method']}, rtol {s['rtol']:g}, atol "
                  f"{s['atol']:g}, output step {s['dt_out']:g} s (Case 2: the noise hold step); "
                  f"seed {r.metadata['seed']} for every random draw."),
        Paragraph("Two independent integrators on Case Study 2 (bp-aladrc, seed 0, rtol 1e-8, "
                  "atol 1e-10 for both): CVODES (Adams, restarted at every noise hold) and "
                  "the one-step Dormand-Prince 5(4) solver of sim/onestep.py (bisects each hold "
                  "interval until its error estimate meets the tolerance in the max norm). The "
                  "deviation is the largest |difference| over the run and all states, scaled "
                  "by max(1, max |x|) per state; times are this machine's, uncompiled."),
        Table(["noise hold", "CVODES [s]", "dopri [s]", "dopri steps / interval",
               "max scaled deviation"], _integrator_rows(ctx)),
        Code("make report    # this report\nmake test      # the test suite\n"
             "quadadrc simulate --case 2 --controller all --out out --verify --seed 0"),
    ])


def _integrator_rows(ctx: ReportContext) -> list[list[str]]:
    import numpy as np

    from ...sim.api import prepare
    from ...sim.simulator import scaled_deviation
    rows = []
    for hold in (None, 0.001):
        kw = {} if hold is None else {"noise_hold": hold}
        cv = ctx.result(2, "bp-aladrc") if hold is None else prepare(2, "bp-aladrc", **kw).run()
        sc = prepare(2, "bp-aladrc", method="dopri", **kw)
        dp, states = sc.run(), sc.closed_loop.state_names
        dev = scaled_deviation(*(np.column_stack([r[n] for n in states]) for r in (dp, cv))).max()
        st = dp.metadata["integrator"]["stats"]
        rows.append([f"{dp.metadata['settings']['dt_out'] * 1e3:g} ms",
                     fmt(cv.metadata["integrator"]["wall_time_s"]),
                     fmt(dp.metadata["integrator"]["wall_time_s"]),
                     fmt(st["nsteps"] / st["intervals"]), f"{dev:.1e}"])
    return rows
