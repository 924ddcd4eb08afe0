"""Plotly figures and text readouts of a mission, for the workbench panel.

Pure functions of a `MissionBatch` (run 0 unless told otherwise): no viser here, so a
report or export module can reuse them.  Every number shown comes from the headless
core (the flight log, the metrics, `workbench.mission.metrics`); this module only
arranges it.  `path_positions` evaluates packed plans (layout in
`workbench.planning.reference`) for many paths at once, in numpy.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from workbench import GRAVITY
from workbench.mission.metrics import flown_snap_xy, reference_snap_xy
from workbench.planning.reference import I_C, I_SQRTQ, I_T0, I_TF, I_TI, S_D0, S_P2, S_S, S_UHAT, S_V, S_V2

if TYPE_CHECKING:  # plotly is imported lazily: building the first figure costs ~0.5 s
    import plotly.graph_objects as go

    from workbench.mission.runner import MissionBatch

FOLLOWER_COLOR = "#e8710a"
LEADER_COLOR = "#1f6fd1"
NAIVE_COLOR = "#8e44ad"
LIMIT_COLOR = "#c0392b"
REPLAN_COLOR = "rgba(90,90,90,0.45)"


# --- packed paths, vectorised ----------------------------------------------------------


def path_positions(paths: np.ndarray, t_rel: np.ndarray) -> np.ndarray:
    """Positions on packed paths at times relative to each path's start, m.

    Args:
        paths: Packed paths, (P, PATH_SIZE).
        t_rel: Times after each path's ``t0``, s, (P, S) (negative values clamp to 0).

    Returns:
        World positions, (P, S, 3); after ``t_f`` the docking point.
    """
    p = np.asarray(paths, dtype=np.float64)
    t = np.maximum(np.asarray(t_rel, dtype=np.float64), 0.0)[:, :, None]
    t_i = p[:, None, I_TI, None]
    t_f = p[:, None, I_TF, None]
    dock = p[:, None, S_D0] + p[:, None, S_V] * t
    with np.errstate(over="ignore", invalid="ignore"):
        e1 = p[:, None, S_S] + p[:, None, S_UHAT] * p[:, None, I_C, None] * np.sinh(
            p[:, None, I_SQRTQ, None] * (t_i - t)
        )
    e2 = p[:, None, S_P2] + p[:, None, S_V2] * (t - t_i)
    e = np.where(t < t_i, e1, np.where(t < t_f, e2, 0.0))
    return dock + e


def path_samples(paths: np.ndarray, n: int = 32) -> np.ndarray:
    """Points along each packed path from its start to docking, m, (P, n, 3).

    Phase 1 (curved) gets ``n - 1`` points uniform in time; phase 2 is a straight line
    in the world frame (both the docking point and the offset move linearly), so its
    end point alone completes it.
    """
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    u = np.linspace(0.0, 1.0, n - 1)[None, :]
    t = np.concatenate([u * p[:, I_TI, None], p[:, I_TF, None]], axis=1)
    return path_positions(p, t)


def switch_points(paths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phase-switch point of each packed path (m, (P, 3)) and whether it has one (P,)."""
    p = np.asarray(paths, dtype=np.float64).reshape(-1, paths.shape[-1])
    pts = path_positions(p, p[:, I_TI, None])[:, 0]
    return pts, p[:, I_TI] > 0.0


def segments(points: np.ndarray) -> np.ndarray:
    """Polylines (..., S, 3) → line segments (N, 2, 3) for viser's ``add_line_segments``."""
    pts = np.asarray(points)
    if pts.ndim == 2:
        pts = pts[None]
    seg = np.stack([pts[:, :-1], pts[:, 1:]], axis=2)
    return seg.reshape(-1, 2, 3)


# --- the run's series --------------------------------------------------------------------


def run_series(batch: "MissionBatch", run: int = 0) -> dict[str, np.ndarray]:
    """The flown rows of one run: time, states, commands, relative distance and speed."""
    log = batch.log
    rows = log.valid[run]
    off = np.asarray(batch.scenario.planner.docking_offset, dtype=np.float64)
    fp, lp = log.follower_p[run, rows], log.leader_p[run, rows]
    fv, lv = log.follower_v[run, rows], log.leader_v[run, rows]
    return {
        "time": log.time[run, rows],
        "follower_p": fp,
        "follower_v": fv,
        "follower_q": log.follower_q[run, rows],
        "follower_a": log.follower_a[run, rows],
        "leader_p": lp,
        "leader_v": lv,
        "leader_q": log.leader_q[run, rows],
        "thrust": log.thrust[run, rows],
        "tilt": log.tilt[run, rows],
        "distance": np.linalg.norm(fp - (lp + off), axis=1),
        "rel_speed": np.linalg.norm(fv - lv, axis=1),
    }


