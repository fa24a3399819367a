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
        from ..analysis.metrics import trajectory_metrics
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
        """Read a result written by :meth:`save`, checked: the JSON's columns, row count and
        SHA-256 must match the CSV, every field must be a number. Anything else (a cut or
        mixed pair, a file edited by hand, one written by a quadadrc without checksums) is
        refused with an ``InputError`` naming the file."""
        from ..validation import InputError
        csv_path = Path(csv_path)
        json_path = csv_path.with_suffix(".json")

        def refuse(path, why):
            return InputError(f"{path}: {why}; not loaded")

        try:
            meta = json.loads(json_path.read_text())
        except FileNotFoundError:
            raise refuse(json_path, "no such file (a result is a CSV and its JSON)") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise refuse(json_path, f"not readable JSON ({type(exc).__name__})") from None
        info = meta.get("csv") if isinstance(meta, dict) else None
        names = meta.get("columns") if isinstance(meta, dict) else None
        if not isinstance(info, dict) or not isinstance(names, list) or \
                not isinstance(info.get("rows"), int) or not isinstance(info.get("sha256"), str):
            raise refuse(json_path, "no row count and checksum of its CSV (written by an older "
                                    "quadadrc or by hand)")
        try:
            body = csv_path.read_bytes()
        except OSError as exc:
            raise refuse(csv_path, exc.strerror or "cannot be read") from None
        if hashlib.sha256(body).hexdigest() != info["sha256"]:
            raise refuse(csv_path, f"its SHA-256 differs from the one {json_path.name} "
                                   "records (cut, replaced or edited since it was written)")
        rows = list(csv.reader(io.StringIO(body.decode())))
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
        meta.pop("columns", None)
        meta.pop("csv", None)
        return cls(columns={n: data[:, i] for i, n in enumerate(names)}, metadata=meta)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
