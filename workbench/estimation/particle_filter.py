"""The ``filter`` estimator: a bootstrap particle filter over the leader state.

Described in docs/model.md#filter-a-bootstrap-particle-filter-default.

State of a particle: ``(L, V)``, the leader's position *now* (m) and its constant
velocity (m/s).  Per observation the filter predicts with ``L += V dt``, weights
by the Gaussian likelihood of the observed position and velocity (log-weights),
and resamples systematically when the effective sample size drops below
``ess_threshold · N`` (default N/2).

Design choices (documented because each changes numbers):

* **Prior.** Centred on the first observation with per-axis std
  ``max(prior_scale σ_pos, prior_pos_std_min)`` and
  ``max(prior_scale σ_vel, prior_vel_std_min)`` (defaults 3σ, floors 0.2 m and
  0.2 m/s; shape: the triangular kernel below, support ±2.45 std).  The first
  observation only seeds the prior; it is not weighted again (that would count
  it twice).
* **Likelihood σ.** ``max(σ, 1 mm)`` (resp. 1 mm/s), so a noise-free sensor still
  gives a proper likelihood.
* **Regularisation.** A static-parameter filter collapses onto a few copies after
  some resamplings.  After every resampling the particles are moved with the
  Liu–West shrinkage kernel ``x' = a x + (1 − a) μ + h C z`` (``C Cᵀ`` = weighted
  covariance before resampling, ``a = √(1 − h²)``), which keeps the weighted mean
  and covariance and so does not inflate the posterior as plain jitter would.
  Default bandwidth ``h = 0.7`` (``a ≈ 0.71``).  The posterior of this
  linear-Gaussian model is Gaussian, so the shrinkage is unbiased for any ``h``
  and a wide kernel rejuvenates most: with the regularised PF's density-optimal
  ``h = (4 / (N (d + 2)))^{1/(d+4)} ≈ 0.44`` (N = 2000, d = 6) about one run in
  200 drifted 5–7 posterior std away from the exact posterior within 20 s
  (path degeneracy of a static parameter); with 0.7 the worst of 200 runs
  stays within ~1 std and the spread within 20 % of the exact one.  h = 0.1
  visibly impoverishes the set after a broad prior.
* **Tempering.** When one observation alone would drop the ESS below
  ``collapse_threshold · N`` (the first observations after a broad prior), its
  likelihood is applied in fractional steps ``ℓ^φ``, each the largest that keeps
  the ESS at ``ess_threshold · N`` (log-scale search, then bisection), with a
  resampling after each (adaptive tempering).  Without it the first update keeps
  ~15 distinct particles out of 2000 and the filter locks onto a wrong
  covariance; with a prior 100× wider than σ it misses by tens of posterior std.
* **Process noise** (default off; the leader model is exact) is added once per
  `ParticleFilter.update` call with the variance accumulated over its interval
  (``std · √(K dt)``), not at every observation: per-observation noise costs 6
  random numbers per particle per step, several times the rest of the filter.
* **Random numbers.** All from the run's `workbench.rng` stream.  Prior, jitter
  and process noise use a triangular kernel (sum of two 8-bit uniforms, unit
  variance, four values per splitmix64 draw; `fill_kernel_noise`), a quarter of the
  random bits of a Gaussian and as good for regularisation.
* **Cheap exp.** The ESS test and the weights use a polynomial ``exp`` (relative
  error ~3e-7; values below e^-40 of the best weight are raised to that) that
  vectorises.  Weights, ESS and the update of the log-weights share one pass:
  the reference for ``exp`` is the previous log-sum-exp, an upper bound of the
  new maximum because log-likelihood increments are ≤ 0.

The maximum-likelihood particle is ranked by the likelihood of *all*
observations so far (kept as sufficient statistics), not by the weights, which
are all equal right after a resampling.

Kernels store particles as ``(R, 6, N)`` (structure of arrays), twice as fast as
``(R, N, 6)`` because the per-particle loops vectorise; the class exposes the
``(R, N, 6)`` view.  Runs are independent: a run gives bit-identical numbers
alone, in a batch, or split over threads (``parallel=True``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from workbench._pool import cpu_count, row_blocks, run_blocks
from workbench.errors import ParameterError, require_in, require_int, require_nonneg_finite, require_positive_finite
from workbench.estimation.observations import _as_rng
from workbench.rng import _GOLDEN, _MIX1, _MIX2, _S27, _S30, _S31, uniform

__all__ = ["FilterParams", "ParticleFilter", "SIGMA_FLOOR", "STATE_DIM"]

STATE_DIM = 6
SIGMA_FLOOR = 1e-3
"""Smallest σ (m, m/s) used in the likelihood, so that σ = 0 stays well defined."""

_MAX_STAGES = 64  # tempering stages per observation (a few are needed in practice)
_HALVINGS = 60  # log-scale search of a tempering exponent: down to 2^-60
_BISECT = 5  # then bisection steps within a factor 2: precision 3 %
_LANES = 8
_NEG_BIG = -1.0e300  # stands for -inf: fastmath assumes no infinities

_M8x = np.uint64(0x00FF00FF00FF00FF)
_M16 = np.uint64(0xFFFF)
_S8 = np.uint64(8)
_S16 = np.uint64(16)
_S32 = np.uint64(32)
_S48 = np.uint64(48)
# a byte is uniform on {0..255}: variance (256² − 1)/12; two of them sum to twice that
_TRI_SCALE = 1.0 / math.sqrt(2.0 * (256.0 * 256.0 - 1.0) / 12.0)


# --- parameters -----------------------------------------------------------------------
@dataclass(frozen=True)
class FilterParams:
    """Settings of the bootstrap particle filter.

    Args:
        n_particles: Particles per run, N.
        sigma_pos: Assumed position noise std of the sensor, m (likelihood uses ≥ 1 mm).
        sigma_vel: Assumed velocity noise std of the sensor, m/s (likelihood uses ≥ 1 mm/s).
        prior_scale: Prior std as a multiple of the sensor σ.
        prior_pos_std_min: Floor of the prior position std, m.
        prior_vel_std_min: Floor of the prior velocity std, m/s.
        process_noise_pos: Position random-walk std, m/√s (0 = none).
        process_noise_vel: Velocity random-walk std, m/s/√s (0 = none).
        ess_threshold: Resample when ESS < ``ess_threshold · N``.
        collapse_threshold: Temper an observation that alone would drop the ESS
            below ``collapse_threshold · N``.
        jitter_bandwidth: Liu–West kernel bandwidth ``h`` in [0, 1) (fraction of
            the posterior std); ``None`` picks the density-optimal
            ``(4 / (N (d + 2)))^{1/(d+4)}`` (0.44 for N = 2000).
    """

    n_particles: int = 2000
    sigma_pos: float = 0.5
    sigma_vel: float = 0.2
    prior_scale: float = 3.0
    prior_pos_std_min: float = 0.2
    prior_vel_std_min: float = 0.2
    process_noise_pos: float = 0.0
    process_noise_vel: float = 0.0
    ess_threshold: float = 0.5
    collapse_threshold: float = 0.1
    jitter_bandwidth: float | None = 0.7

    def __post_init__(self) -> None:
        require_int("n_particles", self.n_particles, 2, 10_000_000)
        require_nonneg_finite("sigma_pos", self.sigma_pos)
        require_nonneg_finite("sigma_vel", self.sigma_vel)
        require_positive_finite("prior_scale", self.prior_scale)
        require_nonneg_finite("prior_pos_std_min", self.prior_pos_std_min)
        require_nonneg_finite("prior_vel_std_min", self.prior_vel_std_min)
        require_nonneg_finite("process_noise_pos", self.process_noise_pos)
        require_nonneg_finite("process_noise_vel", self.process_noise_vel)
        require_in("ess_threshold", self.ess_threshold, 0.0, 1.0, lo_open=True, hi_open=False)
        require_in("collapse_threshold", self.collapse_threshold, 0.0, self.ess_threshold, lo_open=True, hi_open=False)
        if self.jitter_bandwidth is not None:
            require_in("jitter_bandwidth", self.jitter_bandwidth, 0.0, 1.0, lo_open=False, hi_open=True)
        if self.prior_pos_std() <= 0.0:
            raise ParameterError("prior_pos_std_min", self.prior_pos_std_min, "> 0 when sigma_pos is 0")
        if self.prior_vel_std() <= 0.0:
            raise ParameterError("prior_vel_std_min", self.prior_vel_std_min, "> 0 when sigma_vel is 0")

    def prior_pos_std(self) -> float:
        """Prior position std per axis, m."""
        return max(self.prior_scale * self.sigma_pos, self.prior_pos_std_min)

    def prior_vel_std(self) -> float:
        """Prior velocity std per axis, m/s."""
        return max(self.prior_scale * self.sigma_vel, self.prior_vel_std_min)

    def bandwidth(self) -> float:
        """The Liu–West bandwidth ``h`` in use (dimensionless, fraction of the posterior std)."""
        if self.jitter_bandwidth is not None:
            return float(self.jitter_bandwidth)
        d = STATE_DIM
        return min((4.0 / (self.n_particles * (d + 2))) ** (1.0 / (d + 4)), 0.9)


# --- small numba helpers --------------------------------------------------------------
# fastmath without reassociation or contraction: with them, a kernel compiled in this
# process and the same kernel loaded from numba's cache can round differently, and a
# seeded mission must give the same numbers in every process
_FASTMATH = {"nnan", "ninf", "nsz", "arcp", "afn"}

@njit(cache=True, inline="always")
def _mix(z: np.uint64) -> np.uint64:
    """The splitmix64 output function (as in `workbench.rng.next_u64`)."""
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@njit(cache=True, fastmath=_FASTMATH)
def fill_kernel_noise(state: np.ndarray, i: int, out: np.ndarray) -> None:
    """Fill ``out`` (1-D) with unit-variance, zero-mean kernel noise from stream ``i``.

    Each value is the sum of two 8-bit uniforms (a triangular kernel, support
    ±√6 ≈ ±2.45, 511 levels), four values per splitmix64 output.  A triangular
    kernel is as good as a Gaussian for regularisation (its efficiency relative to
    the optimal Epanechnikov kernel is 98.6 %, the Gaussian's 95.1 %) and costs a
    quarter of the random bits.  The outputs are exactly those of successive
    `workbench.rng.next_u64` calls (splitmix64 is counter-based: draw j mixes
    ``state + (j + 1) γ``), computed independently so the loop vectorises; the
    state is then advanced past them.
    """
    s0 = state[i]
    n = out.shape[0]
    n_draws = (n + 3) // 4
    for j in range(n // 4):
        b = _mix(s0 + np.uint64(j + 1) * _GOLDEN)
        t = (b & _M8x) + ((b >> _S8) & _M8x)  # four 16-bit lanes, each a sum of 2 bytes
        out[4 * j] = (float(np.int64(t & _M16)) - 255.0) * _TRI_SCALE
        out[4 * j + 1] = (float(np.int64((t >> _S16) & _M16)) - 255.0) * _TRI_SCALE
        out[4 * j + 2] = (float(np.int64((t >> _S32) & _M16)) - 255.0) * _TRI_SCALE
        out[4 * j + 3] = (float(np.int64(t >> _S48)) - 255.0) * _TRI_SCALE
    if n % 4:
        b = _mix(s0 + np.uint64(n_draws) * _GOLDEN)
        t = (b & _M8x) + ((b >> _S8) & _M8x)
        for k in range(n % 4):
            out[4 * (n // 4) + k] = (float(np.int64((t >> np.uint64(16 * k)) & _M16)) - 255.0) * _TRI_SCALE
    state[i] = s0 + np.uint64(n_draws) * _GOLDEN


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _fexp(x: float) -> float:
    """``exp(x)`` for ``x <= 0`` (clamped at -40), relative error ~1e-7, branch-free."""
    if x < -40.0:
        x = -40.0
    y = x * (1.0 / 64.0)
    p = 1.0 + y * (1.0 + y * (0.5 + y * (1.0 / 6.0 + y * (1.0 / 24.0 + y * (1.0 / 120.0 + y * (
        1.0 / 720.0 + y * (1.0 / 5040.0 + y * (1.0 / 40320.0 + y * (1.0 / 362880.0)))))))))
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


# Reductions in a fixed order.  Without 'reassoc' LLVM may not reorder a running sum,
# so a plain ``s += x[i]`` loop stays scalar.  These keep 8 explicit lanes (lane j
# sums elements j, j + 8, j + 16, ...), combined as ((0+1)+(2+3))+((4+5)+(6+7)) and
# then the tail in index order: the order is defined by the source, so every
# compilation (fresh or cached, inlined or not) rounds the same, and the SLP
# vectoriser maps the lanes onto SIMD registers.
@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _lane_sum(x: np.ndarray) -> float:
    """``Σ x`` in the fixed 8-lane order (see above)."""
    n = x.shape[0]
    top = n - n % _LANES
    s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = 0.0
    for i in range(0, top, _LANES):
        s0 += x[i]
        s1 += x[i + 1]
        s2 += x[i + 2]
        s3 += x[i + 3]
        s4 += x[i + 4]
        s5 += x[i + 5]
        s6 += x[i + 6]
        s7 += x[i + 7]
    s = ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))
    for i in range(top, n):
        s += x[i]
    return s


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _lane_sum_sq(x: np.ndarray) -> tuple[float, float]:
    """``(Σ x, Σ x²)`` in the fixed 8-lane order."""
    n = x.shape[0]
    top = n - n % _LANES
    s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = 0.0
    q0 = q1 = q2 = q3 = q4 = q5 = q6 = q7 = 0.0
    for i in range(0, top, _LANES):
        v0 = x[i]
        v1 = x[i + 1]
        v2 = x[i + 2]
        v3 = x[i + 3]
        v4 = x[i + 4]
        v5 = x[i + 5]
        v6 = x[i + 6]
        v7 = x[i + 7]
        s0 += v0
        s1 += v1
        s2 += v2
        s3 += v3
        s4 += v4
        s5 += v5
        s6 += v6
        s7 += v7
        q0 += v0 * v0
        q1 += v1 * v1
        q2 += v2 * v2
        q3 += v3 * v3
        q4 += v4 * v4
        q5 += v5 * v5
        q6 += v6 * v6
        q7 += v7 * v7
    s = ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))
    q = ((q0 + q1) + (q2 + q3)) + ((q4 + q5) + (q6 + q7))
    for i in range(top, n):
        s += x[i]
        q += x[i] * x[i]
    return s, q


@njit(cache=True, inline="always", fastmath=_FASTMATH)
def _lane_max(x: np.ndarray) -> float:
    """Maximum of ``x`` with 8 independent lanes (a plain running max does not vectorise)."""
    n = x.shape[0]
    top = n - n % _LANES
    m0 = m1 = m2 = m3 = m4 = m5 = m6 = m7 = _NEG_BIG
    for i in range(0, top, _LANES):
        v0 = x[i]
        m0 = v0 if v0 > m0 else m0
        v1 = x[i + 1]
        m1 = v1 if v1 > m1 else m1
        v2 = x[i + 2]
        m2 = v2 if v2 > m2 else m2
        v3 = x[i + 3]
        m3 = v3 if v3 > m3 else m3
        v4 = x[i + 4]
        m4 = v4 if v4 > m4 else m4
        v5 = x[i + 5]
        m5 = v5 if v5 > m5 else m5
        v6 = x[i + 6]
        m6 = v6 if v6 > m6 else m6
        v7 = x[i + 7]
        m7 = v7 if v7 > m7 else m7
    m0 = m1 if m1 > m0 else m0
    m2 = m3 if m3 > m2 else m2
    m4 = m5 if m5 > m4 else m4
    m6 = m7 if m7 > m6 else m6
    m0 = m2 if m2 > m0 else m0
    m4 = m6 if m6 > m4 else m4
    m = m4 if m4 > m0 else m0
    for i in range(top, n):
        m = x[i] if x[i] > m else m
    return m


@njit(cache=True, fastmath=_FASTMATH)
def _fill_weights(lw: np.ndarray, m: float, out: np.ndarray) -> None:
    """``out = exp(lw − m)`` (element-wise: vectorises)."""
    for i in range(lw.shape[0]):
        out[i] = _fexp(lw[i] - m)


@njit(cache=True, fastmath=_FASTMATH)
def _weight_sums(lw: np.ndarray, m: float, tmp: np.ndarray) -> tuple[float, float]:
    """``(Σw, Σw²)`` of ``w = exp(lw − m)`` (``m`` at least the maximum of ``lw``); ``tmp`` receives ``w``."""
    _fill_weights(lw, m, tmp)
    return _lane_sum_sq(tmp)


@njit(cache=True, fastmath=_FASTMATH)
def _ess_phi(lw: np.ndarray, inc: np.ndarray, phi: float, tmp: np.ndarray) -> float:
    """ESS ``(Σw)² / Σw²`` of the log-weights ``lw + φ inc`` (used by tempering only)."""
    for i in range(lw.shape[0]):
        tmp[i] = lw[i] + phi * inc[i]
    s, s2 = _weight_sums(tmp, _lane_max(tmp), tmp)
    return s * s / s2


@njit(cache=True, fastmath=_FASTMATH)
def _increments(p: np.ndarray, ob: np.ndarray, ip: float, iv: float, out: np.ndarray) -> None:
    """Log-likelihood of observation ``ob`` (6,) for particles ``p`` (6, N) at the obs time."""
    x0, x1, x2, u0, u1, u2 = p[0], p[1], p[2], p[3], p[4], p[5]
    for i in range(p.shape[1]):
        a0 = ob[0] - x0[i]
        a1 = ob[1] - x1[i]
        a2 = ob[2] - x2[i]
        b0 = ob[3] - u0[i]
        b1 = ob[4] - u1[i]
        b2 = ob[5] - u2[i]
        out[i] = -(ip * (a0 * a0 + a1 * a1 + a2 * a2) + iv * (b0 * b0 + b1 * b1 + b2 * b2))


@njit(cache=True)
def _cholesky6(a: np.ndarray, c: np.ndarray) -> None:
    """Lower Cholesky factor of a 6×6 PSD matrix; degenerate directions get 0 (no jitter)."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            c[i, j] = 0.0
    for i in range(n):
        for j in range(i + 1):
            s = a[i, j]
            for k in range(j):
                s -= c[i, k] * c[j, k]
            if i == j:
                c[i, i] = math.sqrt(s) if s > 0.0 else 0.0
            elif c[j, j] > 0.0:
                c[i, j] = s / c[j, j]


@njit(cache=True, fastmath=_FASTMATH)
def _weighted_moments(p: np.ndarray, r: int, w: np.ndarray, inv: float, mean: np.ndarray, cov: np.ndarray) -> None:
    """Weighted mean and covariance of run ``r``'s particles (weights ``w · inv``).

    Written out for d = 6 so each pass is one vectorised loop with 6 (then 21)
    accumulators instead of 27 separate passes.
    """
    n = p.shape[2]
    x0, x1, x2, x3, x4, x5 = p[r, 0], p[r, 1], p[r, 2], p[r, 3], p[r, 4], p[r, 5]
    s0 = s1 = s2 = s3 = s4 = s5 = 0.0
    for i in range(n):
        wi = w[i]
        s0 += wi * x0[i]
        s1 += wi * x1[i]
        s2 += wi * x2[i]
        s3 += wi * x3[i]
        s4 += wi * x4[i]
        s5 += wi * x5[i]
    m0, m1, m2, m3, m4, m5 = s0 * inv, s1 * inv, s2 * inv, s3 * inv, s4 * inv, s5 * inv
    c00 = c10 = c11 = c20 = c21 = c22 = c30 = c31 = c32 = c33 = 0.0
    c40 = c41 = c42 = c43 = c44 = c50 = c51 = c52 = c53 = c54 = c55 = 0.0
    for i in range(n):
        wi = w[i]
        d0 = x0[i] - m0
        d1 = x1[i] - m1
        d2 = x2[i] - m2
        d3 = x3[i] - m3
        d4 = x4[i] - m4
        d5 = x5[i] - m5
        e0 = wi * d0
        e1 = wi * d1
        e2 = wi * d2
        e3 = wi * d3
        e4 = wi * d4
        e5 = wi * d5
        c00 += e0 * d0
        c10 += e1 * d0
        c11 += e1 * d1
        c20 += e2 * d0
        c21 += e2 * d1
        c22 += e2 * d2
        c30 += e3 * d0
        c31 += e3 * d1
        c32 += e3 * d2
        c33 += e3 * d3
        c40 += e4 * d0
        c41 += e4 * d1
        c42 += e4 * d2
        c43 += e4 * d3
        c44 += e4 * d4
        c50 += e5 * d0
        c51 += e5 * d1
        c52 += e5 * d2
        c53 += e5 * d3
        c54 += e5 * d4
        c55 += e5 * d5
    mean[0], mean[1], mean[2], mean[3], mean[4], mean[5] = m0, m1, m2, m3, m4, m5
    lower = (c00, c10, c11, c20, c21, c22, c30, c31, c32, c33, c40, c41, c42, c43, c44,
             c50, c51, c52, c53, c54, c55)
    q = 0
    for k in range(6):
        for l in range(k + 1):
            cov[k, l] = lower[q] * inv
            cov[l, k] = lower[q] * inv
            q += 1


@njit(cache=True, fastmath=_FASTMATH)
def _systematic_indices(w: np.ndarray, inv: float, u0: float, idx: np.ndarray) -> None:
    """Parents of systematic resampling, without a data-dependent branch.

    Pointer ``i`` at ``(i + u0)/N`` picks the first ``j`` whose cumulative weight
    ``C_j = inv Σ_{l≤j} w_l`` exceeds it, i.e. ``idx[i] = #{j : c_j <= i}`` with
    ``c_j = ceil(N C_j − u0)`` the number of pointers below ``C_j``: a histogram of
    ``c_j`` and a prefix sum.
    """
    n = w.shape[0]
    for i in range(n):
        idx[i] = 0
    run = 0.0
    scale = n * inv
    for j in range(n):
        run += w[j]
        c = math.ceil(run * scale - u0)
        if 0 <= c < n:
            idx[int(c)] += 1
        elif c < 0:
            idx[0] += 1
    total = 0
    for i in range(n):
        total += idx[i]
        idx[i] = total if total < n else n - 1


@njit(cache=True, fastmath=_FASTMATH)
def _resample_run(
    r: int, p: np.ndarray, lw: np.ndarray, rng: np.ndarray, a: float, h: float,
    scratch: np.ndarray, cum: np.ndarray, z: np.ndarray, idx: np.ndarray, n_res: np.ndarray,
) -> None:
    """Systematic resampling of run ``r`` followed by the Liu–West shrinkage jitter.

    Args:
        scratch: ``(6, N)`` work array; cum: ``(N,)`` work array; z: ``(6 N,)``
            work array for the jitter normals; idx: ``(N,)`` int64 work array.
    """
    n = p.shape[2]
    lwr = lw[r]
    # weights below e^-40 of the best are negligible
    _fill_weights(lwr, _lane_max(lwr), cum)
    inv = 1.0 / _lane_sum(cum)
    mean = np.empty(6)
    cov = np.empty((6, 6))
    _weighted_moments(p, r, cum, inv, mean, cov)
    c = np.empty((6, 6))
    _cholesky6(cov, c)
    _systematic_indices(cum, inv, uniform(rng, r), idx)
    fill_kernel_noise(rng, r, z)
    # x' = a x_parent + (1 − a) μ + h C z, written out for the lower-triangular C
    h00, h10, h11 = h * c[0, 0], h * c[1, 0], h * c[1, 1]
    h20, h21, h22 = h * c[2, 0], h * c[2, 1], h * c[2, 2]
    h30, h31, h32, h33 = h * c[3, 0], h * c[3, 1], h * c[3, 2], h * c[3, 3]
    h40, h41, h42, h43, h44 = h * c[4, 0], h * c[4, 1], h * c[4, 2], h * c[4, 3], h * c[4, 4]
    h50, h51, h52, h53, h54, h55 = h * c[5, 0], h * c[5, 1], h * c[5, 2], h * c[5, 3], h * c[5, 4], h * c[5, 5]
    b0, b1, b2 = (1.0 - a) * mean[0], (1.0 - a) * mean[1], (1.0 - a) * mean[2]
    b3, b4, b5 = (1.0 - a) * mean[3], (1.0 - a) * mean[4], (1.0 - a) * mean[5]
    # gather the parents, then overwrite the particles in place (no copy back)
    for k in range(6):
        pk = p[r, k]
        sk = scratch[k]
        for i in range(n):
            sk[i] = pk[idx[i]]
    x0, x1, x2, x3, x4, x5 = p[r, 0], p[r, 1], p[r, 2], p[r, 3], p[r, 4], p[r, 5]
    y0, y1, y2, y3, y4, y5 = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
    zr = z
    for i in range(n):
        z0 = zr[i]
        z1 = zr[n + i]
        z2 = zr[2 * n + i]
        z3 = zr[3 * n + i]
        z4 = zr[4 * n + i]
        z5 = zr[5 * n + i]
        x0[i] = a * y0[i] + b0 + h00 * z0
        x1[i] = a * y1[i] + b1 + h10 * z0 + h11 * z1
        x2[i] = a * y2[i] + b2 + h20 * z0 + h21 * z1 + h22 * z2
        x3[i] = a * y3[i] + b3 + h30 * z0 + h31 * z1 + h32 * z2 + h33 * z3
        x4[i] = a * y4[i] + b4 + h40 * z0 + h41 * z1 + h42 * z2 + h43 * z3 + h44 * z4
        x5[i] = a * y5[i] + b5 + h50 * z0 + h51 * z1 + h52 * z2 + h53 * z3 + h54 * z4 + h55 * z5
    # the resampled set is equally weighted
    for i in range(n):
        lwr[i] = 0.0
    n_res[r] += 1


@njit(cache=True, fastmath=_FASTMATH)
def _hist_advance(hist: np.ndarray, r: int, dt: float) -> None:
    """Move the history statistics' time origin forward by ``dt`` (τ_k → τ_k − dt)."""
    m = hist[r, 0]
    st = hist[r, 1]
    hist[r, 2] = hist[r, 2] - 2.0 * dt * st + m * dt * dt
    hist[r, 1] = st - m * dt
    for a in range(3):
        hist[r, 6 + a] -= dt * hist[r, 3 + a]


@njit(cache=True, fastmath=_FASTMATH)
def _hist_add(hist: np.ndarray, r: int, ob: np.ndarray) -> None:
    """Add an observation taken now (τ = 0) to the history statistics."""
    hist[r, 0] += 1.0
    for a in range(3):
        hist[r, 3 + a] += ob[a]
        hist[r, 9 + a] += ob[3 + a]


# --- kernels ----------------------------------------------------------------------------
@njit(cache=True, fastmath=_FASTMATH)
def _init_kernel(
    p: np.ndarray, lw: np.ndarray, rng: np.ndarray, first: np.ndarray, sd_p: float, sd_v: float,
    hist: np.ndarray,
) -> None:
    """Draw the prior around the first observation; reset weights and history."""
    n_runs, d, n = p.shape
    z = np.empty((1, d * n))
    for r in range(n_runs):
        fill_kernel_noise(rng, r, z[0])
        for k in range(d):
            sd = sd_p if k < 3 else sd_v
            c = first[r, k]
            pk = p[r, k]
            for i in range(n):
                pk[i] = c + sd * z[0, k * n + i]
        for i in range(n):
            lw[r, i] = 0.0
        for k in range(hist.shape[1]):
            hist[r, k] = 0.0
        _hist_add(hist, r, first[r])


@njit(cache=True, fastmath=_FASTMATH)
def _update_run(
    r: int, p: np.ndarray, lw: np.ndarray, rng: np.ndarray, obs: np.ndarray, dt: float,
    ip: float, iv: float, qp: float, qv: float, thr: float, collapse: float, a: float, h: float,
    hist: np.ndarray, n_res: np.ndarray, ess_out: np.ndarray,
) -> None:
    """Process the ``K`` observations of run ``r`` sequentially (see module docstring)."""
    n = p.shape[2]
    n_obs = obs.shape[1]
    # work arrays live only during this call: a batch keeps just particles and
    # weights between calls (112 kB per run for N = 2000), which stays in cache
    idx = np.empty(n, dtype=np.int64)
    scratch = np.empty((1, 6, n))
    z = np.empty((1, 6 * n))
    wk = np.empty(n)
    ik = np.empty(n)
    x0, x1, x2, u0, u1, u2 = p[r, 0], p[r, 1], p[r, 2], p[r, 3], p[r, 4], p[r, 5]
    lwr = lw[r]
    if qp > 0.0 or qv > 0.0:
        span = math.sqrt(n_obs * dt)
        fill_kernel_noise(rng, r, z[0])
        for k in range(6):
            sd = (qp if k < 3 else qv) * span
            pk = p[r, k]
            for i in range(n):
                pk[i] += sd * z[0, k * n + i]
    need = thr * n
    floor = collapse * n
    # positions are predicted lazily: stored at t_ref, evaluated at t_ref + τ
    t_ref = 0.0
    # ESS reference: an upper bound of max(lw) (the last log-sum-exp); increments are
    # ≤ 0, so exp(lw − m_ref) ≤ 1 and one fused pass gives weights and the ESS
    # (a separate max pass would cost a third of the step)
    m_ref = _lane_max(lwr)
    for k in range(n_obs):
        t_k = (k + 1) * dt
        tau = t_k - t_ref
        ob = obs[r, k]
        _hist_advance(hist, r, dt)
        _hist_add(hist, r, ob)
        y0, y1, y2, v0, v1, v2 = ob[0], ob[1], ob[2], ob[3], ob[4], ob[5]
        # element-wise pass (vectorises), then the fixed-order lane sums
        for i in range(n):
            a0 = y0 - x0[i] - u0[i] * tau
            a1 = y1 - x1[i] - u1[i] * tau
            a2 = y2 - x2[i] - u2[i] * tau
            b0 = v0 - u0[i]
            b1 = v1 - u1[i]
            b2 = v2 - u2[i]
            l = lwr[i] - (ip * (a0 * a0 + a1 * a1 + a2 * a2) + iv * (b0 * b0 + b1 * b1 + b2 * b2))
            lwr[i] = l
            wk[i] = _fexp(l - m_ref)
        s, s2 = _lane_sum_sq(wk)
        if s < 1e-9:
            # the best weight fell > 20 below the reference: clamping at e^-40 could
            # distort the ESS, so redo it against the exact maximum
            m_ref = _lane_max(lwr)
            s, s2 = _weight_sums(lwr, m_ref, wk)
        ess = s * s / s2
        m_ref += math.log(s)
        ess_out[r] = ess
        if ess >= need:
            continue
        # resampling moves particles: bring positions to the observation time first
        for i in range(n):
            x0[i] += u0[i] * tau
            x1[i] += u1[i] * tau
            x2[i] += u2[i] * tau
        t_ref = t_k
        if ess >= floor:
            _resample_run(r, p, lw, rng, a, h, scratch[0], wk, z[0], idx, n_res)
            ess_out[r] = n
            m_ref = 0.0
            continue
        # adaptive tempering: undo this observation, re-apply it as ℓ^φ1 ℓ^φ2 ...
        _increments(p[r], ob, ip, iv, ik)
        for i in range(n):
            lwr[i] -= ik[i]
        rem = 1.0
        step = rem
        for stage in range(_MAX_STAGES):
            e_rem = _ess_phi(lwr, ik, rem, wk)
            if e_rem >= need or stage == _MAX_STAGES - 1:
                for i in range(n):
                    lwr[i] += rem * ik[i]
                ess_out[r] = e_rem
                if e_rem < floor:  # stage cap reached: at least do not keep a collapsed set
                    _resample_run(r, p, lw, rng, a, h, scratch[0], wk, z[0], idx, n_res)
                    ess_out[r] = n
                break
            # the admissible exponent can be many decades below 1 (prior/likelihood
            # variance ratio 10^4 needs φ ~ 1e-4), so search it on a log scale first:
            # halve from a cap (4 × the previous stage's step) until the ESS holds,
            # then bisect between that and twice it
            hi = min(rem, 4.0 * step)
            if _ess_phi(lwr, ik, hi, wk) >= need:
                phi = hi
            else:
                lo = hi
                for _ in range(_HALVINGS):
                    lo *= 0.5
                    if _ess_phi(lwr, ik, lo, wk) >= need:
                        break
                hi = min(2.0 * lo, rem)
                for _ in range(_BISECT):
                    mid = 0.5 * (lo + hi)
                    if _ess_phi(lwr, ik, mid, wk) >= need:
                        lo = mid
                    else:
                        hi = mid
                phi = lo
            step = phi
            for i in range(n):
                lwr[i] += phi * ik[i]
            _resample_run(r, p, lw, rng, a, h, scratch[0], wk, z[0], idx, n_res)
            rem -= phi
            _increments(p[r], ob, ip, iv, ik)
        m_ref = _lane_max(lwr)
    tau = n_obs * dt - t_ref
    for i in range(n):
        x0[i] += u0[i] * tau
        x1[i] += u1[i] * tau
        x2[i] += u2[i] * tau


@njit(cache=True, nogil=True)
def _update_kernel(
    p: np.ndarray, lw: np.ndarray, rng: np.ndarray, obs: np.ndarray, dt: float,
    ip: float, iv: float, qp: float, qv: float, thr: float, collapse: float, a: float, h: float,
    hist: np.ndarray, n_res: np.ndarray, ess_out: np.ndarray,
) -> None:
    """All runs of the given arrays, one after the other (releases the GIL)."""
    for r in range(p.shape[0]):
        _update_run(r, p, lw, rng, obs, dt, ip, iv, qp, qv, thr, collapse, a, h, hist, n_res, ess_out)


@njit(cache=True, fastmath=_FASTMATH)
def _exp_weights(lw: np.ndarray, out: np.ndarray, normalise: bool) -> None:
    """``out = exp(lw − max)`` per run, optionally normalised to sum 1.

    Uses the vectorised ``exp`` (relative error ~3e-7; weights below e^-40 of the
    best, i.e. 4e-18, are raised to that): 3× faster than ``np.exp`` here.
    """
    for r in range(lw.shape[0]):
        row = lw[r]
        _fill_weights(row, _lane_max(row), out[r])
        if normalise:
            inv = 1.0 / _lane_sum(out[r])
            for i in range(row.shape[0]):
                out[r, i] *= inv


@njit(cache=True, fastmath=_FASTMATH)
def _history_loglik_kernel(p: np.ndarray, hist: np.ndarray, ip: float, iv: float, out: np.ndarray) -> None:
    """Log-likelihood (up to a per-run constant) of every observation so far, per particle.

    Uses ``Σ_k |y_k − L − V τ_k|²`` expanded in the sufficient statistics
    ``m, Στ, Στ², Σy, Στy, Σv`` (τ_k ≤ 0 is the observation time relative to now).
    """
    n_runs, _, n = p.shape
    for r in range(n_runs):
        m = hist[r, 0]
        st = hist[r, 1]
        stt = hist[r, 2]
        for i in range(n):
            q = 0.0
            s = 0.0
            for a in range(3):
                L = p[r, a, i]
                V = p[r, 3 + a, i]
                q += m * L * L + 2.0 * st * L * V + stt * V * V - 2.0 * hist[r, 3 + a] * L - 2.0 * hist[r, 6 + a] * V
                s += m * V * V - 2.0 * hist[r, 9 + a] * V
            out[r, i] = -(ip * q + iv * s)


@njit(cache=True)
def _max_likelihood_kernel(p: np.ndarray, hist: np.ndarray, ip: float, iv: float, out: np.ndarray) -> None:
    """``out[r]`` = the particle of run ``r`` with the highest history log-likelihood."""
    n_runs, d, n = p.shape
    ll = np.empty((1, n))
    for r in range(n_runs):
        _history_loglik_kernel(p[r: r + 1], hist[r: r + 1], ip, iv, ll)
        best = 0
        for i in range(1, n):
            if ll[0, i] > ll[0, best]:
                best = i
        for k in range(d):
            out[r, k] = p[r, k, best]


# --- the estimator ----------------------------------------------------------------------
class ParticleFilter:
    """Bootstrap particle filter over ``(L, V)``, batched over ``R`` independent runs.

    Args:
        params: Filter settings.
        rng: Per-run rng states, ``(R,)`` uint64 (copied; see `rng`).
        parallel: Split the runs over a thread pool (one block per CPU); the kernel
            releases the GIL.  Results are bit-identical either way.
    """

    default_resolution: float = 0.3
    """Cell size (m) at which `workbench.estimation.hypotheses` merges particles."""

    def __init__(self, params: FilterParams, rng: np.ndarray, *, parallel: bool = False) -> None:
        if not isinstance(params, FilterParams):
            raise ParameterError("params", type(params).__name__, "a FilterParams")
        self.params = params
        self.rng = _as_rng(np.array(rng, copy=True) if isinstance(rng, np.ndarray) else rng)
        self.parallel = bool(parallel)
        r, n = self.rng.shape[0], params.n_particles
        self._p = np.zeros((r, STATE_DIM, n))
        self._lw = np.zeros((r, n))
        self._hist = np.zeros((r, 12))
        self.n_resamples = np.zeros(r, dtype=np.int64)
        """Resamplings so far per run (tempering stages included)."""
        self.ess = np.full(r, float(n))
        """Effective sample size after the latest observation, per run."""
        self.time = 0.0
        """Time since the first observation, s (the particles' ``L`` refers to it)."""
        self.initialised = False
        sp = max(params.sigma_pos, SIGMA_FLOOR)
        sv = max(params.sigma_vel, SIGMA_FLOOR)
        self._ip = 0.5 / (sp * sp)
        self._iv = 0.5 / (sv * sv)
        self._h = params.bandwidth()
        self._a = math.sqrt(1.0 - self._h * self._h)

    def keep_runs(self, runs: np.ndarray) -> None:
        """Drop every run but ``runs`` (indices into the current batch, ascending).

        A mission batch stops estimating for runs that have docked; each run's stream
        is its own, so the kept runs go on exactly as before.
        """
        idx = np.asarray(runs, dtype=np.int64)
        self._p = np.ascontiguousarray(self._p[idx])
        self._lw = np.ascontiguousarray(self._lw[idx])
        self._hist = np.ascontiguousarray(self._hist[idx])
        self.rng = np.ascontiguousarray(self.rng[idx])
        self.n_resamples = self.n_resamples[idx].copy()
        self.ess = self.ess[idx].copy()

    # -- sizes and views
    @property
    def n_runs(self) -> int:
        """Number of runs R."""
        return self._p.shape[0]

    @property
    def n_particles(self) -> int:
        """Particles per run N."""
        return self._p.shape[2]

    @property
    def count(self) -> np.ndarray:
        """Valid particles per run, ``(R,)`` (always N for the filter)."""
        return np.full(self.n_runs, self.n_particles, dtype=np.int64)

    @property
    def particles(self) -> np.ndarray:
        """Particles ``(R, N, 6)``: position now (m) and velocity (m/s); a read-only view."""
        v = self._p.transpose(0, 2, 1)
        v.flags.writeable = False
        return v

    @property
    def log_weights(self) -> np.ndarray:
        """Unnormalised log-weights ``(R, N)`` since the last resampling (copy)."""
        return self._lw.copy()

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights ``(R, N)``, each row summing to 1."""
        w = np.empty_like(self._lw)
        _exp_weights(self._lw, w, True)
        return w

    def hypothesis_inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(particles (R, 6, N), weights (R, N), count (R,), ML (R, 6))`` for `hypothesis_set`."""
        w = np.empty_like(self._lw)
        _exp_weights(self._lw, w, False)
        return self._p, w, self.count, self.max_likelihood()

    # -- filtering
    def initialise(self, first_obs: np.ndarray) -> None:
        """Seed the particles from the first observation (see module docstring: Prior).

        Args:
            first_obs: ``(R, 6)`` observed position (m) and velocity (m/s).
        """
        first = np.ascontiguousarray(first_obs, dtype=np.float64)
        if first.shape != (self.n_runs, STATE_DIM):
            raise ParameterError("first_obs", first.shape, f"shape ({self.n_runs}, 6)")
        if not np.all(np.isfinite(first)):
            raise ParameterError("first_obs", "non-finite values", "finite numbers")
        _init_kernel(self._p, self._lw, self.rng, first, self.params.prior_pos_std(),
                     self.params.prior_vel_std(), self._hist)
        self.n_resamples[:] = 0
        self.ess[:] = self.n_particles
        self.time = 0.0
        self.initialised = True

    def update(self, obs: np.ndarray, dt: float) -> None:
        """Assimilate ``K`` observations taken ``dt`` apart, the first ``dt`` after now.

        All ``K`` are processed in one kernel call; afterwards the particles' ``L``
        refers to the time of the last observation.

        Args:
            obs: ``(R, K, 6)`` observed position (m) and velocity (m/s).
            dt: Time between observations, s.
        """
        if not self.initialised:
            raise ParameterError("filter", "not initialised", "initialise(first_obs) called before update")
        dt = require_positive_finite("dt", dt)
        ob = np.ascontiguousarray(obs, dtype=np.float64)
        if ob.ndim != 3 or ob.shape[0] != self.n_runs or ob.shape[2] != STATE_DIM:
            raise ParameterError("obs", ob.shape, f"shape ({self.n_runs}, K, 6)")
        if ob.shape[1] == 0:
            return
        if not np.all(np.isfinite(ob)):
            raise ParameterError("obs", "non-finite values", "finite numbers")
        prm = self.params
        consts = (dt, self._ip, self._iv, prm.process_noise_pos, prm.process_noise_vel,
                  prm.ess_threshold, prm.collapse_threshold, self._a, self._h)
        workers = min(self.n_runs, cpu_count()) if self.parallel else 1
        if workers <= 1:
            _update_kernel(self._p, self._lw, self.rng, ob, *consts, self._hist, self.n_resamples, self.ess)
        else:
            # contiguous blocks of runs on threads: the same compiled kernel on views
            # of the same arrays, so results are bit-identical to the serial call
            def block(a: int, b: int) -> None:
                _update_kernel(self._p[a:b], self._lw[a:b], self.rng[a:b], ob[a:b], *consts,
                               self._hist[a:b], self.n_resamples[a:b], self.ess[a:b])

            run_blocks(block, row_blocks(self.n_runs, workers))
        self.time += ob.shape[1] * dt

    # -- read-outs
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean ``(R, 6)`` and covariance ``(R, 6, 6)`` of the particles (m, m/s)."""
        w = self.weights
        mean = np.einsum("rn,rkn->rk", w, self._p)
        dev = self._p - mean[:, :, None]
        cov = np.einsum("rn,rkn,rln->rkl", w, dev, dev)
        return mean, cov

    def history_log_likelihood(self) -> np.ndarray:
        """Per-particle log-likelihood of all observations so far, ``(R, N)``.

        Up to a per-run constant; constant-velocity model, exact when process
        noise is 0.  Unlike the weights it is not reset by resampling.
        """
        out = np.empty((self.n_runs, self.n_particles))
        _history_loglik_kernel(self._p, self._hist, self._ip, self._iv, out)
        return out

    def max_likelihood(self) -> np.ndarray:
        """The particle that best explains every observation so far, ``(R, 6)``.

        The weights cannot pick it: right after a resampling they are all equal.
        The full-history likelihood (`history_log_likelihood`) is well defined
        at any time and is what "maximum likelihood" means for the leader.
        """
        out = np.empty((self.n_runs, STATE_DIM))
        _max_likelihood_kernel(self._p, self._hist, self._ip, self._iv, out)
        return out
