"""Write your own selection strategy and compare it with greedy over paired seeds.

The mission loop calls a *selector* at every re-plan instant (the contract is
`workbench.stages.Selector`): it gets the re-plan instant's start states and leader
hypotheses and a planner, and answers with the path each run flies next.  This example
plans to every hypothesis with the built-in planner, then flies the candidate that
arrives soonest (least ``t_f``) — a "fastest docking" strategy — and compares it with the
built-in greedy strategy on the same seeds, with 95 % intervals.

Run it with ``python examples/03_custom_selection.py [--seeds N]``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from workbench.mission import run_missions
from workbench.scenario import Scenario
from workbench.selection import SelectionSettings, StrategySelector
from workbench.stages import Planner, Selection, SelectionInput
from workbench.stats import paired_metrics


class FastestDocking:
    """Fly, per run, the feasible candidate with the earliest docking time ``t_f``."""

    def __init__(self) -> None:
        # reuse the built-in greedy bookkeeping (candidates, commit rule, record) ...
        self.greedy = StrategySelector(SelectionSettings(strategy="greedy"))

    def select(self, inp: SelectionInput, planner: Planner) -> Selection:
        # every candidate's path is needed to choose among them (by default the record
        # keeps them for the first runs only; the mission trims what it stores)
        choice = self.greedy.select(replace(inp, candidate_runs=None), planner)
        rec = choice.record
        # ... and only change which candidate is flown
        t_f = np.where(rec.candidate & rec.feasible, rec.t_f, np.inf)
        best = np.argmin(t_f, axis=1)
        chosen = np.isfinite(t_f.min(axis=1)) & inp.replan
        paths = choice.paths.copy()
        rows = np.flatnonzero(chosen)
        paths[rows] = rec.paths[rows, best[rows]]
        # the record says what is flown: the plots and the UI read the flown candidate from it
        record = replace(rec, selected=np.where(chosen, best, rec.selected))
        return Selection(paths=paths, committed=choice.committed, record=record)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="paired seeds to fly (default 10)")
    args = parser.parse_args()
    scenario = Scenario.load("default")
    seeds = list(range(args.seeds))
    mine = run_missions(scenario, seeds, selector=FastestDocking()).metrics
    greedy = run_missions(scenario, seeds).metrics
    keys = ("docked", "time_to_dock", "tracking_rms", "jerk_rms_flown", "contact_speed")
    print(f"'{scenario.name}', {len(seeds)} paired seeds: fastest-docking selector vs greedy")
    for key, p in paired_metrics(mine, greedy, keys).items():
        print(f"  {key:15s} {p.mean_a:8.3f} vs {p.mean_b:8.3f}   {p.text('.3f')}")


if __name__ == "__main__":
    main()
