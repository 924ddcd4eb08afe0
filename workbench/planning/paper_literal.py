"""The paper's own solution (its eqs 7–14), for side-by-side comparison (docs/method.md#paper-literal-mode).

The paper puts both phases on the family ``u = C1 e^{−t/√2} + C2 e^{t/√2}`` of its
(incorrectly summed) Euler–Lagrange equation and fixes the constants with eqs 9–14.
Two printed typos are fixed here: eq 9 reads ``e0 = C1 + C2 − R_s`` and the second
exponent of eq 12 is ``e^{+t_f/√2}``.  The system then has a closed form

    t_i = √2 asinh(|u0| / √(2 w1 − R_s²)),   t_f − t_i = √2 atanh(R_s / √(2 w2)),

which exists only for ``R_s² < 2 w1`` and ``R_s² < 2 w2`` (and ``|e0| > R_s``).
The model is 1-D along the line of sight ``d̂ = −e0/|e0|``, as in the paper.

`functional_value` evaluates the paper's true functional on any path, so both
solutions can be scored on the same cost.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import root

from workbench.errors import ParameterError, require_positive_finite
from workbench.planning.interception import InterceptionPlan

_K = 1.0 / math.sqrt(2.0)
PAPER_ROOT_GUESS = (-1.0, 1.0, -1.0, 1.0, 2.0, 2.0)
"""The initial guess (C1, C2, C3, C4, t_i, t_f) of the general root solve (docs/method.md#paper-literal-mode)."""


def paper_literal_closed_form(
    u0_norm: ArrayLike, *, w1: float, w2: float, r_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form solution of the paper's eqs 9–14 (typos fixed), 1-D.

    The follower starts at ``ξ0 = −(|u0| + R_s)`` on the approach axis, the safety
    point is at ``−R_s`` and the docking point at 0.

    Args:
        u0_norm: Distance from the start to the safety point, m, (N,).
        w1: Phase-1 time weight.
        w2: Phase-2 time weight.
        r_s: Safety radius, m.

    Returns:
        ``(exists, t_i, t_f, C, reason)``: exists (N,) bool, times (N,) in s (0 where
        no solution), constants C (N, 4) in m, and a reason string per entry ("" when
        the solution exists).
    """
    u0 = np.atleast_1d(np.asarray(u0_norm, dtype=np.float64))
    n = u0.shape[0]
    reason = np.full(n, "", dtype=object)
    exists = np.isfinite(u0) & (u0 >= 0.0)
    reason[~exists] = "start not outside the safety radius"
    if not r_s * r_s < 2.0 * w2:
        exists[:] = False
        reason[:] = f"no paper-literal solution: needs R_s² < 2·w2 (R_s²={r_s * r_s:.4g}, 2·w2={2 * w2:.4g})"
    elif not r_s * r_s < 2.0 * w1:
        exists[:] = False
        reason[:] = f"no paper-literal solution: needs R_s² < 2·w1 (R_s²={r_s * r_s:.4g}, 2·w1={2 * w1:.4g})"
    t_i = np.zeros(n)
    t_f = np.zeros(n)
    c = np.zeros((n, 4))
    if not exists.any():
        return exists, t_i, t_f, c, reason
    u = u0[exists]
    beta1 = math.sqrt(2.0 * w1 - r_s * r_s)
    b2 = math.sqrt(2.0 * w2)
    ti = math.sqrt(2.0) * np.arcsinh(u / beta1)
    t2 = math.sqrt(2.0) * math.atanh(r_s / b2)
    tf = ti + t2
    # u0 (signed, along the axis) = ξ0 + R_s = −|u0|, so m = C2 e^{k t_i} = +β1/2
    m = 0.5 * beta1
    c2 = m * np.exp(-_K * ti)
    c1 = -m * np.exp(_K * ti)
    amp = 0.5 * (r_s + b2)
    c4 = amp * np.exp(-_K * tf)
    c3 = -c4 * np.exp(2.0 * _K * ti)
    t_i[exists] = ti
    t_f[exists] = tf
    c[exists] = np.stack([c1, c2, c3, c4], axis=1)
    return exists, t_i, t_f, c, reason


def paper_literal_residuals(x: np.ndarray, *, xi0: float, w1: float, w2: float, r_s: float) -> np.ndarray:
    """Residuals of the paper's eqs 9–14 (typos fixed) for ``x = (C1, C2, C3, C4, t_i, t_f)``.

    Args:
        x: Unknowns, (6,).
        xi0: Start offset along the approach axis, m (negative: behind the leader).
    """
    c1, c2, c3, c4, ti, tf = x
    return np.array(
        [
            c1 + c2 - r_s - xi0,  # eq 9 (with −R_s)
            c1 * math.exp(-_K * ti) + c2 * math.exp(_K * ti),  # eq 10
            c3 * math.exp(-_K * ti) + c4 * math.exp(_K * ti),  # eq 11
            c3 * math.exp(-_K * tf) + c4 * math.exp(_K * tf) - r_s,  # eq 12 (e^{+t_f/√2})
            r_s + math.sqrt(2.0 * w2) - 2.0 * c4 * math.exp(_K * tf),  # eq 13
            w1 - w2 - 2.0 * (c2 * c2 - c4 * c4) * math.exp(math.sqrt(2.0) * ti),  # eq 14
        ]
    )


def _root_from(x0: np.ndarray, xi0: float, w1: float, w2: float, r_s: float) -> tuple[bool, np.ndarray]:
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            sol = root(
                lambda x: paper_literal_residuals(x, xi0=xi0, w1=w1, w2=w2, r_s=r_s),
                x0, method="hybr", options={"xtol": 1e-13},
            )
        except OverflowError:
            return False, np.full(6, np.nan)
    x = sol.x
    if not np.all(np.isfinite(x)):
        return False, x
    res = paper_literal_residuals(x, xi0=xi0, w1=w1, w2=w2, r_s=r_s)
    ok = bool(sol.success and np.all(np.abs(res) < 1e-10) and 0.0 <= x[4] <= x[5])
    return ok, x


def paper_literal_root_solve(
    xi0: float,
    *,
    w1: float,
    w2: float,
    r_s: float,
    x0: Sequence[float] = PAPER_ROOT_GUESS,
    continuation: bool = False,
) -> tuple[bool, np.ndarray]:
    """General root solve (scipy ``root``, hybr) of eqs 9–14: the closed form's cross-check.

    From that initial guess hybr stalls on some large separations (|u0| ≳ 13 m); with
    ``continuation`` it then walks the start out from 1 m past the safety point,
    reusing each root as the next guess, which still uses no closed form.

    Returns:
        ``(converged, x)`` with ``x = (C1, C2, C3, C4, t_i, t_f)``; converged also
        requires ``0 ≤ t_i ≤ t_f`` and residuals below 1e-10.
    """
    guess = np.asarray(x0, dtype=np.float64)
    ok, x = _root_from(guess, xi0, w1, w2, r_s)
    if ok or not continuation:
        return ok, x
    start = -(r_s + 1.0)
    ok, x = _root_from(guess, start, w1, w2, r_s)
    if not ok:
        return False, x
    for xi in np.linspace(start, xi0, 25)[1:]:
        ok, x = _root_from(x, float(xi), w1, w2, r_s)
        if not ok:
            return False, x
    return ok, x


@dataclass(frozen=True, eq=False)
class PaperLiteralPlan:
    """The paper-literal path per hypothesis, 1-D along the line of sight.

    Attributes:
        exists: Whether the paper's system has a solution, (N,).
        reason: Why not, per hypothesis ("" when it exists).
        t_i, t_f: Times, s, (N,) (0 where no solution).
        constants: C1..C4, m, (N, 4).
        axis: Approach axis d̂ (unit), (N, 3).
        d0, v: Docking point at t0 (m) and leader velocity (m/s), (N, 3).
        s: Safety point relative to the docking point, m, (N, 3).
    """

    t0: float
    exists: np.ndarray
    reason: np.ndarray
    t_i: np.ndarray
    t_f: np.ndarray
    constants: np.ndarray
    axis: np.ndarray
    d0: np.ndarray
    v: np.ndarray
    r_s: float

    @property
    def s(self) -> np.ndarray:
        return -self.r_s * self.axis

    def relative(self, t: ArrayLike, *, order: int = 0) -> np.ndarray:
        """``d^order e / dt^order`` at relative times ``t`` (s), (N, M, 3); zero where no solution."""
        tt = np.maximum(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0)[None, :]
        c = self.constants
        ti = self.t_i[:, None]
        tf = self.t_f[:, None]
        in1 = tt < ti
        in2 = (tt >= ti) & (tt < tf)
        ca = np.where(in1, c[:, 0:1], c[:, 2:3])
        cb = np.where(in1, c[:, 1:2], c[:, 3:4])
        with np.errstate(over="ignore"):
            xi = ca * (-_K) ** order * np.exp(-_K * tt) + cb * _K**order * np.exp(_K * tt)
        if order == 0:
            xi = xi - self.r_s
        xi = np.where(in1 | in2, xi, 0.0)
        xi = np.where(self.exists[:, None], xi, 0.0)
        return xi[:, :, None] * self.axis[:, None, :]

    def evaluate(self, t: ArrayLike, *, order: int = 0) -> np.ndarray:
        """Absolute path derivative ``order`` at relative times ``t`` (s), (N, M, 3)."""
        tt = np.maximum(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0)[None, :, None]
        rel = self.relative(t, order=order)
        if order == 0:
            return self.d0[:, None, :] + self.v[:, None, :] * tt + rel
        if order == 1:
            return self.v[:, None, :] + rel
        return rel


def paper_literal_plan(
    follower: ArrayLike,
    leaders: ArrayLike,
    leader_velocities: ArrayLike,
    *,
    w1: float,
    w2: float,
    r_s: float,
    docking_offset: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    t0: float = 0.0,
) -> PaperLiteralPlan:
    """The paper-literal path to each of N hypotheses (see module docstring).

    Args:
        follower: Follower position, m, (3,).
        leaders: Leader positions, m, (N, 3).
        leader_velocities: Leader velocities, m/s, (N, 3).
        w1, w2: Phase time weights (> 0).
        r_s: Safety radius, m (> 0).
        docking_offset: Docking point relative to the leader, m.
        t0: Absolute start time, s.
    """
    w1 = require_positive_finite("w1", w1)
    w2 = require_positive_finite("w2", w2)
    r_s = require_positive_finite("R_s", r_s)
    f = np.asarray(follower, dtype=np.float64).reshape(3)
    lp = np.atleast_2d(np.asarray(leaders, dtype=np.float64))
    lv = np.atleast_2d(np.asarray(leader_velocities, dtype=np.float64))
    if lp.shape != lv.shape or lp.shape[1] != 3:
        raise ParameterError("leaders", f"shape {lp.shape}", "(N, 3) like leader_velocities")
    d0 = lp + np.asarray(docking_offset, dtype=np.float64).reshape(3)
    e0 = f[None, :] - d0
    sep = np.linalg.norm(e0, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(sep[:, None] > 0.0, -e0 / sep[:, None], 0.0)
    u0 = np.where(np.isfinite(sep), sep - r_s, np.nan)
    exists, ti, tf, c, reason = paper_literal_closed_form(np.where(u0 > 0.0, u0, -1.0), w1=w1, w2=w2, r_s=r_s)
    return PaperLiteralPlan(
        t0=float(t0), exists=exists, reason=reason, t_i=ti, t_f=tf, constants=c,
        axis=axis, d0=d0, v=lv, r_s=r_s,
    )


# --- the paper's functional on any path ---------------------------------------------

RelativePath = Callable[[np.ndarray, int], np.ndarray]
"""``f(t, order) -> (M, 3)``: relative offset (order 0) or its velocity (order 1)."""


def functional_value(
    relative: RelativePath,
    *,
    t_i: float,
    t_f: float,
    s: np.ndarray,
    w1: float,
    w2: float,
    q: float = 1.0,
    nodes: int = 96,
) -> float:
    """The functional J (docs/method.md#the-cost-functional) evaluated on a path, by Gauss–Legendre quadrature.

    Gauss nodes are interior to each phase, so the velocity jump at ``t_i`` is never
    sampled on the wrong side, and the quadrature converges exponentially on the
    smooth pieces.

    Args:
        relative: The path's relative offset ``e(t)`` and velocity ``ė(t)``.
        t_i: Phase switch time, s.
        t_f: Final time, s.
        s: Safety point relative to the docking point, m, (3,).
        w1, w2, q: The functional's weights (q = 1 is the paper's).
        nodes: Quadrature nodes per phase.
    """
    x, wts = np.polynomial.legendre.leggauss(nodes)
    total = 0.0
    for a, b, phase in ((0.0, t_i, 1), (t_i, t_f, 2)):
        if b <= a:
            continue
        t = 0.5 * (b - a) * x + 0.5 * (b + a)
        e = relative(t, 0)
        ed = relative(t, 1)
        integrand = np.sum(ed * ed, axis=1)
        if phase == 1:
            integrand = integrand + w1 + q * np.sum((e - s) ** 2, axis=1)
        else:
            integrand = integrand + w2
        total += 0.5 * (b - a) * float(np.dot(wts, integrand))
    return total


def interception_relative(plan: InterceptionPlan, i: int) -> RelativePath:
    """`functional_value` adaptor for hypothesis ``i`` of an `InterceptionPlan`."""
    p = plan.packed
    if p is None:
        raise ValueError("plan has no paths; plan with paths=True")
    d0, v = p[i, 3:6], p[i, 6:9]
    sub = plan.take(i)

    def rel(t: np.ndarray, order: int) -> np.ndarray:
        x = sub.evaluate(t, order=order)[0]
        if order == 0:
            return x - d0[None, :] - v[None, :] * np.asarray(t)[:, None]
        return x - v[None, :] if order == 1 else x

    return rel


def paper_literal_relative(plan: PaperLiteralPlan, i: int) -> RelativePath:
    """`functional_value` adaptor for hypothesis ``i`` of a `PaperLiteralPlan`."""

    def rel(t: np.ndarray, order: int) -> np.ndarray:
        return plan.relative(t, order=order)[i]

    return rel
