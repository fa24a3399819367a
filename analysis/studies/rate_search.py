"""Grid search of the adaptation rates of bp-aladrc (the paper gives none).

The rule (docs/controllers.md, "Fair tuning"): every controller shares LADRC's bandwidths
and the rotor lift limits; the extra knobs of the paper's method (network learning rate, PD
adaptation rate, mass adaptation rate) are chosen on a stated grid to minimise one cost over
the three case studies, so the paper's method gets its best shot and no baseline is detuned.
Run: python -m quadadrc.analysis.studies.rate_search --out reports/data/adaptive_rates.json
(the report shows the stored file; rerun it when a law or a default changes)."""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from dataclasses import dataclass

from tqdm import tqdm

from ...model.dynamics import CHANNELS
from ...outdir import write_atomic
from ...sim.metrics import step_metrics
from .cases import simulate

__all__ = ["GRID", "MASS_TOLERANCE", "RateSearch", "cost", "grid_search"]

GRID = {
    "bp_learning_rate": (0.0, 5.0, 20.0, 50.0),
    "pd_rate": (0.0, 0.01, 0.03, 0.1),
    "mass_rate": (0.3, 1.0, 3.0, 10.0),
}
CASES = (1, 2, 3)
MASS_TOLERANCE = 0.01    # an estimator must end within 1 % of the true mass in Case 3


def cost(result) -> float:
    """Sum over channels of ITAE / |final reference| (inf for a failed or diverged run)."""
    if not result.ok:
        return math.inf
    total = 0.0
    for ch in CHANNELS:
        r = result[f"{ch}_ref"]
        total += step_metrics(result.t, result[ch], r).itae / abs(r[-1])
    return total


@dataclass(frozen=True)
class RateSearch:
    """What :func:`grid_search` found: the rule, the grid, a row per combination (its rates,
    each case's cost, the summed cost, Case 3's final mass error) and the best admissible
    row. ``as_dict()`` is reports/data/adaptive_rates.json's content."""

    rule: str
    grid: dict
    rows: list
    best: dict

    def __repr__(self) -> str:
        rates = ", ".join(f"{k} {self.best[k]:g}" for k in self.grid)
        return (f"RateSearch over {len(self.rows)} combinations: best {rates} (summed cost "
                f"{self.best['cost']:.4g})")

    def as_dict(self) -> dict:
        return {"rule": self.rule, "grid": self.grid, "rows": self.rows, "best": self.best}


def grid_search(grid: dict = GRID, cases=CASES, progress: bool = True) -> RateSearch:
    """Every combination of ``grid`` run on ``cases`` (bp-aladrc), costed by :func:`cost`;
    the best is the cheapest whose Case-3 mass estimate ends within ``MASS_TOLERANCE``."""
    keys = list(grid)
    rows = []
    combos = list(itertools.product(*grid.values()))
    for combo in tqdm(combos, disable=not progress, desc="bp-aladrc rates"):
        kw = dict(zip(keys, combo, strict=True))
        res = {c: simulate(c, "bp-aladrc", **kw) for c in cases}
        per_case = {c: cost(r) for c, r in res.items()}
        row = kw | {f"cost_case{c}": v for c, v in per_case.items()}
        row["cost"] = float(sum(per_case.values()))
        if 3 in res:
            r3 = res[3]
            row["mass_error_case3"] = float(abs(r3["mass_hat"][-1] - r3["total_mass"][-1])
                                            / r3["total_mass"][-1])
        rows.append(row)
    admissible = [r for r in rows if r.get("mass_error_case3", 0.0) <= MASS_TOLERANCE]
    best = min(admissible or rows, key=lambda r: r["cost"])
    return RateSearch(rule="minimise the sum over Cases 1-3 of sum_ch ITAE_ch / |r_ch|, among "
                           f"the rates whose Case-3 mass estimate ends within "
                           f"{MASS_TOLERANCE:.0%} of the true mass",
                      grid={k: list(v) for k, v in grid.items()}, rows=rows, best=best)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="adaptive_rates.json")
    a = ap.parse_args()
    t0 = time.perf_counter()
    res = grid_search().as_dict()
    res["wall_time_s"] = time.perf_counter() - t0
    for row in res["rows"]:    # strict JSON: a failed combination's infinite cost is null
        for k, v in row.items():
            if isinstance(v, float) and not math.isfinite(v):
                row[k] = None
    write_atomic(a.out, json.dumps(res, indent=1, allow_nan=False))
    print(json.dumps(res["best"], indent=1))


if __name__ == "__main__":
    main()
