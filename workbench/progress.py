"""One progress bar for every long command (`run`, `export`, `reproduce`, `sweep`).

On a terminal it is a `tqdm` bar redrawn in place.  Anywhere else (a file, a pipe, a
CI log) a redrawn bar would be ``\\r`` frames piling up in the text, so it writes
plain lines instead, one per 10 %.  Either way nothing appears for work that ends
within ``delay`` seconds, so quick commands stay quiet.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, TextIO


def is_terminal(stream: Any) -> bool:
    """Whether ``stream`` is an interactive terminal."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):  # no isatty, or a closed stream
        return False


def _columns(stream: Any) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        return 0


class ProgressBar:
    """Progress of ``total`` units of work on ``stream``.

    Args:
        total: Units of work (missions, or 1.0 for a fraction).
        label: Text before the bar.
        unit: Name of a unit (``"missions"``); empty for a fraction shown in %.
        stream: Where to draw (None: nothing).
        delay: Show nothing until the work has run this long, s.
        lines: Off a terminal, write plain lines (else nothing).
    """

    def __init__(self, total: float, *, label: str, unit: str = "", stream: TextIO | None = None,
                 delay: float = 1.0, lines: bool = True) -> None:
        self.total = float(total)
        self.done = 0.0
        self.label, self.unit, self.stream, self.delay = label, unit, stream, float(delay)
        self._t0 = time.monotonic()
        self._decile = -1
        self._bar: Any = None
        if stream is not None and not lines and not is_terminal(stream):
            self.stream = None
        if self.stream is not None and is_terminal(stream):
            from tqdm import tqdm

            fmt = None if unit else "{desc} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}"
            sized = _columns(stream) > 0  # a terminal that reports no size gets 80 columns
            count = int(self.total) if float(self.total).is_integer() else self.total
            self._bar = tqdm(total=count if unit else 100, desc=label, unit=f" {unit}" if unit else "",
                             file=stream, delay=self.delay, dynamic_ncols=sized, ncols=None if sized else 80,
                             bar_format=fmt, leave=True)

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def update(self, n: float) -> None:
        """Count ``n`` more units done."""
        self.set(self.done + n)

    def set(self, done: float) -> None:
        """Set the units done so far (a fraction when ``total`` is 1)."""
        done = min(max(float(done), 0.0), self.total)
        step, self.done = done - self.done, done
        frac = done / self.total if self.total > 0 else 1.0
        if self._bar is not None:
            if self.unit:
                self._bar.update(int(step) if float(step).is_integer() else step)
            else:
                self._bar.update(frac * 100.0 - self._bar.n)
            return
        if self.stream is None or time.monotonic() - self._t0 < self.delay:
            return
        decile = int(frac * 10)
        if decile == self._decile:
            return
        self._decile = decile
        count = f"{int(done)}/{int(self.total)} {self.unit} " if self.unit else ""
        self.stream.write(f"{self.label}: {count}{frac * 100:.0f}%\n")
        self.stream.flush()

    def __call__(self, fraction: float) -> None:
        """Set a fraction done (for callbacks such as `run_missions`' ``progress``)."""
        self.set(fraction * self.total)

    def close(self) -> None:
        """End the bar (a terminal bar keeps its last line)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


DELAY_ENV = "WORKBENCH_PROGRESS_DELAY"
"""Environment variable overriding the commands' progress delay, s (0: always show)."""


def progress_bar(total: float, *, label: str, unit: str = "", enabled: bool = True,
                 stream: TextIO | None = None, delay: float | None = None, lines: bool = True) -> ProgressBar:
    """A `ProgressBar` on ``stream`` (default stderr), silent when not ``enabled``.

    ``delay`` defaults to ``$WORKBENCH_PROGRESS_DELAY`` or 1 s: quick commands stay quiet.
    """
    if delay is None:
        try:
            delay = max(0.0, float(os.environ.get(DELAY_ENV, "1.0")))
        except ValueError:
            delay = 1.0
    return ProgressBar(total, label=label, unit=unit, stream=(stream or sys.stderr) if enabled else None,
                       delay=delay, lines=lines)
