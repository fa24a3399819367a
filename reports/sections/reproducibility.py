"""Where the report comes from (the source's commit, packages, machine), the settings, and
two independent integrators on Case Study 2. The builder adds each section's wall time."""

from __future__ import annotations

import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ...analysis.studies.integrators import compiled_against_cvodes, onestep_against_cvodes
from ..builder import ReportContext
from ..document import Code, Paragraph, Section, Table, fmt

__all__ = ['section_reproducibility', 'SourceRevision', 'source_revision', 'machine']


@dataclass(frozen=True)
class SourceRevision:
    """The git commit the running package was imported from, and whether its tree was clean
    (no modified or untracked files). ``commit`` is None outside a git checkout."""

    commit: str | None
    clean: bool | None
    where: str

    def describe(self) -> str:
        if self.commit is None:
            return f"not a git checkout ({self.where})"
        state = "clean tree" if self.clean else "tree with uncommitted changes"
        return f"commit {self.commit[:12]} ({state}; {self.where})"


def source_revision(start: Path | None = None) -> SourceRevision:
    """The commit of the checkout holding ``start`` (default: this package's source)."""
    here = Path(start or __file__).resolve()
    top = next((d for d in [here, *here.parents] if (d / ".git").exists()), None)
    if top is None:
        return SourceRevision(None, None, f"package at {here.parent}")

    def git(*args: str) -> str | None:
        try:
            p = subprocess.run(["git", "-C", str(top), *args], capture_output=True, text=True,
                               timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return p.stdout if p.returncode == 0 else None
    commit, status = git("rev-parse", "HEAD"), git("status", "--porcelain")
    if commit is None:
        return SourceRevision(None, None, f"{top}: git could not read it")
    return SourceRevision(commit.strip(), status is not None and not status.strip(), str(top))


def machine() -> dict:
    """The machine the report ran on: system, processor, cores, memory, Python."""
    try:
        mem = f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.1f} GiB"
    except (ValueError, OSError, AttributeError):
        mem = "unknown"
    return {"system": platform.platform(), "processor": platform.machine(),
            "cores": str(os.cpu_count()), "memory": mem,
            "python": f"{platform.python_implementation()} {platform.python_version()}"}


def section_reproducibility(ctx: ReportContext) -> Section:
    r = ctx.result(1, "ladrc")
    v = r.metadata["versions"]
    s = r.metadata["settings"]
    rev = source_revision()
    return Section("Reproducibility", [
        Paragraph(f"Source: {rev.describe()}."),
        Table(["machine", "value"], [[k, val] for k, val in machine().items()]),
        Table(["package", "version"], [[k, str(val)] for k, val in v.items()]),
        Paragraph(f"Simulator: CVODES, method {s['method']}, rtol {s['rtol']:g}, atol "
                  f"{s['atol']:g}, output step {s['dt_out']:g} s (Case 2: the noise hold step); "
                  f"seed {r.metadata['seed']} for every random draw."),
        Paragraph("Two independent integrators on Case Study 2 (bp-aladrc, seed 0, rtol 1e-8, "
                  "atol 1e-10 for both): CVODES (Adams, restarted at every noise hold) and "
                  "the one-step Dormand-Prince 5(4) solver of sim/onestep.py (bisects each hold "
                  "interval until its error estimate meets the tolerance in the max norm). The "
                  "deviation is the largest |difference| over the run and all states, scaled "
                  "by max(1, max |x|) per state; times are this machine's, uncompiled."),
        Table(["noise hold", "CVODES [s]", "dopri [s]", "dopri steps / interval",
               "max scaled deviation"], _integrator_rows(ctx)),
        Paragraph("The compiled path (`compiled=True`, sim/native.py: the whole run in one call "
                  "of compiled C, Dormand-Prince 5(4) with dense output at the same rtol and atol, "
                  "the right-hand side's kinks located as step boundaries) against CVODES, the "
                  "reference every number of this report comes from, on the cases' comparison "
                  "sets: the largest scaled deviation of the outputs over the run, and both "
                  "integrations' times on this machine."),
        Table(["run", "CVODES [ms]", "compiled [ms]", "max scaled deviation (z, φ, θ, ψ)"],
              _compiled_rows(ctx)),
        Code("make report    # this report\nmake test      # the test suite\n"
             "quadadrc simulate --case 2 --controller all --out out --verify --seed 0"),
    ])


def _integrator_rows(ctx: ReportContext) -> list[list[str]]:
    return [[f"{c.hold_s * 1e3:g} ms", fmt(c.cvodes_s), fmt(c.dopri_s),
             fmt(c.steps_per_interval), f"{c.max_scaled_deviation:.1e}"]
            for c in onestep_against_cvodes(ctx.result(2, "bp-aladrc"))]


def _compiled_rows(ctx: ReportContext) -> list[list[str]]:
    checks = compiled_against_cvodes(lambda case, name: ctx.result(case, name, save=False))
    if checks is None:
        return [["(no C compiler on this machine: the compiled path was not run)", "", "", ""]]
    return [[f"Case {c.case}, {c.controller}", fmt(1e3 * c.cvodes_s), fmt(1e3 * c.compiled_s),
             f"{c.max_scaled_deviation:.1e}"] for c in checks]
