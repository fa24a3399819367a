"""Figures of simulated trajectories. Angles are shown in degrees (labelled); data stay in SI.

Every figure saved as ``x.png`` is also saved as ``x.svg`` beside it (the HTML page shows the
SVG: text stays text, heat maps and meshes are embedded rasters). Each controller has one
style (:data:`CONTROLLER_STYLES`, :func:`style_for`) in every figure; references and bounds
are black or grey. Heat-map text is sized for the page's column (:func:`displayed_pt`).
"""

from __future__ import annotations

import math
import textwrap
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..analysis.studies.claims import LABELS
from ..model.dynamics import CHANNELS
from ..outdir import atomic_target

__all__ = ["plot_outputs", "plot_errors", "plot_lifts", "plot_disturbance_responses",
           "plot_time_optimal",
           "CHANNEL_LABELS", "Style", "CONTROLLER_STYLES", "CONTROLLER_ORDER", "style_for",
           "styles_for", "displayed_pt", "label_pt", "COLUMN_PX", "MIN_LABEL_PT"]

CHANNEL_LABELS = {"z": ("altitude z", "m", 1.0), "phi": ("roll φ", "deg", 180 / math.pi),
                  "theta": ("pitch θ", "deg", 180 / math.pi),
                  "psi": ("yaw ψ", "deg", 180 / math.pi)}


# --- one style per controller ---------------------------------------------------------------

@dataclass(frozen=True)
class Style:
    """How one series is drawn: ``kw()`` gives the keywords of ``Axes.plot``."""

    color: str
    linestyle: str | tuple
    linewidth: float = 1.5
    zorder: float = 2.0
    marker: str | None = None

    def kw(self, **over) -> dict:
        kw = {"color": self.color, "linestyle": self.linestyle, "linewidth": self.linewidth,
              "zorder": self.zorder}
        if self.marker:
            kw |= {"marker": self.marker, "markevery": 0.1, "markersize": 4.5}
        return kw | over


# Okabe-Ito colours (colour-blind safe); black is kept for references and bounds. The solid
# curves lie lowest and the thickest lowest of all, the dashed ones above them: where two
# controllers coincide (Case 2: BP-LADRC on LADRC) both stay visible.
_BY_NAME = {
    "bp-aladrc": Style("#D55E00", "-", 2.4, 2.00),                       # vermillion
    "ladrc": Style("#0072B2", "-", 1.4, 2.10),                           # blue
    "dsadrc": Style("#009E73", (0, (7.0, 2.0, 1.5, 2.0)), 1.6, 2.20),    # bluish green
    "bp-ladrc": Style("#CC79A7", (0, (3.5, 2.2)), 1.7, 2.30),            # reddish purple
    "bp-aladrc-nomass": Style("#56B4E9", (0, (1.2, 1.4)), 1.9, 2.40),    # sky blue
}
# The legends' order (the case studies' own): the paper's controller first.
CONTROLLER_ORDER = ("bp-aladrc", "bp-aladrc-nomass", "bp-ladrc", "ladrc", "dsadrc")
# Registry name and display label (analysis.studies.claims.LABELS) alike.
CONTROLLER_STYLES: dict[str, Style] = _BY_NAME | {LABELS[n]: s for n, s in _BY_NAME.items()}
_KNOWN = {k.strip().lower(): n for n in _BY_NAME for k in (n, LABELS.get(n, n))}

# Anything else (a user's controller, a tuning, a channel): colours none of the controllers
# has (Okabe-Ito orange; Tol's wine, teal, indigo, olive; brown), four dash patterns; slot i
# takes colour i % 6 and pattern i % 4 (12 distinct pairs).
_FALLBACK_COLOURS = ("#E69F00", "#882255", "#44AA99", "#332288", "#999933", "#8C510A")
_FALLBACK_DASHES: tuple = ("-", (0, (5.0, 1.8)), (0, (1.5, 1.5)), (0, (6.0, 1.5, 1.5, 1.5)))
_SLOTS = 12
NEUTRAL = "0.35"        # bounds and limits (grey); references are black


def _slot(i: int) -> Style:
    return Style(_FALLBACK_COLOURS[i % 6], _FALLBACK_DASHES[i % 4], 1.5, 2.5)


def _controller(label) -> str | None:
    """The registry name a label stands for (name or display label), None if none."""
    return _KNOWN.get(str(label).strip().lower())


def style_for(name) -> Style:
    """The style of a controller, by registry name or display label (case ignored): the same
    in every figure. Any other name gets a fallback style, chosen by a hash of the name
    (deterministic), whose colour no known controller has."""
    return styles_for([name])[name]


def styles_for(labels: Iterable) -> dict:
    """label -> Style for the series of one figure: a known controller its own style; the
    others a fallback each, by a hash of the label (CRC-32: the same in every run), moved to
    the next slot whose colour no other label of the figure has (past six of them: the next
    slot not taken)."""
    out: dict = {}
    colours: set[str] = set()
    taken: set[int] = set()
    for lab in labels:
        name = _controller(lab)
        if name is not None:
            out[lab] = _BY_NAME[name]
            continue
        start = zlib.crc32(str(lab).encode()) % _SLOTS
        order = [(start + k) % _SLOTS for k in range(_SLOTS)]
        pick = next((i for i in order if _slot(i).color not in colours),
                    next((i for i in order if i not in taken), start))
        out[lab] = _slot(pick)
        colours.add(out[lab].color)
        taken.add(pick)
    return out


