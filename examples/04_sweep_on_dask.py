"""Run a sweep on a Dask cluster

A tiny Monte Carlo design study: vary the phase-1 weight w1, fly a few seeds per value on
a Dask cluster, and read the success rate and median time to dock per grid point. The
cluster here is a `LocalCluster` this script starts; give `run_sweep` the address of any
running scheduler (`tcp://host:port`) to use a real one. The sweep writes its rows
(CSV, Parquet) and `summary.json` to `--out`, and resumes there if interrupted.

    python examples/04_sweep_on_dask.py --out sweep-out --seeds 4
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from distributed import LocalCluster

from workbench.sweep import format_summary, run_sweep


def main(*, out: Path = Path("sweep-out"), seeds: int = 4, workers: int = 2,
         values: str = "1.0,2.5") -> None:
    """Sweep ``planner.w1`` over ``values`` with ``seeds`` missions each on ``workers`` processes.

    Args:
        out: Output directory (created; resumed when it holds this sweep already).
        seeds: Missions per grid point.
        workers: Worker processes of the local cluster.
        values: The w1 values, a list ``1,2.5`` or a range ``1:3:5``.
    """
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        result = run_sweep(
            "default",
            vary=[f"planner.w1={values}"],
            seeds=seeds,
            out=out,
            scheduler=cluster.scheduler_address,
            overrides=["mission.time_limit=15"],  # short missions: this is a demonstration
            png=False,
            show_progress=False,
        )
    print(format_summary(result))
    print(f"{len(result.rows)} missions; tables and summary.json in {result.out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("sweep-out"))
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--values", default="1.0,2.5", help="w1 values: a list 1,2.5 or a range 1:3:5")
    a = parser.parse_args()
    main(out=a.out, seeds=a.seeds, workers=a.workers, values=a.values)
