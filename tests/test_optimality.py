"""An independent direct-transcription optimiser confirms the planner's optimum (docs/method.md#how-it-is-checked).

The functional, in ABSOLUTE coordinates (so the leader velocity V enters the
transcription, and Galilean invariance is tested rather than assumed):

    J = ∫_0^{t_i} ( w1 + |ẋ − V|² + q|x − D(t) − s|² ) dt + ∫_{t_i}^{t_f} ( w2 + |ẋ − V|² ) dt
    x(0) = F0,  x(t_i) = D(t_i) + s,  x(t_f) = D(t_f),  D(t) = L0 + o + V t,  t_i, t_f free.

Transcription: Legendre–Gauss–Lobatto pseudospectral per phase (the extremal is
smooth inside each phase, so the error decays spectrally), 3-D node values.  For
fixed phase durations the discrete cost is quadratic in the interior node values
and is minimised exactly by one linear solve.  The durations are then found by
bounded scalar minimisation (phase 1 first: its cost depends on ``T1`` only; then
phase 2 given ``t_i``), and a joint Nelder–Mead polish over ``(T1, T2)`` checks that
the sequential answer is the joint minimum.  The search brackets come from
elementary bounds of the functional (``J ≥ w T`` and ``J ≥ |Δe|²/T``), not from the
closed form.  Nothing here imports the closed form or the symbolic derivation;
the planner is only called to be compared with.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar
from scipy.special import eval_legendre, roots_jacobi

from workbench.planning import STATUS_OK, InterceptionPlan, plan_interception

PathFn = Callable[[np.ndarray | float], np.ndarray]

N_NODES = 32  # per phase; the convergence test compares other counts
N_CASES = 200


# ----------------------------------------------------------------------------- LGL


@cache
def lgl(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LGL nodes on [−1, 1], quadrature weights and differentiation matrix.

    Args:
        n: Number of nodes (≥ 3).

    Returns:
        ``(tau, weights, D)``, shapes (n,), (n,), (n, n).
    """
    # interior nodes: zeros of P'_{n−1}, i.e. of the Jacobi polynomial P^{(1,1)}_{n−2}
    inner, _ = roots_jacobi(n - 2, 1.0, 1.0)
    tau = np.concatenate(([-1.0], inner, [1.0]))
    p = eval_legendre(n - 1, tau)
    weights = 2.0 / (n * (n - 1) * p**2)
    diff = tau[:, None] - tau[None, :]
    np.fill_diagonal(diff, 1.0)
    dmat = (p[:, None] / p[None, :]) / diff
    np.fill_diagonal(dmat, 0.0)
    # diagonal from D·1 = 0 (exact differentiation of constants, better rounding)
    np.fill_diagonal(dmat, -dmat.sum(axis=1))
    return tau, weights, dmat


@dataclass(frozen=True)
class PhaseResult:
    """The optimal discrete path of one phase for a fixed duration."""

    cost: float
    t: np.ndarray  # node times, s, (n,)
    x: np.ndarray  # node positions, m, (n, 3)
    xdot: np.ndarray  # node velocities, m/s, (n, 3)


def solve_phase(
    t0: float,
    duration: float,
    x_start: np.ndarray,
    x_end_of: PathFn,
    w: float,
    q: float,
    v_ref: np.ndarray,
    centre_of: PathFn,
    n: int,
) -> PhaseResult:
    """Minimise ∫ (w + |ẋ − v_ref|² + q|x − c(t)|²) dt over polynomial paths of degree n−1.

    Args:
        t0: Phase start time, s.
        duration: Phase duration, s.
        x_start: Start position, m, (3,).
        x_end_of: End position as a function of the end time, m.
        w: Time weight.
        q: Position weight, 1/s² (0 for phase 2).
        v_ref: Velocity the speed term is measured against (the leader's), m/s.
        centre_of: c(t) for an array of times, m, (k, 3) (ignored when q = 0).
        n: Number of LGL nodes.
    """
    tau, wq, dmat = lgl(n)
    t = t0 + 0.5 * (tau + 1.0) * duration
    g = (2.0 / duration) * dmat  # d/dt on the nodes
    wdiag = 0.5 * duration * wq  # quadrature weights in t
    # cost = Σ_j W_j (|G X − V|_j² + q |X − C|_j²) + w T;  ∂/∂X = 0 on interior rows:
    #   (Gᵀ W G + q W) X = Gᵀ W 1 Vᵀ + q W C
    a = g.T @ (wdiag[:, None] * g) + q * np.diag(wdiag)
    centre = centre_of(t) if q > 0.0 else np.zeros((n, 3))
    rhs = g.T @ (wdiag[:, None] * np.broadcast_to(v_ref, (n, 3))) + q * wdiag[:, None] * centre
    x = np.empty((n, 3))
    x[0] = x_start
    x[-1] = x_end_of(t[-1])
    inner = slice(1, n - 1)
    b = rhs[inner] - a[inner, 0:1] @ x[0:1] - a[inner, n - 1 : n] @ x[n - 1 : n]
    x[inner] = np.linalg.solve(a[inner, inner], b)
    xdot = g @ x
    integrand = w + np.sum((xdot - v_ref) ** 2, axis=1) + q * np.sum((x - centre) ** 2, axis=1)
    return PhaseResult(float(wdiag @ integrand), t, x, xdot)


