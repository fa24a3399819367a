"""Monte-Carlo and grid campaigns: many scenarios (overrides + a seed each) run in batches on
local cores (a process pool) or on a Dask cluster (a task per batch), with the rows appended
as each batch finishes to a JSON-lines file that survives an interruption (a rerun resumes
and skips what is done).

Every scenario of a structure shares one graph (sim/closed_loop.py), built once per process:
the local pool's workers are forked from a parent that built it, so they start in
milliseconds; a row is exactly the row of a single ``simulate()`` call (tested).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Campaign", "CampaignRun", "Scenario", "campaign", "load_campaign", "load_imports",
           "scenarios", "run_scenario", "run_chunk", "run_campaign", "read_rows", "summary"]

DISTRIBUTIONS = ("uniform", "normal", "choice")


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
    case: int = 1
    controller: object = "ladrc"                   # a registered name or a controller object
    fixed: dict = field(default_factory=dict)      # overrides for every scenario
    grid: dict = field(default_factory=dict)       # name -> list of values (full factorial)
    random: dict = field(default_factory=dict)     # name -> {dist, ...}; see DISTRIBUTIONS
    samples: int = 0                               # random draws per grid point
    seed: int = 0                                  # seeds the draws and each scenario's seed
    imports: tuple = ()                            # Python files to load first (their own
                                                   # register_controller calls)

    def __post_init__(self) -> None:
        from ..controllers import CONTROLLERS, Controller
        from .cases import get_case
        get_case(self.case)
        load_imports(self.imports)
        if isinstance(self.controller, str):
            if self.controller not in CONTROLLERS:
                raise ValueError(f"controller = {self.controller!r} is not known; allowed: "
                                 + ", ".join(CONTROLLERS))
        elif not isinstance(self.controller, Controller):
            raise ValueError("controller must be a registered name or a controller object")
        for k, v in self.grid.items():
            if not isinstance(v, (list, tuple)) or not v:
                raise ValueError(f"grid.{k} must be a non-empty list")
        for k, spec in self.random.items():
            if not isinstance(spec, dict) or spec.get("dist") not in DISTRIBUTIONS:
                raise ValueError(f"random.{k}.dist must be one of " + ", ".join(DISTRIBUTIONS))
        if self.random and self.samples < 1:
            raise ValueError("samples must be >= 1 when random parameters are given")
        # A misspelt name would make every scenario an error row (and a rerun skip them).
        from .api import check_overrides
        check_overrides(self.controller, [*self.fixed, *self.grid, *self.random])


@dataclass(frozen=True)
class Scenario:
    id: str
    params: dict
    seed: int


def load_imports(paths) -> None:
    """Load each Python file of ``paths`` once per process (a user's controllers register
    themselves there with ``quadadrc.register_controller``)."""
    import importlib.util
    for path in paths:
        p = Path(path).resolve()
        if str(p) in _LOADED:
            continue
        if not p.is_file():
            raise ValueError(f"import {path}: no such file")
        spec = importlib.util.spec_from_file_location(f"quadadrc_user_{len(_LOADED)}", p)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module       # dataclasses and pickling look it up here
        spec.loader.exec_module(module)
        _LOADED[str(p)] = module


_LOADED: dict = {}


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign from a TOML file (see docs/campaigns.md); ``import`` paths are
    relative to the file."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    path = Path(path)
    data = tomllib.loads(path.read_text())
    known = {"name", "case", "controller", "fixed", "grid", "random", "samples", "seed",
             "import"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"campaign key {unknown[0]!r} is not known; allowed: "
                         + ", ".join(sorted(known)))
    imports = data.pop("import", [])
    if isinstance(imports, str) or not isinstance(imports, list):
        raise ValueError("campaign key 'import' must be a list of file paths")
    data["imports"] = tuple(str((path.parent / p).resolve()) for p in imports)
    return Campaign(**data)


def _draw(spec: dict, rng: np.random.Generator):
    d = spec["dist"]
    if d == "uniform":
        return float(rng.uniform(spec["low"], spec["high"]))
    if d == "normal":
        return float(rng.normal(spec["mean"], spec["std"]))
    return spec["values"][int(rng.integers(len(spec["values"])))]


def scenarios(c: Campaign) -> list[Scenario]:
    """Every scenario of the campaign, in a fixed order, each with a stable id and seed."""
    rng = np.random.default_rng(c.seed)
    keys = list(c.grid)
    points = list(itertools.product(*c.grid.values())) or [()]
    out = []
    for point in points:
        base = dict(zip(keys, point))
        for _ in range(max(c.samples, 1) if c.random else 1):
            params = base | {k: _draw(s, rng) for k, s in c.random.items()}
            seed = int(rng.integers(0, 2 ** 31 - 1))
            key = json.dumps({"case": c.case, "controller": _controller_key(c.controller),
                              "fixed": c.fixed, "params": params, "seed": seed},
                             sort_keys=True, default=repr)
            out.append(Scenario(hashlib.sha1(key.encode()).hexdigest()[:16], params, seed))
    return out


def _controller_key(controller):
    # A name as it is (the ids of earlier campaigns stay); an object by its class and its
    # parameters, so that two objects alike give the same ids.
    if isinstance(controller, str):
        return controller
    cls = type(controller)
    return {"class": f"{cls.__module__}.{cls.__qualname__}", "describe": controller.describe()}


def run_scenario(c: Campaign, sc: Scenario) -> dict:
    """One row: parameters, seed, metrics and exit status; a failure is a row with its reason."""
    from .api import prepare
    row = {"id": sc.id, "params": sc.params, "seed": sc.seed}
    try:
        s = prepare(c.case, c.controller, seed=sc.seed, **(c.fixed | sc.params))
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


def read_rows(path: str | Path) -> list[dict]:
    """Rows of a results file; a line cut by an interruption is skipped."""
    p = Path(path)
    if not p.exists():
        return []
    rows = []
    for line in p.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def run_chunk(c: Campaign, chunk: list[Scenario]) -> list[dict]:
    """The rows of a batch of scenarios, in order (a local worker's or a Dask task's work):
    the structure's graph is built at most once in this process, every scenario runs on it."""
    _keep_large_blocks()
    load_imports(c.imports)
    return [run_scenario(c, sc) for sc in chunk]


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
        import ctypes
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 64 << 20)      # M_MMAP_THRESHOLD: blocks up to 64 MiB from the heap
        libc.mallopt(-1, 128 << 20)     # M_TRIM_THRESHOLD: keep up to 128 MiB of free heap
    except (OSError, AttributeError):   # not glibc (musl, ...): the default allocator stays
        pass


