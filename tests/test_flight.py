"""The compiled two-vehicle flight kernel and `FlightBatch` (docs/model.md#one-physics-step)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import ArrayLike

from workbench import GRAVITY
from workbench.control import axis_gains, lqr_gain
from workbench.dynamics import VehicleParams
from workbench.errors import ParameterError
from workbench.mission.flight import (
    N_LOG,
    STATUS_ACTIVE,
    STATUS_DIVERGED,
    STATUS_DOCKED,
    STATUS_NONFINITE,
    STATUS_STOPPED,
    FlightBatch,
    FlightLog,
    straight_line_path,
)
from workbench.planning import plan_interception
from workbench.planning.reference import PATH_SIZE, pack_order1, reference_at

NO_DRAG = VehicleParams(drag_coefficient=0.0)
BLIND = VehicleParams(bias_tau=0.0)
"""The drag-blind follower (docs/model.md#disturbance-observer): no drag model and no disturbance observer."""


def two_phase_path(
    f0: ArrayLike,
    d0: ArrayLike,
    v: ArrayLike,
    *,
    t0: float = 0.0,
    r_s: float = 1.5,
    w1: float = 1.5,
    w2: float = 1.8,
    q: float = 1.0,
) -> tuple[np.ndarray, float]:
    """The closed-form path from follower position ``f0`` to docking point ``d0`` (at t0).

    See docs/method.md#the-corrected-solution.

    Returns the packed row and t_f (relative to t0).
    """
    f0, d0, v = (np.asarray(a, dtype=float) for a in (f0, d0, v))
    e0 = f0 - d0
    row = np.zeros(PATH_SIZE)
    dist = float(np.linalg.norm(e0))
    zero = np.zeros(3)
    if dist <= r_s:  # inside the safety radius: phase 2 only
        t2 = dist / math.sqrt(w2)
        pack_order1(row, t0, 0.0, t2, d0, v, e0, zero, 0.0, 1.0, e0, -e0 / t2)
        return row, t2
    s = r_s * e0 / dist  # safety point on the follower's side of the docking point
    u0 = e0 - s
    nu = float(np.linalg.norm(u0))
    t_i = math.asinh(nu * math.sqrt(q / w1)) / math.sqrt(q)
    t2 = r_s / math.sqrt(w2)
    pack_order1(row, t0, t_i, t_i + t2, d0, v, s, u0 / nu, math.sqrt(w1 / q), math.sqrt(q), s, -s / t2)
    return row, t_i + t2


def test_two_phase_helper_is_continuous_in_position() -> None:
    row, tf = two_phase_path([-10.0, 3.0, 12.0], [0.0, 0.0, 10.0], [4.0, 0.0, 0.0])
    out = np.empty(12)
    reference_at(row, 0.0, out)
    np.testing.assert_allclose(out[:3], [-10.0, 3.0, 12.0], atol=1e-12)
    before, after = np.empty(12), np.empty(12)
    reference_at(row, row[1] - 1e-9, before)
    reference_at(row, row[1] + 1e-9, after)
    np.testing.assert_allclose(before[:3], after[:3], atol=1e-7)
    reference_at(row, tf + 1.0, out)
    np.testing.assert_allclose(out[:3], [4.0 * (tf + 1.0), 0.0, 10.0], atol=1e-9)


def test_hover_holds_altitude() -> None:
    # start displaced sideways so the loop has to tilt; altitude must still hold
    fb = FlightBatch([0.5, 0.3, 10.0], [100.0, 0.0, 10.0], [0.0, 0.0, 0.0])
    fb.set_follower_paths(straight_line_path([0.0, 0.0, 10.0], [0.0, 0.0, 0.0]))
    lg = fb.advance(5000)  # 10 s
    z = lg.follower_p[0, :, 2]
    assert np.max(np.abs(z - 10.0)) < 0.01
    assert np.max(lg.tilt[0]) > 0.01  # it did tilt
    assert np.linalg.norm(lg.follower_p[0, -1, :2]) < 0.05
    assert lg.thrust[0, -1] == pytest.approx(fb.follower_params.mass * GRAVITY, rel=1e-3)


def test_straight_line_without_drag_converges_to_zero_error() -> None:
    # leader parked far off the line so the follower never docks with it
    fb = FlightBatch([0.0, 1.0, 10.0], [0.0, 500.0, 10.0], [0.0, 0.0, 0.0], follower=NO_DRAG)
    fb.set_follower_paths(straight_line_path([0.0, 0.0, 10.0], [4.0, 0.0, 0.0]))
    lg = fb.advance(20_000)  # 40 s
    err = np.linalg.norm(lg.follower_p[0] - lg.ref_p[0], axis=1)
    verr = np.linalg.norm(lg.follower_v[0] - lg.ref_v[0], axis=1)
    assert err[0] == pytest.approx(1.0)
    assert err[-1] < 1e-3 and verr[-1] < 1e-3
    n = err.size
    assert err[-1] < 0.1 * np.max(err[n // 2 :])  # still shrinking, not a plateau
    np.testing.assert_allclose(lg.ref_v[0, -1], [4.0, 0.0, 0.0])


def _cruise(follower: VehicleParams, n_steps: int = 15_000) -> FlightLog:
    """Follower in trim at 4 m/s along x, tracking the straight line it starts on."""
    fb = FlightBatch(
        [0.0, 0.0, 10.0],
        [0.0, 500.0, 10.0],
        [0.0, 0.0, 0.0],
        follower=follower,
        follower_velocity=[4.0, 0.0, 0.0],
    )
    fb.set_follower_paths(straight_line_path([0.0, 0.0, 10.0], [4.0, 0.0, 0.0]))
    return fb.advance(n_steps)


def test_unmodelled_drag_gives_the_predicted_trailing_error() -> None:
    # without the disturbance observer the follower never compensates drag (paper §IV): at
    # constant speed the LQR settles where kp·e = k_d v²/m (velocity error 0)
    p = BLIND
    lg = _cruise(p)
    kp = axis_gains(lqr_gain(0.02))[0, 0]
    lag = p.drag_coefficient * 16.0 / p.mass / kp
    assert lag > 1.5
    assert lg.ref_p[0, -1, 0] - lg.follower_p[0, -1, 0] == pytest.approx(lag, rel=0.02)
    np.testing.assert_array_equal(lg.bias, 0.0)


def test_disturbance_observer_removes_the_drag_trailing_error() -> None:
    lg = _cruise(VehicleParams())  # drag 0.1, observer on (default bias_tau)
    t = lg.time[0]
    err = np.linalg.norm(lg.follower_p[0] - lg.ref_p[0], axis=1)
    # d̂ starts at 0, so the follower first sags back (≈ 0.3 m at 2.5 s) and then recovers
    assert np.max(err) < 0.5
    assert np.max(err[t >= 12.0]) < 0.02
    assert err[-1] < 1e-3


def test_bias_estimate_converges_to_the_drag_acceleration() -> None:
    p = VehicleParams()
    lg = _cruise(p, 7_500)  # 15 s
    t = lg.time[0]
    v = lg.follower_v[0]
    drag = -p.drag_coefficient * np.linalg.norm(v, axis=1)[:, None] * v / p.mass
    b = lg.bias[0]
    assert np.all(b[0] == 0.0)  # starts at 0: the controller does not know the drag
    late = t >= 10.0
    assert np.all(np.abs(b[late, 0] / drag[late, 0] - 1.0) < 0.03)
    assert np.max(np.abs(b[late, 1:])) < 0.01
    assert b[-1, 0] == pytest.approx(-p.drag_coefficient * 16.0 / p.mass, rel=0.005)
    # before that, d̂ follows what actually acts besides the command: drag plus the slow
    # tail (pole ≈ −0.35 rad/s) of the attitude PID's response, which makes it overshoot
    # the drag alone by up to ~10 % around t = 5 s
    effective = lg.follower_a[0] - lg.u[0]
    assert np.max(np.linalg.norm(b - effective, axis=1)[t >= 4.0]) < 0.06
    # a faster observer gets there sooner
    lf = _cruise(VehicleParams(bias_tau=0.3), 1_500)
    vf = lf.follower_v[0]
    drag_f = -p.drag_coefficient * np.linalg.norm(vf, axis=1)[:, None] * vf / p.mass
    k = int(round(2.0 / 0.02))
    assert abs(lf.bias[0, k, 0] / drag_f[k, 0] - 1.0) < 0.5 * abs(b[k, 0] / drag[k, 0] - 1.0)


def test_observer_does_not_mistake_clamping_for_a_disturbance() -> None:
    # a 30 m step with no drag: u ≈ kp·30 ≈ 33 m/s² but the tilt clamp delivers g·tan 35°
    # ≈ 6.9 m/s².  Fed the unclamped u, d̂ would run to its bound (≈ 19.6 m/s²)
    fb = FlightBatch([0.0, 0.0, 10.0], [0.0, 500.0, 10.0], [0.0, 0.0, 0.0], follower=NO_DRAG)
    fb.set_follower_paths(straight_line_path([30.0, 0.0, 10.0], [0.0, 0.0, 0.0]))
    lg = fb.advance(10_000)  # 20 s
    assert np.max(np.abs(lg.u[0, :, 0])) > 30.0
    assert np.max(lg.tilt_cmd[0]) == pytest.approx(math.radians(35.0))
    # what remains is the attitude loop's lag behind the command, seen as a disturbance
    # (≈ 2.7 m/s² at the start and end of the saturated dash), decaying with that loop
    assert np.max(np.linalg.norm(lg.bias[0], axis=1)) < 4.0
    assert np.linalg.norm(lg.bias[0, -1]) < 0.01
    assert np.linalg.norm(lg.follower_p[0, -1] - [30.0, 0.0, 10.0]) < 0.01


def test_drag_compensating_vehicle_observes_no_disturbance() -> None:
    # the leader's drag feed-forward is part of its own model, so an observer on top of it
    # finds nothing to estimate (no double compensation)
    lg = _cruise(VehicleParams(drag_compensation=True, bias_tau=0.5), 5_000)
    assert np.max(np.abs(lg.bias[0])) < 1e-3
    assert np.max(np.linalg.norm(lg.follower_p[0] - lg.ref_p[0], axis=1)) < 1e-3


def _leader_track(mode: str, leader: VehicleParams | None = None) -> np.ndarray:
    fb = FlightBatch(
        [0.0, 0.0, 10.0],
        [10.0, 5.0, 12.0],
        [4.0, 0.0, 0.0],
        leader=leader,
        leader_mode=mode,
        divergence_limit=1e6,
    )
    return fb.advance(10_000).leader_p[0].copy()  # 20 s


def test_simulated_leader_matches_kinematic_leader() -> None:
    sim = _leader_track("simulated")
    kin = _leader_track("kinematic")
    assert sim.shape == kin.shape == (1000, 3)
    assert np.max(np.linalg.norm(sim - kin, axis=1)) < 0.03
    # without drag feed-forward the same leader trails by metres: the comparison is real
    lazy = _leader_track("simulated", VehicleParams(drag_compensation=False, bias_tau=0.0))
    assert np.linalg.norm(lazy[-1] - kin[-1]) > 1.0


def test_simulated_leader_recovers_from_untrimmed_start() -> None:
    ls = np.zeros(13)
    ls[0:3] = [10.0, 5.0, 12.0]
    ls[3] = 4.0
    ls[6] = 1.0  # level, not tilted against drag
    fb = FlightBatch([0, 0, 10.0], ls[0:3], ls[3:6], leader_state=ls, divergence_limit=1e6)
    lg = fb.advance(10_000)
    kin = ls[0:3] + lg.time[0][:, None] * ls[3:6]
    d = np.linalg.norm(lg.leader_p[0] - kin, axis=1)
    assert d[-1] < 0.01 and np.max(d) < 1.0


def test_docking_detection_and_log_shapes() -> None:
    r = 3
    f0 = np.array([[-12.0, 4.0, 11.0], [-8.0, -6.0, 10.0], [-15.0, 0.0, 14.0]])
    l0 = np.array([[0.0, 0.0, 10.0]] * r)
    v = np.array([4.0, 0.0, 0.0])
    off = np.array([0.0, 0.0, -0.5])
    # start at the leader's velocity and soften the plan (q < 1) so it is trackable
    fb = FlightBatch(
        f0,
        l0,
        v,
        follower=NO_DRAG,
        follower_velocity=v,
        docking_offset=off,
        leader_mode="kinematic",
        r_dock=0.15,
    )
    rows, tfs = zip(*(two_phase_path(f0[i], l0[i] + off, v, q=0.1) for i in range(r)))
    fb.set_follower_paths(np.array(rows))
    n_steps = 7_500  # 15 s
    lg = fb.advance(n_steps)
    n = n_steps // fb.control_every
    assert lg.data.shape == (r, n, N_LOG)
    assert lg.time.shape == (r, n) and lg.thrust.shape == (r, n) and lg.tilt.shape == (r, n)
    for arr in (lg.follower_p, lg.follower_v, lg.leader_p, lg.leader_v, lg.ref_p, lg.ref_v):
        assert arr.shape == (r, n, 3)
    assert lg.ref_a.shape == lg.u.shape == lg.follower_a.shape == (r, n, 3)
    assert lg.follower_q.shape == lg.leader_q.shape == (r, n, 4)
    np.testing.assert_allclose(lg.time, np.broadcast_to(np.arange(n) * 0.02, (r, n)), atol=1e-12)
    assert np.all(fb.status == STATUS_DOCKED)
    for i in range(r):
        assert tfs[i] - 1.0 < fb.dock_time[i] < n_steps * fb.dt
        assert fb.min_distance[i] < 0.15
        rel = fb.dock_relvel[i]
        assert np.all(np.isfinite(rel)) and np.linalg.norm(rel) < 2.0
        valid = lg.valid[i]
        k_dock = int(np.ceil(fb.dock_time[i] / 0.02 - 1e-9))
        assert valid[:k_dock].all() and not valid[k_dock:].any()
        ph = lg.phase[i][valid]
        assert ph[0] == 1 and 2 in ph and np.all(np.diff(ph) >= 0)
        assert np.all(lg.phase[i][~valid] == -1)
        # every logged row before contact is outside r_dock (the check runs every physics
        # step), and the last one is within one control period of it
        d = np.linalg.norm(lg.follower_p[i][valid] - lg.leader_p[i][valid] - off, axis=1)
        assert np.min(d) >= 0.15
        assert d[-1] < 0.15 + 0.02 * (np.linalg.norm(rel) + 0.5)
        assert np.min(d) >= fb.min_distance[i]
    frozen = fb.state.copy()
    fb.advance(500)
    np.testing.assert_array_equal(fb.state, frozen)  # docked runs stop changing
    assert fb.log.data.shape == (r, n + 50, N_LOG)


def _batch_inputs(r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    f0 = rng.uniform([-20, -8, 8], [-8, 8, 14], size=(r, 3))
    l0 = rng.uniform([-2, -2, 9], [2, 2, 11], size=(r, 3))
    v = rng.uniform([2, -1, -0.2], [5, 1, 0.2], size=(r, 3))
    rows = np.array([two_phase_path(f0[i], l0[i], v[i])[0] for i in range(r)])
    return f0, l0, v, rows


def _replanned_flight(
    f0: np.ndarray,
    l0: np.ndarray,
    v: np.ndarray,
    *,
    parallel: bool,
    chunks: int,
    chunk: int,
    follower: list[VehicleParams],
    leader_mode: str = "simulated",
) -> FlightBatch:
    """Fly with a re-plan from the follower's current state every ``chunk`` steps."""
    fb = FlightBatch(f0, l0, v, follower=follower, leader_mode=leader_mode, parallel=parallel)
    for _ in range(chunks):
        t = fb.time
        rows = np.array(
            [
                two_phase_path(fb.follower_state[i, 0:3], fb.leader_state[i, 0:3], v[i], t0=t)[0]
                for i in range(fb.n_runs)
            ]
        )
        fb.set_follower_paths(rows)
        fb.advance(chunk)
    return fb


def test_batched_run_equals_one_by_one() -> None:
    r = 5
    f0, l0, v, _ = _batch_inputs(r)
    # mixed vehicles: the drag-free ones dock (runs stop at different times), the drag-blind
    # ones without an observer not
    followers = [
        NO_DRAG, BLIND, VehicleParams(), VehicleParams(motor_tau=0.03, bias_tau=0.0), NO_DRAG
    ]
    batch = _replanned_flight(f0, l0, v, parallel=True, chunks=12, chunk=500, follower=followers)
    for i in range(r):
        sl = slice(i, i + 1)
        one = _replanned_flight(
            f0[sl], l0[sl], v[sl], parallel=False, chunks=12, chunk=500, follower=[followers[i]]
        )
        np.testing.assert_array_equal(one.state[0], batch.state[i])
        np.testing.assert_array_equal(one.log.data[0], batch.log.data[i])
        np.testing.assert_array_equal(one.status[0], batch.status[i])
        np.testing.assert_array_equal(one.min_distance[0], batch.min_distance[i])
        np.testing.assert_array_equal(one.dock_time[0], batch.dock_time[i])
    assert (batch.status == STATUS_DOCKED).sum() >= 2
    assert (batch.status == STATUS_ACTIVE).sum() >= 1


def test_chunked_calls_equal_one_call() -> None:
    f0, l0, v, rows = _batch_inputs(2)
    a = FlightBatch(f0, l0, v)
    a.set_follower_paths(rows)
    a.advance(3000)
    b = FlightBatch(f0, l0, v)
    b.set_follower_paths(rows)
    for n in (7, 500, 993, 1000, 500):  # odd sizes: control steps straddle call boundaries
        b.advance(n)
    assert a.step == b.step == 3000
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.ctrl, b.ctrl)
    np.testing.assert_array_equal(a.log.data, b.log.data)


def test_quaternion_unit_in_aggressive_full_loop() -> None:
    rng = np.random.default_rng(5)
    fb = FlightBatch([0.0, 0.0, 20.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], divergence_limit=1e4)
    # a new far target every 0.5 s: constant re-planning at the tilt and thrust limits
    for _ in range(60):
        target = fb.follower_state[0, 0:3] + rng.normal(scale=15.0, size=3)
        row, _ = two_phase_path(fb.follower_state[0, 0:3], target, np.zeros(3), t0=fb.time)
        fb.set_follower_paths(row)
        fb.advance(250)
    lg = fb.log
    assert fb.status[0] == STATUS_ACTIVE
    assert np.max(lg.tilt) > math.radians(30)
    np.testing.assert_allclose(np.linalg.norm(lg.follower_q[0], axis=1), 1.0, rtol=0, atol=1e-12)
    assert np.all(lg.thrust[0] <= fb.follower_params.thrust_max * (1 + 1e-12))


def test_logged_acceleration_matches_velocity_change() -> None:
    fb = FlightBatch([-10.0, 3.0, 12.0], [0.0, 0.0, 10.0], [4.0, 0.0, 0.0], leader_mode="kinematic")
    row, t_f = two_phase_path([-10.0, 3.0, 12.0], [0.0, 0.0, 10.0], [4.0, 0.0, 0.0])
    fb.set_follower_paths(row)
    lg = fb.advance(2000)
    assert lg.valid[0].all()
    dv = np.diff(lg.follower_v[0], axis=0) / 0.02
    a_mid = 0.5 * (lg.follower_a[0, 1:] + lg.follower_a[0, :-1])
    scale = np.max(np.abs(dv))
    assert scale > 1.0
    # the trapezoid rule needs a smooth thrust: skip the control steps next to the path's
    # kinks (P̈ jumps at t_i and t_f, so the command, and the logged acceleration, step)
    t = lg.time[0, :-1]
    smooth = np.ones(t.size, dtype=bool)
    for kink in (row[1], t_f):
        smooth &= np.abs(t + 0.01 - kink) > 0.03
    assert smooth.sum() >= t.size - 6
    assert np.max(np.abs(dv - a_mid)[smooth]) < 0.05 * scale


def test_divergence_and_nonfinite_stop_runs() -> None:
    fb = FlightBatch(
        [[0.0, 0.0, 10.0]] * 3, [5.0, 0.0, 10.0], [10.0, 0.0, 0.0], divergence_limit=20.0,
        leader_mode="kinematic",
    )
    fb.set_follower_paths(straight_line_path([0.0, 0.0, 10.0], [0.0, 0.0, 0.0]))
    fb.state[1, 0, 3] = np.nan
    fb.stop([2])
    lg = fb.advance(1500)
    assert fb.status.tolist() == [STATUS_DIVERGED, STATUS_NONFINITE, STATUS_STOPPED]
    assert lg.valid[2].sum() == 0 and lg.valid[1].sum() == 1
    # leader 5 m ahead at 10 m/s: passes 20 m after 1.5 s
    assert 1.4 < lg.time[0][lg.valid[0]][-1] < 1.6
    assert np.all(np.isfinite(lg.time))


def test_docked_at_start() -> None:
    fb = FlightBatch([0.0, 0.0, 10.0], [0.05, 0.0, 10.0], [1.0, 0.0, 0.0])
    assert fb.status[0] == STATUS_DOCKED and fb.dock_time[0] == 0.0
    lg = fb.advance(100)
    assert not lg.valid.any()


def test_bad_inputs_raise() -> None:
    with pytest.raises(ParameterError):
        FlightBatch([0, 0, 0], [1, 0, 0], [0, 0, 0], leader_mode="magic")
    with pytest.raises(ParameterError):
        FlightBatch([0, 0, 0], [1, 0, 0], [0, 0, 0], physics_dt=0.0)
    with pytest.raises(ParameterError):
        FlightBatch([0, 0, 0], [1, 0, 0], [0, 0, 0], control_every=0)
    with pytest.raises(ParameterError):
        FlightBatch([[0, 0, 0]] * 2, [[1, 0, 0]] * 3, [0, 0, 0])
    with pytest.raises(ParameterError):
        FlightBatch([np.nan, 0, 0], [1, 0, 0], [0, 0, 0])
    fb = FlightBatch([0, 0, 0], [1, 0, 0], [0, 0, 0])
    with pytest.raises(ParameterError):
        fb.set_follower_paths(np.zeros(PATH_SIZE - 1))
    with pytest.raises(ParameterError):
        fb.advance(-1)


def test_log_every_subsamples_and_zero_disables() -> None:
    f0, l0, v, rows = _batch_inputs(2)
    runs = []
    for every in (1, 5, 0):
        fb = FlightBatch(f0, l0, v, log_every=every, capacity_steps=100)  # forces log growth
        fb.set_follower_paths(rows)
        fb.advance(1234)
        fb.advance(1766)
        runs.append(fb)
    full, sub, off = runs
    assert full.log.data.shape[1] == 300 and sub.log.data.shape[1] == 60
    assert off.log.data.shape == (2, 0, N_LOG)
    np.testing.assert_array_equal(sub.log.data, full.log.data[:, ::5])
    np.testing.assert_array_equal(off.state, full.state)  # logging never changes the flight


def _docking_with_replanning(
    follower: VehicleParams, f0: np.ndarray, fv: np.ndarray, v: np.ndarray, t_max: float = 20.0
) -> FlightBatch:
    """Re-plan every 1 s from the follower's state (w1 1.5, w2 1.8, R_s 1.5, q 1, LOS fixed)."""
    r = f0.shape[0]
    l0 = np.tile([0.0, 0.0, 10.0], (r, 1))
    lv = np.tile(v, (r, 1))
    fb = FlightBatch(f0, l0, v, follower=follower, follower_velocity=fv)
    los = (l0 - f0) / np.linalg.norm(l0 - f0, axis=1)[:, None]  # fixed at t = 0
    while fb.active.any() and fb.time < t_max - 1e-9:
        plan = plan_interception(
            fb.follower_state[:, 0:3].copy(),
            fb.leader_state[:, 0:3].copy(),
            lv,
            w1=1.5,
            w2=1.8,
            r_s=1.5,
            q=1.0,
            approach=los,
            follower_velocity=fb.follower_state[:, 3:6].copy(),
            t0=fb.time,
        )
        assert plan.packed is not None
        fb.set_follower_paths(plan.packed)
        fb.advance(500)
    return fb


def test_replanned_docking_against_drag_needs_the_observer() -> None:
    # the default drag (0.1), leader at 4 m/s, follower ~6 m away, from rest and in trim
    v = np.array([4.0, 0.0, 0.0])
    starts = np.array(
        [
            [-6.0, 0.0, 10.0],
            [6.0, 0.0, 10.0],
            [0.0, 6.0, 11.0],
            [-3.0, -5.0, 9.0],
            [-4.0, 3.0, 13.0],
        ]
    )
    f0 = np.vstack([starts, starts])
    fv = np.vstack([np.zeros((5, 3)), np.tile(v, (5, 1))])
    fb = _docking_with_replanning(VehicleParams(), f0, fv, v)
    assert np.all(fb.status == STATUS_DOCKED)
    assert np.all(fb.dock_time < 20.0)
    speed = np.linalg.norm(fb.dock_relvel, axis=1)
    assert np.all(speed < 2.0)
    # in trim at the leader's speed the contact is the planned final relative speed √w2
    np.testing.assert_allclose(speed[5:], math.sqrt(1.8), rtol=0.1)
    # the same flights without the observer trail the plan by ~1.7 m and mostly never dock
    blind = _docking_with_replanning(BLIND, f0, fv, v)
    assert (blind.status == STATUS_DOCKED).sum() <= 2
    assert np.median(blind.min_distance) > 1.0
