"""Symbolic (sympy) derivation of the corrected two-phase interception path (SPEC §2).

The numeric planner (`workbench.planning.plan_interception`) evaluates closed forms;
this module derives them from the functional, step by step, so that the formulas
the planner uses are checked against the calculus rather than copied from a page:

1. Lagrangians of the two phases, per axis (the 3-D cost is the sum over axes);
2. Euler–Lagrange equation of *each* phase, and the paper's (wrong) summed one;
3. general solutions (dsolve);
4. Hamiltonians, shown constant along solutions;
5. transversality at the free final time ⇒ phase 2 at relative speed √w2;
6. Weierstrass–Erdmann corner condition at the free switch time ⇒ |u̇(t_i)| = √w1,
   hence sinh(√q t_i) = |u0|√(q/w1);
7. closed forms: t_i, t_f, J*, the snap norms, initial speed and acceleration;
8. the paper-literal system (eqs 9–14 with SPEC's two typo fixes) and its closed form.

Notation (SPEC §2): relative offset ``e = x − D`` (m), safety point ``s = −R_s d̂``,
phase-1 offset ``u = e − s``, ``u0 = e0 − s``.  Phase-1 extremals are straight in
``u``-space (each axis solves the same linear ODE with ``u_k(t_i) = 0``), so the
phase-1 quantities are written in the radial coordinate ``ρ = |u|`` and depend on
``|u0|`` only.  Units: lengths in m, times in s, ``w1, w2`` in (m/s)² (they are
traded against squared relative speeds), ``q`` in 1/s², the cost ``J`` in m²/s.

Every identity the derivation relies on is recorded as a `Check` (symbolic
simplification to 0, or — where simplification is slow — high-precision
evaluation at random points); `derive` raises if one fails.
"""

from __future__ import annotations

import functools
import random
import re
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass

import mpmath
import numpy as np
import sympy as sp
from sympy.calculus.euler import euler_equations

__all__ = [
    "Check",
    "Derivation",
    "PlannerFunctions",
    "derive",
    "derivation_text",
    "lambdified",
]

# Below this value of S = sinh(√q t_i) = |u0|√(q/w1) the exact snap integral
# (a difference of two nearly equal terms, ~S³) loses digits to cancellation
# (relative error ~ eps/S²); a series is used there instead.  At S = 0.05 the
# exact form is still good to ~1e-13 and the series' truncation error ~1e-19.
_SNAP_SERIES_BELOW = 0.05
_SNAP_SERIES_ORDER = 17  # terms up to S**15


@dataclass(frozen=True)
class Check:
    """One identity verified during the derivation.

    Args:
        name: What was checked, in words.
        residual: ``lhs − rhs`` after simplification (0 if proved symbolically).
        method: ``"symbolic"`` (simplified to 0) or ``"numeric"`` (|residual| tiny at
            random points, evaluated with 40 significant digits).
        passed: Whether the identity holds.
    """

    name: str
    residual: sp.Expr
    method: str
    passed: bool