def _ordered_styles(labels: Iterable) -> dict:
    """label -> Style for series that are not controllers (channels, rotors, starts): the
    fallback slots in order, a distinct colour and dash pattern each, each a little thinner
    than the one before (drawn above it): coinciding curves stay visible."""
    return {lab: Style(s.color, s.linestyle, max(1.0, 2.0 - 0.3 * i), 2.5 + 0.01 * i)
            for i, lab in enumerate(labels) for s in (_slot(i),)}


def _rank(label) -> float:
    name = _controller(label)
    return CONTROLLER_ORDER.index(name) if name in CONTROLLER_ORDER else len(CONTROLLER_ORDER)


def _series(ax, x, y, key, style: Style, label=None, **over):
    """One series drawn in its style; ``key`` (a controller's name or label) orders it in
    the legend (see :func:`_legend`)."""
    line, = ax.plot(x, y, label=key if label is None else label, **style.kw(**over))
    line._quadadrc_rank = _rank(key)      # read by _legend
    return line


def _legend(ax, **kw):
    """``ax.legend`` with the series entries (drawn by :func:`_series`) in the controllers'
    order (:data:`CONTROLLER_ORDER`, then the others as drawn); references and bounds keep
    their places."""
    handles, labels = ax.get_legend_handles_labels()
    slots = [i for i, h in enumerate(handles) if hasattr(h, "_quadadrc_rank")]
    ranked = sorted(slots, key=lambda i: handles[i]._quadadrc_rank)
    order = list(range(len(handles)))
    for s, r in zip(slots, ranked, strict=True):
        order[s] = r
    return ax.legend([handles[i] for i in order], [labels[i] for i in order], **kw)


# --- sizes: text on the page ----------------------------------------------------------------

COLUMN_PX = 1050        # the HTML column: body max-width 1100 CSS px, less a margin (img border)
CSS_PX_PER_IN = 96      # an SVG W in wide is W * 72 pt = W * 96 CSS px at its natural size
MIN_LABEL_PT = 9.0      # the least size of heat-map text as shown
PAD_IN = 0.12           # savefig's pad around the tight bounding box, each side
# The widest figsize shown at its natural size: 10.6 + 2 * 0.12 in = 1041 CSS px <= 1050.
MAX_WIDTH_IN = 10.6


def displayed_pt(size_pt: float, width_in: float, column_px: float = COLUMN_PX) -> float:
    """The size in pt (CSS, 1 pt = 4/3 px) at which text of ``size_pt`` in a saved figure
    ``width_in`` wide shows on the page.

    The SVG is ``width_in * 72`` pt = ``width_in * 96`` CSS px wide; the page (``img
    {max-width: 100%}``) shows it at that width, or at the column's ``column_px`` when wider
    (never enlarged), so text scales by ``min(1, column_px / (96 * width_in))``. The PNG,
    ``width_in * dpi`` px at dpi 110, shows text at ``size_pt * 110/96 * min(1, column_px /
    (110 * width_in))``, never smaller: the SVG's figure is the bound.

    >>> displayed_pt(9, 10.0)          # 960 px: natural size
    9.0
    >>> round(displayed_pt(9, 15.6), 2)   # 1498 px shown at 1050 px
    6.31
    """
    return size_pt * min(1.0, column_px / (CSS_PX_PER_IN * width_in))


def label_pt(width_in: float, minimum: float = MIN_LABEL_PT,
             column_px: float = COLUMN_PX) -> float:
    """The least font size (to 0.5 pt) that shows at ``minimum`` pt or more in a saved
    figure ``width_in`` wide (:func:`displayed_pt`).

    >>> label_pt(10.84), label_pt(15.6)
    (9.0, 13.0)
    """
    size = math.ceil(2 * minimum / min(1.0, column_px / (CSS_PX_PER_IN * width_in))) / 2
    while displayed_pt(size, width_in, column_px) < minimum:     # rounding
        size += 0.5
    return size


def _saved_width(figsize_w: float) -> float:
    """The saved width [in] of a figure laid out within its figsize (constrained layout):
    at most the figsize plus the pad on both sides."""
    return figsize_w + 2 * PAD_IN


# --- saving ---------------------------------------------------------------------------------

SVG_RASTER_DPI = 150    # the resolution of the rasterised artists inside the SVG


def _save(fig, path: Path, dpi: int = 110) -> Path:
    """Save ``fig`` to ``path`` (atomically) and, for a ``.png``, to the ``.svg`` beside it
    (an output folder checks and records both when it hands out the PNG's path:
    ``outdir.SIBLINGS``); close it."""
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower() or "png"
    targets = [(p, fmt, dpi)]
    if fmt == "png":
        targets.append((p.with_suffix(".svg"), "svg", SVG_RASTER_DPI))
    frame = None
    try:
        for target, f, d in targets:
            extra = {"metadata": {"Date": None}} if f == "svg" else {}
            # svg: text as text (small, selectable; a generic family to fall back on), ids
            # from the content alone (the same figure, the same file), rasters inline
            with plt.rc_context({"svg.fonttype": "none", "svg.hashsalt": "quadadrc",
                                 "svg.image_inline": True}), atomic_target(target) as tmp:
                # "tight": titles and legends stay inside the saved frame, whatever the layout.
                fig.savefig(tmp, dpi=d, format=f, pad_inches=PAD_IN, **extra,
                            bbox_inches="tight" if frame is None else frame)
            if frame is None and len(targets) > 1:
                # the layout and the frame are the same in every format: found once (each
                # "tight" save draws the figure twice, and the layout is half of a draw)
                frame = fig.get_tightbbox(fig.canvas.get_renderer()).padded(PAD_IN)
                fig.set_layout_engine("none")
    finally:
        plt.close(fig)
    return path


