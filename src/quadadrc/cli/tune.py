"""`quadadrc tune`: w0, wc, b0 from specifications, or the robust altitude tuning."""

from __future__ import annotations

import json
import sys

from ..validation import InputError
from ._common import (
    EXIT_FAILED,
    _add_imports,
    _add_physics,
    _controller_help,
    _number,
    _physics,
)


def add_parser(sub) -> None:
    from ..controllers import CHANNELS, CONTROLLERS
    tu = sub.add_parser("tune", help="tune w0, wc, b0 from a settling time (or bandwidth) and "
                                     "a phase margin per channel")
    tu.add_argument("--controller", default="ladrc", metavar="NAME",
                    help=_controller_help(CONTROLLERS))
    tu.add_argument("--settling-time", type=_number("--settling-time", 0.05, 100.0, unit="s"),
                    help="target 2 %% settling time of every channel [s]")
    for ch in CHANNELS:
        tu.add_argument(f"--settling-time-{ch}",
                        type=_number(f"--settling-time-{ch}", 0.05, 100.0, unit="s"),
                        help=f"target settling time of {ch} [s] (overrides --settling-time)")
    tu.add_argument("--bandwidth", type=_number("--bandwidth", 0.05, 200.0, unit="rad/s"),
                    help="target closed-loop bandwidth of every channel [rad/s] (instead of a "
                         "settling time)")
    tu.add_argument("--phase-margin-deg", type=_number("--phase-margin-deg", 10.0, 80.0,
                                                       unit="deg"), default=None,
                    help="target phase margin [deg] (default 45; with --robust 35)")
    tu.add_argument("--ratio", type=_number("--ratio", 1.5, 50.0),
                    help="fix w0/wc (then b0 is tuned for the margin); default: the ratio is "
                         "tuned and b0 = b")
    tu.add_argument("--channels", default="z,phi,theta,psi",
                    help="channels to tune, comma-separated (default all four)")
    tu.add_argument("--robust", action="store_true",
                    help="robust altitude tuning over the loads (0-6 kg on board for the "
                         "paper's vehicle, 0 to max_load for --vehicle) and the release: "
                         "minimum summed ITAE with the phase margin (--phase-margin-deg, "
                         "default here 35) at every load, by IPOPT with exact gradients "
                         "through CVODES; compared with the default and a grid search")
    tu.add_argument("--no-check", action="store_true",
                    help="skip the simulated check (the linear check always runs)")
    tu.add_argument("--json", action="store_true",
                    help="print the tuning file (for --tuning FILE) as JSON")
    _add_physics(tu)
    _add_imports(tu)


def _cmd_tune_robust(a) -> int:
    from ..analysis.robust_tuning import RobustProblem, grid_search, robust_tune
    from ..controllers.tuning_file import TUNING_FORMAT
    pm = 35.0 if a.phase_margin_deg is None else a.phase_margin_deg

    def say(line: str) -> None:       # progress on stderr: the stages of its work
        sys.stderr.write(f"tune --robust: {line} ...\n")
        sys.stderr.flush()
    say("building the scenarios (CVODES with sensitivities)")
    prob = RobustProblem.build(pm_target=pm, controller=a.controller, vehicle=a.vehicle)
    r = robust_tune(prob, progress=say)
    opt = r["optimum"]
    if r["infeasible"] is not None:
        if a.json:
            print(json.dumps({"robust": {"status": r["status"], "stopped": r["stopped"],
                                         "pm_target_deg": pm, "loads_kg": list(prob.loads),
                                         "default": r["default"].as_dict()}}, indent=2))
        sys.stderr.write(f"quadadrc: tune --robust: {r['stopped']}\n")
        return EXIT_FAILED
    say("the grid search of the same budget")
    grid = grid_search(prob, opt.evaluations)
    rc = 0 if r["stopped"] is None else EXIT_FAILED
    if a.json:
        print(json.dumps({"format": TUNING_FORMAT, "controller": a.controller,
                          "channels": {"z": {"w0": opt.w0, "wc": opt.wc, "b0": opt.b0}},
                          "robust": {"default": r["default"].as_dict(), "gradient": opt.as_dict(),
                                     "grid": grid.as_dict(), "status": r["status"],
                                     "stopped": r["stopped"],
                                     "pm_target_deg": pm, "loads_kg": list(prob.loads)},
                          "vehicle": prob.vehicle}, indent=2))
    else:
        print(f"{a.controller}: robust altitude tuning, PM >= {pm:g} deg at every load of "
              + ", ".join(f"{m:g}" for m in prob.loads) + " kg on board"
              + (f" (vehicle file {a.vehicle})" if a.vehicle else "")
              + (" and the release" if any(lab.startswith("release")
                                           for lab, _ in prob.scenarios)
                 else " (no load to release)")
              + f" ({r['status']}, {r['iterations']} iterations)")
        print(f"{'tuning':<44}{'w0':>8}{'wc':>8}{'ITAE':>9}{'min PM':>9}{'ok':>5}{'evals':>7}")
        for x in (r["default"], grid, opt):
            print(f"{x.label[:43]:<44}{x.w0:>8.3g}{x.wc:>8.3g}{x.itae:>9.4g}"
                  f"{x.min_phase_margin_deg:>9.3g}{'yes' if x.feasible else 'no':>5}"
                  f"{x.evaluations:>7}")
    if rc:
        sys.stderr.write(f"quadadrc: tune --robust: {r['stopped']}\n")
    return rc