@dataclass(frozen=True, eq=False)
class Derivation:
    """Every step of the derivation as sympy objects (see the module docstring).

    Symbols: ``w1, w2, q, r_s`` (positive), ``u0`` (= |u0|, nonnegative), ``t``
    (real), ``t_i, t_f, T2`` (positive; ``T2 = t_f − t_i``), ``C`` = (C1..C4, the
    paper's constants).  ``u`` and ``e`` are the unknown functions of phase 1 (per
    axis, ``u = e − s``) and phase 2 (per axis, ``e``).

    Fields ending in ``_of_ti`` (and ``phase1_radius``, ``phase2_radius``) are in
    terms of the switch-time symbol ``t_i`` (SPEC's form); ``t_i_closed``, ``cost``,
    ``snap_sq``, ``snap_l2``, ``snap_l1``, ``initial_speed``, ``initial_accel`` are
    explicit in ``(u0, w1, w2, r_s, q)`` and written so that ``u0 = 0`` is regular.
    ``phase1_radius`` is ``ρ(t) = |u(t)|`` (the 3-D path is ``s + u0 ρ/|u0|``);
    ``phase2_radius`` is the distance to the docking point along the phase-2 line.

    Paper-literal fields (q = 1, 1-D along the approach axis, ``e0 = −(R_s + |u0|)``):
    ``paper_equations`` (eqs 9–14, SPEC's fixes), ``paper_equations_printed``
    (eqs 9 and 12 as printed), ``paper_solution`` (C1..C4, t_i, t_f), ``paper_t_i``,
    ``paper_t_f``, ``paper_existence``, ``paper_path_1`` / ``paper_path_2`` (``e(t)``
    along the axis in terms of ``t``, ``t_i``, ``T2``) and ``paper_cost`` (the paper
    path's value of the paper's functional).  ``checks`` lists every verification.
    """

    # symbols
    w1: sp.Symbol
    w2: sp.Symbol
    q: sp.Symbol
    r_s: sp.Symbol
    u0: sp.Symbol
    t: sp.Symbol
    t_i: sp.Symbol
    t_f: sp.Symbol
    T2: sp.Symbol
    C: tuple[sp.Symbol, sp.Symbol, sp.Symbol, sp.Symbol]
    u: sp.Function
    e: sp.Function
    # 1. Lagrangians
    lagrangian_1: sp.Expr
    lagrangian_2: sp.Expr
    # 2. Euler–Lagrange equations, per phase and the paper's summed one
    euler_lagrange_1: sp.Eq
    euler_lagrange_2: sp.Eq
    paper_summed_el: sp.Eq
    paper_summed_el_absolute: sp.Eq
    paper_eq6_printed: sp.Eq
    paper_family_absolute: sp.Expr
    # 3. general solutions
    general_1: sp.Eq
    general_2: sp.Eq
    general_paper_summed: sp.Eq
    # 4. Hamiltonians
    hamiltonian_1: sp.Expr
    hamiltonian_2: sp.Expr
    hamiltonian_1_rate: sp.Expr
    hamiltonian_2_rate: sp.Expr
    # 5. transversality at free t_f
    phase2_radius: sp.Expr
    transversality: sp.Eq
    phase2_duration: sp.Expr
    phase2_speed: sp.Expr
    phase2_cost_of_T2: sp.Expr
    # 6. corner at free t_i; phase-1 path
    phase1_general_bcs: sp.Expr
    phase1_radius: sp.Expr
    hamiltonian_1_on_path: sp.Expr
    corner_condition: sp.Eq
    phase1_end_speed: sp.Expr
    sinh_a: sp.Expr
    # 7. closed forms
    t_i_closed: sp.Expr
    t_f_closed: sp.Expr
    phase1_cost_of_ti: sp.Expr
    cost_of_ti: sp.Expr
    cost: sp.Expr
    snap_sq_of_ti: sp.Expr
    snap_sq: sp.Expr
    snap_sq_series: sp.Expr
    snap_l2: sp.Expr
    snap_l1_of_ti: sp.Expr
    snap_l1: sp.Expr
    initial_speed_of_ti: sp.Expr
    initial_speed: sp.Expr
    initial_accel: sp.Expr
    # 8. paper-literal mode (q = 1, along the approach axis)
    paper_e0: sp.Expr
    paper_equations: tuple[sp.Eq, ...]
    paper_equations_printed: tuple[sp.Eq, sp.Eq]
    paper_solution: dict[sp.Symbol, sp.Expr]
    paper_t_i: sp.Expr
    paper_t_f: sp.Expr
    paper_existence: sp.Boolean
    paper_path_1: sp.Expr
    paper_path_2: sp.Expr
    paper_cost: sp.Expr
    # verification
    checks: tuple[Check, ...]


# --------------------------------------------------------------------------- helpers


def _numeric_zero(expr: sp.Expr, symbols: tuple[sp.Symbol, ...], seed: int = 7) -> bool:
    """True if ``|expr| < 1e-25`` (40-digit arithmetic) at four random positive points.

    The expressions checked this way are O(1)–O(100) at those points, so a
    genuine nonzero residual (even a relative 1e-20 slip) is not missed.

    Args:
        expr: Expression to test.
        symbols: Its free symbols (all assumed positive; values drawn in [0.2, 3]).
        seed: Seed of the point generator, so the check is reproducible.
    """
    rng = random.Random(seed)
    # mpmath through lambdify is ~10x faster than evalf(subs=...) on these trees
    f = sp.lambdify(symbols, expr, modules="mpmath")
    with mpmath.workdps(40):
        for _ in range(4):
            vals = [mpmath.mpf(rng.randint(200, 3000)) / 1000 for _ in symbols]
            val = f(*vals)
            if not abs(val) < mpmath.mpf("1e-25"):
                return False
    return True


def _check(
    name: str, lhs: sp.Expr, rhs: sp.Expr = sp.S.Zero, numeric_only: bool = False, log_form: bool = False
) -> Check:
    """Verify ``lhs == rhs``: symbolically if possible, else numerically.

    Args:
        name: Description of the identity.
        lhs: Left-hand side.
        rhs: Right-hand side.
        numeric_only: Skip the symbolic attempt (used where simplify is slow).
        log_form: Also rewrite inverse hyperbolics as logs (``exp(asinh x)`` and
            ``exp(atanh x)`` become algebraic) before simplifying.
    """
    diff = sp.sympify(lhs - rhs)
    if not numeric_only:
        # exp-form + simplify proves every hyperbolic identity used here quickly
        form = diff.rewrite(sp.exp)
        res = sp.simplify(sp.expand(form.rewrite(sp.log)) if log_form else form)
        if res == 0:
            return Check(name, sp.S.Zero, "symbolic", True)
    else:
        res = diff
    free = tuple(sorted(diff.free_symbols, key=str))
    return Check(name, res, "numeric", _numeric_zero(diff, free))


