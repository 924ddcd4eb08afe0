"""One process-wide thread pool for the compiled kernels that release the GIL.

The particle filter and the smooth planner split their rows (runs, hypotheses) into
contiguous blocks and run the same ``nogil`` kernel on views of each block, one block on
the calling thread and the others here.  Rows are independent, so the results are bit
for bit those of one call over all rows.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Any

import numpy as np

from workbench.errors import ParameterError

_POOL: ThreadPoolExecutor | None = None
_LOCK = threading.Lock()


def _forget_in_child() -> None:
    # a forked child has none of the parent's threads: a pool inherited from it would queue
    # work that never runs, so the child makes its own on first use
    global _POOL, _LOCK
    _POOL = None
    _LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)


def shared_pool() -> ThreadPoolExecutor:
    """The pool (created on first use, one thread per CPU)."""
    global _POOL
    with _LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=cpu_count(), thread_name_prefix="workbench")
        return _POOL


def cpu_count() -> int:
    """CPUs this process may use (its affinity mask where the OS has one)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def use_threads(parallel: bool | str, n: int, min_rows: int) -> bool:
    """A ``parallel`` option resolved: ``"auto"`` means from ``min_rows`` rows (runs,
    hypotheses) on, below which starting threads costs more than it saves.

    Raises:
        ParameterError: ``parallel`` is not ``"auto"``, True or False.
    """
    if parallel not in ("auto", True, False):
        raise ParameterError("parallel", parallel, "'auto', True or False")
    return n >= min_rows if parallel == "auto" else bool(parallel)


def row_blocks(n: int, workers: int) -> list[tuple[int, int]]:
    """``workers`` contiguous, non-empty ``[a, b)`` blocks covering ``range(n)``."""
    edges = np.linspace(0, n, max(min(workers, n), 1) + 1).astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def run_blocks(job: Callable[[int, int], Any], blocks: Sequence[tuple[int, int]]) -> None:
    """``job(a, b)`` for every block: the first on this thread, the others on the pool.

    Every job is waited for before this returns or raises; an exception of the first
    block, else of the first other block that raised one, is raised here.  A job must not
    call `run_blocks` itself (it would wait for work queued behind it).
    """
    futures = [shared_pool().submit(job, a, b) for a, b in blocks[1:]]
    try:
        if blocks:
            job(*blocks[0])
    finally:
        # every block finishes before anything is raised: a caller's arrays must not be
        # written to after it has moved on
        wait(futures)
    for fut in futures:
        fut.result()
