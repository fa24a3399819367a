"""Figures of simulated trajectories. Angles are shown in degrees (labelled); data stay in SI.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..model.dynamics import CHANNELS
from ..outdir import atomic_target

__all__ = ["plot_outputs", "plot_errors", "plot_lifts", "plot_disturbance_responses",
           "plot_time_optimal",
           "CHANNEL_LABELS"]

CHANNEL_LABELS = {"z": ("altitude z", "m", 1.0), "phi": ("roll φ", "deg", 180 / math.pi),
                  "theta": ("pitch θ", "deg", 180 / math.pi),
                  "psi": ("yaw ψ", "deg", 180 / math.pi)}


def _grid(title: str):
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    return fig, axes.ravel()


def _save(fig, path: Path, dpi: int = 110) -> Path:
    try:
        with atomic_target(path) as tmp:
            # "tight": titles and legends stay inside the saved frame, whatever the layout.
            fig.savefig(tmp, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png",
                        bbox_inches="tight", pad_inches=0.12)
    finally:
        plt.close(fig)
    return path


def _finish(fig, axes, path: Path) -> Path:
    for ax in axes[2:]:
        ax.set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def plot_outputs(results: dict, path: Path, title: str) -> Path:
    """Outputs of every controller against the reference, one axes per channel. A run that
    ended early (status not ok) is marked with × where it ended and says so in the legend."""
    fig, axes = _grid(title)
    longest = max(results.values(), key=lambda r: r.t[-1])
    for ax, ch in zip(axes, CHANNELS, strict=True):
        name, unit, k = CHANNEL_LABELS[ch]
        ax.plot(longest.t, longest[f"{ch}_ref"] * k, "k--", lw=1.2, label="reference")
        for label, r in results.items():
            if not r.ok:
                label = f"{label} ({r.status} at {r.t[-1]:.2f} s)"
            line, = ax.plot(r.t, r[ch] * k, lw=1.5, label=label)
            if not r.ok:
                ax.plot(r.t[-1], r[ch][-1] * k, "x", color=line.get_color(), ms=9, mew=2)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(loc="best", fontsize=8)
    return _finish(fig, axes, path)


def plot_errors(results: dict, path: Path, title: str, t_from: float = 0.0) -> Path:
    """Tracking errors (reference - output) per channel, from ``t_from`` on."""
    fig, axes = _grid(title)
    for ax, ch in zip(axes, CHANNELS, strict=True):
        name, unit, k = CHANNEL_LABELS[ch]
        for label, r in results.items():
            sel = r.t >= t_from
            ax.plot(r.t[sel], (r[f"{ch}_ref"][sel] - r[ch][sel]) * k, lw=1.2, label=label)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel(f"error in {name} [{unit}]")
        ax.legend(loc="upper right", fontsize=8)
    return _finish(fig, axes, path)


def plot_lifts(result, path: Path, title: str, lift_max: float) -> Path:
    """Rotor lifts with the saturation limits and the hover lift at the final attitude."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for n in ("L1", "L2", "L3", "L4"):
        ax.plot(result.t, result[n], lw=1.4, label=n)
    ax.axhline(lift_max, color="r", ls=":", lw=1.2, label=f"limit {lift_max:g} N")
    ax.axhline(0.0, color="r", ls=":", lw=1.2)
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
        ax.step(result.t, result[n], where="post", lw=0.6)
        ax.set_ylabel(f"{n} [{unit}]")
    return _finish(fig, axes, path)


