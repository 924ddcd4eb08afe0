"""The planner's hypothesis set 𝕃 (docs/model.md#the-hypothesis-set, paper §III-C), fixed-shape for batching.

𝕃 is the ``n_L`` highest-weight hypotheses, ``n_L`` the smallest number of them
holding ``share`` of the total weight (default 0.9), capped at ``n_L_max``
(default 50), at least 1.

What a "hypothesis" and its weight are (the ranking rule):

* **Paper model** — each particle is a hypothesis with its closeness weight; the
  set shrinks by construction, so ``n_L`` does too.
* **Particle filter** — its particles cannot be ranked one by one: right after a
  resampling they all weigh 1/N, and any rule that only compares particles with
  each other (weights, kernel density, likelihood against the latest
  observation) is scale-free, so the top-share count would stay at the cap
  however tight the estimate became.  What should shrink is the number of
  *distinct places the leader may be* at the resolution the planner cares
  about.  So particles are merged into cells of size ``resolution`` (default
  0.3 m: one docking diameter, the default ``r_dock`` being 0.15 m; leader positions
  closer than that are one target for the planner) on their *projected* position
  ``L + V · horizon`` (default horizon 2 s: the docking point lies ahead, so a
  velocity error counts as much as a position error).  A cell's weight is the
  posterior mass of its particles (a histogram density estimate) and its
  hypothesis is their weighted mean ``(L, V)``.  Cells are centred on the
  weighted mean, so a set tighter than one cell gives ``n_L = 1``, not a split
  across a cell boundary.  A broad posterior occupies many light cells
  (``n_L`` at the cap); as it contracts, mass gathers in few cells and ``n_L``
  drops.  The cell size is absolute on purpose: a precise sensor reaches
  ``n_L = 1`` early, a very noisy one keeps ``n_L`` at the cap for longer — the
  hedging follows the real uncertainty.  (With the defaults, σ = 0.5 m and
  0.2 m/s at 10 Hz, ``n_L`` falls from 50 to about 5 in 12–14 s.)

The maximum-likelihood hypothesis is the estimator's own (`max_likelihood`).
Unused slots (index ≥ ``n_L``) repeat the top hypothesis with weight 0 and
``valid = False``, so vectorised planners never see NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import get_num_threads, njit, prange

from workbench._pool import use_threads
from workbench.errors import ParameterError, require_in, require_int, require_nonneg_finite

__all__ = ["ParticleEstimator", "HypothesisParams", "HypothesisSet", "hypothesis_set", "select_hypotheses"]

PARALLEL_MIN_RUNS = 16
"""From this many runs on, the set is built on numba's threads (below, the start/stop cost wins)."""

_CELL_LIMIT = (1 << 20) - 1  # cell indices are clamped to ±this (21 bits each in the key)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_U30, _U27, _U31 = np.uint64(30), np.uint64(27), np.uint64(31)


