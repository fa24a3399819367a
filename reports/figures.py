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


def plot_errors(results: dict, path: Path, title: str, t_from: float = 0.0) -> Path:
    """Tracking errors (reference - output) per channel, from ``t_from`` on."""
    fig, axes = _grid(title)
    for ax, ch in zip(axes, CHANNELS):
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_noise(result, path: Path, title: str) -> Path:
    """The held disturbance sequence per channel (Case Study 2, the paper's Figure 6)."""
    fig, axes = _grid(title)
    units = {"d_z": "m/s²", "d_phi": "rad/s²", "d_theta": "rad/s²", "d_psi": "rad/s²"}
    for ax, (n, unit) in zip(axes, units.items()):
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_leso_gains(results: dict, path: Path, title: str) -> Path:
    """LESO gains chosen by the BP network, relative to the nominal [3w0, 3w0², w0³]."""
    fig, axes = _grid(title)
    for ax, ch in zip(axes, CHANNELS):
        for label, r in results.items():
            for k, ls in zip((1, 2, 3), ("-", "--", ":")):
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
