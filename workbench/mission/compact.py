"""Re-plan records as the mission keeps them: bounded per re-plan, owning their memory.

A `ReplanRecord` from the selector holds every candidate of every run it was handed (the
runs that re-plan), and some of its arrays may be views into the estimator's much larger
working arrays.  Kept for every re-plan of a long mission with many hypotheses, that grew
without bound (about 1.3 MB per re-plan at ``n_l_max = 5000``).  What the mission keeps
instead: per run, the `RECORD_CANDIDATES` heaviest candidates (the flown one always among
them), copied, so a record costs at most ``k × RECORD_CANDIDATES × ~270 B`` for its k
runs.  The selection itself always sees every candidate; only what is stored for plots and
the UI is cut.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

import numpy as np

from workbench.selection import ReplanRecord

RECORD_CANDIDATES = 64
"""Candidates per run kept in a stored re-plan record (the UI draws at most these)."""


CANDIDATE_FIELDS = ("leaders", "leader_velocities", "weights", "candidate", "cost", "feasible", "t_f", "paths",
                    "cost_snap", "cost_time")
"""Record fields with a candidate axis, (R, n, ...); every other array is per run and copied whole."""


def compact_record(record: ReplanRecord, *, keep: int = RECORD_CANDIDATES, owned: bool = False) -> ReplanRecord:
    """``record`` with at most ``keep`` candidate slots per run, in its own memory.

    Slots keep their order; ``selected`` is renumbered to the kept slots.  A record
    with no more than ``keep`` slots keeps all of them (only copied).

    Args:
        record: A record from the selector, candidate arrays (R, n, ...).
        keep: Slots to keep per run (≥ 1).
        owned: Every array of ``record`` is already its own (no view into, or array shared
            with, anything else, as the built-in selector's records are): what is kept whole
            is not copied again.  Copying ~2 MB per re-plan instant of a 400-run batch into
            fresh memory was a tenth of the batch's serial time.
    """
    weights = np.asarray(record.weights)
    n = weights.shape[1] if weights.ndim == 2 else 0
    cols = None
    if n > keep:
        score = np.where(record.candidate, weights, -np.inf)
        sel = np.asarray(record.selected)
        has = np.flatnonzero(sel >= 0)
        score[has, sel[has]] = np.inf  # the flown candidate is always kept
        cols = np.sort(np.argpartition(-score, keep - 1, axis=1)[:, :keep], axis=1)
    if owned and cols is None:
        return record
    updates: dict[str, Any] = {}
    for f in fields(record):
        value = getattr(record, f.name)
        if not isinstance(value, np.ndarray):
            continue
        if cols is not None and f.name in CANDIDATE_FIELDS and value.ndim >= 2 and value.shape[1] == n:
            rows = cols[: value.shape[0]]  # a field may hold only the leading runs
            value = np.take_along_axis(value, rows.reshape(rows.shape + (1,) * (value.ndim - 2)), axis=1)
        elif not owned:
            value = value.copy()
        updates[f.name] = value
    plan = getattr(record, "plan", None)
    if plan is not None and cols is not None:
        # the planner's figures follow the kept candidates (one row per candidate slot, in
        # row-major order, before and after)
        rows = np.take_along_axis(record.plan_rows(), cols, axis=1)
        updates["plan"] = plan.take(rows[rows >= 0])
    if cols is not None:
        # renumbered in a copy: an owned record is not copied above, and is left as it was
        selected = np.array(updates["selected"])
        updates["selected"] = selected
        for r in np.flatnonzero(selected >= 0):
            selected[r] = int(np.flatnonzero(cols[r] == record.selected[r])[0])
    return replace(record, **updates)
