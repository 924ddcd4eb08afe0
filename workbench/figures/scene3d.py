"""A 3-D plotly view of a mission: tracks, hypotheses, candidate and selected paths, phase switches."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.figures import style as st
from workbench.figures.mission_plots import run_series
from workbench.figures.paths import samples, switch_points

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from workbench.mission.runner import MissionBatch

CANDIDATE_SAMPLES = 24
PLAN_SAMPLES = 48


def _line3(points: np.ndarray, name: str, color: str, *, width: float, legend: bool = True,
           group: str | None = None, **extra: Any) -> dict[str, Any]:
    x, y, z = st.polylines(points)
    trace: dict[str, Any] = {"type": "scatter3d", "mode": "lines", "x": x, "y": y, "z": z, "name": name,
                             "showlegend": legend, "line": {"color": color, "width": width},
                             "connectgaps": False, **extra}
    if group:
        trace["legendgroup"] = group
    return trace


def _points3(p: np.ndarray, name: str, color: Any, *, size: float, symbol: str = "circle",
             **extra: Any) -> dict[str, Any]:
    p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
    return {"type": "scatter3d", "mode": "markers", "x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "name": name,
            "marker": {"color": color, "size": size, "symbol": symbol, **extra.pop("marker", {})}, **extra}


def _sphere(center: np.ndarray, radius: float, name: str, color: str) -> dict[str, Any]:
    """A translucent sphere as a Mesh3d (a latitude/longitude grid of triangles)."""
    nu, nv = 18, 12
    u = np.linspace(0.0, 2.0 * np.pi, nu, endpoint=False)
    v = np.linspace(0.0, np.pi, nv)
    uu, vv = np.meshgrid(u, v)
    pts = np.stack([np.cos(uu) * np.sin(vv), np.sin(uu) * np.sin(vv), np.cos(vv)], axis=-1).reshape(-1, 3)
    pts = center + radius * pts
    tri = []
    for a in range(nv - 1):
        for b in range(nu):
            p0, p1 = a * nu + b, a * nu + (b + 1) % nu
            p2, p3 = p0 + nu, p1 + nu
            tri += [(p0, p1, p2), (p1, p3, p2)]
    i, j, k = np.array(tri).T
    return {"type": "mesh3d", "x": pts[:, 0], "y": pts[:, 1], "z": pts[:, 2], "i": i, "j": j, "k": k,
            "color": color, "opacity": 0.15, "name": name, "showlegend": True, "hoverinfo": "name"}


def _aspect(data: list[dict[str, Any]]) -> dict[str, Any]:
    """Scene box proportions: true to scale, except that thin axes are stretched to stay readable."""
    pts = [np.column_stack([np.asarray(d[k], dtype=np.float64) for k in "xyz"]) for d in data if "x" in d]
    allp = np.concatenate(pts) if pts else np.zeros((1, 3))
    allp = allp[np.isfinite(allp).all(axis=1)]  # NaN gaps between traces (or nothing flown)
    if not len(allp):
        allp = np.zeros((1, 3))
    ext = np.nanmax(allp, axis=0) - np.nanmin(allp, axis=0)
    ext = np.where(np.isfinite(ext) & (ext > 0), ext, 1.0)
    ratio = ext / ext.max()
    ratio = np.maximum(ratio, [0.35, 0.35, 0.2])
    return {"aspectmode": "manual", "aspectratio": dict(zip("xyz", (ratio * 1.6).tolist()))}


def figure_scene3d(batch: "MissionBatch", *, run: int = 0, max_candidates: int = 400,
                   camera_eye: tuple[float, float, float] = (0.05, -1.15, 1.05),
                   title: str | None = None) -> "go.Figure":
    """The mission in 3-D (world ENU, m).

    Shows the leader's true track, the follower's flown track, every re-plan's
    hypotheses (colour: weight relative to the best of that re-plan), the candidate
    paths (thin), the flown plans (bold), their phase-switch points, the instants the
    flown reference switched phase, the re-plan points and the safety sphere ``R_s``
    around the docking point at contact.  Axes are to scale unless one is much shorter
    than the longest (then it is stretched to stay readable; tick labels stay true).

    Args:
        batch: The mission.
        run: Which run of the batch.
        max_candidates: Cap on candidate paths drawn (evenly thinned beyond it).
        camera_eye: Plotly camera eye (scene units around the centre).
        title: Figure title (default names the scenario).
    """
    s = run_series(batch, run)
    sc = batch.scenario
    data: list[dict[str, Any]] = []

    held = [(rec, row) for _, rec, row in batch.records_of(run)]

    # candidates (every re-plan), thin
    cand = [rec.candidate_paths(row)[rec.candidate[row]] for rec, row in held if rec.candidate[row].any()]
    if cand:
        cp = np.concatenate(cand)
        cp = cp[np.isfinite(cp).all(axis=1)]
        if len(cp) > max_candidates:
            cp = cp[np.linspace(0, len(cp) - 1, max_candidates).astype(int)]
        if len(cp):
            data.append(_line3(samples(cp, CANDIDATE_SAMPLES), f"candidate paths ({len(cp)})", st.CANDIDATE,
                               width=1.5, hoverinfo="skip"))

    # hypotheses, coloured by weight
    hyp, w = [], []
    for rec, row in held:
        mask = rec.candidate[row]
        if not mask.any():
            continue
        ww = rec.weights[row][mask]
        hyp.append(rec.leaders[row][mask])
        w.append(ww / ww.max() if ww.max() > 0 else np.zeros_like(ww))
    if hyp:
        data.append(_points3(np.concatenate(hyp), "leader hypotheses (colour: weight)", np.concatenate(w), size=2.5,
                             marker={"colorscale": "Viridis", "cmin": 0.0, "cmax": 1.0, "opacity": 0.8,
                                     "colorbar": {"title": {"text": "weight<br>(rel.)"}, "len": 0.45, "x": 1.0,
                                                  "thickness": 12}}))

    # tracks
    data.append(_line3(s["leader_p"], "leader track", st.LEADER, width=5))
    data.append(_line3(s["follower_p"], "follower track (flown)", st.FOLLOWER, width=7))

    # flown plans (bold) and their switch points
    plans = batch.paths[run]
    if len(plans):
        data.append(_line3(samples(plans, PLAN_SAMPLES), f"selected paths ({len(plans)})", st.PLAN, width=4))
        sw, has = switch_points(plans)
        if has.any():
            data.append(_points3(sw[has], "phase switch of each selected path", st.SWITCH, size=4,
                                 symbol="diamond-open"))
    # re-plan points and the flown phase switch
    times = np.asarray(batch.path_times[run])
    t = s["time"]
    if len(times) and len(t):
        idx = np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)
        data.append(_points3(s["follower_p"][idx], "re-plan (follower there)", "#111111", size=4,
                             symbol="circle-open"))
    ph = s["phase"]
    sw_rows = np.flatnonzero((ph[1:] == 2) & (ph[:-1] == 1)) + 1
    if len(sw_rows):
        data.append(_points3(s["follower_p"][sw_rows], "phase 1 → 2 switch (flown)", st.SWITCH, size=7,
                             symbol="diamond"))

    # start and end
    if len(t):
        data.append(_points3(s["follower_p"][:1], "follower start", st.FOLLOWER, size=6, symbol="square"))
        data.append(_points3(s["leader_p"][:1], "leader start", st.LEADER, size=6, symbol="square"))
        dock = s["leader_p"][-1] + np.asarray(sc.planner.docking_offset)
        data.append(_sphere(dock, sc.planner.r_s, f"safety sphere R_s = {sc.planner.r_s:g} m (at the end)",
                            st.LEADER))
    m = batch.metrics[run]
    verdict = f"docked at t = {m['time_to_dock']:.2f} s" if m["docked"] else f"not docked ({m['end']})"
    layout = st.base_layout(title=title or f"3-D scene — {sc.name or 'mission'}: {verdict}", height=640,
                            hover="closest")
    layout["legend"] = {"orientation": "h", "x": 0.0, "y": 0.0, "yanchor": "top", "font": {"size": 11}}
    layout["margin"] = {"l": 0, "r": 0, "t": 44, "b": 90}
    layout["scene"] = {
        "xaxis": {"title": {"text": "x (m)"}}, "yaxis": {"title": {"text": "y (m)"}},
        "zaxis": {"title": {"text": "z (m)"}}, **_aspect(data),
        "camera": {"eye": dict(zip("xyz", camera_eye)), "up": {"x": 0, "y": 0, "z": 1}},
    }
    return st.figure(data, layout)
