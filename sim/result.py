"""Simulation result: time, named columns and metadata; saved as CSV + JSON without loss."""

from __future__ import annotations

import csv
import functools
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
        """Write ``NAME.csv`` (17 significant digits: floats round-trip exactly) and ``NAME.json``."""
        csv_path = Path(csv_path)
        json_path = csv_path.with_suffix(".json")
        names = list(self.columns)
        data = np.column_stack([np.asarray(self.columns[n], float) for n in names])
        with open(csv_path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in data:
                w.writerow([repr(float(v)) for v in row])
        meta = dict(self.metadata) | {"columns": names}
        json_path.write_text(json.dumps(meta, indent=2, sort_keys=False, default=_json_default))
        return csv_path, json_path

    @classmethod
    def load(cls, csv_path: str | Path) -> "SimResult":
        """Read a result written by :meth:`save`."""
        csv_path = Path(csv_path)
        meta = json.loads(csv_path.with_suffix(".json").read_text())
        with open(csv_path, newline="") as fh:
            rows = list(csv.reader(fh))
        names = rows[0]
        data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=float).reshape(-1, len(names))
        meta.pop("columns", None)
        return cls(columns={n: data[:, i] for i, n in enumerate(names)}, metadata=meta)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
