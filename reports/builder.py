"""The analysis report: a list of sections, each one function of a shared context, rendered to
Markdown (report.md) and HTML (index.html). Later analyses add a section function."""

from __future__ import annotations

import datetime as _dt
import html
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from string import Template

from .. import __version__
from ..analysis.studies.cases import run_folder, simulate
from ..outdir import OutputDir
from ..sim.result import LEADING_COLUMNS
from ..validation import InputError
from . import sections as _sections
from .document import (
    Code,
    Figure,
    Paragraph,
    Section,
    Table,
    Verdict,
    fmt,
    markdown,
    tally,
    to_html,
    verdict_html,
    verdict_markdown,
)
from .sections._common import SHOW_PROGRESS

__all__ = ["Paragraph", "Table", "Figure", "Code", "Section", "ReportContext", "build_report",
           "fmt"]


@dataclass
class ReportContext:
    """What sections share: the output folder and a cache of simulations."""

    out: OutputDir
    verify: bool = True
    cache: dict = field(default_factory=dict)
    saved: set = field(default_factory=set)

    def result(self, case: int, controller: str, kinematics: str = "paper",
               allocation: str = "paper", save: bool = True):
        """The run of ``controller`` on ``case`` (simulated once; saved under ``data/`` unless
        ``save`` is False), saved as ``data/<folder>/<controller>.csv.gz`` (gzip, every
        number exact) and ``<controller>.json`` (its metadata, whole): what a reader needs to
        redo the report's figures and tables of it -- time, outputs, references, lifts and
        load (the tables' metrics), mass and mass estimate, the disturbance, the adapted PD
        and LESO gains. The rest of the run (observer, network and adaptive states, controls,
        measured signals: 250 columns of BP-ALADRC) is left out, listed in the JSON
        (``csv.omitted``) and one ``quadadrc simulate`` away, to the bit: all of it, even
        compressed, is ~36 MB, and the whole report may be 20 MB."""
        key = (case, controller, kinematics, allocation)
        if key not in self.cache:
            r = simulate(case=case, controller=controller, verify=self.verify,
                         kinematics=kinematics, allocation=allocation)
            self.cache[key] = r
        if save and key not in self.saved:
            folder = run_folder(case, kinematics, allocation)
            csv_path = self.out.path(f"data/{folder}/{controller}.csv.gz")
            self.out.path(f"data/{folder}/{controller}.json")
            r = self.cache[key]
            read = {*LEADING_COLUMNS, "total_mass", "mass_hat"} | {
                f"{kind}_{ch}" for ch in ("z", "phi", "theta", "psi")
                for kind in ("d", "kp_hat", "kd_hat", "beta1", "beta2", "beta3")}
            r.save(csv_path, columns=[n for n in r.columns if n in read])
            # the plain CSV an earlier quadadrc report wrote for this run (before 0.2.0): the
            # manifest says it is quadadrc's, and it would stay beside its replacement
            stale = f"data/{folder}/{controller}.csv"
            if stale in self.out.known and (self.out.root / stale).is_file():
                (self.out.root / stale).unlink()
            self.saved.add(key)
        return self.cache[key]

    def claims(self) -> list:
        """The claims the case sections built so far judged, by case (``Claim`` objects)."""
        judged = self.cache.get("claims", {})
        return [c for case in sorted(judged) for c in judged[case]]


