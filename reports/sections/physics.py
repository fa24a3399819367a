"""What the physics allows: the time-optimal bounds, each controller against them, and the
paper's absolute times judged (analysis/min_time.py, analysis/studies/limits.py)."""

from __future__ import annotations

import math

from ...analysis import min_time as mt
from ...analysis.studies.calibration import calibrate, claims_under
from ...analysis.studies.cases import get_case
from ...analysis.studies.claims import LABELS
from ...analysis.studies.limits import (
    PAPER_SETTLING_TIMES,
    later_cases,
    physics_limits,
    warm_cache,
)
from ...model.params import VehicleParams
from ..builder import ReportContext
from ..document import Figure, Finding, Paragraph, Section, Table
from ..figures import CHANNEL_LABELS, plot_time_optimal
from ._common import fmt_to, noise_note, progress_bars

__all__ = ["section_physics", "section_calibration", "physics_solves"]

_KEYS = ("z", "phi", "theta", "psi", "all")


def _name(key: str) -> str:
    return "all four together" if key == "all" else f"{CHANNEL_LABELS[key][0]} alone"


# The CVODES check's residual [m, rad, m/s, rad/s]: below this, what the integrator's
# tolerances leave (RESOLUTION["m"]), printed as 0.
RESIDUAL_RESOLUTION = 1e-9


def _col(key: str) -> str:
    return "all four" if key == "all" else CHANNEL_LABELS[key][0]


def _s(v) -> str:
    return "never" if v is None or not math.isfinite(v) else f"{v:.3f}"


def physics_solves(case: int = 1) -> list[tuple]:
    """The time-optimal problems the section solves (``warm_cache``'s items), longest first:
    the paper model's channels alone and together, the inverse question of each of the
    paper's times, the rigid body's altitude alone."""
    paper = VehicleParams().with_overrides(release=get_case(case).release)
    return ([("bound", case, ["theta"], "paper"), ("bound", case, None, "paper"),
             ("bound", 3, None, "paper"), ("bound", case, ["psi"], "paper")]
            + [("lift", t, case, paper) for t in sorted(PAPER_SETTLING_TIMES[case].values())]
            + [("bound", case, ["phi"], "paper"), ("bound", case, ["z"], "paper"),
               ("bound", case, ["z"], "rigid-body")])


