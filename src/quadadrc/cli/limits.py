"""`quadadrc limits`: the time-optimal bounds of a case, what any controller could achieve on
the vehicle under its lift limits, and the paper's settling times judged against them."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys

from ..validation import InputError
from ._common import EXIT_FAILED, _case, _number, _ranged

# The library's keywords as this command's options, in its messages.
_OPTIONS = {"lift_max": "--lift-max", "load_mass": "--load-mass", "motor_tau": "--motor-tau",
            "kinematics": "--kinematics", "channels": "--channels", "case": "--case"}


def _channels(text: str) -> tuple[str, ...]:
    """--channels: comma-separated channel names, in the library's order."""
    from ..model.dynamics import CHANNELS
    allowed = ", ".join(CHANNELS)
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no channel; allowed: one or more of "
                                         f"{allowed}, comma-separated")
    for c in names:
        if c not in CHANNELS:
            raise argparse.ArgumentTypeError(f"{c!r} is not a channel; allowed: one or more of "
                                             f"{allowed}, comma-separated")
    return tuple(c for c in CHANNELS if c in names)


def add_parser(sub) -> None:
    from ..analysis.studies.cases import CASES
    from ..model.params import KINEMATICS, VehicleParams
    li = sub.add_parser(
        "limits", help="time-optimal bounds of a case: what any controller could achieve "
                       "under the lift limits",
        description="The time-optimal bounds of a case: the plant alone, its four rotor lifts "
                    "within [0, lift_max], driven as fast as physics allows (IPOPT on a refined "
                    "mesh, each solution checked by CVODES; solves are cached in "
                    "$QUADADRC_CACHE/min_time). No controller can settle faster on this "
                    "vehicle. Exit status: 0 solved and checked; 1 a solve that failed (IPOPT "
                    "did not converge or the CVODES check failed: the result is still printed, "
                    "with ok false and the reason on stderr) or an internal error; 2 bad input.")
    li.add_argument("--case", type=_case, default=1,
                    help="case study: " + ", ".join(str(k) for k in CASES) + " (default 1): "
                         "its initial state, references and load release")
    li.add_argument("--channels", type=_channels, default=None,
                    help="channels driven to their references, comma-separated (default all "
                         "four: z,phi,theta,psi); the others end where they started, at rest")
    li.add_argument("--lift-max", type=_ranged("--lift-max", "lift_max"),
                    help="each rotor's largest lift [N] (default the vehicle's, 60 for the "
                         "paper's); above the hover lift with the largest load")
    li.add_argument("--vehicle", default=None, metavar="FILE",
                    help="a vehicle file (TOML; `quadadrc vehicle` prints the template): the "
                         "masses, inertias, arm, drag and rotor limits of your quadrotor "
                         "(default: the paper's)")
    li.add_argument("--load-mass", type=_number("--load-mass", 0.0, VehicleParams().max_load,
                                                unit="kg"),
                    help="load mass at t = 0 [kg] (default 3)")
    li.add_argument("--motor-tau", type=_ranged("--motor-tau", "motor_tau"),
                    help="rotor lag time constant [s]: the lifts follow their commands "
                         "(default 0: ideal rotors)")
    li.add_argument("--kinematics", choices=KINEMATICS, default=None,
                    help="plant: 'paper' (Euler rates as body rates, the reproduction) or "
                         "'rigid-body' (body rates, Z-Y-X kinematics); default the "
                         "vehicle's ('paper' for the paper's vehicle)")
    li.add_argument("--claim", action="store_true",
                    help="Case 1: the paper's altitude settling times (BP-ALADRC 1 s, DSADRC "
                         "1.2 s, LADRC 2.3 s) against the altitude-alone bound, with the "
                         "smallest lift per rotor at which each is reachable (several solves: "
                         "a minute or more the first time, cached after)")
    li.add_argument("--json", action="store_true",
                    help="print the result as JSON (an unreachable time's infinite lift is "
                         "null)")


def _as_options(msg: str) -> str:
    names = "|".join(sorted(_OPTIONS, key=len, reverse=True))
    return re.sub(r"(?<![\w-])(" + names + r")(?= = |:)", lambda m: _OPTIONS[m.group(1)], msg)


