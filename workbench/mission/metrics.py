"""Mission metrics (SPEC §7), computed from a flight log and the plans that were in force.

The flown snap comes from the simulated acceleration (a function of the state, logged
at the control rate), differentiated twice by a Savitzky–Golay filter: a local cubic
fit over ``SNAP_WINDOW_S`` is the "light low-pass", and it never differentiates
positions.  The reference snap is the smooth-part snap of the plan in force at each
instant, evaluated in closed form.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.ndimage import convolve1d
from scipy.signal import savgol_coeffs

from workbench.planning.reference import evaluate_paths

SNAP_WINDOW_S = 0.3
"""Savitzky–Golay window for the flown snap, s (15 samples at 50 Hz)."""


@lru_cache(maxsize=32)
def _second_derivative_filter(window: int, poly: int, dt: float) -> np.ndarray:
    """Savitzky–Golay coefficients for the 2nd derivative (computed once per grid)."""
    return savgol_coeffs(window, poly, deriv=2, delta=dt, use="conv")


def flown_snap_xy(time: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """``|d²a_xy/dt²|`` of a flown acceleration trace, m/s⁴.

    Args:
        time: Uniform sample times, s, (n,).
        accel: Flown acceleration, m/s², (n, 3).
    """
    n = time.shape[0]
    if n < 5:
        return np.zeros(n)
    dt = float(time[1] - time[0])
    win = max(5, int(round(SNAP_WINDOW_S / dt)) | 1)
    if win > n:
        win = n if n % 2 == 1 else n - 1
    poly = min(3, win - 1)
    coeffs = _second_derivative_filter(win, poly, round(dt, 12))
    # edges: hold the end values (the derivative there is of the fitted interior)
    d2 = convolve1d(accel[:, :2], coeffs, axis=0, mode="nearest")
    return np.linalg.norm(d2, axis=1)


def reference_snap_xy(time: np.ndarray, path_times: np.ndarray, paths: np.ndarray) -> np.ndarray:
    """Smooth-part ``|snap_xy|`` of the plan in force at each time, m/s⁴.

    Args:
        time: Sample times, s, (n,).
        path_times: Times each path took effect, s, ascending, (P,).
        paths: Packed paths, (P, PATH_SIZE).
    """
    idx = np.searchsorted(path_times, time, side="right") - 1
    idx = np.clip(idx, 0, len(path_times) - 1)
    # snap of each sample's plan in force; the jumps between phases and plans have no
    # finite snap and are not part of it (after t_f the reference has none)
    values, _ = evaluate_paths(paths[idx], np.asarray(time, dtype=np.float64)[:, None], n_deriv=5)
    return np.linalg.norm(values[:, 0, 4, :2], axis=1)


def run_metrics(
    *,
    time: np.ndarray,
    follower_v: np.ndarray,
    follower_a: np.ndarray,
    tilt: np.ndarray,
    path_times: np.ndarray,
    paths: np.ndarray,
    docked: bool,
    dock_time: float,
    min_distance: float,
    contact_speed: float,
    replans: int,
    commit_time: float,
    status: str,
) -> dict[str, float | int | bool | str | None]:
    """The metrics of one mission (SPEC §7); NaN-free: missing values are None.

    Args:
        time: Log times while the run flew, s, (n,).
        follower_v, follower_a: Flown velocity (m/s) and acceleration (m/s²), (n, 3).
        tilt: Flown tilt, rad, (n,).
        path_times, paths: The follower's plans and when each took effect.
        docked: Whether the follower docked.
        dock_time: When, s (NaN if not).
        min_distance: Closest approach to the docking point, m.
        contact_speed: Relative speed at docking, m/s (NaN if not docked).
        replans: Number of re-plans that produced a new path.
        commit_time: When the greedy strategy committed, s (NaN if never).
        status: How the mission ended.
    """
    snap_flown = flown_snap_xy(time, follower_a)
    snap_ref = reference_snap_xy(time, path_times, paths)

    def opt(x: float) -> float | None:
        return None if not math.isfinite(x) else float(x)

    return {
        "docked": bool(docked),
        "status": status,
        "time_to_dock": opt(dock_time) if docked else None,
        "miss_distance": float(min_distance),
        "contact_speed": opt(contact_speed) if docked else None,
        "peak_speed": float(np.max(np.linalg.norm(follower_v, axis=1))) if len(time) else 0.0,
        "peak_accel": float(np.max(np.linalg.norm(follower_a, axis=1))) if len(time) else 0.0,
        "peak_tilt_deg": math.degrees(float(np.max(tilt))) if len(time) else 0.0,
        "snap_xy_flown": float(np.mean(snap_flown)) if len(time) else 0.0,
        "snap_xy_reference": float(np.mean(snap_ref)) if len(time) else 0.0,
        "replans": int(replans),
        "commit_time": opt(commit_time),
        "flight_time": float(time[-1] - time[0]) if len(time) > 1 else 0.0,
    }


METRIC_KEYS = (
    "docked", "time_to_dock", "miss_distance", "contact_speed", "peak_speed", "peak_accel",
    "peak_tilt_deg", "snap_xy_flown", "snap_xy_reference", "replans", "commit_time",
)


def summarise(missions: list[dict]) -> dict[str, float | int | None]:
    """Success rate and mean/median of every numeric metric over missions."""
    out: dict[str, float | int | None] = {"missions": len(missions)}
    if not missions:
        return out
    out["success_rate"] = float(np.mean([m["docked"] for m in missions]))
    for key in METRIC_KEYS:
        if key == "docked":
            continue
        vals = [m[key] for m in missions if m.get(key) is not None]
        out[f"{key}_mean"] = float(np.mean(vals)) if vals else None
        out[f"{key}_median"] = float(np.median(vals)) if vals else None
    return out
