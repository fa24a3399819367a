"""`quadadrc lyapunov`: the paper's Lyapunov claim sampled."""

from __future__ import annotations

import json

from ._common import (
    _add_imports,
    _add_physics,
    _add_tuning,
    _controller_help,
    _physics,
    _ranged,
)


def add_parser(sub) -> None:
    from ..controllers import CONTROLLERS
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
    _add_tuning(ly)
    _add_imports(ly)


def run(a) -> int:
    from ..analysis.lyapunov import Region, check, quadratic
    tk = {} if a.tuning is None else {"tuning": a.tuning}
    res = check(a.setting, int(a.samples), a.seed, Region(kind=a.region).scaled(a.region_scale),
                w0_scale=a.w0_scale, controller=a.controller, **(_physics(a) | tk))
    q = quadratic(a.controller, **(_physics(a) | tk))
    if a.json:
        print(json.dumps(res.as_dict() | {"quadratic": q.as_dict()}, indent=2))
        return 0
    w, n = res.worst, res.samples_needed
    print(f"{res.setting}: {res.samples} samples ({res.sampler}, seed {res.seed}), "
          f"{res.label}; kinematics {res.kinematics}, allocation {res.allocation}")
    print(f"  V' <= 0 on {100 * res.fraction_vdot_nonpositive:.2f} % of the samples; "
          f"V' <= -mu sigma^2 - alpha chi^2 (tolerance {res.tolerance:g}) on "
          f"{100 * res.fraction_claim_holds:.2f} %")
    print(f"  worst sample: V' = {w.vdot:.4g}, claim margin {w.claim_margin:.4g}, "
          f"true mass {w.true_mass:g} kg; every sample with V <= {res.certified_level:.4g} "
          "passes")
    print(f"  {n.N} samples give a violation probability below "
          f"{n.eps:g} at confidence {1 - n.beta:g}")
    if not q.exists:
        print(f"  quadratic (linearised, adaptive states frozen): none exists, the linearised "
              f"loop is not asymptotically stable (largest real part {q.max_real_part:.4g} "
              "1/s)")
        return 0
    e = q.roa_largest_error_deg
    assert e is not None                    # there whenever P exists
    print("  quadratic (linearised, adaptive states frozen): P > 0 "
          f"(min eig {q.P_min_eig:.3g}), "
          f"Lyapunov residual {q.lyap_residual_relative:.1e}; region of attraction on samples: "
          f"x'Px <= {q.roa_level:.3g}, i.e. an error alone of roll {e['phi']:.1f} deg, pitch "
          f"{e['theta']:.1f} deg, yaw {e['psi']:.1f} deg or altitude {e['z']:.2f} m")
    return 0
