"""A planned two-phase path packed into a flat float64 vector, evaluable inside numba.

The flight kernel tracks one selected path per run; it receives the path as a row
of a ``(R, PATH_SIZE)`` array and evaluates it with `reference_at`.  The packing is
produced by `workbench.planning.InterceptionPlan.packed`.

Layout of one row (times in s relative to the plan's start ``t0`` unless noted):

====== ========= =====================================================
index  name      meaning
====== ========= =====================================================
0      t0        absolute plan start time, s
1      t_i       phase switch time, s (0 when phase 1 is empty)
2      t_f       final (docking) time, s
3:6    D0        docking point at t0, m (world)
6:9    V         leader velocity, m/s (world)
9:12   s         safety point relative to the docking point, m
12:15  uhat      unit direction of ``u0 = e0 - s`` (0 when ``u0 = 0``)
15     c         ``sqrt(w1/q)``, m
16     sqrt_q    ``sqrt(q)``, 1/s
17:20  p2        phase-2 start offset relative to the docking point, m
20:23  v2        phase-2 relative velocity, m/s
====== ========= =====================================================

Relative offset ``e(t) = x(t) - D(t)`` with ``D(t) = D0 + V t``:

* phase 1 (``0 <= t < t_i``): ``e = s + uhat c sinh(sqrt_q (t_i - t))``
* phase 2 (``t_i <= t < t_f``): ``e = p2 + v2 (t - t_i)``
* after ``t_f``: ``e = 0`` (the follower rides with the docking point).
"""

from __future__ import annotations

import numpy as np
from numba import njit

PATH_SIZE = 23
I_T0, I_TI, I_TF = 0, 1, 2
S_D0, S_V, S_S, S_UHAT = slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
I_C, I_SQRTQ = 15, 16
S_P2, S_V2 = slice(17, 20), slice(20, 23)

PHASE_APPROACH = 1
PHASE_FINAL = 2
PHASE_DONE = 3


@njit(cache=True)
def reference_at(row: np.ndarray, t_abs: float, out: np.ndarray) -> int:
    """Evaluate a packed path at absolute time ``t_abs``.

    Args:
        row: One packed path, shape ``(PATH_SIZE,)``.
        t_abs: Absolute time, s.  Times before ``t0`` are clamped to ``t0``.
        out: Output, shape ``(12,)``: position (m), velocity (m/s), acceleration
            (m/s²) and jerk (m/s³), world frame.

    Returns:
        The phase at that time: 1 (approach), 2 (final) or 3 (done).
    """
    t = t_abs - row[0]
    if t < 0.0:
        t = 0.0
    t_i = row[1]
    t_f = row[2]
    for k in range(3):
        # docking point moves with the leader; e's derivatives are added below
        out[k] = row[3 + k] + row[6 + k] * t
        out[3 + k] = row[6 + k]
        out[6 + k] = 0.0
        out[9 + k] = 0.0
    if t < t_i:
        sq = row[16]
        c = row[15]
        tau = sq * (t_i - t)
        sh = np.sinh(tau)
        ch = np.cosh(tau)
        for k in range(3):
            uh = row[12 + k]
            out[k] += row[9 + k] + uh * c * sh
            out[3 + k] += -uh * c * sq * ch
            out[6 + k] = uh * c * sq * sq * sh
            out[9 + k] = -uh * c * sq * sq * sq * ch
        return PHASE_APPROACH
    if t < t_f:
        dt = t - t_i
        for k in range(3):
            out[k] += row[17 + k] + row[20 + k] * dt
            out[3 + k] += row[20 + k]
        return PHASE_FINAL
    return PHASE_DONE
