"""The smooth docking planner (orders 2 and 3): boundary conditions, energies, reference
cases, statuses, re-planning, feasibility, the weight ladder.

The packed paths are read here with a small evaluator of the modal layout written from
its documented contract (`workbench.planning.reference`), so derivatives of any order
(the order-3 energy needs the fifth) are checked without the planner's own code.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from workbench import GRAVITY
from workbench.errors import ParameterError
from workbench.planning import (
    INFEASIBLE_ACCEL,
    INFEASIBLE_SPEED,
    INFEASIBLE_THRUST,
    INFEASIBLE_TILT,
    STATUS_INSIDE,
    STATUS_INVALID,
    STATUS_OK,
    FollowerLimits,
    InterceptionPlan,
    SmoothPlan,
    evaluate_paths,
    plan_interception,
    plan_smooth,
    smooth_modes,
)
from workbench.planning.reference import B_MODES, B_NMODES, B_P0, B_P1, I_TF, I_TI, MODE_SIZE, PHASE1, PHASE2

CASES = json.loads((Path(__file__).parent / "data" / "smooth_cases.json").read_text())


# ----------------------------------------------------------------------------- helpers


def rel_derivs(row: np.ndarray, t: np.ndarray, n_deriv: int) -> tuple[np.ndarray, np.ndarray]:
    """Relative path e(t) = x − D and its derivatives 0…n_deriv−1 from a packed row.

    Args:
        row: One packed path.
        t: Times since the plan's start, s, (M,), each strictly inside a phase.
        n_deriv: Number of derivatives.

    Returns:
        ``(values (M, n_deriv, 3), phase (M,))``.
    """
    t_i, t_f = row[I_TI], row[I_TF]
    out = np.zeros((t.size, n_deriv, 3))
    phase = np.where(t < t_i, 1, 2)
    for k, tk in enumerate(t):
        base, t_start = (PHASE1, 0.0) if tk < t_i else (PHASE2, t_i)
        assert tk < t_f
        out[k, 0] = row[base + B_P0 : base + B_P0 + 3] + row[base + B_P1 : base + B_P1 + 3] * (tk - t_start)
        if n_deriv > 1:
            out[k, 1] = row[base + B_P1 : base + B_P1 + 3]
        for mi in range(int(row[base + B_NMODES])):
            mb = base + B_MODES + mi * MODE_SIZE
            lam = complex(row[mb], row[mb + 1])
            amp = row[mb + 3 : mb + 9:2] + 1j * row[mb + 4 : mb + 9:2]
            x = np.exp(lam * (tk - row[mb + 2]))
            for j in range(n_deriv):
                out[k, j] += (amp * lam**j * x).real
    return out, phase


def energy(derivs: np.ndarray, *, c: list[float], w: float, q: float, s: np.ndarray) -> np.ndarray:
    """Ostrogradsky energy ``Σ_j p_j·e^{(j)} − L`` of one phase at each sample, (M,).

    ``c = (c_1, …, c_m)``; ``p_j = Σ_{k=j..m} (−1)^{k−j} 2 c_k e^{(2k−j)}``;
    ``L = w + Σ c_j |e^{(j)}|² + q |e − s|²``.
    """
    m = len(c)
    cw = [0.0, *c]
    e = derivs
    lag = w + q * np.sum((e[:, 0] - s) ** 2, axis=1)
    total = np.zeros(e.shape[0])
    for j in range(1, m + 1):
        lag += cw[j] * np.sum(e[:, j] ** 2, axis=1)
        p = sum((-1) ** (k - j) * 2.0 * cw[k] * e[:, 2 * k - j] for k in range(j, m + 1))
        total += np.sum(p * e[:, j], axis=1)
    return total - lag


@dataclass(frozen=True)
class Case:
    """One random smooth-planning problem (world frame, SI)."""

    order: int
    follower: np.ndarray
    leader: np.ndarray
    velocity: np.ndarray
    offset: np.ndarray
    fv: np.ndarray
    fa: np.ndarray
    d_hat: np.ndarray
    kw: dict

    def plan(self, **extra: object) -> SmoothPlan:
        return plan_smooth(self.follower, self.leader[None], self.velocity[None], docking_offset=self.offset,
                           follower_velocity=self.fv, follower_accel=self.fa, approach=self.d_hat,
                           **{**self.kw, **extra})

    @property
    def weights(self) -> list[float]:
        """``(c_1, …, c_m)``."""
        return [1.0, self.kw["c2"]] + ([self.kw["c3"]] if self.order == 3 else [])


def random_cases(seed: int, n: int) -> list[Case]:
    """Orders 2 and 3, separations 3–40 m, moving followers, mixed weights and v_c."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        order = 2 + len(out) % 2
        sep = rng.uniform(3.0, 40.0)
        e0 = rng.normal(size=3)
        e0 *= sep / np.linalg.norm(e0)
        follower = rng.uniform(-20.0, 20.0, 3)
        offset = rng.uniform(-0.5, 0.5, 3) if len(out) % 3 == 0 else np.zeros(3)
        leader = follower - e0 - offset
        velocity = rng.uniform(0.0, 5.0) * rng.normal(size=3) / math.sqrt(3.0)
        d_hat = rng.normal(size=3)
        d_hat /= np.linalg.norm(d_hat)
        c2 = float(rng.uniform(0.05, 1.0)) if order == 2 else float(rng.choice([0.0, rng.uniform(0.0, 0.6)]))
        c3 = float(rng.uniform(0.1, 2.0)) if order == 3 else 0.0
        kw = dict(w1=float(rng.uniform(0.5, 3.0)), w2=float(rng.uniform(0.5, 3.0)), r_s=float(rng.uniform(0.8, 2.5)),
                  q=float(rng.choice([0.5, 1.0, 2.0])), order=order, c2=c2, c3=c3,
                  contact_speed=float(rng.choice([0.0, 0.3])))
        if sep <= kw["r_s"] + 0.2:
            continue
        fv = velocity + rng.uniform(-3.0, 3.0, 3)
        fa = rng.uniform(-1.5, 1.5, 3) if order == 3 else np.zeros(3)
        out.append(Case(order, follower, leader, velocity, offset, fv, fa, d_hat, kw))
    return out


