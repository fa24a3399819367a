"""The report as a document: blocks (paragraphs, tables, figures, code) grouped in sections,
and the two renderers (Markdown and HTML). Nothing here computes; the sections build blocks
from analysis results (reports/sections/)."""

from __future__ import annotations

import html
import math
from dataclasses import dataclass

__all__ = ["Paragraph", "Table", "Figure", "Code", "Section", "fmt", "markdown", "to_html"]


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
class Section:
    title: str
    blocks: list


def fmt(v, digits: int = 3) -> str:
    """Number for a table: None/NaN as an em dash, small or large values in e-notation."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, str):
        return v
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 100 else f"{v:.{digits}f}".rstrip("0").rstrip(".") or "0"


def markdown(sections: list[Section]) -> str:
    out = []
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
    return "\n".join(out)


def _inline(text: str) -> str:
    # Only `code` spans are given markup; everything else is escaped.
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def to_html(sections: list[Section]) -> str:
    out = []
    for s in sections:
        out.append(f"<h2>{html.escape(s.title)}</h2>")
        for b in s.blocks:
            if isinstance(b, Paragraph):
                out.append(f"<p>{_inline(b.text)}</p>")
            elif isinstance(b, Table):
                head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
                body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>"
                               for r in b.rows)
                out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
            elif isinstance(b, Figure):
                out.append(f'<figure><img src="{html.escape(b.path)}" alt="{html.escape(b.caption)}">'
                           f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
            elif isinstance(b, Code):
                out.append(f"<pre>{html.escape(b.text)}</pre>")
    return "\n".join(out)


