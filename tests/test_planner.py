"""The corrected closed-form planner against its own defining conditions and physics.

Tolerances: boundary conditions 1e-9 m; derivative and quadrature checks 1e-6 relative
(finite differences / Gauss–Legendre), peaks 1e-9 relative against dense sampling
(peaks sit at sampled instants by construction of the grid).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench import GRAVITY
from workbench.errors import ParameterError
from workbench.planning import (
    FEASIBLE,
    INFEASIBLE_SPEED,
    INFEASIBLE_TILT,
    PATH_SIZE,
    STATUS_INSIDE,
    STATUS_INVALID,
    STATUS_OK,
    FollowerLimits,
    plan_interception,
    reference_at,
)
from workbench.planning.paper_literal import functional_value, interception_relative
from workbench.planning.reference import S_PHASE1_OFFSET


def random_cases(n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        sep = rng.uniform(3.0, 40.0)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        leader = rng.uniform(-20, 20, 3)
        follower = leader + sep * direction
        speed = rng.uniform(0, 6)
        v = rng.normal(size=3)
        v *= speed / np.linalg.norm(v)
        approach = "los" if rng.uniform() < 0.5 else rng.normal(size=3)
        cases.append(
            dict(
                follower=follower, leader=leader, v=v, approach=approach,
                w1=rng.uniform(0.2, 5), w2=rng.uniform(0.2, 5), r_s=rng.uniform(0.5, 3),
                q=float(rng.choice([0.25, 0.5, 1.0, 2.0])),
                offset=rng.normal(size=3) * 0.3,
            )
        )
    return cases


def plan_case(c: dict, **kw):
    return plan_interception(
        c["follower"], c["leader"][None], c["v"][None], w1=c["w1"], w2=c["w2"], r_s=c["r_s"],
        q=c["q"], approach=c["approach"], docking_offset=c["offset"], **kw,
    )


def docking_point(c: dict, t: float) -> np.ndarray:
    return c["leader"] + c["offset"] + c["v"] * t


def approach_dir(c: dict) -> np.ndarray:
    if isinstance(c["approach"], str):
        e0 = c["follower"] - docking_point(c, 0.0)
        return -e0 / np.linalg.norm(e0)
    return c["approach"] / np.linalg.norm(c["approach"])


CASES = random_cases(200, seed=1)


@pytest.mark.parametrize("c", CASES[:100])
def test_boundary_conditions(c: dict) -> None:
    plan = plan_case(c)
    ti, tf = float(plan.t_i[0]), float(plan.t_f[0])
    x = plan.evaluate([0.0, ti, tf])[0]
    s = -c["r_s"] * approach_dir(c)
    sep = np.linalg.norm(c["follower"] - docking_point(c, 0))
    if plan.status[0] == STATUS_OK:
        np.testing.assert_allclose(x[0], c["follower"], atol=1e-9)
        np.testing.assert_allclose(x[1], docking_point(c, ti) + s, atol=1e-9)
        np.testing.assert_allclose(x[2], docking_point(c, tf), atol=1e-9)
    else:
        assert plan.status[0] == STATUS_INSIDE and sep <= c["r_s"]


@pytest.mark.parametrize("c", CASES[:60])
def test_speeds_at_the_corners_and_euler_lagrange(c: dict) -> None:
    """|ė(t_i⁻)| = √w1, |ė| = √w2 in phase 2, |ė(0)| = √(w1+q|u0|²), and ë = q(e − s)."""
    plan = plan_case(c)
    if plan.status[0] != STATUS_OK:
        pytest.skip("inside the safety radius")
    ti, tf = float(plan.t_i[0]), float(plan.t_f[0])
    s = -c["r_s"] * approach_dir(c)
    e0 = c["follower"] - docking_point(c, 0.0)
    u0 = np.linalg.norm(e0 - s)
    eps = 1e-9 * max(ti, 1e-3)
    rel_v = plan.evaluate([0.0, ti - eps, 0.5 * (ti + tf)], order=1)[0] - c["v"]
    speeds = np.linalg.norm(rel_v, axis=1)
    np.testing.assert_allclose(speeds[0], math.sqrt(c["w1"] + c["q"] * u0**2), rtol=1e-9)
    np.testing.assert_allclose(speeds[1], math.sqrt(c["w1"]), rtol=1e-6)
    np.testing.assert_allclose(speeds[2], math.sqrt(c["w2"]), rtol=1e-9)
    # Euler–Lagrange of phase 1: ë = q (e − s)
    t = np.linspace(0, ti, 7)[:-1]
    x = plan.evaluate(t)[0]
    e = x - np.array([docking_point(c, tt) for tt in t])
    acc = plan.evaluate(t, order=2)[0]
    np.testing.assert_allclose(acc, c["q"] * (e - s), atol=1e-9 * (1 + np.abs(acc).max()))


@pytest.mark.parametrize("c", CASES[:40])
def test_derivatives_match_finite_differences(c: dict) -> None:
    plan = plan_case(c)
    ti, tf = float(plan.t_i[0]), float(plan.t_f[0])
    h = 1e-4
    # sample strictly inside each phase so the stencil does not straddle a corner
    ts = [t for t in (0.3 * ti, 0.7 * ti, ti + 0.5 * (tf - ti)) if 5 * h < t and abs(t - ti) > 5 * h]
    for order in range(1, 5):
        for t in ts:
            ahead = plan.evaluate([t + h], order=order - 1)[0, 0]
            fd = (ahead - plan.evaluate([t - h], order=order - 1)[0, 0]) / (2 * h)
            exact = plan.evaluate([t], order=order)[0, 0]
            scale = 1.0 + np.abs(exact).max()
            np.testing.assert_allclose(fd, exact, atol=1e-5 * scale)


@pytest.mark.parametrize("c", CASES[:50])
def test_cost_and_snap_norms_by_quadrature(c: dict) -> None:
    plan = plan_case(c)
    ti, tf = float(plan.t_i[0]), float(plan.t_f[0])
    s = plan.packed[0, S_PHASE1_OFFSET]
    j = functional_value(
        interception_relative(plan, 0), t_i=ti, t_f=tf, s=s, w1=c["w1"], w2=c["w2"], q=c["q"], nodes=200
    )
    np.testing.assert_allclose(j, plan.cost[0], rtol=1e-9)
    if ti > 0:
        x, w = np.polynomial.legendre.leggauss(200)
        t = 0.5 * ti * (x + 1)
        snap = np.linalg.norm(plan.evaluate(t, order=4)[0], axis=1)
        np.testing.assert_allclose(math.sqrt(0.5 * ti * np.dot(w, snap**2)), plan.snap_l2[0], rtol=1e-9)
        np.testing.assert_allclose(0.5 * ti * np.dot(w, snap), plan.snap_l1[0], rtol=1e-9)


@pytest.mark.parametrize("c", CASES[:60])
def test_feasibility_peaks_against_dense_sampling(c: dict) -> None:
    plan = plan_case(c)
    ti, tf = float(plan.t_i[0]), float(plan.t_f[0])
    t = np.concatenate([np.linspace(0, ti, 4001), [ti - 1e-12 * max(ti, 1)], np.linspace(ti, tf, 101)[:-1]])
    t = t[(t >= 0) & (t < tf)]
    speed = np.linalg.norm(plan.evaluate(t, order=1)[0], axis=1)
    acc = plan.evaluate(t, order=2)[0]
    tilt = np.arctan2(np.linalg.norm(acc[:, :2], axis=1), acc[:, 2] + GRAVITY)
    assert speed.max() <= plan.peak_speed[0] * (1 + 1e-9)
    np.testing.assert_allclose(speed.max(), plan.peak_speed[0], rtol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(acc, axis=1).max(), plan.peak_accel[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(tilt.max(), plan.peak_tilt[0], rtol=1e-9, atol=1e-12)
    lim = FollowerLimits()
    expect = (speed.max() > lim.max_speed * (1 + 1e-6)) or (tilt.max() > lim.max_tilt * (1 + 1e-6))
    if expect:
        assert plan.feasibility[0] & (INFEASIBLE_SPEED | INFEASIBLE_TILT)


def test_reference_at_matches_evaluate() -> None:
    c = CASES[3]
    plan = plan_case(c, t0=2.5)
    row = plan.packed[0]
    assert row.shape == (PATH_SIZE,)
    out = np.empty(12)
    for t in np.linspace(0, plan.t_f[0] + 1, 37):
        phase = reference_at(row, 2.5 + t, out)
        np.testing.assert_allclose(out[0:3], plan.evaluate([t])[0, 0], atol=1e-9)
        np.testing.assert_allclose(out[3:6], plan.evaluate([t], order=1)[0, 0], atol=1e-9)
        np.testing.assert_allclose(out[6:9], plan.evaluate([t], order=2)[0, 0], atol=1e-9)
        np.testing.assert_allclose(out[9:12], plan.evaluate([t], order=3)[0, 0], atol=1e-9)
        assert phase == plan.phase([t])[0, 0]


def test_galilean_invariance_of_times_and_cost() -> None:
    c = dict(CASES[5])
    c["approach"] = "los"
    base = plan_case(c)
    for v in ([0, 0, 0], [4, 0, 0], [-3, 5, 1]):
        c2 = dict(c, v=np.array(v, float))
        p = plan_case(c2)
        np.testing.assert_allclose([p.t_i[0], p.t_f[0], p.cost[0]], [base.t_i[0], base.t_f[0], base.cost[0]],
                                   rtol=1e-12)


def test_corner_is_smooth_iff_equal_weights_and_los() -> None:
    common: dict[str, Any] = dict(follower=[0, 0, 0], leaders=[[12, 3, 1]], leader_velocities=[[4, 0, 0]], r_s=1.5)
    same = plan_interception(**common, w1=1.7, w2=1.7)
    assert same.corner_speed_jump[0] < 1e-9
    diff = plan_interception(**common, w1=1.5, w2=1.8)
    np.testing.assert_allclose(diff.corner_speed_jump[0], math.sqrt(1.8) - math.sqrt(1.5), rtol=1e-9)
    oblique = plan_interception(**common, w1=1.7, w2=1.7, approach=[1, 0, 0])
    assert oblique.corner_speed_jump[0] > 1e-3


def test_inside_the_safety_radius() -> None:
    common: dict[str, Any] = dict(leader_velocities=[[4, 0, 0]], w1=1.5, w2=1.8, r_s=1.5)
    p = plan_interception([0, 0, 0], [[1.0, 0.2, 0]], **common)
    sep = math.hypot(1.0, 0.2)
    assert p.status[0] == STATUS_INSIDE
    assert p.t_i[0] == 0.0
    np.testing.assert_allclose(p.t_f[0], sep / math.sqrt(1.8))
    np.testing.assert_allclose(p.cost[0], 2 * sep * math.sqrt(1.8))
    x = p.evaluate([0.0, p.t_f[0]])[0]
    np.testing.assert_allclose(x[0], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(x[1], [1.0 + 4 * p.t_f[0], 0.2, 0], atol=1e-12)
    exact = plan_interception([0, 0, 0], [[1.0, 0.2, 0]], **common, inside="exact", approach="behind")
    assert exact.status[0] == STATUS_OK and exact.t_i[0] > 0
    # the exact optimum backs off to the safety point behind the leader first
    np.testing.assert_allclose(exact.evaluate([exact.t_i[0]])[0, 0], [1.0 + 4 * exact.t_i[0] - 1.5, 0.2, 0], atol=1e-9)


def test_zero_separation_and_zero_u0() -> None:
    p = plan_interception([1, 2, 3], [[1, 2, 3]], [[4, 0, 0]], w1=1.5, w2=1.8, r_s=1.5)
    assert p.status[0] == STATUS_INSIDE and p.t_f[0] == 0.0 and p.cost[0] == 0.0
    assert p.packed is not None
    assert np.all(np.isfinite(p.summary)) and np.all(np.isfinite(p.packed))
    # follower exactly on the safety point: phase 1 is empty, t_i = 0 exactly
    q = plan_interception([-1.5, 0, 0], [[0, 0, 0]], [[4, 0, 0]], w1=1.5, w2=1.8, r_s=1.5, inside="exact")
    assert q.t_i[0] == 0.0 and q.snap_l2[0] == 0.0
    np.testing.assert_allclose(q.t_f[0], 1.5 / math.sqrt(1.8))


def test_bad_hypotheses_are_invalid_not_nan() -> None:
    leaders = np.array([[10, 0, 0], [np.nan, 0, 0], [10, 0, 0], [10, np.inf, 0]])
    vels = np.array([[4, 0, 0], [4, 0, 0], [0, 0, 0], [4, 0, 0]])
    p = plan_interception([0, 0, 0], leaders, vels, w1=1.5, w2=1.8, r_s=1.5, approach="behind")
    assert list(p.status) == [STATUS_OK, STATUS_INVALID, STATUS_INVALID, STATUS_INVALID]
    assert p.packed is not None
    assert np.all(np.isfinite(p.summary)) and np.all(np.isfinite(p.packed))
    assert np.all(np.isfinite(p.evaluate(np.linspace(0, 5, 11), order=2)))


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(w1=0.0), "w1"), (dict(w1=-1.0), "w1"), (dict(w2=float("nan")), "w2"),
        (dict(r_s=0.0), "R_s"), (dict(r_s=float("inf")), "R_s"), (dict(q=-2.0), "q"),
        (dict(approach=[0, 0, 0]), "approach"), (dict(approach="sideways"), "approach"),
        (dict(inside="maybe"), "inside"),
    ],
)
def test_bad_parameters_raise_named_errors(kw: dict, name: str) -> None:
    args: dict[str, Any] = dict(w1=1.5, w2=1.8, r_s=1.5)
    args.update(kw)
    with pytest.raises(ParameterError) as err:
        plan_interception([0, 0, 0], [[10, 0, 0]], [[4, 0, 0]], **args)
    assert err.value.name == name
    assert name in str(err.value)


def test_bad_shapes_and_follower() -> None:
    with pytest.raises(ParameterError, match="follower"):
        plan_interception([0, np.nan, 0], [[10, 0, 0]], [[4, 0, 0]], w1=1, w2=1, r_s=1)
    with pytest.raises(ParameterError, match="leader_velocities"):
        plan_interception([0, 0, 0], [[10, 0, 0]] * 2, [[4, 0, 0]], w1=1, w2=1, r_s=1)
    with pytest.raises(ParameterError, match="leaders"):
        plan_interception([0, 0, 0], [[10, 0]], [[4, 0]], w1=1, w2=1, r_s=1)


def test_batch_equals_one_by_one() -> None:
    rng = np.random.default_rng(7)
    leaders = rng.uniform(-30, 30, (64, 3))
    vels = rng.uniform(-5, 5, (64, 3))
    batch = plan_interception([1, 2, 3], leaders, vels, w1=0.8, w2=2.2, r_s=1.2, q=0.5)
    for i in range(0, 64, 7):
        one = plan_interception([1, 2, 3], leaders[i], vels[i], w1=0.8, w2=2.2, r_s=1.2, q=0.5)
        np.testing.assert_array_equal(one.summary[0], batch.summary[i])
        assert one.packed is not None and batch.packed is not None
        np.testing.assert_array_equal(one.packed[0], batch.packed[i])


finite_or_huge = st.one_of(
    st.floats(-1e3, 1e3, allow_nan=False),
    st.sampled_from([0.0, 1e-300, -1e-300, 1e-12, 1e12, -1e12, 1e150, 1e200, 1e300]),
)
weight = st.one_of(st.floats(1e-6, 1e6), st.sampled_from([1e-300, 1e-12, 1e12, 1e300]))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    follower=st.lists(finite_or_huge, min_size=3, max_size=3),
    leader=st.lists(finite_or_huge, min_size=3, max_size=3),
    vel=st.lists(finite_or_huge, min_size=3, max_size=3),
    w1=weight, w2=weight, r_s=weight, q=weight,
    approach=st.sampled_from(["los", "behind", (1.0, 0.0, 0.0), (0.0, -1e-200, 1e-200)]),
    inside=st.sampled_from(["direct", "exact"]),
)
def test_no_nan_ever_escapes(follower, leader, vel, w1, w2, r_s, q, approach, inside) -> None:
    p = plan_interception(
        follower, [leader], [vel], w1=w1, w2=w2, r_s=r_s, q=q, approach=approach, inside=inside
    )
    assert p.packed is not None
    assert np.all(np.isfinite(p.summary)) and np.all(np.isfinite(p.packed))
    sep = float(np.linalg.norm(np.subtract(follower, leader)))
    if p.status[0] == STATUS_INVALID:
        # only absurd magnitudes or an undefined approach direction are invalid
        assert (approach == "behind" and np.linalg.norm(vel) <= 1e-9) or max(
            map(abs, follower + leader + vel + [w1, w2, r_s, q, 1 / w1, 1 / q, 1 / w2])
        ) >= 1e11 or not math.isfinite(sep)
    else:
        assert p.t_f[0] >= p.t_i[0] >= 0.0
        if inside == "direct" and sep <= r_s:
            assert p.status[0] == STATUS_INSIDE
        samples = p.evaluate(np.linspace(0.0, float(p.t_f[0]), 9))
        assert np.all(np.isfinite(samples)) or max(map(abs, follower + leader + vel)) > 1e100


def test_feasible_property_and_names() -> None:
    p = plan_interception([0, 0, 0], [[30, 0, 0], [5, 0, 0]], [[4, 0, 0]] * 2, w1=1.5, w2=1.8, r_s=1.5)
    assert not p.feasible[0] and "InfeasibleTilt" in p.infeasibility_names(0)
    assert p.feasibility[1] == FEASIBLE or p.infeasibility_names(1)
    loose = plan_interception(
        [0, 0, 0], [[30, 0, 0]], [[4, 0, 0]], w1=1.5, w2=1.8, r_s=1.5,
        limits=FollowerLimits(max_speed=100, max_accel=100, max_tilt=1.5, max_thrust_accel=100),
    )
    assert loose.feasible[0]