def run(a) -> int:
    from ..analysis.spec_tuning import tune_from_specs
    from ..model.dynamics import CHANNELS
    if a.robust:
        given = [o for o, v in (("--settling-time", a.settling_time),
                                ("--bandwidth", a.bandwidth), ("--ratio", a.ratio))
                 + tuple((f"--settling-time-{c}", getattr(a, f"settling_time_{c}"))
                         for c in CHANNELS) if v is not None]
        if a.channels != "z,phi,theta,psi":
            given.append("--channels")
        # It tunes the altitude loop on the paper's physics (the vehicle may be a user's).
        given += [o for o, v in (("--kinematics", a.kinematics),
                                 ("--allocation", a.allocation)) if v not in (None, "paper")]
        if given:
            raise InputError(f"{given[0]} does not apply to --robust (it tunes the altitude "
                             "loop over the loads; only --phase-margin-deg is taken)")
        return _cmd_tune_robust(a)
    a.phase_margin_deg = 45.0 if a.phase_margin_deg is None else a.phase_margin_deg
    chans = [c.strip() for c in a.channels.split(",") if c.strip()]
    bad = [c for c in chans if c not in CHANNELS]
    if bad or not chans:
        raise InputError(f"--channels: {(bad or [''])[0]!r} is not a channel; allowed: "
                         + ", ".join(CHANNELS))
    specs = {}
    if a.settling_time is not None and a.bandwidth is not None:
        raise InputError("give --settling-time or --bandwidth, not both (--settling-time-CH "
                         "sets one channel's)")
    for ch in chans:
        per = getattr(a, f"settling_time_{ch}")
        ts = a.settling_time if per is None else per
        if ts is None and a.bandwidth is None:
            raise InputError("give --settling-time (or --settling-time-CH) or --bandwidth")
        sp_ = {"phase_margin_deg": a.phase_margin_deg}
        if ts is not None:
            sp_["settling_time"] = ts
        else:
            sp_["bandwidth"] = a.bandwidth
        if a.ratio is not None:
            sp_["ratio"] = a.ratio
        specs[ch] = sp_
    try:
        res = tune_from_specs(specs, a.controller, check=not a.no_check, **_physics(a))
    except InputError as exc:           # the library's names, as the options
        raise InputError(str(exc).replace("phase_margin = ", "--phase-margin-deg = ")
                         .replace("ratio w0/wc", "--ratio")) from None
    if a.json:
        print(json.dumps(res.as_dict(), indent=2))
        return 0
    f = lambda v, p=4: "—" if v is None else f"{v:.{p}g}"  # noqa: E731
    print(f"{a.controller}: tuned from specifications at hover (closed-form LADRC loop on each "
          f"channel's linearised plant); kinematics {a.kinematics}, allocation {a.allocation}")
    print(f"{'channel':<8}{'w0':>9}{'wc':>9}{'b0':>9}{'PM target':>11}{'PM linear':>11}"
          f"{'ok':>5}{'Ts target':>11}{'Ts design':>11}{'Ts sim':>9}")
    for ch, d in res.channels.items():
        pm = res.linear_pm_deg.get(ch)
        # the target is a least margin (met exactly, or exceeded where every ratio meets it)
        ok = "yes" if pm is not None and pm >= a.phase_margin_deg - 1.0 else "NO"
        tgt = specs[ch].get("settling_time")
        print(f"{ch:<8}{f(d.w0):>9}{f(d.wc):>9}{f(d.b0):>9}{a.phase_margin_deg:>11.1f}"
              f"{f(pm):>11}{ok:>5}{f(tgt):>11}{f(d.settling_time):>11}"
              f"{f(res.simulated_settling.get(ch)):>9}")
    print("PM linear: the full linearised loop (every channel closed) with this tuning; Ts sim: "
          "2 % settling of a 0.5 m / 5 deg step in the hover case [s]. Save with --json > FILE "
          "and use it with --tuning FILE.")
    return 0
