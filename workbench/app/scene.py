"""The workbench's 3-D scene: what a mission looks like in viser.

`build_scene_data` turns a `MissionBatch` into arrays ready to draw (pure numpy, done on
the worker thread before any message is sent); `SceneView` owns the scene nodes and
swaps a whole mission in (`show`) or moves the playback time (`show_time`).  Callers
wrap both in ``server.atomic()`` so a client never renders a half-updated scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from workbench.figures.mission_plots import run_series
from workbench.figures.paths import positions, samples, segments, switch_points
from workbench.figures.style import CANDIDATE_RGB, FOLLOWER_RGB, LEADER_RGB, PLAN_RGB, SWITCH_RGB, weight_colors
from workbench.planning.reference import I_TI, PATH_SIZE, S_D0

if TYPE_CHECKING:
    from workbench.mission.runner import MissionBatch

REPLAN_RGB = (60, 60, 70)
PAPER_RGB = (120, 50, 220)  # violet
SAFETY_RGB = (80, 140, 230)

CANDIDATE_SAMPLES = 10
PLAN_SAMPLES = 40
TRACK_POINTS = 90
"""Samples drawn per candidate path, per flown plan and per track: wide (screen-space)
lines are the costliest thing to draw with software WebGL, so they are kept few."""


def _empty_segments() -> np.ndarray:
    return np.zeros((1, 2, 3), dtype=np.float32)


def _track(points: np.ndarray, n: int = TRACK_POINTS) -> np.ndarray:
    """A flown track as at most ``n - 1`` line segments (every k-th sample, ends kept)."""
    if points.shape[0] < 2:
        return _empty_segments()
    idx = np.unique(np.linspace(0, points.shape[0] - 1, min(n, points.shape[0])).round().astype(int))
    return segments(points[idx])


@dataclass(frozen=True, eq=False)
class SceneData:
    """One mission, ready to draw.  Arrays are float32 positions (m) unless noted.

    Attributes:
        time: Log times of the flown rows, s (float64), (n,).
        follower_p, follower_q, leader_p, leader_q: States per row (q is w, x, y, z).
        dock_offset: Docking point − leader, m, (3,).
        r_s: Safety radius, m.
        follower_track, leader_track: Flown tracks as line segments, (N, 2, 3).
        replan_times: Re-plan instants, s (float64), (K,).
        particles: Per re-plan, (points (k, 3), weights (k,)); `cloud` colours them.
        candidate_paths: Per re-plan, the packed candidate paths (or None when none);
            `candidates` samples them on first use.
        plan_times: When each flown plan took effect, s (float64), (P,).
        plan_paths: The flown plans, packed, (P, PATH_SIZE); `plan` samples one.
        plan_switch: Phase-switch point of each flown plan, (P, 3); ``plan_has_switch`` (P,).
        replan_points: Follower position at each flown plan's start, (P, 3).
        paper: The paper-literal path from the start as line segments, or None.
        paper_reason: Why there is no paper-literal path ("" when there is).
        camera: Initial camera (position, look-at), m.
    """

    time: np.ndarray
    follower_p: np.ndarray
    follower_q: np.ndarray
    leader_p: np.ndarray
    leader_q: np.ndarray
    dock_offset: np.ndarray
    r_s: float
    follower_track: np.ndarray
    leader_track: np.ndarray
    replan_times: np.ndarray
    particles: list[tuple[np.ndarray, np.ndarray]]
    candidate_paths: list[np.ndarray | None]
    plan_times: np.ndarray
    plan_paths: np.ndarray
    plan_switch: np.ndarray
    plan_has_switch: np.ndarray
    replan_points: np.ndarray
    paper: np.ndarray | None
    paper_reason: str
    camera: tuple[np.ndarray, np.ndarray]
    _memo: dict = field(default_factory=dict, repr=False)

    # sampled on first use: a mission swap only pays for what is on screen
    def cloud(self, k: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Hypotheses of re-plan ``k``: points (m, float32) and weight colours (uint8)."""
        if not 0 <= k < len(self.particles) or self.particles[k][0].shape[0] == 0:
            return None
        key = ("cloud", k)
        if key not in self._memo:
            pos, w = self.particles[k]
            self._memo[key] = (np.asarray(pos, dtype=np.float32), weight_colors(w))
        return self._memo[key]

    def candidates(self, k: int) -> np.ndarray | None:
        """Candidate paths of re-plan ``k`` as line segments (float32), None when none."""
        paths = self.candidate_paths[k] if 0 <= k < len(self.candidate_paths) else None
        if paths is None:
            return None
        key = ("cand", k)
        if key not in self._memo:
            self._memo[key] = segments(samples(paths, CANDIDATE_SAMPLES)).astype(np.float32)
        return self._memo[key]

    def plan(self, j: int) -> np.ndarray:
        """Flown plan ``j`` as line segments (float32)."""
        key = ("plan", j)
        if key not in self._memo:
            self._memo[key] = segments(samples(self.plan_paths[j : j + 1], PLAN_SAMPLES)).astype(np.float32)
        return self._memo[key]

    @property
    def t_end(self) -> float:
        return float(self.time[-1]) if self.time.size else 0.0

    def row(self, t: float) -> int:
        """Index of the log row shown at time ``t`` (s)."""
        i = int(np.searchsorted(self.time, t, side="right")) - 1
        return min(max(i, 0), self.time.shape[0] - 1)

    def replan_index(self, t: float) -> int:
        """The re-plan whose hypotheses are live at ``t``, −1 before the first."""
        return int(np.searchsorted(self.replan_times, t + 1e-9, side="right")) - 1

    def plan_index(self, t: float) -> int:
        """The flown plan in force at ``t``, −1 before the first."""
        return int(np.searchsorted(self.plan_times, t + 1e-9, side="right")) - 1


