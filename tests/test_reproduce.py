"""`workbench reproduce`: the report's table holds every experiment, with numbers from the run."""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import tempfile
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.reproduce import LITERAL_SEPARATIONS, PAPER, ROW_KEYS

SEEDS = 3
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


class _Table(HTMLParser):
    """Rows of ``#report-table`` as {data-key: [cell texts]}."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: dict[str, list[str]] = {}
        self.order: list[str] = []
        self._key: str | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        key = a.get("data-key")
        if tag == "tr" and key:
            self._key = key
            self.rows[key] = []
            self.order.append(key)
        elif tag == "td" and self._key is not None:
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "td" and self._key is not None and self._cell is not None:
            self.rows[self._key].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr":
            self._key = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def report() -> Iterator[tuple[Path, int, str]]:
    with tempfile.TemporaryDirectory(prefix="wb-reproduce-") as tmp:
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = main(["reproduce", "--out", tmp, "--seeds", str(SEEDS)])
        yield Path(tmp), rc, err.getvalue()


def _close(shown: float, value: float) -> bool:
    """``shown`` is ``value`` printed to three significant digits (or exactly, for counts)."""
    return math.isclose(shown, value, rel_tol=6e-3, abs_tol=1e-9)


def test_report_table_has_every_row_with_the_runs_numbers(report: tuple[Path, int, str]) -> None:
    out, rc, err = report
    assert rc in (0, 1), err
    assert "reproducing the paper" in err and "100%" in err  # the progress bar
    data = json.loads((out / "report.json").read_text())
    assert data["seeds"] == SEEDS and data["seed_list"] == list(range(SEEDS))
    table = _Table()
    table.feed((out / "report.html").read_text(encoding="utf-8"))
    assert table.order == list(ROW_KEYS)
    assert [r["key"] for r in data["rows"]] == list(ROW_KEYS)
    for row in data["rows"]:
        figure, quantity, paper, ours, note = table.rows[row["key"]]
        assert (figure, paper, ours) == (row["figure"], row["paper"], row["ours"]), row["key"]
        shown = [float(x) for x in NUMBER.findall(ours)]
        assert len(shown) == len(row["numbers"]), (row["key"], ours, row["numbers"])
        for s, v in zip(shown, row["numbers"]):
            assert _close(s, v), (row["key"], ours, row["numbers"])
        assert note, row["key"]
    rows = {r["key"]: r for r in data["rows"]}
    # the paper's own quoted values, and nothing else typed in
    assert rows["fig8_snap_flown"]["paper"] == f"{PAPER['fig8_snap_greedy']:g} vs {PAPER['fig8_snap_naive']:g}"
    assert rows["fig8_ratio"]["paper"] == f"{0.125 / 0.185:.3f}"


def test_report_numbers_come_from_the_run(report: tuple[Path, int, str]) -> None:
    from workbench.mission import run_missions
    from workbench.planning import plan_interception
    from workbench.scenario import Scenario

    out, _, _ = report
    data = json.loads((out / "report.json").read_text())
    rows = {r["key"]: r for r in data["rows"]}
    seeds = np.arange(SEEDS)
    # Fig 8: the greedy and naive snaps are the missions' own metrics
    sc8 = Scenario.load("paper_fig8_selection")
    for k, strategy in ((0, "greedy"), (2, "naive")):
        b = run_missions(sc8.set("mission", "strategy", strategy), seeds)
        vals = [m["snap_xy_flown"] for m in b.metrics]
        assert rows["fig8_snap_flown"]["values"][strategy] == pytest.approx(vals, rel=1e-12)
        assert rows["fig8_snap_flown"]["numbers"][k] == pytest.approx(np.mean(vals), rel=1e-12)
    # Fig 7: with re-planning docks; without it misses more
    r7, n7 = rows["fig7_miss_replan"]["values"], rows["fig7_miss_no_replan"]["values"]
    assert np.mean(r7["closest_approach"]) < np.mean(n7["closest_approach"])
    # Fig 5: the ideal mission's time to dock
    sc5 = Scenario.load("paper_fig5_ideal")
    m5 = run_missions(sc5).metrics[0]
    assert m5["docked"] and rows["fig5_docking"]["numbers"][0] == pytest.approx(m5["time_to_dock"], rel=1e-12)
    # Fig 6: t_f does not depend on V from one start (Galilean invariance), and the report says why
    assert rows["fig6_tf_same_start"]["numbers"][1] < 1e-9
    assert "Galilean" in rows["fig6_tf_same_start"]["note"]
    assert "Galilean" in (out / "report.html").read_text(encoding="utf-8")
    # Fig 3: smooth at w1 = w2
    assert abs(rows["fig3_smooth"]["numbers"][0]) < 1e-9
    # the corrected optimum beats the paper-literal path on the paper's functional, at every separation
    for d in LITERAL_SEPARATIONS:
        v = rows[f"literal_cost_{int(d)}m"]["values"]
        assert v["j_literal"] is not None and v["j_star"] < v["j_literal"]
        assert v["j_star_quadrature"] == pytest.approx(v["j_star"], rel=1e-6)
    plan = plan_interception([-3.0, -4.0, 10.0], np.array([[0.0, 0.0, 10.0]]), np.array([[4.0, 0.0, 0.0]]),
                             w1=1.5, w2=1.8, r_s=1.5)
    assert rows["literal_cost_5m"]["values"]["j_star"] == pytest.approx(float(plan.cost[0]), rel=1e-12)


def test_report_figures_and_offline_page(report: tuple[Path, int, str]) -> None:
    out, rc, _ = report
    data = json.loads((out / "report.json").read_text())
    assert data["figures"]
    for name in data["figures"]:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert (out / "figures" / "plotly.min.js").is_file()
    if rc == 0:  # Chromium present: PNG and SVG of every figure
        assert data["image_error"] is None
        assert sum(n.endswith(".png") for n in data["figures"]) == sum(n.endswith(".html") for n in data["figures"])
    text = (out / "report.html").read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\bsrc\s*=\s*[\"']?\s*(?:https?:)?//", text, re.I)
    assert text.count('class="plotly-graph-div"') == sum(n.endswith(".html") for n in data["figures"])


def test_reproduce_rejects_bad_seeds(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--out", "/tmp/unused-wb-report", "--seeds", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--seeds" in err[0]