def dock(case: Case, t: np.ndarray) -> np.ndarray:
    return case.leader + case.offset + np.multiply.outer(t, case.velocity)


@pytest.fixture(scope="module")
def solved() -> list[tuple[Case, SmoothPlan]]:
    out = []
    for case in random_cases(11, 24):
        plan = case.plan()
        assert plan.status[0] == STATUS_OK, case
        out.append((case, plan))
    return out


# ----------------------------------------------------------------------------- reference cases


@pytest.mark.parametrize("k", range(len(CASES)))
def test_reference_cases(k: int) -> None:
    c = CASES[k]
    plan = plan_smooth(
        np.array(c["e0"]), np.zeros((1, 3)), np.zeros((1, 3)), w1=c["w1"], w2=c["w2"], r_s=c["r_s"], q=c["q"],
        order=c["order"], c2=c["c2"], c3=c["c3"], contact_speed=c["contact_speed"], approach=c["approach"],
        follower_velocity=c["v0"], follower_accel=c["a0"],
    )
    assert plan.status[0] == STATUS_OK
    assert abs(plan.t_i[0] - c["t_i"]) <= 1e-6
    assert abs(plan.t_f[0] - c["t_f"]) <= 1e-6
    assert abs(plan.cost[0] - c["cost"]) <= 1e-6 * c["cost"]


def test_reference_cases_do_not_depend_on_the_leader_motion() -> None:
    # the same relative problem with a moving leader (and the follower's velocity moved
    # with it) gives the same times and cost: the functional is Galilean invariant
    c = CASES[3]
    v = np.array([3.0, -1.0, 0.5])
    plan = plan_smooth(
        np.array(c["e0"]) + 5.0, np.full((1, 3), 5.0), v[None], w1=c["w1"], w2=c["w2"], r_s=c["r_s"], q=c["q"],
        order=c["order"], c2=c["c2"], c3=c["c3"], contact_speed=c["contact_speed"], approach=c["approach"],
        follower_velocity=np.array(c["v0"]) + v, follower_accel=c["a0"],
    )
    assert abs(plan.t_f[0] - c["t_f"]) <= 1e-6 and abs(plan.cost[0] - c["cost"]) <= 1e-6 * c["cost"]


@pytest.mark.parametrize(
    ("order", "c2", "c3", "t_i", "t_f", "tilt_deg"),
    [(2, 0.2, 0.0, 2.9282, 4.4587, None), (3, 0.0, 0.2, 3.3328, 5.2917, 35.8), (3, 0.0, 1.0, None, 6.497, 26.8)],
)
def test_cases_stated_in_the_design(order, c2, c3, t_i, t_f, tilt_deg) -> None:
    """Follower 6 m behind, 6 m beside and 1 m below a leader at 4 m/s, hovering."""
    plan = plan_smooth((0.0, 0.0, 0.0), np.array([[6.0, -6.0, 1.0]]), np.array([[4.0, 0.0, 0.0]]), w1=1.5, w2=1.8,
                       r_s=1.5, q=1.0, order=order, c2=c2, c3=c3)
    assert plan.status[0] == STATUS_OK
    digits = 0.5e-4 if t_i is not None else 0.5e-3
    if t_i is not None:
        assert abs(plan.t_i[0] - t_i) <= digits
    assert abs(plan.t_f[0] - t_f) <= digits
    if tilt_deg is not None:
        assert abs(math.degrees(plan.peak_tilt[0]) - tilt_deg) <= 0.05
    # with the jerk weight 1 the path stays inside the default 35° tilt limit
    assert plan.feasible[0] == (tilt_deg is not None and tilt_deg < 35.0)


# ----------------------------------------------------------------------------- path conditions


