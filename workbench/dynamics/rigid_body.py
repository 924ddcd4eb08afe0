"""6-DOF multirotor rigid body (SPEC §6): fixed-step RK4 in numba, batched on a leading axis.

State row (float64, length `STATE_SIZE` = 13), world frame ENU, z up:

========= ======= =============================================
slice     name    meaning
========= ======= =============================================
0:3       p       position, m
3:6       v       velocity, m/s
6:10      q       attitude quaternion (w, x, y, z), body → world
10:13     omega   body angular rates (p, q, r), rad/s
========= ======= =============================================

Forces: thrust ``T`` along body +z, gravity ``-g ẑ``, body drag ``-k_d |v| v`` (world
frame, no wind).  Torques come from the inner loop (`workbench.control.attitude`) and
are held constant over one step (zero-order hold at the physics rate).  The quaternion
is renormalised after every step so long runs stay on the unit sphere.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from workbench import GRAVITY
from workbench.dynamics.vehicle import (
    P_JX,
    P_JY,
    P_JZ,
    P_KDRAG,
    P_MASS,
    VehicleParams,
)

STATE_SIZE = 13
S_P = slice(0, 3)
S_V = slice(3, 6)
S_Q = slice(6, 10)
S_W = slice(10, 13)
I_P, I_V, I_Q, I_W = 0, 3, 6, 10

_G = GRAVITY


@njit(cache=True, inline="always")
def body_z(s: np.ndarray) -> tuple[float, float, float]:
    """World-frame body z axis (thrust direction) of state row ``s``; unit if ``q`` is unit."""
    w, x, y, z = s[6], s[7], s[8], s[9]
    return 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, inline="always")
def euler_zyx(s: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of state row ``s``, ZYX convention: ``R = Rz(ψ) Ry(θ) Rx(φ)``."""
    w, x, y, z = s[6], s[7], s[8], s[9]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sp = 2.0 * (w * y - z * x)
    if sp > 1.0:
        sp = 1.0
    elif sp < -1.0:
        sp = -1.0
    pitch = math.asin(sp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@njit(cache=True, inline="always")
def tilt_angle(s: np.ndarray) -> float:
    """Angle between the body z axis and world z, rad."""
    bz = 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8])
    if bz > 1.0:
        bz = 1.0
    elif bz < -1.0:
        bz = -1.0
    return math.acos(bz)


@njit(cache=True, inline="always")
def true_acceleration(
    s: np.ndarray, thrust: float, par: np.ndarray
) -> tuple[float, float, float]:
    """Acceleration of the body from its state and applied thrust, m/s² (world frame).

    ``a = T/m · body_z − k_d |v| v / m − g ẑ``: a function of the state, so logging it
    needs no differentiation of positions.

    Args:
        s: State row, shape (13,).
        thrust: Applied thrust, N.
        par: Packed vehicle parameters (`VehicleParams.pack`).
    """
    m = par[P_MASS]
    kd = par[P_KDRAG]
    bx, by, bz = body_z(s)
    vx, vy, vz = s[3], s[4], s[5]
    sp = math.sqrt(vx * vx + vy * vy + vz * vz)
    tm = thrust / m
    dm = kd * sp / m
    return tm * bx - dm * vx, tm * by - dm * vy, tm * bz - dm * vz - _G


@njit(cache=True, inline="always")
def derivative(
    s: np.ndarray,
    thrust: float,
    tx: float,
    ty: float,
    tz: float,
    par: np.ndarray,
    out: np.ndarray,
) -> None:
    """Time derivative of state row ``s`` into ``out`` (13,).

    Args:
        s: State row (13,).
        thrust: Thrust along body z, N.
        tx, ty, tz: Body torques, N·m.
        par: Packed vehicle parameters.
        out: Output (13,).
    """
    ax, ay, az = true_acceleration(s, thrust, par)
    out[0] = s[3]
    out[1] = s[4]
    out[2] = s[5]
    out[3] = ax
    out[4] = ay
    out[5] = az
    w, x, y, z = s[6], s[7], s[8], s[9]
    p, q, r = s[10], s[11], s[12]
    # q_dot = ½ q ⊗ (0, ω_body)
    out[6] = -0.5 * (x * p + y * q + z * r)
    out[7] = 0.5 * (w * p + y * r - z * q)
    out[8] = 0.5 * (w * q + z * p - x * r)
    out[9] = 0.5 * (w * r + x * q - y * p)
    jx, jy, jz = par[P_JX], par[P_JY], par[P_JZ]
    # Euler's equations, diagonal inertia: J ω̇ = τ − ω × Jω
    out[10] = (tx - (jz - jy) * q * r) / jx
    out[11] = (ty - (jx - jz) * r * p) / jy
    out[12] = (tz - (jy - jx) * p * q) / jz