def _finish(fig, axes, path: Path) -> Path:
    for ax in axes[2:]:
        ax.set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def _grid(title: str):
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    return fig, axes.ravel()


# --- trajectories ---------------------------------------------------------------------------

def _reference(ax, t, y, label="reference", **over):
    kw = {"color": "k", "linestyle": "--", "linewidth": 1.2, "zorder": 1.8} | over
    return ax.plot(t, y, label=label, **kw)


def plot_outputs(results: dict, path: Path, title: str) -> Path:
    """Outputs of every controller against the reference, one axes per channel. A run that
    ended early (status not ok) is marked with × where it ended and says so in the legend."""
    fig, axes = _grid(title)
    longest = max(results.values(), key=lambda r: r.t[-1])
    st = styles_for(results)
    for ax, ch in zip(axes, CHANNELS, strict=True):
        name, unit, k = CHANNEL_LABELS[ch]
        _reference(ax, longest.t, longest[f"{ch}_ref"] * k)
        for key, r in results.items():
            label = key if r.ok else f"{key} ({r.status} at {r.t[-1]:.2f} s)"
            _series(ax, r.t, r[ch] * k, key, st[key], label=label)
            if not r.ok:
                ax.plot(r.t[-1], r[ch][-1] * k, "x", color=st[key].color, ms=9, mew=2,
                        zorder=3)
        ax.set_ylabel(f"{name} [{unit}]")
        _legend(ax, loc="best", fontsize=8)
    return _finish(fig, axes, path)


def plot_errors(results: dict, path: Path, title: str, t_from: float = 0.0) -> Path:
    """Tracking errors (reference - output) per channel, from ``t_from`` on."""
    fig, axes = _grid(title)
    st = styles_for(results)
    for ax, ch in zip(axes, CHANNELS, strict=True):
        name, unit, k = CHANNEL_LABELS[ch]
        for key, r in results.items():
            sel = r.t >= t_from
            _series(ax, r.t[sel], (r[f"{ch}_ref"][sel] - r[ch][sel]) * k, key, st[key])
        ax.axhline(0.0, color="k", lw=0.8, zorder=1.8)
        ax.set_ylabel(f"error in {name} [{unit}]")
        _legend(ax, loc="upper right", fontsize=8)
    return _finish(fig, axes, path)


ROTORS = ("L1", "L2", "L3", "L4")


