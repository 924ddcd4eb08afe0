"""Planned paths packed into flat float64 rows, and the one evaluator of them.

Every planner of the package (the order-1 closed form and the smooth planners of
orders 2 and 3) hands out its paths in one *modal* layout, so the flight kernel, the
figures, the metrics and the UI evaluate every path with the same code
(`reference_at` inside numba, `evaluate_paths` for arrays).

A path is written in relative coordinates ``e(t) = x(t) − D(t)`` about the docking
point ``D(t) = D0 + V t`` that moves with the leader.  It has two phases, each a sum of
a polynomial of degree ≤ 1 and up to `MAX_MODES` exponential modes (the solutions of
the phase's linear Euler–Lagrange equation):

    e(t) = p0 + p1 (t − t_start) + Re Σ_k a_k exp(λ_k (t − τ_k))

with complex eigenvalues ``λ_k`` (shared by the three axes), per-axis complex
amplitudes ``a_k`` and reference times ``τ_k``.  A conjugate pair of modes is stored
once with twice the amplitude (its real part is the same).  Choosing ``τ_k`` at the
end of the interval where the mode grows keeps every ``exp`` at most about 1, so no
mode overflows however stiff the equation.  Derivatives are exact:
``e^{(j)} = p^{(j)} + Re Σ a_k λ_k^j exp(λ_k (t − τ_k))``.

Row layout (times in s relative to the plan's start ``t0`` unless noted):

======== ========= =====================================================
index    name      meaning
======== ========= =====================================================
0        t0        absolute plan start time, s
1        t_i       phase switch time, s (0 when phase 1 is empty)
2        t_f       final (docking) time, s
3:6      D0        docking point at t0, m (world)
6:9      V         leader velocity, m/s (world)
9        order     order of the planner that made the path (1, 2, 3)
10:16    —         reserved (0)
16:77    phase 1   block of `PHASE_BLOCK` values on ``[0, t_i)``
77:138   phase 2   block on ``[t_i, t_f)``
======== ========= =====================================================

Phase block (offsets inside it): ``0`` number of modes; ``1:4`` ``p0`` (m); ``4:7``
``p1`` (m/s); then `MAX_MODES` mode records of 9 values: ``Re λ``, ``Im λ`` (1/s),
``τ`` (s), and per axis ``Re a``, ``Im a`` (m).

After ``t_f`` the path rides with the docking point (``e = 0``, velocity ``V``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

MAX_MODES = 6
MODE_SIZE = 9
PHASE_BLOCK = 7 + MAX_MODES * MODE_SIZE
PATH_SIZE = 16 + 2 * PHASE_BLOCK

I_T0, I_TI, I_TF = 0, 1, 2
S_D0, S_V = slice(3, 6), slice(6, 9)
I_ORDER = 9
PHASE1 = 16
PHASE2 = 16 + PHASE_BLOCK
# offsets inside a phase block
B_NMODES = 0
B_P0 = 1
B_P1 = 4
B_MODES = 7
S_PHASE1_OFFSET = slice(PHASE1 + B_P0, PHASE1 + B_P0 + 3)
"""Phase 1's constant offset ``p0``: the safety point ``s`` for an order-1 path."""
# offsets inside a mode record
M_RE, M_IM, M_TAU, M_AMP = 0, 1, 2, 3

PHASE_APPROACH = 1
PHASE_FINAL = 2
PHASE_DONE = 3

N_DERIV = 6
"""`reference_at` can write position, velocity, acceleration, jerk, snap and crackle."""

LINE_T_FINAL = 1e300
"""``t_f`` of a straight-line path: effectively never ends, and finite for numba."""


@njit(cache=True, inline="always")
def _add_phase(row: np.ndarray, base: int, t: float, t_start: float, n_deriv: int, out: np.ndarray) -> None:
    """Add phase block ``base``'s relative offset and derivatives at relative time ``t``."""
    dt = t - t_start
    for k in range(3):
        out[k] += row[base + B_P0 + k] + row[base + B_P1 + k] * dt
        if n_deriv > 1:
            out[3 + k] += row[base + B_P1 + k]
    n_modes = int(row[base + B_NMODES])
    for m in range(n_modes):
        mb = base + B_MODES + m * MODE_SIZE
        lr = row[mb + M_RE]
        li = row[mb + M_IM]
        x = t - row[mb + M_TAU]
        mag = math.exp(lr * x)
        # z = λ^j exp(λ x), built up one derivative at a time
        zr = mag * math.cos(li * x)
        zi = mag * math.sin(li * x)
        for j in range(n_deriv):
            for k in range(3):
                ar = row[mb + M_AMP + 2 * k]
                ai = row[mb + M_AMP + 2 * k + 1]
                out[3 * j + k] += ar * zr - ai * zi
            zr, zi = zr * lr - zi * li, zr * li + zi * lr


