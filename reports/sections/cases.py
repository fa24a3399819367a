"""The paper's case studies, one section each: figures, metrics, the claims beside them."""

from __future__ import annotations

from ...analysis.studies.cases import CASES
from ...analysis.studies.claims import LABELS, claims_for_case
from ...analysis.studies.comparison import Comparison, mass_law_context
from ...model.dynamics import CHANNELS
from ...sim.metrics import iae_after, trajectory_metrics
from ..builder import ReportContext
from ..document import Block, Figure, Finding, Paragraph, Section, Table, fmt
from ..figures import (
    CHANNEL_LABELS,
    plot_errors,
    plot_gains,
    plot_leso_gains,
    plot_lifts,
    plot_mass,
    plot_noise,
    plot_outputs,
)
from ._common import noise_note

__all__ = ['comparison_markdown', 'metrics_tables', 'section_case']


def comparison_markdown(comp: Comparison) -> str:
    """``comparison.md`` of a :class:`~quadadrc.analysis.studies.comparison.Comparison`: the metrics
    tables (angles in degrees) and the paper's claims with their verdicts."""
    verdicts = Table(["the paper says", "measured", "verdict"],
                     [[c.paper, c.measured, c.verdict] for c in comp.claims])
    if comp.not_graded == "not the paper's vehicle":
        verdicts = Table(["the paper says"], [["its claims are about its own vehicle (Table 1): "
                                               "not graded on this one"]])
    elif not comp.graded:
        verdicts = Table(["the paper says"], [[f"not graded: {comp.not_graded}"]])
    elif not comp.claims:
        verdicts = Table(["the paper says"], [["nothing about this case (not in the paper)"]])
    title = f"Case Study {comp.case}" if isinstance(comp.case, int) else f"The {comp.case} case"
    on = "" if comp.vehicle_file is None else f"Vehicle file `{comp.vehicle_file}`. "
    tables = "\n\n".join(t.markdown() for t in metrics_tables(comp.metrics))
    return (f"# {title}: comparison\n\n{on}Kinematics `{comp.kinematics}`, allocation "
            f"`{comp.allocation}`.\n\n{tables}\n\n{verdicts.markdown()}\n")


_STEP = ["rise 10-90 % [s]", "settling 2 % [s]", "overshoot [%]"]


def metrics_tables(metrics: dict) -> list[Table]:
    """``metrics`` (as from ``trajectory_metrics``) in three tables, one quantity per column:
    the altitude (m) and the attitude channels (deg) per controller, with rise, settling,
    overshoot, steady-state error (integration noise printed as 0, the caption says below
    what) and IAE; and each run's status and control energy."""
    def step(name, ch):
        m = metrics[name][ch]
        k = CHANNEL_LABELS[ch][2]
        unit = CHANNEL_LABELS[ch][1]
        return [fmt(m["rise_time"]), fmt(m["settling_time"]), f"{m['overshoot']:.2f}",
                fmt(m["steady_state_error"] * k, resolution=unit), fmt(m["iae"] * k)]
    names = {n: LABELS.get(n, n) for n in metrics}
    altitude = Table(["controller", *_STEP, "steady-state error [m]", "IAE [m·s]"],
                     [[label, *step(n, "z")] for n, label in names.items()],
                     caption=noise_note("m", what="Steady-state errors"))
    attitude = Table(["controller", "channel", *_STEP, "steady-state error [deg]",
                      "IAE [deg·s]"],
                     [[label, CHANNEL_LABELS[ch][0], *step(n, ch)]
                      for n, label in names.items() for ch in CHANNELS[1:]],
                     caption=noise_note("deg", what="Steady-state errors"))
    runs = Table(["controller", "status", "control energy [N²·s]"],
                 [[label, metrics[n]["status"], fmt(metrics[n]["control_energy"])]
                  for n, label in names.items()])
    return [altitude, attitude, runs]


