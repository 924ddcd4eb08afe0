"""The shared thread pool the particle filter and the smooth planner split their rows over."""

from __future__ import annotations

import multiprocessing as mp
import sys

import numpy as np
import pytest

from workbench._pool import row_blocks, run_blocks


def test_row_blocks_cover_every_row_once() -> None:
    for n in (0, 1, 2, 5, 97, 1000):
        for workers in (1, 2, 3, 8, 200):
            blocks = row_blocks(n, workers)
            rows = [i for a, b in blocks for i in range(a, b)]
            assert rows == list(range(n))
            assert all(b > a for a, b in blocks) and len(blocks) <= max(workers, 1)


def test_run_blocks_raises_what_a_block_raised_after_every_block_ran() -> None:
    done: list[tuple[int, int]] = []

    def job(a: int, b: int) -> None:
        done.append((a, b))
        if a > 0:
            raise ValueError(f"block {a}")

    with pytest.raises(ValueError, match="block"):
        run_blocks(job, row_blocks(10, 3))
    assert sorted(done) == row_blocks(10, 3)


def _plan_in_child(queue: "mp.Queue[bool]") -> None:
    from workbench.planning.smooth import plan_smooth

    leaders, vels, kw = _batch()
    plan = plan_smooth((0.0, 0.0, 0.0), leaders, vels, parallel=True, **kw)
    queue.put(bool(np.all(plan.valid)))


def _batch() -> tuple[np.ndarray, np.ndarray, dict]:
    rng = np.random.default_rng(0)
    return (rng.uniform(-30.0, 30.0, (64, 3)), rng.uniform(-5.0, 5.0, (64, 3)),
            dict(w1=1.5, w2=1.8, r_s=1.5, order=3, c2=0.0, c3=1.0))


@pytest.mark.skipif(sys.platform != "linux", reason="fork start method")
def test_a_forked_child_plans_on_threads_of_its_own() -> None:
    """A child forked after the parent used the pool has none of its threads: work queued
    on the inherited pool would never run (the child hung before the pool was reset at fork)."""
    from workbench.planning.smooth import plan_smooth

    leaders, vels, kw = _batch()
    assert np.all(plan_smooth((0.0, 0.0, 0.0), leaders, vels, parallel=True, **kw).valid)  # the pool exists now
    ctx = mp.get_context("fork")
    queue: mp.Queue[bool] = ctx.Queue()
    child = ctx.Process(target=_plan_in_child, args=(queue,))
    child.start()
    child.join(120)
    if child.exitcode is None:
        child.kill()
        child.join()
        pytest.fail("the forked child never finished planning")
    assert child.exitcode == 0 and queue.get(timeout=10)
