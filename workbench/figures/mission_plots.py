"""Time-series figures of a mission (pure functions of a `MissionBatch`, run 0 by default).

Every number drawn comes from the headless core: the flight log, the plans flown
(`MissionBatch.path_times`/`paths`) and `workbench.mission.metrics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench import GRAVITY
from workbench.figures import style as st
from workbench.figures.paths import positions

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from workbench.mission.runner import MissionBatch


def run_series(batch: "MissionBatch", run: int = 0) -> dict[str, np.ndarray]:
    """The flown rows of one run: time (s), states, commands, distance (m) and relative speed (m/s)."""
    log = batch.log
    rows = log.valid[run]
    off = np.asarray(batch.scenario.planner.docking_offset, dtype=np.float64)
    fp, lp = log.follower_p[run, rows], log.leader_p[run, rows]
    fv, lv = log.follower_v[run, rows], log.leader_v[run, rows]
    return {
        "time": log.time[run, rows], "follower_p": fp, "follower_v": fv, "follower_q": log.follower_q[run, rows],
        "follower_a": log.follower_a[run, rows], "leader_p": lp, "leader_v": lv, "leader_q": log.leader_q[run, rows],
        "ref_p": log.ref_p[run, rows], "thrust": log.thrust[run, rows], "tilt": log.tilt[run, rows],
        "tilt_cmd": log.tilt_cmd[run, rows], "phase": log.phase[run, rows],
        "distance": np.linalg.norm(fp - (lp + off), axis=1), "rel_speed": np.linalg.norm(fv - lv, axis=1),
    }


def _at(t: np.ndarray, values: np.ndarray, when: np.ndarray) -> np.ndarray:
    """``values`` (rows of the log) at the log rows nearest to the instants ``when``."""
    if not len(t):
        return np.zeros((0,) + values.shape[1:])
    idx = np.clip(np.searchsorted(t, np.asarray(when) - 1e-9), 0, len(t) - 1)
    return values[idx]


def _strategy(batch: "MissionBatch") -> str:
    return batch.scenario.mission.strategy


def figure_xy(batch: "MissionBatch", others: Sequence["MissionBatch"] = (), *, run: int = 0,
              previous: "MissionBatch | None" = None) -> "go.Figure":
    """x(t) and y(t) of follower and leader with the re-plan instants (paper Fig 7).

    Args:
        batch: The mission.
        others: The same scenario flown with other strategies; a ``no-replan`` one is
            drawn dashed for the paper's with/without re-planning comparison.
        run: Which run of the batch.
        previous: The mission shown before the last change (drawn faint grey), if any.
    """
    s = run_series(batch, run)
    t = s["time"]
    times = np.asarray(batch.path_times[run])
    label = "follower" if _strategy(batch) != "no-replan" else "follower, no re-planning"
    data: list[dict[str, Any]] = []
    compare = [b for b in others if _strategy(b) == "no-replan" and _strategy(batch) != "no-replan"]
    # the comparison flies until the time limit; show it over the mission's own span and a bit
    t_show = 1.3 * float(t[-1]) if len(t) else math.inf
    series = [run_series(b, run) for b in compare]
    # the leader flies the same line whatever the follower does: draw it as far as any run shows
    lead = max([s, *series], key=lambda x: float(np.sum(x["time"] <= t_show)))
    lkeep = lead["time"] <= t_show
    for row, k in ((1, 0), (2, 1)):
        first = row == 1
        data.append(st.line(lead["time"][lkeep], lead["leader_p"][lkeep, k], "leader", st.LEADER, row=row,
                            legend=first, group="L"))
        data.append(st.line(t, s["ref_p"][:, k], "reference (plan in force)", st.PLAN, width=1.4, dash="dot",
                            row=row, legend=first, group="R"))
        if previous is not None:
            ps = run_series(previous, run)
            data.append(st.line(ps["time"], ps["follower_p"][:, k], "previous run (before the last change)",
                                "#b0b0b0", width=1.4, row=row, legend=first, group="G"))
        data.append(st.line(t, s["follower_p"][:, k], label, st.FOLLOWER, row=row, legend=first, group="F"))
        for c in series:
            keep = c["time"] <= t_show
            data.append(st.line(c["time"][keep], c["follower_p"][keep, k], "follower, no re-planning",
                                st.NO_REPLAN, dash="dash", row=row, legend=first, group="N"))
        if len(times):
            data.append(st.markers(times, _at(t, s["follower_p"][:, k], times), "re-plan (new path)", "#111111",
                                   size=9, row=row, legend=first, group="P"))
    layout = st.stacked_layout(title="Position vs time with re-plan instants (paper Fig 7)",
                               ylabels=["x (m)", "y (m)"])
    return st.figure(data, layout)


def figure_relative(batch: "MissionBatch", *, run: int = 0) -> "go.Figure":
    """Distance to the docking point and relative speed, with R_s, r_dock, √w1 and √w2 marked."""
    s = run_series(batch, run)
    t = s["time"]
    sc = batch.scenario
    t0, t1 = (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)
    data = [
        st.line(t, s["distance"], "distance to docking point", st.FOLLOWER),
        st.hline(t0, t1, sc.planner.r_s, f"R_s = {sc.planner.r_s:g} m", color=st.LEADER),
        st.hline(t0, t1, sc.mission.r_dock, f"r_dock = {sc.mission.r_dock:g} m", color=st.PLAN, dash="dot"),
        st.line(t, s["rel_speed"], "relative speed", st.NAIVE, row=2),
        st.hline(t0, t1, math.sqrt(sc.planner.w1), f"√w1 = {math.sqrt(sc.planner.w1):.2f} m/s",
                 row=2, color=st.SWITCH, dash="dot"),
        st.hline(t0, t1, math.sqrt(sc.planner.w2), f"√w2 = {math.sqrt(sc.planner.w2):.2f} m/s",
                 row=2, color=st.PLAN, dash="dash"),
    ]
    layout = st.stacked_layout(title="Relative distance and relative speed",
                               ylabels=["distance (m)", "relative speed (m/s)"])
    layout["yaxis"]["rangemode"] = layout["yaxis2"]["rangemode"] = "tozero"
    return st.figure(data, layout)


def figure_limits(batch: "MissionBatch", *, run: int = 0) -> "go.Figure":
    """Follower tilt (actual and commanded) and thrust against the vehicle's limits."""
    s = run_series(batch, run)
    t = s["time"]
    f = batch.scenario.follower
    t0, t1 = (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)
    weight = f.mass * GRAVITY
    data = [
        st.line(t, np.degrees(s["tilt"]), "tilt", st.FOLLOWER),
        st.line(t, np.degrees(s["tilt_cmd"]), "tilt, commanded", st.LEADER, width=1.3, dash="dot"),
        st.hline(t0, t1, f.max_tilt_deg, f"tilt limit {f.max_tilt_deg:g}°"),
        st.line(t, s["thrust"], "thrust, commanded", st.PLAN, row=2),
        st.hline(t0, t1, f.thrust_to_weight * weight, f"thrust limit {f.thrust_to_weight * weight:.1f} N", row=2,
                 color="#8b0000"),
        st.hline(t0, t1, weight, f"hover (m g = {weight:.2f} N)", row=2, color="#555555", dash="dot"),
    ]
    layout = st.stacked_layout(title="Tilt and thrust against the follower's limits",
                               ylabels=["tilt (deg)", "thrust (N)"])
    layout["yaxis"]["rangemode"] = layout["yaxis2"]["rangemode"] = "tozero"
    return st.figure(data, layout)


def flown_plans(batch: "MissionBatch", *, run: int = 0, n: int = 40) -> np.ndarray:
    """Each flown plan from when it took effect until docking, m, (P, n, 3)."""
    from workbench.planning.reference import I_TF

    p = batch.paths[run]
    if not len(p):
        return np.zeros((0, n, 3))
    u = np.linspace(0.0, 1.0, n)[None, :]
    return positions(p, u * p[:, I_TF, None])
