"""Greedy path selection (Algorithm 1 with its loop test corrected) and the baselines.

At each re-plan instant, for every run of a batch:

* ``greedy``: while ``n_L > n_min`` and ``|F − L*| > d_thresh``, plan to every
  hypothesis in 𝕃 and fly the one of least ``COST = ‖snap‖₂ + c·t_f`` (plus an
  optional penalty on the velocity jump at re-plan); after that, *commit*: plan to
  the maximum-likelihood hypothesis L* (re-planned each period unless switched off).
* ``naive``: always plan to L*.
* ``mmse``: always plan to the posterior-weighted mean of 𝕃 (certainty equivalence).
* ``no-replan``: one plan at ``t = 0`` to one noisy sample, never refined.

Candidates that break a follower limit are dropped when asked, unless every
candidate of a run does (then the least costly is still flown, and the record says
so), because a follower with no plan at all is worse than one with an aggressive plan.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from workbench.errors import ParameterError
from workbench.planning import PATH_SIZE
from workbench.stages import PlanBatch, Planner, Selection, SelectionInput

MODE_NONE = 0
MODE_GREEDY = 1
MODE_COMMITTED = 2
MODE_NAIVE = 3
MODE_KEPT = 4
MODE_MMSE = 5
MODE_NAMES = ("none", "greedy", "committed", "naive", "kept", "mmse")
STRATEGIES = ("greedy", "naive", "mmse", "no-replan")


@dataclass(frozen=True)
class SelectionSettings:
    """How a path is chosen among candidates (docs/method.md#choosing-among-hypotheses).

    Args:
        strategy: ``"greedy"``, ``"naive"``, ``"mmse"`` or ``"no-replan"``.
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
        if self.strategy not in STRATEGIES:
            raise ParameterError("strategy", self.strategy, "one of " + ", ".join(map(repr, STRATEGIES)))


@dataclass(frozen=True, eq=False)
class ReplanRecord:
    """One re-plan instant of a batch of runs with up to n candidates each.

    Every array has one row per run the record holds (R rows from the selector; a
    mission's record holds only the runs that re-planned at ``t``, see ``runs``): read a
    run's row with `row`.

    Attributes:
        t: Re-plan time, s.
        leaders, leader_velocities: Candidate hypotheses, m and m/s, (R, n, 3).
        weights: Hypothesis weights (0 for padding), (R, n).
        candidate: True where a slot holds a candidate, (R, n).
        cost: Selection cost (inf where not a candidate or invalid), (R, n).
        cost_snap: Its snap term ``‖snap‖₂`` (m/s^3.5), (R, n) (0 where no candidate).
        cost_time: Its time term ``c·t_f``, (R, n) (0 where no candidate).
        feasible: Candidate breaks no follower limit, (R, n).
        t_f: Candidate docking times (relative to t), s, (R, n).
        paths: Candidate paths, (K, n, PATH_SIZE), for the K leading rows the mission
            keeps them of (``SelectionInput.candidate_runs``; all rows by default); slots
            that are no candidate hold an empty (all-zero) path.
        selected: Index of the flown candidate, −1 when the run kept its old path, (R,).
        mode: ``MODE_*`` per run, (R,).
        all_infeasible: Every candidate broke a limit (the least costly was flown), (R,).
        n_l: Hypothesis count n_L the estimator reported, (R,).
        replan: Runs that re-planned at this instant (the others kept their path), (R,).
        start_measured: The new plan started from the measured state (not the reference), (R,).
        phase2_only: The new plans flew the final phase alone, (R,).
        start_position, start_velocity: Where the new plans started, m and m/s, (R, 3).
        plan: The planner's figures for every candidate of every run, without the paths
            (those are in ``paths``): snap, feasibility outcome, phase times, start jump…
            One row per candidate slot, in row-major slot order (`plan_rows`); read them by
            slot with `candidate_plan`.  None when nothing was planned.
        runs: The run each row holds, ascending, (k,) int64; None: row r is run r.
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
    cost_snap: np.ndarray
    cost_time: np.ndarray
    replan: np.ndarray
    start_measured: np.ndarray
    phase2_only: np.ndarray
    start_position: np.ndarray
    start_velocity: np.ndarray
    plan: PlanBatch | None = None
    runs: np.ndarray | None = None

    def row(self, run: int) -> int:
        """The row holding run ``run``, or −1 when the record does not hold it (the run did
        not re-plan at ``t``)."""
        run = int(run)
        n_rows = int(np.shape(self.selected)[0])
        if self.runs is None:
            return run if 0 <= run < n_rows else -1
        i = int(np.searchsorted(self.runs, run))
        return i if i < n_rows and int(self.runs[i]) == run else -1

    def candidate_paths(self, row: int) -> np.ndarray:
        """The candidate paths of row ``row``, (n, PATH_SIZE) (no candidate: an all-zero row).

        Raises:
            ValueError: The record did not keep them (a mission keeps them for the runs
                below its ``candidate_runs``, see `workbench.mission.run_missions`).
        """
        if not 0 <= row < int(self.paths.shape[0]):
            run = row if self.runs is None or not 0 <= row < len(self.runs) else int(self.runs[row])
            raise ValueError(f"the candidate paths of run {run} at t = {self.t:g} s were not kept: fly the batch "
                             f"with run_missions(..., candidate_runs={run + 1}) or more to draw them")
        return self.paths[row]

    def plan_rows(self) -> np.ndarray:
        """The row of `plan` each slot's figures are in, (R, n) int64; −1 where no candidate."""
        cand = np.asarray(self.candidate, dtype=bool)
        rows = np.full(cand.shape, -1, dtype=np.int64)
        rows[cand] = np.arange(int(np.count_nonzero(cand)))
        return rows

    def candidate_plan(self, row: int) -> PlanBatch | None:
        """The planner's figures for the n slots of row ``row`` (index as ``leaders[row]``;
        a run's row is `row`), or None.

        A slot that holds no candidate was not planned: it reads as an invalid plan with
        NaN figures.
        """
        if self.plan is None:
            return None
        return self.plan.take(self.plan_rows()[row], missing=True)

    def run(self, run: int) -> "ReplanRecord":
        """The record of run ``run`` alone (batch axis kept, length 1).

        Raises:
            ValueError: The record does not hold ``run``.
        """
        r = self.row(run)
        if r < 0:
            raise ValueError(f"run {run} did not re-plan at t = {self.t:g} s: this record does not hold it")
        s = slice(r, r + 1)
        skip = ("t", "plan", "runs")
        sliced = {f.name: getattr(self, f.name)[s] for f in fields(self) if f.name not in skip}
        plan = None
        if self.plan is not None:
            rows = self.plan_rows()[r]
            plan = self.plan.take(rows[rows >= 0])
        return ReplanRecord(t=self.t, plan=plan, runs=np.array([int(run)], dtype=np.int64), **sliced)


@njit(cache=True)
def _score(
    cand: np.ndarray, p_valid: np.ndarray, p_feasible: np.ndarray, p_snap: np.ndarray, p_t_f: np.ndarray,
    p_jump: np.ndarray, c: float, jump_weight: float, drop_infeasible: bool,
    valid: np.ndarray, feasible: np.ndarray, snap_term: np.ndarray, time_term: np.ndarray, cost: np.ndarray,
    t_f: np.ndarray, selected: np.ndarray, row: np.ndarray, all_infeasible: np.ndarray,
) -> None:
    """Costs and the choice of every run from the planned candidates, in one pass.

    The planned rows (``p_*``) are the candidate slots of ``cand`` (R, n) in row-major
    order.  Per slot: ``COST = ‖snap‖₂ + c t_f + jump_weight · jump`` where the plan is
    valid (inf elsewhere); per run the least costly feasible candidate (any candidate
    when none is feasible and ``drop_infeasible``), the first of equal costs, as
    ``numpy.argmin``; ``selected`` −1 where there is none, ``row`` its planned row.
    """
    r_runs, n = cand.shape
    k = 0
    for r in range(r_runs):
        any_valid = False
        any_feasible = False
        for j in range(n):
            v = False
            f = False
            snap = 0.0
            tf = 0.0
            jump = 0.0
            if cand[r, j]:
                v = p_valid[k]
                f = p_feasible[k] and v
                snap = p_snap[k]
                tf = p_t_f[k]
                jump = p_jump[k]
                k += 1
            valid[r, j] = v
            feasible[r, j] = f
            any_valid |= v
            any_feasible |= f
            if v:
                snap_term[r, j] = snap
                time_term[r, j] = c * tf
                cost[r, j] = snap + c * tf + jump_weight * jump
                t_f[r, j] = tf
            else:
                snap_term[r, j] = 0.0
                time_term[r, j] = 0.0
                cost[r, j] = np.inf
                t_f[r, j] = 0.0
        all_infeasible[r] = any_valid and not any_feasible
        best = -1
        best_cost = np.inf
        for j in range(n):
            x = cost[r, j] if (feasible[r, j] or not any_feasible or not drop_infeasible) else np.inf
            # as numpy.argmin: the first minimum, and the first NaN beats any number
            if best < 0 or x < best_cost or (x != x and best_cost == best_cost):
                best, best_cost = j, x
        selected[r] = best if best_cost < np.inf else -1
    # the planned row of each run's choice (rows are numbered in slot order)
    k = 0
    for r in range(r_runs):
        row[r] = -1
        for j in range(n):
            if cand[r, j]:
                if j == selected[r]:
                    row[r] = k
                k += 1


@njit(cache=True)
def _candidates(
    hyp_pos: np.ndarray, hyp_vel: np.ndarray, hyp_valid: np.ndarray, active: np.ndarray, single: np.ndarray,
    keep: np.ndarray, target: np.ndarray, cand_pos: np.ndarray, cand_vel: np.ndarray, cand: np.ndarray,
) -> None:
    """Each run's candidate slots (R, n): its hypotheses, or the one ``target`` state in slot 0.

    A ``single`` run's slots are zero but slot 0, which holds ``target`` (R, 6) and is a
    candidate when the run re-plans (``active``); other runs' slots are their valid
    hypotheses; a run that keeps its path has no candidate.
    """
    r_runs, n = cand.shape
    for r in range(r_runs):
        if single[r]:
            for j in range(n):
                cand[r, j] = False
                for k in range(3):
                    cand_pos[r, j, k] = 0.0
                    cand_vel[r, j, k] = 0.0
            for k in range(3):
                cand_pos[r, 0, k] = target[r, k]
                cand_vel[r, 0, k] = target[r, 3 + k]
            cand[r, 0] = active[r]
        else:
            for j in range(n):
                cand[r, j] = hyp_valid[r, j] and active[r]
                for k in range(3):
                    cand_pos[r, j, k] = hyp_pos[r, j, k]
                    cand_vel[r, j, k] = hyp_vel[r, j, k]
        if keep[r]:
            for j in range(n):
                cand[r, j] = False


@njit(cache=True)
def _record_weights(single: np.ndarray, cand: np.ndarray, hyp_weight: np.ndarray, weights: np.ndarray) -> None:
    """The record's weight of each slot: 1 in slot 0 of a ``single`` run, else a candidate's
    hypothesis weight, else 0."""
    r_runs, n = cand.shape
    for r in range(r_runs):
        for j in range(n):
            if single[r]:
                weights[r, j] = 1.0 if j == 0 else 0.0
            elif cand[r, j]:
                weights[r, j] = hyp_weight[r, j]
            else:
                weights[r, j] = 0.0


class StrategySelector:
    """The built-in strategies (module docstring) as a `workbench.stages.Selector`.

    Args:
        settings: Strategy, cost weight and commit rule.
        docking_offset: Docking point relative to the leader, m, (3,) (for the commit distance).
    """

    records_own_memory = True
    """Every array of this selector's records is freshly made for the record, so a mission
    may keep the record without copying it (`workbench.mission.compact.compact_record`)."""

    def __init__(
        self, settings: SelectionSettings, *, docking_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> None:
        self.settings = settings
        self.docking_offset = np.asarray(docking_offset, dtype=np.float64)

    def select(self, inp: SelectionInput, planner: Planner) -> Selection:
        """Choose the path each run flies until its next re-plan (see `select_paths`)."""
        return select_paths(inp, planner, self.settings, docking_offset=self.docking_offset)


def select_paths(
    inp: SelectionInput,
    planner: Planner,
    selection: SelectionSettings,
    *,
    docking_offset: np.ndarray,
) -> Selection:
    """Choose the path each run flies until its next re-plan.

    Args:
        inp: The re-plan instant: start states, hypotheses, which runs re-plan.
        planner: Plans every candidate of every run in one vectorised call.
        selection: Strategy and cost.
        docking_offset: Docking point relative to the leader, m, (3,).

    Returns:
        New paths (R, PATH_SIZE) with NaN rows where a run keeps its previous path, the
        updated commit flags, and the record.
    """
    hyp = inp.hypotheses
    hyp_pos, hyp_vel, hyp_weight, hyp_valid, n_l, ml = (
        hyp.positions, hyp.velocities, hyp.weights, hyp.valid, hyp.n_l, hyp.ml,
    )
    r_runs, n, _ = hyp_pos.shape
    strategy = selection.strategy
    active = inp.replan
    first = inp.first
    mode = np.full(r_runs, MODE_NONE, dtype=np.int8)
    committed = inp.committed.copy()
    off = np.asarray(docking_offset, dtype=np.float64)
    single = np.zeros(r_runs, dtype=bool)
    keep = np.zeros(r_runs, dtype=bool)
    target = ml
    if strategy == "greedy":
        dist = np.linalg.norm(inp.follower_position - (ml[:, :3] + off), axis=1)
        was_committed = committed.copy()
        committed |= active & ((n_l <= selection.n_min) | (dist <= selection.d_thresh))
        single = committed
        keep = was_committed & ~np.bool_(selection.commit_replan) & active
        mode[active & ~committed] = MODE_GREEDY
        mode[active & committed] = MODE_COMMITTED
    elif strategy == "naive":
        single = np.ones(r_runs, dtype=bool)
        mode[active] = MODE_NAIVE
    elif strategy == "mmse":
        # certainty equivalence: plan to the posterior-weighted mean of the set
        w = np.where(hyp_valid, hyp_weight, 0.0)
        total = w.sum(axis=1, keepdims=True)
        w = np.where(total > 0.0, w / np.where(total > 0.0, total, 1.0), 0.0)
        target = np.concatenate([(w[:, :, None] * hyp_pos).sum(axis=1), (w[:, :, None] * hyp_vel).sum(axis=1)], axis=1)
        target = np.where((total > 0.0), target, ml)
        single = np.ones(r_runs, dtype=bool)
        mode[active] = MODE_MMSE
    else:  # no-replan
        if first:
            if inp.noisy_sample is None:
                raise ValueError("no-replan needs noisy_sample at the first plan")
            single = np.ones(r_runs, dtype=bool)
            target = inp.noisy_sample
            mode[active] = MODE_NAIVE
        else:
            keep = active.copy()
    keep &= ~np.bool_(first)
    mode[keep] = MODE_KEPT
    # candidate sets: either the whole hypothesis set or one leader state in slot 0, in
    # one compiled pass (the record keeps all of them, for every run)
    hyp_pos, hyp_vel = np.ascontiguousarray(hyp_pos), np.ascontiguousarray(hyp_vel)
    cand_pos = np.empty_like(hyp_pos)
    cand_vel = np.empty_like(hyp_vel)
    cand = np.empty((r_runs, n), dtype=bool)
    _candidates(hyp_pos, hyp_vel, np.ascontiguousarray(hyp_valid, dtype=bool), np.ascontiguousarray(active, dtype=bool),
                single, keep, np.ascontiguousarray(target), cand_pos, cand_vel, cand)

    # one vectorised planner call for the candidates of every run (only those: between
    # scheduled re-plans few runs re-plan, and padding slots and committed runs' other
    # slots are no candidates); every planner plans each row on its own, so this is
    # the same as planning every slot and masking
    st = inp.start
    flat = np.flatnonzero(cand.reshape(-1))
    run_of = flat // n
    take = lambda a: np.asarray(a, dtype=np.float64)[run_of]  # noqa: E731
    m = flat.size
    p_valid = p_feasible = np.zeros(m, dtype=bool)
    p_snap = p_t_f = p_jump = np.zeros(m)
    packed = np.zeros((0, PATH_SIZE))  # the planned rows' paths, in slot order
    plan: PlanBatch | None = None
    if m:
        appr: np.ndarray | str = inp.approach if isinstance(inp.approach, str) else take(inp.approach)
        plan = planner.plan(
            take(st.position), take(st.velocity), take(st.acceleration), cand_pos.reshape(-1, 3)[flat],
            cand_vel.reshape(-1, 3)[flat], approach=appr, t0=inp.t, warm_start=take(inp.warm_start),
            phase2_only=np.asarray(inp.phase2_only)[run_of],
        )
        assert plan.packed is not None
        packed = plan.packed
        p_valid, p_feasible = np.asarray(plan.valid, dtype=bool), np.asarray(plan.feasible, dtype=bool)
        p_snap, p_t_f, p_jump = (
            np.asarray(a, dtype=np.float64) for a in (plan.snap_l2, plan.t_f, plan.start_speed_jump)
        )
    valid = np.empty((r_runs, n), dtype=bool)
    feasible = np.empty((r_runs, n), dtype=bool)
    snap_term, time_term, cost, t_f = (np.empty((r_runs, n)) for _ in range(4))
    selected = np.empty(r_runs, dtype=np.int64)
    row = np.empty(r_runs, dtype=np.int64)
    all_infeasible = np.empty(r_runs, dtype=bool)
    weights = np.empty((r_runs, n))
    _score(cand, p_valid, p_feasible, p_snap, p_t_f, p_jump, float(selection.c), float(selection.jump_weight),
           bool(selection.drop_infeasible), valid, feasible, snap_term, time_term, cost, t_f, selected, row,
           all_infeasible)
    _record_weights(single, cand, np.ascontiguousarray(hyp_weight, dtype=np.float64), weights)
    has = selected >= 0
    new_paths = np.full((r_runs, PATH_SIZE), np.nan)
    new_paths[has] = packed[row[has]]
    # candidate paths for the runs the record keeps them of only: (R, n) paths a re-plan
    # instant would be most of a batch's memory traffic
    k_runs = r_runs if inp.candidate_runs is None else min(max(int(inp.candidate_runs), 0), r_runs)
    paths_all = np.zeros((k_runs * n, PATH_SIZE))
    kept = flat < k_runs * n
    paths_all[flat[kept]] = packed[kept]
    paths_all = paths_all.reshape(k_runs, n, PATH_SIZE)
    # the planner's figures of every candidate (the UI's inspection reads them), without the
    # paths: (R·n) paths would again be most of the record
    figures = None if plan is None else plan.take(np.arange(m), paths=False)
    record = ReplanRecord(
        t=inp.t, leaders=cand_pos, leader_velocities=cand_vel,
        weights=weights,
        candidate=cand, cost=cost, feasible=feasible, t_f=t_f,
        paths=paths_all, selected=selected, mode=mode, all_infeasible=all_infeasible, n_l=n_l.copy(),
        cost_snap=snap_term, cost_time=time_term, replan=active.copy(), start_measured=st.measured.copy(),
        phase2_only=inp.phase2_only.copy(), start_position=np.asarray(st.position, dtype=np.float64).copy(),
        start_velocity=np.asarray(st.velocity, dtype=np.float64).copy(), plan=figures,
    )
    return Selection(paths=new_paths, committed=committed, record=record)
