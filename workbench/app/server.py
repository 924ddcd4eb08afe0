"""The workbench server: controls, the latest-value-wins mission worker, playback.

One `Workbench` per viser server, no global state.  GUI values live on the server
(viser keeps every tab in sync) and so does the scene, so two browser tabs always show
the same thing.  Every control change builds a validated `Scenario` and hands it to a
single worker thread that only ever computes the most recent request; the new scene is
swapped in inside ``server.atomic()`` and flushed.  Anything that goes wrong becomes a
notification in every tab (and one log line), never a traceback, and the last good
scene stays up.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Generic, Literal, TypeVar

import numpy as np
import viser

from workbench.app.network import url_for
from workbench.app.origin import OriginPolicy, install_origin_check
from workbench.app.panel_plots import metrics_markdown, panel_figures, verdict_text
from workbench.app.scene import SceneView, build_scene_data, camera_pose, started_inside
from workbench.errors import WorkbenchError, clip
from workbench.scenario import PRESET_DIR, Scenario, ScenarioError, field_docs

if TYPE_CHECKING:
    from workbench.mission.runner import MissionBatch

log = logging.getLogger("workbench.app")

T = TypeVar("T")
DEFAULTS_LABEL = "(built-in defaults)"
RECORD_PARTICLES = 400
PLOT_DELAY_S = 0.5
"""Plots are recomputed once the controls have been still this long, s."""
SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
MAX_UPLOAD_BYTES = 256 * 1024
"""Largest preset file the UI accepts (a full scenario is about 1.5 kB)."""
MAX_UPLOADS = 8
"""Uploaded presets kept in the dropdown; the oldest is dropped beyond this."""
NOTE_CHARS = 300
"""Longest notification text; values inside are already cut to short excerpts."""


# --- controls -------------------------------------------------------------------------------


@dataclass(frozen=True)
class ControlSpec:
    """A GUI control bound to one scenario field.

    Attributes:
        label: The label the user sees (and tests look up).
        section, key: The scenario field (``leader.speed`` means |leader.velocity|).
        kind: ``slider``, ``int`` (integer slider), ``number`` (integer box) or ``dropdown``.
        lo, hi, step: Slider range; ``options`` for dropdowns.
        folder: The panel folder it sits in.
    """

    label: str
    section: str
    key: str
    kind: Literal["slider", "int", "number", "dropdown"]
    folder: str
    lo: float = 0.0
    hi: float = 1.0
    step: float = 1.0
    options: tuple[str, ...] = ()


KEY_FOLDER = "Key parameters"
MORE_FOLDER = "Planner & estimator"
MISSION_FOLDER = "Mission"

CONTROLS: tuple[ControlSpec, ...] = (
    ControlSpec("w1", "planner", "w1", "slider", KEY_FOLDER, 0.05, 10.0, 0.05),
    ControlSpec("w2", "planner", "w2", "slider", KEY_FOLDER, 0.05, 10.0, 0.05),
    ControlSpec("R_s", "planner", "r_s", "slider", KEY_FOLDER, 0.1, 10.0, 0.05),
    ControlSpec("Leader speed", "leader", "speed", "slider", KEY_FOLDER, 0.0, 15.0, 0.1),
    ControlSpec("Noise", "estimator", "noise", "slider", KEY_FOLDER, 0.0, 5.0, 0.05),
    ControlSpec("q", "planner", "q", "slider", MORE_FOLDER, 0.05, 10.0, 0.05),
    ControlSpec("c", "planner", "c", "slider", MORE_FOLDER, 0.0, 10.0, 0.05),
    ControlSpec("n_L max", "estimator", "n_l_max", "int", MORE_FOLDER, 1, 200, 1),
    ControlSpec("Estimator", "estimator", "kind", "dropdown", MORE_FOLDER, options=("filter", "paper")),
    ControlSpec("Seed", "mission", "seed", "number", MISSION_FOLDER, 0, 2**31 - 1, 1),
    ControlSpec("Strategy", "mission", "strategy", "dropdown", MISSION_FOLDER,
                options=("greedy", "naive", "no-replan")),
    ControlSpec("Re-plan period", "mission", "replan_period", "slider", MISSION_FOLDER, 0.2, 5.0, 0.1),
)
CONTROL_BY_LABEL = {c.label: c for c in CONTROLS}


def control_value(scenario: Scenario, spec: ControlSpec) -> Any:
    """The value a control shows for a scenario."""
    if spec.section == "leader" and spec.key == "speed":
        return float(np.linalg.norm(scenario.leader.velocity))
    value = getattr(getattr(scenario, spec.section), spec.key)
    return float(value) if spec.kind == "slider" else value


# --- latest-value-wins worker ---------------------------------------------------------------


class LatestWorker(Generic[T]):
    """One thread that always computes the most recently submitted item.

    Items submitted while it is busy replace each other: only the newest runs next.
    """

    def __init__(self, fn: Callable[[T, int], None], *, name: str = "workbench-worker") -> None:
        self._fn = fn
        self._cond = threading.Condition()
        self._pending: tuple[T, int] | None = None
        self._busy = False
        self._stopped = False
        self._seq = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, item: T) -> int:
        """Queue ``item`` (dropping any older pending one); returns its sequence number."""
        with self._cond:
            self._seq += 1
            if self._pending is not None:
                self.dropped += 1
            self._pending = (item, self._seq)
            self._cond.notify_all()
            return self._seq

    def has_pending(self) -> bool:
        with self._cond:
            return self._pending is not None

    def quiet_for(self, seconds: float) -> bool:
        """Wait up to ``seconds`` for a new item; True if none came (or stopping)."""
        with self._cond:
            self._cond.wait_for(lambda: self._stopped or self._pending is not None, seconds)
            return self._pending is None and not self._stopped

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until nothing is pending or running; False on timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: self._stopped or (self._pending is None and not self._busy), timeout)

    def stop(self, timeout: float = 5.0) -> None:
        with self._cond:
            self._stopped = True
            self._pending = None
            self._cond.notify_all()
        self._thread.join(timeout)

    def _loop(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._stopped or self._pending is not None)
                if self._stopped:
                    return
                assert self._pending is not None
                item, seq = self._pending
                self._pending = None
                self._busy = True
            try:
                self._fn(item, seq)
            except Exception as exc:  # the job reports its own errors; this is a last resort
                log.error("workbench worker: %s: %s", type(exc).__name__, exc)
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()


@dataclass(frozen=True)
class _Request:
    scenario: Scenario
    t_request: float  # time.perf_counter() at the control change
    reason: str = ""
    move_camera: bool = False


# --- the workbench ------------------------------------------------------------------------------


@dataclass
class _Stats:
    runs: int = 0
    drawn_seq: int = 0
    flush_ms: deque = field(default_factory=lambda: deque(maxlen=1000))
    mission_ms: deque = field(default_factory=lambda: deque(maxlen=1000))  # run_missions alone
    # (wall-clock s) when each drawn request was made and when its scene was flushed
    timeline: deque = field(default_factory=lambda: deque(maxlen=1000))


class Workbench:
    """The browser workbench on one viser server.

    Args:
        preset: A preset file or shipped preset name (default: ``default`` if shipped).
        scenario: Start from this scenario instead of a preset.
        host, port: Where to serve (viser may pick the next free port).
        preset_dir: Directory listed in the preset dropdown (default ``presets/``).
        allow_origins: Browser origins allowed besides the served page itself
            (``["*"]``: any); see `workbench.app.origin`.
        warm_up: Run one mission before serving (numba compiles on first use).
        plots: Compute the panel plots after each run.
        plot_delay: Recompute the plots once the controls have been still this long, s.
    """

    def __init__(
        self,
        *,
        preset: str | Path | None = None,
        scenario: Scenario | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        preset_dir: Path | None = None,
        warm_up: bool = True,
        plots: bool = True,
        plot_delay: float = PLOT_DELAY_S,
        allow_origins: Sequence[str] = (),
    ) -> None:
        self.origin_policy = OriginPolicy.from_options(allow_origins)  # bad input fails before any work
        self.preset_dir = Path(preset_dir) if preset_dir is not None else PRESET_DIR
        self.refused_origins: deque[str] = deque(maxlen=32)
        self._state_lock = threading.RLock()
        self._draw_lock = threading.RLock()
        self._suppress = 0
        self._plots_enabled = plots
        self._plot_delay = float(plot_delay)
        self._uploaded: dict[str, Scenario] = {}
        self.notifications: deque[tuple[str, str, str]] = deque(maxlen=200)
        self.last_error: str | None = None
        self.last_download: tuple[str, bytes] | None = None
        self.drawn_scenario: Scenario | None = None
        self.batch: MissionBatch | None = None  # the mission on screen
        self.others: tuple[MissionBatch, ...] = ()  # its comparison runs (other strategies), once plotted
        self._others_of: MissionBatch | None = None
        self.last_snapshot_error: str | None = None
        self.stats = _Stats()
        self._drawn_cond = threading.Condition()
        self._playing = False
        self._play_thread: threading.Thread | None = None
        self._closing = threading.Event()

        base, label = self._initial_scenario(preset, scenario)
        self._base = base
        self._leader_dir = _direction(base.leader.velocity)
        if warm_up:
            self._warm_up(base)

        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner; `serve` prints the URL
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        try:  # before any state exists that a foreign page could read
            install_origin_check(self.server, self.origin_policy, on_refused=self._on_refused_origin)
        except WorkbenchError:
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()
            raise
        self._preset_label = label
        self.server.gui.configure_theme(control_width="large", show_share_button=False, show_logo=False,
                                        brand_color=(31, 111, 209))
        self.server.gui.set_panel_label("Aerial Docking Workbench")
        self.scene = SceneView(self.server)
        self._build_gui(base, label)
        self._set_camera(base, move_clients=False)
        self._worker: LatestWorker[_Request] = LatestWorker(self._run_request)
        self.server.on_client_connect(self._on_connect)
        self._submit("start", move_camera=True)

    # --- lifecycle -----------------------------------------------------------------------
    @property
    def url(self) -> str:
        return url_for(self.server.get_host(), self.server.get_port())

    def _on_refused_origin(self, origin: str) -> None:
        if origin in self.refused_origins:
            return  # a refused page retries every second; say it once
        self.refused_origins.append(origin)
        log.warning("workbench: refused a websocket from the page at Origin %s; if that is you, "
                    "serve with --allow-origin %s", origin, origin)

    def stop(self) -> None:
        """Stop playback, the worker and the server."""
        self._closing.set()
        self._playing = False
        if self._play_thread is not None:
            self._play_thread.join(2.0)
        self._worker.stop()
        with contextlib.redirect_stdout(io.StringIO()):  # "(viser) Server stopped"
            self.server.stop()

    def __enter__(self) -> "Workbench":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def worker_dropped(self) -> int:
        """How many requests were superseded before they ran."""
        return self._worker.dropped

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until every requested mission has been computed and drawn."""
        return self._worker.wait_idle(timeout)

    def wait_drawn(self, seq: int, timeout: float = 30.0) -> bool:
        """Block until the request ``seq`` (or a newer one) has been drawn."""
        with self._drawn_cond:
            return self._drawn_cond.wait_for(lambda: self.stats.drawn_seq >= seq, timeout)

    # --- scenario <-> controls --------------------------------------------------------------
    def _initial_scenario(self, preset: str | Path | None, scenario: Scenario | None) -> tuple[Scenario, str]:
        if scenario is not None:
            return scenario, DEFAULTS_LABEL
        if preset is not None:
            sc = Scenario.load(preset)
            p = Path(preset)
            if (self.preset_dir / f"{p.stem}.toml").is_file() and not p.is_file():
                return sc, p.stem  # a shipped preset by name
            if p.is_file() and p.resolve().parent == self.preset_dir.resolve():
                return sc, p.stem
            label = f"file: {p.name}"
            self._uploaded[label] = sc
            return sc, label
        default = self.preset_dir / "default.toml"
        if default.is_file():
            return Scenario.load(default), "default"
        return Scenario(), DEFAULTS_LABEL

    def shipped_presets(self) -> dict[str, Path]:
        """``{name: file}`` of every preset in the preset directory."""
        return {p.stem: p for p in sorted(self.preset_dir.glob("*.toml")) if p.is_file()}

    def preset_names(self) -> list[str]:
        """The dropdown's entries: built-in defaults, every file in the preset directory, uploads."""
        return [DEFAULTS_LABEL, *self.shipped_presets(), *self._uploaded]

    def scenario_from_controls(self) -> Scenario:
        """The scenario the controls describe (the loaded preset plus every control); validated."""
        data: dict[str, dict[str, Any]] = {}
        for spec in CONTROLS:
            value = self.controls[spec.label].value
            if spec.kind == "slider":
                value = round(float(value), 6)  # 0.30000000000000004 from the browser is 0.3
            elif spec.kind in ("int", "number"):
                value = int(round(float(value)))
            if spec.section == "leader" and spec.key == "speed":
                data.setdefault("leader", {})["velocity"] = [float(x) for x in self._leader_dir * value]
                continue
            data.setdefault(spec.section, {})[spec.key] = value
        return Scenario.from_dict(data, base=self._base)

    def set_control(self, label: str, value: Any) -> None:
        """Set a control as if the user had moved it (runs its callback)."""
        self.controls[label].value = value

    def load_scenario(self, scenario: Scenario, *, label: str | None = None) -> None:
        """Make ``scenario`` the base, set every control from it and re-run."""
        with self._state_lock:
            self._suppress += 1
            try:
                self._base = scenario
                self._leader_dir = _direction(scenario.leader.velocity)
                for spec in CONTROLS:
                    handle = self.controls[spec.label]
                    value = control_value(scenario, spec)
                    if spec.kind in ("slider", "int"):
                        if value < handle.min:
                            handle.min = type(handle.min)(math.floor(value))
                        if value > handle.max:
                            handle.max = type(handle.max)(math.ceil(value))
                    handle.value = value
                self.gui_preset_info.content = _describe(scenario)
                if label is not None:
                    names = self.preset_names()
                    if list(self._preset.options) != names:
                        self._preset.options = names
                    self._preset.value = label  # type: ignore[misc]  # viser 1.1 types .value as read-only
                    self._preset_label = label
            finally:
                self._suppress -= 1
        self._submit("preset", move_camera=True)

    def load_preset(self, name: str) -> None:
        """Load a dropdown entry (a preset name, an uploaded file or the defaults).

        The name is looked up among the dropdown's own entries, never used as a path:
        a websocket client can send any value, and ``../x`` or ``/abs/path`` must not
        read a file.

        Raises:
            ScenarioError: ``name`` is not one of the entries.
        """
        shipped = self.shipped_presets()
        if name == DEFAULTS_LABEL:
            sc = Scenario()
        elif name in self._uploaded:
            sc = self._uploaded[name]
        elif name in shipped:
            sc = Scenario.load(shipped[name])
        else:
            raise ScenarioError("preset", name, "one of the presets in the dropdown")
        self.load_scenario(sc, label=name)

    def load_preset_text(self, text: str | bytes, *, filename: str = "uploaded.toml") -> bool:
        """Validate and load an uploaded preset; on error notify (naming the bad key) and keep the scene.

        At most `MAX_UPLOAD_BYTES` are read, and the `MAX_UPLOADS` most recent uploads
        are kept in the dropdown.
        """
        filename = clip(Path(str(filename)).name or "uploaded.toml", 40)
        size = len(text.encode("utf-8") if isinstance(text, str) else text)
        if size > MAX_UPLOAD_BYTES:
            self._notify("Preset rejected", f"{filename} is {size / 1024:.0f} kB; a preset is at most "
                                            f"{MAX_UPLOAD_BYTES // 1024} kB of TOML")
            return False
        try:
            if isinstance(text, bytes):
                text = text.decode("utf-8")
            sc = Scenario.from_toml(text, source=filename)
        except UnicodeDecodeError:
            self._notify("Preset rejected", f"{filename} is not a UTF-8 text (TOML) file.")
            return False
        except ScenarioError as exc:
            self._notify("Preset rejected", f"{filename}: {exc}")
            return False
        label = f"uploaded: {filename}"
        self._uploaded.pop(label, None)  # a re-upload moves to the end
        self._uploaded[label] = sc
        while len(self._uploaded) > MAX_UPLOADS:
            self._uploaded.pop(next(iter(self._uploaded)))
        self.load_scenario(sc, label=label)
        return True

    def preset_toml(self) -> tuple[str, bytes]:
        """The current scenario as a preset file: (filename, TOML bytes)."""
        sc = self.scenario_from_controls()
        stem = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in (sc.name or "scenario"))
        return f"{stem}.toml", sc.to_toml().encode("utf-8")

    # --- GUI ----------------------------------------------------------------------------------
    def _build_gui(self, base: Scenario, label: str) -> None:
        gui = self.server.gui
        docs = field_docs()
        self.gui_verdict = gui.add_markdown("*computing the first mission…*")
        self.gui_status = gui.add_markdown("")
        self.controls: dict[str, Any] = {}
        folders: dict[str, Any] = {}
        for spec in CONTROLS:
            if spec.folder not in folders:
                folders[spec.folder] = gui.add_folder(spec.folder)
            with folders[spec.folder]:
                self.controls[spec.label] = self._add_control(spec, base, docs)
        with folders[MISSION_FOLDER]:
            self.gui_paper = gui.add_checkbox("Show paper-literal path", initial_value=False,
                                              hint="The paper's own (uncorrected) solution from the start, "
                                                   "to the first plan's hypothesis")
        for spec in CONTROLS:
            self.controls[spec.label].on_update(self._guard(self._on_control))
        self.gui_paper.on_update(self._guard(self._on_paper))

        with gui.add_folder("Playback"):
            self.gui_play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.gui_time = gui.add_slider("Time (s)", min=0.0, max=10.0, step=0.02, initial_value=0.0)
            self.gui_speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
        self.gui_play.on_click(self._guard(self._on_play))
        self.gui_time.on_update(self._guard(self._on_time))

        with gui.add_folder("Presets"):
            self._preset = gui.add_dropdown("Preset", self.preset_names(), initial_value=label)
            self.gui_preset_info = gui.add_markdown(_describe(base))
            self.gui_save = gui.add_button("Save preset", icon=viser.Icon.DOWNLOAD,
                                           hint="Download the current settings as a TOML preset")
            self.gui_upload = gui.add_upload_button("Load preset file", icon=viser.Icon.UPLOAD, mime_type=".toml",
                                                    hint="Upload a TOML preset; it is validated before use")
        self._preset.on_update(self._guard(self._on_preset))
        self.gui_save.on_click(self._guard(self._on_save))
        self.gui_upload.on_upload(self._guard(self._on_upload))

        with gui.add_folder("Export"):
            self.gui_snapshot = gui.add_button(
                "Snapshot", icon=viser.Icon.CAMERA,
                hint="Download a zip: your 3-D view, every figure (HTML/PNG/SVG), scenario, metrics, recording")
        self.gui_snapshot.on_click(self._guard(self._on_snapshot))

        panel = gui.add_panel()
        with panel.add_tab("Plots", viser.Icon.CHART_LINE):
            import plotly.graph_objects as go

            self.plots = {
                key: gui.add_plotly(go.Figure(), aspect=1.15, config={"displayModeBar": False})
                for key in ("xy", "snap", "relative", "limits")
            }
        with panel.add_tab("Metrics", viser.Icon.LIST_NUMBERS):
            self.gui_metrics = gui.add_markdown("")
            self.gui_legend = gui.add_markdown(_LEGEND)
        gui.main_panel.dock_right()
        gui.main_panel.set_width(340)
        panel.dock_left()
        panel.set_width(360)

    def _add_control(self, spec: ControlSpec, base: Scenario, docs: dict) -> Any:
        gui = self.server.gui
        value = control_value(base, spec)
        hint = _hint(spec, docs)
        if spec.kind == "slider":
            lo, hi = min(spec.lo, math.floor(value)), max(spec.hi, math.ceil(value))
            return gui.add_slider(spec.label, min=float(lo), max=float(hi), step=spec.step, initial_value=float(value),
                                  hint=hint)
        if spec.kind == "int":
            lo, hi = min(int(spec.lo), int(value)), max(int(spec.hi), int(value))
            return gui.add_slider(spec.label, min=lo, max=hi, step=1, initial_value=int(value), hint=hint)
        if spec.kind == "number":
            return gui.add_number(spec.label, initial_value=int(value), min=int(spec.lo), max=int(spec.hi), step=1,
                                  hint=hint)
        return gui.add_dropdown(spec.label, spec.options, initial_value=str(value), hint=hint)

    def _guard(self, fn: Callable[[viser.GuiEvent], None]) -> Callable[[viser.GuiEvent], None]:
        """A GUI callback that turns every error into a notification (no traceback)."""

        def run(event: viser.GuiEvent) -> None:
            try:
                fn(event)
            except WorkbenchError as exc:
                self._notify("Invalid setting", str(exc))
            except Exception as exc:
                log.warning("workbench UI callback failed: %s: %s", type(exc).__name__, exc)
                self._notify("Something went wrong", f"{type(exc).__name__}: {exc}")

        return run

    def _on_connect(self, client: viser.ClientHandle) -> None:
        try:
            if self.last_error:
                client.add_notification(title="Last change not applied", body=self.last_error, color="yellow",
                                        auto_close_seconds=8.0)
        except Exception as exc:
            log.warning("workbench: client connect: %s", exc)

    def _on_control(self, event: viser.GuiEvent) -> None:
        with self._state_lock:
            if self._suppress:
                return
            label = getattr(event.target, "label", "control")
            self._submit(label)

    def _on_paper(self, event: viser.GuiEvent) -> None:
        with self._draw_lock:
            with self.server.atomic():
                self.scene.set_paper_visible(bool(self.gui_paper.value))
            self.server.flush()
        d = self.scene.data
        if self.gui_paper.value and d is not None and d.paper is None:
            self._notify("No paper-literal path", d.paper_reason or "the paper's system has no solution here",
                         color="yellow")

    def _on_preset(self, event: viser.GuiEvent) -> None:
        with self._state_lock:
            if self._suppress:
                return
            name = self._preset.value
            if not isinstance(name, str) or name not in self.preset_names():
                # viser does not check a client's value against the options: put the
                # dropdown back and refuse, without touching the file system
                self._suppress += 1
                try:
                    self._preset.value = self._preset_label  # type: ignore[misc]  # viser 1.1 types .value as read-only
                finally:
                    self._suppress -= 1
                raise ScenarioError("preset", name, "one of the presets in the dropdown")
        self.load_preset(name)

    def _on_save(self, event: viser.GuiEvent) -> None:
        name, content = self.preset_toml()
        self.last_download = (name, content)
        if event.client is not None:
            event.client.send_file_download(name, content, save_immediately=True)
        else:
            self.server.send_file_download(name, content, save_immediately=True)

    def _on_snapshot(self, event: viser.GuiEvent) -> None:
        threading.Thread(target=self.snapshot, args=(event.client,), name="workbench-snapshot",
                         daemon=True).start()

    def snapshot(self, client: viser.ClientHandle | None) -> bytes | None:
        """Build the snapshot zip of the mission on screen and send it to ``client``.

        Runs off the GUI thread (the Snapshot button starts it in its own thread).  The
        3-D view is the client's own render; PNG/SVG failing (no Chromium) still sends
        the zip with everything else, and a red notification says what is missing.

        Returns:
            The zip bytes (None when there was nothing to snapshot or it failed).
        """
        from workbench.export import snapshot_zip

        batch = self.batch
        if batch is None:
            self._notify_one(client, "Snapshot", "No mission to snapshot yet.", color="yellow")
            return None
        others = self.others if self._others_of is batch else ()
        note = self._notify_one(client, "Snapshot", "Building the snapshot (figures, images, recording)…",
                                color="blue", loading=True, auto_close=None)
        problems: list[str] = []
        view_png = None
        if client is not None:
            try:
                view_png = encode_png(client.get_render(height=720, width=1280, transport_format="png",
                                                        timeout=20.0))
            except Exception as exc:
                problems.append(f"3-D view not captured ({type(exc).__name__}: {exc})")
        try:
            data = snapshot_zip(batch, view_png=view_png, others=others)
        except Exception as exc:
            log.warning("workbench snapshot failed: %s: %s", type(exc).__name__, exc)
            self.last_snapshot_error = f"{type(exc).__name__}: {exc}"
            self._close_note(note)
            self._notify_one(client, "Snapshot failed", self.last_snapshot_error)
            return None
        problems += _zip_notices(data)
        self.last_download = ("snapshot.zip", data)
        self.last_snapshot_error = "; ".join(problems) or None
        self._close_note(note)
        if client is not None:
            client.send_file_download("snapshot.zip", data, save_immediately=True)
        else:
            self.server.send_file_download("snapshot.zip", data, save_immediately=True)
        if problems:
            self._notify_one(client, "Snapshot incomplete", "; ".join(problems))
        else:
            self._notify_one(client, "Snapshot", f"snapshot.zip ({len(data) / 1e6:.1f} MB) sent.", color="green",
                             auto_close=8.0)
        return data

    def _notify_one(self, client: viser.ClientHandle | None, title: str, body: str, *, color: str = "red",
                    loading: bool = False, auto_close: float | None = 10.0) -> Any:
        """A notification in one tab (every tab when ``client`` is None); returns its handle."""
        body = clip(body, NOTE_CHARS)
        self.notifications.append((title, body, color))
        if client is None:
            if color == "red":
                self._notify(title, body, color=color)
            return None
        try:
            # viser types the colour as a Literal of names; ours are those names, as plain str
            return client.add_notification(title=title, body=body, color=color, loading=loading,  # type: ignore[call-overload]
                                           with_close_button=not loading, auto_close_seconds=auto_close)
        except Exception as exc:
            log.debug("workbench: notification not delivered: %s", exc)
            return None

    @staticmethod
    def _close_note(note: Any) -> None:
        if note is not None:
            try:
                note.remove()
            except Exception as exc:
                log.debug("workbench: notification not removed: %s", exc)

    def _on_upload(self, event: viser.GuiEvent) -> None:
        f = event.target.value
        self.load_preset_text(f.content, filename=f.name or "uploaded.toml")

    # --- playback ----------------------------------------------------------------------------
    def _on_time(self, event: viser.GuiEvent) -> None:
        with self._draw_lock:
            with self.server.atomic():
                self.scene.show_time(float(self.gui_time.value))
            self.server.flush()

    def _on_play(self, event: viser.GuiEvent) -> None:
        self.set_playing(not self._playing)

    def set_playing(self, playing: bool) -> None:
        """Start or pause playback (from the start again when at the end).

        Pausing returns once the playback thread has made its last step.
        """
        with self._state_lock:
            if playing == self._playing:
                return
            self._playing = playing
            self.gui_play.label = "Pause" if playing else "Play"
            self.gui_play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
            previous = self._play_thread
            if playing:
                d = self.scene.data
                if d is not None and self.gui_time.value >= d.t_end - 1e-6:
                    self.gui_time.value = 0.0  # type: ignore[misc]
                self._play_thread = threading.Thread(target=self._play_loop, name="workbench-playback", daemon=True)
                self._play_thread.start()
        if not playing and previous is not None and previous is not threading.current_thread():
            previous.join(2.0)

    def _play_loop(self) -> None:
        last = time.perf_counter()
        me = threading.current_thread()
        while self._playing and self._play_thread is me and not self._closing.is_set():
            time.sleep(1.0 / 30.0)
            if not self._playing or self._play_thread is not me:
                return
            now = time.perf_counter()
            speed = float(str(self.gui_speed.value).rstrip("x"))
            try:
                d = self.scene.data
                t_end = d.t_end if d is not None else 0.0
                t = min(float(self.gui_time.value) + (now - last) * speed, t_end)
                self.gui_time.value = round(t, 3)  # type: ignore[misc]  # its callback moves the scene
                if t >= t_end:
                    self.set_playing(False)
            except Exception as exc:
                log.warning("workbench playback: %s: %s", type(exc).__name__, exc)
                self.set_playing(False)
            last = now

    # --- missions ----------------------------------------------------------------------------
    def _submit(self, reason: str, *, move_camera: bool = False) -> int | None:
        """Build the scenario from the controls and queue it (latest wins)."""
        t0 = time.perf_counter()
        with self._state_lock:
            try:
                sc = self.scenario_from_controls()
            except ScenarioError as exc:
                self._problem(f"{exc}")
                return None
            return self._worker.submit(_Request(sc, t0, reason, move_camera))

    def _warm_up(self, scenario: Scenario) -> None:
        from workbench.mission import run_missions

        try:
            batch = run_missions(scenario, record_particles=RECORD_PARTICLES)
            build_scene_data(batch)
            if self._plots_enabled:
                panel_figures(batch)
        except Exception as exc:
            log.warning("workbench warm-up: %s: %s", type(exc).__name__, exc)

    def _run_request(self, req: _Request, seq: int) -> None:
        from workbench.mission import run_missions

        sc = req.scenario
        try:
            t_run = time.perf_counter()
            batch = run_missions(sc, record_particles=RECORD_PARTICLES)
            self.stats.mission_ms.append((time.perf_counter() - t_run) * 1e3)
        except WorkbenchError as exc:
            self._problem(f"{exc}")
            return
        except Exception as exc:
            log.warning("workbench mission failed: %s: %s", type(exc).__name__, exc)
            self._problem(f"the mission failed ({type(exc).__name__}: {exc})")
            return
        self.stats.runs += 1
        problem = plan_problem(batch)
        if problem is not None:
            self._problem(problem, title="No valid plan")
            return
        data = build_scene_data(batch)
        with self._draw_lock:
            t_end = data.t_end
            with self.server.atomic():
                # a new scenario (preset) starts at t = 0; a changed control keeps the time
                t = 0.0 if req.move_camera else min(float(self.gui_time.value), t_end)
                self.scene.show(data, t)
                self.gui_time.max = max(round(t_end, 2), 0.02)
                if float(self.gui_time.value) != t:
                    self.gui_time.value = t  # type: ignore[misc]  # its callback finds the scene already at t
                self.gui_verdict.content = verdict_text(batch)
                self.gui_status.content = ""
                self.gui_metrics.content = metrics_markdown(batch)
            self.server.flush()
            done = time.perf_counter()
            self.stats.flush_ms.append((done - req.t_request) * 1e3)
            self.stats.timeline.append((time.time() - (done - req.t_request), time.time()))
            self.batch = batch
            self.drawn_scenario = sc
            self.last_error = None
        if req.move_camera:
            self._set_camera(sc, move_clients=True, camera=data.camera)
        with self._drawn_cond:
            self.stats.drawn_seq = seq
            self._drawn_cond.notify_all()
        # the plots wait for a short pause in the changes: while a slider is dragged the
        # scene keeps up, and the browser's (slow) plot redraw does not hold it back
        if self._plots_enabled and self._worker.quiet_for(self._plot_delay):
            self._update_plots(batch)

    def _update_plots(self, batch: "MissionBatch") -> None:
        from workbench.mission import run_missions

        sc = batch.scenario
        others = []
        for strategy in ("greedy", "naive"):
            if strategy == sc.mission.strategy:
                continue
            if self._worker.has_pending():
                return
            try:
                others.append(run_missions(sc.set("mission", "strategy", strategy)))
            except Exception as exc:
                log.warning("workbench comparison run (%s): %s: %s", strategy, type(exc).__name__, exc)
        if self._worker.has_pending():
            return
        self.others, self._others_of = tuple(others), batch
        figures = panel_figures(batch, others)
        if self._worker.has_pending():
            return
        with self.server.atomic():
            for key, fig in figures.items():
                self.plots[key].figure = fig
        self.server.flush()

    def _problem(self, message: str, *, title: str = "Invalid setting") -> None:
        """Report a scenario that cannot be shown; the last good scene stays."""
        self.last_error = message
        kept = " The scene still shows the last valid mission." if self.drawn_scenario is not None else ""
        self.gui_status.content = f"⚠️ **{title}:** {_markdown_text(clip(message, NOTE_CHARS))}.{kept}"
        self._notify(title, message + "." + kept)

    def _notify(self, title: str, body: str, *, color: str = "red") -> None:
        body = clip(body, NOTE_CHARS)
        self.notifications.append((title, body, color))
        for client in self.server.get_clients().values():
            try:
                client.add_notification(title=title, body=body, color=color,  # type: ignore[call-overload]
                                        auto_close_seconds=10.0)
            except Exception as exc:  # a tab closing right now
                log.debug("workbench: notification not delivered: %s", exc)

    def _set_camera(self, scenario: Scenario, *, move_clients: bool,
                    camera: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if camera is None:  # before the first mission: from the scenario's start
            f0, l0 = np.asarray(scenario.follower.start), np.asarray(scenario.leader.start)
            camera = camera_pose(0.5 * (f0 + l0), l0 + np.asarray(scenario.leader.velocity) * 10.0, f0)
        position, look_at = camera
        cam = self.server.initial_camera
        cam.up = (0.0, 0.0, 1.0)
        cam.position = np.asarray(position, dtype=np.float64)
        cam.look_at = np.asarray(look_at, dtype=np.float64)
        if move_clients:
            for client in self.server.get_clients().values():
                try:
                    client.camera.up_direction = (0.0, 0.0, 1.0)
                    client.camera.position = np.asarray(position, dtype=np.float64)
                    client.camera.look_at = np.asarray(look_at, dtype=np.float64)
                except Exception as exc:
                    log.debug("workbench: camera not moved: %s", exc)


def plan_problem(batch: "MissionBatch", *, run: int = 0) -> str | None:
    """Why a mission has no valid plan to show (None when it has one)."""
    sc = batch.scenario
    if not batch.records and batch.metrics and batch.metrics[run]["end"] in ("docked", "collision"):
        how = "docked" if batch.metrics[run]["docked"] else "in contact (too fast: a collision)"
        return (f"the follower starts within r_dock = {sc.mission.r_dock:g} m of the docking point: "
                f"it is {how} at t = 0, so there is nothing to plan or fly")
    if not batch.records or int(batch.records[0].selected[run]) < 0:
        return "the planner found no path to any leader hypothesis"
    sep = started_inside(batch, run=run)
    if sep is not None:
        return (f"R_s = {sc.planner.r_s:g} m is not smaller than the separation at the first plan "
                f"({sep:.2f} m): the follower starts inside the safety sphere, so there is no two-phase path")
    speed = float(np.linalg.norm(sc.leader.velocity))
    if bool(batch.records[0].all_infeasible[run]) and speed >= sc.follower.max_speed:
        # a path that breaks some limit is still flown and shown; one the follower can
        # never catch is not a mission
        return ("every candidate path breaks a follower limit: the leader at "
                f"{speed:.1f} m/s is not slower than the follower's maximum speed {sc.follower.max_speed:g} m/s")
    return None


def encode_png(image: np.ndarray) -> bytes:
    """An RGB(A) image array (uint8 or floats in [0, 1]) as PNG bytes (Pillow)."""
    from PIL import Image

    a = np.asarray(image)
    if a.dtype != np.uint8:
        a = np.clip(np.round(a * 255.0 if a.max(initial=0) <= 1.0 else a), 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()


def _zip_notices(data: bytes) -> list[str]:
    """The notices (e.g. PNG/SVG skipped) a snapshot zip's ``snapshot.json`` lists."""
    import json
    import zipfile

    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            name = next(n for n in zf.namelist() if n.endswith("/snapshot.json") or n == "snapshot.json")
            return [str(x) for x in json.loads(zf.read(name)).get("notices", [])]
    except Exception as exc:
        return [f"snapshot.json unreadable ({type(exc).__name__})"]


def _direction(v: Sequence[float]) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a))
    return a / n if n > 0 else np.array([1.0, 0.0, 0.0])


def _markdown_text(text: str) -> str:
    """``text`` inside markdown with no HTML, link, image or code span coming from it."""
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return "".join("\\" + ch if ch in "\\`[]" else ch for ch in text)


def _describe(scenario: Scenario) -> str:
    text = clip(scenario.description or "", NOTE_CHARS)
    return f"<small>{_markdown_text(text)}</small>" if text else ""


def _hint(spec: ControlSpec, docs: dict) -> str:
    if spec.section == "leader" and spec.key == "speed":
        return "leader speed |velocity|, m/s (direction kept)"
    return docs[spec.section][spec.key][2]


_LEGEND = """
**Scene legend**

- blue: leader and its true track · orange: follower and its flown track
- dots: hypotheses at the last re-plan, coloured by weight (yellow = heaviest)
- thin grey: every candidate path · bold green: the plan in force
- magenta ball: phase switch of the plan in force · black dots: re-plan instants
- blue sphere: safety radius R_s around the docking point · violet: paper-literal path
"""


def iter_labels() -> Iterator[str]:
    """Every control label in panel order (for tests and docs)."""
    for spec in CONTROLS:
        yield spec.label
    yield "Show paper-literal path"
