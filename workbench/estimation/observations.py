"""Noisy observations of a constant-velocity leader (docs/model.md#sensor), batched over runs.

The leader flies ``L(t) = L0 + V t``.  A sensor reports the leader's position and
velocity at a fixed rate with independent Gaussian noise of standard deviation
``sigma_pos`` (m) and ``sigma_vel`` (m/s) on every axis.  The true track is an
input, not recomputed here, so the observations can come from a simulated leader
that only approximately follows the line.

Every run owns one splitmix64 stream (`workbench.rng`); a run's numbers depend
only on its own stream, never on the batch it is processed in.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from workbench.errors import ParameterError, require_nonneg_finite, require_positive_finite
from workbench.rng import STREAM_SENSOR, normal, stream_seed

__all__ = [
    "SensorParams",
    "constant_velocity_track",
    "observation_times",
    "observe",
    "rng_states",
]


def _as_rng(rng: Any, n_runs: int | None = None) -> np.ndarray:
    """Check an rng state array: 1-D ``uint64``, C-contiguous, one entry per run."""
    if not isinstance(rng, np.ndarray) or rng.dtype != np.uint64 or rng.ndim != 1:
        raise ParameterError("rng", getattr(rng, "dtype", type(rng).__name__), "a 1-D uint64 array (one state per run)")
    if n_runs is not None and rng.shape[0] != n_runs:
        raise ParameterError("rng", rng.shape, f"shape ({n_runs},): one state per run")
    if not rng.flags.c_contiguous or not rng.flags.writeable:
        raise ParameterError("rng", "non-contiguous or read-only", "a writeable C-contiguous array")
    return rng


@dataclass(frozen=True)
class SensorParams:
    """The leader sensor.

    Args:
        sigma_pos: Position noise standard deviation per axis, m (0 = exact).
        sigma_vel: Velocity noise standard deviation per axis, m/s (0 = exact).
        rate: Observation rate, Hz.
    """

    sigma_pos: float = 0.5
    sigma_vel: float = 0.2
    rate: float = 10.0

    def __post_init__(self) -> None:
        require_nonneg_finite("sigma_pos", self.sigma_pos)
        require_nonneg_finite("sigma_vel", self.sigma_vel)
        require_positive_finite("rate", self.rate)

    @property
    def period(self) -> float:
        """Time between two observations, s."""
        return 1.0 / float(self.rate)


def rng_states(seeds: int | Iterable[int], stream: int = STREAM_SENSOR, *keys: int) -> np.ndarray:
    """One independent rng state per run, derived from the run's own seed.

    A run's state depends only on its seed, ``stream`` and ``keys``, so the run
    draws the same numbers alone or inside any batch.

    Args:
        seeds: One seed per run (an int gives a batch of one).
        stream: Stream identifier from `workbench.rng` (e.g. ``STREAM_SENSOR``).
        keys: Further integer keys mixed into every state.

    Returns:
        ``(R,)`` uint64 state array, writeable, to pass to the kernels.
    """
    if isinstance(seeds, (int, np.integer)):
        seeds = [int(seeds)]
    return np.array([stream_seed(int(s), stream, *keys) for s in seeds], dtype=np.uint64)


def observation_times(t_start: float, t_end: float, rate: float) -> np.ndarray:
    """Sensor instants ``t_start + k / rate`` in ``(t_start, t_end]``, s.

    Computed as integer multiples of the period (no accumulated rounding), with a
    tolerance of 1e-9 s on the end so ``t_end`` itself is included when on the grid.
    """
    period = 1.0 / require_positive_finite("rate", rate)
    n = int(np.floor((float(t_end) - float(t_start)) / period + 1e-9))
    return float(t_start) + period * np.arange(1, max(n, 0) + 1, dtype=np.float64)


def constant_velocity_track(l0: np.ndarray, v: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The true leader state ``L(t) = L0 + V t`` at the given instants.

    Args:
        l0: Leader position at ``t = 0``, ``(R, 3)`` m.
        v: Leader velocity, ``(R, 3)`` m/s.
        times: Instants, ``(K,)`` (shared) or ``(R, K)`` s.

    Returns:
        ``(positions (R, K, 3) m, velocities (R, K, 3) m/s)``.
    """
    l0 = np.asarray(l0, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    t = np.asarray(times, dtype=np.float64)
    if t.ndim == 1:
        t = np.broadcast_to(t, (l0.shape[0], t.shape[0]))
    pos = l0[:, None, :] + v[:, None, :] * t[:, :, None]
    vel = np.broadcast_to(v[:, None, :], pos.shape).copy()
    return pos, vel


@njit(cache=True)
def _observe_kernel(
    pos: np.ndarray, vel: np.ndarray, rng: np.ndarray, sigma_pos: float, sigma_vel: float, out: np.ndarray
) -> None:
    """Add N(0, σ²) noise run by run; draws in (k, axis) order from each run's stream."""
    n_runs, n_obs = pos.shape[0], pos.shape[1]
    for r in range(n_runs):
        for k in range(n_obs):
            for a in range(3):
                out[r, k, a] = pos[r, k, a] + sigma_pos * normal(rng, r)
            for a in range(3):
                out[r, k, 3 + a] = vel[r, k, a] + sigma_vel * normal(rng, r)


def observe(
    true_pos: np.ndarray,
    true_vel: np.ndarray,
    rng: np.ndarray,
    *,
    sigma_pos: float,
    sigma_vel: float,
) -> np.ndarray:
    """Noisy observations of the leader's position and velocity.

    Exactly 6 standard normals are drawn per observation (even when a σ is 0), so
    a run's stream advances identically whatever the noise settings.

    Args:
        true_pos: True leader positions at the observation instants, ``(R, K, 3)`` m.
        true_vel: True leader velocities at the same instants, ``(R, K, 3)`` m/s.
        rng: Per-run rng states, ``(R,)`` uint64, advanced in place.
        sigma_pos: Position noise std per axis, m.
        sigma_vel: Velocity noise std per axis, m/s.

    Returns:
        ``(R, K, 6)``: observed position (m) then velocity (m/s).
    """
    sp = require_nonneg_finite("sigma_pos", sigma_pos)
    sv = require_nonneg_finite("sigma_vel", sigma_vel)
    pos = np.ascontiguousarray(true_pos, dtype=np.float64)
    vel = np.ascontiguousarray(true_vel, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3 or vel.shape != pos.shape:
        raise ParameterError("true_pos/true_vel", (pos.shape, vel.shape), "two arrays of equal shape (R, K, 3)")
    _as_rng(rng, pos.shape[0])
    out = np.empty(pos.shape[:2] + (6,), dtype=np.float64)
    _observe_kernel(pos, vel, rng, sp, sv, out)
    return out