def section_physics(ctx: ReportContext) -> Section:
    d = "figures/physics"
    case = 1
    runs = {n: ctx.result(case, n) for n in ("bp-aladrc", "dsadrc", "ladrc")}
    # every solve of the section at once on both cores, longest first (cold: about 45 s of
    # IPOPT; cached on disk after), then read from the cache below
    bars = progress_bars("physics")
    warm_cache(physics_solves(case), workers=2, progress=bars)
    # the runs the section reads (from the report's cache when an earlier section made them)
    wanted = ([(case, n, "paper", "paper", True) for n in ("bp-aladrc", "dsadrc", "ladrc")]
              + [(case, n, "rigid-body", "decoupled", False)
                 for n in ("bp-aladrc", "dsadrc", "ladrc")]
              + [(c, n, "paper", "paper", True) for c in (2, 3) for n in get_case(c).controllers])
    for c, n, k, a, save in bars(wanted, desc="runs", total=len(wanted)):
        ctx.result(c, n, k, a, save=save)
    lim = physics_limits(case, runs=runs)
    rb_runs = {n: ctx.result(case, n, "rigid-body", "decoupled", save=False)
               for n in ("bp-aladrc", "dsadrc", "ladrc")}
    # the rigid body's altitude alone (the claims' bound, the same as the paper model's); its
    # joint bound, 16 s of IPOPT cold, is left to `quadadrc limits --kinematics rigid-body`
    rb = physics_limits(case, kinematics="rigid-body", alone=("z",), judge=False, runs=rb_runs,
                        joint=False)
    ctx.cache["time_claims"] = {case: lim.claims}
    ctx.cache["physics_limits"] = {("paper", case): lim, ("rigid-body", case): rb}
    joint, z = lim.bounds["all"], lim.bounds["z"]
    plot_time_optimal(joint, {LABELS[n]: r for n, r in runs.items()},
                      ctx.out.path(f"{d}/case1_time_optimal.png"),
                      "Case 1: the time-optimal manoeuvre (all four channels) and the "
                      "controllers (paper's model)")
    # Case 2 against Case 1's bounds (its plant without the noise is Case 1's); Case 3 against
    # its own joint bound only (solved with its release)
    later = later_cases(lim, {c: {n: ctx.result(c, n) for n in get_case(c).controllers}
                              for c in (2, 3)})

    def bound_row(target, model, b, solved):
        st = b.settling
        return [target, model, _s(b.minimum_time), _s(b.settling_time_bound),
                str(b.arrival.mesh[-1][0]) if b.arrival.mesh else "—",
                str(st.mesh[-1][0]) if st and st.mesh else "—",
                fmt_to(max(b.arrival.residual, st.residual if st else 0), ".1e",
                       RESIDUAL_RESOLUTION), solved]
    rows = []
    for key in _KEYS:
        b = lim.bounds[key]
        st = b.settling
        rows.append(bound_row(_name(key), "paper", b,
                              "yes" if b.ok else "NO: " + (b.arrival.message or
                                                           (st.message if st else ""))))
    b3 = later[3].bounds["all"]
    rows.append(bound_row("all four together", "paper, Case 3 (load release)", b3,
                          "yes" if b3.ok else "NO"))
    for key in [k for k in ("z", "all") if k in rb.bounds]:
        b = rb.bounds[key]
        rows.append(bound_row(_name(key), "rigid body", b, "yes" if b.ok else "NO"))
    settle_rows, ratio_rows, bound_rows = [], [], []
    tags = (("Case 1, paper's model", lim), ("Case 1, rigid body, decoupled", rb),
            ("Case 2, paper's model", later[2]), ("Case 3, paper's model", later[3]))
    for tag, L in tags:
        for n in L.settling:
            r = L.ratio[n]
            settle_rows.append([LABELS.get(n, n), tag] + [
                "—" if k not in L.bounds else _s(L.settling[n][k]) for k in _KEYS])
            ratio_rows.append([LABELS.get(n, n), tag] + [
                "—" if k not in L.bounds else
                (f"{r[k]:.2f}" if r.get(k) is not None else
                 "never" if L.settling[n][k] is None else "—") for k in _KEYS])
        bound_rows.append(["time-optimal bound", tag] + [
            _s(L.bounds[k].settling_time_bound) if k in L.bounds and L.bounds[k].ok else "—"
            for k in _KEYS])
    ratios = [[r[2 + i] for r in ratio_rows if r[2 + i] not in ("—", "never")]
              for i in range(len(_KEYS))]
    closest = [["closest to its bound", "any"]
               + [min(v, key=float) if v else "—" for v in ratios]]
    claim_rows = [[LABELS[c.controller], f"{c.claimed:g}", f"{c.bound:.3f}",
                   "any allowed" if c.lift_needed <= mt.smallest_lift_max(z.vehicle) * 1.00001
                   else ("none suffices" if math.isinf(c.lift_needed)
                         else f"{c.lift_needed:.1f}"),
                   "-" if math.isinf(c.thrust_to_weight_needed)
                   else f"{c.thrust_to_weight_needed:.2f}", c.verdict.upper(), c.reason]
                  for c in lim.claims]
    extra = (joint.settling_time_bound or math.nan) - (z.settling_time_bound or math.nan)
    ang = joint.arrival.states[:, [joint.arrival.state_names.index(n)
                                   for n in ("phi", "theta")]]
    peak_tilt = math.degrees(float(abs(ang).max()))
    claimed = PAPER_SETTLING_TIMES[case]
    bp = next((c for c in lim.claims if c.controller == "bp-aladrc" and c.channel == "z"), None)
    findings = [Finding(
        f"No controller can settle the Case-{case} altitude step faster than "
        f"{_s(z.settling_time_bound)} s on this vehicle (each rotor's lift in [0, "
        f"{z.lift_max:g}] N; the time-optimal manoeuvre, checked by CVODES), "
        f"{_s(joint.settling_time_bound)} s for all four Case-{case} steps together"
        + (f"; the paper's {bp.claimed:g} s for BP-ALADRC {bp.verdict}: it needs at least "
           f"{bp.lift_needed:.1f} N per rotor (thrust-to-weight "
           f"{bp.thrust_to_weight_needed:.2f})" if bp is not None else "") + ".", rank=10)]
    return Section("What the physics allows", findings=tuple(findings), blocks=[
        Paragraph(
            "No controller can settle faster than the plant's time-optimal manoeuvre under its "
            "lift limits, so the paper's absolute times can be judged without its gains. The "
            "plant alone (the same CasADi model the closed loop uses), each rotor's lift in "
            f"[0, {z.lift_max:g}] N, from Case 1's start (rest, {z.mass:g} kg, "
            f"thrust-to-weight {z.thrust_to_weight:.2f}): the minimum time brings the "
            "listed channels to their references at rest (the others back where they started, "
            "at rest; x, y free), the settling-time bound is the earliest time after "
            f"which they can stay within {mt.BAND:.0%} of their steps until at rest inside "
            "the band. Direct multiple shooting (piecewise-constant lifts, RK4 inside each "
            "interval) with CasADi's Opti and IPOPT, the mesh refined until the time changes "
            f"by less than {mt.MESH_TOLERANCE:.1%}; roll and pitch kept within "
            f"±{math.degrees(mt.ANGLE_LIMIT):g}°; each solution's lifts re-integrated by "
            "CVODES (the residual below). Case 2 has Case 1's bounds (its plant without the "
            "noise is Case 1's); Case 3's release starts at 2 s, after the time-optimal "
            f"arrival is at rest ({_s(joint.minimum_time)} s), so its minimum time is Case 1's "
            "and its joint settling bound is solved with the release (the last row)."),
        Table(["target", "model", "minimum time [s]", "settling-time bound [s]",
               "intervals, arrival", "intervals, settling", "CVODES residual [m, rad, /s]",
               "solved"], rows,
              caption="Intervals: the mesh each solve ended on. CVODES residual: the largest "
                      "deviation from the target of the lifts re-integrated by CVODES. "
                      + noise_note((RESIDUAL_RESOLUTION, ""), what="Residuals")),
        Paragraph(
            f"All four together take {extra:.3f} s longer to settle than the altitude alone: "
            "the altitude step is flown while the vehicle turns to 45°/35°/55°, which tilts "
            f"the thrust; the optimal manoeuvre tilts up to {peak_tilt:.1f}° on the way"
            + (" (the ±85° bound is active)" if peak_tilt >= math.degrees(mt.ANGLE_LIMIT) - 0.1
               else "") + ". The altitude alone is "
            "the bound for the paper's altitude claims: tilting only takes vertical thrust "
            "away and the drag acts on the vertical speed alone, so no motion of the other "
            "channels lets the altitude settle sooner. The attitude channels alone are what "
            "each allows by itself (inside the joint manoeuvre the others can couple in)."),
        Figure(f"{d}/case1_time_optimal.png",
               "Case 1: the time-optimal arrival of all four channels (black) beside the "
               "controllers' runs; grey: the 2 % band from the settling-time bound on; "
               "below, the optimal lifts (bang-bang between 0 and the limit)."),
        Paragraph("Each controller's settling time and its ratio to the bound (1 = "
                  "time-optimal; 'all' is the latest channel against the joint bound):"),
        Table(["controller", "case, model"] + [f"{_col(k)} [s]" for k in _KEYS], settle_rows,
              caption="Settling time in the 2 % band; never: the channel does not settle "
                      "(or the run did not end); —: no bound solved for it. Summary rows: "
                      "the time-optimal settling-time bound of each case and model.",
              summary=tuple(bound_rows)),
        Table(["controller", "case, model"] + [_col(k) for k in _KEYS], ratio_rows,
              caption="Settling time over the time-optimal bound (1 = time-optimal). "
                      "Summary row: the smallest ratio of each column.",
              summary=tuple(closest)),
        Paragraph(
            "The paper's absolute altitude settling times ("
            + ", ".join(f"{LABELS[n]} {t:g} s" for n, t in claimed.items())
            + ") against the altitude's bound on this vehicle. A time below the bound does not "
              "hold here; the inverse question (the smallest lift per rotor at which the time "
              "is reachable at all: one NLP with the time fixed and the limit minimised, its "
              "lifts re-integrated by CVODES, and the forward bound 0.4 % below the limit "
              "missing the time) says what the paper's vehicle needed at least. The rigid "
              "body's altitude bound is the same "
            f"({_s(rb.bounds['z'].settling_time_bound)} s against "
            f"{_s(z.settling_time_bound)} s): level, the two models' vertical dynamics are "
            "one."),
        Table(["controller", "claimed [s]", "bound [s]", "lift needed per rotor [N]",
               "thrust-to-weight needed", "verdict", "reason"], claim_rows),
    ])


