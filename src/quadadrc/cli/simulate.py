"""`quadadrc simulate`: a case study with one controller or all of the case's, its files and
the comparison."""

from __future__ import annotations

import json
import sys

from ..validation import InputError
from ._common import (
    _add_disturbances,
    _add_imports,
    _add_physics,
    _add_sampled,
    _add_tuning,
    _case,
    _controller_help,
    _disturbances,
    _number,
    _option_names,
    _out,
    _physics,
    _print_metrics,
    _ranged,
    _vehicle_label,
)


def add_parser(sub) -> None:
    from ..analysis.studies.cases import CASES
    from ..controllers import CONTROLLERS
    from ..model.params import VehicleParams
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
    _add_tuning(s)
    _add_imports(s)


def run(a) -> int:
    from ..analysis.studies.cases import get_case, run_folder
    from ..analysis.studies.comparison import compare, run_info
    from ..outdir import OutputDir
    from ..reports.sections import comparison_markdown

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
    try:
        comp = compare(a.case, names, **kw)
    except InputError as exc:  # library validation, e.g. load larger than allowed
        raise InputError(_option_names(str(exc))) from None
    results = comp.results
    mine = {}
    for name, res in results.items():
        csv_path = out.path(f"{folder}/{name}.csv")
        out.path(f"{folder}/{name}.json")
        res.save(csv_path)
        mine[name] = res.metrics | {"run": run_info(res)}
    # The other controllers' entries of earlier (or concurrent) runs are kept.
    metrics_all = {}

    def merge(old):
        metrics_all.update(old | mine)
        return metrics_all
    mpath = out.update_json(f"{folder}/metrics.json", merge)
    if a.controller == "all":
        out.write_text(f"{folder}/comparison.json", json.dumps(comp.as_dict(), indent=2))
        out.write_text(f"{folder}/comparison.md", comparison_markdown(comp))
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
