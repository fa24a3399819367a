# Figures of simulated trajectories. Angles are shown in degrees (labelled); data stay in SI.

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_outputs", "plot_errors", "plot_lifts", "CHANNEL_LABELS"]

CHANNEL_LABELS = {"z": ("altitude z", "m", 1.0), "phi": ("roll φ", "deg", 180 / math.pi),
                  "theta": ("pitch θ", "deg", 180 / math.pi), "psi": ("yaw ψ", "deg", 180 / math.pi)}
CHANNELS = ("z", "phi", "theta", "psi")


def _grid(title: str):
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    return fig, axes.ravel()


def _finish(fig, axes, path: Path) -> Path:
    for ax in axes[2:]:
        ax.set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_outputs(results: dict, path: Path, title: str) -> Path:
    """Outputs of every controller against the reference, one axes per channel."""
    fig, axes = _grid(title)
    for ax, ch in zip(axes, CHANNELS):
        name, unit, k = CHANNEL_LABELS[ch]
        first = next(iter(results.values()))
        ax.plot(first.t, first[f"{ch}_ref"] * k, "k--", lw=1.2, label="reference")
        for label, r in results.items():
            ax.plot(r.t, r[ch] * k, lw=1.5, label=label)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(loc="lower right", fontsize=8)
    return _finish(fig, axes, path)


def plot_errors(results: dict, path: Path, title: str) -> Path:
    """Tracking errors (reference - output) per channel."""
    fig, axes = _grid(title)
    for ax, ch in zip(axes, CHANNELS):
        name, unit, k = CHANNEL_LABELS[ch]
        for label, r in results.items():
            ax.plot(r.t, (r[f"{ch}_ref"] - r[ch]) * k, lw=1.5, label=label)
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
