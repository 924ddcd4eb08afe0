"""Aerial Docking Workbench: plan, re-plan and simulate multirotor docking onto a moving leader.

The core (planning, estimation, selection, control, dynamics, mission) is headless;
`workbench.app` is a thin viser view over it.  Units are SI throughout (m, s, kg, rad, N),
world frame ENU with z up.
"""

from workbench import _numba_cache

__version__ = "0.1.0"

GRAVITY = 9.81
"""Magnitude of gravitational acceleration, m/s² (acts along −z)."""

# Before any kernel is decorated: numba's cache for the package's kernels is stamped with a
# digest of all of its sources, so an edit anywhere recompiles (nothing is deleted).
_numba_cache.register()
