"""The report's figures (reports/figures.py): an SVG beside every PNG, heat maps rasterised
inside it and small, one style per controller in every figure, heat-map text at 9 pt or
more as the page shows it. Fast: short runs and synthetic grids, no report."""

from __future__ import annotations

import json
import math
import re
from types import SimpleNamespace
from xml.etree import ElementTree

import matplotlib.pyplot as plt
import numpy as np
import pytest

from quadadrc.analysis.studies.cases import simulate
from quadadrc.analysis.studies.claims import LABELS
from quadadrc.controllers import CONTROLLERS
from quadadrc.outdir import MANIFEST, OutputDir
from quadadrc.reports import figures as F


@pytest.fixture(scope="module")
def runs():
    """Short Case-1 runs of two controllers that coincide (BP-LADRC and LADRC)."""
    return {n: simulate(case=1, controller=n, t_final=1.0) for n in ("ladrc", "bp-ladrc")}


def _campaign_rows():
    """Rows of a 5 x 4 grid campaign, values of several magnitudes (as the report's)."""
    rows = []
    for i, load in enumerate([0.0, 1.5, 3.0, 4.5, 6.0]):
        for j, scale in enumerate([0.4, 0.7, 1.0, 2.0]):
            rows.append({"status": "ok" if (i, j) != (4, 0) else "failed",
                         "params": {"load_mass": load, "w0_scale": scale},
                         "metrics": {"phi": {"overshoot": 10.0 * (i + 1) / (j + 1),
                                             "iae": 0.0123 * (i + 1) * (j + 2)},
                                     "z": {"settling_time": 1.234 + 0.5 * i - 0.1 * j}}})
    return rows


METRICS = {"roll overshoot": ("phi", "overshoot", 1.0, "%"),
           "altitude settling time": ("z", "settling_time", 1.0, "s"),
           "roll IAE": ("phi", "iae", 180 / math.pi, "deg·s")}


def _fake_map(shift: float, n: int = 21):
    a = np.radians(np.linspace(-60, 60, n))
    P, T = np.meshgrid(a, a)
    return SimpleNamespace(phi=a, theta=a, max_real=np.abs(P) - 0.6 + shift + 0.1 * T,
                           admissible=(np.abs(P) + np.abs(T)) < 1.9)


def _svg_width_in(text: str) -> float:
    return float(re.search(r'<svg[^>]*\swidth="([\d.]+)pt"', text).group(1)) / 72


def _font_sizes(text: str) -> list[float]:
    """Every text's font size in the SVG (text kept as text: svg.fonttype none); the
    viewBox is in pt, so a size in user units is one in pt."""
    return [float(v) for v in re.findall(r"font-size:\s*([\d.]+)px", text)]


def test_a_figure_is_written_as_png_and_svg(runs, tmp_path):
    png = tmp_path / "outputs.png"
    got = F.plot_outputs({LABELS[n]: r for n, r in runs.items()}, png, "outputs")
    assert got == png                                 # the PNG's path, as before
    svg = png.with_suffix(".svg")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    root = ElementTree.fromstring(svg.read_bytes())
    assert root.tag.endswith("svg")
    text = svg.read_text()
    assert "<text" in text and "BP-LADRC" in text    # text stays text (selectable, small)
    assert "sans-serif" in text                       # with a generic family to fall back on
    assert not list(tmp_path.glob(".*.part"))         # written atomically: no temporary left


@pytest.mark.slow          # two figures drawn (2 s): the full suite runs it
def test_the_svg_is_the_same_file_for_the_same_figure(runs, tmp_path):
    a, b = tmp_path / "a" / "f.png", tmp_path / "b" / "f.png"
    for p in (a, b):
        p.parent.mkdir()
        F.plot_errors({LABELS[n]: r for n, r in runs.items()}, p, "errors")
    assert a.with_suffix(".svg").read_bytes() == b.with_suffix(".svg").read_bytes()


