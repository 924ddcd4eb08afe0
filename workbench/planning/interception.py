"""Closed-form two-phase optimal interception paths (docs/method.md), vectorised over hypotheses.

The follower docks onto a docking point ``D(t) = L0 + o + V t`` that moves with the
leader.  In relative coordinates ``e = x - D`` the optimal path of

    J = ∫_0^{t_i} (w1 + |ė|² + q|e − s|²) dt + ∫_{t_i}^{t_f} (w2 + |ė|²) dt

with ``e(0) = e0``, ``e(t_i) = s = −R_s d̂``, ``e(t_f) = 0`` and free ``t_i, t_f`` is

* phase 1: ``u = e − s = û √(w1/q) sinh(√q (t_i − t))``, ``sinh(√q t_i) = |u0| √(q/w1)``;
* phase 2: a straight relative line from ``s`` to 0 at relative speed ``√w2``.

No equation is solved: every quantity below is a closed form, written so that the
limits (``|u0| → 0``, tiny or huge arguments) have no 0/0 and no cancellation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from workbench import GRAVITY
from workbench.errors import ParameterError, require_finite, require_positive_finite
from workbench.planning.reference import PATH_SIZE, clear_row, evaluate_paths, pack_order1

# --- status and feasibility outcomes -------------------------------------------------
STATUS_OK = 0
STATUS_INSIDE = 1
STATUS_INVALID = 2
STATUS_NAMES = ("ok", "inside", "invalid")

FEASIBLE = 0
INFEASIBLE_SPEED = 1
INFEASIBLE_ACCEL = 2
INFEASIBLE_TILT = 4
INFEASIBLE_THRUST = 8
INFEASIBLE_START_JUMP = 16
INFEASIBILITY_NAMES = {
    INFEASIBLE_SPEED: "InfeasibleSpeed",
    INFEASIBLE_ACCEL: "InfeasibleAccel",
    INFEASIBLE_TILT: "InfeasibleTilt",
    INFEASIBLE_THRUST: "InfeasibleThrustHigh",
    INFEASIBLE_START_JUMP: "InfeasibleStartJump",
}

_APPROACH_LOS, _APPROACH_BEHIND, _APPROACH_VECTOR = 0, 1, 2

# summary columns written by the kernel
(
    _C_TI, _C_TF, _C_COST, _C_SNAP2, _C_SNAP1, _C_VMAX, _C_AMAX, _C_TILT, _C_THRUST,
    _C_JUMP0, _C_JUMPI, _C_JERKI, _C_V0REL, _C_SEP,
) = range(14)
_NCOL = 14


@dataclass(frozen=True)
class FollowerLimits:
    """Kinematic limits a planned path is checked against.

    Args:
        max_speed: Peak absolute speed, m/s.
        max_accel: Peak planned acceleration magnitude, m/s².
        max_tilt: Peak tilt ``atan2(|a_xy|, a_z + g)``, rad.
        max_thrust_accel: Peak specific thrust ``|a + g ẑ|`` (thrust / mass), m/s².
        max_start_jump: Largest velocity step ``|ẋ(0⁺) − v_follower|`` a plan may ask for at
            its start, m/s (inf: unchecked).  Only an order-1 plan has one; the smooth
            planners start from the follower's velocity.
    """

    max_speed: float = 10.0
    max_accel: float = 15.0
    max_tilt: float = math.radians(35.0)
    max_thrust_accel: float = 2.0 * GRAVITY
    max_start_jump: float = math.inf

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel", "max_tilt", "max_thrust_accel"):
            require_positive_finite(f"limits.{name}", getattr(self, name))
        if not self.max_start_jump > 0.0:
            raise ParameterError("limits.max_start_jump", self.max_start_jump, "a number > 0 (m/s), inf for none")
        if self.max_tilt >= math.pi / 2:
            raise ParameterError("limits.max_tilt", self.max_tilt, "in (0, π/2) rad")

    def as_array(self) -> np.ndarray:
        return np.array(
            [self.max_speed, self.max_accel, self.max_tilt, self.max_thrust_accel, self.max_start_jump],
            dtype=np.float64,
        )


@njit(cache=True, inline="always")
def _half_sinh2_minus(a: float, sinh_a: float, cosh_a: float) -> float:
    """``sinh(2a)/4 − a/2`` without cancellation for small ``a``."""
    if a < 1e-2:
        a2 = a * a
        return a * a2 * (1.0 / 3.0 + a2 * (1.0 / 15.0 + a2 * (2.0 / 315.0)))
    return 0.5 * (sinh_a * cosh_a - a)


@njit(cache=True, inline="always")
def blank_row(
    i: int, code: int, status: np.ndarray, feas: np.ndarray, summary: np.ndarray, packed: np.ndarray,
    write_paths: bool, t0: float,
) -> None:
    """Row ``i`` of a planner's output as a plan with no path: status ``code``, no limit
    flag, zero figures, an empty path starting at ``t0`` (shared by the planner kernels)."""
    status[i] = code
    feas[i] = FEASIBLE
    for col in range(summary.shape[1]):
        summary[i, col] = 0.0
    if write_paths:
        clear_row(packed[i], t0)


_BLOCK = 256  # rows per pass: the scratch columns of a block stay in L1


@njit(cache=True, error_model="numpy")
def _plan_kernel(
    follower: np.ndarray,
    follower_vel: np.ndarray,
    follower_stride: int,
    leaders: np.ndarray,
    leader_vels: np.ndarray,
    w1: float,
    w2: float,
    r_s: float,
    q: float,
    approach_mode: int,
    approach_vec: np.ndarray,
    approach_stride: int,
    offset: np.ndarray,
    exact_inside: bool,
    limits: np.ndarray,
    t0: float,
    summary: np.ndarray,
    status: np.ndarray,
    feas: np.ndarray,
    packed: np.ndarray,
    write_paths: bool,
) -> None:
    # The rows are planned a block at a time in passes: branch-free arithmetic passes the
    # compiler can turn into SIMD code (sqrt and division are most of the arithmetic), and
    # scalar passes for asinh and atan2, which have no vector form here (libm; numba's
    # SVML path needs an llvmlite built with it).  Passes 3 and the `behind` direction
    # vectorise; pass 1 touches too many arrays for the run-time overlap checks LLVM will
    # emit and stays scalar.  ~6 % faster than one loop per row, measured; every operation
    # is the one that loop does, in the same order, so the results are bit for bit those
    # of the row-by-row reference kept in the tests.
    n = leaders.shape[0]
    sqrt_q = math.sqrt(q)
    sqrt_w1 = math.sqrt(w1)
    sqrt_w2 = math.sqrt(w2)
    c = math.sqrt(w1 / q)
    sqrt_q_w1 = math.sqrt(q / w1)
    consts_finite = math.isfinite(c) and math.isfinite(sqrt_q)
    vmax, amax, tiltmax, thrmax, jumpmax = limits[0], limits[1], limits[2], limits[3], limits[4]
    ox, oy, oz = offset[0], offset[1], offset[2]
    los = approach_mode == _APPROACH_LOS
    behind = approach_mode == _APPROACH_BEHIND
    inside_allowed = not exact_inside
    nb = _BLOCK
    # per-row scratch of one block
    sep_b = np.empty(nb)
    ok_b = np.empty(nb, dtype=np.bool_)
    in_b = np.empty(nb, dtype=np.bool_)
    sx_b = np.empty(nb)
    sy_b = np.empty(nb)
    sz_b = np.empty(nb)
    ux_b = np.empty(nb)
    uy_b = np.empty(nb)
    uz_b = np.empty(nb)
    u0_b = np.empty(nb)
    v2x_b = np.empty(nb)
    v2y_b = np.empty(nb)
    v2z_b = np.empty(nb)
    arg_b = np.empty(nb)  # asinh's argument, then a = √q t_i
    axy_b = np.empty(nb)
    azz_b = np.empty(nb)
    fx_b, fy_b, fz_b = np.empty(nb), np.empty(nb), np.empty(nb)
    fvx_b, fvy_b, fvz_b = np.empty(nb), np.empty(nb), np.empty(nb)
    ax_b, ay_b, az_b = np.empty(nb), np.empty(nb), np.empty(nb)
    dok_b = np.empty(nb, dtype=np.bool_)
    out_b = np.empty((_NCOL, nb))
    flag_b = np.empty(nb, dtype=np.int8)
    fin_b = np.empty(nb, dtype=np.bool_)
    # the path packer's arguments, filled only for rows it packs
    dock0 = np.empty(3)
    s = np.empty(3)
    uh = np.empty(3)
    v2 = np.empty(3)
    for i0 in range(0, n, nb):
        m = min(nb, n - i0)
        # the follower state (shared or per row) and the approach direction (when it does
        # not depend on the separation) into the block's scratch first: a strided or offset
        # 2-D index, or a branch on the mode, would keep the compiler from vectorising
        lb = leaders[i0:i0 + m]
        vb = leader_vels[i0:i0 + m]
        # one follower for all hypotheses (stride 0): its block was filled once, below
        if follower_stride or i0 == 0:
            for j in range(nb if follower_stride == 0 else m):
                fi = (i0 + j) * follower_stride
                fx_b[j], fy_b[j], fz_b[j] = follower[fi, 0], follower[fi, 1], follower[fi, 2]
                fvx_b[j], fvy_b[j], fvz_b[j] = follower_vel[fi, 0], follower_vel[fi, 1], follower_vel[fi, 2]
        if behind:
            for j in range(m):
                vx, vy, vz = vb[j, 0], vb[j, 1], vb[j, 2]
                vn = math.sqrt(vx ** 2 + vy ** 2 + vz ** 2)
                moving = vn > 1e-9
                dok_b[j] = moving  # "behind" is undefined for a hovering leader
                ax_b[j] = vx / vn if moving else 0.0
                ay_b[j] = vy / vn if moving else 0.0
                az_b[j] = vz / vn if moving else 0.0
        elif approach_stride or i0 == 0:  # one shared vector (or los, which reads none): filled once
            for j in range(nb if approach_stride == 0 else m):
                ai = (i0 + j) * approach_stride
                ax_b[j], ay_b[j], az_b[j] = approach_vec[ai, 0], approach_vec[ai, 1], approach_vec[ai, 2]
                dok_b[j] = True
        # --- pass 1: geometry, the approach direction, the safety point, u0 ---
        for j in range(m):
            lx, ly, lz = lb[j, 0], lb[j, 1], lb[j, 2]
            vx, vy, vz = vb[j, 0], vb[j, 1], vb[j, 2]
            # `&` and `|` rather than `and` and `or`: no branches, so the loop vectorises
            ok = (
                math.isfinite(lx) & math.isfinite(ly) & math.isfinite(lz)
                & math.isfinite(vx) & math.isfinite(vy) & math.isfinite(vz) & dok_b[j]
            )
            ex = fx_b[j] - (lx + ox)
            ey = fy_b[j] - (ly + oy)
            ez = fz_b[j] - (lz + oz)
            sep = math.sqrt(ex * ex + ey * ey + ez * ez)
            # approach direction d̂, the direction the follower moves relative to the leader:
            # along the line of sight, or the one prepared above
            pos = sep > 0.0
            dx = (-ex / sep if pos else 0.0) if los else ax_b[j]
            dy = (-ey / sep if pos else 0.0) if los else ay_b[j]
            dz = (-ez / sep if pos else 0.0) if los else az_b[j]
            ok_b[j] = ok & math.isfinite(sep)
            # a zero separation has no approach direction; it needs none (t_f = 0)
            inside = ((sep <= r_s) & inside_allowed) | (los & (sep == 0.0))
            in_b[j] = inside
            sep_b[j] = sep
            # outside: s = −R_s d̂, u0 = e0 − s; inside: s = e0 and the path flies straight in
            sx = ex if inside else -r_s * dx
            sy = ey if inside else -r_s * dy
            sz = ez if inside else -r_s * dz
            sx_b[j] = sx
            sy_b[j] = sy
            sz_b[j] = sz
            pos = sep > 0.0
            v2x_b[j] = (-ex / sep * sqrt_w2 if pos else 0.0) if inside else dx * sqrt_w2
            v2y_b[j] = (-ey / sep * sqrt_w2 if pos else 0.0) if inside else dy * sqrt_w2
            v2z_b[j] = (-ez / sep * sqrt_w2 if pos else 0.0) if inside else dz * sqrt_w2
            ux, uy, uz = ex - sx, ey - sy, ez - sz
            u0n = math.sqrt(ux * ux + uy * uy + uz * uz)
            big = (u0n > 0.0) & ~inside
            ux_b[j] = ux / u0n if big else 0.0
            uy_b[j] = uy / u0n if big else 0.0
            uz_b[j] = uz / u0n if big else 0.0
            u0n = 0.0 if inside else u0n
            u0_b[j] = u0n
            arg_b[j] = u0n * sqrt_q_w1
        # --- pass 2 (scalar): a = √q t_i from sinh(√q t_i) = |u0| √(q/w1) ---
        for j in range(m):
            if not in_b[j]:
                arg_b[j] = math.asinh(arg_b[j])
        # --- pass 3 (SIMD): times, cost, snap norms, peaks, jumps ---
        for j in range(m):
            inside = in_b[j]
            sep = sep_b[j]
            u0n = u0_b[j]
            ux, uy, uz = ux_b[j], uy_b[j], uz_b[j]
            v2x, v2y, v2z = v2x_b[j], v2y_b[j], v2z_b[j]
            t_i = 0.0 if inside else arg_b[j] / sqrt_q
            t_f = sep / sqrt_w2 if inside else t_i + r_s / sqrt_w2
            # √q|u0|² coth(a) = |u0| √(w1 + q|u0|²): no 0/0 at u0 = 0
            cost_out = w1 * t_i + u0n * math.sqrt(w1 + q * u0n * u0n) + 2.0 * r_s * sqrt_w2
            cost = 2.0 * sep * sqrt_w2 if inside else cost_out
            # snap norms over the smooth parts (phase 2 has none)
            a = sqrt_q * t_i
            sinh_a = u0n * sqrt_q_w1
            x2 = sinh_a * sinh_a
            # ρ0 = √(w1 + q|u0|²) is the initial relative speed; cosh a = ρ0/√w1
            rho0 = math.sqrt(w1 + q * u0n * u0n)
            cosh_a = rho0 / sqrt_w1
            snap_sq = q * q * sqrt_q * w1 * _half_sinh2_minus(a, sinh_a, cosh_a)
            # q^{3/2}|u0| tanh(a/2) = q √w1 (cosh a − 1), written with no cancellation
            snap_l1 = q * sqrt_w1 * x2 / (cosh_a + 1.0)
            # phase-1 relative velocity is −û·ρ with ρ ∈ [√w1, √(w1+q|u0|²)]; |V − ûρ|² is
            # convex in ρ, so the peak is at an end of that interval
            vx, vy, vz = vb[j, 0], vb[j, 1], vb[j, 2]
            vdotu = vx * ux + vy * uy + vz * uz
            vv = vx * vx + vy * vy + vz * vz
            wx, wy, wz = vx + v2x, vy + v2y, vz + v2z
            peak_speed = math.sqrt(wx * wx + wy * wy + wz * wz)
            phase1 = t_i > 0.0
            sp0 = math.sqrt(max(vv - 2.0 * rho0 * vdotu + rho0 * rho0, 0.0))
            spi = math.sqrt(max(vv - 2.0 * sqrt_w1 * vdotu + w1, 0.0))
            peak_speed = max(peak_speed, sp0, spi) if phase1 else peak_speed
            # acceleration q·u is largest at t = 0, along û; the tilt and the specific thrust
            # grow monotonically with its magnitude, so t = 0 is the worst instant too
            peak_acc = q * u0n
            a_xy = peak_acc * math.sqrt(ux * ux + uy * uy)
            a_z = peak_acc * uz + GRAVITY
            axy_b[j] = a_xy
            azz_b[j] = a_z
            peak_thr = math.sqrt(a_xy * a_xy + a_z * a_z)
            # jumps the tracking controller has to absorb
            fvx, fvy, fvz = fvx_b[j], fvy_b[j], fvz_b[j]
            jx, jy, jz = v2x + ux * sqrt_w1, v2y + uy * sqrt_w1, v2z + uz * sqrt_w1
            jump_i = math.sqrt(jx * jx + jy * jy + jz * jz) if phase1 else 0.0
            bx = (vx - ux * rho0) - fvx if phase1 else wx - fvx
            by = (vy - uy * rho0) - fvy if phase1 else wy - fvy
            bz = (vz - uz * rho0) - fvz if phase1 else wz - fvz
            jump0 = math.sqrt(bx * bx + by * by + bz * bz)
            v0rel = rho0 if phase1 else math.sqrt(v2x ** 2 + v2y ** 2 + v2z ** 2)
            jerk_i = q * sqrt_w1 if phase1 else 0.0
            snap_l2 = math.sqrt(snap_sq)
            flags = FEASIBLE
            flags |= INFEASIBLE_SPEED if peak_speed > vmax else 0
            flags |= INFEASIBLE_ACCEL if peak_acc > amax else 0
            flags |= INFEASIBLE_THRUST if peak_thr > thrmax else 0
            flags |= INFEASIBLE_START_JUMP if jump0 > jumpmax else 0
            flag_b[j] = flags
            fin_b[j] = (
                math.isfinite(t_i) & math.isfinite(t_f) & math.isfinite(cost)
                & math.isfinite(snap_l2) & math.isfinite(snap_l1) & math.isfinite(peak_speed)
                & math.isfinite(peak_acc) & math.isfinite(peak_thr) & math.isfinite(jump0)
                & math.isfinite(jump_i) & math.isfinite(jerk_i) & math.isfinite(v0rel)
            )
            out_b[_C_TI, j] = t_i
            out_b[_C_TF, j] = t_f
            out_b[_C_COST, j] = cost
            out_b[_C_SNAP2, j] = snap_l2
            out_b[_C_SNAP1, j] = snap_l1
            out_b[_C_VMAX, j] = peak_speed
            out_b[_C_AMAX, j] = peak_acc
            out_b[_C_THRUST, j] = peak_thr
            out_b[_C_JUMP0, j] = jump0
            out_b[_C_JUMPI, j] = jump_i
            out_b[_C_JERKI, j] = jerk_i
            out_b[_C_V0REL, j] = v0rel
            out_b[_C_SEP, j] = sep
        # --- pass 4 (scalar): tilt, the rows written out, paths ---
        for j in range(m):
            i = i0 + j
            tilt = math.atan2(axy_b[j], azz_b[j])
            if not (ok_b[j] and fin_b[j] and consts_finite and math.isfinite(tilt)):
                # bad input, or overflow on absurd input: never hand out inf/NaN paths
                blank_row(i, STATUS_INVALID, status, feas, summary, packed, write_paths, t0)
                continue
            row = summary[i]
            for col in range(_NCOL):
                row[col] = out_b[col, j]
            row[_C_TILT] = tilt
            status[i] = STATUS_INSIDE if in_b[j] else STATUS_OK
            feas[i] = flag_b[j] | (INFEASIBLE_TILT if tilt > tiltmax else 0)
            if write_paths:
                lx, ly, lz = leaders[i, 0], leaders[i, 1], leaders[i, 2]
                dock0[0], dock0[1], dock0[2] = lx + ox, ly + oy, lz + oz
                s[0], s[1], s[2] = sx_b[j], sy_b[j], sz_b[j]
                uh[0], uh[1], uh[2] = ux_b[j], uy_b[j], uz_b[j]
                v2[0], v2[1], v2[2] = v2x_b[j], v2y_b[j], v2z_b[j]
                t_i = out_b[_C_TI, j]
                pack_order1(packed[i], t0, t_i, out_b[_C_TF, j], dock0, leader_vels[i], s, uh, c, sqrt_q, s, v2)


def _as_vec3(name: str, value: object) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a 3-vector of finite numbers (m)") from None
    if arr.shape != (3,) or not all(map(math.isfinite, arr.tolist())):
        raise ParameterError(name, value, "a 3-vector of finite numbers")
    return arr


def _follower_rows(name: str, value: object, n: int) -> np.ndarray:
    """A follower state as (1, 3) for all hypotheses, or (N, 3), one per hypothesis."""
    arr = np.asarray(value, dtype=np.float64) if not isinstance(value, str) else None
    if arr is not None and arr.ndim == 2 and arr.shape == (n, 3):
        arr = np.ascontiguousarray(arr)
        if not _all_finite(arr):
            raise ParameterError(name, "array with non-finite entries", "finite numbers")
        return arr
    return _as_vec3(name, value)[None, :]


@njit(cache=True)
def _all_finite(arr: np.ndarray) -> bool:
    """Every entry of a (N, 3) array finite (one compiled pass: a re-plan checks a few
    small arrays, where numpy's per-call overhead would be most of the planner's time)."""
    for i in range(arr.shape[0]):
        for k in range(3):
            if not math.isfinite(arr[i, k]):
                return False
    return True


@njit(cache=True)
def _unit_rows(arr: np.ndarray, out: np.ndarray) -> bool:
    """``out[i] = arr[i] / |arr[i]|``, each row first divided by its largest magnitude so
    tiny or huge vectors normalise without under/overflow; False (``out`` unfinished) if
    a row is zero or non-finite."""
    for i in range(arr.shape[0]):
        x0, x1, x2 = arr[i, 0], arr[i, 1], arr[i, 2]
        if not (math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)):
            return False
        biggest = max(abs(x0), abs(x1), abs(x2))
        if biggest == 0.0:
            return False
        x0, x1, x2 = x0 / biggest, x1 / biggest, x2 / biggest
        norm = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        out[i, 0], out[i, 1], out[i, 2] = x0 / norm, x1 / norm, x2 / norm
    return True


def _as_batch3(name: str, value: object) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "an array of shape (N, 3)") from None
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ParameterError(name, f"array of shape {arr.shape}", "an array of shape (N, 3)")
    return np.ascontiguousarray(arr)


ApproachSpec = str | ArrayLike
"""``"los"``, ``"behind"`` or a direction vector (checked when planning)."""


def _approach(approach: ApproachSpec, n: int) -> tuple[int, np.ndarray]:
    """Approach mode and unit vector(s): (1, 3) shared, or (N, 3) one per hypothesis."""
    if isinstance(approach, str):
        if approach == "los":
            return _APPROACH_LOS, np.zeros((1, 3))
        if approach == "behind":
            return _APPROACH_BEHIND, np.zeros((1, 3))
        raise ParameterError("approach", approach, "'los', 'behind' or a non-zero 3-vector")
    arr = np.asarray(approach, dtype=np.float64)
    if arr.ndim == 2 and arr.shape == (n, 3):
        unit = np.empty((n, 3))
        if not _unit_rows(np.ascontiguousarray(arr), unit):
            raise ParameterError("approach", "array with a zero or non-finite row", "non-zero 3-vectors")
        return _APPROACH_VECTOR, unit
    vec = _as_vec3("approach", approach)
    biggest = float(np.abs(vec).max())
    if biggest == 0.0:
        raise ParameterError("approach", approach, "'los', 'behind' or a non-zero 3-vector")
    vec = vec / biggest  # pre-scaled so tiny or huge vectors normalise without under/overflow
    return _APPROACH_VECTOR, (vec / float(np.linalg.norm(vec)))[None, :]


@dataclass(frozen=True, eq=False)
class InterceptionPlan:
    """Optimal two-phase paths for a batch of N leader hypotheses.

    Times are relative to the plan's start ``t0`` (absolute, s).  Every array has the
    batch axis first.

    Attributes:
        t_i: Phase switch time, s, shape (N,).
        t_f: Docking time, s, (N,).
        cost: Optimal cost J*, (N,).
        snap_l2: ``√∫|snap|² dt`` over the smooth parts, m/s^3.5, (N,).
        snap_l1: ``∫|snap| dt`` over the smooth parts, m/s³, (N,).
        status: 0 ok, 1 inside the safety radius, 2 invalid, int8 (N,).
        feasibility: Bit mask of ``INFEASIBLE_*`` outcomes, 0 when feasible, int8 (N,).
        peak_speed: Peak absolute speed, m/s, (N,).
        peak_accel: Peak acceleration, m/s², (N,).
        peak_tilt: Peak tilt, rad, (N,).
        peak_thrust_accel: Peak specific thrust ``|a + g ẑ|``, m/s², (N,).
        start_speed_jump: ``|ẋ(0⁺) − v_follower|``, m/s, (N,).
        corner_speed_jump: Relative velocity jump at ``t_i``, m/s, (N,).
        corner_jerk_jump: Jerk jump at ``t_i``, m/s³, (N,).
        initial_rel_speed: Relative speed at ``t = 0⁺``, m/s, (N,).
        separation: ``|e0|``, m, (N,).
        packed: The paths, (N, PATH_SIZE) (see `workbench.planning.reference`), or None.
    """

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
    snap_l1 = property(lambda self: self.summary[:, _C_SNAP1])
    peak_speed = property(lambda self: self.summary[:, _C_VMAX])
    peak_accel = property(lambda self: self.summary[:, _C_AMAX])
    peak_tilt = property(lambda self: self.summary[:, _C_TILT])
    peak_thrust_accel = property(lambda self: self.summary[:, _C_THRUST])
    start_speed_jump = property(lambda self: self.summary[:, _C_JUMP0])
    corner_speed_jump = property(lambda self: self.summary[:, _C_JUMPI])
    corner_jerk_jump = property(lambda self: self.summary[:, _C_JERKI])
    initial_rel_speed = property(lambda self: self.summary[:, _C_V0REL])
    separation = property(lambda self: self.summary[:, _C_SEP])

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

    def evaluate(self, t: ArrayLike, *, order: int = 0) -> np.ndarray:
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

    def take(self, index: np.ndarray | int, *, paths: bool = True, missing: bool = False) -> "InterceptionPlan":
        """A plan holding only the hypotheses at ``index``.

        Args:
            index: Hypothesis indices.
            paths: Keep the paths (else ``packed`` is None: the figures alone are much smaller).
            missing: An index below 0 stands for a slot with no plan: status invalid, NaN
                figures, no limit flag, an all-zero path.
        """
        idx = np.atleast_1d(np.asarray(index))
        return InterceptionPlan(
            t0=self.t0,
            summary=take_rows(self.summary, idx, missing=missing, fill=np.nan),
            status=take_rows(self.status, idx, missing=missing, fill=STATUS_INVALID),
            feasibility=take_rows(self.feasibility, idx, missing=missing, fill=FEASIBLE),
            packed=None if self.packed is None or not paths else take_rows(self.packed, idx, missing=missing, fill=0.0),
        )


def take_rows(a: np.ndarray, idx: np.ndarray, *, missing: bool, fill: float) -> np.ndarray:
    """``a[idx]`` (a copy); with ``missing``, rows for indices below 0 hold ``fill`` instead."""
    if not missing:
        return a[idx]
    gone = idx < 0
    if not gone.any():
        return a[idx]
    out = np.empty((idx.shape[0],) + a.shape[1:], dtype=a.dtype)
    out[~gone] = a[idx[~gone]]
    out[gone] = fill
    return out


def validate_weights(*, w1: float, w2: float, r_s: float, q: float) -> tuple[float, float, float, float]:
    """Check the planner's scalar parameters; raise `ParameterError` naming the bad one."""
    return (
        require_positive_finite("w1", w1),
        require_positive_finite("w2", w2),
        require_positive_finite("R_s", r_s),
        require_positive_finite("q", q),
    )


