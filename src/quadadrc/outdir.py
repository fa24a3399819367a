"""Output folders: quadadrc overwrites only files it wrote itself (listed in a manifest), so
nothing a user wrote is overwritten silently."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["OutputDir", "MANIFEST"]

MANIFEST = ".quadadrc-manifest.json"


class OutputDir:
    """A folder quadadrc writes into.

    ``path(rel)`` returns the target path and refuses (``ValueError``) a file that exists but is
    not in the folder's manifest, unless ``force``. ``overwritten`` lists what was replaced.

    Examples
    --------
    >>> import tempfile
    >>> d = OutputDir(tempfile.mkdtemp())
    >>> p = d.path("case1/ladrc.csv"); _ = p.write_text("t\\n")
    >>> OutputDir(d.root).path("case1/ladrc.csv").name
    'ladrc.csv'
    """

    def __init__(self, root: str | Path, force: bool = False):
        self.root = Path(root)
        if self.root.exists() and not self.root.is_dir():
            raise ValueError(f"--out {self.root} exists and is not a folder")
        self.force = force
        mf = self.root / MANIFEST
        self.known: set[str] = set(json.loads(mf.read_text())["files"]) if mf.exists() else set()
        self.written: list[str] = []
        self.overwritten: list[str] = []

    def check(self, rel: str) -> Path:
        """The target path of ``rel``; ``ValueError`` if a file of the user's is there (unless
        ``force``). Records nothing: for checking every target before anything runs."""
        p = self.root / rel
        if p.exists() and rel not in self.known and not self.force:
            raise ValueError(f"{p} exists and was not written by quadadrc; "
                             "pass --force to overwrite it or choose another --out")
        return p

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

    def save_manifest(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        files = sorted(self.known | set(self.written))
        (self.root / MANIFEST).write_text(json.dumps({"generator": "quadadrc", "files": files},
                                                     indent=1))
