"""Outer-loop LQR on a per-axis double integrator (paper eqs 16–18, docs/model.md#outer-loop-lqr-with-feedforward).

The model is the paper's eq 17 with the (unused) yaw input dropped: state
``[x, y, z, vx, vy, vz]``, input the acceleration ``u`` (m/s²), step ``Δt`` = control period.
The gain comes from the discrete algebraic Riccati equation (`scipy.linalg.solve_discrete_are`)
for the discrete double integrator the paper's eqs 16–17 write.

Which Riccati equation gives the commonly quoted numbers.  With Freyja's weights
``Q = diag(1, 1, 8, 0.01, 0.01, 0.1)`` and ``R = 0.8·I``:

=================================== =================== ===================
gain (position, velocity)            x, y                z
=================================== =================== ===================
continuous ARE (``solve_continuous_are``) 1.11803, 1.49952   3.16228, 2.53960
discrete DARE, Δt = 0.02 s           1.10139, 1.48826   3.08298, 2.50695
=================================== =================== ===================

The often quoted "xy gains ≈ [1.118, 1.4995]" are the *continuous* gains (exactly
``[√(1/0.8), √(0.01/0.8 + 2√(1/0.8))]``).  The controller uses the discrete gain at the
actual control period, as the paper's discrete model implies; it tends to the continuous one as ``Δt → 0``.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.linalg

from workbench.errors import ParameterError, require_positive_finite

FREYJA_Q = np.diag([1.0, 1.0, 8.0, 0.01, 0.01, 0.1])
"""Freyja's LQR state weights on ``[x, y, z, vx, vy, vz]``."""
FREYJA_R = 0.8 * np.eye(3)
"""Freyja's LQR input weights on ``[ax, ay, az]``."""
DEFAULT_CONTROL_PERIOD = 1.0 / 50.0
"""Default outer-loop period, s (50 Hz)."""


def double_integrator(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete 3-axis double integrator of paper eq 17 (yaw input dropped).

    Args:
        dt: Control period, s (> 0).

    Returns:
        ``(A (6, 6), B (6, 3))`` on state ``[p, v]`` with acceleration input held over ``dt``.
    """
    dt = require_positive_finite("control_period", dt)
    i3 = np.eye(3)
    a = np.block([[i3, dt * i3], [np.zeros((3, 3)), i3]])
    b = np.vstack([0.5 * dt * dt * i3, dt * i3])
    return a, b


def _check_weights(q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = np.asarray(q, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    if q.shape != (6, 6) or not np.all(np.isfinite(q)):
        raise ParameterError("lqr.Q", q, "a finite 6×6 matrix")
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise ParameterError("lqr.R", r, "a finite 3×3 matrix")
    if np.min(np.linalg.eigvalsh(0.5 * (q + q.T))) < 0.0:
        raise ParameterError("lqr.Q", q, "symmetric positive semi-definite")
    if np.min(np.linalg.eigvalsh(0.5 * (r + r.T))) <= 0.0:
        raise ParameterError("lqr.R", r, "symmetric positive definite")
    return q, r


def lqr_gain(
    dt: float = DEFAULT_CONTROL_PERIOD,
    *,
    q: np.ndarray = FREYJA_Q,
    r: np.ndarray = FREYJA_R,
) -> np.ndarray:
    """Discrete LQR gain ``K`` (3, 6) for ``u = −K (x − x_r)`` on the double integrator.

    ``K = (R + BᵀPB)⁻¹ BᵀPA`` with ``P`` from `scipy.linalg.solve_discrete_are`.

    Args:
        dt: Control period, s.
        q: State weights (6, 6) on ``[x, y, z, vx, vy, vz]``.
        r: Input weights (3, 3).
    """
    q, r = _check_weights(q, r)
    dt = require_positive_finite("control_period", dt)
    # every mission builds its flight backend with this gain: the Riccati solve (~6 ms)
    # would be half of a short mission's budget, and its answer depends on the inputs only
    return _lqr_gain(dt, q.tobytes(), r.tobytes()).copy()


@functools.lru_cache(maxsize=64)
def _lqr_gain(dt: float, q_bytes: bytes, r_bytes: bytes) -> np.ndarray:
    """`lqr_gain` on checked inputs, memoised (the matrices as bytes, so they hash)."""
    q = np.frombuffer(q_bytes, dtype=np.float64).reshape(6, 6)
    r = np.frombuffer(r_bytes, dtype=np.float64).reshape(3, 3)
    a, b = double_integrator(dt)
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    k.flags.writeable = False
    return k


def continuous_lqr_gain(*, q: np.ndarray = FREYJA_Q, r: np.ndarray = FREYJA_R) -> np.ndarray:
    """Continuous-time LQR gain (3, 6) of ``ṗ = v, v̇ = u`` (`scipy.linalg.solve_continuous_are`).

    For comparison only (it reproduces the often quoted continuous gains); the controller uses
    `lqr_gain`.

    Args:
        q: State weights (6, 6).
        r: Input weights (3, 3).
    """
    q, r = _check_weights(q, r)
    i3 = np.eye(3)
    a = np.block([[np.zeros((3, 3)), i3], [np.zeros((3, 3)), np.zeros((3, 3))]])
    b = np.vstack([np.zeros((3, 3)), i3])
    p = scipy.linalg.solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ p)


def axis_gains(k: np.ndarray) -> np.ndarray:
    """Per-axis gains ``(3, 2)`` = ``[[kp_x, kv_x], [kp_y, kv_y], [kp_z, kv_z]]`` from ``K`` (3, 6).

    The flight kernel uses this compact form.  Raises `ParameterError` if ``K`` couples axes
    (it cannot with diagonal weights, but a user-supplied gain might).

    Args:
        k: Gain (3, 6) on ``[x, y, z, vx, vy, vz]``.
    """
    k = np.asarray(k, dtype=np.float64)
    if k.shape != (3, 6) or not np.all(np.isfinite(k)):
        raise ParameterError("lqr.K", k, "a finite 3×6 matrix")
    out = np.empty((3, 2))
    mask = np.zeros((3, 6), dtype=bool)
    for i in range(3):
        out[i, 0] = k[i, i]
        out[i, 1] = k[i, 3 + i]
        mask[i, i] = mask[i, 3 + i] = True
    scale = max(1.0, float(np.max(np.abs(k))))
    if np.max(np.abs(k[~mask])) > 1e-9 * scale:
        raise ParameterError("lqr.K", k, "block-diagonal per axis (no cross-axis gains)")
    return out
