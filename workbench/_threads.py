"""How the workbench's own processes ask OpenMP's idle threads to wait: asleep, not spinning.

numba's default threading layer here is OpenMP (libgomp), whose idle workers spin for
a while after every parallel region before they sleep.  A mission batch launches a
parallel kernel at every re-plan instant (hundreds per batch) with Python work in
between, so the spinning workers only burn a core the main thread or another process
needs: on the 2-core reference machine, flying 400 runs in 10-step segments took 10×
the CPU time of one long segment, and two sweep workers each stole the core the other
one was computing on.  Passive waiting (sleep at once) removes that and costs a few
microseconds of wake-up per launch.

The policy is the environment variable ``OMP_WAIT_POLICY``, read once when libgomp is
loaded (at the first parallel kernel).  The environment belongs to whoever runs the
process, so importing `workbench` leaves it alone.  The policy is set only where the
workbench owns the process: the ``workbench`` command (`workbench.cli.main` run as the
program, ``workbench bench`` included, and so every process it starts) and the helper
and worker processes of an embedded Dask cluster (`workbench.local_cluster`).  A value
the user set is always kept.  A program that imports the workbench can ask for the same
by setting ``OMP_WAIT_POLICY=PASSIVE`` before its first parallel kernel.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

WAIT_POLICY_VAR = "OMP_WAIT_POLICY"
WAIT_POLICY = "PASSIVE"


def with_wait_policy(env: Mapping[str, str]) -> dict[str, str]:
    """A copy of ``env`` (for a child process) asking for passive waiting unless it sets a policy already."""
    out = dict(env)
    out.setdefault(WAIT_POLICY_VAR, WAIT_POLICY)
    return out


def own_process() -> None:
    """Ask for passive waiting in this process and the processes it starts, unless the user set a policy.

    Only for a process the workbench owns (the ``workbench`` command), and before its first
    parallel kernel: libgomp reads the variable once, when it is loaded.
    """
    os.environ.setdefault(WAIT_POLICY_VAR, WAIT_POLICY)
