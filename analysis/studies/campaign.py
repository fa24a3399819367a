"""Monte-Carlo and grid campaigns: many scenarios (overrides + a seed each) run in batches on
local cores (a process pool) or on a Dask cluster (a task per batch), with the rows appended
as each batch finishes to a JSON-lines file that survives an interruption (a rerun resumes
and skips what is done).

Every scenario of a structure shares one graph (sim/closed_loop.py), built once per process:
the local pool's workers are forked from a parent that built it, so they start in
milliseconds; a row is exactly the row of a single ``simulate()`` call (tested).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import datetime
import errno
import hashlib
import importlib.util
import itertools
import json
import multiprocessing as mp
import os
import signal
import stat
import sys
import tempfile
import threading
import traceback
from collections.abc import Iterator
from concurrent import futures
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from ...controllers import _BUILT_IN, CONTROLLERS, Controller
from ...files import open_regular, parse_json, read_text, read_toml
from ...model.dynamics import CHANNELS
from ...model.graph_parameters import is_parameter
from ...model.params import VehicleParams
from ...model.vehicle_file import as_vehicle
from ...sim.api import check_overrides, prepare
from ...sim.case_study import CaseStudy
from ...sim.closed_loop import describe_controller
from ...sim.native import integrate_batch
from ...sim.result import EXIT_STATUSES
from ...sim.simulator import uses_native
from ...validation import (
    MAX_SCENARIOS,
    RANGES,
    InputError,
    UserCodeError,
    boolean,
    checked,
    number,
    one_line,
    plain_name,
)
from .cases import get_case, is_papers, resolve_case

try:
    import fcntl  # POSIX: file locks; elsewhere none (documented)
except ImportError:
    fcntl = None  # type: ignore[assignment]

__all__ = ["Campaign", "CampaignRun", "Scenario", "campaign", "load_campaign", "load_imports",
           "scenarios", "iter_scenarios", "count_scenarios", "spec_hash", "run_scenario",
           "run_chunk", "run_campaign", "read_rows", "summary"]

DISTRIBUTIONS = ("uniform", "normal", "choice")
MAX_CAMPAIGN_BYTES = 16 << 20     # a campaign file with a 1e6-point grid is about 10 MB


@dataclass(frozen=True)
class Campaign:
    """A campaign: a case, a controller, fixed overrides, a grid and/or random parameters.

    Examples
    --------
    >>> c = Campaign(name="demo", grid={"load_mass": [1.0, 2.0]}, fixed={"t_final": 2.0})
    >>> len(scenarios(c))
    2
    """

    name: str
    case: int | str | CaseStudy = 1                # the paper's number, or a case object
    controller: object = "ladrc"                   # a registered name or a controller object
    fixed: dict = field(default_factory=dict)      # overrides for every scenario
    grid: dict = field(default_factory=dict)       # name -> list of values (full factorial)
    random: dict = field(default_factory=dict)     # name -> {dist, ...}; see DISTRIBUTIONS
    samples: int = 0                               # random draws per grid point
    seed: int = 0                                  # seeds the draws and each scenario's seed
    imports: tuple = ()                            # Python files loaded when it runs (their
                                                   # own register_controller calls)
    # Permission to run ``imports``: they are code, run inside quadadrc with the user's
    # rights; a campaign with imports is refused without it (not part of the specification).
    allow_imports: bool = field(default=False, compare=False)

    def __post_init__(self) -> None:
        plain_name("name", self.name)
        # a number is the paper's (refused as before when it is not one); an object as given
        object.__setattr__(self, "_case", self.case if isinstance(self.case, CaseStudy)
                           else get_case(self.case))
        for k in ("fixed", "grid", "random"):
            v = getattr(self, k)
            if not isinstance(v, dict) or not all(isinstance(n, str) for n in v):
                raise InputError(f"{k} must be a table of parameter names, not {v!r}")
        checked("samples", self.samples, "campaign.samples")
        checked("seed", self.seed)
        boolean("allow_imports", self.allow_imports)
        if isinstance(self.imports, (str, bytes)) or not isinstance(self.imports, (list, tuple)) \
                or not all(isinstance(p, str) for p in self.imports):
            raise InputError("imports must be a list of file paths")
        object.__setattr__(self, "imports", tuple(self.imports))
        if not isinstance(self.controller, (str, Controller)):
            raise InputError("controller must be a registered name or a controller object")
        # Everything that needs no code of the user's is checked before any of it runs
        # (docs/campaigns.md): the imports exist and are files, then the tables, then the
        # permission, then (a built-in controller's) every value. Constructing a campaign
        # runs none of the imports: they load when it runs (run_campaign, each worker), and
        # a user's controller and its values are checked then (_check_user_controller).
        for path in self.imports:
            _check_import_file(path)
        for k, v in self.grid.items():
            if not isinstance(v, (list, tuple)) or not v:
                raise InputError(f"grid.{k} must be a non-empty list")
        if "vehicle" in self.grid or "vehicle" in self.random:
            raise InputError("vehicle can only be fixed (a vehicle file or object); vary its "
                             "fields by name in grid or random (grid.vehicle_mass = [...])")
        if "vehicle" in self.fixed:
            # Read now: the rows are tied to what the file held (the specification hash sees
            # every field), not to a path whose contents may change before a rerun.
            object.__setattr__(self, "fixed", self.fixed | {
                "vehicle": as_vehicle(self.fixed["vehicle"])})
        for k, spec in self.random.items():
            _check_draw(k, spec)
        if self.random and self.samples < 1:
            raise InputError("samples must be >= 1 when random parameters are given")
        if not self.random and self.samples:
            raise InputError(f"samples = {self.samples} needs [random] parameters to draw")
        overlap = sorted((set(self.fixed) & set(self.grid)) | (set(self.fixed) & set(self.random))
                         | (set(self.grid) & set(self.random)))
        if overlap:
            raise InputError(f"{overlap[0]!r} is given twice (fixed, grid, random): give it once")
        n = count_scenarios(self)
        if n > MAX_SCENARIOS:
            raise InputError(f"the grid and samples make {n:,} scenarios; allowed at most "
                             f"{MAX_SCENARIOS:,} (split the campaign)")
        if self.imports and not self.allow_imports:
            raise InputError(
                "import = [" + ", ".join(repr(p) for p in self.imports) + "] are Python files "
                "that would run inside quadadrc with your rights: a campaign file with imports "
                "is code; run it only if you trust it, with --allow-imports (allow_imports="
                "True in the API)")
        if self._checked_when_run():
            return
        if isinstance(self.controller, str) and self.controller not in CONTROLLERS:
            raise InputError(f"controller = {self.controller!r} is not known; allowed: "
                             + ", ".join(CONTROLLERS)
                             + " (or one registered by a file of import = [...])")
        self._check_parameters()

    def _checked_when_run(self) -> bool:
        """Whether the controller is a name the imports may register (not a built-in one):
        it and its values are checked once they have loaded, when the campaign runs."""
        return (bool(self.imports) and isinstance(self.controller, str)
                and self.controller not in _BUILT_IN)

    def _check_parameters(self) -> None:
        # A misspelt name would make every scenario an error row (and a rerun skip them).
        check_overrides(self.controller, [*self.fixed, *self.grid, *self.random])
        _check_values(self)


def _check_user_controller(c: Campaign) -> None:
    """What constructing ``c`` left until its imports have loaded (:func:`load_imports`;
    :func:`run_campaign` calls this right after): that its controller, a name they
    register, is known, then every value a scenario can take, with the messages of the
    construction's checks of a built-in controller. Nothing for any other campaign."""
    if not c._checked_when_run():
        return
    if c.controller not in CONTROLLERS:
        raise InputError(f"controller = {c.controller!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS))
    c._check_parameters()


def _check_draw(k: str, spec) -> None:
    """A [random] entry: its distribution and its numbers."""
    if not isinstance(spec, dict) or spec.get("dist") not in DISTRIBUTIONS:
        raise InputError(f"random.{k}.dist must be one of " + ", ".join(DISTRIBUTIONS))
    need = {"uniform": ("low", "high"), "normal": ("mean", "std"), "choice": ("values",)}
    keys = set(spec) - {"dist"}
    missing = [n for n in need[spec["dist"]] if n not in spec]
    extra = sorted(keys - set(need[spec["dist"]]))
    if missing or extra:
        raise InputError(f"random.{k} ({spec['dist']}) takes "
                         + ", ".join(need[spec["dist"]])
                         + (f"; {missing[0]!r} is missing" if missing else
                            f"; {extra[0]!r} is not one of them"))
    if spec["dist"] == "uniform":
        lo = number(f"random.{k}.low", spec["low"])
        number(f"random.{k}.high", spec["high"], lo)
    elif spec["dist"] == "normal":
        number(f"random.{k}.mean", spec["mean"])
        number(f"random.{k}.std", spec["std"], 0.0)
    elif not isinstance(spec["values"], list) or not spec["values"]:
        raise InputError(f"random.{k}.values must be a non-empty list")


def _check_values(c: "Campaign") -> None:
    """Every value a scenario can take, through the same checks as ``simulate`` (a dry
    ``prepare``), before anything runs: a bad value is an error naming its place in the file,
    not a column of error rows. Uniform draws are checked at both ends (the ranges are
    intervals); normal draws cannot be bounded and are checked at their mean."""
    base = dict(c.fixed)
    probes = [("fixed", base)]
    for k, vals in c.grid.items():
        first = {kk: v[0] for kk, v in c.grid.items()}
        at: list[tuple[int, Any]] = list(enumerate(vals))
        if k in _INTERVAL_AXES and len(vals) > 2 and all(_real_number(v) for v in vals):
            # The vehicle's checks are intervals in each of its numbers (the others given):
            # an axis of one is probed at its smallest and largest value, as uniform draws
            # are at their ends, and every value against its own range where it has one
            # (a range that also allows 0 has a gap). 20 000 dry runs took 5 s.
            for i, v in at:
                if k in RANGES:
                    try:
                        checked(k, v)
                    except InputError as exc:
                        raise InputError(f"grid.{k}[{i}]: {exc}") from None
            lo = min(range(len(vals)), key=lambda i: float(vals[i]))
            hi = max(range(len(vals)), key=lambda i: float(vals[i]))
            at = [(lo, vals[lo]), (hi, vals[hi])]
        probes += [(f"grid.{k}[{i}]", first | {k: v}) for i, v in at]
    first = {k: v[0] for k, v in c.grid.items()}
    for k, spec in c.random.items():
        r = RANGES.get(k)
        if spec["dist"] == "uniform" and r is not None and r.zero is not None and \
                spec["low"] < r.lo and spec["high"] > 0:
            # 0 and [lo, hi] are allowed, the gap between them is not: a draw can fall there
            raise InputError(f"random.{k}: uniform over [{spec['low']:g}, {spec['high']:g}] "
                             f"draws values that {k} does not allow; allowed: {r.text()}")
        if spec["dist"] == "uniform":
            draws = [("low", spec["low"]), ("high", spec["high"])]
        elif spec["dist"] == "normal":
            draws = [("mean", spec["mean"])]
        else:
            draws = [(f"values[{i}]", v) for i, v in enumerate(spec["values"])]
        probes += [(f"random.{k}.{label}", first | {k: v}) for label, v in draws]
    mid = {k: {"uniform": s.get("low"), "normal": s.get("mean"),
               "choice": (s.get("values") or [None])[0]}[s["dist"]]
           for k, s in c.random.items()}
    seen = set()
    for where, params in probes:
        kw = base | mid | params
        key = json.dumps(kw, sort_keys=True, default=repr)
        if key in seen:
            continue
        seen.add(key)
        try:
            prepare(_case_of(c), c.controller, t_final=_probe_time(kw),
                    **{k: v for k, v in kw.items() if k != "t_final"})
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None


# The vehicle's numbers (VehicleParams' float fields): each is checked against an interval
# given the others (model/params.py), what _check_values' shortcut needs.
_INTERVAL_AXES = frozenset(f.name for f in dataclasses.fields(VehicleParams)
                           if f.type in ("float", float))


def _real_number(v) -> bool:
    return is_parameter(v) and bool(np.isfinite(v))


def _probe_time(kw: dict):
    """The scenario's own t_final when it gives one (checked like the rest), else a short
    one: the dry run only builds, it does not integrate."""
    return kw.get("t_final", 1.0)


@dataclass(frozen=True)
class Scenario:
    """One member of a campaign: its stable ``id`` (a hash of case, controller, fixed
    values, ``params`` and ``seed``), its own parameter values and seed (:func:`iter_scenarios`
    makes them; :func:`run_scenario` runs one). The toolkit's one ``Scenario``: a run
    :func:`quadadrc.sim.api.prepare` builds is a ``PreparedRun``, a disturbance of the
    disturbance study a ``DisturbanceCase``."""

    id: str
    params: dict
    seed: int


MAX_IMPORT_BYTES = 4 << 20       # a user's Python file


def _check_import_file(path) -> None:
    """An import names a regular Python file that can be read (nothing is executed)."""
    if not str(path).endswith(".py"):
        raise InputError(f"import {path}: not a Python file (*.py)")
    with open_regular(path, "import"):
        pass


def load_imports(paths) -> None:
    """Load each Python file of ``paths`` once per process (a user's controllers register
    themselves there with ``quadadrc.register_controller``).

    What the file raises while it loads is the user's: a :class:`UserCodeError` naming the
    file and the line (``sys.exit`` included); a ``KeyboardInterrupt`` stays one, naming the
    file. Only call it for files the user allowed to run (the CLI's ``--import``, a
    campaign's ``allow_imports``)."""

    for path in paths:
        p = Path(path).resolve()
        if str(p) in _LOADED:
            continue
        _check_import_file(path)
        source = read_text(p, "import", MAX_IMPORT_BYTES)
        name = f"quadadrc_user_{len(_LOADED)}"
        spec = importlib.util.spec_from_file_location(name, p)
        if spec is None:                      # a link named *.py to a file that is not one
            raise InputError(f"import {path}: not a Python file (*.py): it leads to {p}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module            # dataclasses and pickling look it up here
        try:
            exec(compile(source, str(p), "exec"), module.__dict__)
        except KeyboardInterrupt:
            sys.modules.pop(name, None)
            raise KeyboardInterrupt(f"while your file {path} was loaded") from None
        except BaseException as exc:          # SystemExit too: the user's, not ours
            sys.modules.pop(name, None)
            line = getattr(exc, "lineno", None) if isinstance(exc, SyntaxError) else None
            if line is None:
                frames = [f for f in traceback.extract_tb(exc.__traceback__)
                          if os.path.realpath(f.filename) == str(p)]
                line = frames[-1].lineno if frames else None
            at = f"line {line}, " if line else ""
            what = (f"it called sys.exit({exc.code!r})" if isinstance(exc, SystemExit) else
                    f"SyntaxError: {exc.msg}" if isinstance(exc, SyntaxError) else
                    f"{type(exc).__name__}: {one_line(exc)}")
            raise UserCodeError(f"{what} ({at}while it was loaded)", file=str(path)) from None
        _LOADED[str(p)] = module


_LOADED: dict = {}


def load_campaign(path: str | Path, allow_imports: bool = False) -> Campaign:
    """Read a campaign from a TOML file (see docs/campaigns.md); ``import`` paths are
    relative to the file, and are allowed only with ``allow_imports`` (they are code); they
    run when the campaign runs, never while it is read. Anything wrong with the file is an
    ``InputError`` naming it."""
    data = read_toml(path, "campaign file", MAX_CAMPAIGN_BYTES)
    path = Path(path)
    known = {"name", "case", "controller", "fixed", "grid", "random", "samples", "seed",
             "import"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"campaign file {path}: key {unknown[0]!r} is not known; allowed: "
                         + ", ".join(sorted(known)))
    if "name" not in data:
        raise InputError(f"campaign file {path}: key 'name' is missing (it names the results "
                         "file)")
    imports = data.pop("import", [])
    if isinstance(imports, str) or not isinstance(imports, list) or \
            not all(isinstance(p, str) for p in imports):
        raise InputError(f"campaign file {path}: key 'import' must be a list of file paths")
    data["imports"] = tuple(str((path.parent / p).resolve()) for p in imports)
    fixed = data.get("fixed")
    if isinstance(fixed, dict) and isinstance(fixed.get("vehicle"), str):
        # a vehicle file, like an import, relative to the campaign file
        data["fixed"] = fixed | {"vehicle": str((path.parent / fixed["vehicle"]).resolve())}
    try:
        return Campaign(**data, allow_imports=allow_imports)
    except InputError as exc:
        raise InputError(f"campaign file {path}: {exc}") from None


def _draw(spec: dict, rng: np.random.Generator):
    d = spec["dist"]
    if d == "uniform":
        return float(rng.uniform(spec["low"], spec["high"]))
    if d == "normal":
        return float(rng.normal(spec["mean"], spec["std"]))
    return spec["values"][int(rng.integers(len(spec["values"])))]


def count_scenarios(c: "Campaign") -> int:
    """How many scenarios the campaign makes, without making them."""
    n = 1
    for v in c.grid.values():
        n *= len(v)
    return n * (max(c.samples, 1) if c.random else 1)


def iter_scenarios(c: Campaign):
    """Every scenario of the campaign, in a fixed order, each with a stable id and seed,
    made one at a time (a million-scenario grid is never held in memory)."""
    rng = np.random.default_rng(c.seed)
    keys = list(c.grid)
    for point in itertools.product(*c.grid.values()):
        base = dict(zip(keys, point, strict=True))
        for _ in range(max(c.samples, 1) if c.random else 1):
            params = base | {k: _draw(s, rng) for k, s in c.random.items()}
            seed = int(rng.integers(0, 2 ** 31 - 1))
            key = json.dumps({"case": _case_key(c.case),
                              "controller": _controller_key(c.controller),
                              "fixed": c.fixed, "params": params, "seed": seed},
                             sort_keys=True, default=repr)
            yield Scenario(hashlib.sha1(key.encode()).hexdigest()[:16], params, seed)


def scenarios(c: Campaign) -> list[Scenario]:
    """:func:`iter_scenarios` as a list."""
    return list(iter_scenarios(c))


def spec_hash(c: Campaign) -> str:
    """A hash of everything that decides the campaign's rows (not its name): recorded in
    every row, so a results file is never continued with another specification. Computed
    once per campaign object (it serialises the whole grid: 0.39 ms for a 1000-point grid,
    which every row paid when it was computed a row)."""
    cached = c.__dict__.get("_spec_hash")
    if cached is None:
        key = json.dumps({"case": _case_key(c.case),
                          "controller": _controller_key(c.controller),
                          "fixed": c.fixed, "grid": c.grid, "random": c.random,
                          "samples": c.samples, "seed": c.seed}, sort_keys=True, default=repr)
        cached = c.__dict__["_spec_hash"] = hashlib.sha256(key.encode()).hexdigest()[:16]
    return cached


def _case_key(case) -> int | str:
    """What a campaign's ids and specification hash see of its case: the paper's number (for
    one of its cases given as an object too: a rerun may name it either way), or every field
    of another case object (its repr names it, and two with one name can differ)."""
    if isinstance(case, CaseStudy):
        if is_papers(case):
            return case.number
        return repr(dataclasses.astuple(case))
    return case


def _case_of(c: Campaign) -> CaseStudy:
    """The campaign's case as an object (resolved when it was made; a campaign unpickled
    from before it held one resolves it now)."""
    got = c.__dict__.get("_case")
    return resolve_case(c.case) if got is None else got


def _controller_key(controller):
    # A name as it is (the ids of earlier campaigns stay); an object by its class and its
    # parameters, so that two objects alike give the same ids.
    if isinstance(controller, str):
        return controller
    cls = type(controller)
    return {"class": f"{cls.__module__}.{cls.__qualname__}",
            "describe": describe_controller(controller)}


def run_scenario(c: Campaign, sc: Scenario) -> dict:
    """One row: parameters, seed, metrics and exit status; a failure is a row with its reason."""
    row = {"id": sc.id, "params": sc.params, "seed": sc.seed, "spec": spec_hash(c)}
    try:
        s = prepare(_case_of(c), c.controller, seed=sc.seed, **(c.fixed | sc.params))
        # The row needs the metrics only: the same values as a full simulate() (tested),
        # without the signals and metadata nobody reads here.
        r = s.run(metrics_only=not s.settings.verify)
    except Exception as exc:   # recorded, never dropped: a bad scenario must not stop the rest
        return row | {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}
    m = {k: v for k, v in r.metrics.items() if k != "units"}
    f = r.metadata.get("failure")
    cl = s.closed_loop
    return row | {"status": r.status, "reason": None if f is None else str(f), "metrics": m,
                  "kinematics": cl.vehicle.kinematics, "allocation": cl.controller.allocation}


MAX_ROW_BYTES = 1 << 20        # a row is about 1.1 kB; a longer line is not one


def read_rows(path: str | Path) -> list[dict]:
    """Rows of a results file, each id once (the first): a line cut by an interruption, a
    line that is not a valid row (or longer than ``MAX_ROW_BYTES``) and a repeated id are
    skipped. The file is read through :func:`quadadrc.files.open_regular`: a link, a FIFO or
    a device in its place is refused, naming it."""
    p = Path(path)
    if not os.path.lexists(p):
        return []
    rows, seen = [], set()
    with open_regular(p, "campaign results file", root=p.parent) as fh:
        while line := fh.readline(MAX_ROW_BYTES + 1):
            if len(line) > MAX_ROW_BYTES:           # skip the rest of an overlong line
                while line and not line.endswith(b"\n"):
                    line = fh.readline(MAX_ROW_BYTES + 1)
                continue
            try:
                r = parse_json(line.decode("utf-8"), "row")
            except (InputError, UnicodeDecodeError):
                continue
            if not _valid_row(r) or r["id"] in seen:
                continue
            seen.add(r["id"])
            rows.append(r)
    return rows


def _valid_row(r) -> bool:
    """A row as :func:`run_scenario` writes it: a line edited by hand into something else is
    not trusted (it counts as not done, so its scenario runs again)."""
    if not isinstance(r, dict) or not isinstance(r.get("id"), str) or \
            not isinstance(r.get("params"), dict) or r.get("status") not in (*EXIT_STATUSES,
                                                                             "error"):
        return False
    if r["status"] == "error":
        return True
    m = r.get("metrics")
    if not isinstance(m, dict):
        return False
    for ch in CHANNELS:           # loops, not nested all(): 20 000 rows are read back at once
        d = m.get(ch)
        if not isinstance(d, dict):
            return False
        for v in d.values():
            if type(v) is float or v is None:
                continue
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                return False
    return True


def run_chunk(c: Campaign, chunk: list[Scenario]) -> list[dict]:
    """The rows of a batch of scenarios, in order (a local worker's or a Dask task's work):
    the structure's graph is built at most once in this process, every scenario runs on it.
    Compiled scenarios (``compiled = true``) of one structure and settings run in one
    compiled call (sim/native.py ``integrate_batch``) that computes their metrics too; a
    row is still exactly that of a single run (a scenario whose run stops early takes the
    single path)."""
    _keep_large_blocks()
    load_imports(c.imports)
    rows: list = [None] * len(chunk)
    groups: dict = {}
    for i, sc in enumerate(chunk):
        s = _batchable(c, sc)
        if s is None:
            rows[i] = run_scenario(c, sc)
        else:
            key = (id(s.closed_loop.graph), s.settings,
                   None if s.disturbance is None else np.shape(s.disturbance))
            groups.setdefault(key, []).append((i, sc, s))
    for members in groups.values():
        for (i, _, _), row in zip(members, _batch_rows(c, members), strict=True):
            rows[i] = row
    return rows


def _chunk_lines(c: Campaign, chunk: list[Scenario]) -> tuple[int, bytes]:
    """:func:`run_chunk`'s rows as the results file's lines (what a worker sends back): the
    encoding is done in the workers, in parallel, not by the process that writes the file
    (20 000 rows cost it 1 s of one of the machine's two cores), and a string crosses the
    process boundary in a fraction of a row dict's pickling."""
    rows = run_chunk(c, chunk)
    return len(rows), "".join(json.dumps(row, sort_keys=True) + "\n" for row in rows).encode()


def _batchable(c: Campaign, sc: Scenario):
    """The prepared scenario when its run can join a compiled batch, else None (then
    :func:`run_scenario` runs it, errors included)."""
    if (c.fixed | sc.params).get("compiled") is not True:
        return None            # not compiled: no batch (and no second prepare)
    try:
        s = prepare(_case_of(c), c.controller, seed=sc.seed, **(c.fixed | sc.params))
    except Exception:
        return None            # run_scenario makes the error row
    st = s.settings
    return s if uses_native(st) and st.ts is None and not st.verify else None


def _batch_rows(c: Campaign, members) -> list[dict]:
    batch = integrate_batch([(s.closed_loop, s.disturbance) for _, _, s in members],
                            members[0][2].settings)
    out = []
    for m, (_, sc, s) in zip(batch.metrics, members, strict=True):
        if m is None:                     # stopped early: the single path says how
            out.append(run_scenario(c, sc))
            continue
        cl = s.closed_loop
        out.append({"id": sc.id, "params": sc.params, "seed": sc.seed, "spec": spec_hash(c),
                    "status": "ok", "reason": None, "metrics": m | {"status": "ok"},
                    "kinematics": cl.vehicle.kinematics,
                    "allocation": cl.controller.allocation})
    return out


_MALLOC_TUNED = False


def _keep_large_blocks() -> None:
    """Let glibc serve a scenario's trajectory buffers (0.4 MB for ladrc, 3.4 MB for
    bp-aladrc) from the heap instead of fresh ``mmap`` pages. A Dask worker runs tasks in a
    thread, whose malloc arena maps and unmaps every such buffer: a scenario cost 5.1-5.9 ms
    there against 4.3 ms in a main thread (ladrc), and 4.1-4.3 ms with these settings. Once per
    process, glibc only; elsewhere nothing is done."""
    global _MALLOC_TUNED
    if _MALLOC_TUNED or not sys.platform.startswith("linux"):
        return
    _MALLOC_TUNED = True
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 64 << 20)      # M_MMAP_THRESHOLD: blocks up to 64 MiB from the heap
        libc.mallopt(-1, 128 << 20)     # M_TRIM_THRESHOLD: keep up to 128 MiB of free heap
    except (OSError, AttributeError):   # not glibc (musl, ...): the default allocator stays
        pass


def _batches(todo, size: int):
    """``todo`` (an iterable) in lists of ``size``, made as they are asked for."""
    it = iter(todo)
    while True:
        batch = list(itertools.islice(it, size))
        if not batch:
            return
        yield batch


def _batch_size(n: int, workers: int) -> int:
    """About four batches per worker (rows reach the file as each finishes; a slow batch does
    not idle the other workers for long), at most 500 scenarios each."""
    return max(1, min(500, -(-n // max(1, 4 * workers))))


def _bounded(submit, batches, wait_one, depth: int):
    """Submit batches with at most ``depth`` in flight; yield results as they finish."""
    pending = set()
    for b in batches:
        pending.add(submit(b))
        while len(pending) >= depth:
            done, pending = wait_one(pending)
            yield from done
    while pending:
        done, pending = wait_one(pending)
        yield from done


def _worker_init(parent: int) -> None:
    """A pool worker ends with its parent: the kernel kills it when the parent dies (Linux),
    and it checks the parent is still there."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)     # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:       # the parent died before prctl took effect
        os._exit(1)


def _local_map(c: Campaign, todo, n: int, workers: int):
    """Batches on ``workers`` local processes; (rows, their lines) as each finishes."""
    size = _batch_size(n, workers)
    if workers <= 1 or n <= size:
        for ch in _batches(todo, size):
            yield _chunk_lines(c, ch)
        return
    todo = iter(todo)
    first = list(itertools.islice(todo, 1))
    # fork, where the platform has it and nothing else runs in this process: the workers
    # inherit the graph and integrator this process builds for the first scenario (start-up
    # in milliseconds); otherwise spawn (each worker imports quadadrc and builds its own).
    fork = "fork" in mp.get_all_start_methods() and threading.active_count() == 1
    if fork:
        yield _chunk_lines(c, first)
        first = []
    ctx = mp.get_context("fork" if fork else "spawn")
    with futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                     initializer=_worker_init, initargs=(os.getpid(),)) as ex:
        def wait_one(pending):
            done, rest = futures.wait(pending, return_when=futures.FIRST_COMPLETED)
            return [f.result() for f in done], rest
        yield from _bounded(lambda b: ex.submit(_chunk_lines, c, b),
                            _batches(itertools.chain(first, todo), size), wait_one,
                            2 * workers)


def _dask_map(c: Campaign, todo, n: int, scheduler):
    """A Dask task per batch; (rows, their lines) as each finishes."""
    from distributed import Client, wait
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))

        def wait_one(pending):
            res = wait(list(pending), return_when="FIRST_COMPLETED")
            return [f.result() for f in res.done], set(res.not_done)
        yield from _bounded(lambda b: client.submit(_chunk_lines, c, b, pure=False),
                            _batches(todo, _batch_size(n, workers)), wait_one, 2 * workers)
    finally:
        if not isinstance(scheduler, Client):
            client.close()


@contextlib.contextmanager
def _locked(path: Path, name: str):
    """The results file open for appending, locked against a second run (which refuses at
    once with a one-line message, instead of interleaving rows). A link, FIFO or device in
    its place is refused: rows are never appended anywhere but to a regular file there."""
    flags = (os.O_RDWR | os.O_CREAT | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0)
             | getattr(os, "O_NONBLOCK", 0))
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(f"campaign results file {path} is a symbolic link; quadadrc "
                             "writes no links into its folders and appends through none"
                             ) from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise InputError(f"campaign results file {path} is not a regular file (a device, "
                         "pipe or socket)")
    fh = os.fdopen(fd, "a+b")
    try:
        if fcntl is not None:         # not POSIX: no lock (documented)
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise InputError(f"campaign {name!r} is already running into {path} (its "
                                 "results file is locked by another process); wait for it "
                                 "to finish or choose another --out") from None
        yield fh
    finally:
        fh.close()


def run_campaign(c: Campaign, results: str | Path, workers: int | None = None,
                 scheduler=None, progress: bool = True, limit: int | None = None,
                 restart: bool = False) -> dict:
    """Run what is not yet in ``results`` (JSON lines), appending the rows of each batch as
    it finishes.

    ``scheduler``: a Dask scheduler address (``tcp://...``) or ``distributed.Client`` (a task
    per batch); default a local process pool with ``workers`` processes (all cores; 1 runs in
    this process). ``limit`` stops after that many new rows (used to test an interruption).
    The results file is locked while the campaign runs; rows of another specification in it
    are refused unless ``restart``, which moves the file aside (``NAME.jsonl.TIMESTAMP``)
    and starts over. The campaign's imports load here (and in each worker), and a
    controller they register is checked then, with its values, before any scenario runs.
    """
    import tqdm as _tqdm
    from tqdm import tqdm

    # Both ranges are whole: checked returns an int for them
    if workers is not None:
        workers = cast(int, checked("workers", workers))
    if limit is not None:
        limit = cast(int, checked("limit", limit))
    _tqdm.tqdm.monitor_interval = 0      # no monitor thread: the pool may fork this process
    load_imports(c.imports)              # the user's code runs from here on, not before
    _check_user_controller(c)
    path = Path(results)
    path.parent.mkdir(parents=True, exist_ok=True)
    spec = spec_hash(c)
    moved = None
    with _locked(path, c.name) as fh:
        rows = read_rows(path)
        other = sorted({str(r.get("spec")) for r in rows} - {spec})
        if other and not restart:
            raise InputError(f"{path} holds rows of another specification of campaign "
                             f"{c.name!r} (spec {other[0]}, this one {spec}); rename the "
                             "campaign, choose another --out, or restart (--restart moves "
                             "the old rows aside)")
        if other or (restart and rows):
            stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
            moved = path.with_name(f"{path.name}.{stamp}")
            os.replace(path, moved)          # nothing the user had is lost
            rows = []
    if moved is not None:
        return run_campaign(c, results, workers, scheduler, progress, limit) | {
            "moved": str(moved)}
    with _locked(path, c.name) as fh:
        done = {r["id"] for r in read_rows(path)}
        n_all = count_scenarios(c)
        todo: Iterator[Scenario] = (s for s in iter_scenarios(c) if s.id not in done)
        n_todo = n_all - len(done)
        if limit is not None:
            todo = itertools.islice(todo, limit)
            n_todo = min(n_todo, limit)
        if workers is None:
            workers = os.cpu_count() or 1
        it = (_dask_map(c, todo, n_todo, scheduler) if scheduler is not None
              else _local_map(c, todo, n_todo, workers))
        n_new = 0
        fh.seek(0, os.SEEK_END)
        if fh.tell():
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":        # an interrupted write left half a line: end it
                fh.write(b"\n")
        with tqdm(total=n_todo, disable=not progress, desc=f"campaign {c.name}") as bar:
            for n_rows, lines in it:
                fh.write(lines)
                fh.flush()
                os.fsync(fh.fileno())
                n_new += n_rows
                bar.update(n_rows)
    return {"scenarios": n_all, "skipped": len(done), "ran": n_new, "results": str(path)}


def summary(rows: list[dict], metrics=("overshoot", "settling_time", "iae")) -> dict:
    """Distribution of each channel metric over the successful rows, and the failures."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out: dict[str, Any]
    out = {"rows": len(rows), "ok": len(ok), "failed": [{"id": r["id"], "params": r["params"],
                                                          "status": r["status"],
                                                          "reason": r.get("reason")}
                                                         for r in rows if r.get("status") != "ok"],
           "metrics": {}}
    for ch in CHANNELS:
        for m in metrics:
            v = np.array([r["metrics"][ch][m] for r in ok if r["metrics"][ch][m] is not None],
                         float)
            if v.size:
                out["metrics"][f"{ch}.{m}"] = {"mean": float(v.mean()), "std": float(v.std()),
                                               "min": float(v.min()), "max": float(v.max()),
                                               "n": int(v.size)}
    return out


@dataclass(frozen=True)
class CampaignRun:
    """What :func:`campaign` returns: every row of the results file (this run's and earlier
    ones'), their summary, and how many scenarios were skipped (done before) or run now."""

    rows: list
    summary: dict
    scenarios: int
    skipped: int
    ran: int
    results: Path | None


def campaign(spec, results: str | Path | None = None, workers: int | None = None,
             scheduler=None, progress: bool = False, limit: int | None = None,
             restart: bool = False) -> CampaignRun:
    """Run a campaign: a grid and/or Monte-Carlo set of scenarios of one case and controller.

    Parameters
    ----------
    spec : Campaign, dict or path
        A :class:`Campaign`, its fields as a dict, or a TOML file (docs/campaigns.md). Its
        ``controller`` may be a registered name or a controller object.
    results : path, optional
        The JSON-lines file the rows are appended to; a rerun skips the scenarios already in
        it. None: a temporary file, removed after the rows are read.
    workers : int, optional
        Local processes (default: every core; 1 runs in this process).
    scheduler : str or distributed.Client, optional
        A Dask scheduler (``tcp://...``) or client: each task a batch of scenarios.
    progress : bool
        Show a progress bar.
    limit : int, optional
        Stop after this many new rows.
    restart : bool
        ``results`` holds rows of another specification under this name: move it aside
        (``NAME.jsonl.TIMESTAMP``) and start over (otherwise refused).

    Returns
    -------
    CampaignRun

    Examples
    --------
    >>> run = campaign({"name": "demo", "controller": "ladrc", "fixed": {"t_final": 3.0},
    ...                 "grid": {"load_mass": [1.0, 4.0]}}, workers=1)
    >>> run.ran, sorted(r["status"] for r in run.rows)
    (2, ['ok', 'ok'])
    """
    if isinstance(spec, (str, Path)):
        c = load_campaign(spec)
    elif isinstance(spec, dict):
        known = {f.name for f in dataclasses.fields(Campaign)}
        unknown = sorted(set(spec) - known)
        if unknown:
            raise InputError(f"campaign key {unknown[0]!r} is not known; allowed: "
                             + ", ".join(sorted(known)))
        if "name" not in spec:
            raise InputError("campaign key 'name' is missing (it names the results file)")
        c = Campaign(**spec)
    elif isinstance(spec, Campaign):
        c = spec
    else:
        raise InputError("spec must be a Campaign, a dict of its fields or a TOML path")
    if results is None:
        with tempfile.TemporaryDirectory() as d:
            info = run_campaign(c, Path(d) / f"{c.name}.jsonl", workers, scheduler, progress,
                                limit)
            rows = read_rows(info["results"])
        path = None
    else:
        info = run_campaign(c, results, workers, scheduler, progress, limit, restart)
        rows, path = read_rows(results), Path(results)
    return CampaignRun(rows=rows, summary=summary(rows), scenarios=info["scenarios"],
                       skipped=info["skipped"], ran=info["ran"], results=path)