def _say(line: str) -> None:          # progress on stderr: the stages of its work
    sys.stderr.write(f"limits: {line} ...\n")
    sys.stderr.flush()


def _vehicle(a):
    """The vehicle the bounds are solved for, checked before CasADi's solver loads: bad
    values are refused naming the option as typed, with the range of this vehicle."""
    from ..analysis.studies.cases import get_case
    from ..model.params import VehicleParams
    from ..validation import RANGES
    cs = get_case(a.case)
    base = a.vehicle_params or VehicleParams()
    heaviest = base.vehicle_mass + base.max_load
    hover = base.hover_lift(heaviest)
    if a.lift_max is not None and a.lift_max <= hover:
        raise InputError(f"--lift-max = {a.lift_max:g} N is below hover: the four rotors must "
                         f"hold the vehicle with its largest load ({heaviest:g} kg); allowed "
                         f"range ({hover:g}, {RANGES['lift_max'].hi:g}] N")
    load = base.load_mass if a.load_mass is None else a.load_mass
    if a.load_mass is not None and a.load_mass > base.max_load:
        raise InputError(f"--load-mass = {a.load_mass:g} kg is above the vehicle's largest "
                         f"load; allowed range [0, {base.max_load:g}] kg")
    if cs.release.kind != "none" and load < cs.release.final_load:
        what = (f"--load-mass = {load:g}" if a.load_mass is not None else
                f"the vehicle's load ({load:g} kg, give --load-mass)")
        raise InputError(f"{what} is below Case {cs.number}'s final load "
                         f"{cs.release.final_load:g} kg; allowed range for --load-mass "
                         f"[{cs.release.final_load:g}, {base.max_load:g}] kg")
    kw = {"release": cs.release, "kinematics": a.kinematics}
    for k in ("lift_max", "load_mass", "motor_tau"):
        if getattr(a, k) is not None:
            kw[k] = getattr(a, k)
    try:
        return base.with_overrides(**kw)
    except InputError as exc:
        raise InputError(_as_options(str(exc))) from None


def _finite(obj):
    """JSON without NaN or Infinity (not JSON): a non-finite number becomes null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _dump(obj) -> None:
    print(json.dumps(_finite(obj), indent=2, allow_nan=False))


def run(a) -> int:
    v = _vehicle(a)                               # bad input ends here, before any solve
    if a.claim:
        from ..analysis.studies.limits import PAPER_SETTLING_TIMES
        if a.case not in PAPER_SETTLING_TIMES:
            timed = ", ".join(str(k) for k in PAPER_SETTLING_TIMES)
            raise InputError(f"--claim judges the paper's absolute altitude settling times, "
                             f"which it gives for Case {timed} only, not Case {a.case}; "
                             f"allowed with --claim: --case {timed}")
        if a.channels not in (None, ("z",)):
            raise InputError("--claim judges the paper's altitude settling times against the "
                             "altitude alone: it takes --channels z or no --channels")
    from ..analysis import min_time as mt
    from ..analysis.studies.cases import get_case
    kw = {"lift_max": a.lift_max, "vehicle": a.vehicle_params, "load_mass": a.load_mass,
          "motor_tau": a.motor_tau, "kinematics": a.kinematics}
    chans = ("z",) if a.claim else a.channels
    _say(f"time-optimal solves of Case {a.case}, "
         + ("all four channels" if chans is None else "+".join(chans))
         + " (tens of seconds a problem the first time, cached after)")
    try:
        res = mt.minimum_time(get_case(a.case), None if chans is None else list(chans), **kw)
    except InputError as exc:
        raise InputError(_as_options(str(exc))) from None
    if a.claim:
        return _claims(a, res)
    if a.json:
        _dump(res.as_dict())
    else:
        _print(a, v, res)
    return _failed(res)


def _failed(res) -> int:
    """0 when every solve passed; else the reason on stderr and EXIT_FAILED."""
    if res.ok:
        return 0
    for m in (res.arrival, res.settling):
        if m is not None and not m.ok:
            sys.stderr.write(f"quadadrc: limits: the {m.kind} solve failed: "
                             f"{m.message or m.status}\n")
    return EXIT_FAILED


def _value(ch: str, x: float) -> str:
    """A channel's value with its unit: metres, or degrees for the angles."""
    return f"{x:.4g} m" if ch == "z" else f"{math.degrees(x):.4g} deg"


