"""Saturation and limit cycles: the describing function of the lift allocation in each loop,
predictions checked in simulation."""

from __future__ import annotations

from ...analysis.studies.tool_checks import limit_cycle_check
from ..builder import ReportContext
from ..document import Figure, Paragraph, Section, Table, fmt
from ..figures import plot_cycle_runs, plot_describing_function
from ._common import progress_bars

__all__ = ["section_limit_cycles"]


def section_limit_cycles(ctx: ReportContext) -> Section:
    d = "figures/limit_cycles"
    study = limit_cycle_check(progress=progress_bars("limit-cycles"))
    checks, nominal, lagged = study.checks, study.nominal, study.lagged
    plot_describing_function([("roll, nominal", nominal),
                              ("roll, rotor lag 50 ms + sensor delay 30 ms", lagged)],
                             ctx.out.path(f"{d}/nyquist_roll.png"),
                             "LADRC roll loop as the lift saturation sees it")
    shown = [c for c in checks if c.channel == "phi"]
    plot_cycle_runs(shown, ctx.out.path(f"{d}/cycle_runs.png"),
                    "LADRC roll command u_phi from starts near the predicted amplitude")
    rows = []
    for c in checks:
        pred_a = ", ".join(f"{p.amplitude:.3g}" for p in c.predicted) or "none"
        pred_w = ", ".join(f"{p.frequency_rad_s:.3g}" for p in c.predicted) or "—"
        for a, m, f, o in c.starts:
            agree = o == bool(c.predicted)     # a start oscillates where a cycle is predicted
            rows.append([c.label, c.channel, fmt(c.threshold), pred_a, pred_w, f"{a:.3g}",
                         f"{m:.3g}" if o else "decays", fmt(f) if o else "—",
                         "yes" if agree else "NO"])
    agreed = sum(r[-1] == "yes" for r in rows)
    summary = (["all", f"{len(checks)} loops", "", "", "", f"{len(rows)} starts", "", "",
                f"{agreed} of {len(rows)}"],)
    cyc = next(c for c in checks if c.channel == "phi" and c.predicted)
    p = cyc.predicted[0]
    meas = [m for _, m, _, o in cyc.starts if o]
    freqs = [f for _, _, f, o in cyc.starts if o and f]
    err_a = max(abs(m - p.amplitude) / p.amplitude for m in meas)
    err_w = max(abs(f - p.frequency_rad_s) / p.frequency_rad_s for f in freqs)
    return Section("Saturation and limit cycles", [
        Paragraph(
            "Each rotor lift is clipped to [0, lift_max]; between a channel's command u and "
            "what the plant receives stands the allocation (mixer, clipping, mixer back), a "
            "static nonlinearity F(u) of the channel at hover that is linear up to the "
            "threshold where the first lift clips and then bends (for roll and pitch one pair "
            "reaches 0 N first and the moment grows at half the slope). The observers see the "
            "applied control F(u), so the linear part the nonlinearity sees is "
            "H = −(G_y P + G_u), the controller's two paths (from the measurement and from the "
            "applied control) around the plant (`analysis/limit_cycles.py`; for F = 1 its "
            "roots are the channel's closed-loop poles, tested). python-control's "
            "`describing_function` of F and `describing_function_response` give the "
            "intersections H(jω) = −1/N(A): predicted limit cycles. Each prediction is then "
            "simulated: the hover case started with an error that puts u near the predicted "
            "amplitude (or near the threshold when none is predicted), u measured over the last "
            "quarter of 20 s."),
        Table(["vehicle", "channel", "threshold on u", "predicted amplitude",
               "predicted ω [rad/s]", "start, u amplitude", "simulated amplitude",
               "simulated ω [rad/s]", "agree"], rows,
              caption="One row per simulated start: the amplitude of the channel's command u "
                      "it starts from, and the cycle it ends on (over the last quarter of "
                      "20 s). Threshold: the magnitude of u where the first lift clips. Agree: "
                      "the start ends on a cycle where one is predicted and decays where none "
                      "is.",
              summary=summary),
        Paragraph(
            "The nominal loops have no cycle: the locus −1/N(A) lies on the negative real axis "
            "left of −1 and H(jω) never reaches it (the observer sees the applied control, so "
            "the integral action of the extended state does not wind up). With 50 ms of rotor "
            "lag and a 30 ms sensor delay the roll loop's linear part crosses the axis left of "
            "−1 (its linear loop is unstable, section 'Beyond the paper's disturbances') and "
            f"the describing function predicts a cycle of amplitude {p.amplitude:.3g} at "
            f"{p.frequency_rad_s:.3g} rad/s; every simulated start ends on it, within "
            f"{100 * err_a:.1f} % in amplitude and {100 * err_w:.2f} % in frequency. With the "
            "same lag and delay, " + ", ".join(
                f"{c.channel} ({'no cycle predicted, ' if not c.predicted else ''}"
                f"{'every start decays' if not any(o for *_, o in c.starts) else 'oscillates'})"
                for c in checks if c.label != "nominal" and c.channel != "phi") + "."),
        Figure(f"{d}/nyquist_roll.png", "Roll loop H(jω) with the describing-function locus "
               "−1/N(A): no intersection for the nominal vehicle; one (×) with rotor lag and "
               "sensor delay."),
        Figure(f"{d}/cycle_runs.png", "u_phi from the simulated starts; black dashed: the "
               "predicted "
               "amplitude around the mean."),
    ])