class ParticleEstimator(Protocol):
    """What `hypothesis_set` needs from an estimator (`ParticleFilter`, `PaperModel`)."""

    default_resolution: float

    @property
    def particles(self) -> np.ndarray: ...  # (R, N, 6)

    @property
    def weights(self) -> np.ndarray: ...  # (R, N), rows sum to 1

    @property
    def count(self) -> np.ndarray: ...  # (R,)

    def max_likelihood(self) -> np.ndarray: ...  # (R, 6)

    def hypothesis_inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Internal arrays ``(particles (R, 6, N), weights (R, N), count (R,), ML (R, 6))``, no copies."""
        ...


@dataclass(frozen=True)
class HypothesisParams:
    """How 𝕃 is built.

    Args:
        share: Share of the total weight 𝕃 must hold, in (0, 1].
        n_l_max: Cap on ``n_L`` (and the arrays' slot count).
        resolution: Cell size for merging particles, m; 0 = no merging (one
            hypothesis per particle); ``None`` = the estimator's default
            (0.3 m for the filter, 0 for the paper model).
        horizon: Look-ahead for the merging cells, s: particles are binned on
            ``L + V · horizon``.
    """

    share: float = 0.9
    n_l_max: int = 50
    resolution: float | None = None
    horizon: float = 2.0

    def __post_init__(self) -> None:
        require_in("share", self.share, 0.0, 1.0, lo_open=True, hi_open=False)
        require_int("n_l_max", self.n_l_max, 1, 100_000)
        if self.resolution is not None:
            require_nonneg_finite("resolution", self.resolution)
        require_nonneg_finite("horizon", self.horizon)


@dataclass(frozen=True, eq=False)
class HypothesisSet:
    """The set 𝕃 for ``R`` runs, in ``n_l_max`` fixed slots (best first).

    Args:
        positions: ``(R, n_l_max, 3)`` leader position of each hypothesis at the
            estimator's current time, m.
        velocities: ``(R, n_l_max, 3)`` leader velocity, m/s.
        weights: ``(R, n_l_max)`` normalised over the ``n_L`` kept (0 elsewhere).
        valid: ``(R, n_l_max)`` bool, True for the first ``n_L`` slots.
        n_l: ``(R,)`` int, the number of hypotheses ``n_L``.
        ml_position: ``(R, 3)`` maximum-likelihood leader position, m.
        ml_velocity: ``(R, 3)`` maximum-likelihood leader velocity, m/s.
    """

    positions: np.ndarray
    velocities: np.ndarray
    weights: np.ndarray
    valid: np.ndarray
    n_l: np.ndarray
    ml_position: np.ndarray
    ml_velocity: np.ndarray

    @property
    def n_runs(self) -> int:
        """Number of runs R."""
        return self.positions.shape[0]


# fastmath without reassociation or contraction: with them, a kernel compiled in this
# process and the same kernel loaded from numba's cache can round differently, and a
# seeded mission must give the same numbers in every process
_FASTMATH = {"nnan", "ninf", "nsz", "arcp", "afn"}

@njit(cache=True, fastmath=_FASTMATH)
def _cell_keys(p: np.ndarray, r: int, n: int, c: np.ndarray, inv_res: float, horizon: float, keys: np.ndarray) -> None:
    """Integer key of the cell of each projected position ``L + V horizon`` (21 bits per axis)."""
    lim = float(_CELL_LIMIT)
    for i in range(n):
        key = 0
        for a in range(3):
            q = (p[r, a, i] + p[r, 3 + a, i] * horizon - c[a]) * inv_res
            # round to the nearest cell centre, clamped so the key cannot overflow
            q = min(max(q, -lim), lim)
            key = (key << 21) | (int(math.floor(q + 0.5)) + _CELL_LIMIT)
        keys[i] = key


@njit(cache=True)
def _hypotheses_block(
    p: np.ndarray, w: np.ndarray, count: np.ndarray, share: float, resolution: float, horizon: float,
    out_pos: np.ndarray, out_vel: np.ndarray, out_w: np.ndarray, out_valid: np.ndarray, out_n: np.ndarray,
    r_begin: int, r_end: int,
) -> None:
    """Merge particles into cells (if ``resolution > 0``), rank, and cut at ``share``, for runs ``[r_begin, r_end)``.

    Cell weights are accumulated for every cell, the means ``(L, V)`` only for the
    ``n_L`` kept ones, in a second pass over the particles.  The work arrays are
    written before they are read for every run, so a run's result does not depend on
    which runs shared the block.
    """
    _, _, cap = p.shape
    k_max = out_w.shape[1]
    size = 1
    while size < 2 * cap:
        size *= 2
    table_key = np.empty(size, dtype=np.int64)
    table_val = np.empty(size, dtype=np.int64)
    cw = np.empty(cap)
    first = np.empty(cap, dtype=np.int64)  # a particle of each cell (for weightless cells)
    cell_of = np.empty(cap, dtype=np.int64)
    rank_of = np.empty(cap, dtype=np.int64)
    top_w = np.empty(k_max)
    top_i = np.empty(k_max, dtype=np.int64)
    keys = np.empty(cap, dtype=np.int64)
    c = np.zeros(3)
    for r in range(r_begin, r_end):
        n = count[r]
        total = 0.0
        for i in range(n):
            total += w[r, i]
        n_cells = 0
        if resolution > 0.0 and n > 1:
            # centre the cell grid on the weighted mean projected position
            for a in range(3):
                c[a] = 0.0
            for i in range(n):
                for a in range(3):
                    c[a] += w[r, i] * (p[r, a, i] + p[r, 3 + a, i] * horizon)
            for a in range(3):
                c[a] = c[a] / total if total > 0.0 else p[r, a, 0] + p[r, 3 + a, 0] * horizon
            for j in range(size):
                table_key[j] = -1
            _cell_keys(p, r, n, c, 1.0 / resolution, horizon, keys)
            for i in range(n):
                key = keys[i]
                # open addressing; the key is mixed (splitmix64 finaliser) so that keys
                # differing only in their high bits do not share a slot
                hk = np.uint64(key)
                hk = (hk ^ (hk >> _U30)) * _MIX1
                hk = (hk ^ (hk >> _U27)) * _MIX2
                slot = np.int64((hk ^ (hk >> _U31)) & np.uint64(size - 1))
                while table_key[slot] != -1 and table_key[slot] != key:
                    slot = (slot + 1) & (size - 1)
                if table_key[slot] == -1:
                    table_key[slot] = key
                    table_val[slot] = n_cells
                    cw[n_cells] = 0.0
                    first[n_cells] = i
                    n_cells += 1
                cid = table_val[slot]
                cell_of[i] = cid
                cw[cid] += w[r, i]
        else:
            for i in range(n):
                cw[i] = w[r, i]
                first[i] = i
                cell_of[i] = i
            n_cells = n
        # top-k cells by weight, descending; ties keep the earlier cell first
        filled = 0
        for cid in range(n_cells):
            x = cw[cid]
            if filled < k_max:
                j = filled
                filled += 1
            elif x > top_w[k_max - 1]:
                j = k_max - 1
            else:
                continue
            while j > 0 and x > top_w[j - 1]:
                top_w[j] = top_w[j - 1]
                top_i[j] = top_i[j - 1]
                j -= 1
            top_w[j] = x
            top_i[j] = cid
        # n_L: the fewest top cells holding `share` of the total weight
        target = share * total * (1.0 - 1e-12)
        run = 0.0
        n_l = filled
        for j in range(filled):
            run += top_w[j]
            if run >= target:
                n_l = j + 1
                break
        kept = 0.0
        for j in range(n_l):
            kept += top_w[j]
        # weighted means of the kept cells only
        for cid in range(n_cells):
            rank_of[cid] = -1
        for j in range(n_l):
            rank_of[top_i[j]] = j
            for a in range(3):
                out_pos[r, j, a] = 0.0
                out_vel[r, j, a] = 0.0
        for i in range(n):
            j = rank_of[cell_of[i]]
            if j >= 0:
                wi = w[r, i]
                for a in range(3):
                    out_pos[r, j, a] += wi * p[r, a, i]
                    out_vel[r, j, a] += wi * p[r, 3 + a, i]
        for j in range(n_l):
            cwj = top_w[j]
            i0 = first[top_i[j]]
            for a in range(3):
                if cwj > 0.0:
                    out_pos[r, j, a] /= cwj
                    out_vel[r, j, a] /= cwj
                else:  # a weightless cell: represent it by one of its particles
                    out_pos[r, j, a] = p[r, a, i0]
                    out_vel[r, j, a] = p[r, 3 + a, i0]
            out_w[r, j] = cwj / kept if kept > 0.0 else 1.0 / n_l
            out_valid[r, j] = True
        for j in range(n_l, k_max):  # unused slots repeat the best hypothesis
            for a in range(3):
                out_pos[r, j, a] = out_pos[r, 0, a]
                out_vel[r, j, a] = out_vel[r, 0, a]
            out_w[r, j] = 0.0
            out_valid[r, j] = False
        out_n[r] = n_l


@njit(cache=True)
def _hypotheses_kernel(
    p: np.ndarray, w: np.ndarray, count: np.ndarray, share: float, resolution: float, horizon: float,
    out_pos: np.ndarray, out_vel: np.ndarray, out_w: np.ndarray, out_valid: np.ndarray, out_n: np.ndarray,
) -> None:
    """Every run, one after the other (see `_hypotheses_block`)."""
    _hypotheses_block(p, w, count, share, resolution, horizon, out_pos, out_vel, out_w, out_valid, out_n,
                      0, p.shape[0])


@njit(cache=True, parallel=True)
def _hypotheses_kernel_parallel(
    p: np.ndarray, w: np.ndarray, count: np.ndarray, share: float, resolution: float, horizon: float,
    out_pos: np.ndarray, out_vel: np.ndarray, out_w: np.ndarray, out_valid: np.ndarray, out_n: np.ndarray,
    n_blocks: int,
) -> None:
    """The runs in ``n_blocks`` contiguous blocks on numba's threads: the same per-run code
    as `_hypotheses_kernel`, and runs are independent, so the results are bit-identical."""
    n_runs = p.shape[0]
    for b in prange(n_blocks):
        _hypotheses_block(p, w, count, share, resolution, horizon, out_pos, out_vel, out_w, out_valid, out_n,
                          b * n_runs // n_blocks, (b + 1) * n_runs // n_blocks)


def _run_kernel(
    soa: np.ndarray, w: np.ndarray, cnt: np.ndarray, share: float, resolution: float, horizon: float,
    outs: tuple[np.ndarray, ...], *, parallel: bool | str = "auto",
) -> None:
    """`_hypotheses_kernel` or, for batches of `PARALLEL_MIN_RUNS` runs or more, its threaded twin."""
    n_runs = soa.shape[0]
    pos, vel, wout, valid, n_l = outs
    par = use_threads(parallel, n_runs, PARALLEL_MIN_RUNS)
    if par and n_runs > 1:
        # a few blocks per thread even out runs of different cost
        blocks = min(n_runs, 4 * get_num_threads())
        _hypotheses_kernel_parallel(soa, w, cnt, share, resolution, horizon, pos, vel, wout, valid, n_l, blocks)
    else:
        _hypotheses_kernel(soa, w, cnt, share, resolution, horizon, pos, vel, wout, valid, n_l)


def select_hypotheses(
    particles: np.ndarray,
    weights: np.ndarray,
    count: np.ndarray | None = None,
    *,
    ml: np.ndarray | None = None,
    share: float = 0.9,
    n_l_max: int = 50,
    resolution: float = 0.0,
    horizon: float = 2.0,
    parallel: bool | str = "auto",
) -> HypothesisSet:
    """Build 𝕃 from any weighted particle set.

    Args:
        particles: ``(R, N, 6)`` position (m) and velocity (m/s).
        weights: ``(R, N)`` non-negative weights (need not be normalised).
        count: ``(R,)`` valid particles per run (the first ``count[r]``); default N.
        ml: ``(R, 6)`` maximum-likelihood state; default the highest-weight particle.
        share: Weight share 𝕃 must hold, in (0, 1].
        n_l_max: Cap on ``n_L``.
        resolution: Merging cell size, m (0 = one hypothesis per particle).
        horizon: Look-ahead of the merging cells, s.
        parallel: Spread runs over numba's threads (``"auto"``: from 16 runs on);
            the results are identical either way.

    Returns:
        The `HypothesisSet`.
    """
    prm = HypothesisParams(share=share, n_l_max=n_l_max, resolution=resolution, horizon=horizon)
    resolution = float(resolution)
    parts = np.asarray(particles, dtype=np.float64)
    if parts.ndim != 3 or parts.shape[2] != 6:
        raise ParameterError("particles", parts.shape, "shape (R, N, 6)")
    n_runs, n = parts.shape[0], parts.shape[1]
    # the estimators expose (R, N, 6) views of (R, 6, N) arrays: this is then no copy
    soa = np.ascontiguousarray(parts.transpose(0, 2, 1))
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if w.shape != (n_runs, n) or not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ParameterError("weights", w.shape, f"finite and >= 0, shape ({n_runs}, {n})")
    cnt = np.full(n_runs, n, dtype=np.int64) if count is None else np.ascontiguousarray(count, dtype=np.int64)
    if cnt.shape != (n_runs,) or np.any(cnt < 1) or np.any(cnt > n):
        raise ParameterError("count", cnt, f"shape ({n_runs},), each in [1, {n}]")
    if ml is None:
        masked = np.where(np.arange(n)[None, :] < cnt[:, None], w, -1.0)
        ml = parts[np.arange(n_runs), np.argmax(masked, axis=1)]
    ml = np.asarray(ml, dtype=np.float64)
    if ml.shape != (n_runs, 6):
        raise ParameterError("ml", ml.shape, f"shape ({n_runs}, 6)")
    use_threads(parallel, n_runs, PARALLEL_MIN_RUNS)  # checked before any work
    return _select(soa, w, cnt, ml, prm.share, prm.n_l_max, float(resolution), prm.horizon, parallel=parallel)


def _select(soa: np.ndarray, w: np.ndarray, cnt: np.ndarray, ml: np.ndarray, share: float, n_l_max: int,
            resolution: float, horizon: float, *, parallel: bool | str = "auto") -> HypothesisSet:
    """Run the kernel on checked inputs: particles ``(R, 6, N)``, weights ``(R, N)``."""
    n_runs = soa.shape[0]
    pos = np.empty((n_runs, n_l_max, 3))
    vel = np.empty((n_runs, n_l_max, 3))
    wout = np.empty((n_runs, n_l_max))
    valid = np.empty((n_runs, n_l_max), dtype=np.bool_)
    n_l = np.empty(n_runs, dtype=np.int64)
    _run_kernel(soa, w, cnt, share, resolution, horizon, (pos, vel, wout, valid, n_l), parallel=parallel)
    return HypothesisSet(pos, vel, wout, valid, n_l, ml[:, :3].copy(), ml[:, 3:].copy())


def hypothesis_set(
    estimator: ParticleEstimator, params: HypothesisParams | None = None, *, parallel: bool | str = "auto"
) -> HypothesisSet:
    """𝕃 of a `ParticleFilter` or `PaperModel` (see the module docstring for the ranking).

    Args:
        estimator: The estimator, after `initialise`.
        params: Settings; ``None`` = defaults.
        parallel: Spread runs over numba's threads (``"auto"``: from 16 runs on); the
            results are identical either way.
    """
    prm = HypothesisParams() if params is None else params
    res = estimator.default_resolution if prm.resolution is None else prm.resolution
    # the estimators hand over their internal arrays: no copies, no checks
    soa, w, cnt, ml = estimator.hypothesis_inputs()
    return _select(soa, w, cnt, ml, prm.share, prm.n_l_max, float(res), prm.horizon, parallel=parallel)
