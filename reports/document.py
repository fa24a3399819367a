"""The report as a document: blocks (paragraphs, tables, figures, code) grouped in sections,
and the two renderers (Markdown and HTML). Nothing here computes; the sections build blocks
from analysis results (reports/sections/)."""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass

__all__ = ["Paragraph", "Table", "Figure", "Code", "Math", "Block", "Section", "fmt",
           "markdown", "to_html", "slug", "is_number"]


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Table:
    header: list[str]
    rows: list[list[str]]

    def markdown(self) -> str:
        return "\n".join(["| " + " | ".join(self.header) + " |",
                          "|" + "|".join(["---"] * len(self.header)) + "|",
                          *("| " + " | ".join(r) + " |" for r in self.rows)])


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
class Section:
    title: str
    blocks: list[Block]


def fmt(v, digits: int = 3) -> str:
    """Number for a table: None/NaN as an em dash, small or large values in e-notation."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, str):
        return v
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


def _table_html(b: Table) -> str:
    # A column is numeric (right-aligned) when every filled cell of it is a number.
    cols = len(b.header)
    numeric = [all(is_number(r[j]) for r in b.rows if j < len(r) and r[j].strip())
               and any(j < len(r) and r[j].strip() for r in b.rows) for j in range(cols)]
    cls = ['num' if n else 'text' for n in numeric]
    head = "".join(f'<th class="{cls[j]}">{_inline(h)}</th>' for j, h in enumerate(b.header))
    body = "".join("<tr>" + "".join(f'<td class="{cls[j] if j < cols else "text"}">'
                                    f"{_inline(c)}</td>" for j, c in enumerate(r)) + "</tr>"
                   for r in b.rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def to_html(sections: list[Section]) -> str:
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
                out.append(f'<figure><img src="{html.escape(b.path)}" '
                           f'alt="{html.escape(b.caption)}">'
                           f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
            elif isinstance(b, Code):
                out.append(f"<pre>{html.escape(b.text)}</pre>")
            elif isinstance(b, Math):
                out.append(f'<div class="math"><span class="label">{_inline(b.label)}</span>'
                           f'<math xmlns="http://www.w3.org/1998/Math/MathML" display="block">'
                           f"{b.mathml}</math></div>")
    return "\n".join(out)