def test_a_figure_path_that_is_not_png_gets_no_sibling(runs, tmp_path):
    F.plot_lifts(runs["ladrc"], tmp_path / "lifts.svg", "lifts", 60.0)
    F.plot_lifts(runs["ladrc"], tmp_path / "lifts.pdf", "lifts", 60.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lifts.pdf", "lifts.svg"]


@pytest.mark.slow
def test_the_svg_is_in_the_manifest_so_a_rerun_may_replace_it(runs, tmp_path):
    for _ in range(2):
        out = OutputDir(tmp_path)
        out.check_tree(folders=("figures",))          # the second time: both files ours
        F.plot_outputs({LABELS[n]: r for n, r in runs.items()},
                       out.path("figures/case1/outputs.png"), "outputs")
    files = json.loads((tmp_path / MANIFEST).read_text())["files"]
    assert {"figures/case1/outputs.png", "figures/case1/outputs.svg"} <= set(files)


@pytest.mark.parametrize("which", ["robustness", pytest.param("stability_maps",
                                                              marks=pytest.mark.slow), "maps"])
def test_a_heat_map_svg_embeds_a_raster_and_is_small(tmp_path, which):
    png = tmp_path / f"{which}.png"
    if which == "robustness":
        F.plot_robustness(_campaign_rows(), "load_mass", "w0_scale", METRICS, png, "campaign",
                          xlabel="load [kg]", ylabel="ω0 scale [-]")
    elif which == "stability_maps":
        F.plot_stability_maps({(LABELS[c], k): _fake_map(0.1 * i)
                               for i, c in enumerate(("bp-aladrc", "ladrc", "dsadrc"))
                               for k in ("paper model, paper allocation",
                                         "rigid body, paper allocation",
                                         "rigid body, decoupled allocation",
                                         "paper model, decoupled allocation")}, png, "maps")
    else:
        w0s, wcs = np.linspace(5, 80, 16), np.linspace(1, 10, 13)
        Z = np.add.outer(w0s, wcs)
        F.plot_maps({"phase margin": (Z, "deg"), "bandwidth": (Z / 3, "rad/s")}, w0s, wcs,
                    png, "maps")
    text = png.with_suffix(".svg").read_text()
    assert "<image" in text and "data:image/png;base64" in text      # rasterised inside
    assert png.with_suffix(".svg").stat().st_size < 400_000
    # every text of a heat map at MIN_LABEL_PT or more as the page shows the SVG
    width = _svg_width_in(text)
    sizes = _font_sizes(text)
    assert sizes and min(F.displayed_pt(s, width) for s in sizes) >= F.MIN_LABEL_PT, \
        (width, sorted(set(sizes)))


def test_heat_map_cell_values_are_shown_and_fit_their_cells(tmp_path):
    seen = {}

    def keep(fig, path, dpi=110):
        seen["fig"] = fig
        return path

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(F, "_save", keep)
        F.plot_robustness(_campaign_rows(), "load_mass", "w0_scale", METRICS,
                          tmp_path / "r.png", "campaign")
    fig = seen["fig"]
    try:
        fig.draw_without_rendering()
        r = fig.canvas.get_renderer()
        for ax in fig.axes:
            cells = [t for t in ax.texts if t.get_text()]
            if not cells:
                continue                                  # a colour bar
            assert len(cells) == 19                       # 20 cells, one failed (blank)
            cell = abs(ax.transData.transform((1, 0))[0] - ax.transData.transform((0, 0))[0])
            for t in cells:
                assert t.get_fontsize() >= F.MIN_LABEL_PT
                assert t.get_window_extent(r).width <= cell
        width = fig.get_size_inches()[0] + 2 * F.PAD_IN
        assert F.displayed_pt(F.MIN_LABEL_PT, width) >= F.MIN_LABEL_PT
    finally:
        plt.close(fig)


def test_the_label_arithmetic():
    # natural size up to the column (1050 CSS px = 10.94 in at 96 px/in), scaled down beyond
    assert F.displayed_pt(9, 10.84) == 9
    assert F.displayed_pt(12, 2 * 10.9375) == pytest.approx(6)
    assert F.displayed_pt(7, 15.6) < 5                 # the old 3-panel robustness map
    for w in np.linspace(2, 30, 57):
        s = F.label_pt(w)
        assert F.displayed_pt(s, w) >= 9
        assert s == 9 or F.displayed_pt(s - 0.5, w) < 9       # the least such size
    assert F.label_pt(F.MAX_WIDTH_IN + 2 * F.PAD_IN) == 9        # the widest figsize used


def test_every_registry_controller_has_its_own_style():
    pairs = {n: (F.style_for(n).color, F.style_for(n).linestyle) for n in CONTROLLERS}
    assert len(set(pairs.values())) == len(pairs)
    for n in CONTROLLERS:
        assert F.style_for(LABELS.get(n, n)) == F.style_for(n) == F.CONTROLLER_STYLES[n]
        assert F.style_for(n).color not in ("k", "black", "#000000", F.NEUTRAL)
    # a name the toolkit does not know: deterministic, a colour no known controller has
    mine = F.style_for("my-controller")
    assert mine == F.style_for("my-controller")
    assert mine.color not in {F.style_for(n).color for n in CONTROLLERS}
    st = F.styles_for(["a", "b", "c", "d", "e", "f", "LADRC"])
    assert len({s.color for s in st.values()}) == 7    # none shares a colour in one figure


def _lines_by_label(fig) -> dict:
    return {ln.get_label(): ln for ax in fig.axes for ln in ax.get_lines()}


def test_a_controller_has_the_same_style_in_two_figures(runs, tmp_path):
    figs = []

    def keep(fig, path, dpi=110):
        figs.append(fig)
        return path

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(F, "_save", keep)
        F.plot_outputs({LABELS[n]: r for n, r in runs.items()}, tmp_path / "o.png", "o")
        F.plot_channel_runs({"panel": dict(runs)}, "z", tmp_path / "c.png", "c")  # by name
    try:
        a, b = (_lines_by_label(f) for f in figs)
        for n in runs:
            la, lb = a[LABELS[n]], b[n]
            for get in ("get_color", "get_linestyle", "get_linewidth", "get_zorder"):
                assert getattr(la, get)() == getattr(lb, get)(), (n, get)
            assert la.get_color() == F.style_for(n).color
        # BP-LADRC on LADRC (the Case-2 problem): dashed, drawn above the solid LADRC
        assert a["LADRC"].get_linestyle() == "-" and a["BP-LADRC"].get_linestyle() == "--"
        assert a["BP-LADRC"].get_zorder() > a["LADRC"].get_zorder()
        # references stay black
        assert a["reference"].get_color() == "k"
    finally:
        for f in figs:
            plt.close(f)


def test_legends_list_the_controllers_in_one_order(runs, tmp_path):
    figs = []

    def keep(fig, path, dpi=110):
        figs.append(fig)
        return path

    r = runs["ladrc"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(F, "_save", keep)
        F.plot_outputs({"LADRC": r, "mine": r, "BP-ALADRC": r}, tmp_path / "o.png", "o")
        F.plot_errors({"BP-ALADRC": r, "LADRC": r, "mine": r}, tmp_path / "e.png", "e")
    try:
        texts = [[t.get_text() for t in f.axes[0].get_legend().get_texts()] for f in figs]
        assert texts[0] == ["reference", "BP-ALADRC", "LADRC", "mine"]
        assert texts[1] == ["BP-ALADRC", "LADRC", "mine"]
    finally:
        for f in figs:
            plt.close(f)


def test_a_users_svg_beside_a_figure_is_refused_before_the_work(tmp_path):
    """An output folder checks a figure's PNG with the SVG written beside it: a file of the
    user's under that name is refused (not overwritten), and --force replaces both."""
    from quadadrc.validation import InputError
    (tmp_path / "fig.svg").write_text("<svg>the user's</svg>")
    with pytest.raises(InputError, match="fig.svg exists and was not written by quadadrc"):
        OutputDir(tmp_path).check("fig.png")
    out = OutputDir(tmp_path, force=True)
    out.path("fig.png")
    files = json.loads((tmp_path / MANIFEST).read_text())["files"]
    assert {"fig.png", "fig.svg"} <= set(files)
