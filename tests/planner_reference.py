"""The order-1 planner written row by row: the reference the blocked kernel is checked against.

`workbench.planning.interception` plans a block of rows per pass (SIMD arithmetic passes,
scalar passes for asinh and atan2).  This is the plain loop it was derived from, kept
here only to check, bit for bit, that the restructuring changed no result.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workbench import GRAVITY
from workbench.planning.interception import (
    _APPROACH_BEHIND,
    _APPROACH_LOS,
    _C_AMAX,
    _C_COST,
    _C_JERKI,
    _C_JUMP0,
    _C_JUMPI,
    _C_SEP,
    _C_SNAP1,
    _C_SNAP2,
    _C_TF,
    _C_THRUST,
    _C_TI,
    _C_TILT,
    _C_V0REL,
    _C_VMAX,
    _NCOL,
    FEASIBLE,
    INFEASIBLE_ACCEL,
    INFEASIBLE_SPEED,
    INFEASIBLE_START_JUMP,
    INFEASIBLE_THRUST,
    INFEASIBLE_TILT,
    STATUS_INSIDE,
    STATUS_INVALID,
    STATUS_OK,
    _half_sinh2_minus,
    blank_row,
)
from workbench.planning.reference import pack_order1


@njit(error_model="numpy")
def plan_rows_reference(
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
    n = leaders.shape[0]
    sqrt_q = math.sqrt(q)
    sqrt_w1 = math.sqrt(w1)
    sqrt_w2 = math.sqrt(w2)
    c = math.sqrt(w1 / q)
    sqrt_q_w1 = math.sqrt(q / w1)
    vmax, amax, tiltmax, thrmax, jumpmax = limits[0], limits[1], limits[2], limits[3], limits[4]
    e0 = np.empty(3)
    d = np.empty(3)
    s = np.empty(3)
    uh = np.empty(3)
    p2 = np.empty(3)
    v2 = np.empty(3)
    dock0 = np.empty(3)
    for i in range(n):
        ok_input = True
        fi = i * follower_stride  # 0: one follower for all hypotheses; 1: one per hypothesis
        for k in range(3):
            dk = leaders[i, k] + offset[k]
            e0[k] = follower[fi, k] - dk
            if not (math.isfinite(leaders[i, k]) and math.isfinite(leader_vels[i, k])):
                ok_input = False
        sep = math.sqrt(e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2])
        # approach direction d̂: the direction the follower moves relative to the leader
        if approach_mode == _APPROACH_LOS:
            if sep > 0.0:
                for k in range(3):
                    d[k] = -e0[k] / sep
            else:
                d[0] = 0.0
                d[1] = 0.0
                d[2] = 0.0
        elif approach_mode == _APPROACH_BEHIND:
            vn = math.sqrt(leader_vels[i, 0] ** 2 + leader_vels[i, 1] ** 2 + leader_vels[i, 2] ** 2)
            if vn > 1e-9:
                for k in range(3):
                    d[k] = leader_vels[i, k] / vn
            else:
                ok_input = False  # "behind" is undefined for a hovering leader
        else:
            ai = i * approach_stride
            for k in range(3):
                d[k] = approach_vec[ai, k]
        if not ok_input or not math.isfinite(sep):
            blank_row(i, STATUS_INVALID, status, feas, summary, packed, write_paths, t0)
            continue
        inside = sep <= r_s and not exact_inside
        # a zero separation has no approach direction; it needs none (t_f = 0)
        if approach_mode == _APPROACH_LOS and sep == 0.0:
            inside = True
        if inside:
            t_i = 0.0
            u0n = 0.0
            t_f = sep / sqrt_w2
            cost = 2.0 * sep * sqrt_w2
            for k in range(3):
                s[k] = e0[k]
                uh[k] = 0.0
                p2[k] = e0[k]
                v2[k] = -e0[k] / sep * sqrt_w2 if sep > 0.0 else 0.0
            status[i] = STATUS_INSIDE
        else:
            for k in range(3):
                s[k] = -r_s * d[k]
                p2[k] = s[k]
                v2[k] = d[k] * sqrt_w2
            u0n = 0.0
            for k in range(3):
                uk = e0[k] - s[k]
                uh[k] = uk
                u0n += uk * uk
            u0n = math.sqrt(u0n)
            if u0n > 0.0:
                for k in range(3):
                    uh[k] /= u0n
            else:
                for k in range(3):
                    uh[k] = 0.0
            a = math.asinh(u0n * sqrt_q_w1)  # sinh(√q t_i) = |u0| √(q/w1)
            t_i = a / sqrt_q
            t_f = t_i + r_s / sqrt_w2
            # √q|u0|² coth(a) = |u0| √(w1 + q|u0|²): no 0/0 at u0 = 0
            cost = w1 * t_i + u0n * math.sqrt(w1 + q * u0n * u0n) + 2.0 * r_s * sqrt_w2
            status[i] = STATUS_OK
        # --- snap norms over the smooth parts (phase 2 has none) ---
        a = sqrt_q * t_i
        sinh_a = u0n * sqrt_q_w1
        x2 = sinh_a * sinh_a
        # ρ0 = √(w1 + q|u0|²) is the initial relative speed; cosh a = ρ0/√w1
        rho0 = math.sqrt(w1 + q * u0n * u0n)
        cosh_a = rho0 / sqrt_w1
        snap_sq = q * q * sqrt_q * w1 * _half_sinh2_minus(a, sinh_a, cosh_a)
        snap_l2 = math.sqrt(snap_sq)
        # q^{3/2}|u0| tanh(a/2) = q √w1 (cosh a − 1), written with no cancellation
        snap_l1 = q * sqrt_w1 * x2 / (cosh_a + 1.0)
        # --- feasibility, closed form ---
        # phase-1 relative velocity is −û·ρ with ρ ∈ [√w1, √(w1+q|u0|²)]; |V − ûρ|² is
        # convex in ρ, so the peak is at an end of that interval
        vdotu = 0.0
        vv = 0.0
        vv2 = 0.0
        for k in range(3):
            vdotu += leader_vels[i, k] * uh[k]
            vv += leader_vels[i, k] * leader_vels[i, k]
            vk = leader_vels[i, k] + v2[k]
            vv2 += vk * vk
        peak_speed = math.sqrt(vv2)
        if t_i > 0.0:
            sp0 = math.sqrt(max(vv - 2.0 * rho0 * vdotu + rho0 * rho0, 0.0))
            spi = math.sqrt(max(vv - 2.0 * sqrt_w1 * vdotu + w1, 0.0))
            peak_speed = max(peak_speed, sp0, spi)
        # acceleration q·u is largest at t = 0, along û; the tilt and the specific thrust
        # grow monotonically with its magnitude, so t = 0 is the worst instant too
        peak_acc = q * u0n
        a_xy = peak_acc * math.sqrt(uh[0] * uh[0] + uh[1] * uh[1])
        a_z = peak_acc * uh[2] + GRAVITY
        peak_tilt = math.atan2(a_xy, a_z)
        peak_thr = math.sqrt(a_xy * a_xy + a_z * a_z)
        flags = FEASIBLE
        if peak_speed > vmax:
            flags |= INFEASIBLE_SPEED
        if peak_acc > amax:
            flags |= INFEASIBLE_ACCEL
        if peak_tilt > tiltmax:
            flags |= INFEASIBLE_TILT
        if peak_thr > thrmax:
            flags |= INFEASIBLE_THRUST
        # --- jumps the tracking controller has to absorb ---
        j0 = 0.0
        ji = 0.0
        for k in range(3):
            if t_i > 0.0:
                vstart = leader_vels[i, k] - uh[k] * rho0
                jk = v2[k] + uh[k] * sqrt_w1
                ji += jk * jk
            else:
                vstart = leader_vels[i, k] + v2[k]
            dv = vstart - follower_vel[fi, k]
            j0 += dv * dv
        if math.sqrt(j0) > jumpmax:
            flags |= INFEASIBLE_START_JUMP
        v0rel = rho0 if t_i > 0.0 else math.sqrt(v2[0] ** 2 + v2[1] ** 2 + v2[2] ** 2)
        summary[i, _C_TI] = t_i
        summary[i, _C_TF] = t_f
        summary[i, _C_COST] = cost
        summary[i, _C_SNAP2] = snap_l2
        summary[i, _C_SNAP1] = snap_l1
        summary[i, _C_VMAX] = peak_speed
        summary[i, _C_AMAX] = peak_acc
        summary[i, _C_TILT] = peak_tilt
        summary[i, _C_THRUST] = peak_thr
        summary[i, _C_JUMP0] = math.sqrt(j0)
        summary[i, _C_JUMPI] = math.sqrt(ji)
        summary[i, _C_JERKI] = q * sqrt_w1 if t_i > 0.0 else 0.0
        summary[i, _C_V0REL] = v0rel
        summary[i, _C_SEP] = sep
        finite = math.isfinite(c) and math.isfinite(sqrt_q)
        for col in range(_NCOL):
            if not math.isfinite(summary[i, col]):
                finite = False
        if not finite:
            # overflow on absurd inputs: never hand out inf/NaN paths
            blank_row(i, STATUS_INVALID, status, feas, summary, packed, write_paths, t0)
            continue
        feas[i] = flags
        if write_paths:
            for k in range(3):
                dock0[k] = leaders[i, k] + offset[k]
            pack_order1(packed[i], t0, t_i, t_f, dock0, leader_vels[i], s, uh, c, sqrt_q, p2, v2)
