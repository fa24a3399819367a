"""External disturbances: Gaussian white noise as a zero-order-hold sequence (Case Study 2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.dynamics import DISTURBANCE_NAMES
from ..validation import InputError, checked

__all__ = ["WhiteNoise", "noise_sequence"]


@dataclass(frozen=True)
class WhiteNoise:
    """Gaussian noise N(mean, variance) on the channels' accelerations, held over ``hold`` s.

    A held sample of variance sigma^2 over h seconds has the low-frequency power spectral density
    sigma^2 h of continuous white noise; the paper gives only the variance (2.5), so the hold
    time is a stated choice. Units: m/s^2 on z, rad/s^2 on phi, theta, psi.

    Examples
    --------
    >>> WhiteNoise().hold
    0.01
    """

    variance: float = 2.5                     # (m/s^2)^2 or (rad/s^2)^2, paper Case Study 2
    mean: float = 0.0                         # m/s^2 or rad/s^2
    hold: float = 0.01                        # s, zero-order-hold interval (100 Hz)
    channels: tuple[str, ...] = DISTURBANCE_NAMES

    def __post_init__(self) -> None:
        checked("noise_variance", self.variance)
        checked("noise_mean", self.mean)
        checked("noise_hold", self.hold)
        if not isinstance(self.channels, tuple) or not all(isinstance(c, str)
                                                           for c in self.channels):
            raise InputError(f"noise channels = {self.channels!r} is not a tuple of names")
        unknown = set(self.channels) - set(DISTURBANCE_NAMES)
        if unknown:
            raise InputError(f"noise channel {sorted(unknown)[0]!r} is not known; allowed: "
                             + ", ".join(DISTURBANCE_NAMES))


def noise_sequence(noise: WhiteNoise, n: int, seed: int) -> np.ndarray:
    """(n, 4) held disturbance values from numpy's PCG64 seeded with ``seed``.

    The noise draws come from their own stream (``SeedSequence(seed).spawn``) so adding network
    weights or other random draws never changes the noise of a seed.
    """
    noise_ss = np.random.SeedSequence(seed).spawn(1)[0]
    rng = np.random.Generator(np.random.PCG64(noise_ss))
    draws = rng.normal(noise.mean, np.sqrt(noise.variance), (n, len(DISTURBANCE_NAMES)))
    mask = np.array([name in noise.channels for name in DISTURBANCE_NAMES], float)
    return draws * mask
