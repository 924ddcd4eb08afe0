"""Figures for `workbench reproduce`: the paper's experiments summarised over runs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.figures import style as st
from workbench.figures.mission_plots import flown_plans, run_series
from workbench.figures.paths import samples, switch_points

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from workbench.mission.runner import MissionBatch


def figure_snap_seeds(per_seed: Mapping[str, Sequence[float]], seeds: Sequence[int] | np.ndarray, *,
                      paper: Mapping[str, float] | None = None) -> "go.Figure":
    """Aggregated |snap_xy| (time-mean, m/s⁴) per seed and strategy, with the paper's values dashed."""
    data: list[dict[str, Any]] = []
    labels = [str(int(s)) for s in seeds]
    for name, vals in per_seed.items():
        color = st.STRATEGY.get(name, "#333333")
        data.append({"type": "bar", "x": labels, "y": list(vals), "name": f"{name} (mean {np.mean(vals):.3g})",
                     "marker": {"color": color}})
    layout = st.base_layout(title="Aggregated snap per seed, greedy vs naive (paper Fig 8)", height=420,
                            hover="closest")
    layout.update(barmode="group", xaxis=st.axis("seed", type="category"),
                  yaxis=st.axis("time-mean |snap_xy| (m/s⁴)", rangemode="tozero"))
    if paper:
        shapes, notes = [], []
        for name, v in paper.items():
            shapes.append({"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": v, "y1": v,
                           "line": {"color": st.STRATEGY.get(name, "#333"), "dash": "dash", "width": 1.5}})
            notes.append({"xref": "paper", "x": 1.0, "y": v, "xanchor": "right", "yanchor": "bottom",
                          "text": f"paper, {name}: {v:g}", "showarrow": False, "font": {"size": 11}})
        layout.update(shapes=shapes, annotations=notes)
    return st.figure(data, layout)


def figure_speed_paths(batches: Sequence["MissionBatch"], *, run: int = 0) -> "go.Figure":
    """Flown tracks and first plans in the xy plane for the five leader speeds (paper Fig 6)."""
    data: list[dict[str, Any]] = []
    for k, b in enumerate(batches):
        color = st.SEQUENCE[k % len(st.SEQUENCE)]
        v = float(np.linalg.norm(b.scenario.leader.velocity))
        s = run_series(b, run)
        group = f"v{k}"
        data.append(st.line(s["leader_p"][:, 0], s["leader_p"][:, 1], f"V = {v:g} m/s: leader", color, width=1.2,
                            dash="dot", group=group))
        data.append(st.line(s["follower_p"][:, 0], s["follower_p"][:, 1], f"V = {v:g} m/s: follower (flown)", color,
                            group=group))
        if len(b.paths[run]):
            first = b.paths[run][:1]
            pts = samples(first, 60)[0]
            data.append(st.line(pts[:, 0], pts[:, 1], f"V = {v:g} m/s: plan at t = 0", color, width=1.2,
                                dash="dash", group=group, legend=False))
            sw, has = switch_points(first)
            if has[0]:
                data.append(st.markers(sw[:, 0], sw[:, 1], "phase switch (plan at t = 0)", color, size=10,
                                       symbol="diamond", group=group, legend=False))
        data.append(st.markers(s["follower_p"][:1, 0], s["follower_p"][:1, 1], "follower start", color, size=9,
                               symbol="square", group=group, legend=False))
    data.append(st.markers([None], [None], "phase switch of the plan at t = 0", "#444444", size=10,
                           symbol="diamond"))
    layout = st.base_layout(title="Docking at five leader speeds from different starts (paper Fig 6)",
                            height=560, hover="closest")
    layout["legend"].update(orientation="v", x=1.02, y=1.0, yanchor="top")
    layout["margin"].update(r=260, t=60)
    layout.update(xaxis=st.axis("x (m)"), yaxis=st.axis("y (m)", scaleanchor="x", scaleratio=1))
    return st.figure(data, layout)


def figure_tf_speed(speeds: Sequence[float], tf_paper_starts: Sequence[float], tf_same_start: Sequence[float],
                    separations: Sequence[float], flown: Sequence[float | None]) -> "go.Figure":
    """Planned t_f (s) against leader speed: the paper's starts vs one fixed start (Galilean invariance)."""
    sep_text = [f"|e0| = {d:.2f} m" for d in separations]
    data = [
        st.line(list(speeds), list(tf_paper_starts), "planned t_f, paper's starts (label: separation)", st.FOLLOWER,
                mode="lines+markers+text", text=sep_text, textposition="top center", marker={"size": 9}),
        st.line(list(speeds), [None if f is None else f for f in flown], "flown time to dock, paper's starts",
                st.NAIVE, dash="dot", mode="lines+markers", marker={"size": 8}),
        st.line(list(speeds), list(tf_same_start), "planned t_f, one start for every speed", st.LEADER, dash="dash",
                mode="lines+markers", marker={"size": 9, "symbol": "square"}),
    ]
    layout = st.base_layout(title="Docking time against leader speed (paper Fig 6): t_f follows separation, not V",
                            height=440, hover="closest")
    layout.update(xaxis=st.axis("leader speed V (m/s)", dtick=1), yaxis=st.axis("time (s)", rangemode="tozero"))
    return st.figure(data, layout)


def figure_literal_cost(separations: Sequence[float], corrected: Sequence[float],
                        literal: Sequence[float | None]) -> "go.Figure":
    """The paper's functional J on the corrected optimum and on the paper-literal path, against separation."""
    data = [
        st.line(list(separations), list(corrected), "corrected planner, J*", st.PLAN, mode="lines+markers",
                marker={"size": 9}),
        st.line(list(separations), list(literal), "paper-literal path (eqs 9–14, typos fixed), J", st.PAPER,
                dash="dash", mode="lines+markers", marker={"size": 9, "symbol": "x"}),
    ]
    layout = st.base_layout(title="Cost on the paper's functional: corrected optimum vs paper-literal path",
                            height=420, hover="x unified")
    layout.update(xaxis=st.axis("initial separation |e0| (m)"), yaxis=st.axis("J (functional value)",
                                                                             rangemode="tozero"))
    return st.figure(data, layout)


def figure_ideal_xy(batch: "MissionBatch", *, run: int = 0) -> "go.Figure":
    """Ideal docking (paper Fig 5) from above: leader, flown track and every plan flown."""
    s = run_series(batch, run)
    plans = flown_plans(batch, run=run)
    x, y, _ = st.polylines(plans)
    data = [
        st.line(s["leader_p"][:, 0], s["leader_p"][:, 1], "leader", st.LEADER, width=3),
        st.line(x, y, f"plans flown ({len(plans)})", st.PLAN, width=1.2, dash="dot"),
        st.line(s["follower_p"][:, 0], s["follower_p"][:, 1], "follower (flown)", st.FOLLOWER, width=3),
    ]
    if len(batch.paths[run]):
        sw, has = switch_points(batch.paths[run][:1])
        if has[0]:
            data.append(st.markers(sw[:, 0], sw[:, 1], "phase switch (first plan)", st.SWITCH, size=11,
                                   symbol="diamond"))
    layout = st.base_layout(title="Ideal docking, leader known exactly (paper Fig 5), top view", height=440,
                            hover="closest")
    layout.update(xaxis=st.axis("x (m)"), yaxis=st.axis("y (m)", scaleanchor="x", scaleratio=1))
    return st.figure(data, layout)
