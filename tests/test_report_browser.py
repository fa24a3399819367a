"""The full report as a browser shows it: headless Chromium renders index.html (its scripts run),
and the test checks that every image loaded, no LaTeX source is visible (the formulas are
MathML), and every contents link has its target. Skipped, saying so, where Chromium is not
installed (Debian's `chromium`; .ci/run installs it)."""

from __future__ import annotations

import html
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
    links = re.findall(r'<a href="#([^"]+)"', dom)
    ids = set(re.findall(r'id="([^"]+)"', dom))
    assert len(links) == len(SECTION_IDS) and set(links) <= ids
    shot = tmp_path / "shot.png"
    _render(index, tmp_path / "profile2", [f"--screenshot={shot}", "--window-size=1280,3000"])
    assert shot.exists() and shot.stat().st_size > 10_000


def test_section_ids_of_the_cli_are_the_reports():
    from quadadrc.cli import _section_ids
    from quadadrc.reports.sections import SECTION_IDS
    assert _section_ids() == list(SECTION_IDS)