# ----------------------------------------------------------------------------- the optimiser


@dataclass(frozen=True)
class Case:
    """One random interception problem (SI units, world frame)."""

    follower: np.ndarray
    leader: np.ndarray
    velocity: np.ndarray
    offset: np.ndarray
    w1: float
    w2: float
    r_s: float
    q: float
    approach: str | np.ndarray  # "los", "behind" or a 3-vector (passed to the planner as is)
    d_hat: np.ndarray  # the unit approach direction, computed independently here


@dataclass(frozen=True)
class Optimum:
    """The optimiser's answer: cost, switch and final times (s), both phases' nodes."""

    cost: float
    t_i: float
    t_f: float
    phase1: PhaseResult
    phase2: PhaseResult


class Transcription:
    """The discretised functional of one case, in absolute coordinates."""

    def __init__(self, case: Case, n: int = N_NODES) -> None:
        self.c = case
        self.n = n
        self.s = -case.r_s * case.d_hat  # safety point relative to the docking point
        self.d0 = case.leader + case.offset

    def dock(self, t: np.ndarray | float) -> np.ndarray:
        """Docking point D(t), m."""
        return self.d0 + np.multiply.outer(np.asarray(t, dtype=float), self.c.velocity)

    def phase1(self, t1: float) -> PhaseResult:
        """Optimal discrete phase 1 of duration ``t1`` (s), from F0 to D(t1) + s."""
        c = self.c
        return solve_phase(
            0.0, t1, c.follower, lambda te: self.dock(te) + self.s, c.w1, c.q, c.velocity,
            lambda tt: self.dock(tt) + self.s, self.n,
        )

    def phase2(self, t1: float, t2: float) -> PhaseResult:
        """Optimal discrete phase 2 on [t1, t1 + t2] (s), from D(t1) + s to D(t1 + t2)."""
        c = self.c
        return solve_phase(
            t1, t2, self.dock(t1) + self.s, self.dock, c.w2, 0.0, c.velocity, self.dock, self.n,
        )

    def cost(self, t1: float, t2: float) -> float:
        """Discrete J for phase durations ``t1``, ``t2`` (s)."""
        return self.phase1(t1).cost + self.phase2(t1, t2).cost

    @staticmethod
    def _bracket(f: Callable[[float], float], w: float, gap: float) -> tuple[float, float]:
        """Log-duration bracket holding the minimiser of f(T) ≥ max(w T, gap²/T).

        Args:
            f: Phase cost as a function of its duration.
            w: The phase's time weight (f(T) ≥ w T).
            gap: Distance the phase must cover relative to the leader (f(T) ≥ gap²/T).
        """
        ref = f(1.0)
        lo = gap**2 / ref if gap > 0.0 else 1e-9
        hi = ref / w
        return math.log(max(lo, 1e-9)), math.log(hi)

    def optimise(self) -> Optimum:
        """Minimise the discrete cost over both durations (see the module docstring)."""
        c = self.c
        e0 = c.follower - self.d0
        # phase 1 alone: its cost depends on T1 only (it starts at t = 0)
        f1 = lambda T: self.phase1(T).cost
        lo, hi = self._bracket(f1, c.w1, float(np.linalg.norm(e0 - self.s)))
        r1 = minimize_scalar(lambda z: f1(math.exp(z)), bounds=(lo, hi), method="bounded",
                             options={"xatol": 1e-11, "maxiter": 500})
        t1 = math.exp(r1.x)
        f2 = lambda T: self.phase2(t1, T).cost
        lo, hi = self._bracket(f2, c.w2, c.r_s)
        r2 = minimize_scalar(lambda z: f2(math.exp(z)), bounds=(lo, hi), method="bounded",
                             options={"xatol": 1e-11, "maxiter": 500})
        t2 = math.exp(r2.x)
        j_seq = r1.fun + r2.fun
        # joint polish in (log T1, log T2): in absolute coordinates phase 2 could in
        # principle depend on t_i; the polish must not find anything lower
        z0 = np.array([r1.x, r2.x])
        polish = minimize(
            lambda z: self.cost(math.exp(z[0]), math.exp(z[1])), z0, method="Nelder-Mead",
            options={"xatol": 1e-10, "fatol": 1e-14 * j_seq, "maxiter": 400,
                     "initial_simplex": z0 + np.array([[0.0, 0.0], [1e-3, 0.0], [0.0, 1e-3]])},
        )
        assert polish.fun >= j_seq * (1.0 - 1e-13), (polish.fun, j_seq)
        p1, p2 = self.phase1(t1), self.phase2(t1, t2)
        return Optimum(p1.cost + p2.cost, t1, t1 + t2, p1, p2)