def _print(a, v, res) -> None:
    lag = ("ideal rotors" if res.motor_tau == 0 else
           f"rotor lag {res.motor_tau:g} s, lift rate within {v.lift_rate_max:g} N/s")
    print(f"Case {res.case}, channels {', '.join(res.channels)}; kinematics {res.kinematics}: "
          "the plant alone under its lift limits (no controller can do better)")
    name = f"file {a.vehicle}" if a.vehicle else "the paper's"
    print(f"vehicle: {name}, {res.mass:g} kg at t = 0 "
          f"(load {v.load_mass:g} kg), lift_max {res.lift_max:g} N per rotor, thrust-to-weight "
          f"{res.thrust_to_weight:.3g}; {lag}")
    print(f"{'channel':<9}{'target':>14}{'settling band':>16}")
    for ch in res.channels:
        print(f"{ch:<9}{_value(ch, res.targets[ch]):>14}{'+-' + _value(ch, res.band[ch]):>16}")
    print(f"{'':<22}{'time [s]':>10}{'residual':>10}{'excursion':>11}  {'IPOPT':<28}"
          f"{'intervals':>9}{'ok':>5}")
    rows = [("minimum time", res.arrival), ("settling-time bound", res.settling)]
    for label, m in rows:
        if m is None:
            continue
        exc = "" if m.kind != "settling" else f"{100 * m.excursion:.1f} %"
        print(f"{label:<22}{m.time:>10.4f}{m.residual:>10.1e}{exc:>11}  {m.status:<28}"
              f"{len(m.lifts):>9}{'yes' if m.ok else 'NO':>5}")
    for label, m in rows:
        if m is not None and m.message:
            print(f"  {label}: {m.message}")
    print("minimum time: the listed channels at their references and at rest; settling-time "
          "bound: the earliest\ntime from which they can stay within their bands. residual: "
          "the CVODES check's largest target\ndeviation [m, rad, /s]; excursion: the largest "
          "step outside the band after it, a share of the band")
    print("from the cache: " + ("yes" if res.cached else "no (solved now" + (
        ", cached for the next time)" if res.ok else "; a failed solve is not cached)")))


def _claims(a, z) -> int:
    from ..analysis.studies.limits import judge_time_claims
    if z.ok:
        _say("the smallest lift each of the paper's times needs (several solves each the first "
             "time)")
    claims = judge_time_claims(a.case, z)
    bound = z.settling_time_bound
    if a.json:
        _dump({"case": z.case, "channel": "z", "kinematics": z.kinematics,
               "lift_max_N": z.lift_max, "thrust_to_weight": z.thrust_to_weight, "ok": z.ok,
               "settling_time_bound": bound, "minimum_time": z.minimum_time,
               "claims": [c.as_dict() for c in claims], "z_bound": z.as_dict()})
        return _failed(z)
    print(f"Case {z.case}: the paper's altitude settling times against the altitude-alone "
          f"settling-time bound ({z.kinematics} kinematics, lift_max {z.lift_max:g} N per "
          f"rotor, thrust-to-weight {z.thrust_to_weight:.3g})")
    if not z.ok:
        print(f"the bound did not solve (settling-time bound {bound} s): no claim is judged")
        return _failed(z)
    print(f"{'controller':<12}{'claimed [s]':>12}{'bound [s]':>11}  {'verdict':<16}"
          f"{'lift needed [N]':>16}{'thrust/weight':>15}")
    for c in claims:
        need = "none enough" if math.isinf(c.lift_needed) else f"{c.lift_needed:.4g}"
        tw = "—" if math.isinf(c.thrust_to_weight_needed) else f"{c.thrust_to_weight_needed:.2f}"
        print(f"{c.controller:<12}{c.claimed:>12g}{c.bound:>11.3f}  {c.verdict:<16}{need:>16}"
              f"{tw:>15}")
    for c in claims:
        print(f"  {c.controller}: {c.reason}")
    print("lift needed: the smallest lift per rotor (this vehicle, whatever its lift limit) "
          "from which the claimed time is reachable at all; thrust/weight at take-off")
    return 0
