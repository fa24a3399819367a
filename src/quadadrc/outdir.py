"""Output folders and atomic files.

quadadrc overwrites only files it wrote itself (listed in a manifest), so nothing a user
wrote is overwritten silently; every file is written to a temporary name in its own folder,
flushed to disk and renamed into place, so a reader (or a run killed half-way) sees the old
file or the new one, never a part of one. Nothing outside the folder is ever written: a
target that would leave it (``..``, an absolute path, a symbolic link pointing out) is
refused, and so is a manifest that lists one."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path, PurePosixPath

from .validation import InputError

__all__ = ["OutputDir", "MANIFEST", "write_atomic", "atomic_target"]

MANIFEST = ".quadadrc-manifest.json"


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
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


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


class OutputDir:
    """A folder quadadrc writes into.

    ``path(rel)`` returns the target path and refuses (``InputError``) a file that exists but
    is not in the folder's manifest, unless ``force``; ``write_text(rel, s)`` writes it
    atomically. ``overwritten`` lists what was replaced. ``force_option`` is the name of the
    command's option that overrides the refusal (None: the command has none, and the message
    does not offer one).

    Examples
    --------
    >>> import tempfile
    >>> d = OutputDir(tempfile.mkdtemp())
    >>> _ = d.write_text("case1/ladrc.csv", "t\\n")
    >>> OutputDir(d.root).path("case1/ladrc.csv").name
    'ladrc.csv'
    """

    def __init__(self, root: str | Path, force: bool = False,
                 force_option: str | None = "--force", option: str = "--out"):
        if not str(root).strip():
            raise InputError(f"{option} = {str(root)!r} is empty; give a folder")
        self.root = Path(root)
        self.option = option
        if self.root.exists() and not self.root.is_dir():
            raise InputError(f"{option} {self.root} exists and is not a folder")
        probe = self.root
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
            raise InputError(f"{option} {self.root}: {probe} is not a writable folder")
        self.force = force
        self.force_option = force_option
        self.known: set[str] = self._read_manifest()
        self.written: list[str] = []
        self.overwritten: list[str] = []

    def _read_manifest(self) -> set[str]:
        mf = self.root / MANIFEST
        if not mf.exists():
            return set()
        why = None
        try:
            data = json.loads(mf.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            why = f"not readable JSON ({type(exc).__name__})"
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
                             "remove it (quadadrc then treats every file there as yours) or "
                             f"choose another {self.option}")
        return set(files)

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
        target before anything runs."""
        p = self._inside(rel)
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
        """:meth:`check`, then record ``rel`` as quadadrc's in the manifest (saved now)."""
        p = self.check(rel)
        if p.exists():
            self.overwritten.append(rel)
        p.parent.mkdir(parents=True, exist_ok=True)
        if rel not in self.written:
            self.written.append(rel)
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

    def save_manifest(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        files = sorted(self.known | set(self.written))
        write_atomic(self.root / MANIFEST,
                     json.dumps({"generator": "quadadrc", "files": files}, indent=1))