# ----------------------------------------------------------------------------- cases


def _unit(v: np.ndarray) -> np.ndarray:
    """v / |v|."""
    return v / np.linalg.norm(v)


def random_cases(seed: int, n: int) -> list[Case]:
    """Seeded random 3-D cases: separations 3–40 m, |V| ≤ 6 m/s, mixed approaches."""
    rng = np.random.default_rng(seed)
    qs = [1.0, 0.25, 2.0]
    cases: list[Case] = []
    k = 0
    while len(cases) < n:
        k += 1
        follower = rng.uniform(-30.0, 30.0, 3)
        offset = rng.uniform(-0.5, 0.5, 3) if k % 3 == 0 else np.zeros(3)
        sep = rng.uniform(3.0, 40.0)
        e0 = sep * _unit(rng.normal(size=3))
        leader = follower - e0 - offset
        velocity = rng.uniform(0.0, 6.0) * _unit(rng.normal(size=3))
        w1, w2 = (float(v) for v in rng.uniform(0.2, 5.0, 2))
        r_s = float(rng.uniform(0.5, 3.0))
        q = qs[k % 3] if k % 4 else float(rng.uniform(0.1, 3.0))
        kind = k % 3
        approach: str | np.ndarray
        if kind == 0:
            approach, d_hat = "los", -e0 / sep
        elif kind == 1:
            vec = rng.normal(size=3) * rng.uniform(0.1, 10.0)  # the planner normalises it
            approach, d_hat = vec, _unit(vec)
        else:
            approach, d_hat = "behind", _unit(velocity)
        if sep <= r_s + 0.1 or np.linalg.norm(e0 + r_s * d_hat) < 0.1:
            continue  # keep outside the safety radius with a non-trivial phase 1
        cases.append(Case(follower, leader, velocity, offset, w1, w2, r_s, q, approach, d_hat))
    return cases


def planner(case: Case) -> InterceptionPlan:
    """The numeric planner's plan for one case (the thing under test)."""
    plan = plan_interception(
        case.follower, case.leader[None, :], case.velocity[None, :], w1=case.w1, w2=case.w2,
        r_s=case.r_s, q=case.q, approach=case.approach, docking_offset=case.offset,
    )
    assert plan.status[0] == STATUS_OK
    return plan


# ----------------------------------------------------------------------------- tests


@pytest.fixture(scope="module")
def solved() -> list[tuple[Case, Optimum, InterceptionPlan]]:
    out = []
    for case in random_cases(2024, N_CASES):
        out.append((case, Transcription(case).optimise(), planner(case)))
    return out