def test_boundary_and_interior_conditions(solved) -> None:
    for case, plan in solved:
        m = case.order
        t_i, t_f = plan.t_i[0], plan.t_f[0]
        eps = 1e-12 * t_f
        ts = np.array([0.0, t_i - eps, t_i + eps, t_f - eps])
        vals, phase = evaluate_paths(plan.packed, ts, relative=True, n_deriv=5)
        assert list(phase[0]) == [1, 1, 2, 2]
        v = vals[0]
        d = dock(case, ts)
        rel = v[:, 0] - d
        scale = 1.0 + np.linalg.norm(case.follower - case.leader)
        tol = 1e-9 * scale
        # t = 0: the follower's position, velocity and (order 3) acceleration
        assert np.max(np.abs(v[0, 0] - case.follower)) <= tol
        assert np.max(np.abs(v[0, 1] - case.fv)) <= tol
        if m == 3:
            assert np.max(np.abs(v[0, 2] - case.fa)) <= tol
        # the safety point at t_i, approached along d̂
        s = -case.kw["r_s"] * case.d_hat
        assert np.max(np.abs(rel[1] - s)) <= tol and np.max(np.abs(rel[2] - s)) <= tol
        # derivatives 1 … 2m−2 continuous at t_i (the relative velocity is V-shifted on both sides)
        for j in range(1, 2 * m - 1):
            assert np.max(np.abs(v[1, j] - v[2, j])) <= tol * (1.0 + np.max(np.abs(v[1, j]))), (case, j)
        # t_f: on the docking point, closing at v_c along d̂, higher derivatives zero
        assert np.max(np.abs(rel[3])) <= tol
        assert np.max(np.abs(v[3, 1] - case.velocity - case.kw["contact_speed"] * case.d_hat)) <= tol
        for j in range(2, m):
            assert np.max(np.abs(v[3, j])) <= tol


def test_order_2_reports_its_jerk_jump_and_order_3_has_none(solved) -> None:
    for case, plan in solved:
        t_i = plan.t_i[0]
        eps = 1e-12 * plan.t_f[0]
        jerk = plan.evaluate([t_i - eps, t_i + eps], order=3)[0]
        jump = float(np.linalg.norm(jerk[1] - jerk[0]))
        assert abs(plan.corner_jerk_jump[0] - jump) <= 1e-7 * (1.0 + jump)
        if case.order == 3:
            assert plan.corner_jerk_jump[0] == 0.0 and jump <= 1e-8 * (1.0 + np.abs(jerk).max())
        else:
            assert jump > 1e-6  # order 2 keeps position, velocity, acceleration continuous only


def test_energies_vanish_in_both_phases(solved) -> None:
    for case, plan in solved:
        m = case.order
        row = plan.packed[0]
        t_i, t_f = plan.t_i[0], plan.t_f[0]
        s = -case.kw["r_s"] * case.d_hat
        for lo, hi, w, q, ph in ((0.0, t_i, case.kw["w1"], case.kw["q"], 1), (t_i, t_f, case.kw["w2"], 0.0, 2)):
            t = lo + (hi - lo) * np.array([0.02, 0.3, 0.55, 0.8, 0.98])
            der, phase = rel_derivs(row, t, 2 * m)
            assert np.all(phase == ph)
            # the relative velocity of the packed path excludes V: e is relative already
            e_val = energy(der, c=case.weights, w=w, q=q, s=s if ph == 1 else np.zeros(3))
            assert np.max(np.abs(e_val)) <= 1e-9 * max(1.0, w), (case, ph, e_val)
        assert np.max(np.abs(plan.energy[0])) <= 1e-9


def test_cost_and_snap_against_quadrature(solved) -> None:
    nodes, weights = np.polynomial.legendre.leggauss(120)
    for case, plan in solved[:12]:
        row = plan.packed[0]
        t_i, t_f = plan.t_i[0], plan.t_f[0]
        s = -case.kw["r_s"] * case.d_hat
        cost = case.kw["w1"] * t_i + case.kw["w2"] * (t_f - t_i)
        snap = 0.0
        for lo, hi, q, off in ((0.0, t_i, case.kw["q"], s), (t_i, t_f, 0.0, np.zeros(3))):
            t = lo + (hi - lo) * (nodes + 1.0) / 2.0
            wq = weights * (hi - lo) / 2.0
            der, _ = rel_derivs(row, t, 5)
            integrand = q * np.sum((der[:, 0] - off) ** 2, axis=1)
            for j, c in enumerate(case.weights, start=1):
                integrand = integrand + c * np.sum(der[:, j] ** 2, axis=1)
            cost += wq @ integrand
            snap += wq @ np.sum(der[:, 4] ** 2, axis=1)
        assert abs(plan.cost[0] - cost) <= 1e-8 * cost, (case, plan.cost[0], cost)
        assert abs(plan.snap_l2[0] - math.sqrt(snap)) <= 1e-8 * math.sqrt(snap)


# ----------------------------------------------------------------------------- batching, statuses, errors


