"""The smooth-path derivation (`derive_smooth`, orders 2 and 3) against independent facts.

* every identity of the derivation holds; its Euler–Lagrange equations, momenta,
  energies and corner conditions equal forms typed in here by hand;
* from the lambdified symbolic results only (companion matrices, scipy's ``expm``
  for fixed times, the linear boundary system, the energy and the Lagrangian):
  the reference solutions below, computed by an independent solver, have both
  energies zero at their times, satisfy every boundary and corner condition, and
  their cost by quadrature matches; the energies are the derivatives of the
  fixed-time cost (finite differences); the reference scenarios quoted in
  docs/method.md are roots of the energy conditions;
* ``c_2 → 0`` with a free initial velocity tends to the order-1 closed form.

This checks the smooth planner independently: nothing here imports it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as spsl
import sympy as sp
from scipy.linalg import expm
from scipy.optimize import fsolve

from workbench.cli import main
from workbench.errors import ParameterError
from workbench.planning.symbolic import (
    SmoothDerivation,
    SmoothFunctions,
    derivation_text,
    derive,
    derive_smooth,
    lambdified,
    smooth_lambdified,
)

ORDERS = (2, 3)

# Optimal paths from an independent reference solver (quadrature cost to ~1e-8).
# e0, v0, a0: relative start state (a0 used by order 3 only); approach = d̂
# (s = −r_s d̂); contact_speed = v_c; c_1 = 1.
CASES: tuple[dict[str, Any], ...] = (
    {
        "order": 2, "w1": 2.4926735718801156, "w2": 1.669837382109302, "r_s": 1.106064853638627,
        "q": 1.0, "contact_speed": 0.0, "c2": 0.32938262888871217, "c3": 0.0,
        "e0": (1.9044517343500544, 6.047177669155146, 4.197035313695078),
        "v0": (-1.6410912578190668, 3.067727051442052, -4.062901914506926),
        "a0": (0.0, 0.0, 0.0),
        "approach": (-0.2504764993122998, -0.7953343557989501, -0.5520007117550888),
        "t_i": 2.7825247263790946, "t_f": 4.123538187023369, "cost": 95.92287725124264,
    },
    {
        "order": 3, "w1": 1.7872220506784258, "w2": 1.6655150633132227, "r_s": 2.3343355463857045,
        "q": 2.0, "contact_speed": 0.0, "c2": 0.0, "c3": 0.4465208908382632,
        "e0": (-14.250318841038581, 1.1800761286004984, 13.880244882726206),
        "v0": (0.630126568490452, 0.263062508424053, 1.0527737288647285),
        "a0": (-0.07274237613519212, 0.024092666721191577, -0.097633657757186),
        "approach": (0.7150901042824425, -0.05921697410951752, -0.6965195566060141),
        "t_i": 3.109032871505851, "t_f": 5.08110952577544, "cost": 1126.4632914508838,
    },
    {
        "order": 2, "w1": 1.1689982614094636, "w2": 2.700830384952072, "r_s": 1.5195816197368464,
        "q": 1.0, "contact_speed": 0.3, "c2": 0.6757454502482736, "c3": 0.0,
        "e0": (-5.787820619116359, -3.646660029951781, 2.2765953858053876),
        "v0": (-0.2015156250364706, -0.7665374546641118, 0.5097952914705162),
        "a0": (0.0, 0.0, 0.0),
        "approach": (0.8027816040872315, 0.5057986038365555, -0.31576806123501877),
        "t_i": 2.996635854988512, "t_f": 4.475026066778902, "cost": 70.36340734410604,
    },
    {
        "order": 3, "w1": 1.448615428875781, "w2": 2.946869711028054, "r_s": 1.6799833860212205,
        "q": 2.0, "contact_speed": 0.0, "c2": 0.3189982903941661, "c3": 1.0470303413379036,
        "e0": (6.1521789455243505, -10.39493026398997, 1.046958513307223),
        "v0": (0.22002467936608805, -0.08220332355760031, 0.05817567234188679),
        "a0": (-0.550382654464995, -0.8667730412428264, -1.7133317393161576),
        "approach": (-0.5074231618362794, 0.8573593889785442, -0.08635168187366225),
        "t_i": 3.497437921060018, "t_f": 5.541291109258868, "cost": 479.53606758633714,
    },
    {
        "order": 2, "w1": 1.2510502036976758, "w2": 2.685192565373761, "r_s": 1.8244294766769076,
        "q": 1.0, "contact_speed": 0.0, "c2": 0.8605668887870976, "c3": 0.0,
        "e0": (-8.291429622196349, -1.4171526561703516, -6.183599647502569),
        "v0": (-2.709201399204064, 3.1427058678693203, -1.9145035918918694),
        "a0": (0.0, 0.0, 0.0),
        "approach": (0.7942003111626348, 0.1357429456414187, 0.5923003616897132),
        "t_i": 3.6091587563541494, "t_f": 5.490411182500296, "cost": 216.4222009179076,
    },
    {
        "order": 3, "w1": 1.0660587067428602, "w2": 0.996302869981682, "r_s": 1.2262539011007032,
        "q": 0.5, "contact_speed": 0.0, "c2": 0.0, "c3": 0.9026658046555692,
        "e0": (10.435272671533417, -11.913618888540187, 6.090842441894915),
        "v0": (-0.05183809120705261, -0.01157341380547333, 0.044990821425316296),
        "a0": (0.5594641825296666, 1.2761463146293077, 0.056631858339528586),
        "approach": (-0.6149816518793199, 0.7021049908855416, -0.3589514585921005),
        "t_i": 4.963872057550093, "t_f": 7.288015122037208, "cost": 338.7925398024341,
    },
    {
        "order": 2, "w1": 2.356918545537599, "w2": 1.9516321596320565, "r_s": 1.3532990076725167,
        "q": 2.0, "contact_speed": 0.3, "c2": 0.4704815349161996, "c3": 0.0,
        "e0": (-3.345782323768658, -4.779713945379401, 9.456683935873917),
        "v0": (4.306933615449014, 0.13916701890006372, 0.18976292402211262),
        "a0": (0.0, 0.0, 0.0),
        "approach": (0.3011057688070549, 0.43015334021496215, -0.8510601740729168),
        "t_i": 2.5213409103514746, "t_f": 3.810081636916127, "cost": 240.32496642745895,
    },
    {
        "order": 3, "w1": 1.5287920587449373, "w2": 2.4100752210961716, "r_s": 2.130443576583543,
        "q": 2.0, "contact_speed": 0.3, "c2": 0.0566024762626115, "c3": 1.2228512091961974,
        "e0": (-13.037579687160298, 3.4908342492863635, -0.6997713451515698),
        "v0": (0.7419667466312692, -0.9006574954306364, 2.149156936875107),
        "a0": (0.04755007771443874, 0.05019494647587903, -0.11733788801155044),
        "approach": (0.9646777856651879, -0.2582941262512234, 0.051777545212442655),
        "t_i": 3.4716644120480673, "t_f": 5.725808689118804, "cost": 479.55289659505127,
    },
)


@pytest.fixture(scope="module", params=ORDERS, ids=lambda m: f"m{m}")
def d(request: pytest.FixtureRequest) -> SmoothDerivation:
    return derive_smooth(request.param)


def _fns(m: int) -> SmoothFunctions:
    return smooth_lambdified(m)


def _weights(case: dict[str, Any]) -> tuple[float, ...]:
    return (1.0, case["c2"]) if case["order"] == 2 else (1.0, case["c2"], case["c3"])


def _derivs(d: SmoothDerivation, n: int) -> list[sp.Expr]:
    u, t = d.u, d.t
    return [u(t)] + [u(t).diff(t, k) for k in range(1, n + 1)]


# ----------------------------------------------------------------------------- symbolic


def test_every_smooth_check_passes(d: SmoothDerivation) -> None:
    failed = [c.name for c in d.checks if not c.passed]
    assert not failed
    assert len(d.checks) >= 30
    assert all(c.method == "symbolic" for c in d.checks)
    assert d.checks == tuple(c for step in d.steps for c in step.checks)


def test_euler_lagrange_equals_the_expected_polynomial(d: SmoothDerivation) -> None:
    u = _derivs(d, 6)
    c1, c2 = d.c[0], d.c[1]
    if d.order == 2:
        expected = 2 * d.q * u[0] - 2 * c1 * u[2] + 2 * c2 * u[4]
    else:
        expected = 2 * d.q * u[0] - 2 * c1 * u[2] + 2 * c2 * u[4] - 2 * d.c[2] * u[6]
    assert sp.expand(d.euler_lagrange_1.lhs - expected) == 0
    assert sp.expand(d.euler_lagrange_2.lhs - expected.subs(d.q, 0)) == 0
    assert d.euler_lagrange_1.rhs == 0
    # it is sympy's own Euler–Lagrange operator, not a copy of the expected form
    assert sp.expand(d.euler_lagrange_1.lhs - (expected + u[0])) != 0


def test_characteristic_polynomial_and_companion_eigenvalues(d: SmoothDerivation) -> None:
    lam, c = d.lam, d.c
    typed = -c[0] * lam**2 + c[1] * lam**4 + d.q - (c[2] * lam**6 if d.order == 3 else 0)
    assert sp.expand(d.char_poly_1 - typed) == 0
    rng = np.random.default_rng(3)
    fns = _fns(d.order)
    for _ in range(5):
        weights = (1.0, *rng.uniform(0.05, 2.0, d.order - 1))
        qk = float(rng.uniform(0.2, 3.0))
        a = fns.companion(weights, qk)
        assert a.shape == (2 * d.order, 2 * d.order)
        np.testing.assert_array_equal(np.diag(a, 1), 1.0)
        if d.order == 2:
            coeffs = [weights[1], 0, -1, 0, qk]
        else:
            coeffs = [-weights[2], 0, weights[1], 0, -1, 0, qk]
        roots = np.roots(coeffs)
        eig = np.linalg.eigvals(a)
        for r in roots:
            assert np.min(np.abs(eig - r)) < 1e-9 * max(1.0, abs(r))
        # phase 2 (q_k = 0): a double eigenvalue 0 (straight lines)
        assert np.sum(np.abs(np.linalg.eigvals(fns.companion(weights, 0.0))) < 1e-6) == 2


def _typed_momenta_energy(
    d: SmoothDerivation, u: Sequence[sp.Expr], w: sp.Expr, q: sp.Expr
) -> tuple[tuple[sp.Expr, ...], sp.Expr]:
    """The momenta and energy of one axis, derived by hand (u = [u, u', …, u^(6)])."""
    c = d.c
    p: tuple[Any, ...]
    if d.order == 2:
        p = (2 * c[0] * u[1] - 2 * c[1] * u[3], 2 * c[1] * u[2])
        energy = c[0] * u[1] ** 2 - 2 * c[1] * u[1] * u[3] + c[1] * u[2] ** 2 - w - q * u[0] ** 2
    else:
        p = (
            2 * c[0] * u[1] - 2 * c[1] * u[3] + 2 * c[2] * u[5],
            2 * c[1] * u[2] - 2 * c[2] * u[4],
            2 * c[2] * u[3],
        )
        energy = (
            c[0] * u[1] ** 2 - 2 * c[1] * u[1] * u[3] + c[1] * u[2] ** 2
            + 2 * c[2] * u[1] * u[5] - 2 * c[2] * u[2] * u[4] + c[2] * u[3] ** 2 - w - q * u[0] ** 2
        )
    return p, energy


def test_momenta_energy_and_corner_equal_hand_derived_forms(d: SmoothDerivation) -> None:
    u = _derivs(d, 6)
    c = d.c
    p, energy = _typed_momenta_energy(d, u, d.w1, d.q)
    assert len(d.momenta) == d.order
    for got, want in zip(d.momenta, p):
        assert sp.expand(got - want) == 0
    assert sp.expand(d.energy_1 - energy) == 0
    assert sp.expand(d.energy_2 - energy.subs({d.w1: d.w2, d.q: 0})) == 0
    # conservation needs the EL equation: dE/dt is not identically 0 ...
    assert sp.expand(d.energy_rate) != 0
    # ... but vanishes once the top derivative is eliminated with it
    assert d.energy_rate_on_solutions == 0
    top = sp.solve(d.euler_lagrange.lhs, u[2 * d.order])[0]
    assert sp.simplify(d.energy_rate.subs(u[2 * d.order], top)) == 0
    # interior point: only the top derivative u^(2m−1) jumps
    assert set(d.corner_jumps.values()) == {0}
    assert len(d.corner_jumps) == d.order - 1
    assert d.corner_jump_symbols[-1] not in d.corner_jumps
    # the natural conditions of a free initial velocity (and acceleration)
    z = d.z
    if d.order == 2:
        assert d.natural_start_conditions == {z[2]: 0}
    else:
        assert d.natural_start_conditions == {z[3]: 0, z[4]: c[1] * z[2] / c[2]}


def test_energy_in_three_dimensions(d: SmoothDerivation) -> None:
    t = d.t
    e = [sp.Function(f"e_{a}")(t) for a in "xyz"]
    sv = sp.symbols("s_x s_y s_z", real=True)
    # per axis in u = e_a − s_a with w = 0, and w once
    total = -d.w_k
    for f, s in zip(e, sv):
        u = [f - s] + [sp.diff(f, t, k) for k in range(1, 7)]
        total += _typed_momenta_energy(d, u, 0, d.q_k)[1]
    assert sp.expand(d.energy_3d - total) == 0
    if d.order == 2:
        # the vector form |ė|² − 2c_2 ė·e⃛ + c_2|ë|² − w − q|e − s|² (c_1 = 1)

        def dot(i: int, j: int) -> sp.Expr:
            return sum(sp.diff(f, t, i) * sp.diff(f, t, j) for f in e)

        c2 = d.c[1]
        typed = dot(1, 1) - 2 * c2 * dot(1, 3) + c2 * dot(2, 2) - d.w_k - d.q_k * sum(
            (f - s) ** 2 for f, s in zip(e, sv)
        )
        assert sp.expand(d.energy_3d.subs(d.c[0], 1) - typed) == 0


def test_limit_recovers_order_one_equations(d: SmoothDerivation) -> None:
    one = derive()
    assert sp.expand(d.limit_euler_lagrange.lhs - one.euler_lagrange_1.lhs) == 0
    assert sp.expand(d.limit_energy - one.hamiltonian_1) == 0
    assert sp.expand(d.limit_char_poly - (d.q - d.lam**2)) == 0
    if d.order == 2:
        slow, fast = d.limit_roots
        c2 = d.c[1]
        assert sp.limit(slow, c2, 0, "+") == d.q
        assert sp.limit(fast, c2, 0, "+") == sp.oo


def test_boundary_matrix_is_shared_by_the_axes() -> None:
    rng = np.random.default_rng(9)
    for m in ORDERS:
        fns = _fns(m)
        p1, p2 = rng.normal(size=(2, 2 * m, 2 * m))
        m1, b1 = fns.bc_system(p1, p2, rng.normal(size=m), 0.7, 0.2)
        m2, b2 = fns.bc_system(p1, p2, rng.normal(size=m), -1.1, 0.0)
        assert m1.shape == (m + 1, m + 1) and b1.shape == (m + 1,)
        np.testing.assert_array_equal(m1, m2)
        assert not np.allclose(b1, b2)


@pytest.mark.parametrize("bad", [1, 4, 0, 2.0, True, "2"])
def test_bad_order_is_a_parameter_error(bad: object) -> None:
    with pytest.raises(ParameterError, match="order"):
        derive_smooth(bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="order"):
        smooth_lambdified(bad)  # type: ignore[arg-type]


def test_smooth_derivation_text_comes_from_its_steps(d: SmoothDerivation) -> None:
    text = derivation_text(orders=(d.order,))
    assert text.startswith(d.intro[0])
    assert len(d.steps) == 10
    for k, step in enumerate(d.steps, 1):
        assert f"\n{k}. {step.title}\n" in text
        for entry in step.entries:
            assert entry.label in text
    for k, check in enumerate(d.checks, 1):
        assert f"{k:2d}. [ok, symbolic] {check.name}" in text
    assert "FAILED" not in text
    assert derivation_text(unicode=False, orders=(d.order,)).isascii()


def test_derive_command_orders(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["derive", "--order", "2"]) == 0
    out = capsys.readouterr().out
    assert "order m = 2" in out and "order m = 3" not in out and "Two-phase interception" not in out
    assert main(["derive", "--ascii"]) == 0
    out = capsys.readouterr().out
    assert out.isascii()
    assert "Two-phase interception" in out and "order m = 2" in out and "order m = 3" in out
    assert "FAILED" not in derivation_text(orders=(1, 2, 3))


# ----------------------------------------------------------------------------- numeric paths

_XG, _WG = np.polynomial.legendre.leggauss(16)


@dataclass(frozen=True)
class _Path:
    """A two-phase path of fixed times from the symbolic results (per-axis states in rows)."""

    weights: tuple[float, ...]
    q: float
    w1: float
    w2: float
    a1: np.ndarray  # companion matrices
    a2: np.ndarray
    z_start: np.ndarray  # (3, 2m): u-state at 0
    z_left: np.ndarray  # (3, 2m): u-state at t_i−
    z_right: np.ndarray  # (3, 2m): e-state at t_i+
    z_end: np.ndarray  # (3, 2m): e-state at t_f
    t_i: float
    t_f: float


def _start_state(case: dict[str, Any], s: np.ndarray) -> np.ndarray:
    """(3, m) start values u, u', (u'') per axis."""
    cols = [np.asarray(case["e0"]) - s, np.asarray(case["v0"]), np.asarray(case["a0"])]
    return np.stack(cols[: case["order"]], axis=1)


def _solve_fixed_times(case: dict[str, Any], t_i: float, t_f: float) -> _Path:
    """The optimal path for fixed (t_i, t_f): expm of the companion matrices + the boundary system."""
    m = case["order"]
    fns = _fns(m)
    weights = _weights(case)
    a1, a2 = fns.companion(weights, case["q"]), fns.companion(weights, 0.0)
    phi1, phi2 = expm(a1 * t_i), expm(a2 * (t_f - t_i))
    dhat = np.asarray(case["approach"])
    s = -case["r_s"] * dhat
    v = case["contact_speed"] * dhat
    start = _start_state(case, s)
    z0 = np.zeros((3, 2 * m))
    zr = np.zeros((3, 2 * m))
    for a in range(3):
        mat, rhs = fns.bc_system(phi1, phi2, start[a], s[a], v[a])
        x = np.linalg.solve(mat, rhs)
        z0[a] = np.concatenate([start[a], x[:m]])
        zr[a] = phi1 @ z0[a]
        zr[a, 0] += s[a]  # e = u + s
        zr[a, -1] += x[m]  # the top derivative's jump at t_i
    return _Path(
        weights, case["q"], case["w1"], case["w2"], a1, a2,
        z0, (phi1 @ z0.T).T, zr, (phi2 @ zr.T).T, t_i, t_f,
    )


def _phase_cost(
    fns: SmoothFunctions, a: np.ndarray, z: np.ndarray, duration: float, weights: Sequence[float], qk: float,
    w: float, segments: int = 24,
) -> float:
    """∫ (w + Σ_axes L_axis) dt over one phase, Gauss–Legendre on equal segments."""
    h = duration / segments
    nodes = np.stack([expm(a * (x + 1.0) * h / 2.0) for x in _XG])  # (nodes, n, n)
    step = expm(a * h)
    total = 0.0
    for _ in range(segments):
        zn = np.einsum("oij,aj->aoi", nodes, z)  # (axes, nodes, n)
        lag = fns.lagrangian(zn, weights, qk).sum(axis=0) + w
        total += float(lag @ _WG) * h / 2.0
        z = (step @ z.T).T
    return total


def _cost(p: _Path) -> float:
    fns = _fns(len(p.weights))
    return _phase_cost(fns, p.a1, p.z_start, p.t_i, p.weights, p.q, p.w1) + _phase_cost(
        fns, p.a2, p.z_right, p.t_f - p.t_i, p.weights, 0.0, p.w2
    )


def _energies(p: _Path) -> tuple[float, float, float, float]:
    """E_1(0), E_1(t_i−), E_2(t_i+), E_2(t_f) of the 3-D path (w counted once)."""
    fns = _fns(len(p.weights))
    def e1(z: np.ndarray) -> float:
        return float(fns.energy(z, p.weights, p.q).sum()) - p.w1

    def e2(z: np.ndarray) -> float:
        return float(fns.energy(z, p.weights, 0.0).sum()) - p.w2

    return e1(p.z_start), e1(p.z_left), e2(p.z_right), e2(p.z_end)


@pytest.mark.parametrize("k", range(len(CASES)), ids=lambda k: f"case{k}-m{CASES[k]['order']}")
def test_reference_solution_from_the_symbolic_results(k: int) -> None:
    case = CASES[k]
    m = case["order"]
    p = _solve_fixed_times(case, case["t_i"], case["t_f"])
    # free-time conditions at the reference times; E conserved on each phase
    e10, e1i, e2i, e2f = _energies(p)
    assert abs(e10) <= 1e-6 and abs(e2f) <= 1e-6
    assert abs(e1i - e10) <= 1e-8 * case["w1"] and abs(e2i - e2f) <= 1e-8 * case["w2"]
    # cost by quadrature
    assert abs(_cost(p) - case["cost"]) <= 1e-6 * case["cost"]
    # the boundary and corner conditions hold on the path
    dhat = np.asarray(case["approach"])
    s = -case["r_s"] * dhat
    np.testing.assert_allclose(p.z_start[:, :m], _start_state(case, s), atol=1e-12)
    np.testing.assert_allclose(p.z_left[:, 0], 0.0, atol=1e-9)  # e(t_i) = s
    np.testing.assert_allclose(p.z_right[:, 0], s, atol=1e-9)
    np.testing.assert_allclose(p.z_right[:, 1 : 2 * m - 1], p.z_left[:, 1 : 2 * m - 1], atol=1e-12)
    end = np.zeros((3, m))
    end[:, 1] = case["contact_speed"] * dhat
    np.testing.assert_allclose(p.z_end[:, :m], end, atol=1e-9)


@pytest.mark.parametrize("k", [0, 1], ids=["m2", "m3"])
def test_reference_solution_is_a_local_minimum_over_the_times(k: int) -> None:
    case = CASES[k]
    best = _cost(_solve_fixed_times(case, case["t_i"], case["t_f"]))
    for di in (-0.02, 0.0, 0.02):
        for df in (-0.02, 0.0, 0.02):
            if di == df == 0.0:
                continue
            other = _cost(_solve_fixed_times(case, case["t_i"] + di, case["t_f"] + df))
            assert other > best + 1e-7


@pytest.mark.parametrize("k", [0, 1, 2, 3], ids=lambda k: f"case{k}-m{CASES[k]['order']}")
def test_energies_are_the_time_derivatives_of_the_fixed_time_cost(k: int) -> None:
    # dJ/dt_i = E_2(t_i+) − E_1(t_i−), dJ/dt_f = −E_2(t_f), away from the optimum
    case = CASES[k]
    ti, tf = case["t_i"] + 0.25, case["t_f"] + 0.4
    _, e1i, e2i, e2f = _energies(_solve_fixed_times(case, ti, tf))
    h = 1e-4

    def cost(a: float, b: float) -> float:
        return _cost(_solve_fixed_times(case, a, b))

    d_ti = (cost(ti + h, tf) - cost(ti - h, tf)) / (2 * h)
    d_tf = (cost(ti, tf + h) - cost(ti, tf - h)) / (2 * h)
    assert abs(e2i - e1i) > 1e-2 and abs(e2f) > 1e-2  # not at a stationary point
    assert abs(d_ti - (e2i - e1i)) <= 1e-5 * (1 + abs(d_ti))
    assert abs(d_tf + e2f) <= 1e-5 * (1 + abs(d_tf))


# The reference scenario: follower 6 m behind, 6 m beside and 1 m below a leader at
# 4 m/s, hovering; w1 = 1.5, w2 = 1.8, R_s = 1.5, q = 1, v_c = 0, d̂ towards the leader.
_E0 = (-6.0, 6.0, -1.0)
_SCENARIO: dict[str, Any] = {
    "w1": 1.5, "w2": 1.8, "r_s": 1.5, "q": 1.0, "contact_speed": 0.0,
    "e0": _E0, "v0": (-4.0, 0.0, 0.0), "a0": (0.0, 0.0, 0.0),
    "approach": tuple(-np.asarray(_E0) / np.linalg.norm(_E0)),
}


@pytest.mark.parametrize(
    ("order", "c2", "c3", "t_i", "t_f", "tol"),
    [(2, 0.2, 0.0, 2.9282, 4.4587, 1e-4), (3, 0.0, 0.2, 3.3328, 5.2917, 1e-4), (3, 0.0, 1.0, None, 6.497, 1e-3)],
    ids=["m2-c2=0.2", "m3-c3=0.2", "m3-c3=1"],
)
def test_quoted_scenarios_are_roots_of_the_energy_conditions(
    order: int, c2: float, c3: float, t_i: float | None, t_f: float, tol: float
) -> None:
    case = {**_SCENARIO, "order": order, "c2": c2, "c3": c3}

    def energies(x: np.ndarray) -> list[float]:
        e10, _, _, e2f = _energies(_solve_fixed_times(case, float(x[0]), float(x[1])))
        return [e10, e2f]

    guess = [t_i if t_i is not None else 0.64 * t_f, t_f]
    x, _, ier, msg = fsolve(energies, guess, full_output=True, xtol=1e-10)
    assert ier == 1, msg
    assert max(abs(v) for v in energies(x)) < 1e-9
    if t_i is not None:
        assert abs(x[0] - t_i) <= tol
    assert abs(x[1] - t_f) <= tol


# ----------------------------------------------------------------------------- limit c_2 → 0


class _SparseSystem:
    """A square sparse linear system built one equation at a time."""

    def __init__(self) -> None:
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.vals: list[float] = []
        self.rhs: list[float] = []

    def equation(self, terms: list[tuple[int, float]], value: float) -> None:
        """Add ``Σ coef·x[col] = value``."""
        for col, coef in terms:
            self.rows.append(len(self.rhs))
            self.cols.append(col)
            self.vals.append(coef)
        self.rhs.append(value)

    def solve(self, n: int) -> np.ndarray:
        assert len(self.rhs) == n, "as many equations as unknowns"
        mat = sps.csc_matrix((self.vals, (self.rows, self.cols)), shape=(n, n))
        return spsl.spsolve(mat, np.asarray(self.rhs))


def _multiple_shooting(
    d: SmoothDerivation, c2: float, case: dict[str, Any], t_i: float, t_f: float, *, free_velocity: bool
) -> tuple[float, float, float]:
    """Order 2, fixed times: (J, E_1(0), E_2(t_f)).

    Stiff for small c_2 (modes e^{±t/√c_2}), so the path is solved by multiple
    shooting: the states at nodes h ≤ √c_2 apart are unknowns, tied by expm(A h).
    The start conditions are u(0) and either u'(0) or, for a free initial
    velocity, the derivation's natural condition (p_2(0) = 0).
    """
    fns = _fns(2)
    weights = (1.0, c2)
    n = 4
    a1, a2 = fns.companion(weights, case["q"]), fns.companion(weights, 0.0)
    h_max = math.sqrt(c2)
    n1, n2 = math.ceil(t_i / h_max), math.ceil((t_f - t_i) / h_max)
    h1, h2 = t_i / n1, (t_f - t_i) / n2
    step1, step2 = expm(a1 * h1), expm(a2 * h2)
    dhat = np.asarray(case["approach"])
    s = -case["r_s"] * dhat
    v = case["contact_speed"] * dhat
    natural = []  # rows r·z(0) = 0 from the natural start conditions
    for key, value in d.natural_start_conditions.items():
        expr = (key - value).subs({d.c[0]: 1, d.c[1]: c2})
        natural.append([float(expr.diff(zk)) for zk in d.z])
    n_unknowns = n * (n1 + n2 + 2)

    def col1(k: int) -> int:  # first unknown of phase-1 node k
        return n * k

    def col2(k: int) -> int:  # first unknown of phase-2 node k
        return n * (n1 + 1 + k)

    z1 = np.zeros((3, n1 + 1, n))
    z2 = np.zeros((3, n2 + 1, n))
    for a in range(3):
        system = _SparseSystem()
        equation = system.equation
        for col, nodes, step in ((col1, n1, step1), (col2, n2, step2)):
            for k in range(nodes):
                for i in range(n):
                    equation([(col(k + 1) + i, 1.0)] + [(col(k) + j, -step[i, j]) for j in range(n)], 0.0)
        equation([(col1(0), 1.0)], case["e0"][a] - s[a])
        if free_velocity:
            for r in natural:
                equation([(col1(0) + j, r[j]) for j in range(n) if r[j]], 0.0)
        else:
            equation([(col1(0) + 1, 1.0)], case["v0"][a])
        equation([(col1(n1), 1.0)], 0.0)  # u(t_i) = 0
        for j in range(n - 1):  # e .. e'' continuous, e = u + s
            equation([(col2(0) + j, 1.0), (col1(n1) + j, -1.0)], s[a] if j == 0 else 0.0)
        equation([(col2(n2), 1.0)], 0.0)
        equation([(col2(n2) + 1, 1.0)], v[a])
        sol = system.solve(n_unknowns)
        z1[a] = sol[: n * (n1 + 1)].reshape(n1 + 1, n)
        z2[a] = sol[n * (n1 + 1) :].reshape(n2 + 1, n)
    cost: Any = 0.0
    for a_k, z, h, qk, w in ((a1, z1, h1, case["q"], case["w1"]), (a2, z2, h2, 0.0, case["w2"])):
        gauss = np.stack([expm(a_k * (xg + 1.0) * h / 2.0) for xg in _XG])
        zn = np.einsum("oij,asj->asoi", gauss, z[:, :-1])  # (axes, segments, nodes, n)
        lag = fns.lagrangian(zn, weights, qk).sum(axis=0) + w
        cost += float((lag @ _WG).sum()) * h / 2.0
    e1 = float(fns.energy(z1[:, 0], weights, case["q"]).sum()) - case["w1"]
    e2 = float(fns.energy(z2[:, -1], weights, 0.0).sum()) - case["w2"]
    return cost, e1, e2


@pytest.mark.parametrize("k", [0, 2], ids=["case0", "case2"])
def test_multiple_shooting_agrees_with_the_reference_solution(k: int) -> None:
    # the limit test's solver, with the velocity fixed, on an order-2 reference case
    case = CASES[k]
    d2 = derive_smooth(2)
    cost, e1, e2 = _multiple_shooting(d2, case["c2"], case, case["t_i"], case["t_f"], free_velocity=False)
    assert abs(cost - case["cost"]) <= 1e-6 * case["cost"]
    assert abs(e1) <= 1e-6 and abs(e2) <= 1e-6
    # freeing the initial velocity can only lower the cost
    free, _, _ = _multiple_shooting(d2, case["c2"], case, case["t_i"], case["t_f"], free_velocity=True)
    assert free < cost - 1e-3


@pytest.mark.parametrize("contact_speed", [0.0, math.sqrt(1.8)], ids=["v_c=0", "v_c=sqrt(w2)"])
def test_small_c2_with_free_velocity_tends_to_the_order_one_path(contact_speed: float) -> None:
    d2 = derive_smooth(2)
    one = lambdified()
    case = {**_SCENARIO, "order": 2, "contact_speed": contact_speed}
    dhat = np.asarray(case["approach"])
    u0 = float(np.linalg.norm(np.asarray(_E0) + case["r_s"] * dhat))
    args = (u0, case["w1"], case["w2"], case["r_s"], case["q"])
    ti, tf, j1 = float(one.t_i(*args)), float(one.t_f(*args)), float(one.cost(*args))
    gaps, energies = [], []
    for c2 in (1e-2, 1e-3, 1e-4):
        cost, e1, e2 = _multiple_shooting(d2, c2, case, ti, tf, free_velocity=True)
        gaps.append((cost - j1) / j1)
        energies.append(max(abs(e1), abs(e2)))
    # the order-2 cost is the order-1 cost plus nonnegative terms, on a smaller set of paths
    assert all(g > 0 for g in gaps)
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-3 and gaps[0] / gaps[2] > 10
    # at the order-1 times the order-2 energies tend to 0 (the order-1 times become optimal)
    assert energies[0] > energies[1] > energies[2] and energies[2] < 0.05
