"""Per-stage wall-clock shares of a mission batch (`workbench bench --profile`).

`StageTimer` is handed to `workbench.mission.run_missions` as ``timer=``; the runner
then wraps its four stages in thin proxies that time each call with
`time.perf_counter`.  Without a timer nothing is wrapped, so profiling costs nothing
when it is off.  Each stage gets its wall time and the CPU time of the whole process
(all threads) while it ran, which on a machine shared with other work is the steadier
figure of the two.  Times are *exclusive*: the planner runs inside the selector, and its
time is not counted again as selection.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

STAGES = ("estimator update", "hypothesis set", "planning", "selection", "flight kernel", "metrics", "other")
"""The shares `StageTimer.shares` reports, in this order (``other``: everything not in a stage)."""


class StageTimer:
    """Accumulates the exclusive wall time (`seconds`) and process CPU time (`cpu`) of each stage, s."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {name: 0.0 for name in STAGES}
        self.cpu: dict[str, float] = {name: 0.0 for name in STAGES}
        self.total = 0.0
        self.total_cpu = 0.0
        self._stack: list[list[float]] = []  # [wall start, cpu start, nested wall, nested cpu]

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the block as stage ``name`` (minus any stage nested inside it)."""
        frame = [time.perf_counter(), time.process_time(), 0.0, 0.0]
        self._stack.append(frame)
        try:
            yield
        finally:
            self._stack.pop()
            wall = time.perf_counter() - frame[0]
            cpu = time.process_time() - frame[1]
            self.seconds[name] = self.seconds.get(name, 0.0) + wall - frame[2]
            self.cpu[name] = self.cpu.get(name, 0.0) + cpu - frame[3]
            if self._stack:
                self._stack[-1][2] += wall
                self._stack[-1][3] += cpu

    def timed(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` with every call timed as stage ``name``."""
        def call(*args: Any, **kwargs: Any) -> Any:
            with self.stage(name):
                return fn(*args, **kwargs)
        return call

    def wrap(self, estimator: Any, planner: Any, selector: Any, flight: Any) -> tuple[Any, Any, Any, Any]:
        """The four stages behind timing proxies (attributes pass through unchanged)."""
        return (
            _Timed(estimator, self, {"initialise": "estimator update", "observe_segment": "estimator update",
                                     "retire": "estimator update", "hypotheses": "hypothesis set"}),
            _Timed(planner, self, {"plan": "planning"}),
            _Timed(selector, self, {"select": "selection"}),
            _Timed(flight, self, {"advance": "flight kernel"}),
        )

    def shares(self, *, cpu: bool = False) -> dict[str, float]:
        """Each stage's share of `total` (or of `total_cpu`; ``other`` = the rest); set the totals first."""
        times, total = (self.cpu, self.total_cpu) if cpu else (self.seconds, self.total)
        known = sum(v for k, v in times.items() if k != "other")
        out = {k: (v / total if total > 0 else 0.0) for k, v in times.items() if k != "other"}
        out["other"] = max(total - known, 0.0) / total if total > 0 else 0.0
        return out


class _Timed:
    """Forwards every attribute to ``inner``; the methods named in ``methods`` are timed."""

    def __init__(self, inner: Any, timer: StageTimer, methods: dict[str, str]) -> None:
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_methods", {m: timer.timed(s, getattr(inner, m)) for m, s in methods.items()})

    def __getattr__(self, name: str) -> Any:
        timed = self._methods.get(name)
        return timed if timed is not None else getattr(self._inner, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._inner, name, value)