def test_batched_equals_one_by_one() -> None:
    rng = np.random.default_rng(4)
    n = 30
    for order, c2, c3 in ((2, 0.4, 0.0), (3, 0.1, 0.8)):
        followers = rng.uniform(-10.0, 10.0, (n, 3))
        leaders = rng.uniform(-30.0, 30.0, (n, 3))
        leaders[::7] = followers[::7] + rng.normal(size=(len(leaders[::7]), 3))  # some inside R_s
        vels = rng.uniform(-4.0, 4.0, (n, 3))
        fv = rng.uniform(-3.0, 3.0, (n, 3))
        fa = rng.uniform(-1.0, 1.0, (n, 3))
        approach = rng.normal(size=(n, 3))
        warm = np.full((n, 2), np.nan)
        warm[::3] = [[2.0, 3.5]]
        kw = dict(w1=1.5, w2=1.8, r_s=1.5, order=order, c2=c2, c3=c3, contact_speed=0.2, t0=4.0)
        batch = plan_smooth(followers, leaders, vels, follower_velocity=fv, follower_accel=fa, approach=approach,
                            warm_start=warm, **kw)
        assert set(batch.status.tolist()) == {STATUS_OK, STATUS_INSIDE}
        for i in range(n):
            one = plan_smooth(followers[i], leaders[i : i + 1], vels[i : i + 1], follower_velocity=fv[i],
                              follower_accel=fa[i], approach=approach[i], warm_start=warm[i : i + 1], **kw)
            assert np.array_equal(one.summary[0], batch.summary[i])
            assert np.array_equal(one.packed[0], batch.packed[i])
            assert one.status[0] == batch.status[i] and one.feasibility[0] == batch.feasibility[i]


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        (dict(order=1, c2=0.5), "order"),
        (dict(order=4, c2=0.5), "order"),
        (dict(order=2.0, c2=0.5), "order"),
        (dict(order=True, c2=0.5), "order"),
        (dict(order=2, c2=0.0), "c2"),
        (dict(order=2, c2=-1.0), "c2"),
        (dict(order=2, c2=math.nan), "c2"),
        (dict(order=3, c2=-0.1, c3=1.0), "c2"),
        (dict(order=3, c2=0.0, c3=0.0), "c3"),
        (dict(order=3, c2=0.0, c3=math.inf), "c3"),
        (dict(order=3, c2=0.0, c3=-2.0), "c3"),
        (dict(order=2, c2=0.5, c3=math.nan), "c3"),
        (dict(order=2, c2=0.5, contact_speed=-0.1), "contact_speed"),
        (dict(order=3, c2=0.0, c3=1.0, w1=0.0), "w1"),
        (dict(order=3, c2=0.0, c3=1.0, q=math.nan), "q"),
        (dict(order=3, c2=0.0, c3=1.0, r_s=-1.0), "R_s"),
    ],
)
def test_bad_weights_raise_a_typed_error_naming_them(kw, name) -> None:
    args = dict(w1=1.5, w2=1.8, r_s=1.5) | kw
    with pytest.raises(ParameterError) as err:
        plan_smooth((0.0, 0.0, 0.0), np.array([[10.0, 0.0, 0.0]]), np.zeros((1, 3)), **args)
    assert err.value.name == name
    assert name in str(err.value)


def test_bad_batch_inputs_raise() -> None:
    kw = dict(w1=1.5, w2=1.8, r_s=1.5, order=3, c2=0.0, c3=1.0)
    with pytest.raises(ParameterError) as err:
        plan_smooth((0.0, 0.0, 0.0), np.ones((2, 3)), np.zeros((2, 3)), warm_start=np.zeros((3, 2)), **kw)
    assert err.value.name == "warm_start"
    with pytest.raises(ParameterError) as err:
        plan_smooth((0.0, 0.0, 0.0), np.ones((2, 3)), np.zeros((2, 3)), phase2_only=[True], **kw)
    assert err.value.name == "phase2_only"
    with pytest.raises(ParameterError) as err:
        plan_smooth((0.0, math.nan, 0.0), np.ones((2, 3)), np.zeros((2, 3)), **kw)
    assert err.value.name == "follower"


def test_hypotheses_without_a_solution_get_a_status_not_nan() -> None:
    leaders = np.array([[10.0, 0.0, 0.0], [math.nan, 0.0, 0.0], [5.0, 5.0, 0.0], [1e300, 1e300, 0.0], [8.0, 1.0, 2.0]])
    vels = np.array([[2.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, math.inf, 0.0]])
    for order, c2, c3 in ((2, 0.3, 0.0), (3, 0.0, 1.0)):
        plan = plan_smooth((0.0, 0.0, 0.0), leaders, vels, w1=1.5, w2=1.8, r_s=1.5, order=order, c2=c2, c3=c3,
                           approach="behind", t0=2.5)
        # NaN leader, hovering leader with "behind", absurd distance, infinite velocity
        assert plan.status.tolist() == [STATUS_OK, STATUS_INVALID, STATUS_INVALID, STATUS_INVALID, STATUS_INVALID]
        assert plan.status_name(1) == "invalid" and not plan.valid[1] and not plan.feasible[1]
        assert np.all(np.isfinite(plan.summary)) and np.all(np.isfinite(plan.packed))
        for i in range(1, 5):
            assert np.all(plan.summary[i] == 0.0)
            assert plan.packed[i, 0] == 2.5 and np.all(plan.packed[i, 1:] == 0.0)


