"""Packed two-phase paths evaluated in numpy, many at once (layout: `workbench.planning.reference`)."""

from __future__ import annotations

import numpy as np

from workbench.planning.reference import I_TF, I_TI, evaluate_paths


def positions(paths: np.ndarray, t_rel: np.ndarray) -> np.ndarray:
    """World positions (m) on packed paths at times after each path's start.

    Args:
        paths: Packed paths, (P, PATH_SIZE).
        t_rel: Times since each path's ``t0``, s, (P, S) or (S,) for all (negative clamps to 0).

    Returns:
        (P, S, 3); after ``t_f`` the path rides with the docking point.
    """
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    t = np.maximum(np.asarray(t_rel, dtype=np.float64), 0.0)
    return evaluate_paths(p, t, relative=True)[0][:, :, 0]


def samples(paths: np.ndarray, n: int = 40) -> np.ndarray:
    """Points from each path's start to docking, m, (P, n, 3).

    Half the points fall uniformly in time on phase 1 and half on phase 2 (all on
    phase 2 when a path has no phase 1), so a short, curved phase is drawn as finely
    as a long one.
    """
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    t_i, t_f = p[:, I_TI, None], p[:, I_TF, None]
    n1 = n // 2
    u1 = np.linspace(0.0, 1.0, n1, endpoint=False)[None, :]
    u2 = np.linspace(0.0, 1.0, n - n1)[None, :]
    t = np.where(t_i > 0.0, np.concatenate([u1 * t_i, t_i + u2 * (t_f - t_i)], axis=1),
                 np.linspace(0.0, 1.0, n)[None, :] * t_f)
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
