"""Path selection among leader hypotheses (the paper's Algorithm 1, docs/method.md#choosing-among-hypotheses)."""

from workbench.planning.planner import PlannerSettings
from workbench.selection.greedy import (
    MODE_COMMITTED,
    MODE_GREEDY,
    MODE_KEPT,
    MODE_MMSE,
    MODE_NAIVE,
    MODE_NAMES,
    MODE_NONE,
    STRATEGIES,
    ReplanRecord,
    SelectionSettings,
    StrategySelector,
    select_paths,
)

__all__ = [
    "MODE_COMMITTED",
    "MODE_GREEDY",
    "MODE_KEPT",
    "MODE_MMSE",
    "MODE_NAIVE",
    "MODE_NAMES",
    "MODE_NONE",
    "PlannerSettings",
    "ReplanRecord",
    "STRATEGIES",
    "SelectionSettings",
    "StrategySelector",
    "select_paths",
]