def build_report(out_dir: str | Path, force: bool = False, verify: bool = True,
                 sections=None, progress=None) -> dict:
    """Run the analyses and write ``index.html`` and ``report.md`` into ``out_dir``.

    ``sections``: ids of ``reports.sections.SECTION_IDS`` or section functions (default all,
    in order); a section that needs others (``SECTION_NEEDS``: the claims' summary needs the
    case studies that judge them) brings them, in report order, and ``added`` says which.
    ``progress``: called as ``progress(i, n, name, seconds)`` before each section (seconds
    None) and after it. Returns a dict with the written paths, the per-section titles and
    ``added`` ({section: [the sections it brought]}).
    """
    by_id = _sections.SECTION_IDS       # loaded on first use (reports/sections/__init__.py)
    chosen = list(by_id.items()) if sections is None else []
    added: dict = {}
    for item in sections or ():
        if isinstance(item, str):
            if item not in by_id:
                raise InputError(f"section {item!r} is not known; allowed: "
                                 + ", ".join(by_id))
            chosen.append((item, by_id[item]))
        else:
            chosen.append((getattr(item, "__name__", "section"), item))
    if sections is not None:
        # The report's own order for its sections (a dependency before what reads it);
        # section functions given by the caller keep their place at the end.
        named, added = _sections.with_needs(item for item in sections if isinstance(item, str))
        chosen = ([(n, by_id[n]) for n in named]
                  + [c for c, item in zip(chosen, sections, strict=True)
                     if not isinstance(item, str)])
    out = OutputDir(out_dir, force=force)
    # Every target is checked before 2 minutes of work: the pages, and whatever is already
    # in the report's own folders (figures/, data/).
    out.check_tree(files=("report.md", "index.html"), folders=("figures", "data"))
    ctx = ReportContext(out=out, verify=verify)
    # the build order: _sections.BUILT_LAST after the rest, with the time-optimal solves in a
    # background process until then; the report keeps its own order
    order = sorted(range(len(chosen)), key=lambda j: chosen[j][0] in _sections.BUILT_LAST)
    prefetch = (_sections.prefetch(1) if any(chosen[j][0] == "physics" for j in order)
                and chosen[order[0]][0] != "physics" else None)
    done: dict[int, Section] = {}
    timings: list[tuple[str, float]] = []
    t_all = time.perf_counter()
    # the sections' own progress lines follow the builder's: none without a progress callback
    shown = SHOW_PROGRESS.set(progress is not None)
    try:
        for i, j in enumerate(order, 1):
            name, f = chosen[j]
            if progress:
                progress(i, len(chosen), name, None)
            t0 = time.perf_counter()
            done[j] = f(ctx)
            timings.append((name, time.perf_counter() - t0))
            if progress:
                progress(i, len(chosen), name, timings[-1][1])
    finally:
        SHOW_PROGRESS.reset(shown)
        if prefetch is not None:
            prefetch.terminate()        # done by now, or not needed any more (an error)
            prefetch.join()
    built = [done[j] for j in range(len(chosen))]
    for s in built:
        if s.title == "Reproducibility":
            # the wall time of every section, this one's included, known only now
            s.blocks.append(Table(
                ["section", "wall time [s]"],
                [[n, f"{t:.1f}"] for n, t in timings],
                caption="Wall time of each section on this machine, in the order built "
                        "(simulations and solves are cached across sections: a section "
                        "that reuses another's runs is fast).",
                summary=(["all sections", f"{time.perf_counter() - t_all:.1f}"],), fold=True))
    verdict = _verdict(ctx, built)
    title = "quadadrc analysis report: BP-ALADRC quadrotor (Gao et al., Appl. Sci. 2022)"
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    subtitle = f"generated by quadadrc {__version__} on {stamp}"
    md = (f"# {title}\n\n*{subtitle}*\n\n" + verdict_markdown(verdict, built) + "\n"
          + markdown(built))
    tpl = Template(resources.files("quadadrc.reports").joinpath("templates/report.html")
                   .read_text())
    page = tpl.substitute(title=html.escape(title), subtitle=html.escape(subtitle),
                          body=verdict_html(verdict, built) + "\n" + to_html(built, _svg(out)))
    md_path, html_path = out.write_text("report.md", md), out.write_text("index.html", page)
    return {"markdown": md_path, "html": html_path, "sections": [s.title for s in built],
            "overwritten": out.overwritten, "added": added, "timings": dict(timings),
            "verdict": None if verdict is None else verdict.counts}


def _svg(out: OutputDir):
    """The page shows a figure's SVG where one was written beside its PNG."""
    def image(path: str) -> str:
        if path.endswith(".png"):
            svg = path[:-4] + ".svg"
            if (out.root / svg).is_file():
                return svg
        return path
    return image


def _verdict(ctx: ReportContext, built: list[Section]) -> Verdict | None:
    """The claims' tally of the sections built (None when no case study judged claims)."""
    claims = ctx.claims()
    if not claims:
        return None
    counts = tally(c.verdict for c in claims)
    title = next((s.title for s in built if s.title.startswith("The paper's claims")),
                 next((s.title for s in built if s.title.startswith("Case Study")),
                      built[0].title))
    return Verdict(counts, title, note=(
        "Graded on the paper's model, each controller tuned by the same rule (the paper "
        "gives no gains); its absolute times are judged against the vehicle's time-optimal "
        "bound."))
