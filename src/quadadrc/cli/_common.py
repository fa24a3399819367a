"""What the commands share: the parser class, option types and checks, the physics and
disturbance options, the vehicle file, and the way an error names an option."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..validation import InputError

EXIT_USAGE = 2
EXIT_FAILED = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        sys.stderr.write(f"quadadrc: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def _arg(option: str, check):
    """An argparse type: the token parsed as a number, then ``check(value)`` (a validator of
    quadadrc.validation); its message, minus the library's "NAME = ", follows the option."""
    def parse(text: str):
        from ..validation import InputError, parse_number
        v: float | str
        try:
            v = parse_number(option, text)
        except InputError:
            v = text        # the check refuses it, and says what is allowed
        try:
            return check(v)
        except InputError as exc:  # argparse already names the option: drop "NAME = "
            raise argparse.ArgumentTypeError(str(exc).split(" = ", 1)[-1]) from None
    parse.__name__ = option
    return parse


def _number(option: str, lo=None, hi=None, lo_open=False, unit=""):
    from ..validation import number
    return _arg(option, lambda v: number(option, v, lo, hi, lo_open, unit=unit))


def _ranged(option: str, key: str, degrees: bool = False):
    """An option whose range is the library's (``validation.RANGES[key]``); ``degrees``: the
    range is in radians there and the option takes degrees."""
    from ..validation import RANGES, checked, integer, number
    r = RANGES[key]
    if degrees:
        lo, hi = (None if b is None else math.degrees(b) for b in (r.lo, r.hi))
        return _arg(option, lambda v: number(option, v, lo, hi, r.lo_open, r.hi_open, "deg"))
    if r.whole:
        return _arg(option, lambda v: integer(option, v, r.lo, r.hi))
    return _arg(option, lambda v: checked(option, v, key))