def _chunks(todo: list, workers: int) -> list[list]:
    """About four batches per worker (rows reach the file as each finishes; a slow batch does
    not idle the other workers for long)."""
    n = max(1, -(-len(todo) // max(1, 4 * workers)))
    return [todo[i:i + n] for i in range(0, len(todo), n)]


def _local_map(c: Campaign, todo: list[Scenario], workers: int):
    """Batches on ``workers`` local processes; rows in batches as they finish."""
    chunks = _chunks(todo, workers)
    if workers <= 1 or len(chunks) <= 1:
        for ch in chunks:
            yield run_chunk(c, ch)
        return
    import multiprocessing as mp
    import threading
    from concurrent.futures import ProcessPoolExecutor, as_completed
    # fork, where the platform has it and nothing else runs in this process: the workers
    # inherit the graph and integrator this process builds for the first scenario (start-up
    # in milliseconds); otherwise spawn (each worker imports quadadrc and builds its own).
    fork = "fork" in mp.get_all_start_methods() and threading.active_count() == 1
    if fork:
        run_chunk(c, todo[:1])
    ctx = mp.get_context("fork" if fork else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = [ex.submit(run_chunk, c, ch) for ch in chunks]
        for f in as_completed(futs):
            yield f.result()


def _dask_map(c: Campaign, todo: list[Scenario], scheduler):
    """A Dask task per batch; rows in batches as they finish."""
    from distributed import Client, as_completed
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        futs = [client.submit(run_chunk, c, ch, pure=False) for ch in _chunks(todo, workers)]
        for f in as_completed(futs):
            yield f.result()
    finally:
        if not isinstance(scheduler, Client):
            client.close()


def run_campaign(c: Campaign, results: str | Path, workers: int | None = None,
                 scheduler=None, progress: bool = True, limit: int | None = None) -> dict:
    """Run what is not yet in ``results`` (JSON lines), appending the rows of each batch as
    it finishes.

    ``scheduler``: a Dask scheduler address (``tcp://...``) or ``distributed.Client`` (a task
    per batch); default a local process pool with ``workers`` processes (all cores; 1 runs in
    this process). ``limit`` stops after that many new rows (used to test an interruption).
    """
    import tqdm as _tqdm
    from tqdm import tqdm
    _tqdm.tqdm.monitor_interval = 0      # no monitor thread: the pool may fork this process
    load_imports(c.imports)
    path = Path(results)
    path.parent.mkdir(parents=True, exist_ok=True)
    done = {r["id"] for r in read_rows(path)}
    all_sc = scenarios(c)
    todo = [s for s in all_sc if s.id not in done]
    if limit is not None:
        todo = todo[:limit]
    if workers is None:
        workers = os.cpu_count() or 1
    it = _dask_map(c, todo, scheduler) if scheduler is not None else _local_map(c, todo, workers)
    n_new = 0
    if path.exists() and path.stat().st_size:
        with open(path, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            cut = fh.read(1) != b"\n"
        if cut:                       # an interrupted write left half a line: end it
            with open(path, "a") as fh:
                fh.write("\n")
    with open(path, "a") as fh, tqdm(total=len(todo), disable=not progress,
                                     desc=f"campaign {c.name}") as bar:
        for rows in it:
            fh.write("".join(json.dumps(row, sort_keys=True) + "\n" for row in rows))
            fh.flush()
            os.fsync(fh.fileno())
            n_new += len(rows)
            bar.update(len(rows))
    return {"scenarios": len(all_sc), "skipped": len(done & {s.id for s in all_sc}),
            "ran": n_new, "results": str(path)}


def summary(rows: list[dict], metrics=("overshoot", "settling_time", "iae")) -> dict:
    """Distribution of each channel metric over the successful rows, and the failures."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out = {"rows": len(rows), "ok": len(ok), "failed": [{"id": r["id"], "params": r["params"],
                                                          "status": r["status"],
                                                          "reason": r.get("reason")}
                                                         for r in rows if r.get("status") != "ok"],
           "metrics": {}}
    from ..model.dynamics import CHANNELS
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
             scheduler=None, progress: bool = False, limit: int | None = None) -> CampaignRun:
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
    import tempfile
    if isinstance(spec, (str, Path)):
        c = load_campaign(spec)
    elif isinstance(spec, dict):
        c = Campaign(**spec)
    elif isinstance(spec, Campaign):
        c = spec
    else:
        raise ValueError("spec must be a Campaign, a dict of its fields or a TOML path")
    if results is None:
        with tempfile.TemporaryDirectory() as d:
            info = run_campaign(c, Path(d) / f"{c.name}.jsonl", workers, scheduler, progress,
                                limit)
            rows = read_rows(info["results"])
        path = None
    else:
        info = run_campaign(c, results, workers, scheduler, progress, limit)
        rows, path = read_rows(results), Path(results)
    return CampaignRun(rows=rows, summary=summary(rows), scenarios=info["scenarios"],
                       skipped=info["skipped"], ran=info["ran"], results=path)
