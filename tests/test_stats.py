"""Paired comparisons against scipy's own paired t-test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from workbench.stats import paired, paired_metrics


def test_paired_interval_matches_scipys_paired_t_test() -> None:
    rng = np.random.default_rng(4)
    a = rng.normal(1.0, 0.3, 25)
    b = a - 0.1 + rng.normal(0.0, 0.05, 25)
    p = paired(list(a), list(b))
    ci = stats.ttest_rel(a, b).confidence_interval(0.95)
    assert p.n == 25 and p.diff == pytest.approx(float(np.mean(a - b)))
    assert (p.low, p.high) == pytest.approx((ci.low, ci.high), rel=1e-10)


def test_missing_values_drop_the_pair_and_booleans_are_rates() -> None:
    p = paired([1.0, None, 3.0, math.nan], [0.5, 2.0, 1.0, 1.0])
    assert p.n == 2 and p.diff == pytest.approx(1.25)
    q = paired([True, True, False, True], [False, True, False, False])
    assert q.diff == pytest.approx(0.5)
    assert paired([None], [1.0]).n == 0 and paired([None], [1.0]).text() == "no pairs"
    with pytest.raises(ValueError, match="length"):
        paired([1.0], [1.0, 2.0])


def test_paired_metrics_per_key() -> None:
    a: list[dict] = [{"x": 1.0, "y": None}, {"x": 2.0, "y": 1.0}]
    b: list[dict] = [{"x": 0.0, "y": 0.0}, {"x": 1.0, "y": 3.0}]
    out = paired_metrics(a, b, ["x", "y"])
    assert out["x"].diff == 1.0 and out["y"].n == 1 and out["y"].diff == -2.0
    assert out["x"].as_dict()["n"] == 2