def _out(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("'' is empty; give a folder")
    return text


def _add_sampled(p, ts_help: str, ts_default: float | None = None) -> None:
    p.add_argument("--ts", type=_ranged("--ts", "ts"), default=ts_default,
                   help=ts_help)
    p.add_argument("--discretization", choices=["euler", "zoh"], default=None,
                   help="observer discretisation in the sampled-data mode (default euler)")


def _add_physics(p, kinematics: bool = True) -> None:
    """--vehicle (a user's vehicle file), --kinematics (the plant; default the vehicle's,
    'paper' for the paper's vehicle) and --allocation (the controllers, default 'paper')."""
    from ..controllers.base import ALLOCATIONS
    from ..model.params import KINEMATICS
    p.add_argument("--vehicle", default=None, metavar="FILE",
                   help="a vehicle file (TOML; `quadadrc vehicle` prints the template): the "
                        "masses, inertias, arm, drag and rotor limits of your quadrotor "
                        "(default: the paper's)")
    if kinematics:
        p.add_argument("--kinematics", choices=KINEMATICS, default=None,
                       help="plant: 'paper' (Euler rates as body rates, the reproduction) or "
                            "'rigid-body' (body rates, Z-Y-X kinematics); default the "
                            "vehicle's ('paper' for the paper's vehicle)")
    p.add_argument("--allocation", choices=ALLOCATIONS, default="paper",
                   help="attitude commands to the mixer: 'paper' (as body accelerations) or "
                        "'decoupled' (Euler accelerations mapped through W(eta))")


def _resolve_vehicle(a) -> None:
    """Read --vehicle once (a bad file is one line, exit 2, before any work) and default
    --kinematics to the vehicle's."""
    a.vehicle_params = None
    if getattr(a, "vehicle", None) is not None:
        from ..model.vehicle_file import load_vehicle
        a.vehicle_params = load_vehicle(a.vehicle)
    if hasattr(a, "kinematics") and a.kinematics is None:
        a.kinematics = a.vehicle_params.kinematics if a.vehicle_params else "paper"


def _vehicle_label(a) -> str | None:
    """A folder-name label of --vehicle: its file name (plain characters only) and a hash of
    what it holds, so that two vehicles never share a folder (a/quad.toml and b/quad.toml, or
    one file edited between runs)."""
    if getattr(a, "vehicle_params", None) is None:
        return None
    import hashlib
    import re

    from ..model.vehicle_file import vehicle_text
    stem = re.sub(r"[^A-Za-z0-9_-]+", "_", Path(a.vehicle).stem).strip("_") or "vehicle"
    # A long file name is cut (the hash tells vehicles apart): a folder name has 255 bytes.
    return f"{stem[:40]}-{hashlib.sha256(vehicle_text(a.vehicle_params).encode()).hexdigest()[:8]}"


def _physics(a) -> dict:
    kw = {"allocation": a.allocation}
    if getattr(a, "vehicle_params", None) is not None:
        kw["vehicle"] = a.vehicle       # the path (read again, cheap): results record the file
    if hasattr(a, "kinematics"):
        kw["kinematics"] = a.kinematics
    return kw


def _pitch_deg(text: str) -> float:
    """--pitch-deg: one allowed range, (-85, 85) deg, whatever is wrong with the value."""
    from ..model.dynamics import PITCH_LIMIT
    from ..validation import InputError, number, parse_number
    lim = math.degrees(PITCH_LIMIT)
    note = " (the Euler angles are singular at pitch +-90 deg)"
    try:
        return number("--pitch-deg", parse_number("--pitch-deg", text), -lim, lim,
                      lo_open=True, hi_open=True, unit="deg")
    except InputError as exc:
        msg = str(exc).split(" = ", 1)[-1]
        if "allowed range" not in msg:
            msg += f"; allowed range ({-lim:g}, {lim:g}) deg"
        raise argparse.ArgumentTypeError(msg + note) from None


def _case(text: str):
    """--case: 1, 2, 3 or hover."""
    from ..analysis.studies.cases import CASES
    for k in CASES:
        if text == str(k):
            return k
    raise argparse.ArgumentTypeError(f"{text!r} is not a case; allowed: "
                                     + ", ".join(str(k) for k in CASES))


# Options of the disturbances beyond the paper: option -> (the simulate() override it sets,
# help). Degree options take degrees and set radians; the ranges are the library's.
_DISTURBANCE_OPTIONS = {
    "--wind": ("wind", "wind model (default none; --wind-speed alone means constant)"),
    "--wind-speed": ("wind_speed", "mean wind at 6 m [m/s] (W20 of Dryden; default 5)"),
    "--wind-dir-deg": ("wind_direction", "direction the wind blows towards, from world x "
                                         "[deg] (default 0)"),
    "--gust-amplitude": ("gust_amplitude", "gust: peak of the 1 - cos pulse [m/s] (default 3)"),
    "--gust-start": ("gust_start", "gust: start [s] (default 2)"),
    "--gust-duration": ("gust_duration", "gust: length [s] (default 1)"),
    "--motor-tau": ("motor_tau", "rotor lag time constant [s] (default 0: ideal rotors)"),
    "--lift-noise": ("lift_noise_std", "std of white noise on each rotor lift [N] (default 0)"),
    "--sensor-noise": ("sensor_noise_z", "std of the altitude measurement noise [m] "
                                         "(default 0)"),
    "--sensor-noise-deg": ("sensor_noise_att", "std of the attitude measurement noise [deg] "
                                               "(default 0)"),
    "--sensor-delay": ("sensor_delay", "delay of every measurement [s] (default 0)"),
    "--payload": ("payload", "'suspended': a point mass on a cable besides the rigid load"),
    "--payload-mass": ("payload_mass", "suspended payload mass [kg] (default 1)"),
    "--cable-length": ("cable_length", "cable length [m] (default 1)"),
    "--swing-deg": ("swing_angle", "initial cable angle in the x-z plane [deg] (default 0)"),
    "--hook-z": ("hook_z", "hook along body z from the centre of mass [m] (< 0: below; "
                           "default 0)"),
    "--cut-time": ("cable_cut_time", "the cable is cut at this time [s] (default never)"),
    "--drop-time": ("drop_time", "the whole rigid load is dropped at once at this time [s] "
                                 "(replaces the case's release)"),
}
_DEGREE_OPTIONS = {"--wind-dir-deg", "--swing-deg", "--sensor-noise-deg"}


def _add_disturbances(p) -> None:
    """The disturbances beyond the paper's (docs/model.md): wind, rotors, sensors, payload."""
    from ..model.params import PAYLOADS
    from ..sim.wind import WIND_MODELS
    g = p.add_argument_group("beyond the paper's disturbances (docs/model.md)")
    choices = {"--wind": WIND_MODELS, "--payload": PAYLOADS}
    for opt, (key, text) in _DISTURBANCE_OPTIONS.items():
        if opt in choices:
            g.add_argument(opt, choices=choices[opt], default=None, help=text)
        elif opt == "--lift-noise":      # its range depends on lift_max (checked again there)
            g.add_argument(opt, type=_number(opt, 0.0, 1e3, unit="N"), help=text)
        else:
            g.add_argument(opt, type=_ranged(opt, key, degrees=opt in _DEGREE_OPTIONS),
                           help=text)


def _disturbances(a) -> dict:
    """The simulate() overrides of the disturbance options given (degrees to radians)."""
    kw = {}
    for opt, (key, _) in _DISTURBANCE_OPTIONS.items():
        v = getattr(a, opt[2:].replace("-", "_"), None)
        if v is not None:
            kw[key] = math.radians(v) if opt in _DEGREE_OPTIONS else v
    return kw           # what needs what (--payload-mass, --payload suspended) is the API's


def _option_names(msg: str) -> str:
    """A library message with its override names as the CLI's options."""
    names = {"load_mass": "--load-mass", "t_final": "--t-final", "ts": "--ts",
             "noise_hold": "--noise-hold", "dt_out": "the output step"}
    names |= {k: o for o, (k, _) in _DISTURBANCE_OPTIONS.items()  # choices are argparse's
              if o not in _DEGREE_OPTIONS and o not in ("--wind", "--payload")}
    import re
    return re.sub(r"(?<![\w-])(" + "|".join(sorted(names, key=len, reverse=True)) + r")\b",
                  lambda m: names[m.group(1)], msg)




def _add_tuning(p) -> None:
    p.add_argument("--tuning", default=None, metavar="FILE",
                   help="a tuning file from `quadadrc tune --json`: per-channel w0, wc, b0")


def _add_imports(p) -> None:
    p.add_argument("--import", dest="imports", action="append", default=[], metavar="FILE",
                   help="a Python file to load first (its register_controller calls make "
                        "its controllers available by name); may be repeated")


def _section_ids() -> list[str]:
    # The ids without importing the sections (and CasADi) for --help: kept in step with
    # reports/sections/__init__.py by a test.
    return ["overview", "vehicle", "tuning", "physics", "calibration", "case1", "case2",
            "case3", "linear",
            "closed-form", "rigid-body", "lyapunov", "campaign", "disturbances", "spec-tuning",
            "robust-tuning",
            "limit-cycles", "claims", "reproducibility"]


def _print_metrics(metrics: dict) -> None:
    from ..reports.figures import CHANNEL_LABELS
    print(f"{'channel':<12}{'rise [s]':>10}{'settle [s]':>12}{'overshoot [%]':>15}"
          f"{'ss error':>16}{'IAE':>16}")
    from ..model.dynamics import CHANNELS
    for ch in CHANNELS:
        m = metrics[ch]
        name, unit, k = CHANNEL_LABELS[ch]
        f = lambda v: "—" if v is None else f"{v:.3f}"  # noqa: E731
        print(f"{name:<12}{f(m['rise_time']):>10}{f(m['settling_time']):>12}"
              f"{m['overshoot']:>15.3f}{m['steady_state_error'] * k:>12.2e} {unit:<3}"
              f"{m['iae'] * k:>12.4f} {unit} s")
    print(f"control energy {metrics['control_energy']:.1f} N^2 s; status {metrics['status']}")
    if "verification_deviation" in metrics:
        print(f"verification: max scaled deviation {metrics['verification_deviation']:.2e}")



def _controller_help(names, extra: str = "") -> str:
    return ("a controller: " + ", ".join(sorted(names)) + " (default %(default)s), or one "
            "registered by a file of --import" + extra)


def _check_controller(a) -> None:
    """--controller against the registered names (after --import has loaded its files)."""
    from ..controllers import CONTROLLERS
    name = getattr(a, "controller", None)
    if name is None or name in CONTROLLERS or (a.command == "simulate" and name == "all"):
        return
    allowed = sorted(CONTROLLERS) + (["all"] if a.command == "simulate" else [])
    raise InputError(f"--controller = {name!r} is not known; allowed: " + ", ".join(allowed)
                     + ("" if a.imports else " (or a name registered by a file of --import)"))