def section_case(case: int):
    def build(ctx: ReportContext) -> Section:
        cs = CASES[case]
        results = {LABELS[n]: ctx.result(case, n) for n in cs.controllers}
        by_name = {n: ctx.result(case, n) for n in cs.controllers}
        d = f"figures/case{case}"
        blocks: list[Block] = [Paragraph(cs.title + ". Model: the paper's kinematics and "
                                                    "allocation.")]
        failed = [LABELS[n] for n, r in by_name.items() if not r.ok]
        if failed:
            f = {n: r.metadata.get("failure") for n, r in by_name.items() if not r.ok}
            blocks.append(Paragraph("FAILED runs (shown up to the failure): " + "; ".join(
                f"{LABELS[n]} at t = {v.get('t')} s ({v.get('reason') or v.get('state')})"
                for n, v in f.items())))
        if cs.noise is not None:
            n = cs.noise
            blocks.append(Paragraph(f"Noise: N({n.mean:g}, {n.variance:g}) on every channel "
                                    f"(m/s² on z, rad/s² on the angles), held over {n.hold:g} s, "
                                    f"seed {by_name[cs.controllers[0]].metadata['seed']} "
                                    "(numpy PCG64); the same seed gives the same run to the bit."))
        plot_outputs(results, ctx.out.path(f"{d}/outputs.png"),
                     f"Case Study {case}: outputs and references")
        plot_errors(results, ctx.out.path(f"{d}/errors.png"), f"Case Study {case}: tracking errors")
        plot_errors(results, ctx.out.path(f"{d}/errors_late.png"),
                    f"Case Study {case}: tracking errors after the transient (t ≥ 3 s)", t_from=3.0)
        lead = cs.controllers[0]
        plot_lifts(by_name[lead], ctx.out.path(f"{d}/lifts.png"),
                   f"Case Study {case}: rotor lifts ({LABELS[lead]})",
                   by_name[lead].metadata["vehicle"]["lift_max"])
        blocks += [Figure(f"{d}/outputs.png", f"Case {case}: outputs against the "
                          "references (black, dashed), all controllers of the case; angles in "
                          "degrees."),
                   Figure(f"{d}/errors.png", f"Case {case}: tracking errors (reference - output)."),
                   Figure(f"{d}/errors_late.png", f"Case {case}: the same errors from t = 3 s on, "
                          "where the disturbance and the load release show."),
                   Figure(f"{d}/lifts.png", f"Case {case}: rotor lifts of {LABELS[lead]} with the "
                          "limits (dotted) and the lift that holds the final attitude (dashed).")]
        if cs.noise is not None:
            plot_noise(by_name[lead], ctx.out.path(f"{d}/noise.png"),
                       "Case Study 2: the held Gaussian disturbance")
            blocks.append(Figure(f"{d}/noise.png", "Case 2: the disturbance sequence (the "
                                 "paper's Figure 6)."))
        if "bp-aladrc" in by_name and "kp_hat_z" in by_name["bp-aladrc"].columns:
            plot_gains(by_name["bp-aladrc"], ctx.out.path(f"{d}/pd_gains.png"),
                       f"Case Study {case}: adapted PD gains of BP-ALADRC")
            blocks.append(Figure(f"{d}/pd_gains.png", f"Case {case}: k̂p and k̂d relative to their "
                                 "initial values (the paper's Figure 9)."))
        bp = {LABELS[n]: r for n, r in by_name.items() if "beta1_z" in r.columns}
        if bp:
            plot_leso_gains(bp, ctx.out.path(f"{d}/leso_gains.png"),
                            f"Case Study {case}: LESO gains chosen by the BP network")
            blocks.append(Figure(f"{d}/leso_gains.png", f"Case {case}: β1..β3 relative to the "
                                 "nominal [3ω0, 3ω0², ω0³]."))
        if cs.release.kind != "none":
            plot_mass(results, ctx.out.path(f"{d}/mass.png"),
                      "Case Study 3: load release and mass estimate")
            r = by_name["bp-aladrc"]
            err = abs(r["mass_hat"][-1] - r["total_mass"][-1])
            law = mass_law_context(by_name, ladrc=ctx.result(3, "ladrc"))
            blocks.append(Paragraph(
                "Context for the mass-law claim: the ablation `bp-aladrc-nomass` keeps Eq. 37's "
                "altitude law, which has no disturbance estimate, so freezing the mass also "
                "removes the altitude channel's only integral action. Altitude IAE from 2 s: "
                + ", ".join(f"{LABELS[n]} {v:.3f} m·s" for n, v in law.iae.items())
                + ", " + ", ".join(f"{k} {v:.3f} m·s" for k, v in law.context.items())
                + ". " + ("The plain LESO (LADRC) rejects the load change at least as well as "
                          "the mass law (BP-ALADRC)."
                          if law.plain_leso_at_least_as_good
                          else "The mass law (BP-ALADRC) rejects the load change better than "
                               "the plain LESO (LADRC).")))
            blocks += [Figure(f"{d}/mass.png", "Case 3: the true total mass (the paper's Figure "
                              "10) and each controller's mass value."),
                       Paragraph(f"BP-ALADRC's mass estimate at t = {r.t[-1]:g} s: "
                                 f"{r['mass_hat'][-1]:.3f} kg against {r['total_mass'][-1]:.3f} kg "
                                 f"(error {err:.3f} kg).")]
        metrics = {n: trajectory_metrics(r) for n, r in by_name.items()}
        blocks += metrics_tables(metrics)
        ver = [f"{LABELS[n]} {fmt(r.metadata['verification']['max_deviation'])}"
               for n, r in by_name.items()
               if r.metadata.get("verification", {}).get("max_deviation") is not None]
        if ver:
            blocks.append(Paragraph("Verification (largest deviation from the 100x tighter run, "
                                    "scaled by max(1, |x|)): " + ", ".join(ver) + "."))
        # the absolute times against the time-optimal bound, when the physics section ran
        claims = claims_for_case(case, by_name, ctx.cache.get("time_claims", {}).get(case))
        ctx.cache.setdefault("claims", {})[case] = claims
        blocks.append(Table(["the paper says", "measured", "verdict", "note"],
                            [[c.paper, c.measured, c.verdict.upper(), c.note] for c in claims]))
        blocks.append(Paragraph(
            f"Data: `data/case{case}/<controller>.csv.gz` (gzip-compressed CSV: the columns "
            "the figures and tables read, every number exact) with its metadata "
            f"`data/case{case}/<controller>.json` (which lists the columns left out); "
            "`SimResult.load` reads them, and `quadadrc simulate --case "
            f"{case} --controller NAME --out DIR` writes the whole run."))
        return Section(f"Case Study {case}", blocks, findings=_findings(case, metrics, by_name,
                                                                        ctx))

    build.__name__ = f"section_case{case}"
    return build


