"""The one reader of every file quadadrc opens, its own and the user's.

Nothing read from disk is trusted: a file is opened only if it is a regular file (a FIFO
would block the read, ``/dev/zero`` would never end it), its size is checked before a byte
is read, its text must be UTF-8, and its JSON or TOML may hold numbers of at most
:data:`MAX_DIGITS` digits and nest at most :data:`MAX_DEPTH` levels (Python's parsers raise
``OverflowError``, ``ValueError`` or ``RecursionError`` beyond them). A file inside an output
folder (``root``) is never reached through a symbolic link, and never outside the folder.
Each refusal is one :class:`~quadadrc.validation.InputError` naming the file.

- :func:`open_regular`: the checked file object, for readers that stream (campaign rows);
- :func:`read_bytes`, :func:`read_text`: the whole file, size-capped;
- :func:`gunzip`: gzip bytes to what they hold, the decompressed size capped as it grows;
- :func:`parse_json`, :func:`parse_toml`: text to data, numbers and nesting bounded;
- :func:`read_json`, :func:`read_toml`: both steps.

Examples
--------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "a.json"
>>> _ = p.write_text('{"w0": 20.0}')
>>> read_json(p, "tuning file", 1000)
{'w0': 20.0}
>>> parse_json("[" * 100 + "]" * 100, "x.json")
Traceback (most recent call last):
...
quadadrc.validation.InputError: x.json nests deeper than 32 levels: not a file quadadrc reads
"""

from __future__ import annotations

import errno
import json
import os
import re
import stat
import sys
import zlib
from pathlib import Path
from typing import IO, Any

from .validation import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["MAX_DEPTH", "MAX_DIGITS", "open_regular", "read_bytes", "read_text", "parse_json",
           "parse_toml", "read_json", "read_toml", "inside", "gunzip"]

MAX_DEPTH = 32          # levels of nesting; quadadrc's own files nest at most 6
MAX_DIGITS = 40         # characters of one number (2^63 has 19 digits; a float's repr 24)


def inside(path: str | Path, root: str | Path) -> bool:
    """Whether ``path``, with every link resolved, lies in the folder ``root``."""
    real, base = os.path.realpath(path), os.path.realpath(root)
    return real == base or real.startswith(os.path.join(base, ""))


def open_regular(path: str | Path, what: str, root: str | Path | None = None) -> IO[bytes]:
    """``path`` opened for binary reading, or an ``InputError`` naming ``what`` and the path:
    empty, missing, a folder, not a regular file (device, FIFO, socket), not readable or, for
    a file in the output folder ``root``, a symbolic link or a path that leads out of it."""
    where = f"{what} {path}"
    if not str(path).strip():
        raise InputError(f"{what} '' is empty; give the path of a {what}")
    # O_NONBLOCK: opening a FIFO must not wait for a writer (a regular file ignores it);
    # O_NOFOLLOW in an output folder: quadadrc writes no links, so one there was planted.
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    if root is not None:
        flags |= getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise InputError(f"{where} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"{where} is a folder; give the path of a {what}") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(f"{where} is a symbolic link (or a loop of them); quadadrc "
                             "writes no links into its folders and follows none there"
                             ) from None
        raise InputError(f"{where} cannot be read ({exc.strerror or type(exc).__name__})"
                         ) from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise InputError(f"{where} is a folder; give the path of a {what}")
        if not stat.S_ISREG(mode):
            raise InputError(f"{where} is not a regular file (a device, pipe or socket)")
        if root is not None and not inside(path, root):
            raise InputError(f"{where} leads out of the folder {root} (through a link)")
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "rb")


def read_bytes(path: str | Path, what: str, max_bytes: int,
               root: str | Path | None = None) -> bytes:
    """The bytes of ``path`` (:func:`open_regular`), refused when larger than ``max_bytes``
    (known from its size before reading; at most ``max_bytes + 1`` bytes are ever read)."""
    with open_regular(path, what, root) as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > max_bytes:
            raise InputError(f"{what} {path} is {size} bytes, larger than the {max_bytes} a "
                             f"{what} may be")
        try:
            # the size known, never ask for max_bytes at once: read(n) reserves n bytes
            # (16 GiB for a CSV's limit would fail on a small machine)
            data = fh.read(size + 1)
            if len(data) > size:         # it grew since fstat: the rest, up to the limit
                data += fh.read(max_bytes + 1 - len(data))
        except OSError as exc:
            raise InputError(f"{what} {path} cannot be read "
                             f"({exc.strerror or type(exc).__name__})") from None
    if len(data) > max_bytes:       # it grew while it was read
        raise InputError(f"{what} {path} is larger than the {max_bytes} bytes a {what} may be")
    return data


def read_text(path: str | Path, what: str, max_bytes: int,
              root: str | Path | None = None) -> str:
    """:func:`read_bytes` decoded as UTF-8 (anything else is refused)."""
    data = read_bytes(path, what, max_bytes, root)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {path} is not text (UTF-8)") from None


def _number_text(where: str):
    def check(s: str) -> str:
        if len(s) > MAX_DIGITS:
            raise InputError(f"{where} holds a number of {len(s)} characters (at most "
                             f"{MAX_DIGITS}): not a file quadadrc reads")
        return s
    return check


def _depth_and_ints(data: Any, where: str) -> None:
    """Nesting and integers of parsed data, without recursion (the check after the parse,
    whatever the pre-count made of the text)."""
    todo = [(data, 0)]
    while todo:
        v, d = todo.pop()
        if isinstance(v, (dict, list)):
            if d >= MAX_DEPTH:
                raise InputError(f"{where} nests deeper than {MAX_DEPTH} levels: not a file "
                                 "quadadrc reads")
            todo.extend((e, d + 1) for e in (v.values() if isinstance(v, dict) else v))
        elif isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10 ** 19:
            raise InputError(f"{where} holds an integer of more than 19 digits: not a file "
                             "quadadrc reads")


