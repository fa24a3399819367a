"""`quadadrc report`: the analysis report."""

from __future__ import annotations

import sys

from ..validation import InputError
from ._common import (
    _out,
    _section_ids,
)


def add_parser(sub) -> None:
    r = sub.add_parser("report", help="generate the analysis report")
    r.add_argument("--out", type=_out, required=True, help="output folder")
    r.add_argument("--no-verify", action="store_true", help="skip the verification re-runs")
    r.add_argument("--force", action="store_true", help="overwrite files quadadrc did not write")
    r.add_argument("--sections", default=None, metavar="IDS",
                   help="build only these sections, comma-separated (ids: "
                        + ", ".join(_section_ids()) + ")")
    r.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(a) -> int:
    from ..reports.builder import build_report
    ids = None
    if a.sections is not None:
        ids = [x.strip() for x in a.sections.split(",") if x.strip()]
        bad = [x for x in ids if x not in _section_ids()]
        if bad or not ids:
            raise InputError(f"--sections: {(bad or [''])[0]!r} is not a section; allowed: "
                             + ", ".join(_section_ids()))

    def progress(i, n, name, seconds):
        if seconds is None:
            sys.stderr.write(f"report: [{i}/{n}] {name} ...\n")
        else:
            sys.stderr.write(f"report: [{i}/{n}] {name} done in {seconds:.1f} s\n")
        sys.stderr.flush()
    if ids is not None:
        from ..reports.sections import with_needs
        for name, missing in with_needs(ids)[1].items():    # said before the work
            sys.stderr.write(f"report: --sections {name} needs {', '.join(missing)} "
                             f"(what {name} collects): building them too\n")
    info = build_report(a.out, force=a.force, verify=not a.no_verify, sections=ids,
                        progress=None if a.quiet else progress)
    print(f"wrote {info['html']} and {info['markdown']} ({len(info['sections'])} sections)")
    if info["overwritten"]:
        print(f"replaced {len(info['overwritten'])} files of an earlier quadadrc run in {a.out}")
    return 0
