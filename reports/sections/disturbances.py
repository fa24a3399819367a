"""Beyond the paper's disturbances: wind, gusts, rotor lag, sensor noise and delay, a dropped
load and a swinging payload, each alone in hover; the margins with lag and delay; and a
robustness map over wind speed and payload mass for the two best controllers."""

from __future__ import annotations

import json
import math

import numpy as np

from ...analysis.studies.cases import CASES
from ...analysis.studies.disturbances import (
    CENTRE_OF_PRESSURE,
    disturbance_study,
    lag_and_delay_margins,
    rank_controllers,
    robustness_map,
)
from ...sim.wind import Wind, dryden_parameters
from ..builder import ReportContext
from ..document import RESOLUTION, Block, Figure, Paragraph, Section, Table, fmt
from ..figures import plot_disturbance_responses, plot_robustness
from ._common import exp10, noise_note, progress_bars

__all__ = ["section_disturbances"]

DEG = 180 / math.pi


def section_disturbances(ctx: ReportContext) -> Section:
    d = "figures/disturbances"
    bars = progress_bars("disturbances")
    study = disturbance_study(CASES["hover"].controllers, progress=bars)
    ctx.out.write_text("data/disturbances/study.json", json.dumps(
        {"t_final": study.t_final, "labels": study.labels,
         "deviations": [x.as_dict() for x in study.deviations]}, indent=2))
    plot_disturbance_responses(study, ctx.out.path(f"{d}/responses.png"),
                               "Hover at 6 m: each disturbance alone (error from the reference)")
    rows = []

    def cells(peak_z, att, iae_z, iae_att, lift):
        return [fmt(100 * peak_z, resolution=100 * RESOLUTION["m"]),
                fmt(att * DEG, resolution="deg"), fmt(iae_z, resolution="m"),
                fmt(iae_att * DEG, resolution="deg"), fmt(lift)]
    for x in study.deviations:
        att = max(x.peak[ch] for ch in ("phi", "theta", "psi"))
        rows.append([study.labels[x.scenario], x.controller, x.status,
                     *cells(x.peak["z"], att, x.iae_z, x.iae_attitude, x.peak_lift)])
    # the summary: each controller's largest peaks and summed IAE over the scenarios
    worst_rows = []
    for c in dict.fromkeys(x.controller for x in study.deviations):
        xs = [x for x in study.deviations if x.controller == c]
        worst_rows.append([f"all {len(xs)} scenarios", c,
                           f"{sum(x.status == 'ok' for x in xs)} of {len(xs)} ok",
                           *cells(max(x.peak["z"] for x in xs),
                                  max(x.peak[ch] for x in xs for ch in ("phi", "theta", "psi")),
                                  sum(x.iae_z for x in xs), sum(x.iae_attitude for x in xs),
                                  max(x.peak_lift for x in xs))])
    ranking = rank_controllers(study)
    best2 = [c for c, _ in ranking[:2]]

    moved = [sc for sc in study.labels
             if max(study.get(sc, c).iae_z for c, _ in ranking) > 1e-6]
    z_best = {c: sum(1 for sc in moved
                     if min(ranking, key=lambda kv: study.get(sc, kv[0]).iae_z)[0] == c)
              for c, _ in ranking}
    p = dryden_parameters(Wind(model="dryden", speed=6.0))
    pay = study.get("payload", ranking[0][0])
    hook = study.get("payload-hook", ranking[0][0])
    hook_att = max(hook.peak[ch] for ch in ("phi", "theta", "psi")) * DEG
    pay_att = max(pay.peak[ch] for ch in ("phi", "theta", "psi")) * DEG

    def swing(sc):                # the cable angle's amplitude in the second before the cut
        r = study.results[(sc, ranking[0][0])]
        w = (r.t > 11.0) & (r.t < 12.0)
        return float(np.degrees(np.abs(r["cable_beta"][w]).max()))
    hook_amp = (swing("payload"), swing("payload-hook"))
    hook_decay = hook_amp[1] < hook_amp[0]
    drop = {c: study.get("drop", c).peak["z"] for c, _ in ranking}
    lag = {c: study.get("drop-lag", c).peak["z"] for c, _ in ranking}
    delay = {c: study.get("drop-delay", c).peak["z"] for c, _ in ranking}

    margins = lag_and_delay_margins(best2, progress=bars)
    m_rows = []
    for (c, label), res in margins.items():
        ch = res["channels"]
        m_rows.append([c, label, "yes" if res["stable"] else "NO"]
                      + [fmt(ch[k]["phase_margin_deg"]) for k in ("z", "phi", "psi")]
                      + [fmt(ch[k]["gain_margin_db"]) for k in ("z", "phi")])
    pm0 = margins[(best2[0], "ideal rotors and sensors")]["channels"]["phi"]["phase_margin_deg"]
    pm2 = margins[(best2[0], "both")]["channels"]["phi"]["phase_margin_deg"]
    both_stable = margins[(best2[0], "both")]["stable"]

    def amplitude(c, t0, t1):            # the roll error's peak in [t0, t1) [deg]
        r = study.results[("bias-lag-delay", c)]
        e = (r["phi"] - r["phi_ref"] + r.metadata["vehicle"]["sensor_bias_phi"]) * DEG
        w = (r.t >= t0) & (r.t < t1)
        return float(abs(e[w]).max()) if w.any() else math.nan
    T = study.t_final
    grow = {c: (amplitude(c, 2.0, 4.0), amplitude(c, T - 2.0, T + 1.0)) for c in best2}

    rmap = robustness_map(best2, workers=1, progress=bars)
    for c, rws in rmap.rows.items():
        ctx.out.write_text(f"data/disturbances/robustness_{c}.jsonl",
                           "".join(json.dumps(r, sort_keys=True) + "\n" for r in rws))
        plot_robustness(rws, "wind_speed", "payload_mass",
                        {"altitude IAE": ("z", "iae", 1.0, "m·s"),
                         "pitch IAE": ("theta", "iae", DEG, "deg·s"),
                         "roll IAE": ("phi", "iae", DEG, "deg·s")},
                        ctx.out.path(f"{d}/robustness_{c}.png"),
                        f"{c}: hover, Dryden turbulence × suspended payload "
                        f"({rmap.spec['fixed']['t_final']:g} s)",
                        xlabel="W20 wind speed [m/s]", ylabel="payload mass [kg]")
    failed = {c: sum(r.get("status") != "ok" for r in rws) for c, rws in rmap.rows.items()}
    worst = {c: max((r for r in rws if r.get("status") == "ok"),
                    key=lambda r: r["metrics"]["z"]["iae"]) for c, rws in rmap.rows.items()}

    blocks: list[Block] = [
        Paragraph(
            "The paper tests its controllers against Gaussian noise on the accelerations and "
            "a smooth release of a rigid load. Here every controller of the hover case (level "
            "hover at 6 m, started at the closed loop's equilibrium, "
            f"{study.t_final:g} s; `quadadrc simulate --case hover`) meets each disturbance "
            "alone. The models (docs/model.md): Dryden turbulence after MIL-F-8785C "
            f"(low altitude; at W20 = 6 m/s and 6 m: σu = σv = {p['sigma_u']:.2f} m/s, "
            f"σw = {p['sigma_w']:.2f} m/s, Lu = Lv = {p['L_u']:.1f} m, Lw = {p['L_w']:.1f} m), "
            "exactly discretised at the hold step; the drag on the air-relative velocity, "
            f"acting {100 * CENTRE_OF_PRESSURE:g} cm above the centre of mass in the wind "
            "scenarios (so the wind also tilts the vehicle; the paper's model has no such "
            "moment); first-order rotor lag; sensor noise, bias and a second-order Padé delay "
            "on what the observers see; a point-mass payload on a cable hung at the centre of "
            "mass (Lagrange's equations, cross-checked against a sympy derivation) or below "
            "it (checked by conservation of energy, momentum and angular momentum). x and y "
            "are not controlled in this model (the paper's four channels are z, φ, θ, ψ), so "
            "a horizontal wind or the swing moves the vehicle sideways freely; the tables "
            "report the controlled channels."),
        Table(["scenario", "controller", "status", "peak z error [cm]",
               "peak attitude error [deg]", "IAE z [m·s]", "IAE φ+θ+ψ [deg·s]",
               "peak lift [N]"], rows,
              caption="Errors: the largest absolute error from the reference over the run "
                      "(attitude: of the angle that moved most). "
                      + noise_note((1e-7, "cm"), (1e-6, "deg"), (1e-9, "m·s"), (1e-6, "deg·s"),
                                   what="Errors and IAE")
                      + " Summary rows: each controller's largest peaks and lift, and its IAE "
                        "summed, over the scenarios.",
              summary=tuple(worst_rows)),
        Figure(f"{d}/responses.png",
               "Each disturbance alone in hover: altitude error (left) and the error of the "
               "attitude channel that moved most (right; where no angle moved, the total lift "
               "or the cable angle until the cut), every controller."),
        Paragraph(
            "Ranking (the geometric mean, over the scenarios and the channels each reaches, of "
            "a controller's IAE divided by the best controller's there; 1 is best everywhere): "
            + ", ".join(f"{c} {s:.3f}" for c, s in ranking) + "; the smallest altitude IAE "
            f"of the {len(moved)} scenarios that move the altitude is "
            + ", ".join(f"{c}'s in {n}" for c, n in z_best.items()) + ". "
            "The load dropped at once moves the altitude by at most "
            + ", ".join(f"{100 * drop[c]:.1f} cm ({c})" for c in drop)
            + "; through rotors lagging by 50 ms by "
            + ", ".join(f"{100 * lag[c]:.1f} cm" for c in lag)
            + ", and seen through a 30 ms sensor delay by "
            + ", ".join(f"{100 * delay[c]:.1f} cm" for c in delay)
            + f" (same order of controllers). The swinging payload hung at the centre of "
            f"mass moves the altitude by {100 * pay.peak['z']:.1f} cm ({pay.controller}) and "
            + (f"the attitude by less than {exp10(RESOLUTION['deg'])} deg (numerical noise)"
               if pay_att < RESOLUTION["deg"] else f"the attitude by {pay_att:.1e} deg")
            + ": its cable pulls through the centre of mass and has no moment there. Hung "
            f"20 cm below it, the cable tilts the vehicle by up to {hook_att:.2f} deg "
            f"({pay.controller}) and the swing "
            + ("decays" if hook_decay else "does not decay") + " faster than with the hook at "
            f"the centre of mass (cable-angle amplitude in the last second before the cut "
            f"{hook_amp[1]:.1f}° against {hook_amp[0]:.1f}°)."),
        Paragraph(
            f"The margins of the vehicle simulated (`quadadrc linearize --motor-tau 0.05 "
            f"--sensor-delay 0.03`): the rotor lag and the sensor delay are states of the "
            f"linearised loop, and for {best2[0]} they take the roll phase margin from "
            f"{pm0:.1f}° to {pm2:.1f}°: the linearised loop with both is "
            f"{'stable' if both_stable else 'unstable'}, though each alone leaves it stable. "
            "In simulation, after the roll-bias step through both (the scenario above), the "
            "roll error's peak goes "
            + "; ".join(f"from {grow[c][0]:.2f}° (2-4 s) to {grow[c][1]:.2f}° (last 2 s), "
                        f"{'growing' if grow[c][1] > grow[c][0] else 'decaying'}, for {c}"
                        for c in best2)
            + " (the linearisation holds an adaptive controller's parameter states, its "
            "network weights and adapted gains, at their trim values; the simulation lets them "
            "move). Each lag multiplies the loop by exactly "
            "1/(τs + 1) and each delay by its Padé factor (tested on the frequency "
            "response)."),
        Table(["controller", "vehicle", "stable", "PM z [deg]", "PM φ [deg]", "PM ψ [deg]",
               "GM z [dB]", "GM φ [dB]"], m_rows),
        Paragraph(
            f"Robustness map of the two best ({', '.join(best2)}): a campaign over the "
            f"Dryden wind speed ({', '.join(f'{w:g}' for w in rmap.wind_speeds)} m/s) and the "
            f"suspended payload's mass ({', '.join(f'{m:g}' for m in rmap.payload_masses)} "
            "kg, 1 m cable, released from 10° swing), each cell one run of "
            f"{rmap.spec['fixed']['t_final']:g} s. Failed runs: "
            + ", ".join(f"{failed[c]} of {len(rmap.rows[c])} ({c})" for c in best2)
            + ". The largest altitude IAE: "
            + "; ".join(f"{c} {worst[c]['metrics']['z']['iae']:.3f} m·s at "
                        f"{worst[c]['params']['wind_speed']:g} m/s, "
                        f"{worst[c]['params']['payload_mass']:g} kg" for c in best2)
            + ". Rows: `data/disturbances/robustness_<controller>.jsonl`."),
    ]
    blocks += [Figure(f"{d}/robustness_{c}.png",
                      f"{c}: mean IAE over wind speed × payload mass (hover, Dryden, "
                      "suspended payload).") for c in best2]
    return Section("Beyond the paper's disturbances", blocks)
