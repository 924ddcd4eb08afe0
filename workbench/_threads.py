"""How numba's worker threads wait between parallel kernels.

numba's default threading layer here is OpenMP (libgomp), whose idle workers spin for
a while after every parallel region before they sleep.  A mission batch launches a
parallel kernel at every re-plan instant (hundreds per batch) with Python work in
between, so the spinning workers only burn a core the main thread or another process
needs: on the 2-core reference machine, flying 400 runs in 10-step segments took 10×
the CPU time of one long segment.  Passive waiting (sleep at once) removes that and
costs a few microseconds of wake-up per launch.

The setting must be in the environment before libgomp is loaded, i.e. before the
first parallel kernel runs, so `configure` is called when `workbench` is imported.
A value the user set is kept.
"""

from __future__ import annotations

import os

WAIT_POLICY = "PASSIVE"


def configure() -> None:
    """Ask OpenMP for passive waiting unless ``OMP_WAIT_POLICY`` is set already."""
    os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)
