"""Path selection among leader hypotheses (SPEC §4, the paper's Algorithm 1)."""

from workbench.selection.greedy import (
    MODE_COMMITTED,
    MODE_GREEDY,
    MODE_KEPT,
    MODE_NAIVE,
    MODE_NAMES,
    MODE_NONE,
    PlannerSettings,
    ReplanRecord,
    SelectionSettings,
    select_paths,
)

__all__ = [
    "MODE_COMMITTED",
    "MODE_GREEDY",
    "MODE_KEPT",
    "MODE_NAIVE",
    "MODE_NAMES",
    "MODE_NONE",
    "PlannerSettings",
    "ReplanRecord",
    "SelectionSettings",
    "select_paths",
]
