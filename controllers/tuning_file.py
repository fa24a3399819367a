"""Tuning files: per-channel LADRC bandwidths and input gains as JSON, written by
``quadadrc tune --json`` and read by ``--tuning FILE`` (``tuning=`` in the API).

The format (``"format": "quadadrc-tuning/1"``)::

    {"format": "quadadrc-tuning/1", "controller": "ladrc",
     "channels": {"z": {"w0": 24.7, "wc": 2.33, "b0": 1.0}, "phi": {...}, ...},
     ...}                       # specs, design and checks: for the reader, not read back

Channels left out keep the controller's tuning. Nothing read is trusted: the format tag, the
channel names, the three numbers of each channel (finite, in the ranges of
``quadadrc.validation.RANGES``) are checked, and an error names the file and the field.

Examples
--------
>>> t = load_tuning({"format": "quadadrc-tuning/1",
...                  "channels": {"z": {"w0": 20.0, "wc": 4.0, "b0": 1.0}}})
>>> t["z"].kp
16.0
"""

from __future__ import annotations

from pathlib import Path

from ..files import read_json
from ..model.dynamics import CHANNELS
from ..validation import InputError
from .base import ChannelTuning

__all__ = ["TUNING_FORMAT", "load_tuning", "MAX_TUNING_BYTES"]

TUNING_FORMAT = "quadadrc-tuning/1"
MAX_TUNING_BYTES = 1 << 20          # a tuning file is a few hundred bytes


def load_tuning(spec) -> dict:
    """{channel: ChannelTuning} from a tuning file (a path), its dict, or an object with
    ``as_dict()`` (``analysis.spec_tuning.SpecTuning``)."""
    where = "tuning"
    if hasattr(spec, "as_dict"):
        spec = spec.as_dict()
    if isinstance(spec, (str, Path)):
        where = f"tuning file {spec}"
        spec = read_json(spec, "tuning file", MAX_TUNING_BYTES)
    if not isinstance(spec, dict):
        raise InputError(f"{where} must be a JSON object with 'format' and 'channels'")
    if spec.get("format") != TUNING_FORMAT:
        raise InputError(f"{where}: format = {spec.get('format')!r}; expected "
                         f"{TUNING_FORMAT!r} (write it with `quadadrc tune --json`)")
    chans = spec.get("channels")
    if not isinstance(chans, dict) or not chans:
        raise InputError(f"{where}: channels must be a non-empty object of channels")
    out = {}
    for ch, v in chans.items():
        if ch not in CHANNELS:
            raise InputError(f"{where}: channels.{ch} is not a channel; allowed: "
                             + ", ".join(CHANNELS))
        if not isinstance(v, dict) or set(v) != {"w0", "wc", "b0"}:
            raise InputError(f"{where}: channels.{ch} must have exactly w0, wc and b0")
        try:
            out[ch] = ChannelTuning(**v)
        except InputError as exc:
            raise InputError(f"{where}: channels.{ch}.{exc}") from None
    return out
