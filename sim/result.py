"""Simulation result: time, named columns and metadata; saved as CSV + JSON without loss."""

from __future__ import annotations

import csv
import functools
import gzip
import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..files import gunzip, read_bytes, read_json
from ..model.dynamics import CHANNELS, LIFT_NAMES
from ..outdir import atomic_target, write_atomic
from ..validation import InputError
from .metrics import trajectory_metrics

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["SimResult", "EXIT_STATUSES", "LEADING_COLUMNS", "CHANNEL_UNITS", "metric_units",
           "column_unit"]

# Exit status of a simulation: "ok"; "failed" (the integrator stopped, see metadata["failure"]);
# "diverged" (a state left the divergence bound or became non-finite); "singular" (a rigid-body
# run whose pitch passed the Euler-angle singularity limit, model.dynamics.PITCH_LIMIT).
EXIT_STATUSES = ("ok", "failed", "diverged", "singular")

LEADING_COLUMNS = ("t", "z", "phi", "theta", "psi", "z_ref", "phi_ref", "theta_ref", "psi_ref",
                   "L1", "L2", "L3", "L4", "load_mass")

# The one unit convention of the API: SI, angles in radians. ``result.columns`` and
# ``result.metrics`` hold SI values; the CLI and the report convert angles to degrees and say
# so in their labels ("deg", "deg·s"); SimResult.plot does too (degrees=True) and labels them.
CHANNEL_UNITS = {"z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}
# The reports' names of the channels (reports/figures.py CHANNEL_LABELS; sim may not import it).
_CHANNEL_NAMES = {"z": "altitude z", "phi": "roll φ", "theta": "pitch θ", "psi": "yaw ψ"}
# SI unit of every top-level number of ``result.metrics`` besides the channels.
_RUN_METRIC_UNITS = {"control_energy": "N²·s", "peak_lift": "N",
                     "verification_deviation": "1 (scaled by the tolerances)"}


def metric_units(channel: str | None = None) -> dict[str, str]:
    """The SI unit of every number ``result.metrics[channel]`` holds (``channel`` one of z,
    phi, theta, psi), or with ``channel=None`` of the run-wide ones (control energy, peak lift,
    verification deviation).

    Angles are in radians: the IAE of a roll step is in rad·s (the CLI and the report show
    it in deg·s, labelled). The settling time is that of the 2 % band of the step, the rise
    time 10 to 90 %, the overshoot in % of the step.

    Examples
    --------
    >>> metric_units("phi")["iae"]
    'rad·s'
    >>> metric_units("z")["steady_state_error"], metric_units()["control_energy"]
    ('m', 'N²·s')
    """
    if channel is None:
        return dict(_RUN_METRIC_UNITS)
    u = _channel_unit(channel, "metric_units")
    return {"rise_time": "s", "settling_time": "s", "overshoot": "%", "steady_state_error": u,
            "iae": f"{u}·s", "itae": f"{u}·s²"}


def _channel_unit(channel: Any, who: str) -> str:
    if not isinstance(channel, str) or channel not in CHANNEL_UNITS:
        raise InputError(f"{who}: unknown channel {channel!r}; allowed channels: "
                         f"{', '.join(CHANNEL_UNITS)}")
    return CHANNEL_UNITS[channel]


# SI units of the columns a run writes, by name (column_unit); per channel as its pattern.
_COLUMN_UNITS = {"t": "s", "x": "m", "y": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s",
                 "p": "rad/s", "q": "rad/s", "r": "rad/s",
                 "load_mass": "kg", "total_mass": "kg", "mass_hat": "kg", "z_a": "m",
                 "wind_u": "m/s", "wind_v": "m/s", "wind_w": "m/s",
                 "payload_x": "m", "payload_y": "m", "payload_z": "m", "cable_tension": "N"}
for _n in ("L1", "L2", "L3", "L4"):
    _COLUMN_UNITS |= {_n: "N", f"{_n}_cmd": "N", f"noise_{_n}": "N", f"rotor_{_n}": "N"}
for _ch, _u in CHANNEL_UNITS.items():
    _COLUMN_UNITS |= {
        _ch: _u, f"{_ch}_ref": _u, f"{_ch}_meas": _u, f"noise_{_ch}_meas": _u,
        f"{_ch}_dot": f"{_u}/s", f"{_ch}_ref_dot": f"{_u}/s", f"{_ch}_ref_ddot": f"{_u}/s²",
        f"d_{_ch}": f"{_u}/s²",
        # the extended state observer: the output, its rate, the total disturbance
        f"z1_{_ch}": _u, f"z2_{_ch}": f"{_u}/s", f"z3_{_ch}": f"{_u}/s²"}
del _n, _ch, _u


def column_unit(name: str) -> str | None:
    """The SI unit of a result column, or None for a column without a fixed one (the virtual
    controls ``u_*`` are in their channel's b0 units; a controller's own states and signals
    are what it defines).

    Examples
    --------
    >>> column_unit("phi"), column_unit("vz"), column_unit("L1_cmd"), column_unit("u_z")
    ('rad', 'm/s', 'N', None)

    Also ``SimResult.column_unit`` (``result.column_unit("z")``). A ``name`` that is not text
    is an ``InputError``.
    """
    if not isinstance(name, str):
        raise InputError(f"column_unit: name = {name!r} is not a column's name; allowed: text "
                         "(a column of a result: t, z, phi, ..., L1, ...)")
    return _COLUMN_UNITS.get(name)


@dataclass(frozen=True, repr=False)
class SimResult:
    """A simulated trajectory.

    ``columns`` maps names to arrays over ``t`` (SI units, radians); ``metadata`` is plain JSON
    data (controller and its parameters, vehicle, tolerances, integrator statistics, package
    versions, seed, exit status and, on failure, where and why).

    One unit convention: everything a result holds is SI, angles in radians -- the columns
    (:func:`column_unit`, also ``result.column_unit(name)``) and the metrics
    (:func:`metric_units`, also ``result.metric_units(channel)``; a roll IAE is in rad·s).
    The CLI and the report convert angles to degrees and label them so ("deg", "deg·s");
    :meth:`plot` does too unless ``degrees=False``. ``repr(result)`` is a short summary
    (status, samples, the headline metrics with their units), never the arrays;
    :meth:`to_pandas` gives the trajectory as a DataFrame.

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
        SI: :func:`metric_units` gives the unit of every key.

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
        return trajectory_metrics(self)

    metric_units = staticmethod(metric_units)
    column_unit = staticmethod(column_unit)

    @property
    def _case(self) -> Any:
        return self.metadata.get("case")

    @property
    def _controller(self) -> str | None:
        name = self.metadata.get("controller_name")
        ctrl = self.metadata.get("controller")
        if name is None and isinstance(ctrl, dict):
            name = ctrl.get("name")
        return None if name is None else str(name)

    def _failure_note(self, limit: int = 90) -> str | None:
        """The line "failed at t = 1.2 s: REASON" (the reason cut to ``limit`` characters) of
        a run that stopped, or None."""
        if self.ok:
            return None
        failure = self.metadata.get("failure")
        if not isinstance(failure, dict):
            return self.status
        note = self.status
        if isinstance(failure.get("t"), (int, float)):
            note += f" at t = {failure['t']:.4g} s"
        reason = str(failure.get("reason") or "").strip().splitlines()
        if not reason and isinstance(failure.get("state"), str) and \
                isinstance(failure.get("value"), (int, float)):      # a divergence
            reason = [f"{failure['state']} = {failure['value']:.4g}"
                      + (f", beyond the bound {failure['bound']:.4g}"
                         if isinstance(failure.get("bound"), (int, float)) else "")]
        if reason:
            why = reason[0]
            note += ": " + (why if len(why) <= limit else why[:limit - 3] + "...")
        return note

    def _has_metric_columns(self) -> bool:
        need = ("t", *CHANNELS, *(f"{ch}_ref" for ch in CHANNELS), *LIFT_NAMES)
        return all(n in self.columns for n in need) and len(self.columns["t"]) > 0

    def __repr__(self) -> str:
        """A few lines: case, controller, status (and why it stopped), samples and time span,
        the column count, and per channel the headline metrics with their SI units.

        Examples
        --------
        >>> import quadadrc
        >>> quadadrc.simulate(1, "ladrc", t_final=1.0)    # doctest: +ELLIPSIS
        SimResult: case 1, controller 'ladrc', status ok
          201 samples, t = 0 to 1 s; 71 columns of states and signals besides t
          metrics, SI (angles in rad; the CLI and the report show degrees):
            z      rise ..., settling ..., overshoot ... %, IAE ... m·s
            phi    rise ..., settling ..., overshoot ... %, IAE ... rad·s
            theta  rise ..., settling ..., overshoot ... %, IAE ... rad·s
            psi    rise ..., settling ..., overshoot ... %, IAE ... rad·s
          control energy ... N²·s, peak lift ... N
        """
        head = [f"case {self._case}"] if self._case is not None else []
        if self._controller is not None:
            head.append(f"controller {self._controller!r}")
        head.append(f"status {self.status}")
        lines = ["SimResult: " + ", ".join(head)]
        note = self._failure_note()
        if note is not None:
            lines.append(f"  {note}")
        t = self.columns.get("t")
        others = len(self.columns) - ("t" in self.columns)
        if t is None:
            span = "no t column"
        elif len(t) == 0:
            span = "0 samples"
        else:
            span = (f"{len(t)} sample{'s' if len(t) != 1 else ''}, "
                    f"t = {float(t[0]):.4g} to {float(t[-1]):.4g} s")
        lines.append(f"  {span}; {others} column{'s' if others != 1 else ''} of states and "
                     "signals besides t")
        if self._has_metric_columns():
            m = self.metrics
            lines.append("  metrics, SI (angles in rad; the CLI and the report show degrees):")

            def f(v: float | None, unit: str) -> str:
                return "n/a" if v is None else f"{v:.4g} {unit}"

            for ch, u in CHANNEL_UNITS.items():
                c = m[ch]
                lines.append(f"    {ch:<6} rise {f(c['rise_time'], 's')}, "
                             f"settling {f(c['settling_time'], 's')}, "
                             f"overshoot {f(c['overshoot'], '%')}, IAE {f(c['iae'], u + '·s')}")
            lines.append(f"  control energy {m['control_energy']:.4g} N²·s, "
                         f"peak lift {m['peak_lift']:.4g} N")
        return "\n".join(lines)

    def _title(self) -> str:
        what = [f"case {self._case}"] if self._case is not None else []
        if self._controller is not None:
            what.append(self._controller)
        status = self.status
        failure = self.metadata.get("failure")
        if not self.ok and isinstance(failure, dict) and isinstance(failure.get("t"),
                                                                    (int, float)):
            status += f" at t = {failure['t']:.4g} s"
        return (", ".join(what) + ": " if what else "") + status

    def to_pandas(self) -> pd.DataFrame:
        """The trajectory as a :class:`pandas.DataFrame`: indexed by time ``t`` [s], one
        column per other column of the result (states and signals, same names), SI units.

        ``df.attrs`` holds ``case``, ``controller``, ``status``, ``failure`` and ``units``
        (column name to SI unit, :func:`column_unit`; the index ``t`` is in s; a column
        without a fixed unit is left out). pandas is an optional dependency
        (``pip install 'quadadrc[pandas]'``).

        Returns
        -------
        pandas.DataFrame
            A copy: changing it leaves the result as it is.

        Raises
        ------
        ImportError
            Without pandas.

        Examples
        --------
        >>> import quadadrc
        >>> df = quadadrc.simulate(1, "ladrc", t_final=1.0).to_pandas()
        >>> df.index.name, len(df), df.attrs["status"], df.attrs["units"]["phi"]
        ('t', 201, 'ok', 'rad')
        >>> df[["z", "z_ref"]].iloc[-1].round(2).tolist()
        [4.26, 6.0]
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SimResult.to_pandas needs pandas: pip install 'quadadrc[pandas]'"
                              ) from None
        names = [n for n in self.columns if n != "t"]
        df = pd.DataFrame({n: np.array(self.columns[n], copy=True) for n in names},
                          index=pd.Index(np.array(self.t, dtype=float), name="t"), columns=names)
        units = {"t": "s"} | {n: u for n in names if (u := column_unit(n)) is not None}
        failure = self.metadata.get("failure")
        df.attrs = {"case": self._case, "controller": self._controller, "status": self.status,
                    "failure": dict(failure) if isinstance(failure, dict) else None,
                    "units": units}
        return df

    def plot(self, channels: str | tuple[str, ...] | list[str] = ("z", "phi", "theta", "psi"),
             degrees: bool = True) -> Figure:
        """A figure of the outputs and their references over time, one axes per channel.

        Parameters
        ----------
        channels : str, tuple or list of str
            Which of z, phi, theta, psi (default all four, in this order), each at most once.
        degrees : bool
            Angles in degrees (the report's convention, labelled "deg"); False: radians, as
            the result holds them (labelled "rad"). The altitude is in m either way.

        Returns
        -------
        matplotlib.figure.Figure
            Not registered with pyplot (no global state; works without a display): save it
            with ``fig.savefig(path)``, or show it in a notebook. Each axes holds the output
            (solid), its reference (dashed, labelled "reference") and, for a run that
            stopped, an x where it stopped; the title names case, controller and status.

        Raises
        ------
        InputError
            ``channels`` not a name nor a tuple or list of names, a channel that is not one
            of z, phi, theta, psi, or one given twice.

        Examples
        --------
        >>> import quadadrc
        >>> fig = quadadrc.simulate(1, "ladrc", t_final=1.0).plot(("z", "phi"))
        >>> [ax.get_ylabel() for ax in fig.axes], fig.axes[-1].get_xlabel()
        (['altitude z [m]', 'roll φ [deg]'], 't [s]')
        >>> fig.get_suptitle()
        'case 1, ladrc: ok'
        """
        allowed = ", ".join(CHANNEL_UNITS)
        if not isinstance(channels, (str, tuple, list)):
            raise InputError(f"plot: channels = {channels!r} is not a channel nor a tuple or "
                             f"list of them; allowed channels: {allowed}")
        chosen = (channels,) if isinstance(channels, str) else tuple(channels)
        if not chosen:
            raise InputError(f"plot: channels is empty; allowed channels: {allowed}")
        for ch in chosen:
            _channel_unit(ch, "plot")
        repeated = next((ch for i, ch in enumerate(chosen) if ch in chosen[:i]), None)
        if repeated is not None:
            raise InputError(f"plot: channels names {repeated!r} twice; each of {allowed} at "
                             "most once")
        if not isinstance(degrees, (bool, np.bool_)):
            raise InputError(f"plot: degrees must be True or False, not {degrees!r}")
        missing = [n for n in ("t", *chosen, *(f"{ch}_ref" for ch in chosen))
                   if n not in self.columns]
        if missing:
            raise InputError(f"plot: the result has no column {missing[0]!r}")
        from matplotlib.figure import Figure
        fig = Figure(figsize=(8.0, 1.0 + 2.0 * len(chosen)), layout="constrained")
        axes = fig.subplots(len(chosen), 1, sharex=True, squeeze=False)[:, 0]
        t = self.t
        label = self._controller or "output"
        for ax, ch in zip(axes, chosen, strict=True):
            unit = CHANNEL_UNITS[ch]
            k = 1.0
            if degrees and unit == "rad":
                unit, k = "deg", 180.0 / np.pi
            y, ref = self[ch] * k, self[f"{ch}_ref"] * k
            ax.plot(t, ref, "k--", lw=1.2, label="reference")
            line, = ax.plot(t, y, lw=1.5, label=label if self.ok else f"{label} ({self.status})")
            if not self.ok and len(t):
                ax.plot(t[-1:], y[-1:], "x", color=line.get_color(), ms=9, mew=2,
                        label=f"stopped at {float(t[-1]):.4g} s")
            ax.set_ylabel(f"{_CHANNEL_NAMES[ch]} [{unit}]")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(self._title())
        return fig

    def save(self, csv_path: str | Path,
             columns: list[str] | tuple[str, ...] | None = None) -> tuple[Path, Path]:
        """Write ``NAME.csv`` (17 significant digits: floats round-trip exactly) and
        ``NAME.json``, each atomically; the JSON last, carrying the CSV's row count and
        SHA-256, so a reader can tell a complete pair from a mixed or cut one.

        A path ending in ``.csv.gz`` writes the same CSV gzip-compressed (level 6, no time
        stamp or name in its header: the same result gives the same bytes) beside
        ``NAME.json``; the JSON's SHA-256 is that of the file as written, the compressed
        one. Any other path is written as plain CSV, its JSON beside it with the suffix
        ``.json``. ``columns``: the names to write, in the result's order (default all of
        them); the JSON lists the ones left out (``csv.omitted``). :meth:`load` reads
        either kind.

        Examples
        --------
        >>> import tempfile, pathlib, numpy as np
        >>> r = SimResult(columns={"t": np.array([0.0, 0.5]), "z": np.array([0.0, 0.1])})
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> [p.name for p in r.save(d / "run.csv.gz")]
        ['run.csv.gz', 'run.json']
        >>> SimResult.load(d / "run.csv.gz")["z"].tolist()
        [0.0, 0.1]
        """
        csv_path = Path(csv_path)
        json_path = _json_path(csv_path)
        names = list(self.columns)
        if columns is not None:
            if isinstance(columns, str) or not isinstance(columns, (list, tuple)) or \
                    not all(isinstance(n, str) for n in columns):
                raise InputError(f"save: columns = {columns!r} is not a list of column names")
            unknown = [n for n in columns if n not in self.columns]
            if unknown:
                raise InputError(f"save: no column {unknown[0]!r}; columns: "
                                 f"{', '.join(self.columns)}")
            names = [n for n in names if n in set(columns)]
            if not names:
                raise InputError("save: columns is empty; name at least one column")
        data = np.column_stack([np.asarray(self.columns[n], float) for n in names])
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(names)
        # the numbers joined directly (a float's repr is never quoted: the bytes csv.writer
        # writes, in half its time)
        buf.write("".join(",".join(map(repr, row)) + "\n" for row in data.tolist()))
        body = buf.getvalue().encode()
        info: dict[str, Any] = {"file": csv_path.name, "rows": int(data.shape[0])}
        if _gzipped(csv_path):
            info |= {"compression": "gzip", "csv_sha256": hashlib.sha256(body).hexdigest()}
            body = _gzip(body)
        with atomic_target(csv_path) as tmp:
            tmp.write_bytes(body)
        info["sha256"] = hashlib.sha256(body).hexdigest()
        if len(names) < len(self.columns):
            info["omitted"] = [n for n in self.columns if n not in set(names)]
        meta = dict(self.metadata) | {"columns": names, "csv": info}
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
        produce) is refused with an ``InputError`` naming the file.

        A path ending in ``.csv.gz`` (and its ``NAME.json``) is read the same way, its
        SHA-256 checked on the compressed bytes before they are decompressed; the text may
        be at most :data:`MAX_CSV_GZ_BYTES` long, and decompression stops, refusing the
        file, once it passes that (a small gzip can hold gigabytes); a gzip stream that is
        cut short or corrupt is refused, naming the file."""
        csv_path = Path(csv_path)
        json_path = _json_path(csv_path)
        gz = _gzipped(csv_path)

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
        # The JSON's SHA-256 is that of the file it names, as written: the compressed bytes of
        # a .csv.gz (checked before they are decompressed), the text of a .csv; csv_sha256,
        # that of a .csv.gz's text. So a pair stays readable after `gzip NAME.csv` or
        # `gunzip NAME.csv.gz`.
        packed = info.get("compression") == "gzip"
        text_sum = info.get("csv_sha256") if packed else info["sha256"]
        if not isinstance(text_sum, str):
            raise refuse(json_path, "no checksum of its CSV's text (csv_sha256)")
        where = f"result CSV {csv_path}"
        body = read_bytes(csv_path, "result CSV", MAX_CSV_GZ_BYTES if gz else MAX_CSV_BYTES)
        if gz and packed:
            _checked(body, info["sha256"], csv_path, json_path, info)
        if gz:
            body = gunzip(body, where, MAX_CSV_GZ_BYTES)
        if not (gz and packed):
            _checked(body, text_sum, csv_path, json_path, info)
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
# The text a .csv.gz may decompress to (and the most its compressed file may be): 1 GiB, a
# sixteenth of MAX_CSV_BYTES. A plain CSV's size is on the disk before a byte is read; a
# gzip's shows only as it is decompressed, at ratios up to 1000:1, so its cap is what memory
# holds, not what a disk does: 1 GiB is ~50 million numbers (a 250-column run of ~1000 s at
# the 5 ms output step; a report's run is at most 13 MB). A larger one: gunzip it, load the CSV.
MAX_CSV_GZ_BYTES = 1 << 30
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


def _checked(body: bytes, sha256: str, path: Path, json_path: Path, info: dict) -> bytes:
    """``body``, if its SHA-256 is ``sha256``; else the refusal naming ``path``."""
    if hashlib.sha256(body).hexdigest() != sha256:
        other = info.get("file")
        raise InputError(f"{path}: its SHA-256 differs from the one {json_path.name} records "
                         "(cut, replaced or edited since it was written"
                         + (f"; {json_path.name} describes {other}"
                            if isinstance(other, str) and other != path.name else "")
                         + "); not loaded")
    return body


def _gzipped(path: Path) -> bool:
    """Whether ``path`` names a gzip-compressed CSV (``NAME.csv.gz``)."""
    return path.name.lower().endswith(".csv.gz")


def _json_path(path: Path) -> Path:
    """The metadata beside a result's CSV: ``NAME.json`` for ``NAME.csv`` and for
    ``NAME.csv.gz``; for another name, its suffix replaced by ``.json``."""
    if _gzipped(path):
        return path.with_name(path.name[:-len(".csv.gz")] + ".json")
    return path.with_suffix(".json")


def _gzip(body: bytes) -> bytes:
    """``body`` gzip-compressed at level 6 (level 9 is ~1.5x slower for 1 % less), with no
    file name and time stamp 0 in its header: the same bytes for the same ``body``."""
    out = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=out, compresslevel=6, mtime=0) as gz:
        gz.write(body)
    return out.getvalue()


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
