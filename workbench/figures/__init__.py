"""Plotly figures of a mission result, in one style (no UI needed).

`mission_figures` builds every snapshot figure from a `MissionBatch`; each builder is
also usable alone:

* `figure_xy` — x(t), y(t) with the re-plan instants (paper Fig 7)
* `figure_snap_split` — |snap_xy| greedy vs naive (paper Fig 8), reference and flown on their own rows
* `figure_snap_paired` — greedy − naive aggregated snap over seeds, with its interval
* `figure_speed_paths` — the five leader speeds of paper Fig 6 overlaid
* `figure_relative` — distance to the docking point and relative speed
* `figure_limits` — tilt and thrust against the follower's limits
* `figure_scene3d` — the 3-D scene: tracks, hypotheses, candidate/selected paths, switches
* `figure_weights` — paths for sweeps of w1, w2 (paper Fig 3)
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from typing import TYPE_CHECKING

from workbench.figures import style as st
from workbench.figures.compare import Comparisons, comparison_runs, figure_snap_paired, figure_snap_split
from workbench.figures.mission_plots import figure_limits, figure_relative, figure_xy, run_series
from workbench.figures.paper import figure_speed_paths
from workbench.figures.scene3d import figure_scene3d
from workbench.figures.weights import corner_jump_study, figure_corner_jump, figure_weights

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from workbench.mission.runner import MissionBatch

FIGURE_TITLES: dict[str, str] = {
    "fig7_xy": "x(t), y(t) with and without re-planning (paper Fig 7)",
    "fig8_snap": "Snap magnitude, reference and flown, greedy vs naive (paper Fig 8)",
    "fig8_paired": "Greedy − naive aggregated snap over the same seeds, 95 % interval (paper Fig 8)",
    "fig6_speeds": "Five leader speeds with this planner (paper Fig 6)",
    "relative": "Relative distance and speed",
    "limits": "Tilt and thrust against limits",
    "scene3d": "3-D scene",
    "fig3_weights": "Weight study (paper Fig 3)",
}
"""Snapshot figure names (file stems) and their captions, in display order."""


def mission_figures(batch: "MissionBatch", others: Sequence["MissionBatch"] = (), *, run: int = 0,
                    comparisons: Comparisons | None = None) -> dict[str, "go.Figure"]:
    """Every snapshot figure of one mission, keyed as `FIGURE_TITLES`.

    Args:
        batch: The mission.
        others: The same scenario and seed flown with other strategies (naive for the
            snap comparison, no-replan for Fig 7's comparison); may be empty.
        run: Which run of the batch.
        comparisons: The paired-seed and Fig 6 runs (`comparison_runs`); their figures
            are empty without them.
    """
    comp = comparisons or Comparisons(others=list(others))
    others = list(others) or comp.others
    return {
        "fig7_xy": figure_xy(batch, others, run=run),
        "fig8_snap": figure_snap_split(batch, others, run=run),
        "fig8_paired": figure_snap_paired(comp.paired),
        "fig6_speeds": figure_speed_paths(comp.speeds),
        "relative": figure_relative(batch, run=run),
        "limits": figure_limits(batch, run=run),
        "scene3d": figure_scene3d(batch, run=run),
        "fig3_weights": figure_weights(batch.scenario),
    }


PANEL_TITLES: dict[str, str] = {
    "xy": "Position vs time, with and without re-planning (Fig 7)",
    "snap": "Snap: reference and flown, greedy vs naive (Fig 8)",
    "relative": "Relative distance and speed",
    "limits": "Tilt and thrust vs limits",
    "paired": "Greedy − naive snap over the same seeds (Fig 8)",
    "speeds": "Five leader speeds, this planner (Fig 6)",
    "weights": "Weight study from this start (Fig 3)",
}
"""The UI panel's figures (keys of `panel_figures`) and their short titles."""
PANEL_TABS: dict[str, tuple[str, ...]] = {
    "Plots": ("xy", "snap", "relative", "limits"),
    "Paper": ("paired", "speeds", "weights"),
}
"""Which panel tab shows which figure."""


def panel_figures(batch: "MissionBatch", others: Sequence["MissionBatch"] = (), *, validate: bool = False,
                  comparisons: Comparisons | None = None, previous: "MissionBatch | None" = None,
                  keys: Sequence[str] | None = None) -> dict[str, "go.Figure"]:
    """The UI panel's figures, keyed as `PANEL_TITLES`: the snapshot's figures, laid out narrow.

    Args:
        batch: The mission.
        others: The same scenario flown with other strategies (may be empty).
        validate: Let plotly validate every property (10x slower; the UI rebuilds these
            on every change, so it skips it; the tests validate).
        comparisons: The paired-seed and Fig 6 runs (their figures are empty without them).
        previous: The mission shown before the last change (a faint line in Fig 7).
        keys: Build only these figures (default: all).
    """
    comp = comparisons or Comparisons(others=list(others))
    others = list(others) or comp.others
    build = {
        "xy": lambda: figure_xy(batch, others, previous=previous),
        "snap": lambda: figure_snap_split(batch, others),
        "relative": lambda: figure_relative(batch),
        "limits": lambda: figure_limits(batch),
        "paired": lambda: figure_snap_paired(comp.paired),
        "speeds": lambda: figure_speed_paths(comp.speeds),
        "weights": lambda: figure_weights(batch.scenario),
    }
    out = {}
    with contextlib.ExitStack() as stack:
        if not validate:
            stack.enter_context(st.unvalidated())
        for key, make in build.items():
            if keys is not None and key not in keys:
                continue
            with st.panel(PANEL_TITLES[key]):
                out[key] = make()
    return out


__all__ = [
    "FIGURE_TITLES",
    "PANEL_TABS",
    "PANEL_TITLES",
    "Comparisons",
    "comparison_runs",
    "figure_snap_paired",
    "figure_snap_split",
    "figure_speed_paths",
    "corner_jump_study",
    "figure_corner_jump",
    "figure_limits",
    "figure_relative",
    "figure_scene3d",
    "figure_weights",
    "figure_xy",
    "mission_figures",
    "panel_figures",
    "run_series",
]
