"""Packed two-phase paths evaluated in numpy, many at once (layout: `workbench.planning.reference`)."""

from __future__ import annotations

import numpy as np

from workbench.planning.reference import I_C, I_SQRTQ, I_TF, I_TI, S_D0, S_P2, S_S, S_UHAT, S_V, S_V2


def positions(paths: np.ndarray, t_rel: np.ndarray) -> np.ndarray:
    """World positions (m) on packed paths at times after each path's start.

    Args:
        paths: Packed paths, (P, PATH_SIZE).
        t_rel: Times since each path's ``t0``, s, (P, S) or (S,) for all (negative clamps to 0).

    Returns:
        (P, S, 3); after ``t_f`` the path rides with the docking point.
    """
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    t = np.broadcast_to(np.maximum(np.asarray(t_rel, dtype=np.float64), 0.0), (p.shape[0], np.shape(t_rel)[-1]))
    t = t[:, :, None]
    t_i = p[:, None, I_TI, None]
    t_f = p[:, None, I_TF, None]
    dock = p[:, None, S_D0] + p[:, None, S_V] * t
    with np.errstate(over="ignore", invalid="ignore"):
        e1 = p[:, None, S_S] + p[:, None, S_UHAT] * p[:, None, I_C, None] * np.sinh(
            p[:, None, I_SQRTQ, None] * (t_i - t))
    e2 = p[:, None, S_P2] + p[:, None, S_V2] * (t - t_i)
    return dock + np.where(t < t_i, e1, np.where(t < t_f, e2, 0.0))


def samples(paths: np.ndarray, n: int = 40) -> np.ndarray:
    """Points from each path's start to docking, m, (P, n, 3).

    Phase 1 gets ``n - 1`` points uniform in time; phase 2 is a straight world-frame
    line (docking point and offset both move linearly), so its end point completes it.
    """
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    u = np.linspace(0.0, 1.0, n - 1)[None, :]
    t = np.concatenate([u * p[:, I_TI, None], p[:, I_TF, None]], axis=1)
    return positions(p, t)


def switch_points(paths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phase-switch point of each path (m, (P, 3)) and whether it has a phase 1 (P,)."""
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    return positions(p, p[:, I_TI, None])[:, 0], p[:, I_TI] > 0.0


def end_points(paths: np.ndarray) -> np.ndarray:
    """Docking point of each path at its ``t_f``, m, (P, 3)."""
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    return positions(p, p[:, I_TF, None])[:, 0]


def segments(points: np.ndarray, dtype: type | None = None) -> np.ndarray:
    """Polylines (P, S, 3) or (S, 3) → line segments (N, 2, 3) for viser's ``add_line_segments``."""
    pts = np.asarray(points, dtype=dtype)
    if pts.ndim == 2:
        pts = pts[None]
    return np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3)
