"""The report as a document: blocks (paragraphs, tables, figures, code) grouped in sections,
and the two renderers (Markdown and HTML). Nothing here computes; the sections build blocks
from analysis results (reports/sections/)."""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass

__all__ = ["Paragraph", "Table", "Figure", "Code", "Math", "Block", "Section", "fmt",
           "markdown", "to_html", "slug", "is_number", "VERDICTS", "badge_html",
           "RESOLUTION", "FOLD_ROWS", "Finding", "Verdict", "tally", "below_resolution"]

# The three verdicts a claim can get, in the report's order, and their badge colours.
VERDICTS = {"holds": "#1a7f37", "does not hold": "#cf222e", "not comparable": "#6e7781"}

# Resolution per quantity, below which a value prints as 0 (the caption says so): what the
# integrators' tolerances (rtol 1e-8 / 1e-9, atol 1e-10) leave as noise, not a value.
RESOLUTION = {"deg": 1e-6, "rad": 1e-8, "m": 1e-9, "m/s": 1e-9, "N": 1e-9, "s": 1e-9,
              "relative": 1e-9, "%": 1e-7}

# A table longer than this folds into <details>, its summary rows (or its first rows) shown.
FOLD_ROWS = 12


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Table:
    """A table: one quantity per column (its unit in the header).

    ``caption``: printed under the table (state the resolution of ``fmt`` there when used).
    ``summary``: rows that stay visible when the table folds (totals, the best row); a table
    of more than ``FOLD_ROWS`` rows folds into ``<details>`` in the HTML, showing its summary
    rows, or its first ``FOLD_ROWS // 2`` rows when it has none. ``fold``: True/False to
    force folding either way (None: by length).
    """

    header: list[str]
    rows: list[list[str]]
    caption: str = ""
    summary: tuple = ()
    fold: bool | None = None

    @property
    def folds(self) -> bool:
        return len(self.rows) > FOLD_ROWS if self.fold is None else self.fold

    def markdown(self) -> str:
        rows = [*self.rows, *self.summary]

        def line(cells) -> str:     # a '|' inside a cell would split the row
            return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"
        text = "\n".join([line(self.header), "|" + "|".join(["---"] * len(self.header)) + "|",
                          *(line(r) for r in rows)])
        return text + (f"\n\n*{self.caption}*" if self.caption else "")


@dataclass(frozen=True)
class Figure:
    path: str        # relative to the report folder
    caption: str


@dataclass(frozen=True)
class Code:
    text: str


@dataclass(frozen=True)
class Math:
    """A displayed formula: presentation MathML for the page (rendered by the browser, no
    network at view time) and LaTeX for the Markdown."""

    label: str
    mathml: str                  # the <math> element's content
    tex: str

    @classmethod
    def of(cls, label: str, expr) -> "Math":
        # heavy: `quadadrc simulate` imports this module (reports.figures -> reports/__init__)
        import sympy as sp
        return cls(label, sp.printing.mathml(expr, printer="presentation"), sp.latex(expr))


Block = Paragraph | Table | Figure | Code | Math


@dataclass(frozen=True)
class Finding:
    """A headline finding of a section, for the report's first screen: one sentence that
    quotes the section's numbers, and the model the numbers belong to."""

    text: str
    model: str = "the paper's model"
    rank: int = 50               # the first screen lists findings by rank, then report order


@dataclass(frozen=True)
class Section:
    title: str
    blocks: list[Block]
    findings: tuple[Finding, ...] = ()


@dataclass(frozen=True)
class Verdict:
    """The report's first screen: the claims' tally and the sections' headline findings."""

    counts: dict                  # {verdict: number of claims}, keys of VERDICTS
    claims_section: str           # the title of the section that lists them
    note: str = ""

    @property
    def total(self) -> int:
        return sum(self.counts.values())


def tally(verdicts) -> dict:
    """{verdict: how many}, for every verdict of ``VERDICTS`` (0 where none).

    >>> tally(["holds", "does not hold", "holds"])
    {'holds': 2, 'does not hold': 1, 'not comparable': 0}
    """
    verdicts = list(verdicts)
    return {v: verdicts.count(v) for v in VERDICTS}


