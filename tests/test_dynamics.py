"""Vehicle parameters and the 6-DOF rigid body (docs/model.md#vehicle)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from workbench import GRAVITY
from workbench.dynamics import (
    VehicleParams,
    integrate_open_loop,
    quat_from_euler,
    trim_attitude,
    trim_state,
)
from workbench.dynamics import vehicle as vp
from workbench.dynamics.rigid_body import (
    STATE_SIZE,
    derivative,
    euler_zyx,
    rk4_step,
    rk4_step_reference,
)
from workbench.errors import ParameterError


def _batch(params: VehicleParams, states: np.ndarray) -> np.ndarray:
    return np.tile(params.pack(), (states.shape[0], 1))


def test_defaults_match_spec() -> None:
    p = VehicleParams()
    assert p.mass == 0.85
    # solid sphere, r = 0.2 m: 2/5 m r²
    assert p.inertia == pytest.approx((0.4 * 0.85 * 0.04,) * 3)
    assert p.thrust_max == pytest.approx(2 * 0.85 * GRAVITY)
    assert p.max_tilt == pytest.approx(math.radians(35))
    assert not p.drag_compensation
    packed = p.pack()
    assert packed.shape == (vp.N_PARAMS,) and packed.dtype == np.float64
    assert packed[vp.P_MASS] == p.mass
    assert packed[vp.P_TMAX] == pytest.approx(p.thrust_max)
    assert packed[vp.P_ATT_KD] == p.att_kd
    assert packed[vp.P_DRAG_MODEL] == 0.0
    # a perfect drag model feeds the vehicle's own k_d forward; an explicit belief overrides it
    assert VehicleParams(drag_compensation=True, drag_coefficient=0.3).pack()[vp.P_DRAG_MODEL] == 0.3
    assert VehicleParams(drag_coefficient=0.3, drag_model=0.05).pack()[vp.P_DRAG_MODEL] == 0.05
    with pytest.raises(ParameterError, match="drag_model"):
        VehicleParams(drag_model=-1.0)
    # the follower has no drag model but estimates its disturbance by default (0.5 s); 0 = off
    assert p.bias_tau == vp.DEFAULT_BIAS_TAU == 0.5
    assert packed[vp.P_BIAS_TAU] == 0.5
    assert VehicleParams(bias_tau=0).pack()[vp.P_BIAS_TAU] == 0.0


@pytest.mark.parametrize(
    "field, value",
    [
        ("mass", 0.0),
        ("mass", -1.0),
        ("mass", float("nan")),
        ("mass", float("inf")),
        ("drag_coefficient", -0.1),
        ("thrust_to_weight", 0.9),
        ("max_tilt", 0.0),
        ("max_tilt", math.pi / 2),
        ("att_kp", 0.0),
        ("att_filter_n", float("nan")),
        ("motor_tau", -0.01),
        ("bias_tau", -0.1),
        ("bias_tau", float("nan")),
        ("inertia", (0.01, 0.0, 0.01)),
        ("inertia", (0.01, 0.01)),
        ("mass", "heavy"),
    ],
)
def test_bad_params_raise_typed_error(field: str, value: Any) -> None:
    with pytest.raises(ParameterError) as info:
        VehicleParams(**{field: value})
    assert info.value.name.startswith(field)
    assert info.value.allowed


def test_zero_drag_and_zero_lag_allowed() -> None:
    p = VehicleParams(drag_coefficient=0, motor_tau=0)
    assert p.drag_coefficient == 0.0 and p.terminal_speed() == math.inf


def test_free_fall_matches_parabola() -> None:
    p = VehicleParams(drag_coefficient=0.0)
    s0 = trim_state(p, [1.0, 2.0, 100.0], [0.5, -0.25, 3.0])
    states = s0[None].copy()
    dt, n = 0.002, 2500  # 5 s
    integrate_open_loop(states, np.zeros(1), np.zeros((1, 3)), _batch(p, states), dt, n)
    t = dt * n
    expect_p = s0[0:3] + s0[3:6] * t - 0.5 * GRAVITY * t * t * np.array([0, 0, 1.0])
    expect_v = s0[3:6] - GRAVITY * t * np.array([0, 0, 1.0])
    # RK4 is exact on a quadratic: only rounding remains
    np.testing.assert_allclose(states[0, 0:3], expect_p, rtol=0, atol=1e-9)
    np.testing.assert_allclose(states[0, 3:6], expect_v, rtol=0, atol=1e-9)


@pytest.mark.parametrize("tilt_deg", [10.0, 20.0, 35.0])
def test_level_flight_reaches_drag_terminal_speed(tilt_deg: float) -> None:
    p = VehicleParams()
    th = math.radians(tilt_deg)
    s = np.zeros((1, STATE_SIZE))
    s[0, 2] = 10.0
    s[0, 6:10] = quat_from_euler(0.0, th, 0.0)  # pitch forward: thrust tips towards +x
    thrust = np.array([p.mass * GRAVITY / math.cos(th)])  # vertical part holds altitude
    integrate_open_loop(s, thrust, np.zeros((1, 3)), _batch(p, s), 0.002, 15000)  # 30 s
    v_t = math.sqrt(p.mass * GRAVITY * math.tan(th) / p.drag_coefficient)
    assert v_t == pytest.approx(p.terminal_speed(th))
    assert s[0, 3] == pytest.approx(v_t, rel=0.02)
    assert abs(s[0, 4]) < 1e-9 and abs(s[0, 5]) < 1e-9
    assert abs(s[0, 2] - 10.0) < 1e-6


def test_trim_state_is_an_equilibrium() -> None:
    p = VehicleParams()
    s0 = trim_state(p, [0, 0, 5], [3.0, -2.0, 0.5])
    _, thrust = trim_attitude(p, s0[3:6])
    d = np.empty(STATE_SIZE)
    derivative(s0, thrust, 0.0, 0.0, 0.0, p.pack(), d)
    np.testing.assert_allclose(d[3:6], 0.0, atol=1e-12)


def test_fast_rk4_equals_reference_rk4() -> None:
    rng = np.random.default_rng(7)
    p = VehicleParams(inertia=(0.01, 0.02, 0.03))
    par = p.pack()
    for _ in range(5):
        s = np.concatenate([rng.normal(size=6), rng.normal(size=4), 3 * rng.normal(size=3)])
        s[6:10] /= np.linalg.norm(s[6:10])
        a, b = s.copy(), s.copy()
        tq = rng.normal(scale=0.05, size=3)
        for _ in range(200):
            rk4_step(a, 9.0, tq[0], tq[1], tq[2], par, 0.002)
            rk4_step_reference(b, 9.0, tq[0], tq[1], tq[2], par, 0.002)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_quaternion_stays_unit_in_aggressive_spin() -> None:
    p = VehicleParams(inertia=(0.01, 0.02, 0.03))  # asymmetric: tumbling, not a clean spin
    s = np.zeros((2, STATE_SIZE))
    s[:, 6] = 1.0
    s[:, 10:13] = [20.0, -15.0, 10.0]
    torque = np.array([[0.02, -0.01, 0.015], [-0.03, 0.02, 0.0]])
    integrate_open_loop(s, np.full(2, 5.0), torque, _batch(p, s), 0.002, 100_000)
    assert np.all(np.isfinite(s))
    np.testing.assert_allclose(np.linalg.norm(s[:, 6:10], axis=1), 1.0, rtol=0, atol=1e-12)


def test_rotational_energy_conserved_torque_free() -> None:
    # Euler's equations with no torque conserve kinetic energy and |J ω|
    p = VehicleParams(inertia=(0.01, 0.02, 0.03))
    j = np.array(p.inertia)
    s = np.zeros((1, STATE_SIZE))
    s[0, 6] = 1.0
    s[0, 10:13] = [1.0, 4.0, -2.0]
    e0 = 0.5 * np.sum(j * s[0, 10:13] ** 2)
    h0 = np.linalg.norm(j * s[0, 10:13])
    integrate_open_loop(s, np.zeros(1), np.zeros((1, 3)), _batch(p, s), 0.001, 5000)
    w = s[0, 10:13]
    assert 0.5 * np.sum(j * w**2) == pytest.approx(e0, rel=1e-8)
    assert np.linalg.norm(j * w) == pytest.approx(h0, rel=1e-8)


def test_euler_round_trip() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        r, pt, y = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)
        s = np.zeros(STATE_SIZE)
        s[6:10] = quat_from_euler(r, pt, y)
        np.testing.assert_allclose(euler_zyx(s), (r, pt, y), atol=1e-12)
