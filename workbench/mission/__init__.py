"""The closed-loop mission: flight kernel (`flight`), runner (`runner`) and metrics."""

from __future__ import annotations

from typing import Any

__all__ = ["MissionBatch", "run_missions"]


def __getattr__(name: str) -> Any:
    # lazy, so importing the flight kernel alone does not pull in estimation/selection
    if name in __all__:
        from workbench.mission import runner

        return getattr(runner, name)
    raise AttributeError(name)
