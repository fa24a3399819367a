"""Command-line interface: `quadadrc simulate`, `report`, `linearize`, `lyapunov`, `codegen`,
`campaign`, `tune` and `vehicle` (`quadadrc COMMAND --help` for each).

Bad input ends with one line naming the option and the allowed values, exit code 2 and no
traceback. Degrees appear only here and in the report; the library works in radians."""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from .validation import InputError, UserCodeError, one_line

__all__ = ["main", "run", "CliResult"]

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
        from .validation import InputError, parse_number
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
    from .validation import number
    return _arg(option, lambda v: number(option, v, lo, hi, lo_open, unit=unit))


def _ranged(option: str, key: str, degrees: bool = False):
    """An option whose range is the library's (``validation.RANGES[key]``); ``degrees``: the
    range is in radians there and the option takes degrees."""
    from .validation import RANGES, checked, integer, number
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
    from .controllers.base import ALLOCATIONS
    from .model.params import KINEMATICS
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
        from .model.vehicle_file import load_vehicle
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

    from .model.vehicle_file import vehicle_text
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
    from .model.dynamics import PITCH_LIMIT
    from .validation import InputError, number, parse_number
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
    from .sim.cases import CASES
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
    from .model.params import PAYLOADS
    from .sim.wind import WIND_MODELS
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


