"""The sympy derivation (workbench.planning.symbolic) against independent numeric facts.

* the derivation's own identities hold, and its verifier can tell a false one;
* the phase-1 solution satisfies its Euler–Lagrange equation, its boundary
  conditions and the corner condition, re-checked here symbolically;
* the lambdified closed forms equal the numeric planner (to 1e-10 relative);
* J* and the snap norms equal numerical quadrature along the derived path;
* the paper-literal closed form is the root of eqs 9–14 that scipy finds;
* the derivation and its printed text come from the same steps, and every
  identity is still recorded.

The smooth paths (orders 2 and 3) are tested in tests/test_symbolic_smooth.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mpmath
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad
from scipy.optimize import OptimizeResult, root

from workbench.errors import ParameterError
from workbench.planning import STATUS_OK, plan_interception
from workbench.planning.symbolic import (
    Derivation,
    PlannerFunctions,
    _check,
    derivation_text,
    derive,
    lambdified,
)

REL = 1e-10


@pytest.fixture(scope="module")
def d() -> Derivation:
    return derive()


@pytest.fixture(scope="module")
def fns() -> PlannerFunctions:
    return lambdified()


def _rel_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.abs(a - b) / np.maximum(np.abs(b), 1e-300)


# ----------------------------------------------------------------------------- derivation


def test_every_derivation_check_passes(d: Derivation) -> None:
    failed = [c.name for c in d.checks if not c.passed]
    assert not failed
    assert len(d.checks) >= 30
    # most identities are proved, not just sampled
    assert sum(c.method == "symbolic" for c in d.checks) >= 20


def test_verifier_rejects_false_identities(d: Derivation) -> None:
    # numeric fallback must not rubber-stamp: sqrt(w1) != w1, and an identity off by 1e-12
    assert not _check("false", sp.sqrt(d.w1), d.w1).passed
    assert not _check("false, tiny", d.cost, d.cost * (1 + sp.Rational(1, 10**12)), numeric_only=True).passed
    assert _check("true", d.cost, d.cost, numeric_only=True).passed


def test_phase1_solution_satisfies_el_and_boundary_conditions(d: Derivation) -> None:
    t, t_i, q, u0, w1 = d.t, d.t_i, d.q, d.u0, d.w1
    rho = d.phase1_radius
    # EL of phase 1: 2 q u − 2 ü = 0
    el = d.euler_lagrange_1.lhs.subs(d.u(t), rho).doit()
    assert sp.simplify(el.rewrite(sp.exp)) == 0
    assert sp.simplify(rho.subs(t, 0) - u0) == 0
    assert rho.subs(t, t_i) == 0
    # the 3-D phase-1 path u0·ρ/|u0| obeys each axis' EL equation too
    u0k = sp.Symbol("u0k", real=True)
    uk = u0k * rho / u0
    assert sp.simplify((sp.diff(uk, t, 2) - q * uk).rewrite(sp.exp)) == 0
    # H1 = u̇² − w1 − q u² is constant on the path and vanishes at the optimal t_i
    h1 = sp.diff(rho, t) ** 2 - w1 - q * rho**2
    assert sp.simplify(sp.diff(h1, t).rewrite(sp.exp)) == 0
    assert sp.simplify(h1.subs(t_i, d.t_i_closed).rewrite(sp.exp)) == 0
    # |u̇(t_i)| = √w1 at the optimal t_i
    end_speed_sq = sp.diff(rho, t).subs(t, t_i) ** 2
    assert sp.simplify(end_speed_sq.subs(t_i, d.t_i_closed) - w1) == 0


def test_phase2_transversality(d: Derivation) -> None:
    assert sp.simplify(d.phase2_duration - d.r_s / sp.sqrt(d.w2)) == 0
    assert sp.simplify(d.phase2_speed - sp.sqrt(d.w2)) == 0
    assert sp.simplify(d.t_f_closed - d.t_i_closed - d.r_s / sp.sqrt(d.w2)) == 0


def test_euler_lagrange_per_phase_vs_paper_sum(d: Derivation) -> None:
    t, q = d.t, d.q
    # each phase's own equation: ü = q u and ë = 0; the paper's sum gives ü = (q/2) u
    assert sp.simplify(d.euler_lagrange_1.lhs - (2 * q * d.u(t) - 2 * d.u(t).diff(t, 2))) == 0
    assert sp.simplify(d.euler_lagrange_2.lhs + 2 * d.e(t).diff(t, 2)) == 0
    assert sp.simplify(d.paper_summed_el.lhs - (2 * q * d.u(t) - 4 * d.u(t).diff(t, 2))) == 0
    # the paper's family grows at √(q/2) (1/√2 for q = 1), not at the true √q
    gen_sum = d.general_paper_summed.rhs
    assert sp.simplify(sp.diff(gen_sum, t, 2) - q / 2 * gen_sum) == 0
    gen1 = d.general_1.rhs
    assert sp.simplify(sp.diff(gen1, t, 2) - q * gen1) == 0


def test_derivation_text_is_complete(d: Derivation) -> None:
    text = derivation_text()
    for k in range(1, 9):
        assert f"\n{k}. " in text
    assert "FAILED" not in text
    assert "asinh" in text and "coth" in text
    assert derivation_text(unicode=False).isascii()


# Every identity the order-1 derivation recorded before it was split into steps.
_ORDER1_CHECKS = (
    "paper's family (eq 7) solves the correctly summed eq 5",
    "paper's family does not solve printed eq 6 (sign typo)",
    "phase-1 general solution satisfies its EL equation",
    "phase-2 general solution satisfies its EL equation",
    "H1 constant along phase-1 extremals",
    "H2 constant along phase-2 extremals",
    "transversality T2 equals argmin of phase-2 cost",
    "phase-2 optimal cost is 2 R_s sqrt(w2)",
    "phase-1 BC solution equals u0 sinh(√q(t_i−t))/sinh(√q t_i)",
    "phase-1 path satisfies ü = q u",
    "phase-1 path: ρ(0) = |u0|",
    "phase-1 path: ρ(t_i) = 0",
    "H1 on the phase-1 path is q|u0|²/sinh²(√q t_i) − w1",
    "|u̇(t_i)| = √w1 at the corner",
    "sinh(√q t_i) = |u0|√(q/w1)",
    "∫L1 dt along the path = w1 t_i + √q|u0|² coth(√q t_i)",
    "dJ1/dt_i = 0 at the corner-condition t_i",
    "J* explicit = coth-form J* at the optimal t_i",
    "snap = q² u in phase 1",
    "∫|snap|² dt = q³w1(sinh 2a/(4√q) − t_i/2)",
    "∫|snap|² explicit form",
    "∫|snap|² explicit = q^(5/2) w1 (S√(1+S²) − asinh S)/2",
    "∫|snap| dt = q^(3/2)|u0| tanh(a/2)",
    "∫|snap| explicit form",
    "q = 1: ∫|snap| = √(w1+|u0|²) − √w1",
    "initial relative speed √(w1 + q|u0|²)",
    "initial acceleration q|u0|",
    *(f"paper-literal closed form satisfies eq {k}" for k in range(9, 15)),
    "paper-literal phase 1 is −K sinh((t_i−t)/√2)",
    "paper-literal phase 2 is R_s sinh((t−t_i)/√2)/sinh(T2/√2) − R_s",
)


def test_every_identity_is_still_recorded_in_order(d: Derivation) -> None:
    assert tuple(c.name for c in d.checks) == _ORDER1_CHECKS


def test_derivation_and_text_come_from_the_same_steps(d: Derivation) -> None:
    assert len(d.steps) == 8
    assert d.checks == tuple(c for step in d.steps for c in step.checks)
    text = derivation_text()
    assert text.startswith("\n".join(d.intro) + "\n\n1. ")
    for k, step in enumerate(d.steps, 1):
        assert f"\n{k}. {step.title}\n" in text
        for line in step.text_lines(k):
            assert line in text
    # the steps print the derivation's own results (the same objects, not copies)
    shown = [e.value for step in d.steps for e in step.entries if e.value is not None]
    assert any(v is d.lagrangian_1 for v in shown) and any(v is d.t_i_closed for v in shown)
    assert any(v is d.cost for v in shown) and any(v is d.paper_existence for v in shown)
    for k, c in enumerate(d.checks, 1):
        assert f"{k:2d}. [ok, {c.method}] {c.name}" in text


def test_derivation_text_rejects_unknown_orders() -> None:
    with pytest.raises(ParameterError, match="order"):
        derivation_text(orders=(1, 4))


def test_derive_is_cached() -> None:
    assert derive() is derive()
    assert lambdified() is lambdified()


# ----------------------------------------------------------------------------- vs planner


def _random_los_batch(
    rng: np.random.Generator, n: int, r_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Follower, leaders, leader velocities and |u0| for n los hypotheses outside R_s."""
    follower = rng.uniform(-20.0, 20.0, 3)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    sep = r_s + rng.uniform(0.3, 40.0, n)
    leaders = follower - sep[:, None] * direction
    vels = rng.uniform(-6.0, 6.0, (n, 3))
    # los: d̂ = −e0/|e0|, s = −R_s d̂ lies on the segment, so |u0| = |e0| − R_s
    return follower, leaders, vels, sep - r_s


