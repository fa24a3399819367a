"""``make docs``: the Sphinx site in ``out/docs/``, built offline, warnings as errors.

1. MathJax (the npm package ``mathjax``, version :data:`MATHJAX_VERSION`) is fetched once
   from the npm registry, its sha512 checked against the registry's ``dist.integrity`` for
   that version (:data:`MATHJAX_INTEGRITY`, copied here once), and kept in a cache
   (``$XDG_CACHE_HOME/quadadrc-docs`` if set, else ``share/quadadrc-docs`` in the running
   Python's prefix, that is ``.venv/share/quadadrc-docs``): a second build needs no network.
   Only ``es5/tex-svg-full.js`` (TeX input and SVG output in one file: no web fonts, nothing
   loaded later) and the licence are extracted, into ``build/docs/static/mathjax/``, which
   ``docs/conf.py`` adds to ``html_static_path`` and names in ``mathjax_path``. A Debian
   ``/usr/share/javascript/mathjax`` (libjs-mathjax) is not needed.
2. The sources (``docs/`` but for ``conf.py``, ``_static`` and ``_templates``) are mirrored
   into ``build/docs/src/``, and Sphinx builds from there with the configuration of
   ``docs/`` (``-c docs``): what the build generates (autosummary's API pages,
   sphinx-gallery's ``auto_examples`` with the examples' outputs) stays out of the source
   tree. Between builds it is kept, so a second build redoes only what changed (an example
   runs again when its file changed); ``--fresh`` starts from nothing.
3. ``sphinx-build -W --keep-going -b html`` into ``out/docs/`` (``--out DIR`` elsewhere).
4. ``tools/check_offline.py`` over the site: any remote script, stylesheet, font, image or
   frame fails the build.

Arguments after ``--`` go to sphinx-build (``python tools/build_docs.py -- -D plot_gallery=0``
builds the gallery's pages without running the examples). Exit status: the first failure's.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
BUILD = ROOT / "build" / "docs"
SRC = BUILD / "src"                   # the staged sources (and what the build generates)
DOCTREES = BUILD / "doctrees"
STATIC = BUILD / "static"             # extra static files: MathJax
OUT = ROOT / "out" / "docs"

MATHJAX_VERSION = "3.2.2"
MATHJAX_URL = f"https://registry.npmjs.org/mathjax/-/mathjax-{MATHJAX_VERSION}.tgz"
# The registry's dist.integrity of mathjax 3.2.2 (https://registry.npmjs.org/mathjax/3.2.2).
MATHJAX_INTEGRITY = ("sha512-Bt+SSVU8eBG27zChVewOicYs7Xsdt40qm4+UpHyX7k0/O9NliPc+x77k1/FEsPsjKPZG"
                     "JvtRZM1vO+geW0OhGw==")
# What the site needs of the package: the combined TeX-to-SVG component, and its licence.
MATHJAX_FILES = {"package/es5/tex-svg-full.js": "tex-svg-full.js",
                 "package/LICENSE": "LICENSE"}
MATHJAX_PATH = "mathjax/tex-svg-full.js"       # relative to the site's _static/


# The gallery's reading order: from a first run to one's own controller, vehicle and C code
# (sphinx-gallery's default would order by lines of code). A new example goes last until it
# is listed here.
GALLERY_ORDER = ("plot_case_study.py", "plot_linear_margins.py", "custom_controller.py",
                 "plot_campaign.py", "plot_tuning.py", "plot_rigid_body.py", "plot_lyapunov.py",
                 "plot_disturbances.py", "plot_codegen.py", "custom_vehicle.py")


def gallery_order(filename: str) -> tuple:
    """sphinx-gallery's ``within_subsection_order`` key: ``GALLERY_ORDER``, then by name."""
    name = Path(filename).name
    return (GALLERY_ORDER.index(name) if name in GALLERY_ORDER else len(GALLERY_ORDER), name)


