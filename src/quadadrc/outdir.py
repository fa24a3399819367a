"""Output folders and atomic files.

quadadrc overwrites only files it wrote itself (listed in a manifest), so nothing a user
wrote is overwritten silently; every file is written to a temporary name in its own folder,
flushed to disk and renamed into place, so a reader (or a run killed half-way) sees the old
file or the new one, never a part of one. Nothing outside the folder is ever written: a
target that would leave it (``..``, an absolute path, a symbolic link pointing out) is
refused, and so is a manifest that lists one."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from pathlib import Path, PurePosixPath

from .files import read_json
from .validation import InputError

try:
    import fcntl  # POSIX: file locks; elsewhere none (documented)
except ImportError:
    fcntl = None  # type: ignore[assignment]

__all__ = ["OutputDir", "MANIFEST", "LOCK", "SIBLINGS", "write_atomic", "atomic_target"]

MANIFEST = ".quadadrc-manifest.json"
LOCK = ".quadadrc-lock"                 # flock'ed while the manifest or a shared file changes
MAX_MANIFEST_BYTES = 64 << 20           # a manifest or metrics.json is a few kB


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_target(path: str | Path):
    """A temporary path beside ``path`` to write to; on leaving the block it is flushed and
    renamed onto ``path`` (on an exception it is removed and ``path`` stays as it was).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_target(p) as tmp:
    ...     _ = tmp.write_text("done")
    >>> p.read_text()
    'done'
    """
    path = Path(path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name[:60]}.", suffix=".part",
                                        dir=path.parent)
    except OSError as exc:
        raise _naming(exc, path) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except OSError as exc:          # a full or read-only disk: the message names the file
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise _naming(exc, path) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _naming(exc: OSError, path: Path) -> OSError:
    """``exc`` with the target's path as its file name (a write to a full disk raises
    ENOSPC on a descriptor, naming nothing, or names the hidden temporary)."""
    if exc.filename is not None and Path(exc.filename) == path:
        return exc
    return type(exc)(exc.errno, exc.strerror or str(exc), str(path))


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_target`)."""
    path = Path(path)
    with atomic_target(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def _safe_rel(rel: str) -> bool:
    p = PurePosixPath(rel)
    return bool(rel) and not p.is_absolute() and ".." not in p.parts and "\\" not in rel


# Files quadadrc writes beside another: every figure (reports.figures) is saved as NAME.png
# and NAME.svg, through the one path it is handed.
SIBLINGS = {".png": (".svg",)}


def _siblings(rel: str) -> list[str]:
    stem, dot, ext = rel.rpartition(".")
    return [stem + s for s in SIBLINGS.get(dot + ext.lower(), ())] if dot else []


class OutputDir:
    """A folder quadadrc writes into.

    ``path(rel)`` returns the target path and refuses (``InputError``) a file that exists but
    is not in the folder's manifest, unless ``force``; ``write_text(rel, s)`` writes it
    atomically. ``overwritten`` lists what was replaced. ``force_option`` is the name of the
    command's option that overrides the refusal (None: the command has none, and the message
    does not offer one). ``option`` is how messages name the folder (``--out`` for the CLI;
    the Python API passes the argument's name, ``out``).

    ``root`` is a folder's path (a ``str`` or ``os.PathLike``); anything else, an empty path,
    a file, a loop of links or a folder that cannot be created (``/proc/x``, a read-only
    parent) is an ``InputError`` naming ``option``. A full disk stays an ``OSError`` naming
    the file.

    Examples
    --------
    >>> import tempfile
    >>> d = OutputDir(tempfile.mkdtemp())
    >>> _ = d.write_text("case1/ladrc.csv", "t\\n")
    >>> OutputDir(d.root).path("case1/ladrc.csv").name
    'ladrc.csv'
    """

    def __init__(self, root: str | os.PathLike[str], force: bool = False,
                 force_option: str | None = "--force", option: str = "--out"):
        fs = os.fspath(root) if isinstance(root, (str, os.PathLike)) else None
        if not isinstance(fs, str):
            raise InputError(f"{option} = {root!r} is not a folder's path; allowed: a str or "
                             "pathlib.Path")
        if not fs.strip():
            raise InputError(f"{option} = {str(root)!r} is empty; give a folder")
        self.root = Path(root)
        self.option = option
        try:
            self.root.resolve()
        except (RuntimeError, OSError):       # Python 3.11 raises RuntimeError on a loop
            raise InputError(f"{option} {self.root} is a loop of symbolic links") from None
        if self.root.exists() and not self.root.is_dir():
            raise InputError(f"{option} {self.root} exists and is not a folder")
        probe = self.root
        while not probe.exists():
            if probe.is_symlink():
                raise InputError(f"{option} {self.root}: {probe} is a symbolic link to "
                                 "nothing (or a loop of them)")
            probe = probe.parent
        if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
            raise InputError(f"{option} {self.root}: {probe} is not a writable folder")
        self.force = force
        self.force_option = force_option
        self.known: set[str] = self._read_manifest()
        self.written: list[str] = []
        self.overwritten: list[str] = []

    def _mkdir(self, folder: Path) -> None:
        """``folder`` (the root or one under it) created if missing; a folder that cannot be
        (``/proc/x``, a read-only or removed parent) is an ``InputError`` naming the option,
        a full disk an ``OSError``."""
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EIO):
                raise
            raise InputError(f"{self.option} {self.root}: the folder {folder} cannot be "
                             f"created ({exc.strerror or exc})") from None

    def _read_manifest(self) -> set[str]:
        mf = self.root / MANIFEST
        if not os.path.lexists(mf):
            return set()
        advice = ("remove it (quadadrc then treats every file there as yours) or choose "
                  f"another {self.option}")
        why = None
        try:
            data = read_json(mf, "the manifest", MAX_MANIFEST_BYTES, root=self.root)
        except InputError as exc:
            raise InputError(f"{self.option} {self.root}: {exc}; {advice}") from None
        else:
            files = data.get("files") if isinstance(data, dict) else None
            if not isinstance(data, dict) or data.get("generator") != "quadadrc":
                why = "not written by quadadrc"
            elif not isinstance(files, list) or not all(isinstance(f, str) for f in files):
                why = "its 'files' is not a list of names"
            elif not all(_safe_rel(f) for f in files):
                bad = next(f for f in files if not _safe_rel(f))
                why = f"it lists {bad!r}, outside the folder"
        if why is not None:
            raise InputError(f"{self.option} {self.root}: the manifest {mf} is damaged ({why}); "
                             + advice)
        assert isinstance(files, list)        # why is None only for a list of names
        return set(files)

    @contextlib.contextmanager
    def locked(self):
        """The folder's lock (``flock`` on a hidden file in it, POSIX): read-modify-write of
        the manifest and of shared files (``metrics.json``) happen under it, so two runs into
        one folder keep what both wrote. Elsewhere it does nothing (documented)."""
        if fcntl is None:                     # not POSIX: no lock
            yield
            return
        self._mkdir(self.root)
        try:
            fd = os.open(self.root / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        except OSError as exc:
            raise InputError(f"{self.option} {self.root}: its lock file {self.root / LOCK} "
                             f"cannot be opened ({exc.strerror}); remove it") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)

    def _inside(self, rel: str) -> Path:
        if not _safe_rel(rel):
            raise InputError(f"{rel!r} is not a path inside {self.option} {self.root}")
        p = self.root / rel
        root = self.root.resolve()
        # The folder that will hold the file, resolved through any link: inside the root.
        parent = p.parent
        while not parent.exists() and parent != self.root:
            parent = parent.parent
        if not (parent.resolve() == root or root in parent.resolve().parents):
            raise InputError(f"{p} would be written outside {self.option} {self.root} "
                             f"(through {parent}, a link out of it)")
        return p

    def check(self, rel: str) -> Path:
        """The target path of ``rel``; ``InputError`` if a file of the user's is there (unless
        ``force``) or the target is not inside the folder. Records nothing: for checking every
        target before anything runs. A figure's ``NAME.png`` is checked with the ``NAME.svg``
        quadadrc writes beside it (:data:`SIBLINGS`)."""
        for extra in _siblings(rel):
            self._check_one(extra)
        return self._check_one(rel)

    def _check_one(self, rel: str) -> Path:
        p = self._inside(rel)
        if (p.exists() or p.is_symlink()) and rel not in self.known and not self.force:
            with self.locked():                # another run may have written it since
                self.known |= self._read_manifest()
        if (p.exists() or p.is_symlink()) and rel not in self.known and not self.force:
            hint = (f"pass {self.force_option} to overwrite it or choose another {self.option}"
                    if self.force_option else f"move it or choose another {self.option}")
            raise InputError(f"{p} exists and was not written by quadadrc; {hint}")
        return p

    def check_tree(self, files=(), folders=()) -> None:
        """:meth:`check` for ``files`` and for every file already under ``folders`` (the
        namespaces a command writes into), before any work."""
        for rel in files:
            self.check(rel)
        for f in folders:
            base = self._inside(f)
            if base.is_dir():
                for q in sorted(base.rglob("*")):
                    if q.is_file() or q.is_symlink():
                        self.check(q.relative_to(self.root).as_posix())

    def path(self, rel: str) -> Path:
        """:meth:`check`, then record ``rel`` as quadadrc's in the manifest (saved now), with
        the siblings written beside it (:data:`SIBLINGS`: a figure's SVG)."""
        p = self.check(rel)
        if p.exists():
            self.overwritten.append(rel)
        self._mkdir(p.parent)
        for r in (rel, *_siblings(rel)):
            if r not in self.written:
                self.written.append(r)
        # Recorded before the file is written: an interrupted or partly refused run leaves a
        # manifest that lets the next run replace what this one wrote.
        self.save_manifest()
        return p

    def record(self, rel: str) -> None:
        """Record ``rel``, a file quadadrc has just written by other means (a results file
        moved aside), as quadadrc's."""
        self._inside(rel)
        if rel not in self.written:
            self.written.append(rel)
        self.save_manifest()

    def write_text(self, rel: str, text: str) -> Path:
        """:meth:`path`, then the file written atomically."""
        return write_atomic(self.path(rel), text)

    def update_json(self, rel: str, update, what: str = "metrics file") -> Path:
        """Read-modify-write of a JSON file that several runs share (``metrics.json``), under
        the folder's lock: ``update(old)`` gets what is there now (``{}`` if nothing) and
        returns the new data. What is there must be a JSON object quadadrc could have written;
        anything else is refused, naming the file."""
        p = self.path(rel)
        with self.locked():
            old = {}
            if os.path.lexists(p):
                old = read_json(p, what, MAX_MANIFEST_BYTES, root=self.root)
                if not isinstance(old, dict):
                    raise InputError(f"{p} is not a JSON object; remove it or choose another "
                                     f"{self.option}")
            write_atomic(p, json.dumps(update(old), indent=2))
        return p

    def save_manifest(self) -> None:
        """Write the manifest: what it lists now (another run may have added to it) and
        what this run knows and wrote, under the folder's lock."""
        self._mkdir(self.root)
        with self.locked():
            self.known |= self._read_manifest()
            files = sorted(self.known | set(self.written))
            write_atomic(self.root / MANIFEST,
                         json.dumps({"generator": "quadadrc", "files": files}, indent=1))
