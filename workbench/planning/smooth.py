"""Smooth planner: state-aware two-phase docking paths of order 2 and 3.

The order-1 planner (`workbench.planning.interception`) penalises only the relative
speed, so its path starts with whatever velocity the closed form wants and jumps in
velocity at the phase switch.  Here the relative path ``e(t) = x(t) − D(t)`` minimises

    J = ∫_0^{t_i} (w1 + Σ_j c_j |e^{(j)}|² + q |e − s|²) dt + ∫_{t_i}^{t_f} (w2 + Σ_j c_j |e^{(j)}|²) dt

(``j = 1 … m``, ``c_1 = 1``, order ``m ∈ {2, 3}``) with the follower's relative state
(position, velocity and, for ``m = 3``, acceleration) fixed at ``t = 0``, ``e(t_i) = s``
(the safety point ``−R_s d̂``), and ``e = 0``, ``ė = v_c d̂``, ``e^{(2..m−1)} = 0`` at
``t_f``.  ``t_i`` and ``t_f`` are free.

Method, in four steps.

1. *Modes.*  Per axis and phase the Euler–Lagrange equation
   ``Σ_j (−1)^j c_j u^{(2j)} + q_k u = 0`` (``u = e − s``) is linear with constant
   coefficients shared by every hypothesis, so its ``2m`` exponential modes are found once
   per call (roots of a polynomial in ``λ²``).  Every mode is referenced at the end of
   its interval where it grows (``e^{λ(t − t_end)}`` for Re λ > 0, ``e^{λ(t − t_start)}``
   otherwise), so no exponential exceeds 1.  Phase 2 has a double zero root: the
   degree-1 polynomial part of the packed layout.  Nearly repeated roots (e.g. order 2
   with ``4 c_2 q = 1``) would make two modes collinear; the top weight ``c_m`` is then
   multiplied by ``1 + δ`` with the smallest ``δ = 10⁻⁸·2^k`` that separates the roots by
   ``10⁻⁴`` of their size.  Since ``J*`` is concave in the weights and
   ``c_j ∂J*/∂c_j ≤ J*``, this changes the optimal cost by at most ``δ·J*``.
2. *Fixed times.*  For fixed phase durations the problem is a convex quadratic
   programme.  Each phase is a fixed-end-point problem whose optimal cost is a quadratic
   form ``ζᵀ M(T) ζ`` of its end states ``ζ = (x(start), x(end))``,
   ``x = (u, …, u^{(m−1)})``; ``M`` is assembled from the modes (integration by parts
   turns the cost of an extremal into boundary terms), and ``M'``, ``M''`` follow from the
   Riccati equation that the value function obeys in the end time.  The junction state
   ``(ė, …, e^{(m−1)})(t_i)`` is the only unknown left (``m − 1`` numbers per axis, one
   tiny shared matrix), and the optimal cost is a quadratic form of the data
   ``(e0, v0, a0, d̂)`` per axis.
3. *Free times, global minimum.*  The gradient of ``J(T1, T2)`` is minus the energies
   (first integrals) of the two phases, so its zeros are the free-time conditions
   ``E_1 = E_2 = 0``; these have several roots.  Cold: the fixed-time cost is tabulated
   once per call on a log grid of ``(T1, T2)`` as ``tr(Q_cell · S)`` with ``S`` the 3-axis
   Gram matrix of the hypothesis's data (10 numbers for order 3), cells pruned by the
   lower bound ``w1 T1 + w2 T2``; damped Newton (exact gradient and Hessian, Armijo
   steps) from the best cell can only go down from it.  Warm: Newton from the tail of
   the plan in force, which is optimal when nothing changed.
4. *Outputs.*  Mode amplitudes are written straight into the packed layout of
   `workbench.planning.reference`; ``∫|snap|²`` is a closed form over mode products;
   speed, acceleration, tilt and specific thrust are sampled along both phases (the
   count grows with the stiffest mode) with a parabolic refinement of each peak.

Inside the safety radius (by default) phase 2 is planned alone with the same end
conditions and a free duration (a 1-D table and Newton), status ``inside``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Sequence

import numpy as np
from numba import njit

from workbench import GRAVITY
from workbench.errors import ParameterError, require_finite, require_nonneg_finite, require_positive_finite
from workbench.planning.interception import (
    _APPROACH_BEHIND,
    _APPROACH_LOS,
    FEASIBLE,
    INFEASIBILITY_NAMES,
    INFEASIBLE_ACCEL,
    INFEASIBLE_SPEED,
    INFEASIBLE_THRUST,
    INFEASIBLE_TILT,
    STATUS_INSIDE,
    STATUS_INVALID,
    STATUS_NAMES,
    STATUS_OK,
    ApproachSpec,
    FollowerLimits,
    _approach,
    _as_batch3,
    _as_vec3,
    _follower_rows,
    validate_weights,
)
from workbench.planning.reference import (
    B_NMODES,
    B_P0,
    B_P1,
    I_ORDER,
    I_TF,
    I_TI,
    PATH_SIZE,
    PHASE1,
    PHASE2,
    clear_row,
    evaluate_paths,
    set_mode,
)

# --- summary columns --------------------------------------------------------------------
(
    _C_TI, _C_TF, _C_COST, _C_SNAP2, _C_VMAX, _C_AMAX, _C_TILT, _C_THRUST, _C_JUMP0, _C_SEP,
    _C_FACTOR, _C_E1, _C_E2, _C_JUMPI, _C_JERKI, _C_V0REL, _C_ITERS,
) = range(17)
_NCOL = 17

# basis function kinds: a real mode, the real / imaginary part of a complex mode, and the
# two polynomial functions 1 and (t − t_start) of phase 2's double zero root
_K_REAL, _K_COS, _K_SIN, _K_ONE, _K_LIN = 0, 1, 2, 3, 4
_ND = 6
"""Derivative orders kept per basis function (0…5: enough for order 3 and for snap)."""

LADDER_STEPS = 6
"""``weight_auto`` tries the top weight ×1, ×2, … ×2⁶."""

ROOT_GAP = 1e-4
"""Smallest relative distance between two modes before the weights are nudged."""
NUDGE_START = 1e-8
"""First relative nudge of the top weight when modes nearly coincide (doubled as needed)."""
NUDGE_MAX = 1e-5

_GRID_T = np.geomspace(0.03, 100.0, 30)
"""Phase durations of the coarse cold-start table, s (shared by both phases)."""
_GRID_T_INSIDE = np.geomspace(0.02, 100.0, 48)
"""Durations of the 1-D table for phase 2 alone, s."""

_FLOOR_RHO_T = 0.02
"""Shortest phase: ``ρ T ≥ 0.02`` (ρ the fastest mode); below it the modes are too
collinear for the fixed-time solve to keep ~1e-8 accuracy."""

_MAX_NEWTON = 60
_STATUS_DONE = 3  # internal: nothing to do (the follower is at rest on the docking point)


# =========================================================================================
# host side: the modes of one weight set
# =========================================================================================


@dataclass(frozen=True)
class SmoothModes:
    """The modes of both phases for one set of weights (shared by every hypothesis).

    Attributes:
        order: Planner order m (2 or 3).
        weights: Per phase ``(c_0 … c_m)`` actually used, (2, m+1); ``c_0`` is ``q`` in
            phase 1 and 0 in phase 2.
        nudge: Relative change applied to the top weight ``c_m`` to separate nearly
            repeated roots (0 when none was needed); the optimal cost moves by at most
            ``nudge·J*``.
        eigenvalues: Per phase the ``2m`` eigenvalues (complex; 0, 0 for phase 2's
            polynomial part), (2, 2m).
        lam_re, lam_im, kind, ref: Basis description per phase, (2, 2m).
        rho: Largest |λ| over both phases, 1/s.
    """

    order: int
    weights: np.ndarray
    nudge: float
    eigenvalues: np.ndarray
    lam_re: np.ndarray
    lam_im: np.ndarray
    kind: np.ndarray
    ref: np.ndarray
    vre: np.ndarray
    vim: np.ndarray
    omega: np.ndarray
    rho: float


def _mu_roots(coef_asc: np.ndarray) -> np.ndarray:
    """Roots of ``Σ a_j μ^j`` polished by Newton steps (full accuracy for simple roots)."""
    roots = np.roots(coef_asc[::-1]).astype(complex)
    dcoef = np.array([j * coef_asc[j] for j in range(1, len(coef_asc))])
    for i, r in enumerate(roots):
        for _ in range(3):
            p = np.polyval(coef_asc[::-1], r)
            dp = np.polyval(dcoef[::-1], r)
            if dp == 0:
                break
            step = p / dp
            r = r - step
            if abs(step) <= 1e-16 * abs(r):
                break
        roots[i] = r
    return roots


def _phase_basis(c: np.ndarray) -> tuple[list[tuple[complex, int, int]], list[complex]]:
    """The real basis of one phase's Euler–Lagrange equation.

    Args:
        c: Weights ``(c_0, …, c_m)``; ``c_0 = 0`` marks phase 2 (double zero root).

    Returns:
        ``(funcs, eigs)``: per basis function ``(λ, kind, ref)`` with ``ref`` 1 when the
        function is referenced at the end of the interval (Re λ > 0), and every eigenvalue.
    """
    m = len(c) - 1
    coef = np.array([(-1) ** j * c[j] for j in range(m + 1)], dtype=float)
    funcs: list[tuple[complex, int, int]] = []
    eigs: list[complex] = []
    if c[0] == 0.0:
        coef = coef[1:]
        funcs += [(0j, _K_ONE, 0), (0j, _K_LIN, 0)]
        eigs += [0j, 0j]
    mus = _mu_roots(coef)
    # deterministic order: real roots by size, then complex ones by real part
    real = sorted(float(mu.real) for mu in mus if abs(mu.imag) <= 1e-12 * abs(mu))
    cplx = sorted((mu for mu in mus if mu.imag > 1e-12 * abs(mu)), key=lambda z: (z.real, z.imag))
    for mu in real:
        lam = math.sqrt(mu)  # real μ are positive: no root on the imaginary axis
        funcs += [(complex(-lam), _K_REAL, 0), (complex(lam), _K_REAL, 1)]
        eigs += [complex(-lam), complex(lam)]
    for mu in cplx:
        lam = np.sqrt(mu)
        if lam.real < 0:
            lam = -lam
        for lm in (-lam, lam):
            ref = 1 if lm.real > 0 else 0
            funcs += [(complex(lm), _K_COS, ref), (complex(lm), _K_SIN, ref)]
            eigs += [complex(lm), complex(lm.conjugate())]
    if len(funcs) != 2 * m:
        raise ParameterError("weights", tuple(float(x) for x in c), "weights whose modes can be separated")
    return funcs, eigs


def _min_gap(eigs: list[complex]) -> float:
    """Smallest distance between two eigenvalues (the polynomial pair excluded), relative."""
    big = max(abs(z) for z in eigs)
    nz = [z for z in eigs if z != 0]
    gap = math.inf
    for i in range(len(nz)):
        gap = min(gap, abs(nz[i]) / big)  # distance to the polynomial part (λ = 0)
        for j in range(i + 1, len(nz)):
            gap = min(gap, abs(nz[i] - nz[j]) / big)
    return gap


def _beta_form(c: np.ndarray) -> np.ndarray:
    """Symmetric form Ω with ``ξᵀ Ω ξ = Σ_j c_j Σ_{i<j} (−1)^i u^{(j−1−i)} u^{(j+i)}``.

    For an extremal, ``∫ Σ_j c_j (u^{(j)})² dt`` equals this boundary form at the end minus
    at the start (``ξ`` = derivatives 0 … 2m−1), by integrating by parts and using the
    Euler–Lagrange equation.
    """
    m = len(c) - 1
    om = np.zeros((2 * m, 2 * m))
    for j in range(1, m + 1):
        for i in range(j):
            om[j - 1 - i, j + i] += (-1) ** i * c[j]
    return 0.5 * (om + om.T)


@lru_cache(maxsize=64)
def smooth_modes(order: int, c2: float, c3: float, q: float) -> SmoothModes:
    """The modes of both phases for weights ``(1, c2[, c3])`` and position weight ``q``.

    Args:
        order: 2 or 3.
        c2: Acceleration weight, s².
        c3: Jerk weight, s⁴ (order 3 only).
        q: Phase-1 position weight, 1/s².
    """
    m = order
    base = [1.0, c2] + ([c3] if m == 3 else [])
    nudge = 0.0
    while True:
        cm = base[-1] * (1.0 + nudge)
        cs = base[:-1] + [cm]
        c_ph = [np.array([q] + cs), np.array([0.0] + cs)]
        parts = [_phase_basis(c) for c in c_ph]
        if min(_min_gap(e) for _, e in parts) >= ROOT_GAP:
            break
        nudge = NUDGE_START if nudge == 0.0 else 2.0 * nudge
        if nudge > NUDGE_MAX:
            raise ParameterError("c2" if m == 2 else "c3", base[-1], "weights whose modes can be separated")
    n = 2 * m
    lam_re = np.zeros((2, n))
    lam_im = np.zeros((2, n))
    kind = np.zeros((2, n), dtype=np.int64)
    ref = np.zeros((2, n), dtype=np.int64)
    vre = np.zeros((2, _ND, n))
    vim = np.zeros((2, _ND, n))
    omega = np.zeros((2, n, n))
    eig = np.zeros((2, n), dtype=complex)
    for ph, (funcs, eigs) in enumerate(parts):
        eig[ph] = eigs
        omega[ph] = _beta_form(c_ph[ph])
        for k, (lam, kd, rf) in enumerate(funcs):
            lam_re[ph, k] = lam.real
            lam_im[ph, k] = lam.imag
            kind[ph, k] = kd
            ref[ph, k] = rf
            p = 1.0 + 0j
            for j in range(_ND):
                vre[ph, j, k] = p.real
                vim[ph, j, k] = p.imag
                p = p * lam
    rho = float(np.max(np.abs(eig)))
    for a in (lam_re, lam_im, kind, ref, vre, vim, omega, eig):
        a.setflags(write=False)
    weights = np.array(c_ph)
    weights.setflags(write=False)
    return SmoothModes(m, weights, nudge, eig, lam_re, lam_im, kind, ref, vre, vim, omega, rho)


# =========================================================================================
# numba kernels
# =========================================================================================


@njit(cache=True)
def _invert(a: np.ndarray, out: np.ndarray, n: int, w: np.ndarray) -> bool:
    """``out = a⁻¹`` (n × n) by Gauss–Jordan with partial pivoting; False if singular."""
    for i in range(n):
        for j in range(n):
            w[i, j] = a[i, j]
            w[i, n + j] = 1.0 if i == j else 0.0
    for col in range(n):
        p = col
        best = abs(w[col, col])
        for r in range(col + 1, n):
            v = abs(w[r, col])
            if v > best:
                best = v
                p = r
        if not (best > 0.0) or not math.isfinite(best):
            return False
        if p != col:
            for j in range(2 * n):
                tmp = w[col, j]
                w[col, j] = w[p, j]
                w[p, j] = tmp
        inv = 1.0 / w[col, col]
        for j in range(2 * n):
            w[col, j] *= inv
        for r in range(n):
            if r != col:
                f = w[r, col]
                if f != 0.0:
                    for j in range(2 * n):
                        w[r, j] -= f * w[col, j]
    for i in range(n):
        for j in range(n):
            out[i, j] = w[i, n + j]
    return True


@njit(cache=True)
def _phase_mats(
    m: int, lre: np.ndarray, lim: np.ndarray, kind: np.ndarray, ref: np.ndarray,
    vre: np.ndarray, vim: np.ndarray, omega: np.ndarray, cw: np.ndarray, T: float,
    F0: np.ndarray, FT: np.ndarray, far: np.ndarray, Binv: np.ndarray, M: np.ndarray,
    Md: np.ndarray, Mdd: np.ndarray, W: np.ndarray, X: np.ndarray,
) -> bool:
    """One phase of duration ``T``: the value-function matrix ``M`` and its T-derivatives.

    Fills ``F0``/``FT`` (derivatives 0…_ND−1 of each basis function at the start / end,
    (_ND, 2m)), ``far`` (each function's complex value at its far end, (2m, 2)),
    ``Binv`` (end states → amplitudes) and ``M``, ``M'``, ``M''`` (2m × 2m).
    """
    n = 2 * m
    er = 1.0
    ei = 0.0
    for k in range(n):
        kd = kind[k]
        if kd >= _K_ONE:
            for j in range(_ND):
                F0[j, k] = 0.0
                FT[j, k] = 0.0
            if kd == _K_ONE:
                F0[0, k] = 1.0
                FT[0, k] = 1.0
            else:
                FT[0, k] = T
                F0[1, k] = 1.0
                FT[1, k] = 1.0
            far[k, 0] = 1.0
            far[k, 1] = 0.0
            continue
        # value at the far end of the interval: e^{λ(−T)} for end-referenced modes
        x = -T if ref[k] == 1 else T
        if kd != _K_SIN:  # a sine shares the exponential of the cosine before it
            mag = math.exp(lre[k] * x)
            if lim[k] != 0.0:
                er = mag * math.cos(lim[k] * x)
                ei = mag * math.sin(lim[k] * x)
            else:
                er = mag
                ei = 0.0
        far[k, 0] = er
        far[k, 1] = ei
        for j in range(_ND):
            if kd == _K_SIN:
                at_ref = vim[j, k]
                at_far = vre[j, k] * ei + vim[j, k] * er
            else:
                at_ref = vre[j, k]
                at_far = vre[j, k] * er - vim[j, k] * ei
            if ref[k] == 1:
                FT[j, k] = at_ref
                F0[j, k] = at_far
            else:
                F0[j, k] = at_ref
                FT[j, k] = at_far
    # boundary matrix: rows = derivatives 0…m−1 at the start, then at the end
    for j in range(m):
        for k in range(n):
            X[j, k] = F0[j, k]
            X[m + j, k] = FT[j, k]
    if not _invert(X, Binv, n, W):
        return False
    # K = FTᵀ Ω FT − F0ᵀ Ω F0 (cost of an extremal as boundary terms), M = B⁻ᵀ K B⁻¹
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for r in range(n):
                o0 = 0.0
                oT = 0.0
                for c in range(n):
                    om = omega[r, c]
                    if om != 0.0:
                        o0 += om * F0[c, b]
                        oT += om * FT[c, b]
                s += FT[r, a] * oT - F0[r, a] * o0
            W[a, b] = s
            W[b, a] = s
    # X = K B⁻¹
    for a in range(n):
        for b in range(n):
            s = 0.0
            for c in range(n):
                s += W[a, c] * Binv[c, b]
            X[a, b] = s
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for c in range(n):
                s += Binv[c, a] * X[c, b]
            M[a, b] = s
            M[b, a] = s
    # Riccati equation of the value function in its end time:
    #   M' = C̄ − M Ā − Āᵀ M − M b̄ b̄ᵀ M / c_m,  M'' its derivative
    # (Ā shifts the end state, b̄ is the last end-state component, C̄ = diag of c_0…c_{m−1})
    cm = cw[m]
    for a in range(n):
        for b in range(a, n):
            v = -M[a, n - 1] * M[b, n - 1] / cm
            if b > m:
                v -= M[a, b - 1]
            if a > m:
                v -= M[b, a - 1]
            if a == b and a >= m:
                v += cw[a - m]
            Md[a, b] = v
            Md[b, a] = v
    for a in range(n):
        for b in range(a, n):
            v = -(Md[a, n - 1] * M[b, n - 1] + M[a, n - 1] * Md[b, n - 1]) / cm
            if b > m:
                v -= Md[a, b - 1]
            if a > m:
                v -= Md[b, a - 1]
            Mdd[a, b] = v
            Mdd[b, a] = v
    return True


@njit(cache=True, inline="always")
def _quad(M: np.ndarray, z: np.ndarray, n: int) -> float:
    s = 0.0
    for a in range(n):
        t = 0.0
        for b in range(n):
            t += M[a, b] * z[b]
        s += z[a] * t
    return s


@njit(cache=True, inline="always")
def _row_dot(M: np.ndarray, row: int, z: np.ndarray, n: int) -> float:
    s = 0.0
    for b in range(n):
        s += M[row, b] * z[b]
    return s


@njit(cache=True)
def _small_inverse(a: np.ndarray, k: int, out: np.ndarray) -> bool:
    """Inverse of a symmetric 1 × 1 or 2 × 2 matrix; False unless positive definite."""
    if k == 1:
        if not (a[0, 0] > 0.0):
            return False
        out[0, 0] = 1.0 / a[0, 0]
        return True
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    if not (a[0, 0] > 0.0 and det > 0.0):
        return False
    out[0, 0] = a[1, 1] / det
    out[1, 1] = a[0, 0] / det
    out[0, 1] = -a[0, 1] / det
    out[1, 0] = -a[1, 0] / det
    return True


@njit(cache=True)
def _start_states(m: int, dv: np.ndarray, r_s: float, v_c: float, two_phase: bool, Z1: np.ndarray, Z2: np.ndarray) -> None:
    """End states of both phases with the junction unknowns set to 0, per axis.

    ``dv[k] = (e0, v0, [a0], d̂)`` of axis k.  Two-phase: phase 1 runs from
    ``(e0 − s, v0, a0)`` to ``(0, y)`` and phase 2 from ``(0, y)`` to
    ``(−s, v_c d̂, 0)`` in ``u = e − s``.  Phase 2 alone: from ``(e0, v0, a0)`` to
    ``(0, v_c d̂, 0)`` in ``e``.
    """
    n = 2 * m
    nd = m + 1
    for k in range(3):
        d = dv[k, nd - 1]
        for j in range(n):
            Z1[k, j] = 0.0
            Z2[k, j] = 0.0
        if two_phase:
            Z1[k, 0] = dv[k, 0] + r_s * d
            for j in range(1, m):
                Z1[k, j] = dv[k, j]
            Z2[k, m] = r_s * d
            Z2[k, m + 1] = v_c * d
        else:
            for j in range(m):
                Z2[k, j] = dv[k, j]
            Z2[k, m + 1] = v_c * d


@njit(cache=True)
def _eval_two(
    m: int, w1: float, w2: float, T1: float, T2: float,
    M1: np.ndarray, M1d: np.ndarray, M1dd: np.ndarray, M2: np.ndarray, M2d: np.ndarray, M2dd: np.ndarray,
    Z1: np.ndarray, Z2: np.ndarray, pyy: np.ndarray, pyi: np.ndarray, r: np.ndarray, y: np.ndarray,
    r1: np.ndarray, r2: np.ndarray, out: np.ndarray,
) -> bool:
    """Cost, gradient and Hessian of the two-phase problem in ``(T1, T2)`` (phase mats done).

    ``Z1``/``Z2`` hold the phase end states with zero junction unknowns on entry and
    the optimal ones on exit.  ``out`` = (J, g1, g2, H11, H12, H22).
    """
    n = 2 * m
    ny = m - 1
    for i in range(ny):
        for j in range(ny):
            pyy[i, j] = M1[m + 1 + i, m + 1 + j] + M2[1 + i, 1 + j]
    if not _small_inverse(pyy, ny, pyi):
        return False
    J = w1 * T1 + w2 * T2
    g1 = w1
    g2 = w2
    h11 = 0.0
    h12 = 0.0
    h22 = 0.0
    for k in range(3):
        z1 = Z1[k]
        z2 = Z2[k]
        for i in range(ny):
            r[i] = _row_dot(M1, m + 1 + i, z1, n) + _row_dot(M2, 1 + i, z2, n)
        for i in range(ny):
            s = 0.0
            for j in range(ny):
                s -= pyi[i, j] * r[j]
            y[i] = s
        for i in range(ny):
            z1[m + 1 + i] = y[i]
            z2[1 + i] = y[i]
        J += _quad(M1, z1, n) + _quad(M2, z2, n)
        g1 += _quad(M1d, z1, n)
        g2 += _quad(M2d, z2, n)
        for i in range(ny):
            r1[i] = _row_dot(M1d, m + 1 + i, z1, n)
            r2[i] = _row_dot(M2d, 1 + i, z2, n)
        c11 = 0.0
        c12 = 0.0
        c22 = 0.0
        for i in range(ny):
            for j in range(ny):
                c11 += r1[i] * pyi[i, j] * r1[j]
                c12 += r1[i] * pyi[i, j] * r2[j]
                c22 += r2[i] * pyi[i, j] * r2[j]
        h11 += _quad(M1dd, z1, n) - 2.0 * c11
        h12 -= 2.0 * c12
        h22 += _quad(M2dd, z2, n) - 2.0 * c22
    out[0] = J
    out[1] = g1
    out[2] = g2
    out[3] = h11
    out[4] = h12
    out[5] = h22
    return math.isfinite(J) and math.isfinite(g1) and math.isfinite(g2) and math.isfinite(h11) and math.isfinite(h22)


@njit(cache=True)
def _eval_one(m: int, w2: float, T: float, M2: np.ndarray, M2d: np.ndarray, M2dd: np.ndarray, Z2: np.ndarray, out: np.ndarray) -> bool:
    """Cost, derivative and second derivative in ``T`` of phase 2 alone."""
    n = 2 * m
    J = w2 * T
    g = w2
    h = 0.0
    for k in range(3):
        J += _quad(M2, Z2[k], n)
        g += _quad(M2d, Z2[k], n)
        h += _quad(M2dd, Z2[k], n)
    out[0] = J
    out[1] = 0.0
    out[2] = g
    out[3] = 0.0
    out[4] = 0.0
    out[5] = h
    return math.isfinite(J) and math.isfinite(g) and math.isfinite(h)


@njit(cache=True)
def _tables_kernel(
    m: int, lre: np.ndarray, lim: np.ndarray, kind: np.ndarray, ref: np.ndarray, vre: np.ndarray,
    vim: np.ndarray, omega: np.ndarray, cw: np.ndarray, grid: np.ndarray, grid_in: np.ndarray,
    r_s: float, v_c: float, tab2: np.ndarray, tab1: np.ndarray,
) -> None:
    """Quadratic forms of the fixed-time cost in the data ``(e0, v0, [a0], d̂)`` of one axis.

    ``tab2[a, b]``: two phases of durations ``grid[a]``, ``grid[b]`` (junction unknowns
    eliminated); ``tab1[a]``: phase 2 alone of duration ``grid_in[a]``.  Each row holds
    the upper triangle with off-diagonal entries doubled, so the 3-axis cost is its dot
    product with the upper triangle of the data's Gram matrix.
    """
    n = 2 * m
    nd = m + 1
    ny = m - 1
    nw = nd + ny
    ng = grid.shape[0]
    F0 = np.empty((_ND, n))
    FT = np.empty((_ND, n))
    far = np.empty((n, 2))
    Binv = np.empty((n, n))
    Md = np.empty((n, n))
    Mdd = np.empty((n, n))
    W = np.empty((n, 2 * n))
    X = np.empty((n, n))
    M1s = np.empty((ng, n, n))
    M2s = np.empty((ng, n, n))
    for a in range(ng):
        _phase_mats(m, lre[0], lim[0], kind[0], ref[0], vre[0], vim[0], omega[0], cw[0], grid[a],
                    F0, FT, far, Binv, M1s[a], Md, Mdd, W, X)
        _phase_mats(m, lre[1], lim[1], kind[1], ref[1], vre[1], vim[1], omega[1], cw[1], grid[a],
                    F0, FT, far, Binv, M2s[a], Md, Mdd, W, X)
    # maps from w = (data, junction unknowns) to the end states of each phase
    S1 = np.zeros((n, nw))
    S2 = np.zeros((n, nw))
    S1[0, 0] = 1.0
    S1[0, nd - 1] = r_s
    for j in range(1, m):
        S1[j, j] = 1.0
    for i in range(ny):
        S1[m + 1 + i, nd + i] = 1.0
        S2[1 + i, nd + i] = 1.0
    S2[m, nd - 1] = r_s
    S2[m + 1, nd - 1] = v_c
    P = np.empty((nw, nw))
    Q = np.empty((nd, nd))
    pyi = np.empty((2, 2))
    pyy = np.empty((2, 2))
    for a in range(ng):
        for b in range(ng):
            for i in range(nw):
                for j in range(i, nw):
                    s = 0.0
                    for u in range(n):
                        t1 = 0.0
                        t2 = 0.0
                        for v in range(n):
                            t1 += M1s[a, u, v] * S1[v, j]
                            t2 += M2s[b, u, v] * S2[v, j]
                        s += S1[u, i] * t1 + S2[u, i] * t2
                    P[i, j] = s
                    P[j, i] = s
            for i in range(ny):
                for j in range(ny):
                    pyy[i, j] = P[nd + i, nd + j]
            ok = _small_inverse(pyy, ny, pyi)
            for i in range(nd):
                for j in range(nd):
                    s = P[i, j]
                    if ok:
                        for u in range(ny):
                            for v in range(ny):
                                s -= P[i, nd + u] * pyi[u, v] * P[nd + v, j]
                    else:
                        s = math.inf
                    Q[i, j] = s
            c = 0
            for i in range(nd):
                for j in range(i, nd):
                    tab2[a, b, c] = Q[i, j] if i == j else Q[i, j] + Q[j, i]
                    c += 1
    S3 = np.zeros((n, nd))
    for j in range(m):
        S3[j, j] = 1.0
    S3[m + 1, nd - 1] = v_c
    for a in range(grid_in.shape[0]):
        _phase_mats(m, lre[1], lim[1], kind[1], ref[1], vre[1], vim[1], omega[1], cw[1], grid_in[a],
                    F0, FT, far, Binv, M2s[0], Md, Mdd, W, X)
        c = 0
        for i in range(nd):
            for j in range(i, nd):
                s = 0.0
                for u in range(n):
                    for v in range(n):
                        s += S3[u, i] * M2s[0, u, v] * S3[v, j]
                tab1[a, c] = s if i == j else 2.0 * s
                c += 1


@njit(cache=True, inline="always")
def _exprel(wr: float, wi: float) -> tuple[float, float]:
    """``(e^w − 1)/w`` for complex ``w`` without cancellation near 0."""
    if wr * wr + wi * wi < 1e-6:
        # 1 + w/2 + w²/6 + w³/24
        w2r = wr * wr - wi * wi
        w2i = 2.0 * wr * wi
        w3r = w2r * wr - w2i * wi
        w3i = w2r * wi + w2i * wr
        return 1.0 + 0.5 * wr + w2r / 6.0 + w3r / 24.0, 0.5 * wi + w2i / 6.0 + w3i / 24.0
    mag = math.exp(wr)
    nr = mag * math.cos(wi) - 1.0
    ni = mag * math.sin(wi)
    d = wr * wr + wi * wi
    return (nr * wr + ni * wi) / d, (ni * wr - nr * wi) / d


@njit(cache=True)
def _modes_of(
    m: int, lre: np.ndarray, lim: np.ndarray, kind: np.ndarray, ref: np.ndarray, far: np.ndarray,
    amp: np.ndarray, T: float, mlam: np.ndarray, mtau: np.ndarray, mamp: np.ndarray,
    mfar: np.ndarray, poly: np.ndarray,
) -> int:
    """Fold one phase's basis amplitudes (3, 2m) into complex modes ``Re Σ A e^{λ(t−τ)}``.

    Writes per mode ``λ`` (mlam, (·, 2)), its reference (mtau: 0 start, 1 end), per axis
    complex amplitudes (mamp, (·, 3, 2)), its value at the other end (mfar) and the
    polynomial coefficients (poly, (3, 2)).  Returns the number of modes.
    """
    n = 2 * m
    nm = 0
    for k in range(3):
        poly[k, 0] = 0.0
        poly[k, 1] = 0.0
    for f in range(n):
        kd = kind[f]
        if kd == _K_ONE:
            for k in range(3):
                poly[k, 0] = amp[k, f]
            continue
        if kd == _K_LIN:
            for k in range(3):
                poly[k, 1] = amp[k, f]
            continue
        if kd == _K_SIN:
            continue  # folded with its cosine
        mlam[nm, 0] = lre[f]
        mlam[nm, 1] = lim[f]
        mtau[nm] = ref[f]
        mfar[nm, 0] = far[f, 0]
        mfar[nm, 1] = far[f, 1]
        for k in range(3):
            mamp[nm, k, 0] = amp[k, f]
            # α Re e^{λx} + β Im e^{λx} = Re((α − iβ) e^{λx})
            mamp[nm, k, 1] = -amp[k, f + 1] if kd == _K_COS else 0.0
        nm += 1
    return nm


@njit(cache=True)
def _snap_sq(nm: int, mlam: np.ndarray, mtau: np.ndarray, mamp: np.ndarray, mfar: np.ndarray, T: float) -> float:
    """``∫_0^T |snap|² dt`` of one phase in closed form over products of modes."""
    total = 0.0
    for f in range(nm):
        lr, li = mlam[f, 0], mlam[f, 1]
        # λ⁴
        l2r = lr * lr - li * li
        l2i = 2.0 * lr * li
        l4r = l2r * l2r - l2i * l2i
        l4i = 2.0 * l2r * l2i
        for g in range(f, nm):
            gr, gi = mlam[g, 0], mlam[g, 1]
            g2r = gr * gr - gi * gi
            g2i = 2.0 * gr * gi
            g4r = g2r * g2r - g2i * g2i
            g4i = 2.0 * g2r * g2i
            # Σ_k B_f B_g and Σ_k B_f conj(B_g) with B = A λ⁴
            pr = 0.0
            pi = 0.0
            qr = 0.0
            qi = 0.0
            for k in range(3):
                ar = mamp[f, k, 0] * l4r - mamp[f, k, 1] * l4i
                ai = mamp[f, k, 0] * l4i + mamp[f, k, 1] * l4r
                br = mamp[g, k, 0] * g4r - mamp[g, k, 1] * g4i
                bi = mamp[g, k, 0] * g4i + mamp[g, k, 1] * g4r
                pr += ar * br - ai * bi
                pi += ar * bi + ai * br
                qr += ar * br + ai * bi
                qi += ai * br - ar * bi
            acc = 0.0
            for conj in range(2):
                hi = -gi if conj == 1 else gi
                zr = lr + gr
                zi = li + hi
                # the integrand's values at the start (0) and end (T) of the interval
                if zr <= 0.0:
                    # both factors at t = 0: e^{−λ τ}
                    fr, fi = (mfar[f, 0], mfar[f, 1]) if mtau[f] == 1 else (1.0, 0.0)
                    hr_, hi_ = (mfar[g, 0], mfar[g, 1]) if mtau[g] == 1 else (1.0, 0.0)
                    xr, xi = _exprel(zr * T, zi * T)
                else:
                    fr, fi = (1.0, 0.0) if mtau[f] == 1 else (mfar[f, 0], mfar[f, 1])
                    hr_, hi_ = (1.0, 0.0) if mtau[g] == 1 else (mfar[g, 0], mfar[g, 1])
                    xr, xi = _exprel(-zr * T, -zi * T)
                if conj == 1:
                    hi_ = -hi_
                br_ = fr * hr_ - fi * hi_
                bi_ = fr * hi_ + fi * hr_
                ir = T * (br_ * xr - bi_ * xi)
                ii = T * (br_ * xi + bi_ * xr)
                if conj == 0:
                    acc += pr * ir - pi * ii
                else:
                    acc += qr * ir - qi * ii
            total += (0.5 if f == g else 1.0) * acc
    return total


@njit(cache=True)
def _sample_phase(
    nm: int, mlam: np.ndarray, mtau: np.ndarray, mamp: np.ndarray, poly: np.ndarray, T: float,
    n_samp: int, vel_leader: np.ndarray, peaks: np.ndarray, xs: np.ndarray, vals: np.ndarray,
) -> None:
    """Sample speed, acceleration, tilt and specific thrust on ``[0, T]``; update ``peaks``.

    Samples are uniform (both ends included); each mode's exponential is carried by a
    recurrence from the end where it is 1, and each peak is refined by the parabola
    through the largest sample and its neighbours.
    """
    h = T / (n_samp - 1)
    for f in range(nm):
        lr, li = mlam[f, 0], mlam[f, 1]
        if mtau[f] == 0:
            start = 0
            step = 1
            sr = math.exp(lr * h) * math.cos(li * h)
            si = math.exp(lr * h) * math.sin(li * h)
        else:
            start = n_samp - 1
            step = -1
            sr = math.exp(-lr * h) * math.cos(li * h)
            si = -math.exp(-lr * h) * math.sin(li * h)
        xr = 1.0
        xi = 0.0
        idx = start
        for _ in range(n_samp):
            xs[f, idx, 0] = xr
            xs[f, idx, 1] = xi
            xr, xi = xr * sr - xi * si, xr * si + xi * sr
            idx += step
    for s in range(n_samp):
        v0 = vel_leader[0] + poly[0, 1]
        v1 = vel_leader[1] + poly[1, 1]
        v2 = vel_leader[2] + poly[2, 1]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for f in range(nm):
            lr, li = mlam[f, 0], mlam[f, 1]
            xr = xs[f, s, 0]
            xi = xs[f, s, 1]
            # λ e^{λx} and λ² e^{λx}
            d1r = lr * xr - li * xi
            d1i = lr * xi + li * xr
            d2r = lr * d1r - li * d1i
            d2i = lr * d1i + li * d1r
            v0 += mamp[f, 0, 0] * d1r - mamp[f, 0, 1] * d1i
            v1 += mamp[f, 1, 0] * d1r - mamp[f, 1, 1] * d1i
            v2 += mamp[f, 2, 0] * d1r - mamp[f, 2, 1] * d1i
            a0 += mamp[f, 0, 0] * d2r - mamp[f, 0, 1] * d2i
            a1 += mamp[f, 1, 0] * d2r - mamp[f, 1, 1] * d2i
            a2 += mamp[f, 2, 0] * d2r - mamp[f, 2, 1] * d2i
        axy = math.sqrt(a0 * a0 + a1 * a1)
        az = a2 + GRAVITY
        vals[0, s] = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        vals[1, s] = math.sqrt(axy * axy + a2 * a2)
        vals[2, s] = math.atan2(axy, az)
        vals[3, s] = math.sqrt(axy * axy + az * az)
    for q in range(4):
        best = 0
        for s in range(1, n_samp):
            if vals[q, s] > vals[q, best]:
                best = s
        peak = vals[q, best]
        if 0 < best < n_samp - 1:
            fm = vals[q, best - 1]
            fp = vals[q, best + 1]
            curv = 2.0 * peak - fm - fp
            if curv > 0.0:
                peak += (fp - fm) * (fp - fm) / (8.0 * curv)
        if peak > peaks[q]:
            peaks[q] = peak


@njit(cache=True)
def _pack_phase(row: np.ndarray, base: int, nm: int, mlam: np.ndarray, mtau: np.ndarray, mamp: np.ndarray,
                poly: np.ndarray, offset: np.ndarray, t_start: float, t_end: float) -> None:
    row[base + B_NMODES] = nm
    for k in range(3):
        row[base + B_P0 + k] = offset[k] + poly[k, 0]
        row[base + B_P1 + k] = poly[k, 1]
    for f in range(nm):
        tau = t_end if mtau[f] == 1 else t_start
        a = set_mode(row, base, f, mlam[f, 0], mlam[f, 1], tau)
        for k in range(3):
            row[a + 2 * k] = mamp[f, k, 0]
            row[a + 2 * k + 1] = mamp[f, k, 1]


@njit(cache=True)
def _plan_kernel(
    m: int,
    follower: np.ndarray, follower_vel: np.ndarray, follower_acc: np.ndarray, f_stride: int,
    leaders: np.ndarray, leader_vels: np.ndarray,
    w1: float, w2: float, r_s: float, v_c: float,
    approach_mode: int, approach_vec: np.ndarray, a_stride: int, offset: np.ndarray,
    phase2_only: np.ndarray, warm: np.ndarray, use_warm: bool, n_levels: int,
    LRE: np.ndarray, LIM: np.ndarray, KIND: np.ndarray, REF: np.ndarray, VRE: np.ndarray,
    VIM: np.ndarray, OMEGA: np.ndarray, CW: np.ndarray, RHO: np.ndarray,
    grid: np.ndarray, grid_in: np.ndarray, TAB2: np.ndarray, TAB1: np.ndarray,
    order2: np.ndarray, lb2: np.ndarray, order1: np.ndarray, lb1: np.ndarray,
    limits: np.ndarray, t0: float,
    summary: np.ndarray, status: np.ndarray, feas: np.ndarray, packed: np.ndarray, write_paths: bool,
) -> None:
    n = 2 * m
    nd = m + 1
    ng = grid.shape[0]
    ngi = grid_in.shape[0]
    nsym = nd * (nd + 1) // 2
    vmax, amax, tiltmax, thrmax = limits[0], limits[1], limits[2], limits[3]
    # work arrays, [slot, phase]: the accepted point and a trial point of the line search
    F0 = np.empty((2, 2, _ND, n))
    FT = np.empty((2, 2, _ND, n))
    FAR = np.empty((2, 2, n, 2))
    BINV = np.empty((2, 2, n, n))
    MM = np.empty((2, 2, n, n))
    MD = np.empty((2, 2, n, n))
    MDD = np.empty((2, 2, n, n))
    Z1 = np.empty((2, 3, n))
    Z2 = np.empty((2, 3, n))
    Z1s = np.empty((3, n))
    Z2s = np.empty((3, n))
    W = np.empty((n, 2 * n))
    X = np.empty((n, n))
    pyy = np.empty((2, 2))
    pyi = np.empty((2, 2))
    rr = np.empty(2)
    yy = np.empty(2)
    r1 = np.empty(2)
    r2 = np.empty(2)
    ev = np.empty((2, 6))
    dv = np.empty((3, nd))
    svec = np.empty(nsym)
    e0 = np.empty(3)
    d = np.empty(3)
    s = np.empty(3)
    zero3 = np.zeros(3)
    amp = np.zeros((2, 3, n))
    mlam = np.empty((2, n, 2))
    mtau = np.empty((2, n), dtype=np.int64)
    mamp = np.empty((2, n, 3, 2))
    mfar = np.empty((2, n, 2))
    poly = np.empty((2, 3, 2))
    nmodes = np.zeros(2, dtype=np.int64)
    peaks = np.empty(4)
    max_samp = 129
    xs = np.empty((n, max_samp, 2))
    vals = np.empty((4, max_samp))
    for i in range(leaders.shape[0]):
        fi = i * f_stride
        ok_input = True
        for k in range(3):
            if not (math.isfinite(leaders[i, k]) and math.isfinite(leader_vels[i, k])):
                ok_input = False
            e0[k] = follower[fi, k] - (leaders[i, k] + offset[k])
        sep = math.sqrt(e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2])
        if approach_mode == _APPROACH_LOS:
            for k in range(3):
                d[k] = -e0[k] / sep if sep > 0.0 else 0.0
        elif approach_mode == _APPROACH_BEHIND:
            vn = math.sqrt(leader_vels[i, 0] ** 2 + leader_vels[i, 1] ** 2 + leader_vels[i, 2] ** 2)
            if vn > 1e-9:
                for k in range(3):
                    d[k] = leader_vels[i, k] / vn
            else:
                ok_input = False
        else:
            ai = i * a_stride
            for k in range(3):
                d[k] = approach_vec[ai, k]
        if not ok_input or not math.isfinite(sep):
            status[i] = STATUS_INVALID
            feas[i] = FEASIBLE
            for c in range(_NCOL):
                summary[i, c] = 0.0
            if write_paths:
                clear_row(packed[i], t0)
            continue
        inside = phase2_only[i]
        two = not inside
        # per-axis data (e0, v0, [a0], d̂) and its Gram matrix (upper triangle)
        for k in range(3):
            dv[k, 0] = e0[k]
            dv[k, 1] = follower_vel[fi, k] - leader_vels[i, k]
            if m == 3:
                dv[k, 2] = follower_acc[fi, k]
            dv[k, nd - 1] = d[k]
            s[k] = -r_s * d[k] if two else 0.0
        c = 0
        for a in range(nd):
            for b in range(a, nd):
                svec[c] = dv[0, a] * dv[0, b] + dv[1, a] * dv[1, b] + dv[2, a] * dv[2, b]
                c += 1
        # at rest on the docking point with nothing left to do
        trivial = inside
        if inside:
            for k in range(3):
                for j in range(m):
                    if dv[k, j] != 0.0:
                        trivial = False
                if v_c * d[k] != 0.0:
                    trivial = False
        if trivial:
            status[i] = STATUS_INSIDE
            feas[i] = FEASIBLE
            for c in range(_NCOL):
                summary[i, c] = 0.0
            summary[i, _C_FACTOR] = 1.0
            summary[i, _C_SEP] = sep
            if write_paths:
                clear_row(packed[i], t0)
                packed[i, I_ORDER] = m
                for k in range(3):
                    packed[i, 3 + k] = leaders[i, k] + offset[k]
                    packed[i, 6 + k] = leader_vels[i, k]
            continue
        solved = False
        lev_used = 0
        T1 = 0.0
        T2 = 0.0
        cur = 0
        iters = 0
        flags = 0
        for lev in range(n_levels):
            lre = LRE[lev]
            lim = LIM[lev]
            kind = KIND[lev]
            ref = REF[lev]
            vre = VRE[lev]
            vim = VIM[lev]
            omega = OMEGA[lev]
            cw = CW[lev]
            t_floor = _FLOOR_RHO_T / RHO[lev]
            # --- start point: warm start, else the best cell of the table ---
            start_ok = False
            if use_warm and lev == 0:
                wt_i = warm[i, 0]
                wt_f = warm[i, 1]
                if two and math.isfinite(wt_i) and math.isfinite(wt_f) and wt_i > t_floor and wt_f - wt_i > t_floor:
                    T1 = wt_i
                    T2 = wt_f - wt_i
                    start_ok = True
                elif inside and math.isfinite(wt_f) and wt_f > t_floor:
                    T2 = wt_f
                    start_ok = True
            if not start_ok:
                best = math.inf
                if two:
                    tab = TAB2[lev]
                    bidx = 0
                    for q in range(order2.shape[0]):
                        idx = order2[q]
                        lb = lb2[idx]
                        if lb >= best:
                            break
                        jv = lb
                        for c in range(nsym):
                            jv += tab[idx, c] * svec[c]
                        if jv < best:
                            best = jv
                            bidx = idx
                    T1 = max(grid[bidx // ng], t_floor)
                    T2 = max(grid[bidx % ng], t_floor)
                else:
                    tab = TAB1[lev]
                    bidx = 0
                    for q in range(order1.shape[0]):
                        idx = order1[q]
                        lb = lb1[idx]
                        if lb >= best:
                            break
                        jv = lb
                        for c in range(nsym):
                            jv += tab[idx, c] * svec[c]
                        if jv < best:
                            best = jv
                            bidx = idx
                    T2 = max(grid_in[bidx], t_floor)
            # --- damped Newton on J(T1, T2) (or J(T)): the energies are −∇J ---
            _start_states(m, dv, r_s, v_c, two, Z1s, Z2s)
            cur = 0
            ok = True
            for k in range(3):
                for j in range(n):
                    Z1[cur, k, j] = Z1s[k, j]
                    Z2[cur, k, j] = Z2s[k, j]
            if two:
                ok = _phase_mats(m, lre[0], lim[0], kind[0], ref[0], vre[0], vim[0], omega[0], cw[0], T1,
                                 F0[cur, 0], FT[cur, 0], FAR[cur, 0], BINV[cur, 0], MM[cur, 0], MD[cur, 0], MDD[cur, 0], W, X)
            ok = ok and _phase_mats(m, lre[1], lim[1], kind[1], ref[1], vre[1], vim[1], omega[1], cw[1], T2,
                                    F0[cur, 1], FT[cur, 1], FAR[cur, 1], BINV[cur, 1], MM[cur, 1], MD[cur, 1], MDD[cur, 1], W, X)
            if ok:
                if two:
                    ok = _eval_two(m, w1, w2, T1, T2, MM[cur, 0], MD[cur, 0], MDD[cur, 0], MM[cur, 1], MD[cur, 1],
                                   MDD[cur, 1], Z1[cur], Z2[cur], pyy, pyi, rr, yy, r1, r2, ev[cur])
                else:
                    ok = _eval_one(m, w2, T2, MM[cur, 1], MD[cur, 1], MDD[cur, 1], Z2[cur], ev[cur])
            if not ok:
                break
            gscale = w1 + w2 if two else w2
            iters = 0
            for it in range(_MAX_NEWTON):
                J = ev[cur, 0]
                g1 = ev[cur, 1]
                g2 = ev[cur, 2]
                if abs(g1) <= 1e-12 * gscale and abs(g2) <= 1e-12 * gscale:
                    break
                h11 = ev[cur, 3]
                h12 = ev[cur, 4]
                h22 = ev[cur, 5]
                # Newton direction on a Hessian made positive definite when it is not
                if two:
                    tr = abs(h11) + abs(h22)
                    mu = 0.0
                    for _ in range(60):
                        a11 = h11 + mu
                        a22 = h22 + mu
                        det = a11 * a22 - h12 * h12
                        if a11 > 0.0 and det > 1e-14 * tr * tr:
                            break
                        mu = max(2.0 * mu, 1e-3 * tr + 1e-300)
                    d1 = -(a22 * g1 - h12 * g2) / det
                    d2 = -(a11 * g2 - h12 * g1) / det
                else:
                    hh = h22 if h22 > 0.0 else abs(h22) + 1e-300
                    d1 = 0.0
                    d2 = -g2 / hh
                    if not (h22 > 0.0):
                        d2 = -math.copysign(0.5 * T2, g2)
                # keep each duration within a factor 3 of where it is, above the floor
                scale = 1.0
                if two:
                    if T1 + scale * d1 < T1 / 3.0:
                        scale = (T1 / 3.0 - T1) / d1
                    if T1 + scale * d1 > 3.0 * T1:
                        scale = 2.0 * T1 / d1
                if T2 + scale * d2 < T2 / 3.0:
                    scale = (T2 / 3.0 - T2) / d2
                if T2 + scale * d2 > 3.0 * T2:
                    scale = 2.0 * T2 / d2
                d1 *= scale
                d2 *= scale
                slope = g1 * d1 + g2 * d2
                alpha = 1.0
                accepted = False
                nxt = 1 - cur
                for _ls in range(40):
                    T1n = max(T1 + alpha * d1, t_floor) if two else 0.0
                    T2n = max(T2 + alpha * d2, t_floor)
                    for k in range(3):
                        for j in range(n):
                            Z1[nxt, k, j] = Z1s[k, j]
                            Z2[nxt, k, j] = Z2s[k, j]
                    okn = True
                    if two:
                        okn = _phase_mats(m, lre[0], lim[0], kind[0], ref[0], vre[0], vim[0], omega[0], cw[0], T1n,
                                          F0[nxt, 0], FT[nxt, 0], FAR[nxt, 0], BINV[nxt, 0], MM[nxt, 0], MD[nxt, 0],
                                          MDD[nxt, 0], W, X)
                    okn = okn and _phase_mats(m, lre[1], lim[1], kind[1], ref[1], vre[1], vim[1], omega[1], cw[1], T2n,
                                              F0[nxt, 1], FT[nxt, 1], FAR[nxt, 1], BINV[nxt, 1], MM[nxt, 1], MD[nxt, 1],
                                              MDD[nxt, 1], W, X)
                    if okn:
                        if two:
                            okn = _eval_two(m, w1, w2, T1n, T2n, MM[nxt, 0], MD[nxt, 0], MDD[nxt, 0], MM[nxt, 1],
                                            MD[nxt, 1], MDD[nxt, 1], Z1[nxt], Z2[nxt], pyy, pyi, rr, yy, r1, r2, ev[nxt])
                        else:
                            okn = _eval_one(m, w2, T2n, MM[nxt, 1], MD[nxt, 1], MDD[nxt, 1], Z2[nxt], ev[nxt])
                    if okn:
                        jn = ev[nxt, 0]
                        gn = abs(ev[nxt, 1]) + abs(ev[nxt, 2])
                        if jn <= J + 1e-4 * alpha * slope or (jn <= J + 1e-12 * abs(J) and gn < abs(g1) + abs(g2)):
                            accepted = True
                            break
                    alpha *= 0.5
                if not accepted:
                    break
                moved = abs(T1n - T1) + abs(T2n - T2)
                T1 = T1n
                T2 = T2n
                cur = nxt
                iters += 1
                if moved <= 1e-15 * (T1 + T2):
                    break
            lev_used = lev
            solved = True
            # --- the path: amplitudes of both phases ---
            t_i = T1 if two else 0.0
            t_f = t_i + T2
            nmodes[0] = 0
            for k in range(3):
                poly[0, k, 0] = 0.0
                poly[0, k, 1] = 0.0
            if two:
                binv = BINV[cur, 0]
                for k in range(3):
                    for a in range(n):
                        acc = 0.0
                        for b in range(n):
                            acc += binv[a, b] * Z1[cur, k, b]
                        amp[0, k, a] = acc
                nmodes[0] = _modes_of(m, lre[0], lim[0], kind[0], ref[0], FAR[cur, 0], amp[0], T1,
                                      mlam[0], mtau[0], mamp[0], mfar[0], poly[0])
            binv = BINV[cur, 1]
            for k in range(3):
                for a in range(n):
                    acc = 0.0
                    for b in range(n):
                        acc += binv[a, b] * Z2[cur, k, b]
                    amp[1, k, a] = acc
            nmodes[1] = _modes_of(m, lre[1], lim[1], kind[1], ref[1], FAR[cur, 1], amp[1], T2,
                                  mlam[1], mtau[1], mamp[1], mfar[1], poly[1])
            # --- feasibility, sampled along both phases ---
            for q in range(4):
                peaks[q] = 0.0
            rho = RHO[lev]
            if two:
                ns = min(max(int(2.0 * rho * T1) + 9, 9), max_samp)
                _sample_phase(nmodes[0], mlam[0], mtau[0], mamp[0], poly[0], T1, ns, leader_vels[i], peaks, xs, vals)
            ns = min(max(int(2.0 * rho * T2) + 9, 9), max_samp)
            _sample_phase(nmodes[1], mlam[1], mtau[1], mamp[1], poly[1], T2, ns, leader_vels[i], peaks, xs, vals)
            flags = FEASIBLE
            if peaks[0] > vmax:
                flags |= INFEASIBLE_SPEED
            if peaks[1] > amax:
                flags |= INFEASIBLE_ACCEL
            if peaks[2] > tiltmax:
                flags |= INFEASIBLE_TILT
            if peaks[3] > thrmax:
                flags |= INFEASIBLE_THRUST
            if flags == FEASIBLE:
                break
        if not solved:
            status[i] = STATUS_INVALID
            feas[i] = FEASIBLE
            for c in range(_NCOL):
                summary[i, c] = 0.0
            if write_paths:
                clear_row(packed[i], t0)
            continue
        snap_sq = _snap_sq(nmodes[1], mlam[1], mtau[1], mamp[1], mfar[1], T2)
        if two:
            snap_sq += _snap_sq(nmodes[0], mlam[0], mtau[0], mamp[0], mfar[0], T1)
        # jerk jump at the switch (order 2; order 3 keeps jerk continuous)
        jerk_jump = 0.0
        if two and m == 2:
            # third derivative at the end of phase 1 and at the start of phase 2
            jj = 0.0
            for k in range(3):
                j1 = 0.0
                j2 = 0.0
                for a in range(n):
                    j1 += FT[cur, 0, 3, a] * amp[0, k, a]
                    j2 += F0[cur, 1, 3, a] * amp[1, k, a]
                jj += (j2 - j1) * (j2 - j1)
            jerk_jump = math.sqrt(jj)
        J = ev[cur, 0]
        row_ok = math.isfinite(J) and math.isfinite(snap_sq) and math.isfinite(peaks[0]) and math.isfinite(peaks[1])
        for f in range(nmodes[0]):
            for k in range(3):
                if not (math.isfinite(mamp[0, f, k, 0]) and math.isfinite(mamp[0, f, k, 1])):
                    row_ok = False
        for f in range(nmodes[1]):
            for k in range(3):
                if not (math.isfinite(mamp[1, f, k, 0]) and math.isfinite(mamp[1, f, k, 1])):
                    row_ok = False
        if not row_ok:
            status[i] = STATUS_INVALID
            feas[i] = FEASIBLE
            for c in range(_NCOL):
                summary[i, c] = 0.0
            if write_paths:
                clear_row(packed[i], t0)
            continue
        status[i] = STATUS_OK if two else STATUS_INSIDE
        feas[i] = flags
        summary[i, _C_TI] = t_i
        summary[i, _C_TF] = t_f
        summary[i, _C_COST] = J
        summary[i, _C_SNAP2] = math.sqrt(max(snap_sq, 0.0))
        summary[i, _C_VMAX] = peaks[0]
        summary[i, _C_AMAX] = peaks[1]
        summary[i, _C_TILT] = peaks[2]
        summary[i, _C_THRUST] = peaks[3]
        summary[i, _C_JUMP0] = 0.0
        summary[i, _C_SEP] = sep
        summary[i, _C_FACTOR] = 2.0 ** lev_used
        summary[i, _C_E1] = -ev[cur, 1] if two else 0.0
        summary[i, _C_E2] = -ev[cur, 2]
        summary[i, _C_JUMPI] = 0.0
        summary[i, _C_JERKI] = jerk_jump
        summary[i, _C_V0REL] = math.sqrt(dv[0, 1] ** 2 + dv[1, 1] ** 2 + dv[2, 1] ** 2)
        summary[i, _C_ITERS] = iters
        if write_paths:
            row = packed[i]
            clear_row(row, t0)
            row[I_TI] = t_i
            row[I_TF] = t_f
            row[I_ORDER] = m
            for k in range(3):
                row[3 + k] = leaders[i, k] + offset[k]
                row[6 + k] = leader_vels[i, k]
            if two:
                _pack_phase(row, PHASE1, nmodes[0], mlam[0], mtau[0], mamp[0], poly[0], s, 0.0, t_i)
            _pack_phase(row, PHASE2, nmodes[1], mlam[1], mtau[1], mamp[1], poly[1], s, t_i, t_f)


# =========================================================================================
# host side: tables, validation, the public call
# =========================================================================================


@dataclass(frozen=True)
class _Levels:
    """Modes and cold-start tables of every rung of the weight ladder, stacked for numba."""

    modes: tuple[SmoothModes, ...]
    lre: np.ndarray
    lim: np.ndarray
    kind: np.ndarray
    ref: np.ndarray
    vre: np.ndarray
    vim: np.ndarray
    omega: np.ndarray
    cw: np.ndarray
    rho: np.ndarray
    tab2: np.ndarray
    tab1: np.ndarray


@lru_cache(maxsize=32)
def _levels(order: int, c2: float, c3: float, q: float, r_s: float, v_c: float, n_levels: int) -> _Levels:
    """The ladder's modes and tables (cached: they depend on the weights only)."""
    modes = []
    for lev in range(n_levels):
        f = 2.0**lev
        modes.append(smooth_modes(order, c2 * f if order == 2 else c2, c3 * f if order == 3 else c3, q))
    stack = lambda name: np.ascontiguousarray(np.stack([getattr(md, name) for md in modes]))
    lre, lim, kind, ref = stack("lam_re"), stack("lam_im"), stack("kind"), stack("ref")
    vre, vim, omega, cw = stack("vre"), stack("vim"), stack("omega"), stack("weights")
    rho = np.array([md.rho for md in modes])
    nd = order + 1
    nsym = nd * (nd + 1) // 2
    ng, ngi = _GRID_T.shape[0], _GRID_T_INSIDE.shape[0]
    tab2 = np.empty((n_levels, ng, ng, nsym))
    tab1 = np.empty((n_levels, ngi, nsym))
    for lev in range(n_levels):
        _tables_kernel(order, lre[lev], lim[lev], kind[lev], ref[lev], vre[lev], vim[lev], omega[lev], cw[lev],
                       _GRID_T, _GRID_T_INSIDE, r_s, v_c, tab2[lev], tab1[lev])
    tab2 = tab2.reshape(n_levels, ng * ng, nsym)
    for a in (lre, lim, kind, ref, vre, vim, omega, cw, rho, tab2, tab1):
        a.setflags(write=False)
    return _Levels(tuple(modes), lre, lim, kind, ref, vre, vim, omega, cw, rho, tab2, tab1)


@dataclass(frozen=True, eq=False)
class SmoothPlan:
    """Optimal smooth two-phase paths for a batch of N leader hypotheses.

    The attribute names match `workbench.planning.InterceptionPlan` so that a selector can
    use either planner.  Times are relative to ``t0`` (absolute, s); arrays have the
    batch axis first.

    Attributes:
        order: Planner order (2 or 3).
        t_i: Phase switch time, s, (N,) (0 when phase 2 was planned alone).
        t_f: Docking time, s, (N,).
        cost: The full functional J of the path (time terms included), (N,).
        snap_l2: ``√∫|snap|² dt`` over both phases, m/s^3.5, (N,).
        status: 0 ok, 1 inside (phase 2 alone), 2 invalid, int8 (N,).
        feasibility: Bit mask of ``INFEASIBLE_*`` outcomes, 0 when feasible, int8 (N,).
        peak_speed, peak_accel, peak_tilt, peak_thrust_accel: Sampled peaks along the
            whole path: m/s, m/s², rad, m/s², (N,).
        start_speed_jump: 0: the path starts from the follower's own state, m/s, (N,).
        corner_speed_jump: 0: velocity is continuous at ``t_i``, m/s, (N,).
        corner_jerk_jump: Jerk jump at ``t_i`` (order 2; 0 for order 3), m/s³, (N,).
        initial_rel_speed: Relative speed at ``t = 0``, m/s, (N,).
        separation: ``|e0|``, m, (N,).
        weight_factor: Factor applied to the top weight ``c_m`` (1 unless ``weight_auto``
            raised it), (N,).
        energy: Energies of phase 1 and phase 2 (0 at the optimum; phase 1's is 0 when
            phase 2 was planned alone), (N, 2).
        newton_steps: Newton steps taken on the free times (diagnostic), (N,).
        packed: The paths, (N, PATH_SIZE) (see `workbench.planning.reference`), or None.
    """

    order: int
    t0: float
    summary: np.ndarray = field(repr=False)
    status: np.ndarray
    feasibility: np.ndarray
    packed: np.ndarray | None = field(repr=False)

    def __len__(self) -> int:
        return int(self.status.shape[0])

    t_i = property(lambda self: self.summary[:, _C_TI])
    t_f = property(lambda self: self.summary[:, _C_TF])
    cost = property(lambda self: self.summary[:, _C_COST])
    snap_l2 = property(lambda self: self.summary[:, _C_SNAP2])
    peak_speed = property(lambda self: self.summary[:, _C_VMAX])
    peak_accel = property(lambda self: self.summary[:, _C_AMAX])
    peak_tilt = property(lambda self: self.summary[:, _C_TILT])
    peak_thrust_accel = property(lambda self: self.summary[:, _C_THRUST])
    start_speed_jump = property(lambda self: self.summary[:, _C_JUMP0])
    corner_speed_jump = property(lambda self: self.summary[:, _C_JUMPI])
    corner_jerk_jump = property(lambda self: self.summary[:, _C_JERKI])
    initial_rel_speed = property(lambda self: self.summary[:, _C_V0REL])
    separation = property(lambda self: self.summary[:, _C_SEP])
    weight_factor = property(lambda self: self.summary[:, _C_FACTOR])
    energy = property(lambda self: self.summary[:, _C_E1:_C_E2 + 1])
    newton_steps = property(lambda self: self.summary[:, _C_ITERS].astype(np.int64))

    @property
    def valid(self) -> np.ndarray:
        """True where a path exists (status ok or inside), (N,)."""
        return self.status != STATUS_INVALID

    @property
    def feasible(self) -> np.ndarray:
        """True where the path is valid and breaks no follower limit, (N,)."""
        return self.valid & (self.feasibility == FEASIBLE)

    def status_name(self, i: int) -> str:
        return STATUS_NAMES[int(self.status[i])]

    def infeasibility_names(self, i: int) -> list[str]:
        """The explicit outcomes (e.g. ``["InfeasibleTilt"]``) of hypothesis ``i``."""
        flags = int(self.feasibility[i])
        return [name for bit, name in INFEASIBILITY_NAMES.items() if flags & bit]

    def _require_paths(self) -> np.ndarray:
        if self.packed is None:
            raise ValueError("this plan was made with paths=False; re-plan with paths=True")
        return self.packed

    def phase(self, t: np.ndarray | float) -> np.ndarray:
        """Phase at relative times ``t`` (s): 1 approach, 2 final, 3 done; (N, M)."""
        return evaluate_paths(self._require_paths(), np.maximum(np.atleast_1d(t), 0.0), relative=True)[1]

    def evaluate(self, t: np.ndarray | float, *, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative of the absolute path at relative times ``t``.

        Args:
            t: Times since the plan's start, s, shape (M,) (clamped at 0).
            order: 0 position (m), 1 velocity, 2 acceleration, 3 jerk, 4 snap.

        Returns:
            Array (N, M, 3) in SI units.  After ``t_f`` the path rides with the docking
            point.
        """
        if order not in (0, 1, 2, 3, 4):
            raise ParameterError("order", order, "0, 1, 2, 3 or 4")
        tt = np.maximum(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0)
        values, _ = evaluate_paths(self._require_paths(), tt, relative=True, n_deriv=order + 1)
        return values[:, :, order]

    def take(self, index: np.ndarray | int) -> "SmoothPlan":
        """A plan holding only the hypotheses at ``index``."""
        idx = np.atleast_1d(np.asarray(index))
        return SmoothPlan(
            order=self.order,
            t0=self.t0,
            summary=self.summary[idx],
            status=self.status[idx],
            feasibility=self.feasibility[idx],
            packed=None if self.packed is None else self.packed[idx],
        )


def validate_smooth_weights(*, order: int, c2: float, c3: float) -> tuple[int, float, float]:
    """Check the smooth planner's order and derivative weights.

    Args:
        order: 2 or 3 (order 1 is `plan_interception`).
        c2: Acceleration weight, s²: > 0 for order 2, ≥ 0 for order 3.
        c3: Jerk weight, s⁴: > 0 for order 3 (finite and ignored for order 2).

    Raises:
        ParameterError: Naming the parameter, its value and the allowed range.
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or int(order) not in (2, 3):
        raise ParameterError("order", order, "2 or 3 for the smooth planner (order 1 is plan_interception)")
    order = int(order)
    if order == 2:
        return order, require_positive_finite("c2", c2), require_nonneg_finite("c3", c3)
    return order, require_nonneg_finite("c2", c2), require_positive_finite("c3", c3)


def _rows(name: str, value: object, n: int) -> np.ndarray:
    """(N,) per-hypothesis input as an array, or raise."""
    arr = np.asarray(value)
    if arr.shape != (n,):
        raise ParameterError(name, f"array of shape {arr.shape}", f"shape ({n},)")
    return arr


def plan_smooth(
    follower: Sequence[float] | np.ndarray,
    leaders: np.ndarray,
    leader_velocities: np.ndarray,
    *,
    w1: float,
    w2: float,
    r_s: float,
    q: float = 1.0,
    order: int,
    c2: float,
    c3: float = 0.0,
    contact_speed: float = 0.0,
    approach: ApproachSpec = "los",
    docking_offset: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    follower_velocity: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    follower_accel: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    limits: FollowerLimits | None = None,
    weight_auto: bool = False,
    warm_start: np.ndarray | None = None,
    phase2_only: np.ndarray | None = None,
    t0: float = 0.0,
    paths: bool = True,
) -> SmoothPlan:
    """Plan the optimal smooth two-phase docking path to each of N leader hypotheses.

    Args:
        follower: Follower position now, m, (3,) or one per hypothesis (N, 3).
        leaders: Leader position hypotheses now, m, (N, 3).
        leader_velocities: Leader velocity hypotheses, m/s, (N, 3) (the leader does not
            accelerate).
        w1: Time weight of phase 1 (> 0).
        w2: Time weight of phase 2 (> 0).
        r_s: Safety radius R_s, m (> 0); the safety point is ``−R_s d̂``.
        q: Phase-1 position weight (> 0), 1/s².
        order: 2 (acceleration) or 3 (jerk).
        c2: Acceleration weight, s² (> 0 for order 2, ≥ 0 for order 3).
        c3: Jerk weight, s⁴ (> 0 for order 3; ignored for order 2).
        contact_speed: Relative speed ``v_c`` along ``d̂`` at docking, m/s (≥ 0).
        approach: ``"los"`` (from the follower towards each docking point now),
            ``"behind"`` (along the leader's velocity) or a direction, (3,) or (N, 3).
        docking_offset: Docking point relative to the leader, m, (3,).
        follower_velocity: Follower velocity now, m/s, (3,) or (N, 3).
        follower_accel: Follower acceleration now, m/s², (3,) or (N, 3) (order 3 only).
        limits: Follower limits for the feasibility outcomes (defaults if None).
        weight_auto: Per hypothesis, double the top weight (up to ×2⁶) until the path
            breaks no limit; `SmoothPlan.weight_factor` records the factor.
        warm_start: Relative ``(t_i, t_f)`` of the plan in force at this instant, (N, 2)
            (NaN rows: none); the free times are polished from it instead of searched.
        phase2_only: Plan phase 2 alone (status inside), (N,) bool; default
            ``|e0| ≤ R_s``.
        t0: Absolute time the plan starts, s.
        paths: Also pack the paths (needed for `SmoothPlan.evaluate`).

    Raises:
        ParameterError: A scalar parameter or the follower state is out of range.  Bad
            hypotheses (non-finite, ``behind`` for a hovering leader, no solution) get
            status invalid instead.
    """
    w1, w2, r_s, q = validate_weights(w1=w1, w2=w2, r_s=r_s, q=q)
    order, c2, c3 = validate_smooth_weights(order=order, c2=c2, c3=c3)
    v_c = require_nonneg_finite("contact_speed", contact_speed)
    off = _as_vec3("docking_offset", docking_offset)
    lp = _as_batch3("leaders", leaders)
    lv = _as_batch3("leader_velocities", leader_velocities)
    if lp.shape != lv.shape:
        raise ParameterError("leader_velocities", f"array of shape {lv.shape}", f"shape {lp.shape} like leaders")
    n = lp.shape[0]
    f = _follower_rows("follower", follower, n)
    fv = _follower_rows("follower_velocity", follower_velocity, n)
    fa = _follower_rows("follower_accel", follower_accel, n)
    if not (f.shape[0] == fv.shape[0] == fa.shape[0]):
        f, fv, fa = (np.ascontiguousarray(np.broadcast_to(x, (n, 3))) for x in (f, fv, fa))
    stride = 1 if f.shape[0] == n and n > 1 else 0
    mode, vec = _approach(approach, n)
    a_stride = 1 if vec.shape[0] == n and n > 1 else 0
    lim = (limits or FollowerLimits()).as_array()
    t0 = require_finite("t0", t0)
    if phase2_only is None:
        sep = np.linalg.norm(f - (lp + off), axis=1) if n else np.zeros(0)
        inside = np.ascontiguousarray(np.broadcast_to(sep <= r_s, (n,)))
    else:
        inside = np.ascontiguousarray(_rows("phase2_only", phase2_only, n).astype(bool))
    if warm_start is None:
        warm = np.zeros((0, 2))
    else:
        warm = np.ascontiguousarray(np.asarray(warm_start, dtype=np.float64))
        if warm.shape != (n, 2):
            raise ParameterError("warm_start", f"array of shape {warm.shape}", f"shape ({n}, 2) (NaN rows: none)")
    n_levels = LADDER_STEPS + 1 if weight_auto else 1
    lv_ = _levels(order, c2, c3 if order == 3 else 0.0, q, r_s, v_c, n_levels)
    ng = _GRID_T.shape[0]
    lb2 = (w1 * _GRID_T[:, None] + w2 * _GRID_T[None, :]).reshape(-1)
    order2 = np.argsort(lb2, kind="stable")
    lb1 = w2 * _GRID_T_INSIDE
    order1 = np.argsort(lb1, kind="stable")
    summary = np.empty((n, _NCOL))
    status = np.empty(n, dtype=np.int8)
    feas = np.empty(n, dtype=np.int8)
    packed = np.empty((n, PATH_SIZE)) if paths else np.empty((0, PATH_SIZE))
    _plan_kernel(
        order, f, fv, fa, stride, lp, lv, w1, w2, r_s, v_c, mode, vec, a_stride, off, inside, warm,
        warm_start is not None, n_levels, lv_.lre, lv_.lim, lv_.kind, lv_.ref, lv_.vre, lv_.vim, lv_.omega,
        lv_.cw, lv_.rho, _GRID_T, _GRID_T_INSIDE, lv_.tab2, lv_.tab1, order2, lb2, order1, lb1, lim, t0,
        summary, status, feas, packed, paths,
    )
    del ng
    return SmoothPlan(order=order, t0=t0, summary=summary, status=status, feasibility=feas,
                      packed=packed if paths else None)