def _findings(case: int, metrics: dict, by_name: dict, ctx: ReportContext) -> tuple:
    """The case's headline for the report's first screen, quoting the tables' numbers."""
    if case == 1:
        st = {n: m["z"]["settling_time"] for n, m in metrics.items()}
        return (Finding("Case 1 altitude settling (2 % band), every controller with the same "
                        "bandwidths and lift limits: " + ", ".join(
                            f"{LABELS[n]} {fmt(v)} s" for n, v in st.items()) + "; the paper's "
                        "1 s / 1.2 s / 2.3 s belong to its unpublished gains.", rank=20),)
    if case == 3 and "bp-aladrc" in by_name:
        r = by_name["bp-aladrc"]
        iae = {"bp-aladrc": iae_after(r, 2.0), "ladrc": iae_after(ctx.result(3, "ladrc"), 2.0)}
        better = "better" if iae["ladrc"] <= iae["bp-aladrc"] else "worse"
        return (Finding(f"Case 3: BP-ALADRC's mass law converges to the true mass "
                        f"({r['mass_hat'][-1]:.3f} kg against {r['total_mass'][-1]:.3f} kg), "
                        f"but plain LADRC rejects the load change {better} (altitude IAE from "
                        f"2 s {iae['ladrc']:.3f} m·s against {iae['bp-aladrc']:.3f} m·s).",
                        rank=40),)
    return ()
