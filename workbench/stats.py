"""Paired comparisons over seeds: differences, means and 95 % intervals.

Strategies, planner orders and simulators are compared on the *same* seeds, so the
right statistic is the per-seed difference: its mean with a Student-t 95 % interval.
A seed where either side has no value (e.g. did not dock, so has no time to dock) is
left out of that metric's pairs, and the count of pairs is reported with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as _st


@dataclass(frozen=True)
class Paired:
    """A paired comparison ``a − b`` over seeds.

    Attributes:
        n: Number of seeds where both sides have a value.
        mean_a, mean_b: Means of each side over those seeds.
        diff: Mean of the per-seed difference ``a − b``.
        low, high: Its two-sided 95 % Student-t interval (NaN for fewer than 2 pairs).
    """

    n: int
    mean_a: float
    mean_b: float
    diff: float
    low: float
    high: float

    def as_dict(self) -> dict[str, float | int | None]:
        def clean(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"n": self.n, "mean_a": clean(self.mean_a), "mean_b": clean(self.mean_b), "diff": clean(self.diff),
                "ci95_low": clean(self.low), "ci95_high": clean(self.high)}

    def text(self, fmt: str = ".3g") -> str:
        """``Δ = −0.12 [−0.20, −0.04] (n = 20)``."""
        if self.n == 0:
            return "no pairs"
        if not math.isfinite(self.low):
            return f"Δ = {self.diff:{fmt}} (n = {self.n})"
        return f"Δ = {self.diff:{fmt}} [{self.low:{fmt}}, {self.high:{fmt}}] (n = {self.n})"


def _value(x: object) -> float:
    if x is None:
        return math.nan
    try:
        v = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return v


def paired(a: Sequence[object], b: Sequence[object], *, confidence: float = 0.95) -> Paired:
    """Compare two per-seed sequences (same seeds, same order); None/NaN entries drop the pair.

    Booleans count as 0/1, so a difference of ``docked`` is a difference of rates.
    """
    if len(a) != len(b):
        raise ValueError(f"paired sequences differ in length: {len(a)} and {len(b)}")
    x = np.array([_value(v) for v in a], dtype=np.float64)
    y = np.array([_value(v) for v in b], dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    if n == 0:
        return Paired(0, math.nan, math.nan, math.nan, math.nan, math.nan)
    d = x - y
    mean = float(d.mean())
    if n < 2:
        return Paired(n, float(x.mean()), float(y.mean()), mean, math.nan, math.nan)
    half = float(_st.t.ppf(0.5 + confidence / 2, n - 1) * d.std(ddof=1) / math.sqrt(n))
    return Paired(n, float(x.mean()), float(y.mean()), mean, mean - half, mean + half)


def paired_metrics(
    a: Sequence[dict], b: Sequence[dict], keys: Sequence[str]
) -> dict[str, Paired]:
    """`paired` for each metric key of two lists of per-seed metric dicts."""
    return {k: paired([m.get(k) for m in a], [m.get(k) for m in b]) for k in keys}