@njit(cache=True)
def reference_at(row: np.ndarray, t_abs: float, out: np.ndarray) -> int:
    """Evaluate a packed path at absolute time ``t_abs``.

    Args:
        row: One packed path, shape ``(PATH_SIZE,)``.
        t_abs: Absolute time, s.  Times before ``t0`` are clamped to ``t0``.
        out: Output, shape ``(3 n,)`` with ``n ≤ 6``: position (m), velocity (m/s),
            acceleration (m/s²), jerk (m/s³), snap (m/s⁴) and crackle (m/s⁵), world frame;
            only the first ``len(out) // 3`` derivatives are computed.

    Returns:
        The phase at that time: 1 (approach), 2 (final) or 3 (done).
    """
    n_deriv = min(out.shape[0] // 3, N_DERIV)
    t = t_abs - row[I_T0]
    if t < 0.0:
        t = 0.0
    t_i = row[I_TI]
    t_f = row[I_TF]
    for k in range(3 * n_deriv):
        out[k] = 0.0
    for k in range(3):
        # docking point moves with the leader; e's derivatives are added below
        out[k] = row[3 + k] + row[6 + k] * t
        if n_deriv > 1:
            out[3 + k] = row[6 + k]
    if t < t_i:
        _add_phase(row, PHASE1, t, 0.0, n_deriv, out)
        return PHASE_APPROACH
    if t < t_f:
        _add_phase(row, PHASE2, t, t_i, n_deriv, out)
        return PHASE_FINAL
    return PHASE_DONE


@njit(cache=True)
def _evaluate_kernel(rows: np.ndarray, t_abs: np.ndarray, n_deriv: int, out: np.ndarray, phase: np.ndarray) -> None:
    buf = np.empty(3 * n_deriv)
    for i in range(rows.shape[0]):
        for j in range(t_abs.shape[1]):
            phase[i, j] = reference_at(rows[i], t_abs[i, j], buf)
            for k in range(3 * n_deriv):
                out[i, j, k] = buf[k]


def phase_at(rows: np.ndarray, t: float) -> np.ndarray:
    """The phase (1, 2 or 3) of packed paths at absolute time ``t``, as `reference_at` finds it,
    from the paths' times alone (no evaluation).

    Args:
        rows: Packed paths, (P, PATH_SIZE).
        t: Absolute time, s.
    """
    tau = t - rows[:, I_T0]
    tau = np.where(tau < 0.0, 0.0, tau)  # before its start a path is at its start
    # a NaN time compares false throughout and reads as done, as in `reference_at`
    return np.where(tau < rows[:, I_TI], PHASE_APPROACH, np.where(tau < rows[:, I_TF], PHASE_FINAL, PHASE_DONE))


def evaluate_paths(
    rows: np.ndarray, t: np.ndarray | float, *, relative: bool = False, n_deriv: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate packed paths at many times (the vectorised twin of `reference_at`).

    Args:
        rows: Packed paths, (P, PATH_SIZE) or (PATH_SIZE,).
        t: Times, s: (M,) shared by every path or (P, M) one row per path.
        relative: ``t`` is measured from each path's own start ``t0`` (else absolute).
        n_deriv: How many derivatives to return (1 position … 5 up to snap, 6 crackle).

    Returns:
        ``(values, phase)``: values (P, M, n_deriv, 3) in SI units (position m, velocity
        m/s, acceleration m/s², jerk m/s³, snap m/s⁴, crackle m/s⁵) and phase (P, M) int8
        (1, 2, 3).
    """
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(rows, dtype=np.float64)))
    if p.shape[-1] != PATH_SIZE:
        raise ValueError(f"paths must have {PATH_SIZE} columns, got shape {p.shape}")
    if not 1 <= n_deriv <= N_DERIV:
        raise ValueError(f"n_deriv must be in 1..{N_DERIV}, got {n_deriv}")
    tt = np.asarray(t, dtype=np.float64)
    tt = np.broadcast_to(np.atleast_1d(tt), (p.shape[0], np.atleast_1d(tt).shape[-1]))
    if relative:
        tt = tt + p[:, I_T0, None]
    tt = np.ascontiguousarray(tt)
    out = np.empty((p.shape[0], tt.shape[1], 3 * n_deriv))
    phase = np.empty((p.shape[0], tt.shape[1]), dtype=np.int8)
    _evaluate_kernel(p, tt, n_deriv, out, phase)
    return out.reshape(p.shape[0], tt.shape[1], n_deriv, 3), phase


@njit(cache=True, inline="always")
def clear_row(row: np.ndarray, t0: float) -> None:
    """Zero a packed row and set its start time (an empty path: e = 0 from ``t0``)."""
    for c in range(PATH_SIZE):
        row[c] = 0.0
    row[I_T0] = t0


@njit(cache=True, inline="always")
def set_mode(row: np.ndarray, base: int, m: int, lam_re: float, lam_im: float, tau: float) -> int:
    """Write mode ``m``'s eigenvalue and reference time into phase block ``base``.

    Returns:
        The row index of the mode's first amplitude (axis 0 real part); axis ``k``'s
        real and imaginary parts follow at ``+2k`` and ``+2k+1``.
    """
    mb = base + B_MODES + m * MODE_SIZE
    row[mb + M_RE] = lam_re
    row[mb + M_IM] = lam_im
    row[mb + M_TAU] = tau
    return mb + M_AMP


@njit(cache=True)
def pack_order1(
    row: np.ndarray,
    t0: float,
    t_i: float,
    t_f: float,
    dock0: np.ndarray,
    v_leader: np.ndarray,
    s: np.ndarray,
    uhat: np.ndarray,
    c: float,
    sqrt_q: float,
    p2: np.ndarray,
    v2: np.ndarray,
) -> None:
    """Pack an order-1 two-phase path (the closed form of `plan_interception`).

    Phase 1: ``e = s + û c sinh(√q (t_i − t))`` written as two real modes ``∓√q``
    referenced at ``t_i`` (both at most ``c·e^{√q t_i}/2 ≈ |u0|`` in size);
    phase 2: ``e = p2 + v2 (t − t_i)``.

    Args:
        row: Output row, (PATH_SIZE,).
        t0: Absolute start, s.  t_i, t_f: relative times, s.
        dock0: Docking point at t0, m.  v_leader: leader velocity, m/s.
        s: Safety point relative to the docking point, m.  uhat: unit ``u0``.
        c: ``√(w1/q)``, m.  sqrt_q: ``√q``, 1/s.
        p2, v2: Phase-2 start offset (m) and relative velocity (m/s).
    """
    clear_row(row, t0)
    row[I_TI] = t_i
    row[I_TF] = t_f
    row[I_ORDER] = 1.0
    for k in range(3):
        row[3 + k] = dock0[k]
        row[6 + k] = v_leader[k]
        row[PHASE1 + B_P0 + k] = s[k]
        row[PHASE2 + B_P0 + k] = p2[k]
        row[PHASE2 + B_P1 + k] = v2[k]
    if t_i > 0.0:
        row[PHASE1 + B_NMODES] = 2.0
        a_dec = set_mode(row, PHASE1, 0, -sqrt_q, 0.0, t_i)
        a_grow = set_mode(row, PHASE1, 1, sqrt_q, 0.0, t_i)
        for k in range(3):
            row[a_dec + 2 * k] = 0.5 * c * uhat[k]
            row[a_grow + 2 * k] = -0.5 * c * uhat[k]


def straight_line_path(position: ArrayLike, velocity: ArrayLike, *, t0: float = 0.0) -> np.ndarray:
    """Packed path(s) ``x(t) = position + velocity (t − t0)`` that never end.

    Args:
        position: Start position, m, shape (3,) or (R, 3).
        velocity: Constant velocity, m/s, same leading shape.
        t0: Absolute time of ``position``, s.

    Returns:
        Packed rows, shape (PATH_SIZE,) or (R, PATH_SIZE).
    """
    p = np.asarray(position, dtype=np.float64)
    v = np.asarray(velocity, dtype=np.float64)
    p, v = np.broadcast_arrays(p, v)
    out = np.zeros(p.shape[:-1] + (PATH_SIZE,))
    out[..., I_T0] = t0
    out[..., I_TF] = LINE_T_FINAL  # t_i = 0: the whole line is one phase 2 with e = 0
    out[..., S_D0] = p
    out[..., S_V] = v
    return out
