"""Compiled right-hand sides for CVODES: the closed-loop ODE (and the derivatives CVODES asks for
at init) generated as C by CasADi, compiled once with the system C compiler and cached on disk
under a hash of the generated source, so a later run with the same model and controller
parameters loads the library in milliseconds."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

__all__ = ["cache_dir", "compiled_dae", "compiled_function"]

FLAGS = ("-O2", "-fPIC", "-shared", "-fno-semantic-interposition")


def cache_dir() -> Path:
    """``$QUADADRC_CACHE`` or ``~/.cache/quadadrc``."""
    return Path(os.environ.get("QUADADRC_CACHE", Path.home() / ".cache" / "quadadrc"))


def compiled_dae(dae: dict, name: str = "qa_dae", jacobian: bool = False) -> ca.Function:
    """A DAE Function (``ca.dyn_in()`` -> ``ca.dyn_out()``) for ``ca.integrator``, loaded
    from a compiled library (built on the first call, then taken from the cache).

    CVODES' set-up asks for forward derivatives; the Jacobian is only needed by BDF's Newton
    iteration (``jacobian=True``). For bp-aladrc the Jacobian is 90 % of the source and
    25 of the 27 s of a cold compile.
    """
    x, p, t = dae["x"], dae.get("p", ca.SX(0, 1)), dae.get("t", ca.SX.sym("t"))
    z, u = ca.SX.sym("z", 0), ca.SX.sym("u", 0)
    empty = ca.SX(0, 1)
    f = ca.Function(name, [t, x, z, p, u], [dae["ode"], empty, dae.get("quad", empty), empty],
                    ca.dyn_in(), ca.dyn_out())
    return _load(f, (f, f.forward(1)) + ((f.jacobian(),) if jacobian else ()))


def compiled_function(f: ca.Function) -> ca.Function:
    """``f`` (SX or MX, including maps and conditionals) loaded from a compiled library with
    the same name and signature; built on the first call, then taken from the cache."""
    return _load(f, (f,))


def _load(f: ca.Function, functions) -> ca.Function:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise ValueError("compiled = True needs a C compiler (cc or gcc) on the PATH")
    name = f.name()
    cg = ca.CodeGenerator(f"{name}.c")
    for g in functions:
        cg.add(g)
    src = cg.dump()
    key = hashlib.sha1((src + " ".join(FLAGS) + ca.__version__).encode()).hexdigest()[:20]
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    lib = d / f"{name}_{key}.so"
    if not lib.exists():
        with tempfile.TemporaryDirectory(dir=d) as tmp:
            c_file = Path(tmp) / f"{name}.c"
            c_file.write_text(src)
            out = Path(tmp) / lib.name
            subprocess.run([cc, *FLAGS, "-o", str(out), str(c_file)], check=True)
            os.replace(out, lib)            # atomic: parallel runs never see half a library
    return ca.external(name, str(lib))
