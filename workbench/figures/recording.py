"""A replayable recording of a mission (``mission.viser``), made with viser's scene serializer.

`record_mission` starts a private viser server on a free loopback port, draws the
mission with a few scene nodes (tracks, vehicles, hypotheses, candidate and selected
paths, phase-switch and re-plan markers), moves the vehicles frame by frame with
``insert_sleep`` between frames, and returns the serialized bytes.  viser's own client
plays the file back with ``?playbackPath=...`` from any static file server.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench._net import free_port
from workbench.figures.mission_plots import run_series
from workbench.figures.paths import samples, segments, switch_points
from workbench.figures.style import CANDIDATE_RGB, FOLLOWER_RGB, LEADER_RGB, PLAN_RGB, SWITCH_RGB, weight_colors

if TYPE_CHECKING:
    import viser

    from workbench.mission.runner import MissionBatch

REPLAN_RGB = (30, 30, 30)


def _xyz(v: Any) -> tuple[float, float, float]:
    """A 3-vector as the plain float triple viser's scene API takes."""
    return (float(v[0]), float(v[1]), float(v[2]))


_quiet_lock = threading.Lock()
_quiet_depth = 0
_quiet_saved = False


@contextlib.contextmanager
def _rich_quiet() -> Iterator[None]:
    """Silence rich's global console (viser's banners) without touching ``sys.stdout``.

    Re-entrant and thread-safe (a depth counter under a lock), so concurrent snapshots
    in the UI cannot leave the console muted.
    """
    global _quiet_depth, _quiet_saved
    import rich

    with _quiet_lock:
        console = rich.get_console()  # under the lock: rich creates its global console lazily, unguarded
        if _quiet_depth == 0:
            _quiet_saved = console.quiet
            console.quiet = True
        _quiet_depth += 1
    try:
        yield
    finally:
        with _quiet_lock:
            _quiet_depth -= 1
            if _quiet_depth == 0:
                rich.get_console().quiet = _quiet_saved


@contextlib.contextmanager
def quiet_server() -> Iterator["viser.ViserServer"]:
    """A viser server on a free 127.0.0.1 port with its banner silenced; stopped on exit."""
    import viser

    with _rich_quiet():
        server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield server
    finally:
        with _rich_quiet():
            server.stop()


def _segments(points: np.ndarray) -> np.ndarray:
    """Polylines (P, S, 3) → line segments (N, 2, 3), float32."""
    return segments(points, np.float32)


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def add_vehicle(server: "viser.ViserServer", name: str, *, color: tuple[int, int, int], span: float) -> Any:
    """A simple quadrotor (body, crossed arms, four rotor discs) under frame ``name``.

    Args:
        span: Rotor-centre to rotor-centre distance across the diagonal, m.
    """
    frame = server.scene.add_frame(name, show_axes=False)
    server.scene.add_box(f"{name}/body", color=color, dimensions=(0.3 * span, 0.3 * span, 0.12 * span))
    for k, ang in enumerate((math.pi / 4, -math.pi / 4)):
        server.scene.add_box(f"{name}/arm{k}", color=(60, 60, 66), dimensions=(span, 0.05 * span, 0.04 * span),
                             wxyz=_quat_z(ang))
    rot_x = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # cylinder axis → z
    for k in range(4):
        ang = math.pi / 4 + k * math.pi / 2
        pos = (span / 2 * math.cos(ang), span / 2 * math.sin(ang), 0.05 * span)
        server.scene.add_cylinder(f"{name}/rotor{k}", radius=0.2 * span, height=0.02 * span, color=color,
                                  opacity=0.8, wxyz=rot_x, position=pos)
    return frame