def _integrate_exp(expr: sp.Expr, var: sp.Symbol, lo: sp.Expr, hi: sp.Expr) -> sp.Expr:
    """Definite integral of a sum of exponentials (hyperbolics rewritten first).

    Rewriting to ``exp`` and expanding makes every term ``c·exp(k·t)``, which sympy
    integrates directly; integrating sinh² of a shifted argument directly fails.
    """
    integrand = sp.expand(sp.sympify(expr).rewrite(sp.exp))
    return sp.integrate(integrand, (var, lo, hi), conds="none")


# --------------------------------------------------------------------------- derivation


@functools.lru_cache(maxsize=1)
def derive() -> Derivation:
    """Run the derivation (cached: the first call takes a few seconds).

    Returns:
        The `Derivation` with every step and every verification.

    Raises:
        RuntimeError: If any verification fails (a bug in the derivation).
    """
    w1, w2, q, r_s = sp.symbols("w1 w2 q R_s", positive=True)
    u0 = sp.Symbol("|u_0|", nonnegative=True)
    t = sp.Symbol("t", real=True)
    t_i, t_f, T2 = sp.symbols("t_i t_f T_2", positive=True)
    C = sp.symbols("C1:5")
    u = sp.Function("u")
    e = sp.Function("e")
    sq = sp.sqrt(q)
    checks: list[Check] = []

    def check(
        name: str, lhs: sp.Expr, rhs: sp.Expr = sp.S.Zero, numeric_only: bool = False, log_form: bool = False
    ) -> None:
        checks.append(_check(name, lhs, rhs, numeric_only, log_form))

    # 1. Lagrangians, per axis.  Phase 1 in u = e − s (s is constant, so u̇ = ė).
    ud = u(t).diff(t)
    ed = e(t).diff(t)
    lag1 = w1 + ud**2 + q * u(t) ** 2
    lag2 = w2 + ed**2

    # 2. Euler–Lagrange of each phase on its own interval: the extremal of a sum of
    # integrals over disjoint intervals satisfies each integrand's own equation.
    (el1,) = euler_equations(lag1, u(t), t)
    (el2,) = euler_equations(lag2, e(t), t)
    # The paper's eq 5 instead adds both expressions for one function on one interval.
    (summed,) = euler_equations(lag1 + lag2.subs(e(t), u(t)).doit(), u(t), t)
    # ... and in the paper's absolute coordinates (q = 1, 1-D): x(t), L(t) = L0 + V t.
    x = sp.Function("x")
    L0, V = sp.symbols("L_0 V", real=True)
    lead = L0 + V * t
    g = w1 + (x(t).diff(t) - V) ** 2 + (x(t) - (lead - r_s)) ** 2
    h = w2 + (x(t).diff(t) - V) ** 2
    (summed_abs,) = euler_equations(g + h, x(t), t)
    eq6_printed = sp.Eq(2 * x(t).diff(t, 2) - x(t) - r_s, lead)
    family = C[0] * sp.exp(-t / sp.sqrt(2)) + C[1] * sp.exp(t / sp.sqrt(2)) + lead - r_s
    check("paper's family (eq 7) solves the correctly summed eq 5", summed_abs.lhs.subs(x(t), family).doit())
    eq6_res = sp.simplify((eq6_printed.lhs - eq6_printed.rhs).subs(x(t), family).doit())
    # Printed eq 6 has the sign of L(t) flipped: eq 7 does NOT solve it.
    checks.append(
        Check("paper's family does not solve printed eq 6 (sign typo)", eq6_res, "symbolic", eq6_res != 0)
    )

    # 3. General solutions.
    gen1 = sp.dsolve(el1, u(t))
    gen2 = sp.dsolve(el2, e(t))
    gen_summed = sp.dsolve(summed, u(t))
    check("phase-1 general solution satisfies its EL equation", el1.lhs.subs(u(t), gen1.rhs).doit())
    check("phase-2 general solution satisfies its EL equation", el2.lhs.subs(e(t), gen2.rhs).doit())

    # 4. Hamiltonians H = ẋ ∂L/∂ẋ − L, and dH/dt along the general solutions.
    ham1 = sp.expand(ud * lag1.diff(ud) - lag1)
    ham2 = sp.expand(ed * lag2.diff(ed) - lag2)
    ham1_rate = sp.simplify(ham1.subs(u(t), gen1.rhs).doit().diff(t))
    ham2_rate = sp.simplify(ham2.subs(e(t), gen2.rhs).doit().diff(t))
    check("H1 constant along phase-1 extremals", ham1_rate)
    check("H2 constant along phase-2 extremals", ham2_rate)

    # 5. Phase 2: general solution (a line) through e(t_i) = s, e(t_f) = 0, |s| = R_s.
    # Along the line the distance to the docking point is radius(t) (it is a line
    # from s to 0, so the 3-D path is s·radius/R_s).
    A, B = sp.symbols("A B")
    line = A + B * t
    sol2 = sp.solve([line.subs(t, t_i) - r_s, line.subs(t, t_i + T2)], [A, B], dict=True)[0]
    radius2 = sp.simplify(line.subs(sol2))
    ham2_path = sp.simplify(ham2.subs(e(t), radius2).doit())
    # t_f free with e(t_f) fixed (= 0, relative): transversality gives H(t_f) = 0.
    transversality = sp.Eq(ham2_path, 0)
    (T2_opt,) = sp.solve(transversality, T2)
    speed2 = sp.simplify(sp.sqrt(ham2_path + w2).subs(T2, T2_opt))
    # Cross-check: minimise the phase-2 cost over its duration directly.
    cost2_T = sp.simplify(_integrate_exp(lag2.subs(e(t), radius2).doit(), t, t_i, t_i + T2))
    (T2_direct,) = sp.solve(sp.diff(cost2_T, T2), T2)
    check("transversality T2 equals argmin of phase-2 cost", T2_opt, T2_direct)
    check("phase-2 optimal cost is 2 R_s sqrt(w2)", cost2_T.subs(T2, T2_opt), 2 * r_s * sp.sqrt(w2))

    # 6. Phase 1: boundary conditions ρ(0) = |u0|, ρ(t_i) = 0 on the general solution.
    C1_, C2_ = sp.symbols("C1 C2")
    bc = sp.solve([gen1.rhs.subs(t, 0) - u0, gen1.rhs.subs(t, t_i)], [C1_, C2_], dict=True)[0]
    rho_bcs = gen1.rhs.subs(bc)
    rho = u0 * sp.sinh(sq * (t_i - t)) / sp.sinh(sq * t_i)
    check("phase-1 BC solution equals u0 sinh(√q(t_i−t))/sinh(√q t_i)", rho_bcs, rho)
    check("phase-1 path satisfies ü = q u", el1.lhs.subs(u(t), rho).doit())
    check("phase-1 path: ρ(0) = |u0|", rho.subs(t, 0), u0)
    check("phase-1 path: ρ(t_i) = 0", rho.subs(t, t_i))
    ham1_path = sp.simplify(ham1.subs(u(t), rho).doit())
    h1_const = q * u0**2 / sp.sinh(sq * t_i) ** 2 - w1
    check("H1 on the phase-1 path is q|u0|²/sinh²(√q t_i) − w1", ham1_path, h1_const)
    # Corner (t_i free, e(t_i) = s fixed): H continuous; H2 = 0 from step 5.
    end_speed_sq = sp.simplify(rho.diff(t).subs(t, t_i) ** 2)
    corner = sp.Eq(end_speed_sq - w1 - q * rho.subs(t, t_i) ** 2, ham2_path.subs(T2, T2_opt))
    Ssym = sp.Symbol("S", positive=True)  # S = sinh(√q t_i)
    (S_opt,) = sp.solve(corner.lhs.subs(sp.sinh(sq * t_i), Ssym) - corner.rhs, Ssym)
    sinh_a = sp.simplify(S_opt)
    end_speed1 = sp.sqrt(sp.simplify(end_speed_sq.subs(sp.sinh(sq * t_i), sinh_a)))
    check("|u̇(t_i)| = √w1 at the corner", end_speed1, sp.sqrt(w1))

    # 7. Closed forms.
    t_i_closed = sp.asinh(sinh_a) / sq
    t_f_closed = t_i_closed + T2_opt
    check("sinh(√q t_i) = |u0|√(q/w1)", sp.sinh(sq * t_i_closed), u0 * sp.sqrt(q / w1))
    # J1 for a given t_i: integrate the Lagrangian along the path.
    cost1_ti = _integrate_exp(lag1.subs(u(t), rho).doit(), t, 0, t_i)
    cost1_spec = w1 * t_i + sq * u0**2 * sp.coth(sq * t_i)
    check("∫L1 dt along the path = w1 t_i + √q|u0|² coth(√q t_i)", cost1_ti, cost1_spec)
    # Minimising J1(t_i) directly must give the same t_i as the corner condition.
    check("dJ1/dt_i = 0 at the corner-condition t_i", sp.diff(cost1_spec, t_i).subs(t_i, t_i_closed))
    cost_of_ti = cost1_spec + 2 * r_s * sp.sqrt(w2)
    # Explicit form (no coth: |u0| = 0 gives 0·∞ in SPEC's form).
    cost = w1 * t_i_closed + u0 * sp.sqrt(w1 + q * u0**2) + 2 * r_s * sp.sqrt(w2)
    check("J* explicit = SPEC's J* at the optimal t_i", cost_of_ti.subs(t_i, t_i_closed), cost)

    a = sq * t_i
    snap = rho.diff(t, 4)
    check("snap = q² u in phase 1", snap, q**2 * rho)
    snap_sq_int = _integrate_exp(snap**2, t, 0, t_i)
    snap_sq_spec = q**3 * w1 * (sp.sinh(2 * a) / (4 * sq) - t_i / 2)
    # SPEC's form assumes the optimal t_i (it uses |u0|²/sinh²a = w1/q),
    # so compare after eliminating |u0| through the corner condition.
    u0_of_ti = sp.sqrt(w1 / q) * sp.sinh(a)
    check("∫|snap|² dt = q³w1(sinh 2a/(4√q) − t_i/2)", snap_sq_int.subs(u0, u0_of_ti), snap_sq_spec)
    snap_sq = (q**3 * u0 * sp.sqrt(w1 + q * u0**2) - q ** sp.Rational(5, 2) * w1 * sp.asinh(sinh_a)) / 2
    check("∫|snap|² explicit form", snap_sq, snap_sq_spec.subs(t_i, t_i_closed), log_form=True)
    # Series in S for small |u0|: S√(1+S²) − asinh S = 2S³/3 − S⁵/5 + …
    core = Ssym * sp.sqrt(1 + Ssym**2) - sp.asinh(Ssym)
    series_core = sp.series(core, Ssym, 0, _SNAP_SERIES_ORDER).removeO()
    snap_sq_series = q ** sp.Rational(5, 2) * w1 / 2 * series_core.subs(Ssym, sinh_a)
    check(
        "∫|snap|² explicit = q^(5/2) w1 (S√(1+S²) − asinh S)/2",
        snap_sq,
        (q ** sp.Rational(5, 2) * w1 / 2 * core).subs(Ssym, sinh_a),
    )
    snap_l1_int = _integrate_exp(snap, t, 0, t_i)  # snap ≥ 0 along û: |snap| = snap
    snap_l1_spec = q ** sp.Rational(3, 2) * u0 * sp.tanh(a / 2)
    check("∫|snap| dt = q^(3/2)|u0| tanh(a/2)", snap_l1_int, snap_l1_spec)
    snap_l1 = q**2 * u0**2 / (sp.sqrt(w1) + sp.sqrt(w1 + q * u0**2))
    check("∫|snap| explicit form", snap_l1_spec.subs(t_i, t_i_closed), snap_l1, log_form=True)
    check("q = 1: ∫|snap| = √(w1+|u0|²) − √w1", snap_l1.subs(q, 1), sp.sqrt(w1 + u0**2) - sp.sqrt(w1))
    speed0_ti = sp.simplify(-rho.diff(t).subs(t, 0))
    speed0 = sp.sqrt(w1 + q * u0**2)
    check("initial relative speed √(w1 + q|u0|²)", speed0_ti.subs(t_i, t_i_closed), speed0)
    accel0 = sp.simplify(rho.diff(t, 2).subs(t, 0))
    check("initial acceleration q|u0|", accel0, q * u0)

    # 8. Paper-literal: 1-D along the approach axis, e = x − L, follower behind the
    # safety point: e0 = −(R_s + |u0|); family e = C1 e^{−t/√2} + C2 e^{t/√2} − R_s.
    c1, c2, c3, c4 = C
    rt2 = sp.sqrt(2)
    e0 = -(r_s + u0)
    E = sp.exp
    paper_eqs = (
        sp.Eq(e0, c1 + c2 - r_s),  # 9 (fixed: printed +R_s)
        sp.Eq(-r_s, c1 * E(-t_i / rt2) + c2 * E(t_i / rt2) - r_s),  # 10
        sp.Eq(-r_s, c3 * E(-t_i / rt2) + c4 * E(t_i / rt2) - r_s),  # 11
        sp.Eq(0, c3 * E(-t_f / rt2) + c4 * E(t_f / rt2) - r_s),  # 12 (fixed: printed e^{-t_f/√2} twice)
        sp.Eq(r_s + sp.sqrt(2 * w2), 2 * c4 * E(t_f / rt2)),  # 13
        sp.Eq(w1 - w2, 2 * (c2**2 - c4**2) * E(rt2 * t_i)),  # 14
    )
    paper_printed = (
        sp.Eq(e0, c1 + c2 + r_s),
        sp.Eq(0, c3 * E(-t_f / rt2) + c4 * E(-t_f / rt2) - r_s),
    )
    # Closed form: (12)+(13) give C3 e^{−t_f/√2}, C4 e^{t_f/√2}; (11) then fixes
    # e^{√2 T2} = (√(2w2)+R_s)/(√(2w2)−R_s); (9)+(10) give C1, C2 for a t_i, and (14)
    # collapses to sinh²(t_i/√2) = |u0|²/(2w1 − R_s²).
    p_ti = rt2 * sp.asinh(u0 / sp.sqrt(2 * w1 - r_s**2))
    p_T2 = rt2 * sp.atanh(r_s / sp.sqrt(2 * w2))
    p_tf = p_ti + p_T2
    p_sol = {
        t_i: p_ti,
        t_f: p_tf,
        c2: u0 / (E(rt2 * p_ti) - 1),
        c1: -u0 * E(rt2 * p_ti) / (E(rt2 * p_ti) - 1),
        c4: (r_s + sp.sqrt(2 * w2)) / 2 * E(-p_tf / rt2),
        c3: (r_s - sp.sqrt(2 * w2)) / 2 * E(p_tf / rt2),
    }
    # Checked inside the existence region R_s² < 2w1, R_s² < 2w2, written as
    # w = (R_s² + δ)/2 with δ > 0 so that random positive points stay inside it.
    d1, d2 = sp.symbols("delta1 delta2", positive=True)
    in_region = {w1: (r_s**2 + d1) / 2, w2: (r_s**2 + d2) / 2}
    for k, eq in zip((9, 10, 11, 12, 13, 14), paper_eqs):
        res = (eq.lhs - eq.rhs).subs(p_sol).subs(in_region)
        # eq 14 simplifies symbolically too, but takes ~3 s (tests/test_symbolic.py does it)
        check(f"paper-literal closed form satisfies eq {k}", res, numeric_only=k == 14, log_form=True)
    existence = sp.And(r_s**2 < 2 * w1, r_s**2 < 2 * w2)
    # True cost of the paper-literal path on the paper's functional (q = 1).  The
    # C-form has 0/0 at |u0| = 0, so write the path as sinh profiles: phase 1
    # u = −K sinh((t_i − t)/√2) with K = |u0|/sinh(t_i/√2) = √(2w1 − R_s²), phase 2
    # e + R_s = R_s sinh((t − t_i)/√2)/sinh(T2/√2).
    e_p1 = c1 * E(-t / rt2) + c2 * E(t / rt2) - r_s
    e_p2 = c3 * E(-t / rt2) + c4 * E(t / rt2) - r_s
    K = sp.sqrt(2 * w1 - r_s**2)
    u_p1 = -K * sp.sinh((t_i - t) / rt2)
    v_p2 = r_s * sp.sinh((t - t_i) / rt2) / sp.sinh(T2 / rt2)
    res1 = ((e_p1 + r_s).subs(p_sol) - u_p1.subs(t_i, p_ti)).subs(in_region)
    res2 = ((e_p2 + r_s).subs(p_sol) - v_p2.subs({t_i: p_ti, T2: p_T2})).subs(in_region)
    check("paper-literal phase 1 is −K sinh((t_i−t)/√2)", res1, numeric_only=True)
    check("paper-literal phase 2 is R_s sinh((t−t_i)/√2)/sinh(T2/√2) − R_s", res2, numeric_only=True)
    cost_p1 = _integrate_exp(w1 + u_p1.diff(t) ** 2 + u_p1**2, t, 0, t_i)
    tau = sp.Symbol("tau", positive=True)
    cost_p2 = _integrate_exp(w2 + v_p2.subs(t, t_i + tau).diff(tau) ** 2, tau, 0, T2)
    cost_p = sp.simplify(cost_p1).subs(t_i, p_ti) + sp.simplify(cost_p2).subs(T2, p_T2)

    out = Derivation(
        w1=w1, w2=w2, q=q, r_s=r_s, u0=u0, t=t, t_i=t_i, t_f=t_f, T2=T2, C=C, u=u, e=e,
        lagrangian_1=lag1, lagrangian_2=lag2,
        euler_lagrange_1=el1, euler_lagrange_2=el2,
        paper_summed_el=summed, paper_summed_el_absolute=summed_abs,
        paper_eq6_printed=eq6_printed, paper_family_absolute=family,
        general_1=gen1, general_2=gen2, general_paper_summed=gen_summed,
        hamiltonian_1=ham1, hamiltonian_2=ham2,
        hamiltonian_1_rate=ham1_rate, hamiltonian_2_rate=ham2_rate,
        phase2_radius=radius2, transversality=transversality, phase2_duration=T2_opt,
        phase2_speed=speed2, phase2_cost_of_T2=cost2_T,
        phase1_general_bcs=rho_bcs, phase1_radius=rho, hamiltonian_1_on_path=ham1_path,
        corner_condition=corner, phase1_end_speed=end_speed1, sinh_a=sinh_a,
        t_i_closed=t_i_closed, t_f_closed=t_f_closed,
        phase1_cost_of_ti=cost1_spec, cost_of_ti=cost_of_ti, cost=cost,
        snap_sq_of_ti=snap_sq_spec, snap_sq=snap_sq, snap_sq_series=snap_sq_series,
        snap_l2=sp.sqrt(snap_sq), snap_l1_of_ti=snap_l1_spec, snap_l1=snap_l1,
        initial_speed_of_ti=speed0_ti, initial_speed=speed0, initial_accel=accel0,
        paper_e0=e0, paper_equations=paper_eqs, paper_equations_printed=paper_printed,
        paper_solution=p_sol, paper_t_i=p_ti, paper_t_f=p_tf, paper_existence=existence,
        paper_path_1=-r_s + u_p1,
        paper_path_2=-r_s + v_p2,
        paper_cost=cost_p,
        checks=tuple(checks),
    )
    failed = [c.name for c in out.checks if not c.passed]
    if failed:
        raise RuntimeError(f"symbolic derivation failed its checks: {failed}")
    return out


