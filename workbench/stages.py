"""The mission loop's stage contracts: estimator, planner, selector and flight backend.

`workbench.mission.run_missions` is a loop over re-plan instants that calls four
stages, each behind a small `typing.Protocol` defined here, so that any one of them
can be replaced by a user's own object (a new selection strategy, another estimator,
an independent simulator) without touching the loop:

* `Estimator` — digests the leader observations and hands out the hypothesis set 𝕃;
* `Planner` — plans one path per (run, hypothesis) pair from a start state;
* `Selector` — chooses, per run, the path to fly until the next re-plan;
* `FlightBackend` — flies the follower (and the leader) along the chosen paths.

Every array has a leading run axis ``R`` (and a hypothesis axis ``n`` where noted);
units are SI.  The default stages are built from the scenario by
`workbench.mission.runner.default_stages`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from workbench.estimation.adapter import Hypotheses
    from workbench.mission.flight import FlightLog
    from workbench.selection.greedy import ReplanRecord


@dataclass(frozen=True, eq=False)
class StartState:
    """Where each run's new plan starts: the follower's state, or its reference's.

    Attributes:
        position: m, (R, 3).
        velocity: m/s, (R, 3).
        acceleration: m/s², (R, 3).
        measured: True where the start is the measured follower state (first plan, or a
            reset because the tracking error exceeded ``planner.reset_error``), False
            where it is the reference in force at the re-plan instant, (R,).
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    measured: np.ndarray


@dataclass(frozen=True, eq=False)
class SelectionInput:
    """Everything a selector may use at one re-plan instant.

    Attributes:
        t: Re-plan time, s.
        start: Start state of the new plans.
        hypotheses: The set 𝕃 at ``t`` (positions, velocities, weights, valid, n_l, ml);
            read-only (the estimator may hand the same arrays to several instants).
        approach: Approach direction per run, (R, 3), or ``"behind"``.
        committed: Runs that committed already (greedy), (R,).
        replan: Runs that re-plan now; the others keep their path, (R,).
        first: This is the mission's first plan.
        noisy_sample: One noisy leader sample per run [position, velocity], (R, 6).
        warm_start: The plan in force's remaining ``(t_i − τ, t_f − τ)``, s, (R, 2);
            NaN where there is none.
        phase2_only: Runs whose new plans fly the final phase alone (inside ``R_s``, or
            the plan in force is in its final phase), (R,).
        follower_position: The measured follower position (for distances), m, (R, 3).
        follower_velocity: The measured follower velocity, m/s, (R, 3).
        candidate_runs: The record needs the candidate paths of this many leading rows
            only (the mission keeps no more); ``None``: of every row.
    """

    t: float
    start: StartState
    hypotheses: "Hypotheses"
    approach: np.ndarray | str
    committed: np.ndarray
    replan: np.ndarray
    first: bool
    noisy_sample: np.ndarray | None
    warm_start: np.ndarray
    phase2_only: np.ndarray
    follower_position: np.ndarray
    follower_velocity: np.ndarray
    candidate_runs: int | None = None


@dataclass(frozen=True, eq=False)
class Selection:
    """A selector's answer.

    Attributes:
        paths: New packed paths, (R, PATH_SIZE); NaN rows where a run keeps its path.
        committed: Updated commit flags, (R,).
        record: What was considered and why (see `workbench.selection.ReplanRecord`).
    """

    paths: np.ndarray
    committed: np.ndarray
    record: "ReplanRecord"


@runtime_checkable
class PlanBatch(Protocol):
    """What every planner returns for N (run, hypothesis) pairs (times relative to ``t0``)."""

    @property
    def t0(self) -> float: ...
    @property
    def packed(self) -> np.ndarray | None: ...
    @property
    def t_i(self) -> np.ndarray: ...
    @property
    def t_f(self) -> np.ndarray: ...
    @property
    def cost(self) -> np.ndarray: ...
    @property
    def snap_l2(self) -> np.ndarray: ...
    @property
    def start_speed_jump(self) -> np.ndarray: ...
    @property
    def valid(self) -> np.ndarray: ...
    @property
    def feasible(self) -> np.ndarray: ...

    @property
    def feasibility(self) -> np.ndarray: ...

    def take(self, index: np.ndarray | int, *, paths: bool = True, missing: bool = False) -> "PlanBatch":
        """The rows at ``index`` (a copy): without the paths when ``paths`` is False; with
        ``missing``, an index below 0 reads as an invalid row with NaN figures."""
        ...