def cache_dir() -> Path:
    """Where the MathJax tarball is kept between builds."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg) / "quadadrc-docs"
    return Path(sys.prefix) / "share" / "quadadrc-docs"


def _integrity(data: bytes) -> str:
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode("ascii")


def mathjax_tarball(*, quiet: bool = False) -> bytes:
    """The verified npm tarball of MathJax, from the cache or (once) from the registry."""
    path = cache_dir() / f"mathjax-{MATHJAX_VERSION}.tgz"
    if path.is_file():
        data = path.read_bytes()
        if _integrity(data) == MATHJAX_INTEGRITY:
            return data
        path.unlink()                               # damaged: fetch it again
    if not quiet:
        print(f"docs: fetching {MATHJAX_URL}", file=sys.stderr)
    with urllib.request.urlopen(MATHJAX_URL, timeout=120) as response:
        data = response.read()
    got = _integrity(data)
    if got != MATHJAX_INTEGRITY:
        raise RuntimeError(f"{MATHJAX_URL}: integrity {got} is not the registry's "
                           f"{MATHJAX_INTEGRITY}; not using it")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".part")
    tmp.write_bytes(data)
    tmp.replace(path)
    return data


def ensure_mathjax(static: Path = STATIC, *, quiet: bool = False) -> Path:
    """``static/mathjax/`` holding what :data:`MATHJAX_FILES` names, for ``html_static_path``.

    Extracted again only if a file is missing or the version changed (a stamp file says
    which version is there).
    """
    dest = static / "mathjax"
    stamp = dest / ".version"
    if (stamp.is_file() and stamp.read_text() == MATHJAX_VERSION
            and all((dest / name).is_file() for name in MATHJAX_FILES.values())):
        return static
    data = mathjax_tarball(quiet=quiet)
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        for member, name in MATHJAX_FILES.items():
            f = tar.extractfile(member)
            if f is None:
                raise RuntimeError(f"mathjax {MATHJAX_VERSION}: {member} is not a file")
            (dest / name).write_bytes(f.read())
    # Sphinx copies every file of html_static_path; the stamp is hidden from it by the
    # leading dot (html_static_path skips dotfiles).
    stamp.write_text(MATHJAX_VERSION)
    return static


# In docs/ but not sources (the configuration's own folders), and what the build generates.
_NOT_STAGED = {"conf.py", "_static", "_templates", "__pycache__", "_build"}
_GENERATED = {"generated", "auto_examples", "sg_execution_times.rst"}


def stage_sources(docs: Path = DOCS, src: Path = SRC) -> None:
    """Mirror the documents of ``docs/`` (and any files they include) into ``src``: unchanged
    files keep their time, so Sphinx rebuilds only what changed; what the build generated in
    ``src`` is left alone."""
    wanted = {}
    for p in sorted(docs.rglob("*")):
        rel = p.relative_to(docs)
        if p.is_file() and not ({rel.parts[0]} & (_NOT_STAGED | _GENERATED)) \
                and "__pycache__" not in rel.parts:
            wanted[rel] = p
    src.mkdir(parents=True, exist_ok=True)
    for p in sorted(src.rglob("*"), reverse=True):       # files before their folders
        rel = p.relative_to(src)
        if rel.parts[0] in _GENERATED:
            continue
        if p.is_file() and rel not in wanted:
            p.unlink()
        elif p.is_dir() and not any(p.iterdir()):
            p.rmdir()
    for rel, a in wanted.items():
        b = src / rel
        if not b.is_file() or a.stat().st_mtime != b.stat().st_mtime or \
                a.read_bytes() != b.read_bytes():
            b.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(a, b)


def _prune_stubs(src: Path = SRC, docs: Path = DOCS) -> None:
    """Remove the API pages of names no longer listed in docs/*.rst (autosummary writes the
    listed ones again and leaves the others, outside every toctree: a warning, so an
    error)."""
    gen = src / "generated"
    if not gen.is_dir():
        return
    listed = set()
    for p in docs.glob("*.rst"):
        listed |= set(re.findall(r"^ {3}~?(quadadrc(?:\.\w+)*)\s*$", p.read_text(), re.M))
    for stub in gen.glob("*.rst"):
        if stub.stem not in listed:
            stub.unlink()


def _examples_changed(src: Path) -> None:
    """Forget the gallery's generated pages when the set of examples changed: pages of a
    removed example would be left outside every toctree (a warning, so an error)."""
    names = sorted(p.name for p in (ROOT / "examples").glob("*") if p.is_file())
    stamp = BUILD / "examples.json"
    now = json.dumps(names)
    if stamp.is_file() and stamp.read_text() != now:
        for d in (src / "auto_examples", DOCTREES):
            shutil.rmtree(d, ignore_errors=True)
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(now)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=OUT, help="the site's folder (out/docs)")
    ap.add_argument("--fresh", action="store_true",
                    help="forget the previous build (generated pages, executed examples)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    if args.fresh:
        shutil.rmtree(BUILD, ignore_errors=True)
        if (args.out / ".buildinfo").is_file():        # a site Sphinx built, nothing else
            shutil.rmtree(args.out)
    ensure_mathjax()
    stage_sources()
    _prune_stubs()
    _examples_changed(SRC)
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
           "-c", str(DOCS), "-d", str(DOCTREES), *extra, str(SRC), str(args.out)]
    print("docs: " + " ".join(cmd[2:]), file=sys.stderr)
    env = dict(os.environ, MPLBACKEND="agg")
    rc = subprocess.call(cmd, cwd=ROOT, env=env)
    t1 = time.perf_counter()
    if rc:
        print(f"docs: sphinx-build failed (exit {rc}) after {t1 - t0:.0f} s", file=sys.stderr)
        return rc
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from check_offline import check_site, format_findings

    findings = check_site(args.out)
    if findings:
        print(format_findings(findings), file=sys.stderr)
        print(f"docs: {len(findings)} remote reference(s) in {args.out}: not offline",
              file=sys.stderr)
        return 1
    print(f"docs: {args.out}/index.html built in {t1 - t0:.0f} s; offline check passed",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