def test_lgl_rule_is_exact_for_polynomials() -> None:
    tau, w, d = lgl(N_NODES)
    # quadrature exact to degree 2n − 3; differentiation exact to degree n − 1
    for k in range(2 * N_NODES - 2):
        exact = (1.0 - (-1.0) ** (k + 1)) / (k + 1)
        assert abs(w @ tau**k - exact) < 1e-13
    for k in range(1, N_NODES):
        assert np.max(np.abs(d @ tau**k - k * tau ** (k - 1))) < 1e-9 * k * k


def test_optimiser_never_beats_planner(solved) -> None:
    for case, opt, plan in solved:
        j_star = float(plan.cost[0])
        # the optimum is a minimum: no admissible discrete path does better
        assert opt.cost >= j_star * (1.0 - 1e-9), (case, opt.cost, j_star)
        assert abs(opt.cost - j_star) <= 1e-6 * j_star, (case, opt.cost, j_star)


def test_optimiser_switch_and_final_times_agree(solved) -> None:
    for case, opt, plan in solved:
        assert abs(opt.t_i - plan.t_i[0]) <= 1e-4 * plan.t_i[0] + 1e-7, (case, opt.t_i, plan.t_i[0])
        assert abs(opt.t_f - plan.t_f[0]) <= 1e-4 * plan.t_f[0], (case, opt.t_f, plan.t_f[0])


def test_optimiser_path_has_the_predicted_structure(solved) -> None:
    """The discrete optimum shows the necessary conditions, found without the closed form."""
    for case, opt, _plan in solved:
        v = case.velocity
        p1, p2 = opt.phase1, opt.phase2
        rel1 = p1.xdot - v
        centre = Transcription(case).dock(p1.t) + (-case.r_s * case.d_hat)
        # Hamiltonian of phase 1 is constant and zero: |ė|² − w1 − q|e − s|² = 0
        h1 = np.sum(rel1**2, axis=1) - case.w1 - case.q * np.sum((p1.x - centre) ** 2, axis=1)
        scale = case.w1 + np.max(np.sum(rel1**2, axis=1))
        # (durations are found to ~1e-7 relative, first-order in these quantities)
        assert np.max(np.abs(h1)) < 1e-5 * scale
        # relative speed √w1 at t_i⁻ and √w2 throughout phase 2
        assert abs(np.linalg.norm(rel1[-1]) - math.sqrt(case.w1)) < 1e-5 * math.sqrt(case.w1)
        speed2 = np.linalg.norm(p2.xdot - v, axis=1)
        assert np.max(np.abs(speed2 - math.sqrt(case.w2))) < 1e-5 * math.sqrt(case.w2)


def test_optimiser_agrees_with_the_planners_path(solved) -> None:
    for case, opt, plan in solved[:40]:
        # same node times, the planner's absolute path vs the optimiser's nodes
        t1 = opt.phase1.t[1:-1]  # interior: away from the velocity jumps
        ref = plan.evaluate(t1)[0]
        scale = np.linalg.norm(case.follower - case.leader) + 1.0
        assert np.max(np.abs(ref - opt.phase1.x[1:-1])) < 1e-4 * scale


def test_discretisation_converged(solved) -> None:
    # at the optimal durations the cost no longer changes with the node count
    for case, opt, _ in solved[:30]:
        costs = []
        for n in (20, 26, 40):
            tr = Transcription(case, n)
            costs.append(tr.cost(opt.t_i, opt.t_f - opt.t_i))
        assert max(abs(c - opt.cost) for c in costs) <= 1e-11 * opt.cost
    # and re-optimising with fewer nodes lands on the same optimum
    for case, opt, _ in solved[:5]:
        coarse = Transcription(case, 24).optimise()
        assert abs(coarse.cost - opt.cost) <= 1e-11 * opt.cost
        assert abs(coarse.t_i - opt.t_i) <= 1e-5 * opt.t_i


def test_galilean_invariance_of_the_transcription(solved) -> None:
    # same relative geometry with the leader at rest: same optimum
    for case, opt, _ in solved[:8]:
        still = Case(case.follower, case.leader, np.zeros(3), case.offset, case.w1, case.w2,
                     case.r_s, case.q, case.approach, case.d_hat)
        other = Transcription(still).optimise()
        assert abs(other.cost - opt.cost) <= 1e-10 * opt.cost
        assert abs(other.t_f - opt.t_f) <= 1e-5 * opt.t_f