def section_calibration(ctx: ReportContext) -> Section:
    """Each controller's altitude bandwidths tuned to the paper's times, and the claims
    graded again with them (analysis/studies/calibration.py)."""
    cals = {n: calibrate(n) for n in ("bp-aladrc", "dsadrc", "ladrc")}
    under = claims_under(cals)
    rows, closest = [], []

    def ends(r):
        return ["—", "—"] if r is None else [f"{r[0]:.3g}", f"{r[1]:.3g}"]
    for n, c in cals.items():
        best = c.best
        rows.append([LABELS[n], f"{c.target:g}", str(len(c.members)), *ends(c.w0_range),
                     *ends(c.wc_range), *ends(c.settling_range)])
        closest.append([LABELS[n], *(["—"] * 3 if best is None else
                                     [f"{best.w0:.3g}", f"{best.wc:.3g}",
                                      _s(best.settling_time)]),
                        str(c.n_runs), f"{c.wall_time_s:.1f}", c.reason or ""])
    changed = [[claim, a.upper(), b.upper()] for claim, a, b in under.changed]
    some = next(iter(cals.values()))
    blocks: list[Paragraph | Table] = [
        Paragraph(
            "For each controller, the altitude bandwidths (w0, wc) within "
            f"[{some.bounds[0][0]:g}, {some.bounds[0][1]:g}] rad/s that bring its Case-1 "
            f"settling time within {some.tolerance:.0%} of the paper's (b0 and the other "
            "channels at their defaults). Settling time jumps with the gains (an overshoot "
            "peak crossing the band's edge), so the search is derivative-free: a log-spaced "
            "grid refined where the corner times straddle the target band or the overshoot "
            "crosses it, then a Nelder-Mead polish; the answer is the set of grid points "
            "within the tolerance, not one point. Runs on the compiled path, "
            + ", ".join(f"{LABELS[n]} {c.crosscheck_deviation:.1e} s"
                        for n, c in cals.items() if c.crosscheck_deviation is not None)
            + " from CVODES at the points cross-checked."),
        Table(["controller", "paper [s]", "members", "w0 from [rad/s]", "w0 to [rad/s]",
               "wc from [rad/s]", "wc to [rad/s]", "settling from [s]", "settling to [s]"],
              rows, caption="The members' ranges (—: no member)."),
        Table(["controller", "closest w0 [rad/s]", "closest wc [rad/s]",
               "its settling time [s]", "runs", "search time [s]", "why none"], closest,
              caption="The point whose settling time is closest to the paper's, and the "
                      "search's runs and wall time."),
        Paragraph(
            f"The claims graded again on {under.n_combinations} combinations of members (each "
            "controller's nearest its default tuning and the set's extremes; BP-ALADRC's best "
            "point where its set is empty): "
            + (f"{len(changed)} verdict{'s' if len(changed) > 1 else ''} "
               f"change{'' if len(changed) > 1 else 's'} with the nearest members" if changed
               else "no verdict changes")
            + ". " + " ".join(under.conclusions)),
    ]
    if changed:
        blocks.append(Table(["claim", "default tuning", "calibrated"], changed))
    return Section("Calibration to the paper's times", list(blocks))
