"""What several sections share: numbers printed to a resolution (numerical noise as 0, said in
the caption) and the progress of a long section on stderr.

Examples
--------
>>> noise_note("m", "deg")
'Values below 1e-9 m and 1e-6 deg print as 0 (numerical noise, not a value).'
>>> noise_note((1e-7, "cm"), what="Peak errors")
'Peak errors below 1e-7 cm print as 0 (numerical noise, not a value).'
>>> fmt_to(2.79e-13, ".3g", 1e-9), fmt_to(53.41, ".3g", 1e-9)
('0', '53.4')
"""

from __future__ import annotations

import contextvars
import sys

from ..document import RESOLUTION, below_resolution

__all__ = ["noise_note", "fmt_to", "exp10", "progress_bars", "SHOW_PROGRESS"]


def exp10(x: float) -> str:
    """A power of ten as people write it: 1e-9, not 1e-09.

    >>> exp10(1e-9), exp10(2.5e-7)
    ('1e-9', '2.5e-7')
    """
    m, e = f"{x:.1e}".split("e")
    return f"{m.rstrip('0').rstrip('.')}e{int(e)}"


def _res(q) -> tuple[float, str]:
    """(resolution, unit) of a key of ``RESOLUTION`` ("m", "deg", ...) or a (value, unit)."""
    if isinstance(q, str):
        return RESOLUTION[q], ("of a relative error" if q == "relative" else q)
    value, unit = q
    return float(value), unit


def noise_note(*quantities, what: str = "Values") -> str:
    """The caption's sentence for a table printed with ``fmt(..., resolution=...)``:
    ``quantities`` are keys of ``RESOLUTION`` or (resolution, unit) pairs."""
    parts = [f"{exp10(r)} {u}".rstrip() for r, u in map(_res, quantities)]
    said = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]
    return f"{what} below {said} print as 0 (numerical noise, not a value)."


def fmt_to(v, spec: str, resolution: float | str) -> str:
    """``format(v, spec)``, or ``0`` when |v| is below ``resolution`` (a number or a key of
    ``RESOLUTION``): for the columns that keep a format of their own instead of ``fmt``'s."""
    return "0" if below_resolution(v, resolution) else format(v, spec)


# Whether a report build shows the sections' progress lines: build_report sets it from its
# own ``progress`` (None: quiet, as `quadadrc report --quiet`); outside a build, shown.
SHOW_PROGRESS: contextvars.ContextVar[bool] = contextvars.ContextVar("quadadrc_report_progress",
                                                                    default=True)


def progress_bars(section: str):
    """Progress of a long section: a callable with tqdm's signature, ``bars(iterable,
    desc=..., total=...)``, that the sections and the studies (their ``progress``
    argument) wrap each group of scenarios in. One line per group on stderr while it runs
    (``leave=False``: what stays is the builder's line per section), refreshed at most
    twice a second, and nothing at all when stderr is not a terminal (tqdm's
    ``disable=None``: the tests, a log file)."""
    from tqdm import tqdm

    def bars(iterable, desc: str = "", total: int | None = None):
        return tqdm(iterable, desc=f"{section}: {desc}", total=total, file=sys.stderr,
                    leave=False, mininterval=0.5, dynamic_ncols=True,
                    disable=None if SHOW_PROGRESS.get() else True)
    return bars
