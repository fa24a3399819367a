"""`quadadrc vehicle`: print a vehicle file, checked and complete."""

from __future__ import annotations


def add_parser(sub) -> None:
    ve = sub.add_parser("vehicle", help="print a vehicle file: the paper's vehicle (the "
                                        "template to edit) or yours, checked and complete")
    ve.add_argument("--vehicle", default=None, metavar="FILE",
                    help="a vehicle file to check and print with every field (default: the "
                         "paper's vehicle)")


def run(a) -> int:
    from ..model.params import VehicleParams
    from ..model.vehicle_file import vehicle_text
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
