"""The ``paper`` estimator: the paper's evaluation model of leader uncertainty (§IV).

"The uncertainty in the leader's state is captured using n_L particles, drawn from
a uniform distribution centred around the true state … We mimic the decrease in
this uncertainty at each planning iteration by a weighted sub-sampling of the set
of particles.  This simulates the convergence of an estimated state to the true
state."  This module makes that concrete:

* **Particles are errors around the truth.** Each particle is a fixed offset
  ``e`` drawn once, uniform in the box ``± box_scale · σ`` per axis (position
  σ_pos, velocity σ_vel); its hypothesis at any time is ``truth(t) + e``.  The
  default ``box_scale = √3`` gives the set the sensor's std σ per axis.  (Moving
  each particle with its own velocity instead would let a velocity error drag
  its position away from the truth, ~0.1 m/s × 10 s = 1 m, and the set would
  drift away rather than converge.)
* **Weights.** Closeness to the truth, ``w ∝ exp(−½ Σ_d (e_d / (weight_scale σ_d))²)``
  — the likelihood a perfect sensor would give.  An axis with σ = 0 has no error
  and does not enter the weights.
* **Each planning iteration** (`PaperModel.update`) keeps
  ``max(min_particles, ⌊keep_fraction · n⌋)`` particles, sampled without
  replacement with probability ∝ weight (Gumbel-top-k, equivalent to successive
  weighted draws).  The set shrinks geometrically and concentrates on small
  errors, and so does the top-``n_L`` set built from it.
* **Converging errors.** Sub-sampling alone cannot bring the estimate closer to
  the truth than the best initial particle (in 6-D, ~0.5 σ per axis even out of
  2000), so the follower would dock onto a point that far from the leader.  A
  converging sensor's error shrinks as it averages more data, so after ``k``
  iterations every error is scaled by ``(k + 1)^−error_decay`` (default 0.5,
  the ``1/√k`` of averaging; 0 = sub-sampling only).  The weights are
  scale-free, so the scaling does not change which particles are kept.

All randomness comes from the per-run `workbench.rng` streams.  Offsets are
stored as ``(R, 6, N)``; entries past ``count[r]`` are unused (weight 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from workbench.errors import ParameterError, require_in, require_int, require_nonneg_finite, require_positive_finite
from workbench.estimation.observations import _as_rng
from workbench.rng import uniform

__all__ = ["PaperModel", "PaperModelParams"]

_TINY_U = 0.5 / 9007199254740992.0  # half of 2^-53: keeps u strictly inside (0, 1)
_NEG_BIG = -1.0e300  # log-weight of an unused slot


@dataclass(frozen=True)
class PaperModelParams:
    """Settings of the paper's evaluation model.

    Args:
        n_particles: Initial particles per run, N.
        sigma_pos: Position uncertainty σ per axis, m (0 = exact position).
        sigma_vel: Velocity uncertainty σ per axis, m/s (0 = exact velocity).
        box_scale: Box half-width as a multiple of σ (√3: the set's std is σ).
        weight_scale: Width of the closeness weights as a multiple of σ.
        keep_fraction: Share of the particles kept at each planning iteration.
        min_particles: The set never shrinks below this many particles.
        error_decay: Errors scale as ``(k + 1)^−error_decay`` after ``k``
            iterations (0 = the set only shrinks by sub-sampling).
    """

    n_particles: int = 200
    sigma_pos: float = 0.5
    sigma_vel: float = 0.2
    box_scale: float = math.sqrt(3.0)
    weight_scale: float = 1.0
    keep_fraction: float = 0.7
    min_particles: int = 1
    error_decay: float = 0.5

    def __post_init__(self) -> None:
        require_int("n_particles", self.n_particles, 1, 10_000_000)
        require_nonneg_finite("sigma_pos", self.sigma_pos)
        require_nonneg_finite("sigma_vel", self.sigma_vel)
        require_positive_finite("box_scale", self.box_scale)
        require_positive_finite("weight_scale", self.weight_scale)
        require_in("keep_fraction", self.keep_fraction, 0.0, 1.0, lo_open=True, hi_open=False)
        require_int("min_particles", self.min_particles, 1, self.n_particles)
        require_nonneg_finite("error_decay", self.error_decay)


@njit(cache=True)
def _log_closeness(e: np.ndarray, r: int, n: int, inv_sig: np.ndarray, lw: np.ndarray) -> None:
    """``lw[r, i] = −½ Σ_d (e_d inv_sig_d)²`` for the first ``n`` offsets; unused slots get −∞."""
    for i in range(n):
        q = 0.0
        for k in range(6):
            x = e[r, k, i] * inv_sig[k]
            q += x * x
        lw[r, i] = -0.5 * q
    for i in range(n, lw.shape[1]):
        lw[r, i] = _NEG_BIG


@njit(cache=True)
def _paper_init_kernel(
    e: np.ndarray, lw: np.ndarray, count: np.ndarray, rng: np.ndarray, half: np.ndarray, inv_sig: np.ndarray,
) -> None:
    """Uniform offsets in the box (6 uniforms per particle, in axis order)."""
    n_runs, _, n = e.shape
    for r in range(n_runs):
        for i in range(n):
            for k in range(6):
                e[r, k, i] = half[k] * (2.0 * uniform(rng, r) - 1.0)
        count[r] = n
        _log_closeness(e, r, n, inv_sig, lw)


@njit(cache=True)
def _paper_shrink_kernel(
    e: np.ndarray, lw: np.ndarray, count: np.ndarray, rng: np.ndarray, keep: float, min_keep: int,
) -> None:
    """Keep a weighted sample without replacement of each run's set."""
    n_runs, _, cap = e.shape
    keys = np.empty(cap)
    for r in range(n_runs):
        n = count[r]
        m = max(min_keep, int(math.floor(keep * n + 1e-9)))
        if m >= n:
            continue
        # Gumbel-top-k: the m largest log w + Gumbel noise are a weighted sample
        # without replacement (Efraimidis–Spirakis), one uniform per particle
        for i in range(n):
            u = uniform(rng, r) + _TINY_U
            keys[i] = lw[r, i] - math.log(-math.log(u))
        order = np.argsort(-keys[:n], kind="mergesort")
        kept = np.sort(order[:m])  # survivors stay in their original order
        for j in range(m):
            src = kept[j]
            for k in range(6):
                e[r, k, j] = e[r, k, src]
            lw[r, j] = lw[r, src]
        for j in range(m, n):
            for k in range(6):
                e[r, k, j] = 0.0
            lw[r, j] = _NEG_BIG
        count[r] = m


class PaperModel:
    """The paper's simulated converging sensor, batched over ``R`` runs.

    Args:
        params: Model settings.
        rng: Per-run rng states, ``(R,)`` uint64 (copied; see `rng`).
    """

    default_resolution: float = 0.0
    """Particles are not merged into cells: their weights already differ."""

    def __init__(self, params: PaperModelParams, rng: np.ndarray) -> None:
        if not isinstance(params, PaperModelParams):
            raise ParameterError("params", type(params).__name__, "a PaperModelParams")
        self.params = params
        self.rng = _as_rng(np.array(rng, copy=True) if isinstance(rng, np.ndarray) else rng)
        r, n = self.rng.shape[0], params.n_particles
        self._e = np.zeros((r, 6, n))  # offsets from the truth
        self._truth = np.zeros((r, 6))
        self._lw = np.full((r, n), _NEG_BIG)
        self._count = np.zeros(r, dtype=np.int64)
        sig = np.array([params.sigma_pos] * 3 + [params.sigma_vel] * 3)
        self._half = params.box_scale * sig
        width = params.weight_scale * sig
        self._inv_sig = np.where(width > 0.0, 1.0 / np.where(width > 0.0, width, 1.0), 0.0)
        self.time = 0.0
        """Time since `initialise`, s."""
        self.iterations = 0
        """Planning iterations (calls to `update`) so far."""
        self.initialised = False

    @property
    def n_runs(self) -> int:
        """Number of runs R."""
        return self._e.shape[0]

    @property
    def capacity(self) -> int:
        """Initial particles per run N (the arrays' second axis)."""
        return self._e.shape[2]

    @property
    def count(self) -> np.ndarray:
        """Particles still in each run's set, ``(R,)``; valid entries come first."""
        return self._count.copy()

    @property
    def error_scale(self) -> float:
        """Current scale of the errors, ``(iterations + 1)^−error_decay``."""
        return float((self.iterations + 1) ** -self.params.error_decay)

    @property
    def offsets(self) -> np.ndarray:
        """Particle errors from the truth ``(R, N, 6)``, m and m/s (0 for unused entries)."""
        return self.error_scale * self._e.transpose(0, 2, 1)

    @property
    def particles(self) -> np.ndarray:
        """Hypotheses ``(R, N, 6)``: truth + offset, position (m) and velocity (m/s) now.

        Unused entries (past `count`) hold the truth itself with weight 0.
        """
        return self._truth[:, None, :] + self.offsets

    @property
    def valid(self) -> np.ndarray:
        """``(R, N)`` mask of the entries in use."""
        return np.arange(self.capacity)[None, :] < self._count[:, None]

    @property
    def weights(self) -> np.ndarray:
        """Normalised closeness weights ``(R, N)`` (0 for unused entries)."""
        w = np.exp(self._lw - self._lw.max(axis=1, keepdims=True))
        w[~self.valid] = 0.0
        return w / w.sum(axis=1, keepdims=True)

    def hypothesis_inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(particles (R, 6, N), weights (R, N), count (R,), ML (R, 6))`` for `hypothesis_set`."""
        return self._truth[:, :, None] + self.error_scale * self._e, self.weights, self._count, self.max_likelihood()

    def _check_truth(self, true_state: np.ndarray) -> np.ndarray:
        t = np.ascontiguousarray(true_state, dtype=np.float64)
        if t.shape != (self.n_runs, 6) or not np.all(np.isfinite(t)):
            raise ParameterError("true_state", t.shape, f"finite, shape ({self.n_runs}, 6)")
        return t

    def keep_runs(self, runs: np.ndarray) -> None:
        """Drop every run but ``runs`` (indices into the current batch, ascending)."""
        idx = np.asarray(runs, dtype=np.int64)
        self._e = np.ascontiguousarray(self._e[idx])
        self._truth = np.ascontiguousarray(self._truth[idx])
        self._lw = np.ascontiguousarray(self._lw[idx])
        self._count = self._count[idx].copy()
        self.rng = np.ascontiguousarray(self.rng[idx])

    def initialise(self, true_state: np.ndarray) -> None:
        """Draw the initial set around the true leader state.

        Args:
            true_state: ``(R, 6)`` true position (m) and velocity (m/s) now.
        """
        self._truth = self._check_truth(true_state).copy()
        _paper_init_kernel(self._e, self._lw, self._count, self.rng, self._half, self._inv_sig)
        self.time = 0.0
        self.iterations = 0
        self.initialised = True

    def update(self, true_state: np.ndarray, dt: float) -> None:
        """One planning iteration: follow the truth to the new time, shrink the set.

        Args:
            true_state: ``(R, 6)`` true position (m) and velocity (m/s) at the new time.
            dt: Time since the previous iteration, s (0 allowed).
        """
        if not self.initialised:
            raise ParameterError("paper model", "not initialised", "initialise(true_state) called before update")
        dt = require_nonneg_finite("dt", dt)
        self._truth = self._check_truth(true_state).copy()
        prm = self.params
        _paper_shrink_kernel(self._e, self._lw, self._count, self.rng, prm.keep_fraction, prm.min_particles)
        self.time += dt
        self.iterations += 1

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Weighted mean ``(R, 6)`` and covariance ``(R, 6, 6)`` of the set (m, m/s)."""
        w = self.weights
        e = self.error_scale * self._e
        mean_e = np.einsum("rn,rkn->rk", w, e)
        dev = e - mean_e[:, :, None]
        cov = np.einsum("rn,rkn,rln->rkl", w, dev, dev)
        return self._truth + mean_e, cov

    def max_likelihood(self) -> np.ndarray:
        """The highest-weight hypothesis (smallest error), ``(R, 6)``."""
        idx = np.argmax(self._lw, axis=1)
        return self._truth + self.error_scale * self._e[np.arange(self.n_runs), :, idx]