def plot_lifts(result, path: Path, title: str, lift_max: float) -> Path:
    """Rotor lifts with the saturation limits and the hover lift at the final attitude."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for n, s in _ordered_styles(ROTORS).items():
        ax.plot(result.t, result[n], label=n, **s.kw())
    ax.axhline(lift_max, color=NEUTRAL, ls=":", lw=1.3, label=f"limit {lift_max:g} N")
    ax.axhline(0.0, color=NEUTRAL, ls=":", lw=1.3)
    c = np.cos(result["phi"][-1]) * np.cos(result["theta"][-1])
    g = result.metadata["vehicle"]["g"]
    hold = result["total_mass"][-1] * g / (4 * c)
    ax.axhline(hold, color="k", ls="--", lw=1.0,
               label=f"m g / (4 cos φ cos θ) = {hold:.1f} N at t_final")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("rotor lift [N]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    return _save(fig, path)


def plot_noise(result, path: Path, title: str) -> Path:
    """The held disturbance sequence per channel (Case Study 2, the paper's Figure 6)."""
    fig, axes = _grid(title)
    units = {"d_z": "m/s²", "d_phi": "rad/s²", "d_theta": "rad/s²", "d_psi": "rad/s²"}
    for ax, (n, unit) in zip(axes, units.items(), strict=True):
        ax.step(result.t, result[n], where="post", lw=0.6, color="0.2")
        ax.set_ylabel(f"{n} [{unit}]")
    return _finish(fig, axes, path)


def plot_gains(result, path: Path, title: str) -> Path:
    """Adapted PD gains relative to their initial values (the paper's Figure 9)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True, sharex=True)
    fig.suptitle(title)
    for ch, s in _ordered_styles(CHANNELS).items():
        name = CHANNEL_LABELS[ch][0]
        axes[0].plot(result.t, result[f"kp_hat_{ch}"] / result[f"kp_hat_{ch}"][0], label=name,
                     **s.kw())
        axes[1].plot(result.t, result[f"kd_hat_{ch}"] / result[f"kd_hat_{ch}"][0], label=name,
                     **s.kw())
    axes[0].set_ylabel("k̂p / kp0 [-]")
    axes[1].set_ylabel("k̂d / kd0 [-]")
    for ax in axes:
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_leso_gains(results: dict, path: Path, title: str) -> Path:
    """LESO gains chosen by the BP network, relative to the nominal [3w0, 3w0², w0³]: the
    controller's colour, one dash pattern per gain (β1 solid, β2 dashed, β3 dotted)."""
    fig, axes = _grid(title)
    st = styles_for(results)
    for ax, ch in zip(axes, CHANNELS, strict=True):
        for key, r in results.items():
            for k, ls in zip((1, 2, 3), ("-", (0, (4.0, 2.0)), (0, (1.2, 1.5))), strict=True):
                b = r[f"beta{k}_{ch}"]
                _series(ax, r.t, b / b[0], key, st[key], label=f"{key} β{k}", linestyle=ls,
                        linewidth=0.8 * st[key].linewidth)
        ax.set_ylabel(f"β / β0, {CHANNEL_LABELS[ch][0]} [-]")
        _legend(ax, fontsize=8, ncol=2)
    return _finish(fig, axes, path)


def plot_mass(results: dict, path: Path, title: str) -> Path:
    """True total mass against each controller's mass value (the paper's Figure 10)."""
    fig, ax = plt.subplots(figsize=(10, 3.8), constrained_layout=True)
    first = next(iter(results.values()))
    _reference(ax, first.t, first["total_mass"], label="true total mass m(t)", linewidth=1.5)
    st = styles_for(results)
    for key, r in results.items():
        _series(ax, r.t, r["mass_hat"], key, st[key], label=f"{key}: mass value m̂")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("mass [kg]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    _legend(ax, fontsize=8)
    return _save(fig, path)


# --- linear analysis ------------------------------------------------------------------------

_GREEN, _RED = "#009E73", "#D55E00"      # Okabe-Ito bluish green and vermillion


def plot_bode(loops: dict, margins: dict, path: Path, title: str) -> Path:
    """Bode plot of each channel's loop L(jw) (in LADRC's colour) with the phase margin
    (green) and the gain margin (red) marked, each with its value written beside it."""
    w = np.logspace(-1, 3, 800)
    fig, axes = plt.subplots(2, 4, figsize=(MAX_WIDTH_IN, 5.6), sharex=True,
                             constrained_layout=True)
    fig.suptitle(title)
    line = style_for("ladrc").kw(linewidth=1.4)
    for j, ch in enumerate(CHANNELS):
        resp = loops[ch](1j * w)
        mag = 20 * np.log10(np.abs(resp))
        ph = np.degrees(np.unwrap(np.angle(resp)))
        if ph[np.argmin(np.abs(w - 1.0))] > 0:   # show the branch through -180 deg
            ph -= 360
        m = margins[ch]
        a0, a1 = axes[0, j], axes[1, j]
        a0.semilogx(w, mag, **line)
        a0.axhline(0, color="k", lw=0.8)
        a1.semilogx(w, ph, **line)
        a1.axhline(-180, color="k", lw=0.8)
        if m["gain_crossover_rad_s"]:
            wg = m["gain_crossover_rad_s"]
            a0.axvline(wg, color=NEUTRAL, ls=":", lw=1)
            a1.axvline(wg, color=NEUTRAL, ls=":", lw=1)
            a1.annotate(f"PM {m['phase_margin_deg']:.1f}°", (wg, -180 + m["phase_margin_deg"]),
                        xytext=(5, 5), textcoords="offset points", fontsize=8, color=_GREEN)
            a1.plot([wg, wg], [-180, -180 + m["phase_margin_deg"]], "-", color=_GREEN, lw=2.2)
        if m["phase_crossover_rad_s"] and m["gain_margin_db"] is not None:
            wp = m["phase_crossover_rad_s"]
            a0.plot([wp, wp], [0, -m["gain_margin_db"]], "-", color=_RED, lw=2.2)
            a0.annotate(f"GM {m['gain_margin_db']:.1f} dB", (wp, -m["gain_margin_db"]),
                        xytext=(5, -12), textcoords="offset points", fontsize=8, color=_RED)
        a0.set_title(CHANNEL_LABELS[ch][0])
        a0.set_ylabel("|L| [dB]")
        a1.set_ylabel("∠L [deg]")
        a1.set_xlabel("frequency ω [rad/s]")
        for ax in (a0, a1):
            ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path, dpi=100)


def plot_margin_vs_ratio(curves: dict, path: Path, title: str, xlabel: str,
                         marks: dict | None = None, logx: bool = False) -> Path:
    """Phase margin against the input-gain ratio b/b0 (or a physical parameter)."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for (label, (x, pm)), s in zip(curves.items(), _ordered_styles(curves).values(),
                                   strict=True):
        ax.plot(x, pm, label=label, **s.kw())
    for label, xv in (marks or {}).items():
        ax.axvline(xv, color="k", ls=":", lw=1)
        ax.annotate(label, (xv, ax.get_ylim()[1]), xytext=(3, -12), textcoords="offset points",
                    fontsize=8)
    ax.axhline(0, color="k", lw=0.8)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("phase margin [deg]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_maps(maps: dict, w0s, wcs, path: Path, title: str) -> Path:
    """Contour maps over (w0, wc): one panel per entry of ``maps`` (name -> (Z, unit)); the
    filled contours rasterised in the SVG, every text at least MIN_LABEL_PT as shown."""
    w = min(5.0 * len(maps), MAX_WIDTH_IN)
    fs = label_pt(_saved_width(w))
    fig, axes = plt.subplots(1, len(maps), figsize=(w, 4), constrained_layout=True)
    fig.suptitle(title, fontsize=max(fs, 12))
    for ax, (name, (Z, unit)) in zip(np.atleast_1d(axes), maps.items(), strict=True):
        cs = ax.contourf(wcs, w0s, Z, levels=14, cmap="viridis", rasterized=True)
        ax.contour(wcs, w0s, Z, levels=cs.levels, colors="k", linewidths=0.3)
        cb = fig.colorbar(cs, ax=ax)
        cb.set_label(f"{name} [{unit}]", fontsize=fs)
        cb.ax.tick_params(labelsize=fs)
        ax.set_xlabel("ωc [rad/s]", fontsize=fs)
        ax.set_ylabel("ω0 [rad/s]", fontsize=fs)
        ax.tick_params(labelsize=fs)
        ax.plot(wcs, 5 * np.asarray(wcs), "w--", lw=1, label="ω0 = 5 ωc")
        ax.set_ylim(min(w0s), max(w0s))
        ax.set_title(name, fontsize=max(fs, 11))
        ax.legend(fontsize=fs, loc="upper left")
    return _save(fig, path, dpi=100)


def plot_discrete_limits(ratios, limits: dict, path: Path, title: str, hi: float) -> Path:
    """Largest stable w0 Ts of the sampled loop against w0/wc, one line per discretisation;
    ``hi`` the top of the search (what the allowed bandwidths reach: a limit beyond it is
    drawn there, labelled)."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for (label, vals), s in zip(limits.items(), _ordered_styles(limits).values(), strict=True):
        v = np.array([np.nan if x is None else x for x in vals], float)
        ax.plot(ratios, v, marker="o", label=label, **s.kw())     # the limits found only
        beyond = [r for r, x in zip(ratios, vals, strict=True) if x is None]
        if beyond:             # stable up to the largest w0 Ts the allowed bandwidths reach
            ax.plot(beyond, [hi] * len(beyond), "^", ms=10, mfc="white",
                    color=s.color, label=f"{label}: no limit below {hi:g}")
    ax.axhline(hi, color=NEUTRAL, ls="--", lw=1,
               label=f"top of the search: the allowed bandwidths (ω0 Ts = {hi:g})")
    ax.axhline(2.0, color="k", ls=":", lw=1, label="Euler observer alone: ω0 Ts < 2")
    ax.set_xlabel("ω0 / ωc [-]")
    ax.set_ylabel("largest stable ω0 Ts [-]")
    ax.set_ylim(0, hi * 1.12)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


# --- Lyapunov -------------------------------------------------------------------------------

def plot_hist(values: dict, path: Path, title: str, xlabel: str) -> Path:
    """Histogram of sampled quantities (signed log scale, shared bins), one series per label."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    tr = {k: np.sign(v) * np.log10(1 + np.abs(np.asarray(v))) for k, v in values.items()}
    top = max(np.abs(v).max() for v in tr.values()) * 1.05 + 0.05
    bins = np.linspace(-top, top, 101)
    for (label, v), s in zip(tr.items(), _ordered_styles(tr).values(), strict=True):
        # the stub asks for Sequence[float]; hist takes any 1-D array of edges
        ax.hist(v, bins=bins, alpha=0.55, color=s.color,  # type: ignore[arg-type]
                label=label)
    ax.axvline(0, color="k", lw=1)
    ax.set_xlabel(xlabel + "  [sign(v) log10(1 + |v|)]")
    ax.set_ylabel("samples")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_V(series: dict, path: Path, title: str) -> Path:
    """V(t) along trajectories (log scale)."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for (label, (t, V)), s in zip(series.items(), _ordered_styles(series).values(),
                                  strict=True):
        ax.semilogy(t, np.maximum(V, 1e-12), label=label, **s.kw())
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("V [-]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_roa(plane, level: float, path: Path, title: str) -> Path:
    """The roll-pitch plane (other states at the equilibrium): where the nonlinear V_P' is
    negative on a grid, and the slice x^T P x <= level of the region estimate, in degrees
    (the grid's points rasterised in the SVG)."""
    G, ok, Ps = plane
    w, V = np.linalg.eigh(Ps)
    a = np.linspace(0, 2 * np.pi, 400)
    E = V @ (np.sqrt(level / w)[:, None] * np.vstack([np.cos(a), np.sin(a)]))
    d = np.degrees(G)
    fig, ax = plt.subplots(figsize=(6, 5.5), constrained_layout=True)
    ax.scatter(d[ok, 0], d[ok, 1], s=6, c="#0072B2", alpha=0.45, label="V_P' < 0",
               rasterized=True)
    ax.scatter(d[~ok, 0], d[~ok, 1], s=6, c="#882255", alpha=0.7, label="V_P' ≥ 0",
               rasterized=True)
    ax.plot(np.degrees(E[0]), np.degrees(E[1]), "k-", lw=1.8, label="region estimate (slice)")
    ax.set_xlabel("roll error φ [deg]")
    ax.set_ylabel("pitch error θ [deg]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right", markerscale=2)
    return _save(fig, path)


# --- heat maps ------------------------------------------------------------------------------

def _cell_texts(ax, Z, fmts=(".3g", ".2g"), fontsize: float = MIN_LABEL_PT, cmap=None,
                norm=None):
    """Annotate each finite cell of the image ``Z`` on ``ax`` with its value, at ``fontsize``
    (never smaller): the first format of ``fmts`` whose texts fit within their cells (after
    the layout), black on light cells and white on dark ones."""
    texts = []
    for i in range(Z.shape[0]):
        for j in range(Z.shape[1]):
            if np.isfinite(Z[i, j]):
                rgba = cmap(norm(Z[i, j])) if cmap is not None and norm is not None else None
                lum = (0.2126 * rgba[0] + 0.7152 * rgba[1] + 0.0722 * rgba[2]
                       if rgba is not None else 0.0)
                texts.append((i, j, ax.text(j, i, "", ha="center", va="center",
                                            fontsize=fontsize,
                                            color="k" if lum > 0.5 else "w")))
    return texts, fmts


def _fit_cell_texts(fig, panels) -> None:
    """Set each panel's cell texts to the longest format that fits the cells' width."""
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    for ax, Z, (texts, fmts) in panels:
        x0, _ = ax.transData.transform((0, 0))
        x1, _ = ax.transData.transform((1, 0))
        cell = abs(x1 - x0)
        for f in fmts:
            for i, j, t in texts:
                t.set_text(format(Z[i, j], f))
            widest = max((t.get_window_extent(renderer).width for _, _, t in texts),
                         default=0.0)
            if widest <= 0.92 * cell:
                break


def plot_robustness(rows: list, xkey: str, ykey: str, metrics: dict, path: Path,
                    title: str, xlabel: str | None = None, ylabel: str | None = None) -> Path:
    """Mean of each metric over a two-parameter grid of a campaign (failed cells blank).

    Up to three panels a row, the figure within the column (``MAX_WIDTH_IN``), so the cells'
    values (3 significant digits, 2 where 3 do not fit) and every other text show at
    ``MIN_LABEL_PT`` or more (:func:`label_pt`); the cells rasterised in the SVG."""
    xs = sorted({r["params"][xkey] for r in rows})
    ys = sorted({r["params"][ykey] for r in rows})
    n = len(metrics)
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    w = min(MAX_WIDTH_IN, 3.7 * ncols + 0.6)
    fs = label_pt(_saved_width(w))
    fig, axes = plt.subplots(nrows, ncols, figsize=(w, 3.9 * nrows + 0.5), squeeze=False,
                             sharey=True, constrained_layout=True)
    fig.suptitle(title, fontsize=max(fs, 12))
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    panels = []
    cmap = plt.get_cmap("viridis")
    for idx, (ax, (label, (ch, m, k, unit))) in enumerate(zip(flat[:n], metrics.items(),
                                                                    strict=True)):
        Z = np.full((len(ys), len(xs)), np.nan)
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                vals = [r["metrics"][ch][m] for r in rows if r.get("status") == "ok"
                        and r["params"][xkey] == xv and r["params"][ykey] == yv
                        and r["metrics"][ch][m] is not None]
                if vals:
                    Z[i, j] = k * float(np.mean(vals))
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap=cmap, interpolation="nearest",
                       rasterized=True)
        panels.append((ax, Z, _cell_texts(ax, Z, fontsize=fs, cmap=cmap, norm=im.norm)))
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.tick_params(labelsize=fs)
        ax.set_xlabel(xlabel or xkey, fontsize=fs)
        if idx % ncols == 0:
            ax.set_ylabel(ylabel or ykey, fontsize=fs)
        ax.set_title(label, fontsize=max(fs, 11))
        cb = fig.colorbar(im, ax=ax, location="bottom", shrink=0.9, aspect=25)
        cb.set_label(unit, fontsize=fs)
        cb.ax.tick_params(labelsize=fs)
    _fit_cell_texts(fig, panels)
    return _save(fig, path)