def record_mission(batch: "MissionBatch", *, run: int = 0, fps: float = 20.0, hold_s: float = 2.0,
                   vehicle_span: float = 1.2) -> bytes:
    """Record one run of ``batch`` as a ``.viser`` file (played back at real time).

    Args:
        batch: The mission.
        run: Which run.
        fps: Frames per simulated second.
        hold_s: How long the last frame is held before the player loops, s.
        vehicle_span: Drawn size of each vehicle, m (a little larger than life, so they read).

    Returns:
        The serialized recording (zstd-compressed msgpack, viser's format).
    """
    s = run_series(batch, run)
    sc = batch.scenario
    t = s["time"]
    if not len(t):
        raise ValueError("the mission has no flown rows to record")
    off = np.asarray(sc.planner.docking_offset, dtype=np.float64)
    fp, lp = s["follower_p"], s["leader_p"]
    allp = np.concatenate([fp, lp])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre = (lo + hi) / 2
    width, height = (float(v) + 8.0 for v in hi[:2] - lo[:2])

    with quiet_server() as server:
        rec = server.get_scene_serializer()
        scene = server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/ground", width=width, height=height, cell_size=1.0, section_size=5.0,
                       position=(float(centre[0]), float(centre[1]), float(lo[2]) - 1.0))
        scene.add_line_segments("/tracks/leader", _segments(lp[:: max(1, len(lp) // 200)]), colors=LEADER_RGB,
                                thickness=2.0, thickness_units="screen")
        follower = add_vehicle(server, "/follower", color=FOLLOWER_RGB, span=vehicle_span)
        leader = add_vehicle(server, "/leader", color=LEADER_RGB, span=vehicle_span)
        dock = scene.add_icosphere("/safety", radius=sc.planner.r_s, color=(80, 140, 230), opacity=0.12,
                                   cast_shadow=False, receive_shadow=False)
        span_xy = float(np.linalg.norm(hi[:2] - lo[:2]))
        look = centre
        eye = look + np.array([-0.08 * span_xy, -0.5 * span_xy - 3.0, 0.38 * span_xy + 2.0])
        server.initial_camera.position = _xyz(eye)
        server.initial_camera.look_at = _xyz(look)
        server.initial_camera.fov = math.radians(55.0)

        events = _events(batch, run)
        frame_dt = 1.0 / fps
        n_frames = int(math.ceil(t[-1] / frame_dt)) + 1
        trail_every = max(1, int(round(0.25 / frame_dt)))
        trail_start = 0
        ev = 0
        for k in range(n_frames):
            now = min(k * frame_dt, float(t[-1]))
            while ev < len(events) and events[ev][0] <= now + 1e-9:
                events[ev][1].apply(server)
                ev += 1
            row = min(int(np.searchsorted(t, now + 1e-9)) - 1, len(t) - 1)
            row = max(row, 0)
            follower.position = tuple(float(v) for v in fp[row])
            follower.wxyz = tuple(float(v) for v in s["follower_q"][row])
            leader.position = tuple(float(v) for v in lp[row])
            leader.wxyz = tuple(float(v) for v in s["leader_q"][row])
            dock.position = _xyz(lp[row] + off)
            if k and (k % trail_every == 0 or k == n_frames - 1) and row > trail_start:
                scene.add_line_segments(f"/trail/{k:05d}", _segments(fp[trail_start: row + 1]),
                                        colors=FOLLOWER_RGB, thickness=4.0, thickness_units="screen")
                trail_start = row
            rec.insert_sleep(frame_dt)
        m = batch.metrics[run]
        text = (f"docked at t = {m['time_to_dock']:.2f} s, contact {m['contact_speed']:.2f} m/s" if m["docked"]
                else f"not docked ({m['end']}), closest {m['closest_approach']:.2f} m")
        scene.add_label("/verdict", text, position=_xyz(fp[-1] + np.array([0.0, 0.0, 1.5])))
        rec.insert_sleep(hold_s)
        return rec.serialize()


@dataclass(frozen=True, eq=False)
class _Replan:
    """What the scene shows from one re-plan on: hypotheses, candidates, the path taken."""

    index: int
    hypotheses: np.ndarray
    colors: np.ndarray
    candidates: np.ndarray
    plan: np.ndarray | None
    particles: np.ndarray | None
    where: np.ndarray

    def apply(self, server: "viser.ViserServer") -> None:
        scene = server.scene
        if len(self.hypotheses):
            scene.add_point_cloud("/replan/hypotheses", self.hypotheses, colors=self.colors, point_size=0.18,
                                  point_shape="circle")
        if self.particles is not None and len(self.particles):
            scene.add_point_cloud("/replan/particles", self.particles, colors=(170, 170, 180), point_size=0.06)
        if len(self.candidates):
            scene.add_line_segments("/replan/candidates", _segments(samples(self.candidates, 20)),
                                    colors=CANDIDATE_RGB, thickness=1.0, thickness_units="screen")
        if self.plan is not None:  # a run that kept its path keeps showing the old one
            scene.add_line_segments("/replan/selected", _segments(samples(self.plan, 48)), colors=PLAN_RGB,
                                    thickness=4.0, thickness_units="screen")
            sw, has = switch_points(self.plan)
            scene.add_icosphere("/replan/switch", radius=0.22, color=SWITCH_RGB, visible=bool(has[0]),
                                position=_xyz(sw[0]))
        scene.add_icosphere(f"/marks/replan{self.index:03d}", radius=0.12, color=REPLAN_RGB,
                            position=_xyz(self.where))


@dataclass(frozen=True, eq=False)
class _Switch:
    """A phase 1 → 2 switch of the flown reference, marked where the follower was."""

    index: int
    where: np.ndarray

    def apply(self, server: "viser.ViserServer") -> None:
        server.scene.add_icosphere(f"/marks/switch{self.index:03d}", radius=0.25, color=SWITCH_RGB,
                                   position=_xyz(self.where))


def _events(batch: "MissionBatch", run: int) -> list[tuple[float, _Replan | _Switch]]:
    """Scene updates keyed by time (s), in time order."""
    events: list[tuple[float, _Replan | _Switch]] = []
    plan_times = np.asarray(batch.path_times[run])
    plans = batch.paths[run]
    s = run_series(batch, run)
    t, fp = s["time"], s["follower_p"]
    for k, rec, i in batch.records_of(run):
        mask = rec.candidate[i]
        if not mask.any() and rec.selected[i] < 0:
            continue
        cand = rec.candidate_paths(i)[mask]
        idx = int(np.searchsorted(plan_times, rec.t + 1e-9)) - 1
        parts = batch.particles[k][0] if run == 0 and k < len(batch.particles) else None
        row = min(max(int(np.searchsorted(t, rec.t - 1e-9)), 0), len(t) - 1)
        events.append((float(rec.t), _Replan(
            index=k, hypotheses=rec.leaders[i][mask].astype(np.float32), colors=weight_colors(rec.weights[i][mask]),
            candidates=cand[np.isfinite(cand).all(axis=1)],
            plan=plans[idx: idx + 1] if idx >= 0 and rec.selected[i] >= 0 else None,
            particles=None if parts is None else np.asarray(parts, dtype=np.float32), where=fp[row])))
    ph = s["phase"]
    for j, r in enumerate(np.flatnonzero((ph[1:] == 2) & (ph[:-1] == 1)) + 1):
        events.append((float(t[r]), _Switch(index=j, where=fp[r])))
    events.sort(key=lambda e: e[0])
    return events