def build_scene_data(batch: "MissionBatch", *, run: int = 0) -> SceneData:
    """Arrays for `SceneView` from a `MissionBatch` (no drawing, no messages)."""
    from workbench.planning.paper_literal import paper_literal_plan

    sc = batch.scenario
    s = run_series(batch, run)
    f32 = np.float32
    fp = s["follower_p"].astype(f32)
    lp = s["leader_p"].astype(f32)

    particles = list(batch.particles)
    candidate_paths: list[np.ndarray | None] = []
    for rec in batch.records:
        mask = rec.candidate[run]
        candidate_paths.append(rec.paths[run][mask] if mask.any() else None)

    plan_times = np.asarray(batch.path_times[run], dtype=np.float64)
    flown = np.asarray(batch.paths[run], dtype=np.float64).reshape(-1, PATH_SIZE)
    if flown.shape[0]:
        sw, has_sw = switch_points(flown)
        replan_points = np.stack([np.interp(plan_times, s["time"], s["follower_p"][:, k]) for k in range(3)], axis=1)
    else:
        sw, has_sw, replan_points = np.zeros((0, 3)), np.zeros(0, bool), np.zeros((0, 3))

    # the paper's own solution, to the same hypothesis as the first selected plan
    paper: np.ndarray | None = None
    reason = "no plan"
    if batch.records:
        rec = batch.records[0]
        sel = int(rec.selected[run])
        if sel >= 0:
            lit = paper_literal_plan(
                s["follower_p"][0], rec.leaders[run, sel][None], rec.leader_velocities[run, sel][None],
                w1=sc.planner.w1, w2=sc.planner.w2, r_s=sc.planner.r_s, docking_offset=sc.planner.docking_offset,
            )
            if lit.exists[0]:
                tt = np.linspace(0.0, float(lit.t_f[0]), PLAN_SAMPLES)
                paper = segments(lit.evaluate(tt)[0]).astype(f32)
                reason = ""
            else:
                reason = str(lit.reason[0])

    f0 = s["follower_p"][0]
    camera = camera_pose(0.5 * (f0 + s["leader_p"][0]), s["leader_p"][-1], f0)

    return SceneData(
        time=s["time"], follower_p=fp, follower_q=s["follower_q"].astype(f32), leader_p=lp,
        leader_q=s["leader_q"].astype(f32), dock_offset=np.asarray(sc.planner.docking_offset, dtype=f32),
        r_s=float(sc.planner.r_s), follower_track=_track(fp), leader_track=_track(lp),
        replan_times=np.array([r.t for r in batch.records], dtype=np.float64), particles=particles,
        candidate_paths=candidate_paths, plan_times=plan_times, plan_paths=flown, plan_switch=np.asarray(sw, dtype=f32),
        plan_has_switch=np.asarray(has_sw, dtype=bool), replan_points=np.asarray(replan_points, dtype=f32),
        paper=paper, paper_reason=reason, camera=camera,
    )


def started_inside(batch: "MissionBatch", *, run: int = 0) -> float | None:
    """The initial separation (m) when the first plan started inside ``R_s``, else None.

    Read from the packed first plan: a plan that starts inside the safety sphere has no
    phase 1 (``t_i = 0``, ``uhat = 0``) and its phase 2 starts at ``e0``.
    """
    if not batch.records:
        return None
    rec = batch.records[0]
    sel = int(rec.selected[run])
    if sel < 0:
        return None
    row = rec.paths[run, sel]
    if row[I_TI] == 0.0:
        # no phase 1: the plan starts at its phase 2, from the follower's offset e0
        return float(np.linalg.norm(positions(row[None], np.zeros(1))[0, 0] - row[S_D0]))
    return None


