"""Tests of leader estimation: observations, particle filter, paper model, hypotheses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from numba import njit

from workbench.errors import ParameterError
from workbench.estimation import (
    FilterParams,
    HypothesisParams,
    PaperModel,
    PaperModelParams,
    ParticleFilter,
    SensorParams,
    constant_velocity_track,
    hypothesis_set,
    observation_times,
    observe,
    rng_states,
    select_hypotheses,
)
from workbench.estimation.particle_filter import fill_kernel_noise
from workbench.rng import STREAM_ESTIMATOR, STREAM_SENSOR, next_u64

SIGMA_POS = 0.5
SIGMA_VEL = 0.2
DT = 0.1
PERIOD_OBS = 10  # observations per 1 s re-plan period


def _scenario(n_runs: int, seconds: int, *, seed0: int = 0, sigma_pos: float = SIGMA_POS,
              sigma_vel: float = SIGMA_VEL) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """True track and observations of leaders with run-dependent start and velocity."""
    runs = np.arange(n_runs)
    l0 = np.stack([10.0 * np.cos(runs), 5.0 * np.sin(runs), 10.0 + 0.1 * runs], axis=1)
    v = np.stack([4.0 * np.cos(0.3 * runs), 4.0 * np.sin(0.3 * runs), 0.05 * runs], axis=1)
    t = np.arange(seconds * PERIOD_OBS + 1) * DT
    pos, vel = constant_velocity_track(l0, v, t)
    obs = observe(pos, vel, rng_states(range(seed0, seed0 + n_runs), STREAM_SENSOR),
                  sigma_pos=sigma_pos, sigma_vel=sigma_vel)
    return pos, vel, obs, t


def _run_filter(obs: np.ndarray, params: FilterParams, seeds: range | list[int], *, seconds: int,
                parallel: bool = False) -> ParticleFilter:
    pf = ParticleFilter(params, rng_states(seeds, STREAM_ESTIMATOR), parallel=parallel)
    pf.initialise(obs[:, 0])
    for j in range(seconds):
        pf.update(obs[:, 1 + PERIOD_OBS * j: 1 + PERIOD_OBS * (j + 1)], DT)
    return pf


def _exact_posterior(obs: np.ndarray, n_obs: int, params: FilterParams) -> tuple[np.ndarray, np.ndarray]:
    """Exact Gaussian posterior of (L now, V) per axis for the filter's own prior and model.

    Returns mean ``(R, 6)`` and per-axis std ``(R, 6)`` after observations 1..n_obs.
    """
    sp, sv = params.sigma_pos, params.sigma_vel
    p0 = np.diag([params.prior_pos_std() ** 2, params.prior_vel_std() ** 2])
    t = np.arange(1, n_obs + 1) * DT
    info = np.linalg.inv(p0) + np.array([[n_obs, t.sum()], [t.sum(), (t * t).sum()]]) / sp**2
    info[1, 1] += n_obs / sv**2
    cov = np.linalg.inv(info)
    big_t = n_obs * DT
    a = np.array([[1.0, big_t], [0.0, 1.0]])  # (L0, V) -> (L now, V)
    cov_now = a @ cov @ a.T
    mean = np.empty((obs.shape[0], 6))
    for ax in range(3):
        prior_mean = np.stack([obs[:, 0, ax], obs[:, 0, 3 + ax]], axis=1)  # (R, 2)
        y = obs[:, 1: n_obs + 1, ax]
        v = obs[:, 1: n_obs + 1, 3 + ax]
        rhs = prior_mean @ np.linalg.inv(p0).T
        rhs = rhs + np.stack([y.sum(1), (y * t).sum(1)], axis=1) / sp**2
        rhs[:, 1] += v.sum(1) / sv**2
        theta = rhs @ cov.T
        now = theta @ a.T
        mean[:, ax] = now[:, 0]
        mean[:, 3 + ax] = now[:, 1]
    std = np.array([math.sqrt(cov_now[0, 0])] * 3 + [math.sqrt(cov_now[1, 1])] * 3)
    return mean, np.broadcast_to(std, mean.shape)


# --- observations --------------------------------------------------------------------------
def test_observation_noise_has_the_stated_std() -> None:
    n_runs, k = 40, 2500
    pos = np.zeros((n_runs, k, 3)) + np.array([1.0, -2.0, 3.0])
    vel = np.zeros((n_runs, k, 3)) + np.array([4.0, 0.0, -1.0])
    obs = observe(pos, vel, rng_states(range(n_runs)), sigma_pos=0.7, sigma_vel=0.3)
    err = obs - np.concatenate([pos, vel], axis=2)
    # 100 000 samples per component: the sample std is within ~0.5 % (3 sigma ~ 0.7 %)
    std = err.reshape(-1, 6).std(axis=0)
    assert np.allclose(std[:3], 0.7, rtol=0.02)
    assert np.allclose(std[3:], 0.3, rtol=0.02)
    assert np.all(np.abs(err.reshape(-1, 6).mean(axis=0)) < 0.01)
    # independent components and runs
    corr = np.corrcoef(err.reshape(-1, 6).T)
    assert np.all(np.abs(corr - np.eye(6)) < 0.02)
    # zero noise: exact
    exact = observe(pos, vel, rng_states(range(n_runs)), sigma_pos=0.0, sigma_vel=0.0)
    assert np.array_equal(exact, np.concatenate([pos, vel], axis=2))


def test_observations_batch_equals_single_and_are_deterministic() -> None:
    pos, vel, obs, _ = _scenario(4, 2)
    again = observe(pos, vel, rng_states(range(4), STREAM_SENSOR), sigma_pos=SIGMA_POS, sigma_vel=SIGMA_VEL)
    assert np.array_equal(obs, again)
    for r in range(4):
        one = observe(pos[r: r + 1], vel[r: r + 1], rng_states([r], STREAM_SENSOR),
                      sigma_pos=SIGMA_POS, sigma_vel=SIGMA_VEL)
        assert np.array_equal(one[0], obs[r])


def test_track_and_times() -> None:
    t = observation_times(0.0, 1.0, 10.0)
    assert t.shape == (10,) and t[0] == pytest.approx(0.1) and t[-1] == pytest.approx(1.0)
    pos, vel = constant_velocity_track(np.array([[1.0, 2.0, 3.0]]), np.array([[4.0, 0.0, -1.0]]), t)
    assert np.allclose(pos[0, -1], [5.0, 2.0, 2.0]) and np.allclose(vel[0], [4.0, 0.0, -1.0])
    assert SensorParams().period == pytest.approx(0.1)


# --- the particle filter ---------------------------------------------------------------------
def test_filter_converges_to_the_true_state_and_the_exact_posterior() -> None:
    n_runs, seconds = 24, 20
    pos, vel, obs, _ = _scenario(n_runs, seconds, seed0=100)
    params = FilterParams(sigma_pos=SIGMA_POS, sigma_vel=SIGMA_VEL)
    pf = ParticleFilter(params, rng_states(range(100, 100 + n_runs), STREAM_ESTIMATOR))
    pf.initialise(obs[:, 0])
    truth0 = np.concatenate([pos[:, 0], vel[:, 0]], axis=1)
    err0 = np.abs(pf.estimate()[0] - truth0)
    errs = {}
    for j in range(seconds):
        pf.update(obs[:, 1 + PERIOD_OBS * j: 1 + PERIOD_OBS * (j + 1)], DT)
        k = PERIOD_OBS * (j + 1)
        truth = np.concatenate([pos[:, k], vel[:, k]], axis=1)
        mean, cov = pf.estimate()
        errs[j + 1] = (mean - truth, mean, cov, k)
    assert pf.time == pytest.approx(seconds)
    # error after 5 s is much smaller than after the first observation
    e5 = np.abs(errs[5][0])
    assert e5[:, :3].mean() < 0.35 * err0[:, :3].mean()
    assert e5[:, 3:].mean() < 0.35 * err0[:, 3:].mean()
    for sec in (5, 20):
        err, mean, cov, k = errs[sec]
        exact_mean, exact_std = _exact_posterior(obs, k, params)
        # the error is what the exact Bayesian posterior says it should be (RMS of
        # normalised errors ≈ 1; 144 values, so > 1.5 would be a real miscalibration)
        z = err / exact_std
        assert np.sqrt(np.mean(z**2)) < 1.5
        # and the filter's mean tracks the exact posterior mean to a fraction of its std
        assert np.sqrt(np.mean(((mean - exact_mean) / exact_std) ** 2)) < 0.5
        # the filter's spread matches the exact posterior spread
        ratio = np.sqrt(np.diagonal(cov, axis1=1, axis2=2)) / exact_std
        assert 0.6 < np.median(ratio) < 1.5
    # final errors: a small multiple of σ/√K
    err20 = errs[20][0]
    k = errs[20][3]
    assert np.sqrt(np.mean(err20[:, :3] ** 2)) < 4.0 * SIGMA_POS / math.sqrt(k) * 3.0
    assert np.sqrt(np.mean(err20[:, 3:] ** 2)) < 4.0 * SIGMA_VEL / math.sqrt(k)
    # the max-likelihood particle is close to the truth too
    ml = pf.max_likelihood()
    truth = np.concatenate([pos[:, k], vel[:, k]], axis=1)
    assert np.sqrt(np.mean((ml - truth)[:, :3] ** 2)) < 3.0 * exact_std[0, 0]


def test_no_run_drifts_away_from_the_exact_posterior() -> None:
    # static-parameter filters degenerate slowly; over 100 runs of 20 s the worst
    # component must stay within a few posterior std of the exact posterior mean
    n_runs, seconds = 100, 20
    _, _, obs, _ = _scenario(n_runs, seconds, seed0=1000, sigma_vel=0.3)
    params = FilterParams(sigma_pos=SIGMA_POS, sigma_vel=0.3)
    pf = _run_filter(obs, params, range(1000, 1000 + n_runs), seconds=seconds, parallel=True)
    mean, cov = pf.estimate()
    exact_mean, exact_std = _exact_posterior(obs, seconds * PERIOD_OBS, params)
    assert np.abs((mean - exact_mean) / exact_std).max() < 3.0
    ratio = np.sqrt(np.diagonal(cov, axis1=1, axis2=2)) / exact_std
    assert ratio.min() > 0.6 and ratio.max() < 1.5


def test_filter_survives_a_prior_much_broader_than_the_noise() -> None:
    # σ = 2 cm but a 2 m prior: one observation alone would leave ~1 particle;
    # tempering must keep the filter consistent
    n_runs, seconds = 6, 3
    sp, sv = 0.02, 0.01
    pos, vel, obs, _ = _scenario(n_runs, seconds, sigma_pos=sp, sigma_vel=sv)
    params = FilterParams(sigma_pos=sp, sigma_vel=sv, prior_pos_std_min=2.0, prior_vel_std_min=1.0)
    pf = _run_filter(obs, params, range(n_runs), seconds=seconds)
    k = seconds * PERIOD_OBS
    truth = np.concatenate([pos[:, k], vel[:, k]], axis=1)
    mean, _ = pf.estimate()
    _, exact_std = _exact_posterior(obs, k, params)
    assert np.sqrt(np.mean(((mean - truth) / exact_std) ** 2)) < 2.0
    assert np.all(pf.ess > 0.0)


def test_history_likelihood_matches_brute_force() -> None:
    pos, vel, obs, _ = _scenario(2, 2)
    params = FilterParams(n_particles=64)
    pf = _run_filter(obs, params, range(2), seconds=2)
    ll = pf.history_log_likelihood()
    parts = pf.particles  # (R, N, 6) at t = 2 s
    t_obs = np.arange(obs.shape[1]) * DT - pf.time  # relative to now
    pred = parts[:, :, None, :3] + parts[:, :, None, 3:] * t_obs[None, None, :, None]
    brute = -0.5 * (((obs[:, None, :, :3] - pred) ** 2).sum(axis=(2, 3)) / params.sigma_pos**2
                    + ((obs[:, None, :, 3:] - parts[:, :, None, 3:]) ** 2).sum(axis=(2, 3)) / params.sigma_vel**2)
    # equal up to a per-run constant
    diff = ll - brute
    assert np.allclose(diff - diff[:, :1], 0.0, atol=1e-6)


def test_filter_is_deterministic_and_batch_equals_single() -> None:
    n_runs, seconds = 3, 4
    _, _, obs, _ = _scenario(n_runs, seconds)
    params = FilterParams(n_particles=500, process_noise_vel=0.01)
    batch = _run_filter(obs, params, range(n_runs), seconds=seconds)
    again = _run_filter(obs, params, range(n_runs), seconds=seconds)
    assert np.array_equal(batch.particles, again.particles)
    assert np.array_equal(batch.log_weights, again.log_weights)
    assert np.array_equal(batch.rng, again.rng)
    hb = hypothesis_set(batch)
    for r in range(n_runs):
        one = _run_filter(obs[r: r + 1], params, [r], seconds=seconds)
        assert np.array_equal(one.particles[0], batch.particles[r])
        assert np.array_equal(one.log_weights[0], batch.log_weights[r])
        assert one.n_resamples[0] == batch.n_resamples[r]
        assert one.ess[0] == batch.ess[r]
        h1 = hypothesis_set(one)
        assert h1.n_l[0] == hb.n_l[r]
        assert np.array_equal(h1.positions[0], hb.positions[r])
        assert np.array_equal(h1.ml_position[0], hb.ml_position[r])
    other = _run_filter(obs, params, range(10, 10 + n_runs), seconds=seconds)
    assert not np.array_equal(other.particles, batch.particles)


def test_parallel_filter_equals_serial() -> None:
    _, _, obs, _ = _scenario(4, 2)
    params = FilterParams(n_particles=300)
    serial = _run_filter(obs, params, range(4), seconds=2)
    par = _run_filter(obs, params, range(4), seconds=2, parallel=True)
    assert np.array_equal(serial.particles, par.particles)
    assert np.array_equal(serial.log_weights, par.log_weights)


def test_update_with_many_small_calls_equals_one_call() -> None:
    # one kernel call for K observations equals K calls of one observation
    # (process noise is off: with it, noise is drawn once per call by design)
    _, _, obs, _ = _scenario(2, 1)
    params = FilterParams(n_particles=400)
    a = ParticleFilter(params, rng_states(range(2), STREAM_ESTIMATOR))
    b = ParticleFilter(params, rng_states(range(2), STREAM_ESTIMATOR))
    a.initialise(obs[:, 0])
    b.initialise(obs[:, 0])
    a.update(obs[:, 1:11], DT)
    for k in range(1, 11):
        b.update(obs[:, k: k + 1], DT)
    assert np.allclose(a.particles, b.particles, rtol=0, atol=1e-9)
    assert np.array_equal(a.n_resamples, b.n_resamples)


# --- hypotheses ---------------------------------------------------------------------------
def test_filter_n_l_shrinks_over_time() -> None:
    n_runs, seconds = 8, 16
    _, _, obs, _ = _scenario(n_runs, seconds, seed0=7)
    pf = ParticleFilter(FilterParams(sigma_pos=SIGMA_POS, sigma_vel=SIGMA_VEL),
                        rng_states(range(7, 7 + n_runs), STREAM_ESTIMATOR))
    pf.initialise(obs[:, 0])
    n_l = [hypothesis_set(pf).n_l.mean()]
    for j in range(seconds):
        pf.update(obs[:, 1 + PERIOD_OBS * j: 1 + PERIOD_OBS * (j + 1)], DT)
        h = hypothesis_set(pf)
        n_l.append(h.n_l.mean())
        assert np.all(h.n_l >= 1) and np.all(h.n_l <= 50)
        assert np.allclose(h.weights.sum(axis=1), 1.0)
        assert np.array_equal(h.valid, np.arange(50)[None, :] < h.n_l[:, None])
    assert n_l[0] == 50  # the broad prior needs the whole cap
    assert n_l[2] > n_l[8] > n_l[16]
    assert n_l[16] <= 10


@pytest.mark.parametrize("decay", [0.0, 0.5])
def test_paper_model_shrinks_as_specified(decay: float) -> None:
    n_runs, iters = 30, 14
    params = PaperModelParams(sigma_pos=SIGMA_POS, sigma_vel=SIGMA_VEL, n_particles=200, error_decay=decay)
    pos, vel, _, _ = _scenario(n_runs, iters)
    truth = lambda s: np.concatenate([pos[:, PERIOD_OBS * s], vel[:, PERIOD_OBS * s]], axis=1)  # noqa: E731
    pm = PaperModel(params, rng_states(range(n_runs), STREAM_ESTIMATOR))
    pm.initialise(truth(0))
    scale = np.array([SIGMA_POS] * 3 + [SIGMA_VEL] * 3)
    half = params.box_scale * scale
    p0 = pm.particles
    assert np.all(np.abs(p0 - truth(0)[:, None, :]) <= half + 1e-12)  # the uniform box
    # a uniform box of half-width √3 σ has std σ
    assert np.allclose((p0 - truth(0)[:, None, :]).reshape(-1, 6).std(axis=0) / scale, 1.0, atol=0.05)

    def spread(model: PaperModel, s: int) -> np.ndarray:
        d = np.linalg.norm((model.particles - truth(s)[:, None, :]) / scale, axis=2)
        return np.where(model.valid, d, np.nan)

    d0 = spread(pm, 0)
    median0 = np.nanmedian(d0)
    first_offsets = pm.offsets.copy()
    counts = [params.n_particles]
    rms = [np.sqrt(np.nanmean(d0**2))]
    n_l = [hypothesis_set(pm).n_l.mean()]
    for s in range(1, iters + 1):
        pm.update(truth(s), 1.0)
        expected = max(params.min_particles, math.floor(params.keep_fraction * counts[-1]))
        assert np.all(pm.count == expected)
        counts.append(expected)
        d = spread(pm, s)
        rms.append(np.sqrt(np.nanmean(d**2)))
        # always contains a point near the truth: closer than a typical initial particle
        assert np.all(np.nanmin(d, axis=1) < median0)
        n_l.append(hypothesis_set(pm).n_l.mean())
        # surviving errors are the initial ones, scaled by (k + 1)^-decay
        assert pm.error_scale == pytest.approx((s + 1) ** -decay)
        survivors = pm.offsets[:, : pm.count[0]] / pm.error_scale
        gap = np.abs(survivors[:, :, None, :] - first_offsets[:, None, :, :]).max(axis=3).min(axis=2)
        assert np.all(gap < 1e-9)
        w = pm.weights
        assert np.allclose(w.sum(axis=1), 1.0) and np.all(w[~pm.valid] == 0.0)
    # the spread around the truth decreases at every iteration while the set has a
    # few particles left (run average), and ends well inside the initial spread
    assert all(b < a for a, b in zip(rms[:10], rms[1:11]))
    assert rms[-1] < 0.7 * rms[0]
    assert n_l[0] == 50 and n_l[-1] < 5 and all(b <= a for a, b in zip(n_l, n_l[1:]))
    # the ML particle is the highest-weight one and is near the truth
    ml = pm.max_likelihood()
    ml_err = np.linalg.norm((ml - truth(iters)) / scale, axis=1)
    assert np.all(ml_err < median0 * pm.error_scale)
    assert np.allclose(pm.estimate()[0], ml)  # one particle left


def test_paper_model_deterministic_batch_equals_single_and_exact_without_noise() -> None:
    params = PaperModelParams(n_particles=50)
    truth = np.array([[0.0, 0.0, 10.0, 4.0, 0.0, 0.0], [5.0, 1.0, 9.0, 0.0, 3.0, 0.1]])
    a = PaperModel(params, rng_states(range(2), STREAM_ESTIMATOR))
    b = PaperModel(params, rng_states(range(2), STREAM_ESTIMATOR))
    for m in (a, b):
        m.initialise(truth)
        m.update(truth, 0.0)
        m.update(truth, 0.0)
    assert np.array_equal(a.particles, b.particles) and np.array_equal(a.weights, b.weights)
    for r in range(2):
        one = PaperModel(params, rng_states([r], STREAM_ESTIMATOR))
        one.initialise(truth[r: r + 1])
        one.update(truth[r: r + 1], 0.0)
        one.update(truth[r: r + 1], 0.0)
        assert np.array_equal(one.particles[0], a.particles[r])
    exact = PaperModel(PaperModelParams(n_particles=20, sigma_pos=0.0, sigma_vel=0.0),
                       rng_states([0], STREAM_ESTIMATOR))
    exact.initialise(truth[:1])
    assert np.array_equal(exact.particles[0], np.repeat(truth[:1], 20, axis=0))
    assert np.array_equal(exact.max_likelihood(), truth[:1])


def test_select_hypotheses_share_cap_and_merging() -> None:
    rng = np.random.default_rng(0)
    parts = rng.normal(size=(1, 10, 6))
    w = np.array([[0.5, 0.2, 0.1, 0.05, 0.05, 0.04, 0.03, 0.02, 0.005, 0.005]])
    h = select_hypotheses(parts, w, share=0.8, n_l_max=6, resolution=0.0)
    assert h.n_l[0] == 3  # 0.5 + 0.2 + 0.1 = 0.8
    assert np.allclose(h.weights[0, :3], np.array([0.5, 0.2, 0.1]) / 0.8)
    assert np.array_equal(h.positions[0, :3], parts[0, :3, :3])
    assert np.all(h.weights[0, 3:] == 0.0) and not h.valid[0, 3:].any()
    assert np.array_equal(h.positions[0, 3], parts[0, 0, :3])  # unused slots repeat the best
    assert np.array_equal(h.ml_position[0], parts[0, 0, :3])
    capped = select_hypotheses(parts, w, share=0.999, n_l_max=4, resolution=0.0)
    assert capped.n_l[0] == 4
    # shuffled input gives the same ranking
    perm = rng.permutation(10)
    hs = select_hypotheses(parts[:, perm], w[:, perm], share=0.8, n_l_max=6, resolution=0.0)
    assert np.array_equal(hs.positions[0, :3], h.positions[0, :3])
    # equal weights: merging at a coarse resolution gives one hypothesis, their mean
    tight = np.zeros((1, 100, 6)) + rng.normal(scale=0.01, size=(1, 100, 6))
    even = np.full((1, 100), 0.01)
    merged = select_hypotheses(tight, even, share=0.9, n_l_max=50, resolution=0.3, horizon=2.0)
    assert merged.n_l[0] == 1
    assert np.allclose(merged.positions[0, 0], tight[0, :, :3].mean(axis=0))
    assert np.allclose(merged.velocities[0, 0], tight[0, :, 3:].mean(axis=0))
    assert select_hypotheses(tight, even, share=0.9, n_l_max=50, resolution=0.0).n_l[0] == 50
    # two well separated clusters of 70 % and 30 % weight
    two = tight.copy()
    two[0, 70:, 0] += 5.0
    h2 = select_hypotheses(two, even, share=0.9, n_l_max=50, resolution=0.3)
    assert h2.n_l[0] == 2 and np.allclose(h2.weights[0, :2], [0.7, 0.3])
    assert h2.positions[0, 1, 0] == pytest.approx(5.0 + tight[0, 70:, 0].mean())


@pytest.mark.parametrize("resolution", [0.0, 0.3])
def test_parallel_hypothesis_set_equals_serial_and_run_by_run(resolution: float) -> None:
    # runs of different spread and particle count, so the threads' blocks differ in cost
    rng = np.random.default_rng(7)
    r, n = 37, 400
    scale = rng.uniform(0.05, 3.0, size=(r, 1, 1))
    parts = rng.normal(size=(r, n, 6)) * scale
    w = rng.uniform(0.0, 1.0, size=(r, n)) ** 4
    count = rng.integers(1, n + 1, size=r)
    kw: dict[str, Any] = dict(share=0.9, n_l_max=50, resolution=resolution, horizon=2.0)
    serial = select_hypotheses(parts, w, count, parallel=False, **kw)
    par = select_hypotheses(parts, w, count, parallel=True, **kw)
    for name in ("positions", "velocities", "weights", "valid", "n_l", "ml_position", "ml_velocity"):
        assert np.array_equal(getattr(serial, name), getattr(par, name)), name
    assert len(set(serial.n_l.tolist())) > 3  # the runs really differ
    for i in (0, 18, 36):
        one = select_hypotheses(parts[i: i + 1], w[i: i + 1], count[i: i + 1], parallel=False, **kw)
        assert np.array_equal(one.positions[0], par.positions[i])
        assert np.array_equal(one.weights[0], par.weights[i])
    with pytest.raises(ParameterError, match="parallel"):
        select_hypotheses(parts, w, count, parallel="yes", **kw)


# --- random numbers -------------------------------------------------------------------------
@njit(cache=True)
def _advance(state: np.ndarray, n: int) -> None:
    for _ in range(n):
        next_u64(state, 0)


def test_bulk_kernel_noise_is_the_rng_stream() -> None:
    a = np.array([12345], dtype=np.uint64)
    b = a.copy()
    z = np.empty(100_002)
    fill_kernel_noise(a, 0, z)
    _advance(b, 25_001)  # four values per draw, the last draw partly used
    assert a[0] == b[0]
    # zero mean, unit variance, triangular: support ±√6, kurtosis 2.4
    assert abs(z.mean()) < 0.015 and abs(z.std() - 1.0) < 0.01
    assert np.abs(z).max() <= math.sqrt(6.0) + 1e-12
    assert abs(np.mean(z**4) - 2.4) < 0.05


# --- parameters ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "factory, field, value",
    [
        (FilterParams, "n_particles", 1),
        (FilterParams, "n_particles", 2.5),
        (FilterParams, "sigma_pos", -0.1),
        (FilterParams, "sigma_vel", float("nan")),
        (FilterParams, "prior_scale", 0.0),
        (FilterParams, "process_noise_vel", -1.0),
        (FilterParams, "ess_threshold", 1.5),
        (FilterParams, "collapse_threshold", 0.9),
        (FilterParams, "jitter_bandwidth", 1.0),
        (PaperModelParams, "n_particles", 0),
        (PaperModelParams, "keep_fraction", 0.0),
        (PaperModelParams, "keep_fraction", 1.2),
        (PaperModelParams, "box_scale", -1.0),
        (PaperModelParams, "sigma_pos", float("inf")),
        (PaperModelParams, "min_particles", 0),
        (HypothesisParams, "share", 0.0),
        (HypothesisParams, "n_l_max", 0),
        (HypothesisParams, "resolution", -0.1),
        (SensorParams, "rate", 0.0),
        (SensorParams, "sigma_pos", -1.0),
    ],
)
def test_bad_parameters_raise_parameter_error_naming_the_field(factory: type, field: str, value: object) -> None:
    with pytest.raises(ParameterError) as info:
        factory(**{field: value})
    assert info.value.name == field
    assert field in str(info.value)


def test_bad_inputs_raise_parameter_error() -> None:
    pf = ParticleFilter(FilterParams(n_particles=10), rng_states(range(2)))
    with pytest.raises(ParameterError):
        pf.update(np.zeros((2, 1, 6)), DT)  # not initialised
    with pytest.raises(ParameterError) as info:
        pf.initialise(np.zeros((3, 6)))
    assert info.value.name == "first_obs"
    pf.initialise(np.zeros((2, 6)))
    with pytest.raises(ParameterError) as info:
        pf.update(np.zeros((2, 1, 6)), 0.0)
    assert info.value.name == "dt"
    with pytest.raises(ParameterError) as info:
        observe(np.zeros((2, 3, 3)), np.zeros((2, 3, 3)), np.zeros(2, dtype=np.int64), sigma_pos=1.0, sigma_vel=1.0)
    assert info.value.name == "rng"
