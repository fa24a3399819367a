# Monte-Carlo and grid campaigns: many scenarios (overrides + a seed each) run in parallel on
# local cores (process pool) or on a Dask cluster, with results appended as they finish to a
# JSON-lines file that survives an interruption (a rerun resumes and skips what is done).

from __future__ import annotations

import hashlib
import itertools
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Campaign", "Scenario", "load_campaign", "scenarios", "run_scenario", "run_campaign",
           "read_rows", "summary"]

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
    controller: str = "ladrc"
    fixed: dict = field(default_factory=dict)      # overrides for every scenario
    grid: dict = field(default_factory=dict)       # name -> list of values (full factorial)
    random: dict = field(default_factory=dict)     # name -> {dist, ...}; see DISTRIBUTIONS
    samples: int = 0                               # random draws per grid point
    seed: int = 0                                  # seeds the draws and each scenario's seed

    def __post_init__(self) -> None:
        from ..controllers import CONTROLLERS
        from .cases import get_case
        get_case(self.case)
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller = {self.controller!r} is not known; allowed: "
                             + ", ".join(CONTROLLERS))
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


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign from a TOML file (see docs/campaigns.md)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    data = tomllib.loads(Path(path).read_text())
    known = {"name", "case", "controller", "fixed", "grid", "random", "samples", "seed"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"campaign key {unknown[0]!r} is not known; allowed: "
                         + ", ".join(sorted(known)))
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
            key = json.dumps({"case": c.case, "controller": c.controller, "fixed": c.fixed,
                              "params": params, "seed": seed}, sort_keys=True)
            out.append(Scenario(hashlib.sha1(key.encode()).hexdigest()[:16], params, seed))
    return out


def run_scenario(c: Campaign, sc: Scenario) -> dict:
    """One row: parameters, seed, metrics and exit status; a failure is a row with its reason."""
    from ..analysis.metrics import trajectory_metrics
    from .api import simulate
    row = {"id": sc.id, "params": sc.params, "seed": sc.seed}
    try:
        r = simulate(c.case, c.controller, seed=sc.seed, **(c.fixed | sc.params))
    except Exception as exc:   # recorded, never dropped: a bad scenario must not stop the rest
        return row | {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}
    m = trajectory_metrics(r)
    m.pop("units", None)
    f = r.metadata.get("failure")
    return row | {"status": r.status, "reason": None if f is None else str(f), "metrics": m,
                  "kinematics": r.metadata["vehicle"]["kinematics"],
                  "allocation": r.metadata["controller"]["allocation"]}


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


def _local_map(c: Campaign, todo: list[Scenario], workers: int):
    from concurrent.futures import ProcessPoolExecutor, as_completed
    if workers <= 1:
        for sc in todo:
            yield run_scenario(c, sc)
        return
    import multiprocessing as mp
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as ex:
        futs = [ex.submit(run_scenario, c, sc) for sc in todo]
        for f in as_completed(futs):
            yield f.result()


def _dask_map(c: Campaign, todo: list[Scenario], scheduler):
    from distributed import Client, as_completed
    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futs = [client.submit(run_scenario, c, sc, pure=False) for sc in todo]
        for f in as_completed(futs):
            yield f.result()
    finally:
        if not isinstance(scheduler, Client):
            client.close()


def run_campaign(c: Campaign, results: str | Path, workers: int | None = None,
                 scheduler=None, progress: bool = True, limit: int | None = None) -> dict:
    """Run what is not yet in ``results`` (JSON lines), appending each row as it finishes.

    ``scheduler``: a Dask scheduler address (``tcp://...``) or ``distributed.Client``; default
    a local process pool with ``workers`` processes (all cores). ``limit`` stops after that
    many new rows (used to test an interruption).
    """
    from tqdm import tqdm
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
        for row in it:
            fh.write(json.dumps(row, sort_keys=True) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            n_new += 1
            bar.update()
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
    for ch in ("z", "phi", "theta", "psi"):
        for m in metrics:
            v = np.array([r["metrics"][ch][m] for r in ok if r["metrics"][ch][m] is not None],
                         float)
            if v.size:
                out["metrics"][f"{ch}.{m}"] = {"mean": float(v.mean()), "std": float(v.std()),
                                               "min": float(v.min()), "max": float(v.max()),
                                               "n": int(v.size)}
    return out
