"""The embedded Dask cluster of `workbench sweep`, run in a process session of its own.

A terminal's Ctrl-C goes to every process of its foreground group.  A `LocalCluster`
started inside the command would put its scheduler, nannies and workers in that group,
and each of them would print its own traceback.  So the cluster lives in a helper
process started in a new session (``python -m workbench.local_cluster``): only the
command sees the Ctrl-C, and it stops the cluster itself.  The helper prints its
scheduler's address on one line, and shuts the cluster down when its standard input
closes — when the command ends, however it ends (even killed).
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from workbench._process import own_process_env
from workbench.errors import WorkbenchError

START_TIMEOUT_S = 120.0
"""How long the helper may take to start its workers."""
READY = "scheduler "


class ClusterError(WorkbenchError):
    """The embedded cluster did not start."""


@contextmanager
def local_cluster(workers: int, *, timeout: float = START_TIMEOUT_S) -> Iterator[str]:
    """Run an embedded cluster of ``workers`` single-threaded worker processes; yields its address.

    Args:
        workers: Worker processes (≥ 1).
        timeout: Seconds to wait for the workers to start.

    Raises:
        ClusterError: The helper failed or did not report within ``timeout``.
    """
    import workbench

    # the helper (and the workers it spawns) import this very workbench: its package root
    # first on the path, and no current directory that could hold another one (-P)
    root = str(Path(workbench.__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
    # the helper and its workers are the workbench's own processes: idle OpenMP threads of one
    # worker must not spin on the core another worker computes on, nor stall on huge pages
    # (see `workbench._process`)
    env = own_process_env(env)
    proc = subprocess.Popen(
        [sys.executable, "-P", "-m", "workbench.local_cluster", str(int(workers))],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        start_new_session=True,  # out of the terminal's foreground group: Ctrl-C is ours alone
    )
    try:
        address = _read_address(proc, timeout)
        yield address
    finally:
        with suppress(OSError, ValueError):
            assert proc.stdin is not None
            proc.stdin.close()  # the helper's cue to stop its cluster
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            with suppress(OSError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            with suppress(OSError, ValueError):
                assert stream is not None
                stream.close()


def _read_address(proc: subprocess.Popen, timeout: float) -> str:
    assert proc.stdout is not None and proc.stderr is not None
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if sel.select(timeout=0.5):
            line = proc.stdout.readline()
            if line.startswith(READY):
                return line[len(READY):].strip()
            if not line:  # the helper ended
                break
        if proc.poll() is not None:
            break
    err = ""
    if proc.poll() is not None:
        err = (proc.stderr.read().strip().splitlines() or [""])[-1][:200]
    raise ClusterError(f"the embedded Dask cluster did not start{': ' + err if err else ' in time'}")


def main(argv: list[str] | None = None) -> int:
    """The helper: start the cluster, print its address, stop when stdin closes."""
    from distributed import LocalCluster

    args = sys.argv[1:] if argv is None else argv
    n = max(1, int(args[0])) if args else 1
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # never ours to act on (a new session gets none anyway)
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=logging.ERROR,
    )
    try:
        print(READY + str(cluster.scheduler_address), flush=True)
        sys.stdin.read()  # until the command closes it (or dies)
    finally:
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        with suppress(Exception):
            cluster.close(timeout=20)
    return 0


if __name__ == "__main__":  # pragma: no cover - run as the helper process
    sys.exit(main())