def test_nearly_repeated_modes_are_separated_within_the_stated_bound() -> None:
    # order 2 with 4 c2 q = 1 has a double root in phase 1: the weight is nudged, never NaN
    modes = smooth_modes(2, 0.25, 0.0, 1.0)
    assert 0.0 < modes.nudge <= 1e-5
    e = modes.eigenvalues[0]
    assert min(abs(a - b) for i, a in enumerate(e) for b in e[i + 1 :]) >= 1e-4 * np.max(np.abs(e))
    args = (np.zeros(3), np.array([[12.0, -5.0, 2.0]]), np.array([[3.0, 0.0, 0.0]]))
    kw = dict(w1=1.5, w2=1.8, r_s=1.5, q=1.0, order=2)
    plan = plan_smooth(*args, c2=0.25, **kw)
    assert plan.status[0] == STATUS_OK and np.all(np.isfinite(plan.packed))
    for c2 in (0.25 * (1 - 1e-3), 0.25 * (1 + 1e-3)):
        near = plan_smooth(*args, c2=c2, **kw)
        # J* is concave in the weights with c ∂J/∂c ≤ J: a relative change δ moves it by ≤ δ J
        assert abs(near.cost[0] - plan.cost[0]) <= 1.01e-3 * plan.cost[0]
        assert abs(near.t_f[0] - plan.t_f[0]) <= 1e-2
    # order 3: phase 2 has a double root when c2² = 4 c3
    modes3 = smooth_modes(3, 0.4, 0.04, 1.0)
    assert 0.0 < modes3.nudge <= 1e-5
    plan3 = plan_smooth(*args, order=3, c2=0.4, c3=0.04, w1=1.5, w2=1.8, r_s=1.5)
    assert plan3.status[0] == STATUS_OK and np.all(np.isfinite(plan3.packed))


# ----------------------------------------------------------------------------- inside R_s


def test_phase_2_alone_inside_the_safety_radius() -> None:
    rng = np.random.default_rng(8)
    for order, c2, c3 in ((2, 0.3, 0.0), (3, 0.0, 1.0), (3, 0.2, 0.5)):
        for _ in range(4):
            leader = rng.uniform(-5.0, 5.0, 3)
            e0 = rng.normal(size=3)
            e0 *= rng.uniform(0.2, 1.4) / np.linalg.norm(e0)
            follower = leader + e0
            vel = rng.uniform(-4.0, 4.0, 3)
            fv = vel + rng.uniform(-1.0, 1.0, 3)
            fa = rng.uniform(-1.0, 1.0, 3) if order == 3 else np.zeros(3)
            d_hat = -e0 / np.linalg.norm(e0)
            plan = plan_smooth(follower, leader[None], vel[None], w1=1.5, w2=1.8, r_s=1.5, order=order, c2=c2, c3=c3,
                               contact_speed=0.3, follower_velocity=fv, follower_accel=fa)
            assert plan.status[0] == STATUS_INSIDE and plan.status_name(0) == "inside"
            assert plan.t_i[0] == 0.0 and plan.energy[0, 0] == 0.0
            t_f = plan.t_f[0]
            v, phase = evaluate_paths(plan.packed, np.array([0.0, t_f * (1 - 1e-12)]), relative=True, n_deriv=3)
            assert list(phase[0]) == [2, 2]
            assert np.max(np.abs(v[0, 0, 0] - follower)) <= 1e-9 and np.max(np.abs(v[0, 0, 1] - fv)) <= 1e-9
            if order == 3:
                assert np.max(np.abs(v[0, 0, 2] - fa)) <= 1e-9
            end = leader + vel * t_f
            assert np.max(np.abs(v[0, 1, 0] - end)) <= 1e-9
            assert np.max(np.abs(v[0, 1, 1] - vel - 0.3 * d_hat)) <= 1e-9
            der, _ = rel_derivs(plan.packed[0], t_f * np.array([0.1, 0.5, 0.9]), 2 * order)
            weights = [1.0, c2] + ([c3] if order == 3 else [])
            assert np.max(np.abs(energy(der, c=weights, w=1.8, q=0.0, s=np.zeros(3)))) <= 1e-9
            # the global minimum over T: no tabled duration does better (fixed-T cost by warm starts)
            for scale in (0.5, 0.8, 1.25, 2.0):
                other = plan_smooth(follower, leader[None], vel[None], w1=1.5, w2=1.8, r_s=1.5, order=order, c2=c2,
                                    c3=c3, contact_speed=0.3, follower_velocity=fv, follower_accel=fa,
                                    warm_start=[[math.nan, t_f * scale]])
                assert other.cost[0] >= plan.cost[0] * (1 - 1e-12)