def below_resolution(v: float, resolution: float | str) -> bool:
    """Whether |v| is below ``resolution`` (a number or a key of ``RESOLUTION``): numerical
    noise, printed as 0."""
    res = RESOLUTION[resolution] if isinstance(resolution, str) else float(resolution)
    return abs(v) < res


def fmt(v, digits: int = 3, resolution: float | str | None = None) -> str:
    """Number for a table: None/NaN as an em dash, small or large values in e-notation.

    ``resolution``: a value whose magnitude is below it prints as ``0`` (numerical noise, not
    a value); a number, or a key of ``RESOLUTION`` ("deg", "m", "relative", ...). Say so in
    the table's caption.

    Examples
    --------
    >>> fmt(5.31e-24, resolution="deg"), fmt(2.5e-6, resolution="deg"), fmt(0.1234)
    ('0', '2.50e-06', '0.123')
    """
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, str):
        return v
    if resolution is not None and below_resolution(v, resolution):
        return "0"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 100 else f"{v:.{digits}f}".rstrip("0").rstrip(".") or "0"


def slug(title: str) -> str:
    """The anchor of a section: lower case, letters and digits joined by '-'."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"


def is_number(cell: str) -> bool:
    """A table cell that holds a number (or the em dash of a missing one): right-aligned."""
    c = cell.strip()
    return c == "—" or re.fullmatch(r"[-+−]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?( ?%)?",
                                     c) is not None


def _headlines(sections: list[Section]) -> list[tuple[Section, Finding]]:
    return sorted(((s, f) for s in sections for f in s.findings), key=lambda sf: sf[1].rank)


def verdict_markdown(verdict: Verdict | None, sections: list[Section]) -> str:
    """The first screen in Markdown: the tally and the findings, each with its section."""
    out = ["## Verdict\n"]
    if verdict is not None:
        plural = {"holds": "hold", "does not hold": "do not hold"}
        tally = ", ".join(f"**{verdict.counts.get(v, 0)} "
                          f"{plural.get(v, v) if verdict.counts.get(v, 0) != 1 else v}**"
                          for v in VERDICTS)
        out.append(f"Of the paper's {verdict.total} claims: {tally} "
                   f"([{verdict.claims_section}](#{slug(verdict.claims_section)})). "
                   f"{verdict.note}\n")
    for s, f in _headlines(sections):
        out.append(f"- {f.text} *({f.model}; [{s.title}](#{slug(s.title)}))*")
    return "\n".join(out) + "\n"


def verdict_html(verdict: Verdict | None, sections: list[Section]) -> str:
    """The first screen: a box with the claims' tally as badges and the headline findings,
    each linked to its section and naming its model."""
    out = ['<section class="verdict" id="verdict"><h2>Verdict</h2>']
    if verdict is not None:
        badges = "".join(
            f'<span class="tally"><span class="count">{verdict.counts.get(v, 0)}</span> '
            f"{badge_html(v)}</span>" for v in VERDICTS)
        out.append(f'<p class="tally-line">Of the paper\'s {verdict.total} claims: {badges} '
                   f'<a href="#{slug(verdict.claims_section)}">all claims</a></p>')
        if verdict.note:
            out.append(f'<p class="note">{_inline(verdict.note)}</p>')
    items = [f'<li>{_inline(f.text)} <span class="model">({html.escape(f.model)}; '
             f'<a href="#{slug(s.title)}">{html.escape(s.title)}</a>)</span></li>'
             for s, f in _headlines(sections)]
    if items:
        out.append('<ul class="findings">' + "".join(items) + "</ul>")
    out.append("</section>")
    return "\n".join(out)


def markdown(sections: list[Section]) -> str:
    out = ["## Contents\n"] + [f"{i}. [{s.title}](#{slug(s.title)})"
                                for i, s in enumerate(sections, 1)] + [""]
    for s in sections:
        out.append(f"## {s.title}\n")
        for b in s.blocks:
            if isinstance(b, Paragraph):
                out.append(b.text + "\n")
            elif isinstance(b, Table):
                out += [b.markdown(), ""]
            elif isinstance(b, Figure):
                out.append(f"![{b.caption}]({b.path})\n\n*{b.caption}*\n")
            elif isinstance(b, Code):
                out.append("```\n" + b.text.rstrip() + "\n```\n")
            elif isinstance(b, Math):
                out.append(f"{b.label}\n\n$$\n{b.tex}\n$$\n")
    return "\n".join(out)


def _inline(text: str) -> str:
    # Only `code` spans are given markup; everything else is escaped.
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def badge_html(verdict: str) -> str:
    """A verdict as a coloured badge (``VERDICTS``), its text kept for search and copy."""
    v = verdict.strip().lower()
    return (f'<span class="badge" data-verdict="{html.escape(v)}" '
            f'style="background:{VERDICTS[v]}">{html.escape(v)}</span>')


def _cell(c: str) -> str:
    return badge_html(c) if c.strip().lower() in VERDICTS else _inline(c)


def _table_html(b: Table) -> str:
    # A column is numeric (right-aligned) when every filled cell of it is a number.
    cols = len(b.header)
    every = [*b.rows, *b.summary]
    numeric = [all(is_number(r[j]) for r in every if j < len(r) and r[j].strip())
               and any(j < len(r) and r[j].strip() for r in every) for j in range(cols)]
    cls = ['num' if n else 'text' for n in numeric]
    head = "".join(f'<th class="{cls[j]}">{_inline(h)}</th>' for j, h in enumerate(b.header))

    def body(rows, extra=""):
        return "".join(f"<tr{extra}>" + "".join(
            f'<td class="{cls[j] if j < cols else "text"}">{_cell(c)}</td>'
            for j, c in enumerate(r)) + "</tr>" for r in rows)

    summary_attr = ' class="summary"'

    def table(rows, summary=()):
        return (f"<table><thead><tr>{head}</tr></thead><tbody>{body(rows)}"
                f"{body(summary, summary_attr)}</tbody></table>")

    caption = f'<p class="caption">{_inline(b.caption)}</p>' if b.caption else ""
    if not b.folds:
        return table(b.rows, b.summary) + caption
    shown = list(b.summary) if b.summary else b.rows[:FOLD_ROWS // 2]
    label = "summary" if b.summary else f"first {len(shown)} rows"
    return (f'<div class="folded">{table([], shown) if b.summary else table(shown)}'
            f'<details><summary>all {len(b.rows)} rows (above: {label})</summary>'
            f"{table(b.rows, b.summary)}</details></div>{caption}")


def to_html(sections: list[Section], image=None) -> str:
    """The sections as HTML. ``image``: maps a figure's path to the one the page shows (the
    builder gives the SVG beside a PNG when there is one)."""
    image = image or (lambda path: path)
    out = ['<nav class="toc"><h2 id="contents">Contents</h2><ol>']
    out += [f'<li><a href="#{slug(s.title)}">{html.escape(s.title)}</a></li>' for s in sections]
    out.append("</ol></nav>")
    for s in sections:
        out.append(f'<h2 id="{slug(s.title)}">{html.escape(s.title)}</h2>')
        for b in s.blocks:
            if isinstance(b, Paragraph):
                out.append(f"<p>{_inline(b.text)}</p>")
            elif isinstance(b, Table):
                out.append(_table_html(b))
            elif isinstance(b, Figure):
                out.append(f'<figure><img src="{html.escape(image(b.path))}" '
                           f'alt="{html.escape(b.caption)}">'
                           f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
            elif isinstance(b, Code):
                out.append(f"<pre>{html.escape(b.text)}</pre>")
            elif isinstance(b, Math):
                out.append(f'<div class="math"><span class="label">{_inline(b.label)}</span>'
                           f'<math xmlns="http://www.w3.org/1998/Math/MathML" display="block">'
                           f"{b.mathml}</math></div>")
    return "\n".join(out)
