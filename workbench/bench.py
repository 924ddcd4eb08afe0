"""`workbench bench`: the performance figures of SPEC §11.

Each section is a function returning a dict of JSON-ready figures; sections are
measured after a warm-up (numba compilation, caches) and report the best of a few
repeats, since the machine's other load only ever makes a repeat slower.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Callable

import numpy as np

Section = Callable[[bool], dict]


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up: compilation and first-touch of buffers
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def bench_planner(quick: bool) -> dict:
    """Planner throughput (t_i, t_f, J*, snap L2/L1, peaks and feasibility), one core."""
    from workbench.planning import plan_interception

    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    for n in (10**3, 10**5, 10**6):
        leaders = rng.uniform(-40.0, 40.0, size=(n, 3))
        vels = rng.uniform(-6.0, 6.0, size=(n, 3))
        repeats = 3 if quick else (50 if n <= 10**3 else 10)

        def run() -> None:
            plan_interception((0.0, 0.0, 0.0), leaders, vels, w1=1.5, w2=1.8, r_s=1.5, paths=False)

        out[str(n)] = n / _best_time(run, repeats)
    return {"planner_hyp_per_s": out}


SECTIONS: dict[str, Section] = {
    "planner": bench_planner,
}

TARGETS = {
    "planner_hyp_per_s": ("≥ 1e7 hypotheses/s at N = 1e6 (one core)", lambda v: v["1000000"] >= 1e7),
}


def run_bench(*, only: str | None, as_json: bool, quick: bool) -> int:
    """Run the benchmark sections and print them (as a table, or one JSON object)."""
    names = list(SECTIONS) if not only else [s.strip() for s in only.split(",") if s.strip()]
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        print(
            f"workbench bench: error: --only {','.join(unknown)} is not a section; "
            f"choose from {', '.join(SECTIONS)}",
            file=sys.stderr,
        )
        return 2
    results: dict = {}
    for name in names:
        results.update(SECTIONS[name](quick))
    if as_json:
        print(json.dumps(results))
        return 0
    for key, value in results.items():
        target = TARGETS.get(key)
        verdict = ""
        if target is not None:
            verdict = f"   target {target[0]}: {'met' if target[1](value) else 'NOT met'}"
        if isinstance(value, dict):
            print(f"{key}:{verdict}")
            for k, v in value.items():
                print(f"  {k:>10}: {v:,.4g}")
        else:
            print(f"{key}: {value:,.4g}{verdict}")
    return 0