def plot_stability_maps(maps: dict, path: Path, title: str, mark=(45.0, 35.0)) -> Path:
    """Largest real part of the closed-loop poles over held (roll, pitch), one panel per map.

    ``maps``: label -> StabilityMap, or (row label, column label) -> StabilityMap for a grid
    of panels (the column labels above the top row, the row labels at the left). One colour
    scale centred at 0 (blue stable, red unstable); the stability boundary (0 contour) in
    black; hatched grey where no equilibrium exists within the rotor limits; ``mark`` (deg)
    is the Case-1 attitude. The figure stays within the column (``MAX_WIDTH_IN``), every text
    at ``MIN_LABEL_PT`` or more as shown; the meshes rasterised in the SVG.
    """
    keys = list(maps)
    if all(isinstance(k, tuple) for k in keys):
        rows = list(dict.fromkeys(k[0] for k in keys))
        cols = list(dict.fromkeys(k[1] for k in keys))
    else:
        rows, cols = [""], keys
        maps = {("", k): v for k, v in maps.items()}
    vals = np.concatenate([m.max_real[np.isfinite(m.max_real)] for m in maps.values()])
    lo, hi = min(vals.min(), -0.1), max(vals.max(), 0.1)
    norm = TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi)
    panel = min(3.1, (MAX_WIDTH_IN - 2.0) / len(cols))
    w = max(panel * len(cols) + 2.0, 6.5)
    fs = label_pt(_saved_width(w))
    fig, axes = plt.subplots(len(rows), len(cols),
                             figsize=(w, max(panel * len(rows) + 1.9, 5.2)),
                             squeeze=False, sharex=True, sharey=True, constrained_layout=True)
    fig.suptitle(title, fontsize=max(fs, 11))
    im = None
    titled: set = set()
    for i, rlab in enumerate(rows):
        for j, clab in enumerate(cols):
            ax = axes[i, j]
            m = maps.get((rlab, clab))
            if m is None:
                ax.set_visible(False)
                continue
            P, T = np.degrees(m.phi), np.degrees(m.theta)
            im = ax.pcolormesh(P, T, np.ma.masked_invalid(m.max_real), cmap="RdBu_r", norm=norm,
                               shading="nearest", rasterized=True)
            bad = ~m.admissible
            if bad.any():
                ax.contourf(P, T, bad.astype(float), levels=[0.5, 1.5], colors="none",
                            hatches=["////"])
                ax.contour(P, T, bad.astype(float), levels=[0.5], colors="0.4", linewidths=0.6)
            if (m.max_real[m.admissible] > 0).any() and (m.max_real[m.admissible] < 0).any():
                ax.contour(P, T, np.where(m.admissible, m.max_real, np.nan), levels=[0.0],
                           colors="k", linewidths=1.6)
            if mark is not None:
                ax.plot(*mark, marker="*", color="gold", mec="k", ms=11, ls="none")
            if j not in titled:               # the column's label above its first panel
                titled.add(j)
                ax.set_title(textwrap.fill(str(clab), 22), fontsize=fs)
            if i == len(rows) - 1 or maps.get((rows[i + 1], clab)) is None:
                ax.set_xlabel("roll φ [deg]", fontsize=fs)
                ax.xaxis.set_tick_params(labelbottom=True)
            if j == 0 or maps.get((rlab, cols[j - 1])) is None:
                ax.set_ylabel((f"{rlab}\n" if rlab else "") + "pitch θ [deg]", fontsize=fs)
                ax.yaxis.set_tick_params(labelleft=True)
            ax.tick_params(labelsize=fs)
            ax.set_aspect("equal")
    assert im is not None     # maps is not empty (vals) and every key of it is a panel
    cb = fig.colorbar(im, ax=axes, shrink=0.8)
    cb.set_label("largest real part of the\nclosed-loop poles [1/s] (> 0: unstable)",
                 fontsize=fs)
    cb.ax.tick_params(labelsize=fs)
    handles = [Line2D([], [], color="k", lw=1.6, label="stability boundary"),
               Patch(facecolor="none", edgecolor="0.4", hatch="////",
                     label="no equilibrium within the rotor limits")]
    if mark is not None:
        handles.append(Line2D([], [], marker="*", color="gold", mec="k", ms=11, ls="none",
                              label="Case-1 attitude"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=fs)
    return _save(fig, path)


# --- disturbances, limit cycles, tuning, physics --------------------------------------------

def plot_disturbance_responses(study, path: Path, title: str) -> Path:
    """One row per scenario of a DisturbanceStudy: the altitude error [m] and the error of
    the attitude channel that moved most [deg] (where no angle moved by 1e-6 rad: the cable
    angle, or the total lift), every controller overlaid; the scenario's label above each
    row."""
    scen = list(dict.fromkeys(d.scenario for d in study.deviations))
    ctrls = list(dict.fromkeys(d.controller for d in study.deviations))
    st = styles_for(ctrls)
    fig, axes = plt.subplots(len(scen), 2, figsize=(MAX_WIDTH_IN, 2.3 * len(scen) + 0.8),
                             sharex=True, squeeze=False, constrained_layout=True)
    fig.suptitle(title)
    for i, s in enumerate(scen):
        att = max(("phi", "theta", "psi"),
                  key=lambda ch: max(study.get(s, c).peak[ch] for c in ctrls))
        moved = max(study.get(s, c).peak[att] for c in ctrls) > 1e-6
        for j in (0, 1):
            ax = axes[i, j]
            for c in ctrls:
                r = study.results[(s, c)]
                if j == 0 or moved:
                    ch = "z" if j == 0 else att
                    name, unit, k = CHANNEL_LABELS[ch]
                    y, ylabel = (r[ch] - r[f"{ch}_ref"]) * k, f"{name} error [{unit}]"
                elif "cable_beta" in r.columns:     # nothing tilts: show the swing
                    y = np.where(np.isnan(r["payload_x"]), np.nan, np.degrees(r["cable_beta"]))
                    ylabel = "cable angle β [deg]"
                else:                               # nothing tilts: show the lifts' sum
                    y = r["L1"] + r["L2"] + r["L3"] + r["L4"]
                    ylabel = "total lift [N]"
                _series(ax, r.t, y, c, st[c], linewidth=st[c].linewidth * 0.8)
            if j == 0 or moved:
                ax.axhline(0.0, color="k", lw=0.6, zorder=1.8)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_title(study.labels[s], loc="left", fontsize=9, pad=13)
            if i == 0 and j == 1:
                _legend(ax, fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    return _save(fig, path)


def plot_describing_function(items: list, path: Path, title: str) -> Path:
    """Nyquist curves H(jw) of the loops the saturation sees, with the locus -1/N(A) of the
    allocation's describing function and the predicted limit cycles (x). ``items``: (label,
    ChannelLimitCycles)."""
    # heavy: `quadadrc simulate` imports this module (its metrics' labels), never control
    import control
    fig, axes = plt.subplots(1, len(items), figsize=(min(5.6 * len(items), MAX_WIDTH_IN), 4.6),
                             squeeze=False, constrained_layout=True)
    fig.suptitle(title)
    w = np.geomspace(0.3, 300, 3000)
    h_style = {"color": _FALLBACK_COLOURS[3], "linewidth": 1.4}     # indigo: no controller's
    for ax, (label, c) in zip(axes[0], items, strict=True):
        H = np.squeeze(c.loop(1j * w))
        ax.plot(H.real, H.imag, label="H(jω)", **h_style)
        A = np.geomspace(1.0001 * c.threshold, 100 * c.threshold, 400)
        N = np.array([control.describing_function(c.nonlinearity, a) for a in A])
        loc = -1.0 / N
        ax.plot(loc.real, loc.imag, "-", color=NEUTRAL, lw=2.2,
                label="−1/N(A), A from the threshold up")
        for cyc in c.cycles:
            n = control.describing_function(c.nonlinearity, cyc.amplitude)
            ax.plot((-1 / n).real, (-1 / n).imag, "kx", ms=10, mew=2, zorder=3,
                    label=f"cycle: A = {cyc.amplitude:.3g}, ω = {cyc.frequency_rad_s:.3g} rad/s")
        ax.plot(-1, 0, "k+", ms=8)
        ax.set_xlim(-3.5, 1.0)
        ax.set_ylim(-2.5, 2.5)
        ax.set_xlabel("Re")
        ax.set_ylabel("Im")
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    return _save(fig, path)


def plot_cycle_runs(checks: list, path: Path, title: str) -> Path:
    """u of the simulated starts of each CycleCheck (one axes each), the predicted cycle's
    amplitude as dashed lines around the last quarter's mean."""
    fig, axes = plt.subplots(len(checks), 1, figsize=(10, 2.6 * len(checks) + 0.6),
                             squeeze=False, constrained_layout=True)
    fig.suptitle(title)
    for ax, c in zip(axes[:, 0], checks, strict=True):
        for ((a, *_), r), s in zip(zip(c.starts, c.results, strict=True),
                                   _ordered_styles(range(len(c.results))).values(),
                                   strict=True):
            ax.plot(r.t, r[f"u_{c.channel}"], label=f"start at u ≈ {a:.3g}",
                    **s.kw())
        if c.predicted:
            r = c.results[-1]
            m = float(np.mean(r[f"u_{c.channel}"][r.t >= 0.75 * r.t[-1]]))
            for sgn in (1, -1):
                ax.axhline(m + sgn * c.predicted[0].amplitude, color="k", ls="--", lw=1,
                           label="predicted amplitude" if sgn == 1 else None)
        ax.set_ylabel(f"u_{c.channel} [b0 units]")
        ax.set_title(f"{c.label}: {CHANNEL_LABELS[c.channel][0]}", loc="left", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel("time t [s]")
    return _save(fig, path)


def plot_channel_runs(panels: dict, ch: str, path: Path, title: str) -> Path:
    """One channel (with its reference) of several runs, one axes per panel: ``panels`` maps
    a panel title to {label: SimResult}; a label keeps its style in every panel."""
    fig, axes = plt.subplots(1, len(panels), figsize=(min(5.6 * len(panels), MAX_WIDTH_IN),
                                                      3.8),
                             squeeze=False, constrained_layout=True)
    fig.suptitle(title)
    name, unit, k = CHANNEL_LABELS[ch]
    st = styles_for(dict.fromkeys(lab for runs in panels.values() for lab in runs))
    for ax, (ptitle, runs) in zip(axes[0], panels.items(), strict=True):
        first = next(iter(runs.values()))
        _reference(ax, first.t, first[f"{ch}_ref"] * k, linewidth=1.1)
        for label, r in runs.items():
            _series(ax, r.t, r[ch] * k, label, st[label])
        ax.set_title(ptitle, fontsize=10)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(True, alpha=0.3)
        _legend(ax, fontsize=8, loc="best")
    return _save(fig, path)


def plot_time_optimal(bound, runs: dict, path: Path, title: str) -> Path:
    """The time-optimal manoeuvre (outputs, black) beside controllers' runs (one style each)
    per channel, the 2 % bands shaded from the settling-time bound on, and the optimal lifts
    (bang-bang) below. ``bound`` is an ``analysis.min_time.MinimumTime``; ``runs`` maps a
    label to a ``SimResult``."""
    fig = plt.figure(figsize=(MAX_WIDTH_IN, 7.2), constrained_layout=True)
    gs = fig.add_gridspec(3, 2, height_ratios=(1, 1, 0.9))
    axes = [fig.add_subplot(gs[i // 2, i % 2]) for i in range(4)]
    ax_l = fig.add_subplot(gs[2, :])
    fig.suptitle(title)
    a, s = bound.arrival, bound.settling
    names = a.state_names
    t_end = max(3.0, 1.6 * (s.t_rest if s is not None and s.t_rest else a.time))
    st = styles_for(runs)
    for ax, ch in zip(axes, CHANNELS, strict=True):
        label, unit, k = CHANNEL_LABELS[ch]
        for lab, r in runs.items():
            keep = r.t <= t_end
            _series(ax, r.t[keep], r[ch][keep] * k, lab, st[lab],
                    linewidth=st[lab].linewidth * 0.85)
        if ch in bound.targets:
            ref, b = bound.targets[ch] * k, bound.band[ch] * k
            ax.axhline(ref, color="k", ls="--", lw=0.8, label="reference")
            if s is not None:
                ax.fill_between([s.time, t_end], ref - b, ref + b, color="0.85", lw=0,
                                label="2 % band from the bound")
                ax.axvline(s.time, color="0.4", ls=":", lw=1)
        ax.plot(a.t, a.states[:, names.index(ch)] * k, color="k", lw=2.0, zorder=1.9,
                label="time-optimal arrival")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.set_xlim(0, t_end)
        ax.set_xlabel("t [s]")
    _legend(axes[0], fontsize=8, loc="lower right")
    tl = np.repeat(a.t, 2)[1:-1]
    for j, sj in enumerate(_ordered_styles(ROTORS).values()):
        ax_l.plot(tl, np.repeat(a.lifts[:, j], 2), label=f"L{j + 1}", **sj.kw())
    ax_l.axhline(bound.lift_max, color=NEUTRAL, ls=":", lw=1.3,
                 label=f"limit {bound.lift_max:g} N")
    ax_l.axhline(0.0, color=NEUTRAL, ls=":", lw=1.3)
    ax_l.set_xlim(0, t_end)
    ax_l.set_xlabel("t [s]")
    ax_l.set_ylabel("optimal lift [N]")
    ax_l.legend(fontsize=8, ncol=5, loc="upper right")
    return _save(fig, path)
