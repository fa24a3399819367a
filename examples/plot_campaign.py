"""
A campaign, on local cores and on Dask
======================================

:func:`quadadrc.campaign` runs many scenarios of one case and controller (a grid, a
Monte-Carlo draw, or both) in parallel, appends one row per scenario to a JSON-lines file
and resumes after an interruption. Here: Case 1 with LADRC over five loads and four
observer bandwidths (20 scenarios, 5 s each), on two local processes, then again on a Dask
cluster of two worker processes started on this machine, which must give the same rows.
The same specification as a TOML file runs from the command line
(``quadadrc campaign FILE.toml --out DIR``; ``docs/campaigns.md``).

Dask starts its workers as new Python processes, which import the script that started them:
the work below sits under ``if __name__ == "__main__":`` so that they do not run it again (as
in any script that starts processes).

Run it as a script: ``python examples/plot_campaign.py [--out DIR]``.
"""

import argparse
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import quadadrc

LOADS = [0.0, 1.5, 3.0, 4.5, 6.0]            # kg on board
W0_SCALES = [0.5, 1.0, 1.5, 2.0]            # every observer's bandwidth times this
SPEC = {"name": "load-w0", "case": 1, "controller": "ladrc", "seed": 0,
        "fixed": {"t_final": 5.0},
        "grid": {"load_mass": LOADS, "w0_scale": W0_SCALES}}

# %%
# On local cores
# --------------
# ``workers=2`` runs two local processes; ``results`` names the JSON-lines file the rows are
# appended to (``None``: a temporary one).

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="A campaign on local cores and on Dask")
    ap.add_argument("--out", type=Path, default=None,
                    help="folder for the results and figures (default: a temporary one)")
    args, _ = ap.parse_known_args()
    _tmp = tempfile.TemporaryDirectory()
    out = args.out or Path(_tmp.name)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "load-w0.jsonl"

    local = quadadrc.campaign(SPEC, results, workers=2, restart=True)
    print(f"{local.scenarios} scenarios: {local.ran} run, {local.skipped} skipped")
    assert local.scenarios == local.ran == len(LOADS) * len(W0_SCALES)
    assert all(row["status"] == "ok" for row in local.rows)
    print("first row:", {k: local.rows[0][k] for k in ("id", "params", "seed", "status")})

# %%
# Resuming
# --------
# A second run into the same file skips every scenario already there (an interrupted
# campaign picks up where it stopped).

if __name__ == "__main__":
    again = quadadrc.campaign(SPEC, results, workers=2)
    print(f"rerun: {again.ran} run, {again.skipped} skipped")
    assert again.ran == 0 and again.skipped == local.scenarios

# %%
# The summary
# -----------
# Per channel and metric (``"z.settling_time"``, ...): mean, standard deviation, smallest
# and largest over the successful rows, and the failures. The campaign file gets the same
# beside it (``<name>_summary.json``) when run from the command line.

if __name__ == "__main__":
    s = local.summary
    print(f"{s['ok']} of {s['rows']} ok, {len(s['failed'])} failed")
    for ch in ("z", "phi"):
        st = s["metrics"][f"{ch}.settling_time"]
        print(f"{ch:<4} settling time: mean {st['mean']:.3f} s, std {st['std']:.3f} s, "
              f"range {st['min']:.3f}-{st['max']:.3f} s")
        values = [r["metrics"][ch]["settling_time"] for r in local.rows]
        assert np.isclose(st["mean"], np.mean(values)) and st["max"] == max(values)

# %%
# The same campaign on Dask
# -------------------------
# ``scheduler`` takes a Dask client (or a scheduler's address, ``tcp://host:port``); each
# task is a batch of scenarios. Here a ``LocalCluster`` of two worker processes on this
# machine stands in for a real cluster. Give each worker a single thread
# (``threads_per_worker=1``, ``dask worker --nthreads 1``): two batches in threads of one
# worker process are not supported. The simulations are deterministic: the rows are the
# local ones, to the last bit.

if __name__ == "__main__":
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("Dask is not installed (pip install 'quadadrc[cluster]'): skipped")
    else:
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            on_dask = quadadrc.campaign(SPEC, scheduler=client)
        print(f"on Dask: {on_dask.ran} scenarios run")

        def by_id(rows):
            return {r["id"]: (r["status"], r["metrics"]) for r in rows}
        assert by_id(on_dask.rows) == by_id(local.rows)
        print("the Dask rows equal the local rows")

# %%
# A map of the results
# --------------------
# The altitude's settling time over the load and the observer bandwidth. The controller's
# mass value stays the take-off 8 kg whatever the load, so the load changes the true input
# gain of the altitude channel.

if __name__ == "__main__":
    cell = {(r["params"]["load_mass"], r["params"]["w0_scale"]): r["metrics"] for r in local.rows}
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for ax, (ch, what) in zip(axes, (("z", "altitude"), ("phi", "roll")), strict=True):
        grid = np.array([[cell[(m, w)][ch]["settling_time"] for m in LOADS] for w in W0_SCALES])
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        mid = 0.5 * (grid.min() + grid.max())
        for i in range(len(W0_SCALES)):
            for j in range(len(LOADS)):
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center",
                        color="k" if grid[i, j] > mid else "w")
        ax.set_xticks(range(len(LOADS)), [f"{m:g}" for m in LOADS])
        ax.set_yticks(range(len(W0_SCALES)), [f"{w:g}" for w in W0_SCALES])
        ax.set_xlabel("load on board [kg]")
        ax.set_ylabel("observer bandwidth: w0 / default w0")
        ax.set_title(f"{what} settling time (2 %) [s]")
        fig.colorbar(im, ax=ax, label="s")
    fig.suptitle("Case 1, LADRC: a 20-scenario campaign")
    fig.savefig(out / "campaign_map.png")
    print("done")