def test_a_follower_at_rest_on_the_docking_point_has_nothing_to_fly() -> None:
    plan = plan_smooth((1.0, 2.0, 3.0), np.array([[1.0, 2.0, 3.0]]), np.array([[4.0, 0.0, 0.0]]), w1=1.5, w2=1.8,
                       r_s=1.5, order=3, c2=0.0, c3=1.0, follower_velocity=(4.0, 0.0, 0.0))
    assert plan.status[0] == STATUS_INSIDE and plan.t_f[0] == 0.0 and plan.cost[0] == 0.0
    x = plan.evaluate([0.0, 1.0])[0]
    assert np.allclose(x, [[1.0, 2.0, 3.0], [5.0, 2.0, 3.0]])


# ----------------------------------------------------------------------------- re-planning


@pytest.mark.parametrize("warm", [False, True])
def test_replanning_from_the_reference_reproduces_the_plan(warm: bool) -> None:
    """Principle of optimality: the tail of the plan in force is the new optimum."""
    worst = 0.0
    for case in random_cases(21, 10):
        plan = case.plan()
        t_i, t_f = plan.t_i[0], plan.t_f[0]
        for frac in (0.1, 0.5, 0.9, 1.3, 1.7):
            tau = t_i * frac if frac < 1.0 else t_i + (t_f - t_i) * (frac - 1.0)
            x, v, a = (plan.evaluate([tau], order=k)[0, 0] for k in range(3))
            rest = [[t_i - tau, t_f - tau]] if warm else None
            again = plan_smooth(x, (case.leader + case.velocity * tau)[None], case.velocity[None],
                                docking_offset=case.offset, follower_velocity=v, follower_accel=a,
                                approach=case.d_hat, warm_start=rest, phase2_only=[tau >= t_i], t0=tau, **case.kw)
            assert again.status[0] == (STATUS_INSIDE if tau >= t_i else STATUS_OK)
            if tau < t_i:
                worst = max(worst, abs(again.t_i[0] + tau - t_i))
            worst = max(worst, abs(again.t_f[0] + tau - t_f))
            assert worst <= 1e-6, (case, frac, again.t_i[0] + tau, t_i, again.t_f[0] + tau, t_f)
            # the new plan continues the old one
            later = np.array([0.3, 0.7]) * (t_f - tau)
            assert np.max(np.abs(again.evaluate(later) - plan.evaluate(later + tau))) <= 1e-6


# ----------------------------------------------------------------------------- feasibility


def dense_peaks(plan: SmoothPlan, n: int = 40001) -> np.ndarray:
    t = np.linspace(0.0, plan.t_f[0], n)
    v, _ = evaluate_paths(plan.packed, t, relative=True, n_deriv=3)
    vel, acc = v[0, :, 1], v[0, :, 2]
    a_xy = np.linalg.norm(acc[:, :2], axis=1)
    a_z = acc[:, 2] + GRAVITY
    return np.array([np.linalg.norm(vel, axis=1).max(), np.linalg.norm(acc, axis=1).max(),
                     np.arctan2(a_xy, a_z).max(), np.hypot(a_xy, a_z).max()])


def test_sampled_peaks_agree_with_dense_sampling(solved) -> None:
    for case, plan in solved:
        dense = dense_peaks(plan)
        ours = np.array([plan.peak_speed[0], plan.peak_accel[0], plan.peak_tilt[0], plan.peak_thrust_accel[0]])
        # tilt converges slowest (~0.1 % here); the others to ~1e-4
        assert np.all(np.abs(ours - dense) <= np.array([5e-4, 5e-4, 3e-3, 5e-4]) * dense), (case, ours, dense)


def test_feasibility_flags_against_dense_sampling(solved) -> None:
    bits = (INFEASIBLE_SPEED, INFEASIBLE_ACCEL, INFEASIBLE_TILT, INFEASIBLE_THRUST)
    seen = set()
    for k, (case, plan) in enumerate(solved):
        dense = dense_peaks(plan)
        # limits 3 % above or below each dense peak, alternating: every flag both ways
        factors = np.where((np.arange(4) + k) % 2 == 0, 1.03, 0.97)
        lim = dense * factors
        lim[2] = min(lim[2], 1.5)
        limits = FollowerLimits(max_speed=lim[0], max_accel=lim[1], max_tilt=lim[2], max_thrust_accel=lim[3])
        again = case.plan(limits=limits)
        for q, bit in enumerate(bits):
            broken = dense[q] > lim[q]
            assert bool(again.feasibility[0] & bit) == broken, (case, q, dense[q], lim[q])
            seen.add((bit, broken))
        assert again.feasible[0] == (again.feasibility[0] == 0)
        assert set(again.infeasibility_names(0)) == {
            name for bit, name in zip(bits, ("InfeasibleSpeed", "InfeasibleAccel", "InfeasibleTilt",
                                              "InfeasibleThrustHigh"), strict=True) if again.feasibility[0] & bit}
    assert len(seen) == 8