def _stacked_layout(*, title: str, top: str, bottom: str, height: int = 340) -> dict[str, Any]:
    """A two-row layout sharing the time axis (built directly: `make_subplots` is slow)."""
    layout = _base_layout(title=title, height=height)
    layout.update(
        xaxis={"anchor": "y", "domain": [0.0, 1.0], "matches": "x2", "showticklabels": False},
        yaxis={"domain": [0.54, 1.0], "title": {"text": top}},
        xaxis2={"anchor": "y2", "domain": [0.0, 1.0], "title": {"text": "t (s)"}},
        yaxis2={"domain": [0.0, 0.46], "title": {"text": bottom}},
    )
    return layout


def _base_layout(*, title: str, height: int) -> dict[str, Any]:
    return {
        "title": {"text": title, "font": {"size": 13}, "x": 0.02, "y": 0.98},
        "height": height,
        "margin": {"l": 50, "r": 12, "t": 56, "b": 38},
        "legend": {"orientation": "h", "y": 1.14, "x": 0.0, "font": {"size": 10}},
        "font": {"size": 10},
        "template": "plotly_white",
        "hovermode": "x unified",
    }


def _line(x: Any, y: Any, name: str, color: str, *, width: float = 2.0, dash: str | None = None,
          row: int = 1, legend: bool = True, group: str | None = None) -> dict[str, Any]:
    trace: dict[str, Any] = {
        "type": "scatter", "mode": "lines", "x": x, "y": y, "name": name, "showlegend": legend,
        "line": {"color": color, "width": width, **({"dash": dash} if dash else {})},
        "xaxis": "x" if row == 1 else "x2", "yaxis": "y" if row == 1 else "y2",
    }
    if group:
        trace["legendgroup"] = group
    return trace


def _vlines(times: Sequence[float], lo: float, hi: float, *, row: int, legend: bool) -> dict[str, Any]:
    """Dotted vertical lines at ``times`` spanning [lo, hi], as one trace."""
    x: list[float | None] = []
    y: list[float | None] = []
    for t in times:
        x += [float(t), float(t), None]
        y += [lo, hi, None]
    return _line(x, y, "re-plan", REPLAN_COLOR, width=1.0, dash="dot", row=row, legend=legend, group="R")


def _hline(t: np.ndarray, value: float, name: str, *, row: int = 1, legend: bool = True,
           color: str = LIMIT_COLOR) -> dict[str, Any]:
    t0, t1 = (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)
    return _line([t0, t1], [value, value], name, color, width=1.0, dash="dash", row=row, legend=legend)


def _span(*arrays: np.ndarray) -> tuple[float, float]:
    vals = np.concatenate([np.ravel(a) for a in arrays]) if arrays else np.zeros(1)
    vals = vals[np.isfinite(vals)]
    if not vals.size:
        return 0.0, 1.0
    lo, hi = float(vals.min()), float(vals.max())
    pad = 0.05 * (hi - lo or 1.0)
    return lo - pad, hi + pad


def _figure(data: list[dict[str, Any]], layout: dict[str, Any]) -> "go.Figure":
    import plotly.graph_objects as go

    return go.Figure(data=data, layout=layout)


def figure_xy(batch: "MissionBatch", *, run: int = 0) -> "go.Figure":
    """x(t) and y(t) of follower and leader with the re-plan instants (paper Fig 7)."""
    s = run_series(batch, run)
    t = s["time"]
    data = []
    times = batch.path_times[run]
    for row, k in ((1, 0), (2, 1)):
        data.append(_line(t, s["leader_p"][:, k], "leader", LEADER_COLOR, row=row, legend=row == 1, group="L"))
        data.append(_line(t, s["follower_p"][:, k], "follower", FOLLOWER_COLOR, row=row, legend=row == 1, group="F"))
        if len(times):
            lo, hi = _span(s["leader_p"][:, k], s["follower_p"][:, k])
            data.append(_vlines(times, lo, hi, row=row, legend=row == 1))
    return _figure(data, _stacked_layout(title="Position vs time (Fig 7)", top="x (m)", bottom="y (m)"))


def figure_snap(
    batch: "MissionBatch", others: Sequence["MissionBatch"] = (), *, run: int = 0
) -> "go.Figure":
    """|snap_xy| over time, flown (solid) and reference (dotted), per strategy (Fig 8).

    Args:
        batch: The mission shown in the scene.
        others: The same scenario and seed flown with the other strategies.
    """
    colors = {"greedy": FOLLOWER_COLOR, "naive": NAIVE_COLOR, "no-replan": "#7f8c8d"}
    seen: set[str] = set()
    data = []
    for b in (batch, *others):
        strategy = b.scenario.mission.strategy
        if strategy in seen:
            continue
        seen.add(strategy)
        s = run_series(b, run)
        flown = flown_snap_xy(s["time"], s["follower_a"])
        m = b.metrics[run]
        color = colors.get(strategy, "#333333")
        data.append(_line(s["time"], flown, f"{strategy} flown (mean {m['snap_xy_flown']:.3g})", color))
        if len(b.path_times[run]):
            ref = reference_snap_xy(s["time"], b.path_times[run], b.paths[run])
            data.append(_line(s["time"], ref, f"{strategy} reference (mean {m['snap_xy_reference']:.3g})", color,
                              width=1.0, dash="dot"))
    layout = _base_layout(title="Snap magnitude, greedy vs naive (Fig 8)", height=300)
    layout.update(xaxis={"title": {"text": "t (s)"}},
                  yaxis={"title": {"text": "|snap_xy| (m/s⁴)"}, "rangemode": "tozero"})
    return _figure(data, layout)