def plot_gains(result, path: Path, title: str) -> Path:
    """Adapted PD gains relative to their initial values (the paper's Figure 9)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True, sharex=True)
    fig.suptitle(title)
    for ch in CHANNELS:
        name = CHANNEL_LABELS[ch][0]
        axes[0].plot(result.t, result[f"kp_hat_{ch}"] / result[f"kp_hat_{ch}"][0], label=name)
        axes[1].plot(result.t, result[f"kd_hat_{ch}"] / result[f"kd_hat_{ch}"][0], label=name)
    axes[0].set_ylabel("k̂p / kp0 [-]")
    axes[1].set_ylabel("k̂d / kd0 [-]")
    for ax in axes:
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_leso_gains(results: dict, path: Path, title: str) -> Path:
    """LESO gains chosen by the BP network, relative to the nominal [3w0, 3w0², w0³]."""
    fig, axes = _grid(title)
    for ax, ch in zip(axes, CHANNELS, strict=True):
        for label, r in results.items():
            for k, ls in zip((1, 2, 3), ("-", "--", ":"), strict=True):
                b = r[f"beta{k}_{ch}"]
                ax.plot(r.t, b / b[0], ls, lw=1.2, label=f"{label} β{k}")
        ax.set_ylabel(f"β / β0, {CHANNEL_LABELS[ch][0]} [-]")
        ax.legend(fontsize=7, ncol=2)
    return _finish(fig, axes, path)


def plot_mass(results: dict, path: Path, title: str) -> Path:
    """True total mass against each controller's mass value (the paper's Figure 10)."""
    fig, ax = plt.subplots(figsize=(10, 3.8), constrained_layout=True)
    first = next(iter(results.values()))
    ax.plot(first.t, first["total_mass"], "k--", lw=1.5, label="true total mass m(t)")
    for label, r in results.items():
        ax.plot(r.t, r["mass_hat"], lw=1.4, label=f"{label}: mass value m̂")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("mass [kg]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_bode(loops: dict, margins: dict, path: Path, title: str) -> Path:
    """Bode plot of each channel's loop L(jw) with the gain and phase margins marked."""
    w = np.logspace(-1, 3, 800)
    fig, axes = plt.subplots(2, 4, figsize=(14, 6), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    for j, ch in enumerate(CHANNELS):
        resp = loops[ch](1j * w)
        mag = 20 * np.log10(np.abs(resp))
        ph = np.degrees(np.unwrap(np.angle(resp)))
        if ph[np.argmin(np.abs(w - 1.0))] > 0:   # show the branch through -180 deg
            ph -= 360
        m = margins[ch]
        a0, a1 = axes[0, j], axes[1, j]
        a0.semilogx(w, mag, lw=1.4)
        a0.axhline(0, color="k", lw=0.8)
        a1.semilogx(w, ph, lw=1.4)
        a1.axhline(-180, color="k", lw=0.8)
        if m["gain_crossover_rad_s"]:
            wg = m["gain_crossover_rad_s"]
            a0.axvline(wg, color="g", ls=":", lw=1)
            a1.axvline(wg, color="g", ls=":", lw=1)
            a1.annotate(f"PM {m['phase_margin_deg']:.1f}°", (wg, -180 + m["phase_margin_deg"]),
                        xytext=(5, 5), textcoords="offset points", fontsize=8, color="g")
            a1.plot([wg, wg], [-180, -180 + m["phase_margin_deg"]], "g-", lw=2)
        if m["phase_crossover_rad_s"] and m["gain_margin_db"] is not None:
            wp = m["phase_crossover_rad_s"]
            a0.plot([wp, wp], [0, -m["gain_margin_db"]], "r-", lw=2)
            a0.annotate(f"GM {m['gain_margin_db']:.1f} dB", (wp, -m["gain_margin_db"]),
                        xytext=(5, -12), textcoords="offset points", fontsize=8, color="r")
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
    for label, (x, pm) in curves.items():
        ax.plot(x, pm, lw=1.5, label=label)
    for label, xv in (marks or {}).items():
        ax.axvline(xv, color="k", ls=":", lw=1)
        ax.annotate(label, (xv, ax.get_ylim()[1]), xytext=(3, -12), textcoords="offset points",
                    fontsize=8)
    ax.axhline(0, color="r", lw=0.8)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("phase margin [deg]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_maps(maps: dict, w0s, wcs, path: Path, title: str) -> Path:
    """Contour maps over (w0, wc): one panel per entry of ``maps`` (name -> (Z, unit))."""
    fig, axes = plt.subplots(1, len(maps), figsize=(5 * len(maps), 4), constrained_layout=True)
    fig.suptitle(title)
    for ax, (name, (Z, unit)) in zip(np.atleast_1d(axes), maps.items(), strict=True):
        cs = ax.contourf(wcs, w0s, Z, levels=14, cmap="viridis")
        ax.contour(wcs, w0s, Z, levels=cs.levels, colors="k", linewidths=0.3)
        fig.colorbar(cs, ax=ax, label=f"{name} [{unit}]")
        ax.set_xlabel("ωc [rad/s]")
        ax.set_ylabel("ω0 [rad/s]")
        ax.plot(wcs, 5 * np.asarray(wcs), "w--", lw=1, label="ω0 = 5 ωc")
        ax.set_ylim(min(w0s), max(w0s))
        ax.set_title(name)
        ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path, dpi=100)


def plot_discrete_limits(ratios, limits: dict, path: Path, title: str, hi: float) -> Path:
    """Largest stable w0 Ts of the sampled loop against w0/wc, one line per discretisation;
    ``hi`` the top of the search (what the allowed bandwidths reach: a limit beyond it is
    drawn there, labelled)."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for label, vals in limits.items():
        v = np.array([np.nan if x is None else x for x in vals], float)
        line, = ax.plot(ratios, v, "o-", lw=1.5, label=label)      # the limits found only
        beyond = [r for r, x in zip(ratios, vals, strict=True) if x is None]
        if beyond:             # stable up to the largest w0 Ts the allowed bandwidths reach
            ax.plot(beyond, [hi] * len(beyond), "^", ms=10, mfc="white",
                    color=line.get_color(), label=f"{label}: no limit below {hi:g}")
    ax.axhline(hi, color="0.5", ls="--", lw=1,
               label=f"top of the search: the allowed bandwidths (ω0 Ts = {hi:g})")
    ax.axhline(2.0, color="k", ls=":", lw=1, label="Euler observer alone: ω0 Ts < 2")
    ax.set_xlabel("ω0 / ωc [-]")
    ax.set_ylabel("largest stable ω0 Ts [-]")
    ax.set_ylim(0, hi * 1.12)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_hist(values: dict, path: Path, title: str, xlabel: str) -> Path:
    """Histogram of sampled quantities (signed log scale, shared bins), one series per label."""
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    tr = {k: np.sign(v) * np.log10(1 + np.abs(np.asarray(v))) for k, v in values.items()}
    top = max(np.abs(v).max() for v in tr.values()) * 1.05 + 0.05
    bins = np.linspace(-top, top, 101)
    for label, v in tr.items():
        # the stub asks for Sequence[float]; hist takes any 1-D array of edges
        ax.hist(v, bins=bins, alpha=0.55, label=label)  # type: ignore[arg-type]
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
    for label, (t, V) in series.items():
        ax.semilogy(t, np.maximum(V, 1e-12), lw=1.4, label=label)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("V [-]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_roa(plane, level: float, path: Path, title: str) -> Path:
    """The roll-pitch plane (other states at the equilibrium): where the nonlinear V_P' is
    negative on a grid, and the slice x^T P x <= level of the region estimate, in degrees."""
    G, ok, Ps = plane
    w, V = np.linalg.eigh(Ps)
    a = np.linspace(0, 2 * np.pi, 400)
    E = V @ (np.sqrt(level / w)[:, None] * np.vstack([np.cos(a), np.sin(a)]))
    d = np.degrees(G)
    fig, ax = plt.subplots(figsize=(6, 5.5), constrained_layout=True)
    ax.scatter(d[ok, 0], d[ok, 1], s=6, c="tab:green", alpha=0.5, label="V_P' < 0")
    ax.scatter(d[~ok, 0], d[~ok, 1], s=6, c="tab:red", alpha=0.7, label="V_P' ≥ 0")
    ax.plot(np.degrees(E[0]), np.degrees(E[1]), "k-", lw=1.8, label="region estimate (slice)")
    ax.set_xlabel("roll error φ [deg]")
    ax.set_ylabel("pitch error θ [deg]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return _save(fig, path)


def plot_robustness(rows: list, xkey: str, ykey: str, metrics: dict, path: Path,
                    title: str, xlabel: str | None = None, ylabel: str | None = None) -> Path:
    """Mean of each metric over a two-parameter grid of a campaign (failed cells blank)."""
    xs = sorted({r["params"][xkey] for r in rows})
    ys = sorted({r["params"][ykey] for r in rows})
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.2 * len(metrics), 4),
                             constrained_layout=True)
    fig.suptitle(title)
    for ax, (label, (ch, m, k, unit)) in zip(np.atleast_1d(axes), metrics.items(), strict=True):
        Z = np.full((len(ys), len(xs)), np.nan)
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                vals = [r["metrics"][ch][m] for r in rows if r.get("status") == "ok"
                        and r["params"][xkey] == xv and r["params"][ykey] == yv
                        and r["metrics"][ch][m] is not None]
                if vals:
                    Z[i, j] = k * float(np.mean(vals))
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis")
        for i in range(len(ys)):
            for j in range(len(xs)):
                if np.isfinite(Z[i, j]):
                    ax.text(j, i, f"{Z[i, j]:.3g}", ha="center", va="center", fontsize=7,
                            color="w")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlabel(xlabel or xkey)
        ax.set_ylabel(ylabel or ykey)
        ax.set_title(label)
        fig.colorbar(im, ax=ax, label=unit)
    return _save(fig, path)


def plot_stability_maps(maps: dict, path: Path, title: str, mark=(45.0, 35.0)) -> Path:
    """Largest real part of the closed-loop poles over held (roll, pitch), one panel per map.

    ``maps``: label -> StabilityMap, or (row label, column label) -> StabilityMap for a grid
    of panels. One colour scale centred at 0 (blue stable, red unstable); the stability
    boundary (0 contour) in black; hatched grey where no equilibrium exists within the rotor
    limits; ``mark`` (deg) is the Case-1 attitude.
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
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(max(3.3 * len(cols) + 1.6, 6.5),
                                                            max(3.0 * len(rows) + 0.9, 5.2)),
                             squeeze=False, sharex=True, sharey=True, constrained_layout=True)
    fig.suptitle(title)
    im = None
    for i, rlab in enumerate(rows):
        for j, clab in enumerate(cols):
            ax = axes[i, j]
            m = maps.get((rlab, clab))
            if m is None:
                ax.set_visible(False)
                continue
            P, T = np.degrees(m.phi), np.degrees(m.theta)
            im = ax.pcolormesh(P, T, np.ma.masked_invalid(m.max_real), cmap="RdBu_r", norm=norm,
                               shading="nearest")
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
            ax.set_title(clab if not rlab else f"{rlab}\n{clab}", fontsize=9)
            if i == len(rows) - 1:
                ax.set_xlabel("roll φ [deg]")
            if j == 0:
                ax.set_ylabel("pitch θ [deg]")
            ax.set_aspect("equal")
    assert im is not None     # maps is not empty (vals) and every key of it is a panel
    fig.colorbar(im, ax=axes, shrink=0.8,
                 label="largest real part of the\nclosed-loop poles [1/s] (> 0: unstable)")
    handles = [Line2D([], [], color="k", lw=1.6, label="stability boundary"),
               Patch(facecolor="none", edgecolor="0.4", hatch="////",
                     label="no equilibrium within the rotor limits")]
    if mark is not None:
        handles.append(Line2D([], [], marker="*", color="gold", mec="k", ms=11, ls="none",
                              label="Case-1 attitude"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    return _save(fig, path)


def plot_disturbance_responses(study, path: Path, title: str) -> Path:
    """One row per scenario of a DisturbanceStudy: the altitude error [m] and the error of
    the attitude channel that moved most [deg] (where no angle moved by 1e-6 rad: the cable
    angle, or the total lift), every controller overlaid; the scenario's label above each
    row."""
    scen = list(dict.fromkeys(d.scenario for d in study.deviations))
    ctrls = list(dict.fromkeys(d.controller for d in study.deviations))
    fig, axes = plt.subplots(len(scen), 2, figsize=(11, 2.3 * len(scen) + 0.8),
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
                ax.plot(r.t, y, lw=1.1, label=c)
            if j == 0 or moved:
                ax.axhline(0.0, color="k", lw=0.6)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_title(study.labels[s], loc="left", fontsize=9, pad=13)
            if i == 0 and j == 1:
                ax.legend(fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    return _save(fig, path)



def plot_describing_function(items: list, path: Path, title: str) -> Path:
    """Nyquist curves H(jw) of the loops the saturation sees, with the locus -1/N(A) of the
    allocation's describing function and the predicted limit cycles (x). ``items``: (label,
    ChannelLimitCycles)."""
    # heavy: `quadadrc simulate` imports this module (its metrics' labels), never control
    import control
    fig, axes = plt.subplots(1, len(items), figsize=(5.6 * len(items), 4.6), squeeze=False,
                             constrained_layout=True)
    fig.suptitle(title)
    w = np.geomspace(0.3, 300, 3000)
    for ax, (label, c) in zip(axes[0], items, strict=True):
        H = np.squeeze(c.loop(1j * w))
        ax.plot(H.real, H.imag, lw=1.4, label="H(jω)")
        A = np.geomspace(1.0001 * c.threshold, 100 * c.threshold, 400)
        N = np.array([control.describing_function(c.nonlinearity, a) for a in A])
        loc = -1.0 / N
        ax.plot(loc.real, loc.imag, "r-", lw=2.2, label="−1/N(A), A from the threshold up")
        for cyc in c.cycles:
            n = control.describing_function(c.nonlinearity, cyc.amplitude)
            ax.plot((-1 / n).real, (-1 / n).imag, "kx", ms=10, mew=2,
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
        for (a, *_), r in zip(c.starts, c.results, strict=True):
            ax.plot(r.t, r[f"u_{c.channel}"], lw=1.0, label=f"start at u ≈ {a:.3g}")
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
    a panel title to {label: SimResult}."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5.6 * len(panels), 3.8), squeeze=False,
                             constrained_layout=True)
    fig.suptitle(title)
    name, unit, k = CHANNEL_LABELS[ch]
    for ax, (ptitle, runs) in zip(axes[0], panels.items(), strict=True):
        first = next(iter(runs.values()))
        ax.plot(first.t, first[f"{ch}_ref"] * k, "k--", lw=1.1, label="reference")
        for label, r in runs.items():
            ax.plot(r.t, r[ch] * k, lw=1.5, label=label)
        ax.set_title(ptitle, fontsize=10)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def plot_time_optimal(bound, runs: dict, path: Path, title: str) -> Path:
    """The time-optimal manoeuvre (outputs, black) beside controllers' runs (one colour each)
    per channel, the 2 % bands shaded from the settling-time bound on, and the optimal lifts
    (bang-bang) below. ``bound`` is an ``analysis.min_time.MinimumTime``; ``runs`` maps a
    label to a ``SimResult``."""
    fig = plt.figure(figsize=(11, 7.2), constrained_layout=True)
    gs = fig.add_gridspec(3, 2, height_ratios=(1, 1, 0.9))
    axes = [fig.add_subplot(gs[i // 2, i % 2]) for i in range(4)]
    ax_l = fig.add_subplot(gs[2, :])
    fig.suptitle(title)
    a, s = bound.arrival, bound.settling
    names = a.state_names
    t_end = max(3.0, 1.6 * (s.t_rest if s is not None and s.t_rest else a.time))
    for ax, ch in zip(axes, CHANNELS, strict=True):
        label, unit, k = CHANNEL_LABELS[ch]
        for lab, r in runs.items():
            keep = r.t <= t_end
            ax.plot(r.t[keep], r[ch][keep] * k, lw=1.2, label=lab)
        if ch in bound.targets:
            ref, b = bound.targets[ch] * k, bound.band[ch] * k
            ax.axhline(ref, color="k", ls="--", lw=0.8, label="reference")
            if s is not None:
                ax.fill_between([s.time, t_end], ref - b, ref + b, color="0.85", lw=0,
                                label="2 % band from the bound")
                ax.axvline(s.time, color="0.4", ls=":", lw=1)
        ax.plot(a.t, a.states[:, names.index(ch)] * k, color="k", lw=2.0,
                label="time-optimal arrival")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.set_xlim(0, t_end)
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=8, loc="lower right")
    tl = np.repeat(a.t, 2)[1:-1]
    for j in range(4):
        ax_l.plot(tl, np.repeat(a.lifts[:, j], 2), lw=1.4, label=f"L{j + 1}")
    ax_l.axhline(bound.lift_max, color="r", ls=":", lw=1.2, label=f"limit {bound.lift_max:g} N")
    ax_l.axhline(0.0, color="r", ls=":", lw=1.2)
    ax_l.set_xlim(0, t_end)
    ax_l.set_xlabel("t [s]")
    ax_l.set_ylabel("optimal lift [N]")
    ax_l.legend(fontsize=8, ncol=5, loc="upper right")
    return _save(fig, path)
