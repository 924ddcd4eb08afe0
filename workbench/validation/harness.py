"""Fly missions with a pluggable flight stage through the one mission loop, `run_missions`.

`run_missions` takes the flight stage as ``flight=factory`` (``factory(scenario, n_runs)``
returning an object with `FlightBatch`'s public interface).  `fly_missions` passes it
through; with a `run_missions` that predates that keyword it substitutes the factory for
the runner's `FlightBatch` for the duration of the call instead — a bridge, so the loop
itself is never copied.  The bridge changes a module attribute, so it is not safe to use
from two threads at once.
"""

from __future__ import annotations

import contextlib
import inspect
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from workbench.mission.runner import MissionBatch
    from workbench.scenario import Scenario

FlightFactory = Callable[["Scenario", int], Any]


def _has_flight_hook() -> bool:
    from workbench.mission import runner

    return "flight" in inspect.signature(runner.run_missions).parameters


@contextlib.contextmanager
def _flight_stage(scenario: "Scenario", factory: FlightFactory) -> Iterator[None]:
    from workbench.mission import runner

    original = runner.FlightBatch

    def build(*_args: Any, n_runs: int, **_kwargs: Any) -> Any:
        # every argument run_missions passes is derived from the scenario the factory gets
        return factory(scenario, int(n_runs))

    runner.FlightBatch = build  # type: ignore[assignment]
    try:
        yield
    finally:
        runner.FlightBatch = original  # type: ignore[assignment]


def fly_missions(
    scenario: "Scenario",
    seeds: Sequence[int] | np.ndarray | None = None,
    *,
    flight: FlightFactory | None = None,
    progress: Callable[[float], None] | None = None,
) -> "MissionBatch":
    """`run_missions` with the flight stage ``flight`` (None: the native compiled kernel).

    Args:
        scenario: What to fly.
        seeds: One seed per run (default: the scenario's seed).
        flight: ``factory(scenario, n_runs)`` → a backend with `FlightBatch`'s interface.
        progress: Called with the simulated time fraction after each re-planning period.
    """
    from workbench.mission.runner import run_missions

    if flight is None:
        return run_missions(scenario, seeds, progress=progress)
    if _has_flight_hook():
        return run_missions(scenario, seeds, progress=progress, flight=flight)
    with _flight_stage(scenario, flight):
        return run_missions(scenario, seeds, progress=progress)
