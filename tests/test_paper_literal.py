"""Paper-literal mode: closed form = root solve of eqs 9–14, and it never beats J*."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.planning import plan_interception
from workbench.planning.paper_literal import (
    functional_value,
    interception_relative,
    paper_literal_closed_form,
    paper_literal_plan,
    paper_literal_relative,
    paper_literal_residuals,
    paper_literal_root_solve,
)
from workbench.planning.reference import S_PHASE1_OFFSET


def valid_cases(n: int, seed: int) -> list[tuple[float, float, float, float]]:
    rng = np.random.default_rng(seed)
    out: list[tuple[float, float, float, float]] = []
    while len(out) < n:
        w1, w2, rs, sep = rng.uniform(0.3, 5), rng.uniform(0.3, 5), rng.uniform(0.3, 2.5), rng.uniform(2, 40)
        if rs * rs < 2 * min(w1, w2) and sep > rs:
            out.append((w1, w2, rs, sep))
    return out


def test_closed_form_solves_the_six_equations() -> None:
    for w1, w2, rs, sep in valid_cases(200, 1):
        ok, ti, tf, c, _ = paper_literal_closed_form(sep - rs, w1=w1, w2=w2, r_s=rs)
        assert ok[0]
        x = np.concatenate([c[0], [ti[0], tf[0]]])
        res = paper_literal_residuals(x, xi0=-sep, w1=w1, w2=w2, r_s=rs)
        assert np.abs(res).max() < 1e-9 * (1 + np.abs(x).max())


def test_closed_form_equals_general_root_solve() -> None:
    """From the documented initial guess hybr converges on most cases; every converged root is ours."""
    cases = valid_cases(200, 2)
    converged = 0
    for w1, w2, rs, sep in cases:
        ok, x = paper_literal_root_solve(-sep, w1=w1, w2=w2, r_s=rs)
        if not ok:
            continue
        converged += 1
        _, ti, tf, c, _ = paper_literal_closed_form(sep - rs, w1=w1, w2=w2, r_s=rs)
        np.testing.assert_allclose(x[4:], [ti[0], tf[0]], rtol=1e-8)
        np.testing.assert_allclose(x[:4], c[0], rtol=1e-7, atol=1e-9)
    assert converged >= 0.7 * len(cases)


def test_root_solve_with_continuation_reaches_every_case() -> None:
    for w1, w2, rs, sep in valid_cases(60, 3):
        ok, x = paper_literal_root_solve(-sep, w1=w1, w2=w2, r_s=rs, continuation=True)
        assert ok
        _, ti, tf, c, _ = paper_literal_closed_form(sep - rs, w1=w1, w2=w2, r_s=rs)
        np.testing.assert_allclose(x[4:], [ti[0], tf[0]], rtol=1e-8)


def test_no_solution_outside_the_region() -> None:
    ok, ti, tf, _, reason = paper_literal_closed_form([5.0], w1=1.5, w2=1.0, r_s=1.5)
    assert not ok[0] and "2·w2" in reason[0] and ti[0] == 0 and tf[0] == 0
    ok, *_, reason = paper_literal_closed_form([5.0], w1=1.0, w2=3.0, r_s=1.5)
    assert not ok[0] and "2·w1" in reason[0]
    plan = paper_literal_plan([0, 0, 0], [[1, 0, 0]], [[4, 0, 0]], w1=1.5, w2=1.8, r_s=1.5)
    assert not plan.exists[0]
    assert np.all(plan.evaluate(np.linspace(0, 3, 7)) == plan.evaluate(np.linspace(0, 3, 7)))


@pytest.mark.parametrize("sep", [3.0, 6.0, 10.0, 20.0, 40.0])
def test_corrected_cost_is_lower_than_paper_literal(sep: float) -> None:
    follower, leader, v = np.zeros(3), np.array([[sep, 0.0, 0.0]]) / math.sqrt(1) , np.array([[4.0, 0, 0]])
    w1, w2, rs = 1.5, 1.8, 1.5
    lit = paper_literal_plan(follower, leader, v, w1=w1, w2=w2, r_s=rs)
    ours = plan_interception(follower, leader, v, w1=w1, w2=w2, r_s=rs)
    x = lit.evaluate([0.0, lit.t_i[0], lit.t_f[0]])[0]
    np.testing.assert_allclose(x[0], follower, atol=1e-9)
    np.testing.assert_allclose(x[1], leader[0] + v[0] * lit.t_i[0] - [rs, 0, 0], atol=1e-9)
    np.testing.assert_allclose(x[2], leader[0] + v[0] * lit.t_f[0], atol=1e-9)
    j_lit = functional_value(paper_literal_relative(lit, 0), t_i=lit.t_i[0], t_f=lit.t_f[0], s=lit.s[0], w1=w1, w2=w2)
    assert ours.packed is not None
    j_ours = functional_value(
        interception_relative(ours, 0), t_i=ours.t_i[0], t_f=ours.t_f[0], s=ours.packed[0, S_PHASE1_OFFSET],
        w1=w1, w2=w2
    )
    np.testing.assert_allclose(j_ours, ours.cost[0], rtol=1e-9)
    assert j_ours < j_lit