def camera_pose(start: np.ndarray, end: np.ndarray, follower_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An initial camera position and look-at point (m) for a mission.

    The camera stands back and to the follower's side of the start, above it, looking
    along the leader's line: near things (the vehicles at t = 0, the candidate fan) are
    large, and the whole flight, out to the docking point, stays in view.

    Args:
        start: Where the action starts (e.g. midway between the vehicles at t = 0), m.
        end: Where it ends (e.g. the docking point), m.
        follower_start: The follower at t = 0, m (sets which side the camera is on).
    """
    p0, p1 = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    run = p1 - p0
    run[2] = 0.0
    length = max(float(np.linalg.norm(run)), 10.0)
    axis = run / np.linalg.norm(run) if np.linalg.norm(run) > 1e-6 else np.array([1.0, 0.0, 0.0])
    side = np.array([-axis[1], axis[0], 0.0])  # left of the direction of travel
    if float(np.dot(np.asarray(follower_start) - p0, side)) < 0.0:
        side = -side
    look_at = p0 + axis * 0.22 * length
    position = p0 - axis * 0.12 * length + side * 0.42 * length + np.array([0.0, 0.0, 0.26 * length])
    return position, look_at


# --- vehicles -------------------------------------------------------------------------------


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def add_multirotor(
    server: viser.ViserServer, name: str, *, color: tuple[int, int, int], span: float
) -> viser.FrameHandle:
    """A simple quadrotor (body, two crossed arms, four rotor discs) under frame ``name``.

    Args:
        span: Rotor-centre to rotor-centre distance across the diagonal, m.
    """
    frame = server.scene.add_frame(name, show_axes=False)
    arm = span / 2
    server.scene.add_box(f"{name}/body", color=color, dimensions=(0.32 * span, 0.32 * span, 0.11 * span))
    # a lighter "nose" on the body's +x side, so the heading reads at a glance
    server.scene.add_box(f"{name}/nose", color=(250, 250, 250), dimensions=(0.08 * span, 0.12 * span, 0.05 * span),
                         position=(0.17 * span, 0.0, 0.03 * span))
    for k, ang in enumerate((math.pi / 4, -math.pi / 4)):
        server.scene.add_box(f"{name}/arm{k}", color=(60, 60, 66), dimensions=(span * 1.0, 0.045 * span, 0.035 * span),
                             wxyz=_quat_z(ang))
    rot_x = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # cylinder axis (y) → z
    for k in range(4):
        ang = math.pi / 4 + k * math.pi / 2
        pos = (arm * math.cos(ang), arm * math.sin(ang), 0.05 * span)
        server.scene.add_cylinder(f"{name}/rotor{k}", radius=0.2 * span, height=0.02 * span,
                                  color=(40, 40, 40) if k in (0, 3) else color, opacity=0.75,
                                  wxyz=rot_x, position=pos)
        server.scene.add_cylinder(f"{name}/motor{k}", radius=0.045 * span, height=0.08 * span,
                                  color=(30, 30, 30), wxyz=rot_x, position=(pos[0], pos[1], 0.02 * span))
    return frame


# --- the scene ---------------------------------------------------------------------------


@dataclass
class SceneView:
    """The scene nodes of one workbench server (shared by every connected client).

    Attributes:
        server: The viser server drawn on.
        data: The mission on screen (None before the first).
        handles: The scene-node handles by role (tests read their state).
        show_paper: Whether the paper-literal path is visible.
    """

    server: viser.ViserServer
    data: SceneData | None = None
    handles: dict[str, Any] = field(default_factory=dict)
    show_paper: bool = False
    _k: int = -2
    _j: int = -2
    _row: int = -1

    def __post_init__(self) -> None:
        sc = self.server.scene
        sc.set_up_direction("+z")
        # no shadows: with software WebGL (headless Chromium) they cost ~25 ms a frame
        sc.configure_default_lights(True, cast_shadow=False)
        h = self.handles
        h["grid"] = sc.add_grid("/ground", width=400.0, height=400.0, plane="xy", cell_size=2.0, section_size=10.0,
                                infinite_grid=True, fade_distance=220.0, cell_color=(215, 215, 215),
                                section_color=(165, 165, 165), shadow_opacity=0.0)
        e = _empty_segments()
        h["leader_track"] = sc.add_line_segments("/tracks/leader", e, LEADER_RGB, thickness=2.0,
                                                 thickness_units="screen")
        h["follower_track"] = sc.add_line_segments("/tracks/follower", e, FOLLOWER_RGB, thickness=3.0,
                                                   thickness_units="screen")
        h["candidates"] = sc.add_line_segments("/plan/candidates", e, CANDIDATE_RGB, thickness=1.0,
                                               thickness_units="screen", visible=False)
        h["plan"] = sc.add_line_segments("/plan/selected", e, PLAN_RGB, thickness=5.0, thickness_units="screen",
                                         visible=False)
        h["paper"] = sc.add_line_segments("/plan/paper_literal", e, PAPER_RGB, thickness=2.5,
                                          thickness_units="screen", visible=False)
        h["switch"] = sc.add_icosphere("/plan/switch", radius=0.22, color=SWITCH_RGB, visible=False)
        z = np.zeros((1, 3), np.float32)
        h["hypotheses"] = sc.add_point_cloud("/hypotheses", z, np.zeros((1, 3), np.uint8), point_size=0.09,
                                             point_shape="circle", precision="float32", visible=False)
        h["replans"] = sc.add_point_cloud("/tracks/replans", z, REPLAN_RGB, point_size=0.2, point_shape="circle",
                                          precision="float32", visible=False)
        h["safety"] = sc.add_frame("/safety", show_axes=False, visible=False)
        h["safety_fill"] = sc.add_icosphere("/safety/fill", radius=1.5, color=SAFETY_RGB, opacity=0.2,
                                            subdivisions=2, cast_shadow=False, receive_shadow=False)
        h["leader"] = add_multirotor(self.server, "/leader", color=LEADER_RGB, span=1.3)
        h["follower"] = add_multirotor(self.server, "/follower", color=FOLLOWER_RGB, span=0.95)
        h["leader"].visible = False
        h["follower"].visible = False

    # ---------------------------------------------------------------------------------
    def show(self, data: SceneData, t: float) -> None:
        """Swap a whole mission in, shown at time ``t`` (s).  Call inside ``server.atomic()``."""
        h = self.handles
        self.data = data
        self._k = self._j = -2
        self._row = -1
        h["leader_track"].points = data.leader_track
        h["follower_track"].points = data.follower_track
        if data.replan_points.shape[0]:
            h["replans"].points = data.replan_points
            h["replans"].visible = True
        else:
            h["replans"].visible = False
        h["safety_fill"].radius = data.r_s
        self._show_paper()
        h["leader"].visible = True
        h["follower"].visible = True
        h["safety"].visible = True
        self.show_time(t)

    def set_paper_visible(self, visible: bool) -> None:
        """Show or hide the paper-literal path (call inside ``server.atomic()``)."""
        self.show_paper = visible
        self._show_paper()

    def _show_paper(self) -> None:
        h = self.handles["paper"]
        d = self.data
        if d is not None and d.paper is not None:
            h.points = d.paper
        h.visible = bool(self.show_paper and d is not None and d.paper is not None)

    def show_time(self, t: float) -> None:
        """Vehicles, live hypotheses and the plan in force at time ``t`` (s)."""
        d = self.data
        if d is None or d.time.size == 0:
            return
        h = self.handles
        i = d.row(t)
        if i != self._row:
            self._row = i
            h["leader"].position = d.leader_p[i]
            h["leader"].wxyz = d.leader_q[i]
            h["follower"].position = d.follower_p[i]
            h["follower"].wxyz = d.follower_q[i]
            h["safety"].position = d.leader_p[i] + d.dock_offset
        k = d.replan_index(t)
        if k != self._k:
            self._k = k
            cloud = d.cloud(k)
            if cloud is not None:
                h["hypotheses"].points, h["hypotheses"].colors = cloud
                h["hypotheses"].visible = True
            else:
                h["hypotheses"].visible = False
            cand = d.candidates(k)
            if cand is not None:
                h["candidates"].points = cand
                h["candidates"].visible = True
            else:
                h["candidates"].visible = False
        j = d.plan_index(t)
        if j != self._j:
            self._j = j
            if 0 <= j < d.plan_paths.shape[0]:
                h["plan"].points = d.plan(j)
                h["plan"].visible = True
                if d.plan_has_switch[j]:
                    h["switch"].position = d.plan_switch[j]
                    h["switch"].visible = True
                else:
                    h["switch"].visible = False
            else:
                h["plan"].visible = False
                h["switch"].visible = False
