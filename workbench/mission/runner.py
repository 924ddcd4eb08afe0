"""The closed-loop docking mission (SPEC §7): estimate → plan → select → fly, batched.

`run_missions` simulates R seeded runs of one scenario together: the flight kernel
advances every run through one re-planning period at a time, and between periods the
estimator and the selector work on all runs at once.  A run gives the same numbers
alone or inside a batch: every source of randomness is a per-run stream derived from
its seed (`workbench.rng`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from workbench import GRAVITY
from workbench.dynamics.vehicle import VehicleParams
from workbench.estimation.adapter import Estimator, make_estimator
from workbench.mission.flight import (
    STATUS_ACTIVE,
    STATUS_DIVERGED,
    STATUS_DOCKED,
    STATUS_NONFINITE,
    STATUS_STOPPED,
    FlightBatch,
    FlightLog,
)
from workbench.mission.metrics import run_metrics, summarise
from workbench.planning import FollowerLimits
from workbench.scenario import Scenario
from workbench.selection import (
    MODE_KEPT,
    PlannerSettings,
    ReplanRecord,
    SelectionSettings,
    select_paths,
)

END_NAMES = {
    STATUS_ACTIVE: "flying",
    STATUS_DOCKED: "docked",
    STATUS_DIVERGED: "diverged",
    STATUS_NONFINITE: "diverged",
    STATUS_STOPPED: "time limit",
}


def follower_vehicle(scenario: Scenario) -> VehicleParams:
    """The follower's `VehicleParams` from a scenario."""
    f = scenario.follower
    return VehicleParams(
        mass=f.mass, inertia=(f.inertia,) * 3, drag_coefficient=f.k_d, thrust_to_weight=f.thrust_to_weight,
        max_tilt=math.radians(f.max_tilt_deg), max_speed=f.max_speed, motor_tau=f.motor_tau,
        bias_tau=f.bias_tau,
    )


def leader_vehicle(scenario: Scenario) -> VehicleParams:
    """The leader's `VehicleParams` (it feeds its own drag forward to hold its line; no observer)."""
    l = scenario.leader
    return VehicleParams(mass=l.mass, drag_coefficient=l.k_d, drag_compensation=True, bias_tau=0.0)


def follower_limits(scenario: Scenario) -> FollowerLimits:
    """Planner feasibility limits matching the follower vehicle."""
    f = scenario.follower
    tilt = math.radians(f.max_tilt_deg)
    t_max = f.thrust_to_weight * GRAVITY
    return FollowerLimits(
        max_speed=f.max_speed,
        # the largest acceleration the vehicle can hold in any direction within its tilt
        max_accel=min(GRAVITY * math.tan(tilt) / math.cos(tilt) + t_max - GRAVITY, t_max + GRAVITY),
        max_tilt=tilt,
        max_thrust_accel=t_max,
    )


def planner_settings(scenario: Scenario) -> PlannerSettings:
    p = scenario.planner
    return PlannerSettings(
        w1=p.w1, w2=p.w2, r_s=p.r_s, q=p.q, docking_offset=p.docking_offset, inside=p.inside,
        limits=follower_limits(scenario),
    )


def selection_settings(scenario: Scenario) -> SelectionSettings:
    p, e, m = scenario.planner, scenario.estimator, scenario.mission
    return SelectionSettings(
        strategy=m.strategy, c=p.c, n_min=e.n_min, d_thresh=e.d_thresh, drop_infeasible=p.drop_infeasible,
        jump_weight=p.jump_weight, commit_replan=m.commit_replan,
    )


@dataclass(eq=False)
class MissionBatch:
    """The result of R missions of one scenario.

    Attributes:
        scenario: The scenario flown.
        seeds: Seed of each run, (R,).
        log: Flight log (control rate), see `FlightLog`; rows after a run ended are NaN.
        records: One `ReplanRecord` per re-plan instant (batched over runs).
        status: How each run ended (``STATUS_*`` of `workbench.mission.flight`), (R,).
        dock_time: s, NaN where not docked, (R,).
        min_distance: Closest approach to the docking point, m, (R,).
        contact_speed: Relative speed at contact, m/s, NaN where not docked, (R,).
        commit_time: When greedy committed, s, NaN if never, (R,).
        path_times: Per run, when each flown path took effect, s.
        paths: Per run, the flown paths, (P, PATH_SIZE).
        particles: Per re-plan, a subsample of particles and weights of run 0 (UI).
        metrics: Per run, the SPEC §7 metrics.
    """

    scenario: Scenario
    seeds: np.ndarray
    log: FlightLog
    records: list[ReplanRecord]
    status: np.ndarray
    dock_time: np.ndarray
    min_distance: np.ndarray
    contact_speed: np.ndarray
    commit_time: np.ndarray
    path_times: list[np.ndarray]
    paths: list[np.ndarray]
    particles: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    metrics: list[dict] = field(default_factory=list)

    @property
    def n_runs(self) -> int:
        return int(self.seeds.shape[0])

    def summary(self) -> dict:
        return summarise(self.metrics)

    def to_json(self) -> dict:
        """``{"missions": [...], "summary": {...}}`` as `workbench run --json` prints."""
        missions = [dict(seed=int(s), **m) for s, m in zip(self.seeds, self.metrics)]
        return {"missions": missions, "summary": self.summary()}


ProgressFn = Callable[[float], None]