def _parser() -> argparse.ArgumentParser:
    from .controllers import CHANNELS, CONTROLLERS
    from .model.params import VehicleParams
    from .sim.cases import CASES

    p = _Parser(prog="quadadrc", description="Model, simulate and analyse ADRC controllers of a "
                "load-carrying quadrotor (BP-ALADRC reproduction).")
    from . import __version__
    p.add_argument("--version", action="version", version=f"quadadrc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("simulate", help="simulate a case study")
    s.add_argument("--case", type=_case, default=1,
                   help="case study: " + ", ".join(str(k) for k in CASES) + " (default 1; "
                        "hover: level hover at 6 m from equilibrium, 20 s)")
    s.add_argument("--controller", default="ladrc", metavar="NAME",
                   help=_controller_help(CONTROLLERS, "; or 'all' for the case's comparison "
                                                      "set"))
    s.add_argument("--out", type=_out, required=True, help="output folder")
    s.add_argument("--verify", action="store_true",
                   help="re-integrate with tolerances 100x tighter and record the deviation")
    s.add_argument("--load-mass", type=_number("--load-mass", 0.0, VehicleParams().max_load,
                                               unit="kg"),
                   help="initial load mass [kg] (default 3)")
    s.add_argument("--t-final", type=_ranged("--t-final", "t_final"),
                   help="simulated duration [s] (default: the case's)")
    s.add_argument("--seed", type=_ranged("--seed", "seed"), default=None,
                   help="seed of every random draw: noise and network weights (default 0)")
    s.add_argument("--force", action="store_true", help="overwrite files quadadrc did not write")
    _add_sampled(s, "sampled-data mode: controller sample time [s]")
    s.add_argument("--noise-hold", type=_ranged("--noise-hold", "noise_hold"),
                   help="Case 2: hold time of each noise value [s] (default 0.01)")
    s.add_argument("--method", choices=["adams", "bdf", "dopri"], default="adams",
                   help="integrator: CVODES adams (default) or bdf, or the one-step dopri for "
                        "fast holds and samples (docs/performance.md)")
    s.add_argument("--compiled", action="store_true",
                   help="compile the right-hand side or step to C (cached on disk)")
    _add_physics(s)
    _add_disturbances(s)
    s.add_argument("--json", action="store_true", help="print the metrics as JSON")

    lin = sub.add_parser("linearize", help="linearise at an operating point: margins, bandwidth")
    lin.add_argument("--controller", default="ladrc", metavar="NAME",
                     help=_controller_help(CONTROLLERS))
    lin.add_argument("--op", choices=["hover", "case1-final", "custom"], default="hover",
                     help="operating point; 'custom' takes --altitude, --roll-deg, ...")
    lin.add_argument("--altitude", type=_ranged("--altitude", "altitude"),
                     help="custom op: altitude [m] (default 6)")
    lin.add_argument("--roll-deg", type=_number("--roll-deg", -90.0, 90.0, unit="deg"),
                     help="custom op: roll angle [deg] (default 0)")
    lin.add_argument("--pitch-deg", type=_pitch_deg,
                     help="custom op: pitch angle [deg] (default 0; |pitch| < 85: the Euler "
                          "angles are singular at 90)")
    lin.add_argument("--yaw-deg", type=_number("--yaw-deg", -180.0, 180.0, unit="deg"),
                     help="custom op: yaw angle [deg] (default 0)")
    lin.add_argument("--load-mass", type=_number("--load-mass", 0.0, VehicleParams().max_load,
                                                 unit="kg"),
                     help="true load mass [kg] (default 3); the controller keeps its mass value")
    lin.add_argument("--controller-mass", type=_ranged("--controller-mass", "mass"),
                     help="the controller's mass value [kg] (default: the 8 kg take-off mass)")
    lin.add_argument("--w0", type=_ranged("--w0", "w0"),
                     help="observer bandwidth of every channel [rad/s]")
    lin.add_argument("--wc", type=_ranged("--wc", "wc"),
                     help="controller bandwidth of every channel [rad/s]")
    _add_sampled(lin, "controller sample time [s]: adds the sampled-data analysis")
    lin.add_argument("--motor-tau", type=_ranged("--motor-tau", "motor_tau"),
                     help="rotor lag time constant [s]: its phase enters the margins "
                          "(default 0)")
    lin.add_argument("--sensor-delay", type=_ranged("--sensor-delay", "sensor_delay"),
                     help="measurement delay [s] (second-order Pade) in the loop (default 0)")
    _add_physics(lin)
    lin.add_argument("--map", action="store_true",
                     help="stability map: largest real part of the closed-loop poles over "
                          "held roll and pitch angles (with --map-limit-deg, --map-points)")
    lin.add_argument("--map-limit-deg", type=_ranged("--map-limit-deg", "map_limit", degrees=True),
                     default=60.0,
                     help="map: roll and pitch from -limit to +limit [deg] (default 60)")
    lin.add_argument("--map-points", type=_ranged("--map-points", "map_points"), default=25,
                     help="map: grid points per axis (default 25: 5 deg steps)")
    lin.add_argument("--out", type=_out, default=None,
                     help="map: also write the figure and the JSON into this folder")
    lin.add_argument("--force", action="store_true",
                     help="overwrite files quadadrc did not write (with --out)")
    lin.add_argument("--json", action="store_true", help="print the analysis as JSON")

    ly = sub.add_parser("lyapunov", help="sample the paper's Lyapunov claim (bp-aladrc laws)")
    ly.add_argument("--controller", default="bp-aladrc", metavar="NAME",
                    help="a controller with the adaptive laws of Eq. 46 (the BP-ALADRC "
                         "family); " + _controller_help(CONTROLLERS))
    ly.add_argument("--setting", choices=["exact-observer", "full"], default="exact-observer")
    ly.add_argument("--samples", type=_ranged("--samples", "samples"), default=20000,
                    help="number of samples, a whole number (default 20000; at most "
                         "1e6, about 20 s)")
    ly.add_argument("--seed", type=_ranged("--seed", "seed"), default=0)
    ly.add_argument("--region", choices=["box", "ball"], default="box",
                    help="sampling region around hover (docs/lyapunov.md)")
    ly.add_argument("--region-scale", type=_ranged("--region-scale", "region_scale"),
                    default=1.0, help="multiplies every half-width of the region")
    ly.add_argument("--w0-scale", type=_ranged("--w0-scale", "w0_scale"),
                    default=1.0, help="full setting: observer bandwidths times this factor")
    _add_physics(ly)
    ly.add_argument("--json", action="store_true", help="print the result as JSON")

    cg = sub.add_parser("codegen", help="C code of a controller's discrete-time step")
    cg.add_argument("--controller", default="ladrc", metavar="NAME",
                    help=_controller_help(CONTROLLERS))
    cg.add_argument("--out", type=_out, required=True, help="output folder")
    _add_sampled(cg, "sample time [s] (default 0.001)", 0.001)
    _add_physics(cg, kinematics=False)
    cg.add_argument("--force", action="store_true", help="overwrite files quadadrc did not write")

    cp = sub.add_parser("campaign", help="run a Monte-Carlo / grid campaign from a TOML file")
    cp.add_argument("file", help="campaign TOML (docs/campaigns.md)")
    cp.add_argument("--out", type=_out, required=True,
                    help="output folder (results are appended there)")
    cp.add_argument("--workers", type=_ranged("--workers", "workers"), default=None,
                    help="local processes (default: cores)")
    cp.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://host:port")
    cp.add_argument("--limit", type=_ranged("--limit", "limit"), default=None,
                    help="stop after this many new rows")
    cp.add_argument("--vehicle", default=None, metavar="FILE",
                    help="a vehicle file for every scenario (instead of the campaign file's "
                         "fixed.vehicle)")
    cp.add_argument("--allow-imports", action="store_true",
                    help="run the Python files the campaign file's import = [...] names (they "
                         "are code that runs with your rights: only for a file you trust); "
                         "without it such a file is refused")
    cp.add_argument("--restart", action="store_true",
                    help="the results file holds another specification under this name: "
                         "move it aside (NAME.jsonl.TIMESTAMP) and start over")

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

    for q in (s, lin, ly, cg, cp):
        q.add_argument("--tuning", default=None, metavar="FILE",
                       help="a tuning file from `quadadrc tune --json`: per-channel w0, wc, b0")
    for q in (s, lin, ly, cg, cp, tu):
        q.add_argument("--import", dest="imports", action="append", default=[], metavar="FILE",
                       help="a Python file to load first (its register_controller calls make "
                            "its controllers available by name); may be repeated")

    ve = sub.add_parser("vehicle", help="print a vehicle file: the paper's vehicle (the "
                                        "template to edit) or yours, checked and complete")
    ve.add_argument("--vehicle", default=None, metavar="FILE",
                    help="a vehicle file to check and print with every field (default: the "
                         "paper's vehicle)")

    r = sub.add_parser("report", help="generate the analysis report")
    r.add_argument("--out", type=_out, required=True, help="output folder")
    r.add_argument("--no-verify", action="store_true", help="skip the verification re-runs")
    r.add_argument("--force", action="store_true", help="overwrite files quadadrc did not write")
    r.add_argument("--sections", default=None, metavar="IDS",
                   help="build only these sections, comma-separated (ids: "
                        + ", ".join(_section_ids()) + ")")
    r.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


def _section_ids() -> list[str]:
    # The ids without importing the sections (and CasADi) for --help: kept in step with
    # reports/sections/__init__.py by a test.
    return ["overview", "vehicle", "tuning", "case1", "case2", "case3", "linear",
            "closed-form", "rigid-body", "lyapunov", "campaign", "disturbances", "spec-tuning",
            "robust-tuning",
            "limit-cycles", "claims", "reproducibility"]


def _print_metrics(metrics: dict) -> None:
    from .reports.figures import CHANNEL_LABELS
    print(f"{'channel':<12}{'rise [s]':>10}{'settle [s]':>12}{'overshoot [%]':>15}"
          f"{'ss error':>16}{'IAE':>16}")
    from .model.dynamics import CHANNELS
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


def _comparison_md(case: int, metrics: dict, claims: list, kinematics: str = "paper",
                   allocation: str = "paper", vehicle: str | None = None) -> str:
    from .reports.builder import Table
    from .reports.sections import metrics_table
    verdicts = Table(["the paper says", "measured", "verdict"],
                     [[c.paper, c.measured, c.verdict] for c in claims])
    if vehicle is not None:
        verdicts = Table(["the paper says"], [["its claims are about its own vehicle (Table 1): "
                                               "not graded on this one"]])
    elif not claims:
        verdicts = Table(["the paper says"], [["nothing about this case (not in the paper)"]])
    title = f"Case Study {case}" if isinstance(case, int) else f"The {case} case"
    on = "" if vehicle is None else f"Vehicle file `{vehicle}`. "
    return (f"# {title}: comparison\n\n{on}Kinematics `{kinematics}`, allocation "
            f"`{allocation}`.\n\n{metrics_table(metrics).markdown()}\n\n"
            f"{verdicts.markdown()}\n")


def _cmd_simulate(a) -> int:
    from .analysis.claims import claims_for_case
    from .outdir import OutputDir
    from .sim.api import simulate
    from .sim.cases import get_case, run_folder

    out = OutputDir(a.out, force=a.force)
    kw = {"verify": a.verify, "seed": a.seed, "method": a.method, "compiled": a.compiled}
    kw |= _physics(a)
    folder = run_folder(a.case, a.kinematics, a.allocation, _vehicle_label(a))
    if a.noise_hold is not None:
        if a.case != 2:
            raise InputError(f"--noise-hold applies to Case 2 (the noise case), not Case {a.case}")
        kw["noise_hold"] = a.noise_hold
    if a.ts is not None:
        kw |= {"ts": a.ts, "discretization": a.discretization or "euler"}
    elif a.discretization is not None:
        raise InputError("--discretization applies to the sampled-data mode: give --ts too")
    if a.load_mass is not None:
        kw["load_mass"] = a.load_mass
    if a.t_final is not None:
        kw["t_final"] = a.t_final
    kw |= _disturbances(a)
    if a.tuning is not None:
        kw["tuning"] = a.tuning
    names = list(get_case(a.case).controllers) if a.controller == "all" else [a.controller]
    # Every target is checked before anything is simulated or written.
    targets = [f"{folder}/{n}.{ext}" for n in names for ext in ("csv", "json")]
    targets += [f"{folder}/metrics.json"]
    if a.controller == "all":
        targets += [f"{folder}/comparison.json", f"{folder}/comparison.md"]
    for rel in targets:
        out.check(rel)
    results = {}
    for name in names:
        try:
            results[name] = simulate(case=a.case, controller=name, **kw)
        except InputError as exc:  # library validation, e.g. load larger than allowed
            raise InputError(_option_names(str(exc))) from None
    mine = {}
    for name, res in results.items():
        csv_path = out.path(f"{folder}/{name}.csv")
        out.path(f"{folder}/{name}.json")
        res.save(csv_path)
        mine[name] = res.metrics | {"run": {
            "seed": res.metadata["seed"], "load_mass": res.metadata["vehicle"]["load_mass"],
            "t_final": res.metadata["settings"]["t_final"], "verify": a.verify,
            "kinematics": res.metadata["vehicle"]["kinematics"],
            "allocation": res.metadata["controller"]["allocation"]}}
    # The other controllers' entries of earlier (or concurrent) runs are kept.
    metrics_all = {}

    def merge(old):
        metrics_all.update(old | mine)
        return metrics_all
    mpath = out.update_json(f"{folder}/metrics.json", merge)
    if a.controller == "all":
        metrics = {n: metrics_all[n] for n in names}
        # The paper's claims are about its own vehicle (Table 1): not graded on another one.
        claims = claims_for_case(a.case, results) if a.vehicle_params is None else []
        out.write_text(f"{folder}/comparison.json", json.dumps(
            {"case": a.case, "kinematics": a.kinematics, "allocation": a.allocation,
             "vehicle_file": None if a.vehicle is None else str(Path(a.vehicle).resolve()),
             "metrics": metrics, "claims": [c.as_dict() for c in claims]}, indent=2))
        out.write_text(f"{folder}/comparison.md",
                       _comparison_md(a.case, metrics, claims, a.kinematics, a.allocation,
                                      a.vehicle))
    for name in names:
        if a.json:
            print(json.dumps({name: metrics_all[name]}, indent=2))
        else:
            print(f"-- {name} (case {a.case}; kinematics {a.kinematics}, allocation "
                  f"{a.allocation})")
            _print_metrics(metrics_all[name])
    if not a.json:
        print(f"wrote {len(names)} run(s) and {mpath}" + (
            f", {out.root / f'{folder}/comparison.md'}" if a.controller == "all" else ""))
    for rel in out.overwritten:
        print(f"overwrote {out.root / rel}")
    rc = 0
    for name, res in results.items():
        if not res.ok:
            f = res.metadata.get("failure") or {}
            print(f"quadadrc: {name} {res.status} at t = {f.get('t')} s: "
                  f"{f.get('reason') or f.get('state')}", file=sys.stderr)
            rc = 1
    return rc


def _cmd_linearize(a) -> int:
    from .analysis.linear import OperatingPoint, SampledLimit, analyse, operating_point
    from .controllers import scaled_tuning
    from .model.params import VehicleParams
    from .validation import RANGES

    custom = {"--altitude": a.altitude, "--roll-deg": a.roll_deg, "--pitch-deg": a.pitch_deg,
              "--yaw-deg": a.yaw_deg}
    given = [k for k, v in custom.items() if v is not None]
    if a.op == "custom":
        op = OperatingPoint("custom", 6.0 if a.altitude is None else a.altitude,
                            math.radians(a.roll_deg or 0.0), math.radians(a.pitch_deg or 0.0),
                            math.radians(a.yaw_deg or 0.0), a.load_mass)
    elif given:
        raise InputError(f"{given[0]} needs --op custom (the op {a.op!r} fixes the attitude)")
    else:
        op = operating_point(a.op)
    # The controller keeps its own mass value (tuned for take-off with 3 kg) so that a
    # different true load shows as b/b0 != 1 in the altitude channel.
    vehicle = a.vehicle_params or VehicleParams()
    kw = {"mass": a.controller_mass or vehicle.total_mass}
    if a.load_mass is not None:
        kw["load_mass"] = a.load_mass
    for opt in ("motor_tau", "sensor_delay", "tuning"):
        if getattr(a, opt) is not None:
            kw[opt] = getattr(a, opt)
    if a.tuning is not None and (a.w0 is not None or a.wc is not None):
        raise InputError("--tuning sets w0 and wc: give it or --w0/--wc, not both")
    if a.w0 is not None or a.wc is not None:
        kw |= scaled_tuning(vehicle, w0=a.w0, wc=a.wc)
    if a.map:
        if a.op != "hover" or given or a.ts is not None or a.discretization is not None:
            raise InputError("--map scans held roll and pitch itself: it takes no --op, "
                             "--roll-deg, --pitch-deg, --yaw-deg, --altitude, --ts or "
                             "--discretization")
        if a.force and a.out is None:
            raise InputError("--force applies to --out (the files of the map)")
        return _linearize_map(a, kw | ({"vehicle": a.vehicle} if a.vehicle_params else {}))
    if a.out is not None or a.force:
        raise InputError("--out and --force apply to --map (the figure and JSON of the map)")
    if a.discretization is not None and a.ts is None:
        raise InputError("--discretization applies to the sampled-data analysis: give --ts too")
    a.discretization = a.discretization or "euler"
    def say(line: str) -> None:
        sys.stderr.write(f"linearize: {line} ...\n")
        sys.stderr.flush()
    res = analyse(a.controller, op, ts=a.ts, discretization=a.discretization,
                  progress=say, **(kw | _physics(a)))
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    o = res["op"]
    print(f"{a.controller} at {o['name']}: z {o['z']:g} m, roll {math.degrees(o['phi']):.2f} deg, "
          f"pitch {math.degrees(o['theta']):.2f} deg, yaw {math.degrees(o['psi']):.2f} deg; "
          f"trim residual {res['trim_residual']:.2e}")
    lead = max(res["closed_loop_poles"], key=lambda p: (p[0], abs(p[1])))
    print(f"kinematics {res['kinematics']}, allocation {res['allocation']}: whole loop "
          f"{'stable' if res['stable'] else 'UNSTABLE'}, largest real part "
          f"{res['max_real_part']:.4g} 1/s (pole {lead[0]:.4g} {'+-' if lead[1] else '+'} "
          f"{abs(lead[1]):.4g}j rad/s)")
    f = lambda v, p=3: "—" if v is None else f"{v:.{p}g}"  # noqa: E731
    heads = [("b0", 7), ("b", 8), ("GM", 8), ("GM [dB]", 9), ("PM [deg]", 10),
             ("wgc [rad/s]", 13), ("BW [rad/s]", 12), ("Ms", 7), ("disk", 7),
             ("stable b/b0", 18)]
    if a.ts:
        heads += [("PM Ts [deg]", 13), ("GM Ts [dB]", 12), ("max w0 Ts", 11)]
    # Every cell keeps a space before it: a value wider than its column (a gain margin of
    # 3.45e+15) pushes the row on instead of running into its neighbour.
    row = lambda first, cells: first + "".join(  # noqa: E731
        " " + str(v).rjust(w - 1) for v, (_, w) in zip(cells, heads, strict=True))
    print(row(f"{'channel':<8}", [h for h, _ in heads]))
    for ch, c in res["channels"].items():
        band = c["b_ratio_stable_band"]
        cells = [f(c['b0']), f(c['b']), f(c['gain_margin']), f(c['gain_margin_db']),
                 f(c['phase_margin_deg']), f(c['gain_crossover_rad_s']),
                 f(c['bandwidth_rad_s']), f(c['ms']), f(c['disk_margin']),
                 "[" + f(band[0]) + ", " + f(band[1]) + "]" if c.get("loop_stable", True)
                 else "unstable"]
        if a.ts:
            # n/a: no LESO bandwidth to vary, or the search met active parameter states
            search = c.get("max_stable_w0_ts_search")
            lim = "n/a" if search is None else SampledLimit(**(
                search | {"searched": tuple(search["searched"])})).cell(f)
            cells += [f(c['discrete']['phase_margin_deg']), f(c['discrete']['gain_margin_db']),
                      lim]
        print(row(f"{ch:<8}", cells))
    if a.ts:
        print(f"sampled at Ts = {a.ts:g} s ({a.discretization}): spectral radius "
              f"{res['spectral_radius']:.6f}, fixed-point residual "
              f"{res['fixed_point_residual']:.1e}")
        brackets: dict = {}
        for ch, c in res["channels"].items():
            if "max_stable_w0_ts_search" in c:
                lo, hi = c["max_stable_w0_ts_search"]["searched"]
                brackets.setdefault(f"{lo:.3g} to {hi:.3g}", []).append(ch)
        if brackets:
            print(f"max w0 Ts: each channel's w0 varied at its own w0/wc and b0, over the "
                  f"w0 Ts that w0 and wc in [{RANGES['w0'].lo:g}, {RANGES['w0'].hi:g}] rad/s "
                  "reach at this Ts (" + "; ".join(f"{', '.join(chs)}: {b}" for b, chs in
                                                    brackets.items())
                  + "); '> X': stable throughout, no limit within the allowed range; "
                  "'< X': unstable even at the channel's slowest allowed bandwidths (the "
                  "other channels, as tuned, or the plant make the loop unstable at this Ts)")
    return 0


def _linearize_map(a, kw: dict) -> int:
    from .analysis.stability_map import boundary_along, stability_map
    from .outdir import OutputDir
    name = f"stability_map_{a.controller}_{a.kinematics}_{a.allocation}" + (
        f"_{_vehicle_label(a)}" if a.vehicle_params else "")
    out = None
    if a.out is not None:                   # every target checked before the work
        out = OutputDir(a.out, force=a.force)
        for ext in ("png", "json"):
            out.check(f"{name}.{ext}")
    m = stability_map(a.controller, a.kinematics, a.allocation,
                      limit=math.radians(a.map_limit_deg), n=a.map_points, **kw)
    s = boundary_along(a.controller, a.kinematics, a.allocation, **kw)
    res = m.as_dict() | {"case1_direction_boundary_scale": s}
    if out is not None:
        from .reports.figures import plot_stability_maps
        plot_stability_maps({f"{a.controller}, {a.kinematics}, {a.allocation}": m},
                            out.path(f"{name}.png"),
                            f"{a.controller}: largest real part of the closed-loop poles")
        out.write_text(f"{name}.json", json.dumps(res, indent=2))
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    deg = math.degrees
    print(f"{a.controller}, kinematics {a.kinematics}, allocation {a.allocation}: held "
          f"attitudes, roll (columns) and pitch (rows) from {-a.map_limit_deg:g} to "
          f"{a.map_limit_deg:g} deg, yaw 0")
    print("  '.' stable   '#' unstable   ' ' no equilibrium within the rotor limits")
    for i in range(len(m.theta) - 1, -1, -1):
        row = "".join(" " if not m.admissible[i, j] else ("." if m.stable[i, j] else "#")
                      for j in range(len(m.phi)))
        print(f"  {deg(m.theta[i]):6.1f} |{row}|")
    n = len(m.phi)                          # roll axis: first, middle and last column
    ticks = [f"{deg(m.phi[0]):g}", f"{deg(m.phi[n // 2]):g}", f"{deg(m.phi[-1]):g}"]
    axis = [" "] * (n + 12)
    for pos, t in ((0, ticks[0]), (n // 2, ticks[1]), (n - 1, ticks[2])):
        start = max(0, 10 + pos - len(t) // 2)
        axis[start:start + len(t)] = t
    print("".join(axis).rstrip() + "   roll [deg]; pitch [deg] on the left")
    sq = m.stable_square()
    print(f"stable on {100 * m.stable_fraction:.1f} % of {int(m.admissible.sum())} admissible "
          f"attitudes; " + ("stable on the whole grid" if sq is None else
                            f"every attitude with |roll|, |pitch| <= {deg(sq):.1f} deg is stable"))
    print("along the Case-1 direction (45, 35, 55 deg): " + (
        "stable up to the last admissible scale" if s is None else
        f"unstable from {s:.3f} x the Case-1 angles ({45 * s:.1f}, {35 * s:.1f}, "
        f"{55 * s:.1f} deg)"))
    if out is not None:
        print(f"wrote {out.root / (name + '.png')} and {out.root / (name + '.json')}")
    return 0


def _cmd_lyapunov(a) -> int:
    from .analysis.lyapunov import Region, check, quadratic
    tk = {} if a.tuning is None else {"tuning": a.tuning}
    res = check(a.setting, int(a.samples), a.seed, Region(kind=a.region).scaled(a.region_scale),
                w0_scale=a.w0_scale, controller=a.controller, **(_physics(a) | tk))
    res["quadratic"] = {k: v for k, v in quadratic(a.controller, **(_physics(a) | tk)).items()
                        if not k.startswith("_")}
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    w = res["worst"]
    q = res["quadratic"]
    print(f"{res['setting']}: {res['samples']} samples ({res['sampler']}, seed {res['seed']}), "
          f"{res['label']}; kinematics {res['kinematics']}, allocation {res['allocation']}")
    print(f"  V' <= 0 on {100 * res['fraction_vdot_nonpositive']:.2f} % of the samples; "
          f"V' <= -mu sigma^2 - alpha chi^2 (tolerance {res['tolerance']:g}) on "
          f"{100 * res['fraction_claim_holds']:.2f} %")
    print(f"  worst sample: V' = {w['vdot']:.4g}, claim margin {w['claim_margin']:.4g}, "
          f"true mass {w['true_mass']:g} kg; every sample with V <= {res['certified_level']:.4g} "
          "passes")
    print(f"  {res['samples_needed']['N']} samples give a violation probability below "
          f"{res['samples_needed']['eps']:g} at confidence {1 - res['samples_needed']['beta']:g}")
    if not q["exists"]:
        print(f"  quadratic (linearised, adaptive states frozen): none exists, the linearised "
              f"loop is not asymptotically stable (largest real part {q['max_real_part']:.4g} "
              "1/s)")
        return 0
    e = q["roa_largest_error_deg"]
    print("  quadratic (linearised, adaptive states frozen): P > 0 "
          f"(min eig {q['P_min_eig']:.3g}), "
          f"Lyapunov residual {q['lyap_residual_relative']:.1e}; region of attraction on samples: "
          f"x'Px <= {q['roa_level']:.3g}, i.e. an error alone of roll {e['phi']:.1f} deg, pitch "
          f"{e['theta']:.1f} deg, yaw {e['psi']:.1f} deg or altitude {e['z']:.2f} m")
    return 0


def _cmd_codegen(a) -> int:
    from .outdir import OutputDir
    from .sim.codegen import generate
    tk = {} if a.tuning is None else {"tuning": a.tuning}
    info = generate(a.controller, OutputDir(a.out, force=a.force), a.ts,
                    a.discretization or "euler",
                    **(_physics(a) | tk))
    print(f"wrote {len(info['files'])} files to {a.out} ({info['n_states']} controller states, "
          f"{info['n_instructions']} operations per step, allocation {a.allocation}); see "
          f"{a.out}/README.md")
    return 0


def _cmd_campaign(a) -> int:
    from dataclasses import replace as _replace

    from .outdir import OutputDir
    from .sim.campaign import load_campaign, read_rows, run_campaign, summary
    c = load_campaign(a.file, allow_imports=a.allow_imports)
    if a.tuning is not None:
        from .controllers.tuning_file import load_tuning
        load_tuning(a.tuning)                       # checked now, read again by each worker
        c = _replace(c, fixed=c.fixed | {"tuning": str(Path(a.tuning).resolve())})
    if a.vehicle_params is not None:
        if "vehicle" in c.fixed:
            raise InputError("--vehicle and the campaign file's fixed.vehicle both give the "
                             "vehicle; give one")
        c = _replace(c, fixed=c.fixed | {"vehicle": a.vehicle_params})
    out = OutputDir(a.out, force_option=None)
    res_rel, sum_rel = f"{c.name}.jsonl", f"{c.name}_summary.json"
    for rel in (res_rel, sum_rel):
        out.check(rel)
    res_path = out.path(res_rel)
    info = run_campaign(c, res_path, workers=a.workers, scheduler=a.scheduler, limit=a.limit,
                        restart=a.restart)
    if info.get("moved"):
        out.record(Path(info["moved"]).name)
    rows = read_rows(res_path)
    s = summary(rows)
    out.write_text(sum_rel, json.dumps(s, indent=2))
    print(f"campaign {c.name}: {info['scenarios']} scenarios, {info['skipped']} already done, "
          f"{info['ran']} run now; {s['ok']} ok, {len(s['failed'])} failed; rows in {res_path}")
    if info.get("moved"):
        print(f"moved the rows of the earlier specification to {info['moved']}")
    for k in ("z.settling_time", "phi.overshoot"):
        if k in s["metrics"]:
            m = s["metrics"][k]
            print(f"  {k}: mean {m['mean']:.3f}, std {m['std']:.3f}, min {m['min']:.3f}, "
                  f"max {m['max']:.3f} (n = {m['n']})")
    return 0


def _cmd_vehicle(a) -> int:
    from .model.params import VehicleParams
    from .model.vehicle_file import vehicle_text
    v = a.vehicle_params or VehicleParams()
    print(vehicle_text(v), end="")
    hover = [(m, v.hover_lift(m)) for m in (v.total_mass, v.vehicle_mass + v.max_load)]
    print(f"\n# checked: hover needs {hover[0][1]:.4g} N a rotor at take-off "
          f"({hover[0][0]:g} kg) and {hover[1][1]:.4g} N with the largest load "
          f"({hover[1][0]:g} kg), of lift_max = {v.lift_max:g} N (thrust/weight "
          f"{v.lift_max / hover[0][1]:.3g} and {v.lift_max / hover[1][1]:.3g})")
    print("# the controllers' default bandwidths are the paper vehicle's: tune yours with "
          "`quadadrc tune --vehicle FILE`")
    return 0


def _cmd_tune_robust(a) -> int:
    from .analysis.robust_tuning import RobustProblem, grid_search, robust_tune
    from .controllers.tuning_file import TUNING_FORMAT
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


def _cmd_tune(a) -> int:
    from .analysis.spec_tuning import tune_from_specs
    from .model.dynamics import CHANNELS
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


def _cmd_report(a) -> int:
    from .reports.builder import build_report
    ids = None
    if a.sections is not None:
        ids = [x.strip() for x in a.sections.split(",") if x.strip()]
        bad = [x for x in ids if x not in _section_ids()]
        if bad or not ids:
            raise InputError(f"--sections: {(bad or [''])[0]!r} is not a section; allowed: "
                             + ", ".join(_section_ids()))

    def progress(i, n, name, seconds):
        if seconds is None:
            sys.stderr.write(f"report: [{i}/{n}] {name} ...\n")
        else:
            sys.stderr.write(f"report: [{i}/{n}] {name} done in {seconds:.1f} s\n")
        sys.stderr.flush()
    if ids is not None:
        from .reports.sections import with_needs
        for name, missing in with_needs(ids)[1].items():    # said before the work
            sys.stderr.write(f"report: --sections {name} needs {', '.join(missing)} "
                             f"(what {name} collects): building them too\n")
    info = build_report(a.out, force=a.force, verify=not a.no_verify, sections=ids,
                        progress=None if a.quiet else progress)
    print(f"wrote {info['html']} and {info['markdown']} ({len(info['sections'])} sections)")
    if info["overwritten"]:
        print(f"replaced {len(info['overwritten'])} files of an earlier quadadrc run in {a.out}")
    return 0


def _controller_help(names, extra: str = "") -> str:
    return ("a controller: " + ", ".join(sorted(names)) + " (default %(default)s), or one "
            "registered by a file of --import" + extra)


def _check_controller(a) -> None:
    """--controller against the registered names (after --import has loaded its files)."""
    from .controllers import CONTROLLERS
    name = getattr(a, "controller", None)
    if name is None or name in CONTROLLERS or (a.command == "simulate" and name == "all"):
        return
    allowed = sorted(CONTROLLERS) + (["all"] if a.command == "simulate" else [])
    raise InputError(f"--controller = {name!r} is not known; allowed: " + ", ".join(allowed)
                     + ("" if a.imports else " (or a name registered by a file of --import)"))


def _run(argv: list[str]) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:   # argparse: --help, --version (0) and its refusals (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    # The files of --import run only now: after the whole command line parsed, for a
    # command that takes them (never for --help, --version or a refused command line).
    if getattr(args, "imports", None):
        from .sim.campaign import load_imports
        load_imports(args.imports)
    _check_controller(args)
    _resolve_vehicle(args)
    return {"simulate": _cmd_simulate, "report": _cmd_report,
            "linearize": _cmd_linearize, "lyapunov": _cmd_lyapunov,
            "codegen": _cmd_codegen, "campaign": _cmd_campaign,
            "tune": _cmd_tune, "vehicle": _cmd_vehicle}[args.command](args)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status: 0 done, 1 a run that did not finish ("failed",
    "diverged", "singular"), a disk error or an internal error, 2 bad input or an error in
    the user's own code, 130 interrupted."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        return _run(argv)
    except SystemExit as exc:    # after the parse only a user's code calls sys.exit
        sys.stderr.write(f"quadadrc: error in your code: sys.exit({exc.code!r}) was called "
                         "(quadadrc itself never calls it)\n")
        return EXIT_USAGE
    except InputError as exc:
        sys.stderr.write(f"quadadrc: error: {one_line(exc)}\n")
        return EXIT_USAGE
    except UserCodeError as exc:    # the user's own file or class, not quadadrc, not an option
        where = f"file {exc.file}" if exc.file else "code"
        sys.stderr.write(f"quadadrc: error in your {where}: {one_line(exc)}\n")
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        why = one_line(exc) if str(exc) else ""
        sys.stderr.write("quadadrc: interrupted" + (f" ({why})" if why else "") + "\n")
        return 130
    except BrokenPipeError:       # `quadadrc ... | head`: the reader left; nothing to say
        try:
            sys.stdout = open(__import__("os").devnull, "w")
        except OSError:
            pass
        return 0
    except OSError as exc:  # the disk, not the input: full, read-only, removed under us
        where = f": {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"quadadrc: error: {exc.strerror or exc}{where}\n")
        return EXIT_FAILED
    except Exception as exc:  # a bug of quadadrc's: never blamed on an option
        sys.stderr.write(f"quadadrc: internal error: {type(exc).__name__}: {one_line(exc)} "
                         "(a bug in quadadrc, not in your input; please report it with the "
                         "command line)\n")
        return EXIT_FAILED


@dataclass(frozen=True)
class CliResult:
    """What :func:`run` returns: the exit status and what the command wrote (the fields of
    ``subprocess.CompletedProcess`` that a caller reads)."""

    args: list
    returncode: int
    stdout: str
    stderr: str


def run(argv, cwd=None) -> CliResult:
    """Run a ``quadadrc`` command in this process, its output captured: what ``quadadrc
    ARGS`` prints and returns, without a new interpreter's start (about 2.6 s of imports).

    Parameters
    ----------
    argv : list of str
        The command line after ``quadadrc`` (``["linearize", "--json"]``).
    cwd : path, optional
        The folder to run it in (the process's, restored after).

    Returns
    -------
    CliResult

    Examples
    --------
    >>> r = run(["--version"])
    >>> r.returncode, r.stdout.startswith("quadadrc ")
    (0, True)
    """
    import contextlib
    import io
    import os
    argv = [str(a) for a in argv]
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    finally:
        os.chdir(here)
    return CliResult(argv, rc, out.getvalue(), err.getvalue())


if __name__ == "__main__":
    raise SystemExit(main())
