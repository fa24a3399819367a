"""Simulation result: time, named columns and metadata; saved as CSV + JSON without loss."""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SimResult", "EXIT_STATUSES", "LEADING_COLUMNS"]

# Exit status of a simulation: "ok"; "failed" (the integrator stopped, see metadata["failure"]);
# "diverged" (a state left the divergence bound or became non-finite); "singular" (a rigid-body
# run whose pitch passed the Euler-angle singularity limit, model.dynamics.PITCH_LIMIT).
EXIT_STATUSES = ("ok", "failed", "diverged", "singular")

LEADING_COLUMNS = ("t", "z", "phi", "theta", "psi", "z_ref", "phi_ref", "theta_ref", "psi_ref",
                   "L1", "L2", "L3", "L4", "load_mass")


@dataclass(frozen=True)
class SimResult:
    """A simulated trajectory.

    ``columns`` maps names to arrays over ``t`` (SI units, radians); ``metadata`` is plain JSON
    data (controller and its parameters, vehicle, tolerances, integrator statistics, package
    versions, seed, exit status and, on failure, where and why).

    Attributes
    ----------
    columns : dict of str to numpy.ndarray
        ``t``, the states, the signals (references, lifts, controls, estimates), one array
        each, all of one length; ``result["z"]`` reads one.
    metadata : dict
        Plain JSON data, saved beside the CSV by :meth:`save`.
    t : numpy.ndarray
        The output times [s] (``columns["t"]``).
    status : str
        The exit status: ``"ok"``, ``"failed"``, ``"diverged"`` or ``"singular"``; ``ok``
        is ``status == "ok"``.
    metrics : dict
        Per-channel step metrics (rise, settling, overshoot, steady-state error, IAE, ...),
        the control energy and the peak lift: what ``metrics.json`` and campaign rows hold.

    Examples
    --------
    >>> import numpy as np
    >>> r = SimResult(columns={"t": np.array([0.0, 1.0]), "z": np.array([0.0, 0.5])},
    ...               metadata={"status": "ok"})
    >>> float(r["z"][-1])
    0.5
    """

    columns: dict[str, np.ndarray]
    metadata: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    @property
    def status(self) -> str:
        return self.metadata.get("status", "ok")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @functools.cached_property
    def metrics(self) -> dict:
        """Per-channel step metrics, the control energy, the peak lift and the status: the
        dict ``metrics.json`` and campaign rows hold (computed once, on first use)."""
        from .metrics import trajectory_metrics
        return trajectory_metrics(self)

    def save(self, csv_path: str | Path) -> tuple[Path, Path]:
        """Write ``NAME.csv`` (17 significant digits: floats round-trip exactly) and
        ``NAME.json``, each atomically; the JSON last, carrying the CSV's row count and
        SHA-256, so a reader can tell a complete pair from a mixed or cut one."""
        from ..outdir import atomic_target, write_atomic
        csv_path = Path(csv_path)
        json_path = csv_path.with_suffix(".json")
        names = list(self.columns)
        data = np.column_stack([np.asarray(self.columns[n], float) for n in names])
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(v)) for v in row])
        body = buf.getvalue().encode()
        with atomic_target(csv_path) as tmp:
            tmp.write_bytes(body)
        meta = dict(self.metadata) | {"columns": names, "csv": {
            "file": csv_path.name, "rows": int(data.shape[0]),
            "sha256": hashlib.sha256(body).hexdigest()}}
        write_atomic(json_path, json.dumps(meta, indent=2, sort_keys=False,
                                           default=_json_default))
        return csv_path, json_path

    @classmethod
    def load(cls, csv_path: str | Path) -> "SimResult":
        """Read a result written by :meth:`save`, checked: both files through the one reader
        (regular files, size-capped, bounded numbers and nesting), the JSON's columns, row
        count and SHA-256 against the CSV, and what a run guarantees -- unique column names,
        every field a number, finite except the payload's position once its cable is cut,
        ``t`` increasing from 0, and an exit status the data agrees with (an "ok" run reaches
        its ``t_final``; another status carries its failure). A file that breaks any of
        these (a cut or mixed pair, an edit, a checksum recomputed after an edit no run could
        produce) is refused with an ``InputError`` naming the file."""
        from ..files import read_bytes, read_json
        from ..validation import InputError
        csv_path = Path(csv_path)
        json_path = csv_path.with_suffix(".json")

        def refuse(path, why):
            return InputError(f"{path}: {why}; not loaded")

        if not json_path.exists() and not json_path.is_symlink():
            raise refuse(json_path, "no such file (a result is a CSV and its JSON)")
        meta = read_json(json_path, "result metadata", MAX_METADATA_BYTES)
        info = meta.get("csv") if isinstance(meta, dict) else None
        names = meta.get("columns") if isinstance(meta, dict) else None
        if not isinstance(info, dict) or not isinstance(names, list) or \
                not isinstance(info.get("rows"), int) or not isinstance(info.get("sha256"), str):
            raise refuse(json_path, "no row count and checksum of its CSV (written by an older "
                                    "quadadrc or by hand)")
        if not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
            dup = next((n for n in names if names.count(n) > 1), None)
            raise refuse(json_path, f"its columns are not unique names (column {dup!r} "
                                    "appears twice)" if dup is not None else
                                    "its columns are not names")
        body = read_bytes(csv_path, "result CSV", MAX_CSV_BYTES)
        if hashlib.sha256(body).hexdigest() != info["sha256"]:
            raise refuse(csv_path, f"its SHA-256 differs from the one {json_path.name} "
                                   "records (cut, replaced or edited since it was written)")
        try:
            rows = list(csv.reader(io.StringIO(body.decode())))
        except (UnicodeDecodeError, csv.Error) as exc:
            raise refuse(csv_path, f"not a CSV quadadrc writes ({type(exc).__name__})") from None
        if not rows or rows[0] != names:
            raise refuse(csv_path, f"its header differs from the columns {json_path.name} lists")
        if len(rows) - 1 != info["rows"]:
            raise refuse(csv_path, f"{len(rows) - 1} rows, {json_path.name} records "
                                   f"{info['rows']}")
        if any(len(r) != len(names) for r in rows[1:]):
            raise refuse(csv_path, "a row has another number of fields than the header")
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:]],
                            dtype=float).reshape(-1, len(names))
        except ValueError:
            raise refuse(csv_path, "a field is not a number") from None
        why = _not_a_run(names, data, meta)
        if why is not None:
            raise refuse(csv_path, why)
        meta.pop("columns", None)
        meta.pop("csv", None)
        return cls(columns={n: data[:, i] for i, n in enumerate(names)}, metadata=meta)