def run_missions(
    scenario: Scenario,
    seeds: Sequence[int] | np.ndarray | None = None,
    *,
    record_particles: int = 0,
    progress: ProgressFn | None = None,
    parallel: bool | str = "auto",
) -> MissionBatch:
    """Simulate missions of ``scenario``, one per seed, batched.

    Args:
        scenario: What to fly.
        seeds: One seed per run (default: the scenario's seed alone).
        record_particles: Keep this many particles of run 0 per re-plan (for the UI).
        progress: Called with the simulated time fraction after each period.
        parallel: Spread runs over cores (results are identical either way).
    """
    seeds = np.atleast_1d(np.asarray([scenario.mission.seed] if seeds is None else seeds, dtype=np.int64))
    r_runs = int(seeds.shape[0])
    m = scenario.mission
    lead, fol = scenario.leader, scenario.follower
    control_every = int(round(m.physics_rate / m.control_rate))
    period_steps = int(round(m.replan_period * m.physics_rate))
    total_steps = int(math.ceil(m.time_limit * m.physics_rate - 1e-9))
    dt = 1.0 / m.physics_rate
    flight = FlightBatch(
        np.array(fol.start), np.array(lead.start), np.array(lead.velocity), n_runs=r_runs,
        follower_velocity=np.array(fol.velocity), follower=follower_vehicle(scenario), leader=leader_vehicle(scenario),
        docking_offset=np.array(scenario.planner.docking_offset), physics_dt=dt, control_every=control_every,
        leader_mode=lead.model, r_dock=m.r_dock, capacity_steps=min(total_steps, 30_000) + period_steps,
        parallel=parallel,
    )
    estimator: Estimator = make_estimator(scenario, seeds, parallel=parallel)
    planner = planner_settings(scenario)
    selection = selection_settings(scenario)

    committed = np.zeros(r_runs, dtype=bool)
    commit_time = np.full(r_runs, np.nan)
    path_times: list[list[float]] = [[] for _ in range(r_runs)]
    paths: list[list[np.ndarray]] = [[] for _ in range(r_runs)]
    records: list[ReplanRecord] = []
    particles: list[tuple[np.ndarray, np.ndarray]] = []
    approach: np.ndarray | str | None = None

    step = 0
    first = True
    while step < total_steps and flight.active.any():
        t = step * dt
        leader_now = flight.leader_state[:, :6].copy()
        if first:
            estimator.initialise(t, leader_now)
        hyp = estimator.hypotheses(t)
        if first:
            approach = _approach_per_run(scenario, flight.follower_state[:, :3], hyp.ml)
        active = flight.active.copy()
        assert approach is not None  # set at the first re-plan
        new_paths, committed_now, record = select_paths(
            t, flight.follower_state[:, :3].copy(), flight.follower_state[:, 3:6].copy(),
            hyp.positions, hyp.velocities, hyp.weights, hyp.valid, hyp.n_l, hyp.ml,
            approach=approach, committed=committed, active=active, first=first,
            planner=planner, selection=selection, noisy_sample=estimator.first_observation,
        )
        newly = committed_now & ~committed
        commit_time[newly] = t
        committed = committed_now
        records.append(record)
        if record_particles:
            particles.append(estimator.particle_sample(record_particles))
        fresh = active & ~np.isnan(new_paths[:, 0])
        if fresh.any():
            flight.set_follower_paths(new_paths[fresh], runs=np.flatnonzero(fresh))
            for r in np.flatnonzero(fresh).tolist():
                path_times[r].append(t)
                paths[r].append(new_paths[r].copy())
        n = min(period_steps, total_steps - step)
        seg = flight.advance(n)
        step += n
        estimator.retire(flight.active)
        estimator.observe_segment(seg, t_end=step * dt, final_leader=flight.leader_state)
        first = False
        if progress is not None:
            progress(min(step / total_steps, 1.0))
    flight.stop(np.flatnonzero(flight.active))

    log = flight.log  # the batch is discarded here, so its buffer needs no copy
    contact = np.linalg.norm(flight.dock_relvel, axis=1)
    batch = MissionBatch(
        scenario=scenario, seeds=seeds, log=log, records=records, status=flight.status.copy(),
        dock_time=flight.dock_time.copy(), min_distance=flight.min_distance.copy(), contact_speed=contact,
        commit_time=commit_time, path_times=[np.array(p) for p in path_times],
        paths=[np.array(p).reshape(-1, new_paths.shape[1]) for p in paths], particles=particles,
    )
    valid = log.valid
    for r in range(r_runs):
        rows = valid[r]
        n_new = sum(1 for rec in records if rec.mode[r] not in (MODE_KEPT,) and rec.selected[r] >= 0)
        batch.metrics.append(
            run_metrics(
                time=log.time[r, rows], follower_v=log.follower_v[r, rows], follower_a=log.follower_a[r, rows],
                tilt=log.tilt[r, rows], path_times=batch.path_times[r], paths=batch.paths[r],
                docked=bool(flight.status[r] == STATUS_DOCKED), dock_time=float(flight.dock_time[r]),
                min_distance=float(flight.min_distance[r]), contact_speed=float(contact[r]),
                replans=n_new, commit_time=float(commit_time[r]), status=END_NAMES[int(flight.status[r])],
            )
        )
    return batch


def _approach_per_run(scenario: Scenario, follower: np.ndarray, ml: np.ndarray) -> np.ndarray | str:
    """The approach direction d̂ per run, held for the whole mission (SPEC §2)."""
    a = scenario.planner.approach
    if a == "behind":
        return "behind"
    r = follower.shape[0]
    if a == "los":
        d = ml[:, :3] + np.asarray(scenario.planner.docking_offset) - follower
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        # a follower already at the docking point needs no direction; any unit vector does
        fallback = np.tile([1.0, 0.0, 0.0], (r, 1))
        return np.where(norm > 1e-9, d / np.maximum(norm, 1e-300), fallback)
    v = np.asarray(a, dtype=np.float64)
    return np.tile(v / np.linalg.norm(v), (r, 1))