@njit(cache=True)
def rk4_step(
    s: np.ndarray,
    thrust: float,
    tx: float,
    ty: float,
    tz: float,
    par: np.ndarray,
    dt: float,
    work: np.ndarray,
) -> None:
    """Advance state row ``s`` in place by one RK4 step of ``dt`` s, inputs held.

    Args:
        s: State row (13,), overwritten.
        thrust: Thrust, N.
        tx, ty, tz: Body torques, N·m.
        par: Packed vehicle parameters.
        dt: Step, s.
        work: Scratch, shape (5, 13) — passed in so a kernel never allocates per step.
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    n = STATE_SIZE
    derivative(s, thrust, tx, ty, tz, par, k1)
    h = 0.5 * dt
    for i in range(n):
        tmp[i] = s[i] + h * k1[i]
    derivative(tmp, thrust, tx, ty, tz, par, k2)
    for i in range(n):
        tmp[i] = s[i] + h * k2[i]
    derivative(tmp, thrust, tx, ty, tz, par, k3)
    for i in range(n):
        tmp[i] = s[i] + dt * k3[i]
    derivative(tmp, thrust, tx, ty, tz, par, k4)
    c = dt / 6.0
    for i in range(n):
        s[i] += c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    qn = math.sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9])
    if qn > 0.0:
        inv = 1.0 / qn
        for i in range(6, 10):
            s[i] *= inv


@njit(cache=True, parallel=True)
def integrate_open_loop(
    states: np.ndarray,
    thrust: np.ndarray,
    torque: np.ndarray,
    params: np.ndarray,
    dt: float,
    n_steps: int,
) -> None:
    """Integrate a batch of bodies with constant inputs (no controller), in place.

    Args:
        states: (R, 13) state rows, overwritten.
        thrust: (R,) thrust per body, N.
        torque: (R, 3) body torque per body, N·m.
        params: (R, N_PARAMS) packed vehicle parameters.
        dt: Step, s.
        n_steps: Number of RK4 steps.
    """
    n_runs = states.shape[0]
    for r in prange(n_runs):
        work = np.empty((5, STATE_SIZE))
        s = states[r]
        for _ in range(n_steps):
            rk4_step(s, thrust[r], torque[r, 0], torque[r, 1], torque[r, 2], params[r], dt, work)


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of ZYX Euler angles (rad), ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def trim_attitude(
    params: VehicleParams, velocity: np.ndarray, *, yaw: float = 0.0
) -> tuple[np.ndarray, float]:
    """Attitude and thrust that hold constant velocity against gravity and drag.

    Args:
        params: The vehicle.
        velocity: World velocity, m/s, shape (3,).
        yaw: Heading, rad.

    Returns:
        ``(quaternion (4,), thrust N)``.  Not clamped to the vehicle's limits.
    """
    v = np.asarray(velocity, dtype=np.float64).reshape(3)
    f = params.drag_coefficient * np.linalg.norm(v) * v
    f[2] += params.mass * GRAVITY
    thrust = float(np.linalg.norm(f))
    b = f / thrust
    c, s = math.cos(yaw), math.sin(yaw)
    bx = c * b[0] + s * b[1]
    by = -s * b[0] + c * b[1]
    roll = math.atan2(-by, math.hypot(bx, b[2]))
    pitch = math.atan2(bx, b[2])
    return quat_from_euler(roll, pitch, yaw), thrust


def trim_state(
    params: VehicleParams,
    position: np.ndarray,
    velocity: np.ndarray | None = None,
    *,
    yaw: float = 0.0,
) -> np.ndarray:
    """A state row flying at constant velocity in equilibrium (hover when velocity is 0).

    Args:
        params: The vehicle (its drag sets the trim tilt).
        position: Position, m, shape (3,).
        velocity: Velocity, m/s, shape (3,) (default 0).
        yaw: Heading, rad.

    Returns:
        State row, shape (13,), zero body rates.
    """
    s = np.zeros(STATE_SIZE)
    s[S_P] = np.asarray(position, dtype=np.float64).reshape(3)
    v = np.zeros(3) if velocity is None else np.asarray(velocity, dtype=np.float64).reshape(3)
    s[S_V] = v
    s[S_Q], _ = trim_attitude(params, v, yaw=yaw)
    return s
