"""Workbench plans as rotorpy trajectory objects (flat outputs with exact derivatives).

rotorpy's controllers consume a *trajectory*: any object with ``update(t)`` returning the
flat-output dict ``x, x_dot, x_ddot, x_dddot, x_ddddot`` (m, m/s … m/s⁴, world frame, z
up), ``yaw, yaw_dot, yaw_ddot`` (rad, rad/s, rad/s²).  `PlanTrajectory` is that object
for one packed plan, or for a schedule of plans each in force from its start time on (a
re-planned mission).  It evaluates the plan in force with the package's one path
evaluator (`workbench.planning.reference.reference_at`), so the derivatives are the
plan's analytic ones for any planner order — no finite differences.

The duck-typed protocol needs nothing from rotorpy, so this module does not import it:
a rotorpy user passes a `PlanTrajectory` to ``rotorpy.simulate`` or an ``Environment``
like any of rotorpy's own trajectories.  Yaw is held constant (the paper holds yaw,
§III-D).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from workbench.errors import ParameterError, require_finite
from workbench.planning.reference import I_T0, PATH_SIZE, evaluate_paths, reference_at

FLAT_KEYS = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
"""rotorpy's names of position and its first four derivatives, in order."""
N_FLAT = len(FLAT_KEYS)


def _check_rows(paths: ArrayLike) -> np.ndarray:
    rows = np.ascontiguousarray(np.atleast_2d(np.asarray(paths, dtype=np.float64)))
    if rows.ndim != 2 or rows.shape[1] != PATH_SIZE or rows.shape[0] == 0:
        raise ParameterError("paths", rows.shape, f"(PATH_SIZE,) or (P, PATH_SIZE) with P ≥ 1, PATH_SIZE = {PATH_SIZE}")
    if not np.all(np.isfinite(rows)):
        raise ParameterError("paths", "non-finite entries", "finite packed rows")
    return rows


class PlanTrajectory:
    """A rotorpy trajectory that follows the workbench plan in force at each instant.

    Args:
        paths: One packed plan (PATH_SIZE,) or a schedule (P, PATH_SIZE).
        path_times: When each plan of the schedule took effect, s, ascending, (P,)
            (default: each plan's own start time ``t0``).  Before the first time the first
            plan is in force (and it holds its start, `reference_at` clamps to ``t0``).
        yaw: Constant heading, rad.

    Example (a mission's flown plans, on rotorpy)::

        batch = run_missions(scenario)
        traj = PlanTrajectory(batch.paths[0], batch.path_times[0])
        traj.update(3.2)["x_dot"]
    """

    def __init__(self, paths: ArrayLike, path_times: ArrayLike | None = None, *, yaw: float = 0.0) -> None:
        self.rows = _check_rows(paths)
        if path_times is None:
            times = self.rows[:, I_T0].copy()
        else:
            times = np.atleast_1d(np.asarray(path_times, dtype=np.float64))
            if times.shape != (self.rows.shape[0],):
                raise ParameterError("path_times", times.shape, f"one time per plan, ({self.rows.shape[0]},)")
        if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0.0):
            raise ParameterError("path_times", times.tolist(), "finite times in ascending order, s")
        self.path_times = times
        self.yaw = require_finite("yaw", yaw)
        self._buf = np.empty(3 * N_FLAT)  # reference_at fills as many derivatives as fit

    def set_path(self, path: ArrayLike) -> None:
        """Replace the schedule by one plan (in force from now on)."""
        self.rows = _check_rows(path)[:1].copy()
        self.path_times = self.rows[:, I_T0].copy()

    def plan_index(self, t: float) -> int:
        """Index of the plan in force at time ``t`` (s)."""
        i = int(np.searchsorted(self.path_times, t, side="right")) - 1
        return min(max(i, 0), self.rows.shape[0] - 1)

    def update(self, t: float) -> dict[str, Any]:
        """Flat outputs at time ``t`` (s), as rotorpy's trajectories return them.

        Returns:
            ``x`` (m), ``x_dot`` (m/s), ``x_ddot`` (m/s²), ``x_dddot`` (m/s³), ``x_ddddot``
            (m/s⁴), each (3,), and ``yaw`` (rad), ``yaw_dot`` (rad/s), ``yaw_ddot`` (rad/s²).
        """
        buf = self._buf
        reference_at(self.rows[self.plan_index(float(t))], float(t), buf)
        out: dict[str, Any] = {k: buf[3 * j : 3 * j + 3].copy() for j, k in enumerate(FLAT_KEYS)}
        out["yaw"] = self.yaw
        out["yaw_dot"] = 0.0
        out["yaw_ddot"] = 0.0
        return out

    def evaluate(self, times: ArrayLike) -> dict[str, np.ndarray]:
        """Flat outputs at many times (vectorised `update`): each key (M, 3), yaw (M,).

        Args:
            times: Sample times, s, (M,).
        """
        tt = np.atleast_1d(np.asarray(times, dtype=np.float64))
        idx = np.clip(np.searchsorted(self.path_times, tt, side="right") - 1, 0, self.rows.shape[0] - 1)
        values, _ = evaluate_paths(self.rows[idx], tt[:, None], n_deriv=N_FLAT)
        out = {k: values[:, 0, j, :] for j, k in enumerate(FLAT_KEYS)}
        out["yaw"] = np.full(tt.shape, self.yaw)
        out["yaw_dot"] = np.zeros(tt.shape)
        out["yaw_ddot"] = np.zeros(tt.shape)
        return out