# --------------------------------------------------------------------------- numpy functions

Fn = Callable[..., np.ndarray]


@dataclass(frozen=True)
class PlannerFunctions:
    """Numpy functions of ``(u0_norm, w1, w2, r_s, q)`` lambdified from `derive`.

    Every function broadcasts its five array arguments (|u0| in m, w1 and w2 in
    m²/s², R_s in m, q in 1/s²) and returns a float64 array.  Inputs are not
    validated (the planner does that).  The paper-literal functions ignore ``q``
    (the paper's functional is q = 1) and return NaN where no paper-literal
    solution exists (``R_s² ≥ 2w1`` or ``R_s² ≥ 2w2``).

    Args:
        t_i: Switch time, s.
        t_f: Final (docking) time, s.
        cost: Optimal cost J*.
        snap_l2: √∫|snap|² dt over the smooth parts, m/s^3.5.
        snap_l1: ∫|snap| dt, m/s³.
        initial_speed: Relative speed at t = 0, m/s.
        initial_accel: Acceleration at t = 0, m/s².
        paper_t_i: Paper-literal switch time, s.
        paper_t_f: Paper-literal final time, s.
        paper_cost: Paper-literal path's cost on the paper's functional (q = 1).
    """

    t_i: Fn
    t_f: Fn
    cost: Fn
    snap_l2: Fn
    snap_l1: Fn
    initial_speed: Fn
    initial_accel: Fn
    paper_t_i: Fn
    paper_t_f: Fn
    paper_cost: Fn