_STRINGS = {"json": re.compile(r'"(?:[^"\\]|\\.)*"'),
            "toml": re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|'
                              r"'[^'\n]*'|#[^\n]*")}
_BRACKETS = re.compile(r"[\[\]{}]")


def _too_deep(text: str, lang: str) -> bool:
    """Whether brackets outside strings (and TOML's comments) nest beyond MAX_DEPTH: checked
    before a recursive parser meets them. Text with fewer brackets than that cannot."""
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return False
    depth = 0
    for b in _BRACKETS.findall(_STRINGS[lang].sub("", text)):
        depth += 1 if b in "[{" else -1
        if depth > MAX_DEPTH:
            return True
    return False


def parse_json(text: str, where: str) -> Any:
    """JSON ``text`` as data; ``where`` names it in a refusal. Numbers longer than
    :data:`MAX_DIGITS` characters and nesting beyond :data:`MAX_DEPTH` are refused; NaN and
    Infinity are read (quadadrc's own metadata writes them), the consumer judges values."""
    if _too_deep(text, "json"):
        raise InputError(f"{where} nests deeper than {MAX_DEPTH} levels: not a file quadadrc "
                         "reads")
    num = _number_text(where)
    try:
        data = json.loads(text, parse_int=lambda s: int(num(s)),
                          parse_float=lambda s: float(num(s)))
    except InputError:
        raise
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise InputError(f"{where} is not readable JSON ({type(exc).__name__})") from None
    return data


def parse_toml(text: str, where: str) -> dict:
    """TOML ``text`` as a dict, with the bounds of :func:`parse_json` (TOML's integers are
    parsed by ``tomllib`` itself: they are bounded on the parsed data)."""
    if _too_deep(text, "toml"):
        raise InputError(f"{where} nests deeper than {MAX_DEPTH} levels: not a file quadadrc "
                         "reads")
    num = _number_text(where)
    try:
        data = tomllib.loads(text, parse_float=lambda s: float(num(s)))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where} is not valid TOML: {exc}") from None
    except InputError:
        raise
    except (RecursionError, ValueError) as exc:     # an integer of thousands of digits
        what = ("holds an integer of more than 4300 digits" if "digits" in str(exc) else
                f"is not valid TOML ({type(exc).__name__})")
        raise InputError(f"{where} {what}: not a file quadadrc reads") from None
    _depth_and_ints(data, where)
    return data


def read_json(path: str | Path, what: str, max_bytes: int,
              root: str | Path | None = None) -> Any:
    """:func:`read_text` then :func:`parse_json`, refusals naming ``what`` and the path."""
    return parse_json(read_text(path, what, max_bytes, root), f"{what} {path}")


def read_toml(path: str | Path, what: str, max_bytes: int) -> dict:
    """:func:`read_text` then :func:`parse_toml`, refusals naming ``what`` and the path."""
    return parse_toml(read_text(path, what, max_bytes), f"{what} {path}")


_GZIP_MAGIC = b"\x1f\x8b"
_GUNZIP_CHUNK = 1 << 20     # bytes of output per step: what is held beyond the cap


def gunzip(data: bytes, where: str, max_bytes: int) -> bytes:
    """What the gzip ``data`` holds (every member, as ``gzip -d`` reads them), decompressed
    in steps of at most 1 MiB and refused, naming ``where``, as soon as it passes
    ``max_bytes``: a gzip of a few kB can hold gigabytes, and at most ``max_bytes`` plus one
    step is ever held. Refused too (an ``InputError`` naming ``where``): data that is not
    gzip, a stream cut short, a corrupt one (its CRC is checked), and bytes after the last
    member other than zeros (gzip's padding).

    Examples
    --------
    >>> import gzip
    >>> gunzip(gzip.compress(b"t,z\\n0.0,1.0\\n"), "a.csv.gz", 100)
    b't,z\\n0.0,1.0\\n'
    >>> gunzip(gzip.compress(bytes(10_000)), "bomb.csv.gz", 1000)
    Traceback (most recent call last):
    ...
    quadadrc.validation.InputError: bomb.csv.gz decompresses to more than 1000 bytes ...
    """
    if not data.startswith(_GZIP_MAGIC):
        raise InputError(f"{where} is not gzip-compressed (it does not begin with gzip's "
                         "magic bytes 1f 8b)")
    out = bytearray()
    rest = data
    while True:
        d = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)     # one gzip member
        buf = rest
        while not d.eof:
            try:
                chunk = d.decompress(buf, min(_GUNZIP_CHUNK, max_bytes + 1 - len(out)))
            except zlib.error as exc:
                why = str(exc).split(": ", 1)[-1]
                raise InputError(f"{where} is not a readable gzip file ({why})") from None
            out += chunk
            if len(out) > max_bytes:
                raise InputError(f"{where} decompresses to more than {max_bytes} bytes (the "
                                 "most it may hold); not read further")
            buf = d.unconsumed_tail
            if not d.eof and not chunk and not buf:
                raise InputError(f"{where} is cut short: its gzip stream ends before its "
                                 "end (a partial copy or download?)")
        rest = d.unused_data
        if not rest.strip(b"\0"):
            return bytes(out)
        if not rest.startswith(_GZIP_MAGIC):
            raise InputError(f"{where} holds {len(rest)} bytes after its gzip stream that "
                             "are not gzip")