def test_weight_ladder_makes_an_infeasible_path_feasible() -> None:
    # the design's order-3 case with c3 = 0.2 peaks at 35.8° tilt, beyond the default 35°
    args = ((0.0, 0.0, 0.0), np.array([[6.0, -6.0, 1.0]]), np.array([[4.0, 0.0, 0.0]]))
    kw = dict(w1=1.5, w2=1.8, r_s=1.5, order=3, c2=0.0, c3=0.2)
    plain = plan_smooth(*args, **kw)
    assert plain.feasibility[0] & INFEASIBLE_TILT and plain.weight_factor[0] == 1.0
    auto = plan_smooth(*args, weight_auto=True, **kw)
    assert auto.feasible[0]
    factor = auto.weight_factor[0]
    assert factor in (2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
    # exactly the plan with the raised weight, and the lower rung was not feasible
    direct = plan_smooth(*args, **(kw | dict(c3=0.2 * factor)))
    assert abs(direct.t_f[0] - auto.t_f[0]) <= 1e-12 and abs(direct.cost[0] - auto.cost[0]) <= 1e-12 * direct.cost[0]
    lower = plan_smooth(*args, **(kw | dict(c3=0.2 * factor / 2.0)))
    assert not lower.feasible[0]
    # a feasible hypothesis keeps factor 1; an impossible one ends at the top of the ladder
    tight = FollowerLimits(max_tilt=math.radians(2.0))
    both = plan_smooth(args[0], np.array([[6.0, -6.0, 1.0], [40.0, -40.0, 0.0]]), np.array([[4.0, 0, 0], [4.0, 0, 0]]),
                       weight_auto=True, limits=tight, **kw)
    assert both.weight_factor[1] == 64.0 and not both.feasible[1]
    relaxed = plan_smooth(*args, weight_auto=True, **(kw | dict(c3=1.0)))
    assert relaxed.weight_factor[0] == 1.0 and relaxed.feasible[0]


# ----------------------------------------------------------------------------- interface


def test_the_plan_offers_the_order_1_interface() -> None:
    order1 = plan_interception((0.0, 0.0, 0.0), np.array([[10.0, 4.0, 0.0]]), np.array([[3.0, 0.0, 0.0]]),
                               w1=1.5, w2=1.8, r_s=1.5)
    smooth = plan_smooth((0.0, 0.0, 0.0), np.array([[10.0, 4.0, 0.0], [8.0, -2.0, 1.0]]),
                         np.array([[3.0, 0.0, 0.0], [3.0, 0.0, 0.0]]), w1=1.5, w2=1.8, r_s=1.5, order=3, c2=0.0,
                         c3=1.0, t0=7.0)
    names = ["t0", "t_i", "t_f", "cost", "snap_l2", "status", "feasibility", "valid", "feasible", "peak_speed",
             "peak_accel", "peak_tilt", "peak_thrust_accel", "start_speed_jump", "corner_speed_jump",
             "corner_jerk_jump", "initial_rel_speed", "separation", "packed"]
    for name in names:
        a, b = getattr(order1, name), getattr(smooth, name)
        assert type(a) is type(b), name
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and a.shape[1:] == b.shape[1:], name
    assert isinstance(order1, InterceptionPlan) and len(smooth) == 2
    assert smooth.start_speed_jump.tolist() == [0.0, 0.0]
    assert smooth.weight_factor.tolist() == [1.0, 1.0] and smooth.energy.shape == (2, 2)
    assert np.allclose(smooth.initial_rel_speed, 3.0)
    one = smooth.take(1)
    assert len(one) == 1 and one.t0 == 7.0 and one.t_f[0] == smooth.t_f[1]
    t = np.array([0.0, 1.0, smooth.t_f[1] + 1.0])
    for order in range(5):
        assert np.array_equal(one.evaluate(t, order=order)[0], smooth.evaluate(t, order=order)[1])
    assert one.phase(t)[0].tolist() == [1, 1 if smooth.t_i[1] > 1.0 else 2, 3]
    with pytest.raises(ParameterError):
        smooth.evaluate(t, order=5)
    bare = plan_smooth((0.0, 0.0, 0.0), np.array([[10.0, 4.0, 0.0]]), np.array([[3.0, 0.0, 0.0]]), w1=1.5, w2=1.8,
                       r_s=1.5, order=3, c2=0.0, c3=1.0, paths=False)
    assert bare.packed is None and np.array_equal(bare.summary[0], smooth.summary[0])
    with pytest.raises(ValueError, match="paths=False"):
        bare.evaluate([0.0])


# ----------------------------------------------------------------------------- command line


def test_plan_command_smooth_json(capsys: pytest.CaptureFixture[str]) -> None:
    from workbench.cli import main

    args = ["plan", "--follower", "0,0,0", "--leader", "6,-6,1", "--leader-velocity", "4,0,0", "--json"]
    assert main(args + ["--order", "3", "--c2", "0", "--c3", "0.2"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["order"] == 3 and report["status"] == "ok"
    assert abs(report["t_i"] - 3.3328) <= 5e-5 and abs(report["t_f"] - 5.2917) <= 5e-5
    assert report["infeasible"] == ["InfeasibleTilt"] and not report["feasible"]
    direct = plan_smooth((0.0, 0.0, 0.0), np.array([[6.0, -6.0, 1.0]]), np.array([[4.0, 0.0, 0.0]]), w1=1.5, w2=1.8,
                         r_s=1.5, order=3, c2=0.0, c3=0.2)
    assert report["cost"] == float(direct.cost[0])  # the full functional
    assert np.allclose(report["dock_point"], [6.0 + 4.0 * report["t_f"], -6.0, 1.0])
    # follower state and closing speed reach the planner; the LOS is taken at the plan's start
    extra = ["--order", "2", "--c2", "0.3", "--contact-speed", "0.4", "--follower-velocity", "1,2,0",
             "--follower-accel", "0,0,5"]
    assert main(args + extra) == 0
    report = json.loads(capsys.readouterr().out)
    d_hat = np.array([6.0, -6.0, 1.0]) / np.linalg.norm([6.0, -6.0, 1.0])
    assert np.allclose(report["contact_velocity"], 0.4 * d_hat, atol=1e-9)
    direct = plan_smooth((0.0, 0.0, 0.0), np.array([[6.0, -6.0, 1.0]]), np.array([[4.0, 0.0, 0.0]]), w1=1.5, w2=1.8,
                         r_s=1.5, order=2, c2=0.3, contact_speed=0.4, follower_velocity=(1.0, 2.0, 0.0))
    assert report["t_f"] == float(direct.t_f[0])
    # order 1 keeps its report (and now sees the follower's velocity in its start jump)
    assert main(args + ["--follower-velocity", "1,2,0"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert "paper" in one and "order" not in one


def test_plan_command_smooth_errors(capsys: pytest.CaptureFixture[str]) -> None:
    from workbench.cli import main

    args = ["plan", "--follower", "0,0,0", "--leader", "6,-6,1", "--leader-velocity", "4,0,0"]
    assert main(args + ["--order", "2", "--c2", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "c2 = 0.0" in err[0]
    with pytest.raises(SystemExit) as stop:
        main(args + ["--order", "4"])
    assert stop.value.code == 2
    assert main(args + ["--order", "3"]) == 0
    assert "order" in capsys.readouterr().out


@pytest.mark.parametrize("order", [2, 3])
def test_rows_split_over_threads_are_bit_for_bit_one_call(order: int) -> None:
    """`parallel=True` plans contiguous blocks of rows on the pool's threads; every output
    bit must be that of one serial call, for shared and per-row follower states and
    approach vectors, warm starts (some rows without), phase-2-only rows and the weight
    ladder."""
    from workbench.planning.smooth import plan_smooth

    rng = np.random.default_rng(order)
    n = 97  # odd: the blocks differ in size
    leaders = rng.uniform(-30.0, 30.0, (n, 3))
    leaders[::13] = rng.uniform(-0.5, 0.5, (len(leaders[::13]), 3))  # some inside R_s
    vels = rng.uniform(-5.0, 5.0, (n, 3))
    warm = np.where(rng.random((n, 1)) < 0.5, np.nan, rng.uniform(0.5, 6.0, (n, 2)) + [[0.0, 1.0]])
    kw: dict[str, Any] = dict(w1=1.5, w2=1.8, r_s=1.5, order=order, c2=0.3 if order == 2 else 0.0,
                              c3=1.0 if order == 3 else 0.0, weight_auto=True)
    cases: list[dict[str, Any]] = [
        dict(follower=(0.0, 0.0, 0.0), approach="los"),
        dict(follower=rng.normal(0.0, 2.0, (n, 3)), follower_velocity=rng.normal(0.0, 1.0, (n, 3)),
             follower_accel=rng.normal(0.0, 1.0, (n, 3)), approach=rng.normal(size=(n, 3)), warm_start=warm),
        dict(follower=(1.0, -2.0, 0.5), approach="behind", phase2_only=rng.random(n) < 0.2),
    ]
    for case in cases:
        follower = case.pop("follower")
        one = plan_smooth(follower, leaders, vels, parallel=False, **kw, **case)
        split = plan_smooth(follower, leaders, vels, parallel=True, **kw, **case)
        assert one.packed is not None and split.packed is not None
        assert np.count_nonzero(one.valid) > n // 2
        for name in ("summary", "status", "feasibility", "packed"):
            np.testing.assert_array_equal(getattr(split, name).view(np.uint8), getattr(one, name).view(np.uint8))
    with pytest.raises(ParameterError, match="parallel"):
        plan_smooth((0.0, 0.0, 0.0), leaders, vels, parallel="yes", **kw)
