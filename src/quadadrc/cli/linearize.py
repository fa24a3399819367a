"""`quadadrc linearize`: margins, bandwidth and poles at an operating point, the sampled-data
limit, the stability map."""

from __future__ import annotations

import json
import math
import sys

from ..validation import InputError
from ._common import (
    _add_imports,
    _add_physics,
    _add_sampled,
    _add_tuning,
    _controller_help,
    _number,
    _out,
    _physics,
    _pitch_deg,
    _ranged,
    _vehicle_label,
)


def add_parser(sub) -> None:
    from ..controllers import CONTROLLERS
    from ..model.params import VehicleParams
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
    _add_tuning(lin)
    _add_imports(lin)


def run(a) -> int:
    from ..analysis.linear import OperatingPoint, SampledLimit, analyse, operating_point
    from ..controllers import scaled_tuning
    from ..model.params import VehicleParams
    from ..validation import RANGES

    custom = {"--altitude": a.altitude, "--roll-deg": a.roll_deg, "--pitch-deg": a.pitch_deg,
              "--yaw-deg": a.yaw_deg}
    given = [k for k, v in custom.items() if v is not None]
    if a.op == "custom":
        op = OperatingPoint.from_degrees("custom", 6.0 if a.altitude is None else a.altitude,
                                         roll_deg=a.roll_deg or 0.0,
                                         pitch_deg=a.pitch_deg or 0.0,
                                         yaw_deg=a.yaw_deg or 0.0, load_mass=a.load_mass)
    elif given:
        raise InputError(f"{given[0]} needs --op custom (the op {a.op!r} fixes the attitude)")
    else:
        op = operating_point(a.op)
    # The controller keeps its own mass value (tuned for take-off with 3 kg) so that a
    # different true load shows as b/b0 != 1 in the altitude channel.
    vehicle = a.vehicle_params or VehicleParams()
    kw = {"mass": a.controller_mass or vehicle.total_mass}
    if a.load_mass is not None and op.load_mass is None:    # a custom op carries it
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
    res = analyse(a.controller, op, ts=a.ts,
                  discretization=None if a.ts is None else a.discretization,
                  progress=say, **(kw | _physics(a))).as_dict()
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
    from ..analysis.stability_map import boundary_along, stability_map
    from ..outdir import OutputDir
    name = f"stability_map_{a.controller}_{a.kinematics}_{a.allocation}" + (
        f"_{_vehicle_label(a)}" if a.vehicle_params else "")
    out = None
    if a.out is not None:                   # every target checked before the work
        out = OutputDir(a.out, force=a.force)
        for ext in ("png", "json"):             # (the PNG is checked with its SVG)
            out.check(f"{name}.{ext}")
    m = stability_map(a.controller, a.kinematics, a.allocation,
                      limit=math.radians(a.map_limit_deg), n=a.map_points, **kw)
    s = boundary_along(a.controller, a.kinematics, a.allocation, **kw)
    res = m.as_dict() | {"case1_direction_boundary_scale": s}
    if out is not None:
        from ..reports.figures import plot_stability_maps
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
