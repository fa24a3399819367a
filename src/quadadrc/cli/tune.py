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


# The library's keywords as the CLI's options, in its messages (quadadrc.tune refuses with
# its keywords' names).
_ROBUST_NOTE = ("only phase_margin_deg, controller and vehicle are taken",
                "only --phase-margin-deg, --controller and --vehicle are taken")
_FOLLOWED = r"(?= = | does | needs |:|,| or | and | \(|\)|$)"


def _as_options(msg: str) -> str:
    import re

    from ..analysis.spec_tuning import CLI_OPTIONS
    msg = msg.replace("robust=True", "--robust").replace("check=False", "--no-check")
    msg = msg.replace(*_ROBUST_NOTE)
    msg = msg.replace("settling_time_CH", "--settling-time-CH")
    names = {k: o for k, o in CLI_OPTIONS.items() if k not in ("controller", "vehicle", "check")}
    return re.sub(r"(?<![\w-])(" + "|".join(sorted(names, key=len, reverse=True)) + r")\b"
                  + _FOLLOWED, lambda m: names[m.group(1)], msg)


def _say(line: str) -> None:           # progress on stderr: the stages of its work
    sys.stderr.write(f"tune --robust: {line} ...\n")
    sys.stderr.flush()


def run(a) -> int:
    from ..analysis.spec_tuning import tune
    from ..model.dynamics import CHANNELS
    kw = {"settling_time": a.settling_time, "bandwidth": a.bandwidth,
          "phase_margin_deg": a.phase_margin_deg, "ratio": a.ratio, "channels": a.channels,
          "robust": a.robust, "check": not a.no_check,
          **{f"settling_time_{c}": getattr(a, f"settling_time_{c}") for c in CHANNELS}}
    physics = _physics(a)
    if a.robust:
        kw["progress"] = _say
        # the altitude loop on the paper's physics: a --kinematics or --allocation other than
        # the paper's is refused by tune itself, naming it
        physics = {k: v for k, v in physics.items() if v not in (None, "paper")}
    try:
        res = tune(a.controller, **kw, **physics)
    except InputError as exc:
        raise InputError(_as_options(str(exc))) from None
    return _robust_out(a, res) if a.robust else _spec_out(a, res)


def _robust_out(a, r) -> int:
    pm = r.pm_target_deg
    if a.json:
        print(json.dumps(r.as_dict(), indent=2))
    if r.infeasible is not None:
        sys.stderr.write(f"quadadrc: tune --robust: {r.stopped}\n")
        return EXIT_FAILED
    if not a.json:
        print(f"{a.controller}: robust altitude tuning, PM >= {pm:g} deg at every load of "
              + ", ".join(f"{m:g}" for m in r.loads_kg) + " kg on board"
              + (f" (vehicle file {a.vehicle})" if a.vehicle else "")
              + (" and the release" if any(lab.startswith("release") for lab in r.scenarios)
                 else " (no load to release)")
              + f" ({r.status}, {r.iterations} iterations)")
        print(f"{'tuning':<44}{'w0':>8}{'wc':>8}{'ITAE':>9}{'min PM':>9}{'ok':>5}{'evals':>7}")
        for x in (r.default, r.grid, r.optimum):
            print(f"{x.label[:43]:<44}{x.w0:>8.3g}{x.wc:>8.3g}{x.itae:>9.4g}"
                  f"{x.min_phase_margin_deg:>9.3g}{'yes' if x.feasible else 'no':>5}"
                  f"{x.evaluations:>7}")
    if r.stopped is not None:
        sys.stderr.write(f"quadadrc: tune --robust: {r.stopped}\n")
        return EXIT_FAILED
    return 0


def _spec_out(a, res) -> int:
    if a.json:
        print(json.dumps(res.as_dict(), indent=2))
        return 0

    def f(v, p=4):
        return "—" if v is None else f"{v:.{p}g}"
    pm_target = 45.0 if a.phase_margin_deg is None else a.phase_margin_deg
    print(f"{a.controller}: tuned from specifications at hover (closed-form LADRC loop on each "
          f"channel's linearised plant); kinematics {a.kinematics}, allocation {a.allocation}")
    print(f"{'channel':<8}{'w0':>9}{'wc':>9}{'b0':>9}{'PM target':>11}{'PM linear':>11}"
          f"{'ok':>5}{'Ts target':>11}{'Ts design':>11}{'Ts sim':>9}")
    for ch, d in res.channels.items():
        pm = res.linear_pm_deg.get(ch)
        # the target is a least margin (met exactly, or exceeded where every ratio meets it)
        ok = "yes" if pm is not None and pm >= pm_target - 1.0 else "NO"
        tgt = res.specs[ch].get("settling_time")
        print(f"{ch:<8}{f(d.w0):>9}{f(d.wc):>9}{f(d.b0):>9}{pm_target:>11.1f}"
              f"{f(pm):>11}{ok:>5}{f(tgt):>11}{f(d.settling_time):>11}"
              f"{f(res.simulated_settling.get(ch)):>9}")
    print("PM linear: the full linearised loop (every channel closed) with this tuning; Ts sim: "
          "2 % settling of a 0.5 m / 5 deg step in the hover case [s]. Save with --json > FILE "
          "and use it with --tuning FILE.")
    return 0
