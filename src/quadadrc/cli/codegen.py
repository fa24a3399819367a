"""`quadadrc codegen`: the C code of a controller's discrete-time step."""

from __future__ import annotations

from ._common import (
    _add_imports,
    _add_physics,
    _add_sampled,
    _add_tuning,
    _controller_help,
    _out,
    _physics,
)


def add_parser(sub) -> None:
    from ..controllers import CONTROLLERS
    cg = sub.add_parser("codegen", help="C code of a controller's discrete-time step")
    cg.add_argument("--controller", default="ladrc", metavar="NAME",
                    help=_controller_help(CONTROLLERS))
    cg.add_argument("--out", type=_out, required=True, help="output folder")
    _add_sampled(cg, "sample time [s] (default 0.001)", 0.001)
    _add_physics(cg, kinematics=False)
    cg.add_argument("--force", action="store_true", help="overwrite files quadadrc did not write")
    _add_tuning(cg)
    _add_imports(cg)


def run(a) -> int:
    from ..outdir import OutputDir
    from ..sim.codegen import generate
    tk = {} if a.tuning is None else {"tuning": a.tuning}
    info = generate(a.controller, OutputDir(a.out, force=a.force), a.ts,
                    a.discretization or "euler",
                    **(_physics(a) | tk))
    print(f"wrote {len(info['files'])} files to {a.out} ({info['n_states']} controller states, "
          f"{info['n_instructions']} operations per step, allocation {a.allocation}); see "
          f"{a.out}/README.md")
    return 0
