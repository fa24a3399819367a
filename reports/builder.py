# The analysis report: a list of sections, each one function of a shared context, rendered to
# Markdown (report.md) and HTML (index.html). Later analyses add a section function.

from __future__ import annotations

import datetime as _dt
import html
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from string import Template
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from ..outdir import OutputDir

__all__ = ["Paragraph", "Table", "Figure", "Code", "Section", "ReportContext", "build_report"]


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


@dataclass
class ReportContext:
    """What sections share: the output folder and a cache of simulations."""

    out: "OutputDir"
    verify: bool = True
    cache: dict = field(default_factory=dict)
    saved: set = field(default_factory=set)

    def result(self, case: int, controller: str, kinematics: str = "paper",
               allocation: str = "paper", save: bool = True):
        """The run of ``controller`` on ``case`` (simulated once; saved under ``data/`` unless
        ``save`` is False: writing a 250-column CSV costs more than simulating it)."""
        key = (case, controller, kinematics, allocation)
        if key not in self.cache:
            from ..sim.api import simulate
            r = simulate(case=case, controller=controller, verify=self.verify,
                         kinematics=kinematics, allocation=allocation)
            self.cache[key] = r
        if save and key not in self.saved:
            from ..sim.cases import run_folder
            folder = run_folder(case, kinematics, allocation)
            csv_path = self.out.path(f"data/{folder}/{controller}.csv")
            self.out.path(f"data/{folder}/{controller}.json")
            self.cache[key].save(csv_path)
            self.saved.add(key)
        return self.cache[key]


def fmt(v, digits: int = 3) -> str:
    """Number for a table: None/NaN as an em dash, small or large values in e-notation."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, str):
        return v
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 100 else f"{v:.{digits}f}".rstrip("0").rstrip(".") or "0"


def _md(sections: list[Section]) -> str:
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


def _html(sections: list[Section]) -> str:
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


def build_report(out_dir: str | Path, force: bool = False, verify: bool = True,
                 sections: list[Callable[[ReportContext], Section]] | None = None) -> dict:
    """Run the analyses and write ``index.html`` and ``report.md`` into ``out_dir``.

    Returns a dict with the written paths and the per-section titles.
    """
    from .. import __version__
    from ..outdir import OutputDir
    from .sections import SECTIONS as DEFAULT

    out = OutputDir(out_dir, force=force)
    ctx = ReportContext(out=out, verify=verify)
    built = [f(ctx) for f in (sections or DEFAULT)]
    title = "quadadrc analysis report: BP-ALADRC quadrotor (Gao et al., Appl. Sci. 2022)"
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    subtitle = f"generated by quadadrc {__version__} on {stamp}"
    md = f"# {title}\n\n*{subtitle}*\n\n" + _md(built)
    tpl = Template(resources.files("quadadrc.reports").joinpath("templates/report.html").read_text())
    page = tpl.substitute(title=html.escape(title), subtitle=html.escape(subtitle), body=_html(built))
    md_path, html_path = out.path("report.md"), out.path("index.html")
    md_path.write_text(md)
    html_path.write_text(page)
    return {"markdown": md_path, "html": html_path, "sections": [s.title for s in built],
            "overwritten": out.overwritten}
