"""Settings of the processes the workbench owns: idle OpenMP threads sleep, numpy asks for no huge pages.

**OpenMP's wait policy.** numba's default threading layer here is OpenMP (libgomp), whose
idle workers spin for a while after every parallel region before they sleep.  A mission
batch launches a parallel kernel at every re-plan instant (hundreds per batch) with Python
work in between, so the spinning workers only burn a core the main thread or another
process needs: on the 2-core reference machine, flying 400 runs in 10-step segments took
10× the CPU time of one long segment, and two sweep workers each stole the core the other
one was computing on.  Passive waiting (sleep at once) removes that and costs a few
microseconds of wake-up per launch.  The policy is the environment variable
``OMP_WAIT_POLICY``, read once when libgomp is loaded (at the first parallel kernel).

**Transparent huge pages.** On Linux numpy advises the kernel to back every array of 4 MB
or more with 2 MB pages (``madvise(MADV_HUGEPAGE)``).  With the kernel's usual setting for
such advice (``/sys/kernel/mm/transparent_hugepage/defrag`` = ``madvise``) a page fault in
an advised region compacts memory on the spot when no free 2 MB page is at hand, and a
Monte Carlo batch writes a fresh flight log of ~160 MB (400 runs): on the reference
machine one batch in four or five then spent 0.3–1.5 s in the kernel, and ran at 236
missions/s instead of ~400 (twelve batches: 236–427/s with the advice, 377–398/s without,
medians 399 and 394).  The workbench's own processes ask numpy not to advise, through
numpy's own switch ``NUMPY_MADVISE_HUGEPAGE=0`` (read when numpy is imported, so also set
in this process directly).

Both belong to whoever runs the process, so importing `workbench` changes neither.  They
are set only where the workbench owns the process: the ``workbench`` command
(`workbench.cli.main` run as the program, ``workbench bench`` included, and so every
process it starts) and the helper and worker processes of an embedded Dask cluster
(`workbench.local_cluster`).  A value the user set is always kept.  A program that imports
the workbench can ask for the same by setting ``OMP_WAIT_POLICY=PASSIVE`` and
``NUMPY_MADVISE_HUGEPAGE=0`` before it imports numpy.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

WAIT_POLICY_VAR = "OMP_WAIT_POLICY"
WAIT_POLICY = "PASSIVE"
HUGEPAGE_VAR = "NUMPY_MADVISE_HUGEPAGE"
HUGEPAGE = "0"


def own_process_env(env: Mapping[str, str]) -> dict[str, str]:
    """A copy of ``env`` for a child process the workbench owns: passive waiting and no
    huge-page advice, unless ``env`` chooses otherwise."""
    out = dict(env)
    out.setdefault(WAIT_POLICY_VAR, WAIT_POLICY)
    out.setdefault(HUGEPAGE_VAR, HUGEPAGE)
    return out


def numpy_hugepage_advice(on: bool) -> bool:
    """Switch numpy's huge-page advice for new arrays in this process; returns the previous setting."""
    try:
        from numpy._core import multiarray
    except ImportError:  # numpy 1.x
        from numpy.core import multiarray  # type: ignore[no-redef]
    return bool(multiarray._set_madvise_hugepage(bool(on)))  # type: ignore[attr-defined]  # numpy's private switch


def own_process() -> None:
    """Set up this process (and the processes it starts) as the workbench's own, keeping what the user set.

    Only for a process the workbench owns (the ``workbench`` command), and before its first
    parallel kernel: libgomp reads its variable once, when it is loaded.
    """
    os.environ.setdefault(WAIT_POLICY_VAR, WAIT_POLICY)
    if HUGEPAGE_VAR not in os.environ:
        os.environ[HUGEPAGE_VAR] = HUGEPAGE
        numpy_hugepage_advice(False)  # numpy read the variable when it was imported, before this