def plan_interception(
    follower: ArrayLike,
    leaders: ArrayLike,
    leader_velocities: ArrayLike,
    *,
    w1: float,
    w2: float,
    r_s: float,
    q: float = 1.0,
    approach: ApproachSpec = "los",
    docking_offset: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    follower_velocity: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    inside: str = "direct",
    limits: FollowerLimits | None = None,
    t0: float = 0.0,
    paths: bool = True,
) -> InterceptionPlan:
    """Plan the optimal two-phase interception path to each of N leader hypotheses.

    Args:
        follower: Follower position now, m, (3,), or one per hypothesis, (N, 3) (batched
            missions plan many runs' candidates in one call).
        leaders: Leader position hypotheses now, m, (N, 3).
        leader_velocities: Leader velocity hypotheses, m/s, (N, 3).
        w1: Time weight of phase 1 (> 0); the relative speed at the switch is √w1, m/s.
        w2: Time weight of phase 2 (> 0); the final relative speed is √w2, m/s.
        r_s: Safety radius R_s, m (> 0).
        q: Position weight of phase 1 (> 0), 1/s²; 1 is the paper's functional.
        approach: ``"los"`` (from the follower towards each hypothesis), ``"behind"``
            (along the leader's velocity) or an explicit direction vector, (3,) or one
            per hypothesis (N, 3).
        docking_offset: Docking point relative to the leader, m, (3,).
        follower_velocity: Follower velocity now, m/s, (3,) or (N, 3) (only for the start
            jump).
        inside: Inside the safety radius, ``"direct"`` flies straight to the docking
            point (status inside); ``"exact"`` backs off to the safety point first, the
            exact optimum of the posed problem.
        limits: Follower limits for the feasibility outcomes (defaults if None).
        t0: Absolute time the plan starts, s.
        paths: Also pack the paths (needed for `InterceptionPlan.evaluate`).

    Raises:
        ParameterError: A scalar parameter or the follower state is out of range.
            Bad hypotheses (non-finite, or ``behind`` for a hovering leader) get status
            invalid instead.
    """
    w1, w2, r_s, q = validate_weights(w1=w1, w2=w2, r_s=r_s, q=q)
    off = _as_vec3("docking_offset", docking_offset)
    lp = _as_batch3("leaders", leaders)
    lv = _as_batch3("leader_velocities", leader_velocities)
    if lp.shape != lv.shape:
        raise ParameterError(
            "leader_velocities", f"array of shape {lv.shape}", f"shape {lp.shape} like leaders"
        )
    f = _follower_rows("follower", follower, lp.shape[0])
    fv = _follower_rows("follower_velocity", follower_velocity, lp.shape[0])
    if f.shape[0] != fv.shape[0]:
        # one follower position but per-hypothesis velocities (or the reverse)
        f = np.ascontiguousarray(np.broadcast_to(f, (lp.shape[0], 3)))
        fv = np.ascontiguousarray(np.broadcast_to(fv, (lp.shape[0], 3)))
    stride = 1 if f.shape[0] == lp.shape[0] and lp.shape[0] > 1 else 0
    if inside not in ("direct", "exact"):
        raise ParameterError("inside", inside, "'direct' or 'exact'")
    mode, vec = _approach(approach, lp.shape[0])
    a_stride = 1 if vec.shape[0] == lp.shape[0] and lp.shape[0] > 1 else 0
    lim = (limits or FollowerLimits()).as_array()
    t0 = require_finite("t0", t0)
    n = lp.shape[0]
    summary = np.empty((n, _NCOL))
    status = np.empty(n, dtype=np.int8)
    feas = np.empty(n, dtype=np.int8)
    packed = np.empty((n, PATH_SIZE)) if paths else np.empty((0, PATH_SIZE))
    _plan_kernel(
        f, fv, stride, lp, lv, w1, w2, r_s, q, mode, vec, a_stride, off, inside == "exact", lim, t0,
        summary, status, feas, packed, paths,
    )
    return InterceptionPlan(
        t0=t0, summary=summary, status=status, feasibility=feas, packed=packed if paths else None
    )