def figure_relative(batch: "MissionBatch", *, run: int = 0) -> "go.Figure":
    """Distance to the docking point and relative speed over time."""
    s = run_series(batch, run)
    t = s["time"]
    r_s = batch.scenario.planner.r_s
    data = [
        _line(t, s["distance"], "distance to docking point", FOLLOWER_COLOR),
        _hline(t, r_s, f"R_s = {r_s:g} m", color=LEADER_COLOR),
        _line(t, s["rel_speed"], "relative speed", NAIVE_COLOR, row=2),
    ]
    layout = _stacked_layout(title="Relative distance and speed", top="distance (m)", bottom="speed (m/s)")
    layout["yaxis"]["rangemode"] = layout["yaxis2"]["rangemode"] = "tozero"
    return _figure(data, layout)


def figure_limits(batch: "MissionBatch", *, run: int = 0) -> "go.Figure":
    """Tilt and thrust of the follower against its limits."""
    s = run_series(batch, run)
    t = s["time"]
    f = batch.scenario.follower
    t_max = f.thrust_to_weight * f.mass * GRAVITY
    data = [
        _line(t, np.degrees(s["tilt"]), "tilt", FOLLOWER_COLOR),
        _hline(t, f.max_tilt_deg, "limit"),
        _line(t, s["thrust"], "thrust", LEADER_COLOR, row=2),
        _hline(t, t_max, "limit", row=2, legend=False),
    ]
    layout = _stacked_layout(title="Tilt and thrust vs limits", top="tilt (deg)", bottom="thrust (N)")
    layout["yaxis"]["rangemode"] = layout["yaxis2"]["rangemode"] = "tozero"
    return _figure(data, layout)


def panel_figures(batch: "MissionBatch", others: Sequence["MissionBatch"] = ()) -> dict[str, "go.Figure"]:
    """Every panel figure, keyed ``xy``, ``snap``, ``relative``, ``limits``."""
    return {
        "xy": figure_xy(batch),
        "snap": figure_snap(batch, others),
        "relative": figure_relative(batch),
        "limits": figure_limits(batch),
    }


# --- text readouts -----------------------------------------------------------------------


def _f(value: Any, fmt: str, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:{fmt}}{(' ' + unit) if unit else ''}"


def verdict_text(batch: "MissionBatch", *, run: int = 0) -> str:
    """One line: docked in … s at … m/s, or how it ended."""
    m = batch.metrics[run]
    if m["docked"]:
        return (f"**Docked** in {_f(m['time_to_dock'], '.2f', 's')}, "
                f"contact speed {_f(m['contact_speed'], '.2f', 'm/s')}")
    return f"**Not docked** ({m['status']}): closest {_f(m['miss_distance'], '.2f', 'm')} from the docking point"


def metrics_markdown(batch: "MissionBatch", *, run: int = 0) -> str:
    """The SPEC §7 metrics of one run as a compact markdown table."""
    m = batch.metrics[run]
    sc = batch.scenario
    rows = [
        ("docked", "yes" if m["docked"] else f"no ({m['status']})"),
        ("time to dock", _f(m["time_to_dock"], ".2f", "s")),
        ("miss distance", _f(m["miss_distance"], ".3f", "m")),
        ("contact speed", _f(m["contact_speed"], ".2f", "m/s")),
        ("peak speed", f"{_f(m['peak_speed'], '.2f', 'm/s')} (limit {sc.follower.max_speed:g})"),
        ("peak accel", _f(m["peak_accel"], ".2f", "m/s²")),
        ("peak tilt", f"{_f(m['peak_tilt_deg'], '.1f', '°')} (limit {sc.follower.max_tilt_deg:g})"),
        ("snap xy, flown", _f(m["snap_xy_flown"], ".3g", "m/s⁴")),
        ("snap xy, reference", _f(m["snap_xy_reference"], ".3g", "m/s⁴")),
        ("re-plans", str(m["replans"])),
        ("commit time", _f(m["commit_time"], ".2f", "s")),
    ]
    lines = ["| metric | value |", "|:--|--:|"]
    lines += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)