@pytest.mark.parametrize("q", [1.0, 0.25, 2.0, 0.05, 7.0])
def test_lambdified_equals_planner(fns: PlannerFunctions, q: float) -> None:
    rng = np.random.default_rng(int(q * 1000) + 11)
    for _ in range(8):
        w1, w2 = rng.uniform(0.2, 5.0, 2)
        r_s = rng.uniform(0.5, 3.0)
        follower, leaders, vels, u0 = _random_los_batch(rng, 64, r_s)
        plan = plan_interception(follower, leaders, vels, w1=w1, w2=w2, r_s=r_s, q=q, approach="los")
        assert np.all(plan.status == STATUS_OK)
        args = (u0, w1, w2, r_s, q)
        assert np.max(_rel_err(plan.t_i, fns.t_i(*args))) < REL
        assert np.max(_rel_err(plan.t_f, fns.t_f(*args))) < REL
        assert np.max(_rel_err(plan.cost, fns.cost(*args))) < REL
        assert np.max(_rel_err(plan.snap_l2, fns.snap_l2(*args))) < REL
        assert np.max(_rel_err(plan.snap_l1, fns.snap_l1(*args))) < REL
        assert np.max(_rel_err(plan.initial_rel_speed, fns.initial_speed(*args))) < REL
        assert np.max(_rel_err(plan.peak_accel, fns.initial_accel(*args))) < REL