def _wrap(f: Callable[..., object], paper: bool = False) -> Fn:
    """Broadcast a lambdified function's output to its inputs' shape, as float64.

    Args:
        f: Lambdified function of (u0_norm, w1, w2, r_s, q).
        paper: Mask the result to NaN outside the paper-literal existence region.
    """

    def g(u0_norm: np.ndarray, w1: np.ndarray, w2: np.ndarray, r_s: np.ndarray, q: np.ndarray) -> np.ndarray:
        args = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (u0_norm, w1, w2, r_s, q)))
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            out = np.broadcast_to(np.asarray(f(*args), dtype=np.float64), args[0].shape).copy()
        if paper:
            _, a1, a2, rs, _ = args
            out[~((rs**2 < 2.0 * a1) & (rs**2 < 2.0 * a2))] = np.nan
        return out

    g.__doc__ = "Numpy function of (u0_norm, w1, w2, r_s, q) lambdified from the symbolic derivation."
    if paper:
        g.__doc__ += " NaN where no paper-literal solution exists."
    return g


@functools.lru_cache(maxsize=1)
def lambdified() -> PlannerFunctions:
    """Numpy-callable closed forms from the derivation (cached).

    Returns:
        A `PlannerFunctions` whose members take ``(u0_norm, w1, w2, r_s, q)``.
    """
    d = derive()
    args = (d.u0, d.w1, d.w2, d.r_s, d.q)

    def lam(expr: sp.Expr) -> Callable[..., object]:
        return sp.lambdify(args, expr, modules="numpy", cse=True)

    # Series branch for small S avoids cancellation in the exact snap integral.
    snap_sq = sp.Piecewise((d.snap_sq_series, d.sinh_a < _SNAP_SERIES_BELOW), (d.snap_sq, True))
    p_cost = d.paper_cost
    return PlannerFunctions(
        t_i=_wrap(lam(d.t_i_closed)),
        t_f=_wrap(lam(d.t_f_closed)),
        cost=_wrap(lam(d.cost)),
        snap_l2=_wrap(lam(sp.sqrt(snap_sq))),
        snap_l1=_wrap(lam(d.snap_l1)),
        initial_speed=_wrap(lam(d.initial_speed)),
        initial_accel=_wrap(lam(d.initial_accel)),
        paper_t_i=_wrap(lam(d.paper_t_i), paper=True),
        paper_t_f=_wrap(lam(d.paper_t_f), paper=True),
        paper_cost=_wrap(lam(p_cost), paper=True),
    )


