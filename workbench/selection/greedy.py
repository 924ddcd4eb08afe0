"""Greedy path selection (Algorithm 1 with its loop test corrected) and the baselines.

At each re-plan instant, for every run of a batch:

* ``greedy``: while ``n_L > n_min`` and ``|F − L*| > d_thresh``, plan to every
  hypothesis in 𝕃 and fly the one of least ``COST = ‖snap‖₂ + c·t_f`` (plus an
  optional penalty on the velocity jump at re-plan); after that, *commit*: plan to
  the maximum-likelihood hypothesis L* (re-planned each period unless switched off).
* ``naive``: always plan to L*.
* ``no-replan``: one plan at ``t = 0`` to one noisy sample, never refined.

Candidates that break a follower limit are dropped when asked, unless every
candidate of a run does (then the least costly is still flown, and the record says
so), because a follower with no plan at all is worse than one with an aggressive plan.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from workbench.errors import ParameterError
from workbench.planning import PATH_SIZE, STATUS_INVALID, FollowerLimits, InterceptionPlan, plan_interception

MODE_NONE = 0
MODE_GREEDY = 1
MODE_COMMITTED = 2
MODE_NAIVE = 3
MODE_KEPT = 4
MODE_NAMES = ("none", "greedy", "committed", "naive", "kept")


@dataclass(frozen=True)
class PlannerSettings:
    """Planner parameters shared by every candidate (SPEC §2).

    Args:
        w1, w2: Phase time weights (> 0).
        r_s: Safety radius, m.
        q: Phase-1 position weight, 1/s².
        docking_offset: Docking point relative to the leader, m, (3,).
        inside: ``"direct"`` or ``"exact"`` planning inside R_s.
        limits: Follower limits for the feasibility outcomes.
    """

    w1: float
    w2: float
    r_s: float
    q: float = 1.0
    docking_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inside: str = "direct"
    limits: FollowerLimits = FollowerLimits()


@dataclass(frozen=True)
class SelectionSettings:
    """How a path is chosen among candidates (SPEC §4).

    Args:
        strategy: ``"greedy"``, ``"naive"`` or ``"no-replan"``.
        c: Weight of ``t_f`` in the cost, 1/s (times m/s^3.5 for the snap term).
        n_min: Commit when n_L falls to this.
        d_thresh: Commit when the follower is this close to L*'s docking point, m.
        drop_infeasible: Drop candidates that break a follower limit.
        jump_weight: Cost per m/s of velocity jump at the re-plan instant.
        commit_replan: After commit, re-plan to the current L* every period.
    """

    strategy: str = "greedy"
    c: float = 1.0
    n_min: int = 5
    d_thresh: float = 2.0
    drop_infeasible: bool = True
    jump_weight: float = 0.0
    commit_replan: bool = True

    def __post_init__(self) -> None:
        if self.strategy not in ("greedy", "naive", "no-replan"):
            raise ParameterError("strategy", self.strategy, "'greedy', 'naive' or 'no-replan'")


@dataclass(frozen=True, eq=False)
class ReplanRecord:
    """One re-plan instant of a batch of R runs with up to n candidates each.

    Attributes:
        t: Re-plan time, s.
        leaders, leader_velocities: Candidate hypotheses, m and m/s, (R, n, 3).
        weights: Hypothesis weights (0 for padding), (R, n).
        candidate: True where a slot holds a candidate, (R, n).
        cost: Selection cost (inf where not a candidate or invalid), (R, n).
        feasible: Candidate breaks no follower limit, (R, n).
        t_f: Candidate docking times (relative to t), s, (R, n).
        paths: Candidate paths, (R, n, PATH_SIZE).
        selected: Index of the flown candidate, −1 when the run kept its old path, (R,).
        mode: ``MODE_*`` per run, (R,).
        all_infeasible: Every candidate broke a limit (the least costly was flown), (R,).
        n_l: Hypothesis count n_L the estimator reported, (R,).
        plan: The planner's output for every slot of every run, flat (R·n,): snap,
            feasibility outcome, phase times, start jump… (see `candidate_plan`).
    """

    t: float
    leaders: np.ndarray
    leader_velocities: np.ndarray
    weights: np.ndarray
    candidate: np.ndarray
    cost: np.ndarray
    feasible: np.ndarray
    t_f: np.ndarray
    paths: np.ndarray
    selected: np.ndarray
    mode: np.ndarray
    all_infeasible: np.ndarray
    n_l: np.ndarray
    plan: InterceptionPlan | None = None

    def candidate_plan(self, r: int) -> InterceptionPlan | None:
        """The planner's output for run ``r``'s n slots (index as ``leaders[r]``), or None."""
        if self.plan is None:
            return None
        n = self.candidate.shape[1]
        s = slice(r * n, (r + 1) * n)
        p = self.plan
        return replace(p, summary=p.summary[s], status=p.status[s], feasibility=p.feasibility[s],
                       packed=None if p.packed is None else p.packed[s])

    def run(self, r: int) -> "ReplanRecord":
        """The record of run ``r`` alone (batch axis kept, length 1)."""
        s = slice(r, r + 1)
        return ReplanRecord(
            t=self.t, leaders=self.leaders[s], leader_velocities=self.leader_velocities[s],
            weights=self.weights[s], candidate=self.candidate[s], cost=self.cost[s],
            feasible=self.feasible[s], t_f=self.t_f[s], paths=self.paths[s], selected=self.selected[s],
            mode=self.mode[s], all_infeasible=self.all_infeasible[s], n_l=self.n_l[s],
            plan=self.candidate_plan(r),
        )


def select_paths(
    t: float,
    follower_pos: np.ndarray,
    follower_vel: np.ndarray,
    hyp_pos: np.ndarray,
    hyp_vel: np.ndarray,
    hyp_weight: np.ndarray,
    hyp_valid: np.ndarray,
    n_l: np.ndarray,
    ml: np.ndarray,
    *,
    approach: np.ndarray | str,
    committed: np.ndarray,
    active: np.ndarray,
    first: bool,
    planner: PlannerSettings,
    selection: SelectionSettings,
    noisy_sample: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, ReplanRecord]:
    """Choose the path each run flies until the next re-plan.

    Args:
        t: Re-plan time, s.
        follower_pos, follower_vel: Follower states, m and m/s, (R, 3).
        hyp_pos, hyp_vel: Hypotheses at time ``t``, (R, n, 3).
        hyp_weight: Their weights, (R, n).
        hyp_valid: Which slots hold a hypothesis, (R, n).
        n_l: The estimator's n_L, (R,).
        ml: Maximum-likelihood hypothesis [position, velocity] at ``t``, (R, 6).
        approach: The approach direction per run, (R, 3), or ``"behind"``.
        committed: Runs that have committed already, (R,).
        active: Runs still flying; inactive runs keep their path, (R,).
        first: This is the mission's first plan.
        planner: Planner parameters.
        selection: Strategy and cost.
        noisy_sample: For ``no-replan``: the one noisy leader sample per run, (R, 6).

    Returns:
        ``(paths, committed, record)``: new paths (R, PATH_SIZE) with NaN rows where a
        run keeps its previous path, the updated commit flags, and the record.
    """
    r_runs, n, _ = hyp_pos.shape
    strategy = selection.strategy
    mode = np.full(r_runs, MODE_NONE, dtype=np.int8)
    committed = committed.copy()
    off = np.asarray(planner.docking_offset)
    # candidate sets: either the whole hypothesis set or L* alone in slot 0
    cand_pos = hyp_pos.copy()
    cand_vel = hyp_vel.copy()
    cand = hyp_valid & active[:, None]
    single = np.zeros(r_runs, dtype=bool)
    keep = np.zeros(r_runs, dtype=bool)
    if strategy == "greedy":
        dist = np.linalg.norm(follower_pos - (ml[:, :3] + off), axis=1)
        was_committed = committed.copy()
        committed |= active & ((n_l <= selection.n_min) | (dist <= selection.d_thresh))
        single = committed
        keep = was_committed & ~np.bool_(selection.commit_replan) & active
        mode[active & ~committed] = MODE_GREEDY
        mode[active & committed] = MODE_COMMITTED
    elif strategy == "naive":
        single = np.ones(r_runs, dtype=bool)
        mode[active] = MODE_NAIVE
    else:  # no-replan
        if first:
            if noisy_sample is None:
                raise ValueError("no-replan needs noisy_sample at the first plan")
            single = np.ones(r_runs, dtype=bool)
            ml = noisy_sample
            mode[active] = MODE_NAIVE
        else:
            keep = active.copy()
    keep &= ~np.bool_(first)
    mode[keep] = MODE_KEPT
    if single.any():
        cand_pos[single] = 0.0
        cand_vel[single] = 0.0
        cand_pos[single, 0] = ml[single, :3]
        cand_vel[single, 0] = ml[single, 3:]
        cand[single] = False
        cand[single, 0] = active[single]
    cand[keep] = False

    # one vectorised planner call for every candidate of every run
    flat_pos = cand_pos.reshape(-1, 3)
    flat_vel = cand_vel.reshape(-1, 3)
    f_pos = np.repeat(follower_pos, n, axis=0)
    f_vel = np.repeat(follower_vel, n, axis=0)
    if isinstance(approach, str):
        appr: np.ndarray | str = approach
    else:
        appr = np.repeat(np.asarray(approach, dtype=np.float64), n, axis=0)
    plan = plan_interception(
        f_pos, flat_pos, flat_vel, w1=planner.w1, w2=planner.w2, r_s=planner.r_s, q=planner.q,
        approach=appr, docking_offset=off, follower_velocity=f_vel, inside=planner.inside,
        limits=planner.limits, t0=t,
    )
    valid = (plan.status != STATUS_INVALID).reshape(r_runs, n) & cand
    feasible = plan.feasible.reshape(r_runs, n) & valid
    cost = plan.snap_l2 + selection.c * plan.t_f + selection.jump_weight * plan.start_speed_jump
    cost = np.where(valid, cost.reshape(r_runs, n), np.inf)
    any_feasible = feasible.any(axis=1)
    all_infeasible = valid.any(axis=1) & ~any_feasible
    scored = cost
    if selection.drop_infeasible:
        scored = np.where(feasible | ~any_feasible[:, None], cost, np.inf)
    chosen = np.argmin(scored, axis=1)
    has = np.isfinite(scored[np.arange(r_runs), chosen])
    selected = np.where(has, chosen, -1)
    paths_all = plan.packed.reshape(r_runs, n, PATH_SIZE)
    new_paths = np.full((r_runs, PATH_SIZE), np.nan)
    new_paths[has] = paths_all[np.arange(r_runs)[has], chosen[has]]
    record = ReplanRecord(
        t=t, leaders=cand_pos, leader_velocities=cand_vel,
        weights=np.where(single[:, None], np.eye(1, n)[0][None, :], np.where(cand, hyp_weight, 0.0)),
        candidate=cand, cost=cost, feasible=feasible, t_f=np.where(valid, plan.t_f.reshape(r_runs, n), 0.0),
        paths=paths_all, selected=selected, mode=mode, all_infeasible=all_infeasible, n_l=n_l.copy(), plan=plan,
    )
    return new_paths, committed, record