def test_lambdified_equals_planner_small_separations(fns: PlannerFunctions) -> None:
    # |u0| from 1e-6 m up: exercises the small-argument branches of both codes
    rng = np.random.default_rng(5)
    r_s, w1, w2, q = 1.5, 1.5, 1.8, 1.0
    u0 = np.geomspace(1e-6, 1.0, 200)
    direction = rng.normal(size=(u0.size, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    follower = np.zeros(3)
    leaders = follower - (r_s + u0)[:, None] * direction
    still = np.zeros_like(leaders)
    plan = plan_interception(follower, leaders, still, w1=w1, w2=w2, r_s=r_s, q=q, approach="los")
    # |u0| itself is only known to ~1e-16·|e0| after the planner's subtraction
    u0_planner = np.linalg.norm(follower - leaders, axis=1) - r_s
    args = (u0_planner, w1, w2, r_s, q)
    assert np.max(_rel_err(plan.t_i, fns.t_i(*args))) < 1e-9
    assert np.max(_rel_err(plan.cost, fns.cost(*args))) < 1e-12
    assert np.max(_rel_err(plan.snap_l2, fns.snap_l2(*args))) < 1e-9
    assert np.max(_rel_err(plan.snap_l1, fns.snap_l1(*args))) < 1e-9


def test_degenerate_u0_zero(fns: PlannerFunctions) -> None:
    args = (np.zeros(3), 1.5, 1.8, 1.5, np.array([0.25, 1.0, 2.0]))
    assert np.all(fns.t_i(*args) == 0.0)
    np.testing.assert_allclose(fns.cost(*args), 2 * 1.5 * math.sqrt(1.8), rtol=1e-15)
    assert np.all(fns.snap_l2(*args) == 0.0) and np.all(fns.snap_l1(*args) == 0.0)
    np.testing.assert_allclose(fns.initial_speed(*args), math.sqrt(1.5), rtol=1e-15)


def test_snap_series_branch_matches_high_precision(d: Derivation, fns: PlannerFunctions) -> None:
    f = sp.lambdify((d.u0, d.w1, d.w2, d.r_s, d.q), sp.sqrt(d.snap_sq), modules="mpmath")
    with mpmath.workdps(60):
        for u0 in (1e-5, 1e-3, 0.02, 0.0499, 0.0501, 0.3, 3.0):
            for q in (0.25, 1.0, 2.0):
                exact = float(f(*(mpmath.mpf(v) for v in (u0, 1.5, 1.8, 1.5, q))))
                got = float(fns.snap_l2(u0, 1.5, 1.8, 1.5, q))
                assert abs(got - exact) <= 1e-12 * exact


# ----------------------------------------------------------------------------- quadrature


def _path_functions(d: Derivation) -> tuple[Callable[..., float], Callable[..., float]]:
    """ρ(t), ρ̇(t) of phase 1 as float functions of (t, |u0|, q, t_i)."""
    args = (d.t, d.u0, d.q, d.t_i)
    rho = sp.lambdify(args, d.phase1_radius, modules="math")
    rho_dot = sp.lambdify(args, sp.diff(d.phase1_radius, d.t), modules="math")
    return rho, rho_dot


def test_cost_and_snap_norms_equal_quadrature(d: Derivation, fns: PlannerFunctions) -> None:
    rho, rho_dot = _path_functions(d)
    rng = np.random.default_rng(17)
    for _ in range(40):
        u0 = rng.uniform(0.2, 40.0)
        w1, w2 = rng.uniform(0.2, 5.0, 2)
        r_s = rng.uniform(0.5, 3.0)
        q = float(rng.choice([0.25, 1.0, 2.0, rng.uniform(0.05, 4.0)]))
        args = (u0, w1, w2, r_s, q)
        ti = float(fns.t_i(*args))
        tf = float(fns.t_f(*args))
        opts = dict(epsabs=0.0, epsrel=1e-13, limit=200)
        j1, _ = quad(lambda t: w1 + rho_dot(t, u0, q, ti) ** 2 + q * rho(t, u0, q, ti) ** 2, 0.0, ti, **opts)
        # phase 2 numerically too: straight line s → 0 in time tf − ti
        speed2 = r_s / (tf - ti)
        j2, _ = quad(lambda t: w2 + speed2**2, ti, tf, **opts)
        assert abs(j1 + j2 - fns.cost(*args)) <= 1e-10 * fns.cost(*args)
        # snap = d⁴ρ/dt⁴ = q² ρ ≥ 0 along û
        s2, _ = quad(lambda t: (q**2 * rho(t, u0, q, ti)) ** 2, 0.0, ti, **opts)
        s1, _ = quad(lambda t: q**2 * rho(t, u0, q, ti), 0.0, ti, **opts)
        assert abs(math.sqrt(s2) - fns.snap_l2(*args)) <= 1e-10 * fns.snap_l2(*args)
        assert abs(s1 - fns.snap_l1(*args)) <= 1e-10 * fns.snap_l1(*args)
        assert abs(-rho_dot(0.0, u0, q, ti) - fns.initial_speed(*args)) <= 1e-10 * fns.initial_speed(*args)
        assert abs(-rho_dot(ti, u0, q, ti) - math.sqrt(w1)) <= 1e-10 * math.sqrt(w1)


def test_planner_path_snap_equals_quadrature(fns: PlannerFunctions) -> None:
    # the planner's own evaluated path (order 4) integrates to the lambdified norm
    rng = np.random.default_rng(23)
    r_s, w1, w2 = 1.2, 2.0, 0.7
    for q in (0.25, 1.0, 2.0):
        follower, leaders, vels, u0 = _random_los_batch(rng, 5, r_s)
        plan = plan_interception(follower, leaders, vels, w1=w1, w2=w2, r_s=r_s, q=q, approach="los")
        for i in range(5):
            ti = float(plan.t_i[i])
            snap = lambda t: float(np.sum(plan.take(i).evaluate(np.array([t]), order=4)[0, 0] ** 2))
            s2, _ = quad(snap, 0.0, ti * (1 - 1e-15), epsabs=0.0, epsrel=1e-12, limit=200)
            expected = float(fns.snap_l2(u0[i], w1, w2, r_s, q))
            assert abs(math.sqrt(s2) - expected) <= 1e-9 * expected


# ----------------------------------------------------------------------------- paper-literal

_K = 1.0 / math.sqrt(2.0)
# the standard initial guess (C1, C2, C3, C4, t_i, t_f) of the general root solve
_GUESS = np.array([-1.0, 1.0, -1.0, 1.0, 2.0, 2.0])


def _paper_residuals(x: np.ndarray, u0: float, w1: float, w2: float, r_s: float) -> np.ndarray:
    """Eqs 9–14 (eq 9's sign and eq 12's exponent corrected), relative coordinates along the approach axis."""
    c1, c2, c3, c4, ti, tf = x
    e0 = -(r_s + u0)
    ex = np.exp
    return np.array(
        [
            c1 + c2 - r_s - e0,  # 9
            c1 * ex(-_K * ti) + c2 * ex(_K * ti),  # 10
            c3 * ex(-_K * ti) + c4 * ex(_K * ti),  # 11
            c3 * ex(-_K * tf) + c4 * ex(_K * tf) - r_s,  # 12
            2.0 * c4 * ex(_K * tf) - r_s - math.sqrt(2.0 * w2),  # 13
            2.0 * (c2**2 - c4**2) * ex(math.sqrt(2.0) * ti) - (w1 - w2),  # 14
        ]
    )


def _root(u0: float, w1: float, w2: float, r_s: float, x0: np.ndarray) -> OptimizeResult:
    return root(_paper_residuals, x0, args=(u0, w1, w2, r_s), method="hybr", options={"xtol": 1e-13})


def _paper_case(rng: np.random.Generator, u0_max: float) -> tuple[float, float, float, float]:
    """Random (|u0|, w1, w2, R_s) inside the paper-literal existence region."""
    while True:
        w1, w2 = rng.uniform(0.2, 5.0, 2)
        r_s = rng.uniform(0.5, 3.0)
        if r_s**2 < 2 * w1 and r_s**2 < 2 * w2:
            return float(rng.uniform(0.05, u0_max)), float(w1), float(w2), float(r_s)


def test_paper_literal_closed_form_is_the_root_from_standard_guess(fns: PlannerFunctions) -> None:
    rng = np.random.default_rng(31)
    converged = 0
    n = 150
    for _ in range(n):
        u0, w1, w2, r_s = _paper_case(rng, 10.0)
        sol = _root(u0, w1, w2, r_s, _GUESS)
        if not sol.success:
            continue
        converged += 1
        # wherever hybr converges from the standard guess, it converges to the closed form
        assert abs(sol.x[4] - fns.paper_t_i(u0, w1, w2, r_s, 1.0)) <= 1e-9 * sol.x[4]
        assert abs(sol.x[5] - fns.paper_t_f(u0, w1, w2, r_s, 1.0)) <= 1e-9 * sol.x[5]
    # for |u0| ≤ 10 m the standard guess almost always converges; beyond ~13 m it often
    # does not (see the next test)
    assert converged >= 0.95 * n


def test_paper_literal_closed_form_is_the_root_by_continuation(fns: PlannerFunctions) -> None:
    # large separations: continue the root in |u0| from the standard guess
    rng = np.random.default_rng(37)
    for _ in range(60):
        u0, w1, w2, r_s = _paper_case(rng, 40.0)
        x = _GUESS.copy()
        for uu in np.geomspace(min(1.0, u0), u0, 12):
            sol = _root(float(uu), w1, w2, r_s, x)
            assert sol.success
            x = sol.x
        assert abs(x[4] - fns.paper_t_i(u0, w1, w2, r_s, 1.0)) <= 1e-9 * x[4]
        assert abs(x[5] - fns.paper_t_f(u0, w1, w2, r_s, 1.0)) <= 1e-9 * x[5]
        assert np.max(np.abs(_paper_residuals(x, u0, w1, w2, r_s))) < 1e-9 * (1 + u0)


def test_paper_literal_closed_form_solves_eqs_9_to_14_symbolically(d: Derivation) -> None:
    # inside the existence region, w = (R_s² + δ)/2 with δ > 0
    d1, d2 = sp.symbols("delta1 delta2", positive=True)
    region = {d.w1: (d.r_s**2 + d1) / 2, d.w2: (d.r_s**2 + d2) / 2}
    for eq in d.paper_equations:
        res = (eq.lhs - eq.rhs).subs(d.paper_solution).subs(region)
        assert sp.simplify(sp.expand(res.rewrite(sp.exp).rewrite(sp.log))) == 0


def test_paper_literal_nan_outside_existence_region(fns: PlannerFunctions) -> None:
    # R_s² ≥ 2 w2, then R_s² ≥ 2 w1 (the condition the paper does not state)
    for w1, w2 in ((2.0, 1.0), (1.0, 2.0), (1.125, 3.0)):
        assert np.isnan(fns.paper_t_i(3.0, w1, w2, 1.5, 1.0))
        assert np.isnan(fns.paper_t_f(3.0, w1, w2, 1.5, 1.0))
        assert np.isnan(fns.paper_cost(3.0, w1, w2, 1.5, 1.0))
    assert np.isfinite(fns.paper_t_f(3.0, 1.5, 1.8, 1.5, 1.0))  # the paper's own values


def test_paper_cost_is_quadrature_and_exceeds_corrected(fns: PlannerFunctions) -> None:
    rng = np.random.default_rng(41)
    for _ in range(40):
        u0, w1, w2, r_s = _paper_case(rng, 8.0)
        sol = _root(u0, w1, w2, r_s, _GUESS)
        if not sol.success:
            continue
        c1, c2, c3, c4, ti, tf = sol.x
        e1 = lambda t: c1 * math.exp(-_K * t) + c2 * math.exp(_K * t) - r_s
        de1 = lambda t: _K * (-c1 * math.exp(-_K * t) + c2 * math.exp(_K * t))
        de2 = lambda t: _K * (-c3 * math.exp(-_K * t) + c4 * math.exp(_K * t))
        opts = dict(epsabs=0.0, epsrel=1e-13, limit=200)
        # the paper's functional is the corrected one with q = 1 and s = −R_s on the axis
        j1, _ = quad(lambda t: w1 + de1(t) ** 2 + (e1(t) + r_s) ** 2, 0.0, ti, **opts)
        j2, _ = quad(lambda t: w2 + de2(t) ** 2, ti, tf, **opts)
        paper = float(fns.paper_cost(u0, w1, w2, r_s, 1.0))
        assert abs(j1 + j2 - paper) <= 1e-9 * paper
        assert fns.cost(u0, w1, w2, r_s, 1.0) < paper


def test_paper_literal_at_u0_zero_is_finite(fns: PlannerFunctions) -> None:
    assert fns.paper_t_i(0.0, 1.5, 1.8, 1.5, 1.0) == 0.0
    assert np.isfinite(fns.paper_cost(0.0, 1.5, 1.8, 1.5, 1.0))
