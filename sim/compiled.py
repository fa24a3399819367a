"""Compiled right-hand sides for CVODES: the closed-loop ODE (and the derivatives CVODES asks for
at init) generated as C by CasADi, compiled once with the system C compiler and cached on disk
under a hash of the generated source (one library per structure: the numbers are its
inputs), so a later run of the same structure loads the library in milliseconds.

The cache is a private folder (0700; one others can write to is refused), and a library is
loaded only if its SHA-256 is the one recorded when quadadrc built it: a truncated, replaced
or planted file is rebuilt, never loaded."""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import stat
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from ..files import open_regular, read_json
from ..outdir import write_atomic
from ..validation import InputError

__all__ = ["cache_dir", "private_cache_dir", "compiled_dae", "compiled_function",
           "build_library", "c_compiler", "native_flags", "cpu_signature"]

FLAGS = ("-O2", "-fPIC", "-shared", "-fno-semantic-interposition")


def cache_dir() -> Path:
    """``$QUADADRC_CACHE`` or ``~/.cache/quadadrc``; an empty ``QUADADRC_CACHE`` is refused
    (it would put libraries in, and load them from, the current folder)."""
    env = os.environ.get("QUADADRC_CACHE")
    if env is None:
        return Path.home() / ".cache" / "quadadrc"
    if not env.strip():
        raise InputError("QUADADRC_CACHE is set but empty; set it to a private folder (or "
                         "unset it for ~/.cache/quadadrc)")
    return Path(env)


def private_cache_dir() -> Path:
    """:func:`cache_dir`, created 0700 if missing; refused (``InputError``) if it is not a
    folder of this user's that only this user can write: quadadrc loads machine code from
    it, so whoever can write there could run code inside quadadrc."""
    d = cache_dir()
    if not d.exists():
        d.mkdir(mode=0o700, parents=True, exist_ok=True)
        os.chmod(d, 0o700)
    st = os.stat(d)
    why = None
    if not stat.S_ISDIR(st.st_mode):
        why = "it is not a folder"
    elif hasattr(os, "getuid") and st.st_uid != os.getuid():
        why = f"it belongs to user id {st.st_uid}, not to you"
    elif st.st_mode & 0o022:
        why = f"others can write to it (mode {stat.S_IMODE(st.st_mode):04o})"
    if why:
        raise InputError(f"the compiled cache {d} cannot be trusted: {why}; quadadrc loads "
                         f"code from it (chmod 700 {d}, or set QUADADRC_CACHE to a private "
                         "folder)")
    return d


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


@functools.lru_cache(maxsize=1)
def c_compiler() -> str | None:
    """The system C compiler (``cc`` or ``gcc`` on the PATH), or None (looked up once a
    process: a PATH search costs about 0.2 ms, a compiled run less than a millisecond)."""
    return shutil.which("cc") or shutil.which("gcc")


@functools.lru_cache(maxsize=1)
def cpu_signature() -> str | None:
    """What ``-march=native`` compiles for, as a hash (Linux: the CPU's model and flags), so
    that a cache shared by machines of other CPUs (a home folder on a cluster) never hands
    one code for another's instructions; None where it cannot be read (then no
    ``-march=native``)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as fh:
            info = fh.read(1 << 20)
    except OSError:
        return None
    keep = [ln for ln in info.splitlines() if ln.startswith(("model name", "flags"))][:2]
    return hashlib.sha1("\n".join(keep).encode()).hexdigest()[:12] if keep else None


def native_flags() -> tuple:
    """The flags for code that only this machine runs: ``-O3 -march=native`` (measured: the
    whole-run integrators 10-20 % faster; ``-fopenmp-simd`` lets the integrator's marked loops
    vectorise, no OpenMP runtime), keyed by :func:`cpu_signature`; nothing more
    where the CPU cannot be identified. ``-ffp-contract=off`` always: with fused
    multiply-adds the compiler may round one expression differently in two functions (the
    signals and the metrics' subset of them differed in the last bit), and results would
    depend on the CPU."""
    sig = cpu_signature()
    base = ("-ffp-contract=off",)
    return base if sig is None else base + ("-O3", "-march=native", "-fopenmp-simd",
                                            f"-DQA_CPU_{sig}")


def build_library(name: str, src: str, flags: tuple = ()) -> Path:
    """The shared library of C source ``src``, compiled once and cached under a hash of the
    source (and the flags, ``flags`` added to ``FLAGS``, and CasADi's version); its recorded
    SHA-256 is checked before it is handed out, a file that fails the check is rebuilt."""
    cc = c_compiler()
    if cc is None:
        raise InputError("compiled = True needs a C compiler (cc or gcc) on the PATH")
    all_flags = FLAGS + tuple(flags)
    # casadi's stubs leave out __version__ (set by its __init__.py at import)
    version = ca.__version__  # type: ignore[attr-defined]
    key = hashlib.sha1((src + " ".join(all_flags) + version).encode()).hexdigest()[:20]
    d = private_cache_dir()
    lib = d / f"{name}_{key}.so"
    if not _verified(lib, key):
        _build(cc, src, name, key, lib, all_flags)
    return lib


def _load(f: ca.Function, functions) -> ca.Function:
    name = f.name()
    cg = ca.CodeGenerator(f"{name}.c")
    for g in functions:
        cg.add(g)
    return ca.external(name, str(build_library(name, cg.dump())))


def _sidecar(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


MAX_LIBRARY_BYTES = 1 << 30       # a compiled closed loop is a few MB


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open_regular(path, "compiled library", root=path.parent) as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _verified(lib: Path, key: str) -> bool:
    """Whether ``lib`` is the library quadadrc built for ``key``: its SHA-256 is the one
    recorded when it was built (a truncated, replaced or planted file is not, and neither is
    one without a record, nor a link, FIFO or device in either place)."""
    try:
        rec = read_json(_sidecar(lib), "library record", 4096, root=lib.parent)
        if os.path.getsize(lib) > MAX_LIBRARY_BYTES:
            return False
        return (isinstance(rec, dict) and rec.get("key") == key
                and rec.get("sha256") == _sha256(lib))
    except (OSError, InputError):
        return False


def _build(cc: str, src: str, name: str, key: str, lib: Path, flags: tuple = FLAGS) -> None:
    """Compile under a temporary name, record its SHA-256, rename it into place."""
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        c_file = Path(tmp) / f"{name}.c"
        c_file.write_text(src)
        out = Path(tmp) / lib.name
        subprocess.run([cc, *flags, "-o", str(out), str(c_file), "-lm"], check=True)
        digest = _sha256(out)
        os.replace(out, lib)            # atomic: parallel runs never see half a library
    # Written after the library: a reader between the two sees a mismatch and rebuilds.
    write_atomic(_sidecar(lib), json.dumps({"key": key, "sha256": digest}))