MAX_METADATA_BYTES = 64 << 20       # a result's JSON is tens of kB
MAX_CSV_BYTES = 16 << 30            # a run's CSV: at most MAX_RESULT_BYTES of data, as text
# Columns that a run leaves NaN where they do not exist: the payload once its cable is cut.
NAN_AFTER_CUT = ("payload_x", "payload_y", "payload_z")


def _not_a_run(names: list, data: np.ndarray, meta: dict) -> str | None:
    """Why ``data`` (with ``meta``) cannot be what a run wrote, or None."""
    cut = np.inf
    vehicle = meta.get("vehicle")
    if isinstance(vehicle, dict) and isinstance(vehicle.get("cable_cut_time"), (int, float)):
        cut = float(vehicle["cable_cut_time"])
    if "t" in names:
        t = data[:, names.index("t")]
        if not np.all(np.isfinite(t)):
            return "its t column is not finite"
        if len(t) and t[0] != 0.0 and "settings" in meta:
            return f"its t starts at {t[0]:g} s, not 0"
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            return f"its t does not increase (row {k + 2}: {t[k + 1]:g} s after {t[k]:g} s)"
    else:
        t = None
    status = meta.get("status", "ok")
    for j, n in enumerate(names):
        col = data[:, j]
        bad = ~np.isfinite(col)
        if n in NAN_AFTER_CUT and t is not None:
            bad &= ~(np.isnan(col) & (t >= cut))
        if status != "ok" and len(col):     # what a run that stopped did not compute
            bad[-1] &= not np.isnan(col[-1])
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            return f"column {n!r} holds {col[k]} at row {k + 2}; a run writes finite numbers"
    if status not in EXIT_STATUSES:
        return f"its status {status!r} is not one of {', '.join(EXIT_STATUSES)}"
    settings = meta.get("settings")
    failure = meta.get("failure")
    if status != "ok" and not isinstance(failure, dict):
        return f"its status is {status!r} but it records no failure"
    if status == "ok" and failure is not None:
        return "its status is 'ok' but it records a failure"
    if isinstance(settings, dict) and t is not None and len(t):
        tf, dt = settings.get("t_final"), settings.get("ts") or settings.get("dt_out")
        if isinstance(tf, (int, float)) and isinstance(dt, (int, float)) and dt > 0:
            if status == "ok" and abs(t[-1] - tf) > 0.5 * dt + 1e-9 * max(1.0, tf):
                return (f"its status is 'ok' but its t ends at {t[-1]:g} s, not at its "
                        f"t_final {tf:g} s")
            if t[-1] > tf + 0.5 * dt:
                return f"its t goes to {t[-1]:g} s, beyond its t_final {tf:g} s"
    return None


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
