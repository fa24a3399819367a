"""Does a built site load anything from the network? (``make docs`` runs it on ``out/docs``.)

Every ``.html``, ``.css`` and ``.js`` file under the site is read for references to remote
assets, that is URLs starting ``http:``, ``https:`` or ``//`` (protocol-relative) in:

- HTML: ``<script src>``, ``<link href>`` that loads something (``rel`` stylesheet, icon,
  preload, modulepreload, prefetch, manifest, or an ``as=`` attribute), any other element's
  ``src``, ``srcset``, ``poster`` or ``<object data>`` (``<img>``, ``<iframe>``,
  ``<source>``, ``<video>``, ...), and CSS in ``<style>`` elements and ``style=``
  attributes;
- CSS: ``url(...)`` and ``@import``;
- JavaScript: the same HTML and CSS written as strings, assignments of a remote URL to
  ``.src``, and ``import(...)``, ``import ... from``, ``importScripts(...)`` and
  ``fetch(...)`` of one.

Ordinary hyperlinks (``<a href>``, ``<link rel="canonical">``, a URL in text) are not
assets and are not reported. Usage: ``python tools/check_offline.py SITE_DIR`` (exit 1 if
anything remote is referenced, each reference printed as ``file:line: kind: url``), or
:func:`check_site`, :func:`check_text` from Python.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

__all__ = ["Finding", "is_remote", "check_text", "check_file", "check_site", "format_findings",
           "main"]

REMOTE = r"(?:https?:)?//"
_REMOTE = re.compile(r"^\s*" + REMOTE, re.I)
# rel values of <link> that make the browser fetch the target
_LOADING_RELS = {"stylesheet", "icon", "shortcut", "apple-touch-icon", "mask-icon", "preload",
                 "modulepreload", "prefetch", "prerender", "manifest", "import"}
_SRC_ATTRS = ("src", "srcset", "poster")

_CSS = [("css url()", re.compile(r"url\(\s*(['\"]?)\s*(" + REMOTE + r"[^'\")\s]*)", re.I)),
        ("css @import", re.compile(r"@import\s+(['\"])\s*(" + REMOTE + r"[^'\"]*)", re.I))]
_JS = [("js html src/href", re.compile(
            r"<(?:script|img|iframe|source|link|video|audio|embed|track)\b[^>]*?\b"
            r"(?:src|href|srcset)\s*=\s*(\\?['\"]?)\s*(" + REMOTE + r"[^'\"\s>\\]*)", re.I)),
       ("js .src =", re.compile(r"\.src\s*=\s*(['\"`])\s*(" + REMOTE + r"[^'\"`]*)", re.I)),
       ("js import()", re.compile(r"\bimport\s*\(\s*(['\"`])\s*(" + REMOTE + r"[^'\"`]*)")),
       ("js import from", re.compile(r"\bimport\b[^;'\"`]*?\bfrom\s*(['\"])\s*(" + REMOTE
                                     + r"[^'\"]*)")),
       ("js importScripts()", re.compile(r"\bimportScripts\s*\(\s*(['\"`])\s*(" + REMOTE
                                         + r"[^'\"`]*)")),
       ("js fetch()", re.compile(r"\bfetch\s*\(\s*(['\"`])\s*(" + REMOTE + r"[^'\"`]*)"))]


@dataclass(frozen=True)
class Finding:
    """One remote reference: the file (or ``"<string>"``), its 1-based line, what kind of
    reference it is and the URL."""

    path: str
    line: int
    kind: str
    url: str


def is_remote(url: str | None) -> bool:
    """``http:``, ``https:`` or protocol-relative ``//`` (a ``data:`` URI or a relative path
    is not)."""
    return bool(url) and bool(_REMOTE.match(url))  # type: ignore[arg-type]


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _scan(text: str, patterns, path: str, first_line: int = 1) -> list[Finding]:
    hits = sorted((m.start(), kind, m.group(2)) for kind, rx in patterns for m in rx.finditer(text))
    return [Finding(path, first_line + _line(text, pos) - 1, kind, url) for pos, kind, url in hits]


class _HTMLScanner(HTMLParser):
    def __init__(self, path: str):
        super().__init__(convert_charrefs=True)
        self.path = path
        self.findings: list[Finding] = []
        self._in: str | None = None          # "style" or "script" while inside one
        self._start = 1

    def _add(self, kind: str, url: str) -> None:
        self.findings.append(Finding(self.path, self.getpos()[0], kind, url.strip()))

    def handle_starttag(self, tag, attrs):
        a = {k.lower(): (v or "") for k, v in attrs}
        if tag == "link":
            rels = set(a.get("rel", "").lower().split())
            if (rels & _LOADING_RELS or "as" in a) and is_remote(a.get("href")):
                self._add(f"<link rel={a.get('rel', '')!r} href>", a["href"])
        for attr in _SRC_ATTRS:
            if attr in a:
                urls = ([u.strip().split()[0] for u in a[attr].split(",") if u.strip()]
                        if attr == "srcset" else [a[attr]])
                for u in urls:
                    if is_remote(u):
                        self._add(f"<{tag} {attr}>", u)
        if tag == "object" and is_remote(a.get("data")):
            self._add("<object data>", a["data"])
        if "style" in a:
            line = self.getpos()[0]
            self.findings += [Finding(self.path, line, "style= " + f.kind, f.url)
                              for f in _scan(a["style"], _CSS, self.path)]
        if tag in ("style", "script") and not self.get_starttag_text().endswith("/>"):
            self._in, self._start = tag, self.getpos()[0]

    def handle_endtag(self, tag):
        if tag == self._in:
            self._in = None

    def handle_data(self, data):
        if self._in == "style":
            self.findings += _scan(data, _CSS, self.path, self.getpos()[0])
        elif self._in == "script":
            self.findings += _scan(data, _JS + _CSS, self.path, self.getpos()[0])


def check_text(text: str, kind: str, path: str = "<string>") -> list[Finding]:
    """Remote references in ``text``, read as ``kind``: ``"html"``, ``"css"`` or ``"js"``.

    Examples
    --------
    >>> [f.kind for f in check_text('<script src="https://cdn.example/x.js"></script>', "html")]
    ['<script src>']
    >>> check_text('<a href="https://example.org/">a link</a>', "html")
    []
    """
    if kind == "html":
        scanner = _HTMLScanner(path)
        scanner.feed(text)
        scanner.close()
        return scanner.findings
    if kind == "css":
        return _scan(text, _CSS, path)
    if kind == "js":
        return _scan(text, _JS + _CSS, path)
    raise ValueError(f"kind must be 'html', 'css' or 'js', not {kind!r}")


_KINDS = {".html": "html", ".htm": "html", ".css": "css", ".js": "js", ".mjs": "js"}


def check_file(path: Path | str) -> list[Finding]:
    """Remote references in one ``.html``, ``.css`` or ``.js`` file (its suffix says which)."""
    path = Path(path)
    kind = _KINDS.get(path.suffix.lower())
    if kind is None:
        raise ValueError(f"{path}: not an .html, .css or .js file")
    return check_text(path.read_text(encoding="utf-8", errors="replace"), kind, str(path))


def check_site(root: Path | str) -> list[Finding]:
    """Remote references in every ``.html``, ``.css`` and ``.js`` file under ``root``."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such folder")
    out: list[Finding] = []
    for p in sorted(root.rglob("*")):
        if p.is_file() and p.suffix.lower() in _KINDS:
            out += check_file(p)
    return out


def format_findings(findings: list[Finding]) -> str:
    return "\n".join(f"{f.path}:{f.line}: {f.kind}: {f.url}" for f in findings)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: python tools/check_offline.py SITE_DIR", file=sys.stderr)
        return 2
    try:
        findings = check_site(argv[0])
    except FileNotFoundError as e:
        print(f"check_offline: {e}", file=sys.stderr)
        return 2
    if findings:
        print(format_findings(findings))
        print(f"check_offline: {len(findings)} remote reference(s) under {argv[0]}",
              file=sys.stderr)
        return 1
    n = sum(1 for p in Path(argv[0]).rglob("*") if p.suffix.lower() in _KINDS)
    print(f"check_offline: {n} files under {argv[0]}, no remote reference")
    return 0


if __name__ == "__main__":
    sys.exit(main())
