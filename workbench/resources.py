"""Resource bounds of a mission batch, derived from the scenario before anything is allocated.

Every field of a scenario has a range that is sensible alone, but some products of
them are not: ``physics_rate × time_limit`` log rows, ``particles`` per run, re-plans
× candidates.  `estimate_memory` adds up, per seed, the largest arrays a batch holds
(an upper bound: it assumes every mission flies its whole time limit), and
`check_memory` refuses a batch that would not fit in the memory this machine has
available, naming the fields that drive the estimate, unless forced.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

from workbench.errors import WorkbenchError

if TYPE_CHECKING:
    from workbench.scenario import Scenario

LOG_ROW_BYTES = 43 * 8
"""One flight-log row (43 float64 per control step)."""
LOG_GROWTH = 3
"""The log buffer doubles as it fills: old and new buffer together hold up to 3× the rows."""
CANDIDATE_BYTES = 8 * 11 + 2 + 8 * 17 + 2
"""A stored candidate slot without its path: positions, velocities, weight, costs, t_f, flags,
and the planner's figures for it (up to 17 numbers, status and feasibility; the UI reads them)."""
PARTICLE_BYTES = 200
"""Particle-filter state, weights and resampling scratch per particle."""
PLANNER_COPIES = 3
"""Planner and selection working copies of every candidate path at one re-plan (freed after it)."""
SAMPLE_BYTES = 4 * 8
"""One particle kept for the UI (position and weight)."""
RUN_BYTES = 256
"""Per run and re-plan: the record's per-run fields."""
BATCH_OVERHEAD_BYTES = 64 * 1024 * 1024
"""Fixed cost of a batch beyond its per-seed arrays (kernels, interpreter objects)."""
USABLE_FRACTION = 0.8
"""Share of the available memory a batch may plan to use."""


class ResourceError(WorkbenchError):
    """A batch would need more memory than this machine has available."""


@dataclass(frozen=True)
class MemoryEstimate:
    """The memory a batch of missions needs, by part.

    Attributes:
        seeds: Missions in the batch.
        parts: Bytes of the whole batch by part, ``{description: bytes}``; each
            description names the scenario fields that drive it.
        fixed: Bytes once per batch.
    """

    seeds: int
    parts: dict[str, int]
    fixed: int = BATCH_OVERHEAD_BYTES

    @property
    def total(self) -> int:
        """Bytes for the whole batch."""
        return self.fixed + sum(self.parts.values())

    @property
    def per_seed(self) -> float:
        """Bytes per seed (the parts shared by the batch included)."""
        return sum(self.parts.values()) / max(self.seeds, 1)

    def describe(self) -> str:
        """``1000000 missions (flight log … 3.1 TiB; …)``."""
        largest = sorted(self.parts.items(), key=lambda kv: -kv[1])[:3]
        detail = "; ".join(f"{name} {format_bytes(b)}" for name, b in largest if b > 0)
        plural = "s" if self.seeds != 1 else ""
        return f"{self.seeds} mission{plural} ({format_bytes(self.per_seed)} per seed: {detail})"


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units, three significant digits (``977 GiB``)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def estimate_memory(scenario: "Scenario", seeds: int = 1, *, record_particles: int = 0,
                    candidate_runs: int | None = None) -> MemoryEstimate:
    """The memory ``seeds`` missions of ``scenario`` flown as one batch need, before any is flown.

    An upper bound: it assumes every mission flies its whole time limit and re-plans at
    every control step (most dock much sooner, and re-plan once per period).

    Args:
        scenario: What is flown.
        seeds: Missions in one batch (all are in memory together).
        record_particles: Particles of run 0 kept per re-plan (the UI's), see `run_missions`.
        candidate_runs: Leading runs whose candidate paths the records keep, as in
            `run_missions` (None: its default, every run of a batch of up to 8, else run 0).
    """
    from workbench.mission.compact import RECORD_CANDIDATES
    from workbench.planning.reference import PATH_SIZE

    m, e = scenario.mission, scenario.estimator
    r = max(int(seeds), 0)
    rows = math.ceil(m.time_limit * m.control_rate) + 1
    # scheduled re-plans, plus at most one per control step for plans that end before contact
    records = rows + math.ceil(m.time_limit / m.replan_period) + 1
    path_runs = (r if r <= 8 else 1) if candidate_runs is None else min(max(int(candidate_runs), 0), r)
    slots = min(e.n_l_max, RECORD_CANDIDATES) if path_runs > 0 else 1
    path_bytes = PATH_SIZE * 8
    parts = {
        "flight log (mission.time_limit × mission.control_rate)": r * LOG_GROWTH * rows * LOG_ROW_BYTES,
        "re-plan records (mission.time_limit × mission.control_rate, estimator.n_l_max)":
            records * (r * (slots * CANDIDATE_BYTES + RUN_BYTES + path_bytes) + path_runs * slots * path_bytes),
        "planner work (estimator.n_l_max)": r * e.n_l_max * PLANNER_COPIES * (path_bytes + CANDIDATE_BYTES),
    }
    if e.kind == "filter" and (e.noise > 0 or e.noise_velocity > 0):
        parts["particles (estimator.particles)"] = r * e.particles * PARTICLE_BYTES
    fixed = BATCH_OVERHEAD_BYTES + max(int(record_particles), 0) * SAMPLE_BYTES * records
    return MemoryEstimate(seeds=r, parts=parts, fixed=fixed)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation now (None when unknown)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def check_budget(total: int, what: str, *, budget: int | None = None, force: bool = False,
                 hint: str = "--force") -> None:
    """Refuse ``total`` bytes of work described by ``what`` when they exceed the budget.

    Args:
        total: Bytes the work needs.
        what: What needs them, naming the fields that drive it.
        budget: Bytes allowed (default: `USABLE_FRACTION` of `available_memory`; no check when unknown).
        force: Never refuse (the caller takes the risk).
        hint: The override option named in the refusal.

    Raises:
        ResourceError: ``total`` exceeds the budget (and not ``force``).
    """
    if force:
        return
    if budget is None:
        avail = available_memory()
        if avail is None:
            return
        budget = int(avail * USABLE_FRACTION)
    if total > budget:
        raise ResourceError(
            f"{what} need up to {format_bytes(total)}, more than the {format_bytes(budget)} this machine can "
            f"spare; lower those fields or the number of seeds, or pass {hint} to try anyway"
        )


def check_memory(
    scenario: "Scenario",
    seeds: int,
    *,
    budget: int | None = None,
    force: bool = False,
    record_particles: int = 0,
    candidate_runs: int | None = None,
    hint: str = "--force",
) -> MemoryEstimate:
    """The estimate of ``seeds`` missions in one batch, or a refusal when it exceeds the budget.

    Args:
        scenario: What is flown.
        seeds: Missions in one batch.
        budget, force, hint: As in `check_budget`.
        record_particles, candidate_runs: As in `estimate_memory`.

    Raises:
        ResourceError: The estimate exceeds the budget (and not ``force``).
    """
    est = estimate_memory(scenario, seeds, record_particles=record_particles, candidate_runs=candidate_runs)
    check_budget(est.total, est.describe(), budget=budget, force=force, hint=hint)
    return est