@runtime_checkable
class Planner(Protocol):
    """Plans one path per row: start state, leader hypothesis and approach direction."""

    order: int

    def plan(
        self,
        start_position: np.ndarray,
        start_velocity: np.ndarray,
        start_acceleration: np.ndarray,
        leaders: np.ndarray,
        leader_velocities: np.ndarray,
        *,
        approach: np.ndarray | str,
        t0: float,
        warm_start: np.ndarray | None = None,
        phase2_only: np.ndarray | None = None,
    ) -> PlanBatch:
        """Plan N paths (all arrays (N, 3); ``warm_start`` (N, 2), ``phase2_only`` (N,))."""
        ...


@runtime_checkable
class Selector(Protocol):
    """Chooses each run's path among the planner's candidates."""

    def select(self, inp: SelectionInput, planner: Planner) -> Selection:
        """Plan (through ``planner``) and choose; runs with ``inp.replan`` False keep their path.

        A run's choice depends on its own rows alone: the mission hands a selector only
        the runs that re-plan at ``inp.t`` (their rows, in run order), and keeps the record
        of those runs (`workbench.selection.ReplanRecord.runs`).
        """
        ...


@runtime_checkable
class Estimator(Protocol):
    """Sensor plus estimator for R runs."""

    first_observation: np.ndarray | None

    def initialise(self, t: float, truth: np.ndarray) -> None:
        """Start at time ``t`` (s) from the true leader state (R, 6), through the sensor."""
        ...

    def observe_segment(self, log: "FlightLog", *, t_end: float, final_leader: np.ndarray) -> None:
        """Digest the sensor readings of a flown segment, up to ``t_end`` (s)."""
        ...

    def retire(self, active: np.ndarray) -> None:
        """Stop estimating for runs that ended (``active`` (R,) False)."""
        ...

    def hypotheses(self, t: float, *, runs: np.ndarray | None = None) -> "Hypotheses":
        """The hypothesis set 𝕃 propagated to time ``t`` (s): of every run, or of the runs
        ``runs`` alone (ascending indices), in that order (the mission asks for the runs
        that re-plan).  ``runs`` is optional for an estimator of your own: without it the
        mission takes those runs' rows of the whole set."""
        ...

    def particle_sample(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``k`` particles of run 0 (positions (k, 3) m, weights (k,)) for display."""
        ...


@runtime_checkable
class FlightBackend(Protocol):
    """Flies R runs in lock-step, one segment at a time (see `workbench.mission.flight.FlightBatch`)."""

    n_runs: int
    step: int
    dt: float
    paths: np.ndarray
    status: np.ndarray

    @property
    def time(self) -> float: ...
    @property
    def active(self) -> np.ndarray: ...
    @property
    def follower_state(self) -> np.ndarray: ...
    @property
    def leader_state(self) -> np.ndarray: ...
    @property
    def dock_time(self) -> np.ndarray: ...
    @property
    def dock_relvel(self) -> np.ndarray: ...
    @property
    def min_distance(self) -> np.ndarray: ...
    @property
    def jerk_rms(self) -> np.ndarray: ...
    @property
    def log(self) -> "FlightLog": ...

    def set_follower_paths(self, paths: np.ndarray, *, runs: np.ndarray | None = None) -> None:
        """Swap in new packed follower paths (all runs, or ``runs``)."""
        ...

    def advance(self, n_steps: int) -> "FlightLog":
        """Fly ``n_steps`` physics steps; returns the log rows written."""
        ...

    def stop(self, runs: np.ndarray) -> None:
        """End still-active runs (time limit)."""
        ...
