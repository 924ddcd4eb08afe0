"""The weight study of paper Fig 3: paths for sweeps of w1 and w2, and the corner velocity jump.

Paths are planned with the corrected closed form (`workbench.planning.plan_interception`)
from the scenario's start geometry with the leader's state known exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.figures import style as st
from workbench.figures.paths import samples, switch_points

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from workbench.planning import InterceptionPlan
    from workbench.scenario import Scenario

SWEEP_VALUES = (0.5, 1.0, 1.8, 3.0, 5.0)
"""Default values of the swept weight, m²/s² (a weight is a squared relative speed)."""


def plan_from_start(scenario: "Scenario", *, w1: Sequence[float], w2: Sequence[float]) -> list["InterceptionPlan"]:
    """One plan per (w1, w2) pair from the scenario's start to its exact leader."""
    from workbench.mission.runner import follower_limits
    from workbench.planning import plan_interception

    p = scenario.planner
    lead = np.asarray(scenario.leader.start, dtype=np.float64)[None, :]
    vel = np.asarray(scenario.leader.velocity, dtype=np.float64)[None, :]
    return [
        plan_interception(scenario.follower.start, lead, vel, w1=a, w2=b, r_s=p.r_s, q=p.q, approach=p.approach,
                          docking_offset=p.docking_offset, follower_velocity=scenario.follower.velocity,
                          limits=follower_limits(scenario))
        for a, b in zip(w1, w2)
    ]


def weight_sweeps(scenario: "Scenario", values: Sequence[float] = SWEEP_VALUES) -> dict[str, list[tuple[float, float]]]:
    """The paper's three cases as (w1, w2) lists: a) w1 = w2, b) w1 fixed, c) w2 fixed."""
    w1, w2 = scenario.planner.w1, scenario.planner.w2
    return {
        "a) w1 = w2 varied": [(v, v) for v in values],
        f"b) w1 = {w1:g}, w2 varied": [(w1, v) for v in values],
        f"c) w2 = {w2:g}, w1 varied": [(v, w2) for v in values],
    }


def figure_weights(scenario: "Scenario", values: Sequence[float] = SWEEP_VALUES) -> "go.Figure":
    """Paths in the xy plane for the three weight sweeps of paper Fig 3 (corrected planner).

    Markers show each path's phase switch (circle) and docking point (star); the legend
    gives each path's weights and its corner relative-velocity jump.
    """
    sweeps = weight_sweeps(scenario, values)
    name = scenario.name or "scenario"
    layout = st.grid_layout(title=f"Weight study (paper Fig 3) — paths from the start of '{name}'",
                            titles=list(sweeps), xlabel="x (m)", ylabel="y (m)", height=470)
    data: list[dict[str, Any]] = []
    lead = np.asarray(scenario.leader.start, dtype=np.float64)
    vel = np.asarray(scenario.leader.velocity, dtype=np.float64)
    start = np.asarray(scenario.follower.start, dtype=np.float64)
    for panel, (label, pairs) in enumerate(sweeps.items(), start=1):
        first = panel == 1
        plans = plan_from_start(scenario, w1=[a for a, _ in pairs], w2=[b for _, b in pairs])
        t_end = max(float(p.t_f[0]) for p in plans)
        track = lead[None, :] + vel[None, :] * np.array([0.0, t_end])[:, None]
        data.append(st.line(track[:, 0], track[:, 1], "leader track", st.LEADER, width=3, row=panel,
                            legend=first, group="L"))
        swept = 0 if label.startswith("c") else 1  # which weight of the pair varies (a: both)
        for k, ((a, b), plan) in enumerate(zip(pairs, plans)):
            color = st.SEQUENCE[(k + 2) % len(st.SEQUENCE)]
            assert plan.packed is not None  # planned with paths
            pts = samples(plan.packed, 60)[0]
            jump = float(plan.corner_speed_jump[0])
            hover = (f"w1 = {a:g}, w2 = {b:g} m²/s²<br>t_i = {float(plan.t_i[0]):.2f} s, "
                     f"t_f = {float(plan.t_f[0]):.2f} s<br>corner jump {jump:.2f} m/s<extra></extra>")
            data.append(st.line(pts[:, 0], pts[:, 1], f"swept weight = {(a, b)[swept]:g} m²/s²", color,
                                row=panel, width=2.0, legend=first, group=f"v{k}", hovertemplate=hover))
            sw, has = switch_points(plan.packed)
            if has[0]:
                data.append(st.markers(sw[:, 0], sw[:, 1], "phase switch", color, size=8, symbol="circle",
                                       row=panel, legend=False, hovertemplate=hover))
            data.append(st.markers(pts[-1:, 0], pts[-1:, 1], "docking point", color, size=11, symbol="star",
                                   row=panel, legend=False, hovertemplate=hover))
        data.append(st.markers([start[0]], [start[1]], "follower start", st.FOLLOWER, size=10, symbol="square",
                               row=panel, legend=first, group="S"))
    # legend keys for the per-path markers (drawn in each path's colour)
    data.append(st.markers([None], [None], "phase switch (t_i)", "#444444", size=8, symbol="circle"))
    data.append(st.markers([None], [None], "docking point (t_f)", "#444444", size=11, symbol="star"))
    return st.figure(data, layout)


def corner_jump_study(scenario: "Scenario", diffs: Sequence[float] = (-1.2, -0.6, -0.3, 0.0, 0.3, 0.6, 1.2, 2.4)
                      ) -> list[dict[str, float]]:
    """Corner relative-velocity jump at t_i against w1 − w2 (w2 held at the scenario's value).

    Returns one dict per difference with ``w1``, ``w2``, ``w1_minus_w2`` (m²/s²),
    ``corner_speed_jump`` (m/s, from the planner), ``sqrt_w1_minus_sqrt_w2`` (m/s, the
    closed-form value when the approach is along u0) and ``t_i``, ``t_f`` (s).
    """
    w2 = scenario.planner.w2
    w1s = [w2 + d for d in diffs if w2 + d > 0.0]
    plans = plan_from_start(scenario, w1=w1s, w2=[w2] * len(w1s))
    return [
        {"w1": a, "w2": w2, "w1_minus_w2": a - w2, "corner_speed_jump": float(p.corner_speed_jump[0]),
         "sqrt_w1_minus_sqrt_w2": abs(math.sqrt(a) - math.sqrt(w2)), "t_i": float(p.t_i[0]), "t_f": float(p.t_f[0])}
        for a, p in zip(w1s, plans)
    ]


def figure_corner_jump(rows: Sequence[dict[str, float]]) -> "go.Figure":
    """The corner jump (m/s) against w1 − w2 (m²/s²): zero only at w1 = w2 (paper §IV Discussion)."""
    x = [r["w1_minus_w2"] for r in rows]
    data = [
        st.line(x, [r["sqrt_w1_minus_sqrt_w2"] for r in rows], "|√w1 − √w2| (closed form)", st.LEADER, dash="dash"),
        st.markers(x, [r["corner_speed_jump"] for r in rows], "planner's corner jump", st.FOLLOWER, size=10,
                   symbol="circle"),
    ]
    layout = st.base_layout(title="Relative-velocity jump at the phase switch vs w1 − w2 (paper Fig 3)",
                            height=420, hover="closest")
    layout.update(xaxis=st.axis("w1 − w2 (m²/s²)"), yaxis=st.axis("corner speed jump (m/s)", rangemode="tozero"))
    return st.figure(data, layout)