# --------------------------------------------------------------------------- text


def derivation_text(unicode: bool = True) -> str:
    """A numbered, plain-text account of the derivation (for ``workbench derive``).

    Args:
        unicode: Pretty-print with Unicode box characters (else ASCII only).

    Returns:
        The text, lines separated by ``\\n``.
    """
    d = derive()
    lines: list[str] = []

    def say(text: str = "") -> None:
        lines.append(text)

    def show(label: str, expr: object) -> None:
        body = sp.pretty(expr, use_unicode=unicode, wrap_line=False)
        pad = "      "
        if "\n" in body:
            say(f"   {label}:")
            for row in body.split("\n"):
                say(pad + row)
        else:
            say(f"   {label}: {body}")

    say("Two-phase interception path, corrected (SPEC section 2) - symbolic derivation")
    say("Relative offset e = x - D (m), safety point s = -R_s*d, u = e - s, u0 = e0 - s,")
    say("|u_0| = |u0|.  Per axis; the 3-D cost is the sum over axes.  q = 1 is the paper.")
    say()
    say("1. Lagrangians (phase 1 on [0, t_i], phase 2 on [t_i, t_f])")
    show("L1", d.lagrangian_1)
    show("L2", d.lagrangian_2)
    say()
    say("2. Euler-Lagrange equation of each phase, on its own interval")
    show("phase 1", d.euler_lagrange_1)
    show("phase 2", d.euler_lagrange_2)
    say("   The paper (eq 5) instead adds both phases' expressions into one ODE:")
    show("summed, relative", d.paper_summed_el)
    show("summed, paper's absolute coords", d.paper_summed_el_absolute)
    show("printed eq 6 (sign of L flipped)", d.paper_eq6_printed)
    show("paper's family eq 7 (solves the summed ODE, not printed eq 6)", d.paper_family_absolute)
    say("   The sum is not a necessary condition: each integral has its own interval.")
    say()
    say("3. General solutions (dsolve)")
    show("phase 1", d.general_1)
    show("phase 2", d.general_2)
    show("paper's summed ODE", d.general_paper_summed)
    say()
    say("4. Hamiltonians H = xdot dL/dxdot - L, constant along extremals")
    show("H1", d.hamiltonian_1)
    show("H2", d.hamiltonian_2)
    show("dH1/dt on the general solution", d.hamiltonian_1_rate)
    show("dH2/dt on the general solution", d.hamiltonian_2_rate)
    say()
    say("5. Phase 2 and transversality at the free final time t_f (e(t_f) = 0 fixed)")
    show("distance to docking point along the line e(t_i) = s -> e(t_f) = 0, T_2 = t_f - t_i", d.phase2_radius)
    show("H2 = 0 at t_f", d.transversality)
    show("T_2", d.phase2_duration)
    show("relative speed", d.phase2_speed)
    show("cross-check: phase-2 cost as a function of T_2 (minimum at the same T_2)", d.phase2_cost_of_T2)
    say()
    say("6. Phase 1 and the corner condition at the free switch time t_i (e(t_i) = s fixed)")
    show("BCs rho(0) = |u0|, rho(t_i) = 0 on the general solution", d.phase1_general_bcs)
    show("= (u(t) = u0 rho(t)/|u0|, a straight line in u)", d.phase1_radius)
    show("H1 on this path (constant)", d.hamiltonian_1_on_path)
    show("H continuous at t_i, H2 = 0: H1(t_i-) = H2(t_i+)", d.corner_condition)
    show("sinh(sqrt(q) t_i)", d.sinh_a)
    show("|udot(t_i)|", d.phase1_end_speed)
    say("   H1 = 0 on the whole of phase 1.")
    say()
    say("7. Closed forms")
    show("t_i", d.t_i_closed)
    show("t_f", d.t_f_closed)
    show("phase-1 cost, integral of L1 along the path (minimum over t_i at the t_i above)", d.phase1_cost_of_ti)
    show("J* (SPEC's form)", d.cost_of_ti)
    show("J* (explicit)", d.cost)
    show("integral |snap|^2 dt (SPEC's form, a = sqrt(q) t_i)", d.snap_sq_of_ti)
    show("integral |snap|^2 dt (explicit)", d.snap_sq)
    show("integral |snap| dt (SPEC's form)", d.snap_l1_of_ti)
    show("integral |snap| dt (explicit)", d.snap_l1)
    show("initial relative speed", d.initial_speed)
    show("initial acceleration", d.initial_accel)
    say()
    say("8. Paper-literal mode (q = 1, 1-D along the approach axis, e0 = -(R_s + |u0|))")
    for k, eq in zip((9, 10, 11, 12, 13, 14), d.paper_equations):
        show(f"eq {k}", eq)
    show("printed eq 9 (typo, +R_s)", d.paper_equations_printed[0])
    show("printed eq 12 (typo, e^(-t_f/sqrt 2) twice)", d.paper_equations_printed[1])
    show("t_i", d.paper_t_i)
    show("t_f", d.paper_t_f)
    show("exists iff", d.paper_existence)
    say("   (the paper states only R_s^2 < 2 w2)")
    show("path, phase 1 (e along the axis)", d.paper_path_1)
    show("path, phase 2 (T_2 = t_f - t_i)", d.paper_path_2)
    say()
    say("Checks")
    for k, c in enumerate(d.checks, 1):
        say(f"   {k:2d}. [{'ok' if c.passed else 'FAILED'}, {c.method}] {c.name}")
    text = "\n".join(lines)
    return text if unicode else _to_ascii(text)


_ASCII = {
    "√": "sqrt", "∫": "int ", "²": "^2", "³": "^3", "⁵": "^5", "−": "-", "ρ": "rho",
    "≥": ">=", "·": "*", "→": "->",
}


def _to_ascii(text: str) -> str:
    """Transliterate the few non-ASCII characters of the check names."""
    text = re.sub(r"√([A-Za-z0-9_]+)", r"sqrt(\1)", text)
    for k, v in _ASCII.items():
        text = text.replace(k, v)
    # combining dots (u̇, ü) decompose to u + mark: keep the letter, mark it with '
    text = unicodedata.normalize("NFKD", text).replace("\u0307", "'").replace("\u0308", "''")
    return text.encode("ascii", "replace").decode("ascii")
