"""The mission's view of leader estimation: sensor, estimator and hypotheses in one object.

The runner only needs four things per re-plan period: start from the truth at
``t = 0`` (through the sensor), digest the sensor readings of the period just flown,
hand out the hypothesis set 𝕃 at the re-plan time, and (for the UI) a particle
sample (the `workbench.stages.Estimator` contract).  One class per kind, on a shared
`SensorEstimator` base that owns the sensor:

* `ExactEstimator` — chosen automatically when both noise σ are 0 (the paper's ideal case,
  Fig 5/6): the single hypothesis is the true leader state;
* `FilterEstimator` — the bootstrap particle filter fed with noisy observations;
* `PaperEstimator` — the paper's evaluation model, shrunk once per re-plan period.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from workbench.estimation.hypotheses import HypothesisParams, HypothesisSet, ParticleEstimator
from workbench.estimation.hypotheses import hypothesis_set as top_hypotheses
from workbench.estimation.observations import observation_times, observe, rng_states
from workbench.estimation.paper_model import PaperModel, PaperModelParams
from workbench.estimation.particle_filter import FilterParams, ParticleFilter
from workbench.rng import STREAM_ESTIMATOR, STREAM_SENSOR

if TYPE_CHECKING:
    from workbench.mission.flight import FlightLog
    from workbench.scenario import Scenario


@dataclass(frozen=True, eq=False)
class Hypotheses:
    """𝕃 at one re-plan time, padded to a fixed width n for batching.

    Attributes:
        positions, velocities: (R, n, 3) m and m/s, at the re-plan time.
        weights: (R, n), normalised over the valid slots.
        valid: (R, n) which slots hold a hypothesis.
        n_l: (R,) number of hypotheses.
        ml: (R, 6) maximum-likelihood leader state [position, velocity].
    """

    positions: np.ndarray
    velocities: np.ndarray
    weights: np.ndarray
    valid: np.ndarray
    n_l: np.ndarray
    ml: np.ndarray

    def take(self, runs: np.ndarray) -> "Hypotheses":
        """The rows of the runs ``runs`` (indices, (k,)), in that order (copies)."""
        return Hypotheses(positions=self.positions[runs], velocities=self.velocities[runs],
                          weights=self.weights[runs], valid=self.valid[runs], n_l=self.n_l[runs], ml=self.ml[runs])


class SensorEstimator:
    """The sensor and what every estimator kind shares (R runs of one scenario).

    Subclasses implement `_start`, `_digest` and `_hypothesis_set`; this class owns the
    sensor streams, the truth, the bookkeeping of ended runs and the propagation of the
    set to the re-plan time.

    Args:
        scenario: Supplies the estimator and sensor settings and the leader's line.
        seeds: One seed per run.
    """

    kind = "base"
    uses_observations = False
    """Whether `_digest` reads the sensor's observations (else none are drawn)."""

    def __init__(self, scenario: "Scenario", seeds: np.ndarray) -> None:
        e = scenario.estimator
        self.n_runs = int(len(seeds))
        self.sigma_pos = e.noise
        self.sigma_vel = e.noise_velocity
        self.rate = e.sensor_rate
        self.n_l_max = e.n_l_max
        self.share = e.weight_share
        self.leader_start = np.tile(np.asarray(scenario.leader.start, dtype=np.float64), (self.n_runs, 1))
        self.leader_velocity = np.tile(np.asarray(scenario.leader.velocity, dtype=np.float64), (self.n_runs, 1))
        self.kinematic = scenario.leader.model == "kinematic"
        self.sensor_rng = rng_states(seeds, STREAM_SENSOR)
        self.estimator_rng = rng_states(seeds, STREAM_ESTIMATOR)
        self._hyp_params = HypothesisParams(share=e.weight_share, n_l_max=e.n_l_max)
        self.first_observation: np.ndarray | None = None
        self._truth = np.zeros((self.n_runs, 6))
        self._alive = np.arange(self.n_runs)  # runs the estimator still tracks
        self._sensor_alive = self.sensor_rng  # the alive runs' streams, advanced in place
        self._t_est = 0.0  # time the estimator's positions refer to, s
        self._t_seen = 0.0  # last sensor instant digested, s
        # the set depends only on the estimator's state, which changes only when a period
        # is digested (or runs are dropped): event re-plans in between reuse it
        self._hs: HypothesisSet | None = None
        # the set padded to every run of the batch (ended runs empty), once runs have ended
        self._hs_padded: tuple[np.ndarray, ...] | None = None

    # -- what each kind supplies -------------------------------------------------------
    def _start(self, obs: np.ndarray, truth: np.ndarray) -> None:
        """Start from the first observation (R, 6) (or, for a simulated sensor, the truth)."""

    def _digest(self, obs: np.ndarray | None, t_last: float, t_end: float) -> None:
        """Digest the alive runs' observations (K instants up to ``t_last``) of a period ending at ``t_end``."""

    def _particles(self) -> ParticleEstimator | None:
        """The particle estimator behind the set, or None."""
        return None

    # -- the runner's interface --------------------------------------------------------
    def initialise(self, t: float, truth: np.ndarray) -> None:
        """Start at time ``t`` from the true leader state (R, 6) through the sensor."""
        obs = observe(truth[:, None, :3], truth[:, None, 3:], self.sensor_rng,
                      sigma_pos=self.sigma_pos, sigma_vel=self.sigma_vel)[:, 0]
        self.first_observation = obs
        self._truth = truth.copy()
        self._t_est = self._t_seen = float(t)
        self._hs = None
        self._start(obs, truth)

    def observe_segment(self, log: "FlightLog", *, t_end: float, final_leader: np.ndarray) -> None:
        """Digest the sensor readings of a flown period (instants in (last, t_end]).

        Args:
            log: The period's flight-log rows (true leader state at the control rate).
            t_end: End of the period, s.
            final_leader: True leader state at ``t_end``, (R, ≥6).
        """
        times = observation_times(self._t_seen, t_end, self.rate)
        truth_end = np.asarray(final_leader[:, :6], dtype=np.float64)
        obs = None
        t_last = self._t_seen
        if times.size and self.uses_observations:
            pos, vel = self._true_leader(log, times, truth_end, t_end)
            alive = self._alive
            obs = observe(pos[alive], vel[alive], self._sensor_alive,
                          sigma_pos=self.sigma_pos, sigma_vel=self.sigma_vel)
            t_last = float(times[-1])
        if times.size:
            self._t_seen = float(times[-1])
        self._truth = truth_end.copy()
        self._hs = None
        self._digest(obs, t_last, t_end)

    def retire(self, active: np.ndarray) -> None:
        """Stop estimating for runs that ended (``active`` (R,) is False for them).

        Compacts the estimator once half of its runs have ended, since a batch flies
        on until its slowest run is done (copying costs less than the dead runs' work).
        """
        keep = np.flatnonzero(active[self._alive])
        if keep.size == self._alive.size or keep.size > 0.5 * self._alive.size or keep.size == 0:
            return
        est = self._particles()
        if est is not None:
            est.keep_runs(keep)  # type: ignore[attr-defined]
        self._hs = None
        # the sensor streams of the kept runs carry on where they were
        self.sensor_rng[self._alive] = self._sensor_alive
        self._alive = self._alive[keep]
        self._sensor_alive = np.ascontiguousarray(self.sensor_rng[self._alive])

    def hypotheses(self, t: float, *, runs: np.ndarray | None = None) -> Hypotheses:
        """The set 𝕃 at time ``t`` (hypotheses propagated from the estimator's time).

        Args:
            t: Time, s.
            runs: Only these runs (ascending indices), in that order; default every run.
        """
        if self._hs is None:
            est = self._particles()
            assert est is not None
            hs = top_hypotheses(est, self._hyp_params)
            for a in (hs.velocities, hs.weights, hs.valid, hs.n_l):
                a.flags.writeable = False  # handed out as they are at every instant until the next digest
            self._hs = hs
            self._hs_padded = None
        hs = self._hs
        dt = t - self._t_est
        alive = self._alive
        if runs is not None:
            runs = np.asarray(runs, dtype=np.int64)
            j = np.minimum(np.searchsorted(alive, runs), max(alive.size - 1, 0))
            if alive.size and np.array_equal(alive[j], runs):
                # the estimator's rows of those runs: propagating the whole set to every
                # instant where a few runs re-plan was most of the set's cost
                vel = hs.velocities[j]
                pos = np.multiply(vel, dt)
                pos += hs.positions[j]
                ml = np.concatenate([hs.ml_position[j] + hs.ml_velocity[j] * dt, hs.ml_velocity[j]], axis=1)
                return Hypotheses(positions=pos, velocities=vel, weights=hs.weights[j], valid=hs.valid[j],
                                  n_l=hs.n_l[j], ml=ml)
            return self.hypotheses(t).take(runs)  # a run that ended: its empty set, as below
        if alive.size == self.n_runs:
            # p + v·dt with one temporary less (v·dt + p: the same sum)
            pos = np.multiply(hs.velocities, dt)
            pos += hs.positions
            ml = np.concatenate([hs.ml_position + hs.ml_velocity * dt, hs.ml_velocity], axis=1)
            return Hypotheses(positions=pos, velocities=hs.velocities, weights=hs.weights, valid=hs.valid,
                              n_l=hs.n_l, ml=ml)
        # ended runs get an empty set (the selector plans nothing for them); the padded
        # arrays change only with the set, so they are built once per set, not per instant
        pad = self._hs_padded
        if pad is None:
            n = hs.positions.shape[1]
            pad = (np.zeros((self.n_runs, n, 3)), np.zeros((self.n_runs, n, 3)), np.zeros((self.n_runs, n)),
                   np.zeros((self.n_runs, n), dtype=bool), np.zeros(self.n_runs, dtype=np.int64),
                   np.zeros((self.n_runs, 3)), np.zeros((self.n_runs, 3)))
            for full, part in zip(pad, (hs.positions, hs.velocities, hs.weights, hs.valid, hs.n_l, hs.ml_position,
                                        hs.ml_velocity)):
                full[alive] = part
                full.flags.writeable = False
            self._hs_padded = pad
        p0, vel, w, valid, n_l, ml_p, ml_v = pad
        # an ended run's rows are 0 + 0·dt = 0, as they were when each instant padded its own
        pos = np.multiply(vel, dt)
        pos += p0
        ml = np.concatenate([ml_p + ml_v * dt, ml_v], axis=1)
        return Hypotheses(positions=pos, velocities=vel, weights=w, valid=valid, n_l=n_l, ml=ml)

    def particle_sample(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``k`` particles of run 0 at the estimator's time: positions (k, 3), weights (k,)."""
        est = self._particles()
        if est is None or self._alive.size == 0 or self._alive[0] != 0:
            return np.zeros((0, 3)), np.zeros(0)  # run 0 has ended and is no longer tracked
        n = int(np.asarray(est.count)[0])
        parts = np.asarray(est.particles[0])[:n]
        w = np.asarray(est.weights[0])[:n]
        step = max(1, len(parts) // k)
        sel = slice(0, step * k, step)
        ws = w[sel]
        total = ws.sum()
        return parts[sel, :3].copy(), (ws / total if total > 0 else np.full(len(ws), 1.0 / max(len(ws), 1)))

    # -- helpers -------------------------------------------------------------------------
    def _true_leader(
        self, log: "FlightLog", times: np.ndarray, truth_end: np.ndarray, t_end: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """True leader position/velocity at sensor instants, (R, K, 3) each."""
        if self.kinematic:
            pos = self.leader_start[:, None, :] + self.leader_velocity[:, None, :] * times[None, :, None]
            vel = np.broadcast_to(self.leader_velocity[:, None, :], pos.shape).copy()
            return pos, vel
        log_t = log.time[0] if log.time.shape[1] else np.zeros(0)
        pos = np.empty((self.n_runs, times.size, 3))
        vel = np.empty((self.n_runs, times.size, 3))
        for j, tj in enumerate(times):
            if abs(tj - t_end) < 1e-9 or log_t.size == 0:
                pos[:, j], vel[:, j] = truth_end[:, :3], truth_end[:, 3:6]
                continue
            row = int(np.argmin(np.abs(log_t - tj)))
            pos[:, j] = log.leader_p[:, row]
            vel[:, j] = log.leader_v[:, row]
        # rows of runs that already ended are NaN; their estimate no longer matters
        line_p = self.leader_start[:, None, :] + self.leader_velocity[:, None, :] * times[None, :, None]
        bad = ~np.isfinite(pos).all(axis=2) | ~np.isfinite(vel).all(axis=2)
        pos[bad] = line_p[bad]
        vel[bad] = np.broadcast_to(self.leader_velocity[:, None, :], pos.shape)[bad]
        return pos, vel


class ExactEstimator(SensorEstimator):
    """Both noise σ are 0 (the paper's ideal case, Figs 5 and 6): the one hypothesis is the truth."""

    kind = "exact"

    def hypotheses(self, t: float, *, runs: np.ndarray | None = None) -> Hypotheses:
        truth = self._truth if runs is None else self._truth[np.asarray(runs, dtype=np.int64)]
        n = truth.shape[0]
        return Hypotheses(
            positions=truth[:, None, :3].copy(), velocities=truth[:, None, 3:].copy(),
            weights=np.ones((n, 1)), valid=np.ones((n, 1), dtype=bool), n_l=np.ones(n, dtype=np.int64), ml=truth.copy(),
        )

    def particle_sample(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        return self._truth[:1, :3].copy(), np.ones(1)


class FilterEstimator(SensorEstimator):
    """The bootstrap particle filter fed with the noisy observations.

    Args:
        scenario, seeds: As `SensorEstimator`.
        parallel: Spread the filter's runs over numba threads.
    """

    kind = "filter"
    uses_observations = True

    def __init__(self, scenario: "Scenario", seeds: np.ndarray, *, parallel: bool = False) -> None:
        super().__init__(scenario, seeds)
        e = scenario.estimator
        self.filter = ParticleFilter(
            FilterParams(n_particles=e.particles, sigma_pos=e.noise, sigma_vel=e.noise_velocity),
            self.estimator_rng, parallel=bool(parallel),
        )

    def _particles(self) -> ParticleEstimator:
        return self.filter

    def _start(self, obs: np.ndarray, truth: np.ndarray) -> None:
        self.filter.initialise(obs)

    def _digest(self, obs: np.ndarray | None, t_last: float, t_end: float) -> None:
        if obs is not None:
            self.filter.update(obs, 1.0 / self.rate)
            self._t_est = t_last


class PaperEstimator(SensorEstimator):
    """The paper's evaluation model: a uniform set around the truth, shrunk once per period."""

    kind = "paper"

    def __init__(self, scenario: "Scenario", seeds: np.ndarray) -> None:
        super().__init__(scenario, seeds)
        e = scenario.estimator
        self.paper = PaperModel(
            PaperModelParams(n_particles=e.particles, sigma_pos=e.noise, sigma_vel=e.noise_velocity),
            self.estimator_rng,
        )

    def _particles(self) -> ParticleEstimator:
        return self.paper

    def _start(self, obs: np.ndarray, truth: np.ndarray) -> None:
        self.paper.initialise(truth)

    def _digest(self, obs: np.ndarray | None, t_last: float, t_end: float) -> None:
        # the paper's simulated sensor converges once per planning iteration
        self.paper.update(self._truth[self._alive], t_end - self._t_est)
        self._t_est = t_end


def make_estimator(scenario: "Scenario", seeds: np.ndarray, *, parallel: bool | str = "auto") -> SensorEstimator:
    """The scenario's estimator for R runs (threads only pay off for larger batches)."""
    e = scenario.estimator
    seeds = np.asarray(seeds)
    if e.noise == 0.0 and e.noise_velocity == 0.0:
        return ExactEstimator(scenario, seeds)
    if e.kind == "paper":
        return PaperEstimator(scenario, seeds)
    par = (len(seeds) >= 16) if parallel == "auto" else bool(parallel)
    return FilterEstimator(scenario, seeds, parallel=par)
