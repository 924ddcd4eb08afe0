"""Outer-loop LQR, g_kin and the inner attitude loop (docs/model.md#control)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench import GRAVITY
from workbench.control import (
    FREYJA_Q,
    FREYJA_R,
    axis_gains,
    continuous_lqr_gain,
    double_integrator,
    g_kin,
    lqr_gain,
)
from workbench.control.attitude import (
    C_A_ACH,
    C_BIAS,
    C_INIT,
    C_OBS_INIT,
    C_ROLL_D,
    C_T_ACT,
    C_T_CMD,
    N_CTRL,
    attitude_pid,
    force_setpoints,
    g_kin_force,
    motor_thrust,
)
from workbench.control.disturbance import bias_gain, bias_update, record_achieved
from workbench.dynamics import VehicleParams, quat_from_euler, trim_state
from workbench.dynamics.rigid_body import STATE_SIZE, body_z, euler_zyx, rk4_step
from workbench.errors import ParameterError

# docs/model.md#outer-loop-lqr-with-feedforward; also hard-coded in Freyja's lqr_control.cpp
FREYJA_XY_GAINS = (1.118, 1.4995)


# --- LQR ---------------------------------------------------------------------------------


@pytest.mark.parametrize("dt", [0.005, 0.02, 0.05, 0.1])
def test_discrete_closed_loop_is_stable(dt: float) -> None:
    a, b = double_integrator(dt)
    k = lqr_gain(dt)
    eig = np.linalg.eigvals(a - b @ k)
    assert np.max(np.abs(eig)) < 1.0


def test_gain_satisfies_discrete_riccati() -> None:
    dt = 0.02
    a, b = double_integrator(dt)
    k = lqr_gain(dt)
    # K must be the minimiser: rebuild P from K by the Lyapunov recursion and check K again
    acl = a - b @ k
    p = FREYJA_Q + k.T @ FREYJA_R @ k
    for _ in range(20000):
        p = FREYJA_Q + k.T @ FREYJA_R @ k + acl.T @ p @ acl
    k2 = np.linalg.solve(FREYJA_R + b.T @ p @ b, b.T @ p @ a)
    np.testing.assert_allclose(k2, k, rtol=1e-6, atol=1e-9)


def test_spec_gains_are_the_continuous_are() -> None:
    kc = axis_gains(continuous_lqr_gain())
    # Freyja's quoted xy numbers are the continuous-time LQR (MATLAB lqr in Freyja)
    assert kc[0] == pytest.approx(FREYJA_XY_GAINS, abs=1e-3)
    assert kc[1] == pytest.approx(FREYJA_XY_GAINS, abs=1e-3)
    assert kc[2, 0] == pytest.approx(math.sqrt(8 / 0.8), abs=1e-9)
    kd = axis_gains(lqr_gain(0.02))
    # the discrete gain at 50 Hz is a little lower but within 2 %
    assert kd[0] == pytest.approx(FREYJA_XY_GAINS, rel=0.02)
    assert kd[0, 0] < kc[0, 0] - 0.01
    # and tends to the continuous one as the period shrinks
    np.testing.assert_allclose(axis_gains(lqr_gain(1e-4)), kc, rtol=1e-3)


def test_gain_is_per_axis() -> None:
    k = lqr_gain(0.02)
    g = axis_gains(k)
    assert g.shape == (3, 2)
    assert g[0] == pytest.approx(g[1])
    bad = k.copy()
    bad[0, 1] = 0.3
    with pytest.raises(ParameterError):
        axis_gains(bad)


def test_lqr_bad_inputs() -> None:
    with pytest.raises(ParameterError):
        lqr_gain(0.0)
    with pytest.raises(ParameterError):
        lqr_gain(0.02, r=np.zeros((3, 3)))
    with pytest.raises(ParameterError):
        lqr_gain(0.02, q=-np.eye(6))


# --- g_kin -------------------------------------------------------------------------------

P = VehicleParams()
PAR = P.pack()


def test_g_kin_hover() -> None:
    t, roll, pitch, tilt = g_kin(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, PAR)
    assert t == pytest.approx(P.mass * GRAVITY)
    assert roll == pytest.approx(0.0, abs=1e-15) and pitch == pytest.approx(0.0, abs=1e-15)
    assert tilt == 0.0


def test_g_kin_small_acceleration_is_exact() -> None:
    ux, uy, uz = 1.0, -0.5, 0.7
    yaw = 0.4
    t, roll, pitch, _ = g_kin(ux, uy, uz, 0.0, 0.0, 0.0, yaw, PAR)
    f = P.mass * np.array([ux, uy, uz + GRAVITY])
    assert t == pytest.approx(np.linalg.norm(f))
    s = np.zeros(STATE_SIZE)
    s[6:10] = quat_from_euler(roll, pitch, yaw)
    np.testing.assert_allclose(body_z(s), f / np.linalg.norm(f), atol=1e-12)


def test_g_kin_drag_compensation_only_when_enabled() -> None:
    v = (4.0, 0.0, 0.0)
    t_off, _, p_off, _ = g_kin(0.0, 0.0, 0.0, *v, 0.0, PAR)
    comp = VehicleParams(drag_compensation=True)
    t_on, _, p_on, _ = g_kin(0.0, 0.0, 0.0, *v, 0.0, comp.pack())
    assert p_off == 0.0 and t_off == pytest.approx(P.mass * GRAVITY)
    drag = comp.drag_coefficient * 16.0
    assert p_on == pytest.approx(math.atan2(drag, comp.mass * GRAVITY))
    assert t_on == pytest.approx(math.hypot(drag, comp.mass * GRAVITY))


@settings(max_examples=300, deadline=None)
@given(
    ux=st.floats(-60, 60),
    uy=st.floats(-60, 60),
    uz=st.floats(-40, 40),
    yaw=st.floats(-math.pi, math.pi),
)
def test_g_kin_respects_limits(ux: float, uy: float, uz: float, yaw: float) -> None:
    t, roll, pitch, tilt = g_kin(ux, uy, uz, 0.0, 0.0, 0.0, yaw, PAR)
    assert 0.0 < t <= P.thrust_max * (1 + 1e-12)
    assert tilt <= P.max_tilt + 1e-12
    s = np.zeros(STATE_SIZE)
    s[6:10] = quat_from_euler(roll, pitch, yaw)
    b = np.array(body_z(s))
    assert math.atan2(math.hypot(b[0], b[1]), b[2]) == pytest.approx(tilt, abs=1e-9)
    # the horizontal direction of the command is preserved by the clamp
    h = math.hypot(ux, uy)
    if h > 1e-6 and tilt > 1e-6:
        np.testing.assert_allclose(b[:2] / np.linalg.norm(b[:2]), [ux / h, uy / h], atol=1e-9)


def test_g_kin_vertical_priority_at_thrust_limit() -> None:
    # a large climb plus a large sideways demand: altitude keeps the thrust
    t, _, _, tilt = g_kin(30.0, 0.0, 9.0, 0.0, 0.0, 0.0, 0.0, PAR)
    assert t == pytest.approx(P.thrust_max)
    fz = t * math.cos(tilt)
    assert fz == pytest.approx(P.mass * (9.0 + GRAVITY))
    # asking for more than g downwards still gives positive thrust, upright
    t2, r2, p2, tilt2 = g_kin(0.0, 0.0, -30.0, 0.0, 0.0, 0.0, 0.0, PAR)
    assert t2 > 0 and tilt2 == 0.0 and r2 == 0.0 and p2 == 0.0


# --- inner loop ----------------------------------------------------------------------------


def _roll_step(params: VehicleParams, step: float, n: int, dt: float = 0.002) -> np.ndarray:
    par = params.pack()
    s = trim_state(params, [0.0, 0.0, 0.0])
    c = np.zeros(N_CTRL)
    c[C_INIT] = 1.0  # at rest before the step: filter state 0 = previous error
    c[C_T_CMD] = c[C_T_ACT] = params.mass * GRAVITY
    c[C_ROLL_D] = step
    out = np.empty(n)
    for i in range(n):
        tx, ty, tz = attitude_pid(c, s, par, dt)
        rk4_step(s, motor_thrust(c, par, dt), tx, ty, tz, par, dt)
        out[i] = euler_zyx(s)[0]
    return out


def _linear_roll_step(params: VehicleParams, t: np.ndarray) -> np.ndarray:
    # J s² φ = C(s)(φ_d − φ), C = Kp + Ki/s + Kd N s/(s+N)
    kp, ki, kd, n = params.att_kp, params.att_ki, params.att_kd, params.att_filter_n
    j = params.inertia[0]
    num = np.polyadd(np.polyadd(kp * np.array([1, n, 0]), ki * np.array([1, n])), [kd * n, 0, 0])
    den = np.polyadd(j * np.array([1, n, 0, 0, 0]), num)
    _, y = scipy.signal.step((num, den), T=t)
    return y


def test_attitude_step_settles_without_steady_state_error() -> None:
    dt, n = 0.002, 5000
    step = math.radians(5.0)
    y = _roll_step(P, step, n, dt) / step
    t = dt * np.arange(1, n + 1)
    yl = _linear_roll_step(P, t)
    # matches the continuous PID closed loop up to discretisation of the D filter
    assert np.max(np.abs(y - yl)) < 0.05
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    assert t[outside[-1]] < 1.5  # 2 % settling time
    assert abs(y[-1] - 1.0) < 2e-3  # integral action removes the error
    assert np.max(y) < 1.1


def test_attitude_step_linear_in_small_steps() -> None:
    a = _roll_step(P, math.radians(1.0), 1000)
    b = _roll_step(P, math.radians(2.0), 1000)
    np.testing.assert_allclose(b, 2 * a, rtol=0, atol=2e-3 * math.radians(2.0))


def test_yaw_rate_is_damped() -> None:
    par = PAR
    s = trim_state(P, [0, 0, 0])
    s[12] = 2.0
    c = np.zeros(N_CTRL)
    c[C_T_CMD] = c[C_T_ACT] = P.mass * GRAVITY
    for _ in range(1000):  # 2 s ≫ J/K_yaw = 0.06 s
        tx, ty, tz = attitude_pid(c, s, par, 0.002)
        rk4_step(s, motor_thrust(c, par, 0.002), tx, ty, tz, par, 0.002)
    assert abs(s[12]) < 1e-6


def test_motor_lag_first_order() -> None:
    tau = 0.05
    par = VehicleParams(motor_tau=tau).pack()
    c = np.zeros(N_CTRL)
    c[C_T_CMD] = 10.0
    for _ in range(25):  # 0.05 s = one time constant
        motor_thrust(c, par, 0.002)
    assert c[C_T_ACT] == pytest.approx(10.0 * (1 - math.exp(-1.0)), rel=1e-12)
    c2 = np.zeros(N_CTRL)
    c2[C_T_CMD] = 10.0
    assert motor_thrust(c2, PAR, 0.002) == 10.0  # no lag by default


# --- disturbance observer ------------------------------------------------------------------


def test_bias_observer_error_decays_with_its_time_constant() -> None:
    # an ideal double integrator with a constant disturbance and random commands: the
    # estimation error must shrink by exactly (1 − α) per control step, whatever u does
    rng = np.random.default_rng(2)
    tau, period = 0.4, 0.02
    par = VehicleParams(bias_tau=tau).pack()
    alpha = bias_gain(period, tau)
    assert alpha == pytest.approx(1.0 - math.exp(-period / tau))
    d = np.array([-1.3, 0.4, 0.25])
    v = np.array([2.0, -1.0, 0.0])
    c = np.zeros(N_CTRL)
    errs = []
    for k in range(80):
        bias_update(c, v[0], v[1], v[2], par, period)
        if k >= 1:
            errs.append(np.linalg.norm(c[C_BIAS : C_BIAS + 3] - d))
        else:
            assert c[C_OBS_INIT] == 1.0 and np.all(c[C_BIAS : C_BIAS + 3] == 0.0)
        a = rng.normal(scale=3.0, size=3)
        c[C_A_ACH : C_A_ACH + 3] = a
        v = v + period * (a + d)
    ratio = np.array(errs[1:]) / np.array(errs[:-1])
    np.testing.assert_allclose(ratio, 1.0 - alpha, rtol=1e-9)
    # n updates (the first at the second control step) leave (1 − α)^n = e^(−nT/τ) of the
    # initial error: after 3τ, e^-3
    n3 = int(round(3 * tau / period))
    assert errs[n3 - 1] == pytest.approx(np.linalg.norm(d) * math.exp(-3.0), rel=1e-9)


def test_bias_observer_off_and_clamped() -> None:
    period = 0.02
    c = np.zeros(N_CTRL)
    off = VehicleParams(bias_tau=0.0).pack()
    bias_update(c, 1.0, 2.0, 3.0, off, period)
    bias_update(c, 9.0, 9.0, 9.0, off, period)
    assert np.all(c == 0.0)  # off: no state touched at all
    p = VehicleParams(bias_tau=0.01)  # nearly dead-beat, so one huge jump hits the bound
    par = p.pack()
    bias_update(c, 0.0, 0.0, 0.0, par, period)
    bias_update(c, 1e3, 0.0, -1e3, par, period)
    assert np.linalg.norm(c[C_BIAS : C_BIAS + 3]) == pytest.approx(p.thrust_max / p.mass)
    bias_update(c, np.nan, 0.0, 0.0, par, period)
    assert np.all(c[C_BIAS : C_BIAS + 3] == 0.0)  # a NaN sample does not poison d̂


def test_achieved_acceleration_is_the_clamped_command() -> None:
    c = np.zeros(N_CTRL)
    # within the limits the achieved acceleration is the command itself
    f = g_kin_force(1.0, -0.5, 0.7, 0.0, 0.0, 0.0, PAR)
    record_achieved(c, *f, 0.0, 0.0, 0.0, PAR)
    np.testing.assert_allclose(c[C_A_ACH : C_A_ACH + 3], [1.0, -0.5, 0.7], atol=1e-12)
    # beyond the tilt limit it is what the clamped thrust vector gives, horizontally g·tan
    f = g_kin_force(30.0, 0.0, 0.0, 0.0, 0.0, 0.0, PAR)
    record_achieved(c, *f, 0.0, 0.0, 0.0, PAR)
    np.testing.assert_allclose(
        c[C_A_ACH : C_A_ACH + 3], [GRAVITY * math.tan(P.max_tilt), 0.0, 0.0], atol=1e-9
    )
    # a drag-compensating vehicle's feed-forward is its own model, not part of the command
    comp = VehicleParams(drag_compensation=True).pack()
    f = g_kin_force(0.5, 0.0, 0.0, 4.0, 0.0, 0.0, comp)
    record_achieved(c, *f, 4.0, 0.0, 0.0, comp)
    np.testing.assert_allclose(c[C_A_ACH : C_A_ACH + 3], [0.5, 0.0, 0.0], atol=1e-12)
    # and g_kin is g_kin_force followed by force_setpoints
    assert g_kin(2.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.3, PAR) == pytest.approx(
        force_setpoints(*g_kin_force(2.0, 1.0, -1.0, 0.0, 0.0, 0.0, PAR), 0.3)
    )


def test_memoised_gain_is_the_fresh_solve_and_cannot_be_corrupted() -> None:
    import scipy.linalg

    from workbench.control.lqr import FREYJA_Q, FREYJA_R, double_integrator

    q = np.diag([2.0, 1.0, 4.0, 0.1, 0.2, 0.3])
    k = lqr_gain(0.01, q=q, r=FREYJA_R)
    a, b = double_integrator(0.01)
    p = scipy.linalg.solve_discrete_are(a, b, q, FREYJA_R)
    np.testing.assert_array_equal(k, np.linalg.solve(FREYJA_R + b.T @ p @ b, b.T @ p @ a))
    k[:] = 0.0  # the caller's copy only
    np.testing.assert_array_equal(lqr_gain(0.01, q=q, r=FREYJA_R), np.linalg.solve(FREYJA_R + b.T @ p @ b, b.T @ p @ a))
    assert not np.array_equal(lqr_gain(0.01, q=FREYJA_Q), lqr_gain(0.01, q=q))  # keyed on the weights
