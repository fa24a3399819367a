"""The full report as a browser shows it: headless Chromium renders index.html (its scripts run),
and the test checks that every image loaded, no LaTeX source is visible (the formulas are
MathML), and every contents link has its target. Skipped, saying so, where Chromium is not
installed (Debian's `chromium`; .ci/run installs it)."""

from __future__ import annotations

import html
import os
import re
import shutil
import subprocess

import pytest

pytestmark = pytest.mark.cli

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="SKIPPED: headless Chromium is not installed on this machine "
    "(apt-get install chromium); the report's browser check did not run")


def _render(index, profile, extra=()):
    p = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                        f"--user-data-dir={profile}", "--virtual-time-budget=10000",
                        *extra, f"file://{index}"],
                       capture_output=True, text=True, timeout=180)
    return p


@needs_chromium
def test_report_renders_in_chromium(tmp_path, full_report):
    from quadadrc.reports.sections import SECTION_IDS
    index = (full_report / "index.html").resolve()
    p = _render(index, tmp_path / "profile", ["--dump-dom"])
    dom = p.stdout
    assert "<body" in dom, p.stderr[-2000:]
    body = re.search(r"<body([^>]*)>", dom).group(1)
    n_img = int(re.search(r'data-images="(\d+)"', body).group(1))
    broken = int(re.search(r'data-broken-images="(\d+)"', body).group(1))
    assert n_img >= 1 and broken == 0
    # No LaTeX source in what is shown: the text outside <math> and <script>.
    visible = re.sub(r"<math.*?</math>|<script.*?</script>|<style.*?</style>", " ", dom,
                     flags=re.S)
    text = html.unescape(re.sub(r"<[^>]+>", " ", visible))
    for tex in ("\\frac", "\\omega", "\\left", "$$", "^{", "_{"):
        assert tex not in text, tex
    assert dom.count("<math") >= 4
    # Every contents link has its target, and every section is in the contents.
    toc = re.search(r'<nav class="toc">(.*?)</nav>', dom, re.S)[1]
    links = re.findall(r'<a href="#([^"]+)"', toc)
    ids = set(re.findall(r'id="([^"]+)"', dom))
    assert len(links) == len(SECTION_IDS) and set(links) <= ids
    # The first screen: the verdict box, its tally as badges of the three verdicts (counts
    # that add up to the claims checked), each headline finding linked to a section
    box = re.search(r'<section class="verdict" id="verdict">(.*?)</section>', dom, re.S)
    assert box, "no verdict box"
    assert dom.index('id="verdict"') < dom.index('id="contents"')
    tally = dict((v, int(n)) for n, v in re.findall(
        r'<span class="count">(\d+)</span> <span class="badge" data-verdict="([^"]+)"',
        box[1]))
    assert set(tally) == {"holds", "does not hold", "not comparable"}
    m = re.search(r"Of the paper's (\d+) claims", html.unescape(box[1]))
    assert m and sum(tally.values()) == int(m[1]) > 0
    findings = re.findall(r'<li>.*?<a href="#([^"]+)">', box[1], re.S)
    assert len(findings) >= 4 and set(findings) <= ids
    # every verdict cell of a table is a badge: no verdict left as plain text in a cell
    cells = [html.unescape(re.sub(r"<[^>]+>", "", c)).strip().lower()
             for c in re.findall(r"<td[^>]*>(.*?)</td>", dom, re.S)]
    badges = re.findall(r'<td[^>]*><span class="badge"', dom)
    assert len(badges) == sum(c in ("holds", "does not hold", "not comparable")
                              for c in cells) >= sum(tally.values())
    # no section is empty: every h2 of a section is followed by content before the next one
    body_html = dom.split('id="contents"', 1)[1]
    parts = re.split(r"<h2 id=[^>]+>.*?</h2>", body_html)[1:]
    assert len(parts) == len(SECTION_IDS)
    for part in parts:
        assert len(re.sub(r"<[^>]+>|\s", "", part)) > 50, part[:300]
    # figures: the page shows the SVG written beside each PNG
    srcs = re.findall(r'<img src="([^"]+)"', dom)
    assert srcs and all(s.endswith(".svg") for s in srcs), [s for s in srcs
                                                            if not s.endswith(".svg")][:5]
    # the first screen as a picture (kept beside the test's output for a reader to look at)
    shot = tmp_path / "first_screen.png"
    _render(index, tmp_path / "profile2", [f"--screenshot={shot}", "--window-size=1280,1000"])
    assert shot.exists() and shot.stat().st_size > 10_000
    keep = os.environ.get("QUADADRC_SCREENSHOT")
    if keep:
        shutil.copyfile(shot, keep)


def test_section_ids_of_the_cli_are_the_reports():
    from quadadrc.cli import _section_ids
    from quadadrc.reports.sections import SECTION_IDS
    assert _section_ids() == list(SECTION_IDS)
