"""The workbench server, headless (no browser): controls → missions → scene, errors, presets."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from workbench.app.scene import build_scene_data
from workbench.app.server import CONTROLS, DEFAULTS_LABEL, Workbench, iter_labels
from workbench.mission import run_missions
from workbench.scenario import PRESET_DIR, Scenario

FIVE = ("w1", "w2", "R_s", "Leader speed", "Noise")


class FakeClient:
    """Stands in for a connected browser tab: records the notifications it is sent."""

    def __init__(self) -> None:
        self.notes: list[dict[str, Any]] = []

    def add_notification(self, **kwargs: Any) -> None:
        self.notes.append(kwargs)


@pytest.fixture(scope="module")
def wb(free_port: Callable[[], int]) -> Iterator[Workbench]:
    bench = Workbench(port=free_port(), plot_delay=0.05)
    assert bench.wait_idle(120)
    yield bench
    bench.stop()


@pytest.fixture()
def fresh(wb: Workbench) -> Workbench:
    """The module's workbench, back on the default preset with nothing pending."""
    wb.set_playing(False)
    wb.load_preset("default")
    assert wb.wait_idle(60)
    assert wb.last_error is None
    return wb


def scene_state(wb: Workbench) -> dict[str, np.ndarray]:
    h = wb.scene.handles
    return {
        "follower_track": np.array(h["follower_track"].points),
        "leader_track": np.array(h["leader_track"].points),
        "plan": np.array(h["plan"].points),
        "candidates": np.array(h["candidates"].points),
        "safety": np.array([h["safety_fill"].radius]),
    }


def changed(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return any(a[k].shape != b[k].shape or not np.allclose(a[k], b[k]) for k in a)


def assert_scene_is(wb: Workbench, scenario: Scenario) -> None:
    """The scene on screen is exactly a fresh headless run of ``scenario``."""
    assert wb.drawn_scenario == scenario
    expected = build_scene_data(run_missions(scenario, record_particles=400))
    np.testing.assert_allclose(wb.scene.handles["follower_track"].points, expected.follower_track, atol=1e-5)
    np.testing.assert_allclose(wb.scene.handles["leader_track"].points, expected.leader_track, atol=1e-5)


def test_serves_the_viser_page(wb: Workbench) -> None:
    assert wb.server.get_host() == "127.0.0.1"
    with urllib.request.urlopen(wb.url, timeout=10) as resp:
        assert resp.status == 200
        assert b"<html" in resp.read(4096).lower()


def test_controls_have_the_documented_labels_in_folders(wb: Workbench) -> None:
    labels = list(iter_labels())
    assert labels[:5] == list(FIVE)
    assert set(labels) >= {"q", "c", "n_L max", "Seed", "Estimator", "Strategy", "Re-plan period",
                           "Show paper-literal path"}
    assert wb.controls["Strategy"].options == ("greedy", "naive", "no-replan")
    assert wb.controls["Estimator"].options == ("filter", "paper")


@pytest.mark.parametrize(
    "label, value, field",
    [
        ("w1", 2.5, ("planner", "w1")),
        ("w2", 2.2, ("planner", "w2")),
        ("R_s", 1.0, ("planner", "r_s")),
        ("Noise", 1.0, ("estimator", "noise")),
        ("q", 2.0, ("planner", "q")),
        # c (the weight of t_f in the selection cost) picks the same paths here: re-run only
        ("c", 3.0, ("planner", "c")),
        ("n_L max", 20, ("estimator", "n_l_max")),
        ("Seed", 7, ("mission", "seed")),
        ("Estimator", "paper", ("estimator", "kind")),
        ("Strategy", "naive", ("mission", "strategy")),
        ("Re-plan period", 0.5, ("mission", "replan_period")),
    ],
)
def test_each_control_reruns_the_mission_and_changes_the_scene(
    fresh: Workbench, label: str, value: Any, field: tuple[str, str]
) -> None:
    wb = fresh
    runs, before = wb.stats.runs, scene_state(wb)
    wb.set_control(label, value)
    assert wb.wait_idle(60)
    assert wb.stats.runs > runs, "the mission was not re-run"
    assert wb.last_error is None
    assert getattr(getattr(wb.drawn_scenario, field[0]), field[1]) == value
    if label != "c":
        assert changed(before, scene_state(wb)), "the scene nodes did not change"
    assert_scene_is(wb, Scenario.load("default").set(*field, value))


def test_leader_speed_keeps_the_direction(fresh: Workbench) -> None:
    wb = fresh
    wb.load_scenario(Scenario.load("default").set("leader", "velocity", [3.0, 4.0, 0.0]))
    assert wb.wait_idle(60)
    assert wb.controls["Leader speed"].value == pytest.approx(5.0)
    before = scene_state(wb)
    wb.set_control("Leader speed", 2.0)
    assert wb.wait_idle(60)
    assert wb.drawn_scenario is not None
    np.testing.assert_allclose(wb.drawn_scenario.leader.velocity, [1.2, 1.6, 0.0])
    assert changed(before, scene_state(wb))


@pytest.mark.parametrize(
    "label, value, title, needle",
    [
        ("R_s", 9.0, "No valid plan", "R_s = 9"),
        ("Leader speed", 12.0, "No valid plan", "maximum speed"),
        ("Re-plan period", 0.3333, "Invalid setting", "mission.replan_period"),
    ],
)
def test_invalid_combination_notifies_and_keeps_the_last_good_scene(
    fresh: Workbench, label: str, value: float, title: str, needle: str,
    monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str],
) -> None:
    wb = fresh
    tabs = [FakeClient(), FakeClient()]
    monkeypatch.setattr(wb.server, "get_clients", lambda: dict(enumerate(tabs)))
    good, before = wb.drawn_scenario, scene_state(wb)
    wb.set_control(label, value)
    assert wb.wait_idle(60)
    for tab in tabs:  # every tab is told, in red, naming what is wrong
        assert tab.notes, "no notification"
        note = tab.notes[-1]
        assert note["title"] == title and needle in note["body"] and note["color"] == "red"
    assert needle in wb.gui_status.content
    assert wb.drawn_scenario == good
    assert not changed(before, scene_state(wb)), "the last good scene was not kept"
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err
    # and a valid value afterwards is drawn again, clearing the message
    wb.set_control(label, {"R_s": 1.4, "Leader speed": 3.0, "Re-plan period": 0.5}[label])
    assert wb.wait_idle(60)
    assert wb.last_error is None and wb.gui_status.content == ""


def test_rapid_concurrent_changes_end_with_the_last_value(fresh: Workbench) -> None:
    wb = fresh
    runs = wb.stats.runs
    barrier = threading.Barrier(4)

    def hammer(k: int) -> None:
        barrier.wait()
        for i in range(25):
            label = FIVE[(i + k) % 3]  # w1, w2, R_s: all valid over this range
            wb.set_control(label, round(1.0 + 0.05 * ((i * 7 + k * 3) % 19), 2))

    threads = [threading.Thread(target=hammer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wb.set_control("w1", 2.35)
    assert wb.wait_idle(60)
    final = wb.scenario_from_controls()
    assert final.planner.w1 == 2.35
    assert wb.worker_dropped > 0, "no request was superseded: the test did not stress the worker"
    assert wb.stats.runs - runs < 101, "stale requests were not dropped"
    assert_scene_is(wb, final)


def test_playback_scrubs_vehicles_hypotheses_and_plan(fresh: Workbench) -> None:
    wb = fresh
    d = wb.scene.data
    assert d is not None
    h = wb.scene.handles
    wb.gui_time.value = 0.0  # type: ignore[misc]  # viser 1.1 types .value as read-only
    np.testing.assert_allclose(h["follower"].position, d.follower_p[0], atol=1e-5)
    cloud0, plan0 = np.array(h["hypotheses"].points), np.array(h["plan"].points)
    wb.gui_time.value = 3.5  # type: ignore[misc]
    i = d.row(3.5)
    np.testing.assert_allclose(h["follower"].position, d.follower_p[i], atol=1e-5)
    np.testing.assert_allclose(h["leader"].position, d.leader_p[i], atol=1e-5)
    np.testing.assert_allclose(h["safety"].position, d.leader_p[i] + d.dock_offset, atol=1e-5)
    assert not np.allclose(h["hypotheses"].points, cloud0), "hypotheses did not follow the time"
    assert not np.allclose(h["plan"].points, plan0), "the plan in force did not follow the time"
    np.testing.assert_allclose(h["plan"].points, d.plan(d.plan_index(3.5)))
    # play advances the time, pause stops it
    wb.gui_time.value = 0.0  # type: ignore[misc]
    wb.set_playing(True)
    deadline = time.monotonic() + 60  # a bound for a broken loop, not a measurement
    while float(wb.gui_time.value) == 0.0 and time.monotonic() < deadline:
        time.sleep(0.02)
    wb.set_playing(False)  # returns once the playback thread has made its last step
    t = float(wb.gui_time.value)
    assert 0.0 < t <= d.t_end
    time.sleep(0.2)
    assert float(wb.gui_time.value) == t
    assert wb.gui_time.max == pytest.approx(round(d.t_end, 2))


def test_plots_metrics_and_verdict_follow_each_run(fresh: Workbench) -> None:
    wb = fresh
    assert wb.gui_verdict.content.startswith("**Docked** in")
    assert wb.batch is not None
    m = wb.batch.metrics[0]
    assert f"{m['time_to_dock']:.2f} s" in wb.gui_verdict.content
    for key in ("time to dock", "closest approach", "contact speed", "tracking error", "peak tilt", "snap xy, flown",
                "re-plans"):
        assert key in wb.gui_metrics.content
    snap = wb.plots["snap"].figure
    names = [tr.name for tr in snap.data]
    assert any(n.startswith("greedy, flown") for n in names) and any(n.startswith("naive, flown") for n in names)
    xy_before = wb.plots["xy"].figure.data[1].y
    metrics_before = wb.gui_metrics.content
    wb.set_control("w2", 3.0)
    assert wb.wait_idle(60)
    assert not np.array_equal(wb.plots["xy"].figure.data[1].y, xy_before)
    assert wb.gui_metrics.content != metrics_before
    replans = [tr for tr in wb.plots["xy"].figure.data if tr.name == "re-plan (new path)"]
    assert wb.batch is not None
    assert replans and len(replans[0].x) == len(wb.batch.path_times[0])
    # built without plotly's validation for speed: the same figures as validated ones
    from workbench.app.panel_plots import panel_figures

    checked = panel_figures(wb.batch, validate=True)
    for key, fig in panel_figures(wb.batch).items():
        assert json.loads(fig.to_json()) == json.loads(checked[key].to_json()), key


def test_preset_dropdown_lists_every_file_and_sets_every_control(fresh: Workbench) -> None:
    wb = fresh
    stems = sorted(p.stem for p in PRESET_DIR.glob("*.toml"))
    assert list(wb._preset.options)[: len(stems) + 1] == [DEFAULTS_LABEL, *stems]
    assert wb._preset.value == "default"
    target = "paper_fig6_speed_2"
    wb._preset.value = target  # type: ignore[misc]  # as if chosen in the browser
    assert wb.wait_idle(60)
    sc = Scenario.load(target)
    assert wb.drawn_scenario == sc
    for spec in CONTROLS:
        value = wb.controls[spec.label].value
        if spec.label == "Leader speed":
            assert value == pytest.approx(np.linalg.norm(sc.leader.velocity))
        else:
            assert value == getattr(getattr(sc, spec.section), spec.key)


def test_save_preset_downloads_the_current_scenario(fresh: Workbench) -> None:
    wb = fresh
    wb.set_control("w1", 2.2)
    wb.set_control("Strategy", "naive")
    assert wb.wait_idle(60)
    wb.gui_save.value = True  # type: ignore[misc]  # a click
    assert wb.last_download is not None
    name, content = wb.last_download
    assert name.endswith(".toml")
    back = Scenario.from_toml(content.decode("utf-8"))
    assert back == wb.scenario_from_controls() == wb.drawn_scenario
    assert back.planner.w1 == 2.2 and back.mission.strategy == "naive"


def upload(wb: Workbench, name: str, content: bytes) -> None:
    """What viser does when a browser finishes uploading a file to the button."""
    from viser import GuiEvent, UploadedFile

    handle = wb.gui_upload
    handle._impl.value = UploadedFile(name, content)
    for cb in handle._impl.update_cb:
        cb(GuiEvent(client=None, client_id=None, target=handle))


def test_uploaded_preset_is_validated(fresh: Workbench, monkeypatch: pytest.MonkeyPatch) -> None:
    wb = fresh
    tab = FakeClient()
    monkeypatch.setattr(wb.server, "get_clients", lambda: {1: tab})
    good = wb.drawn_scenario
    upload(wb, "bad.toml", b"[planner]\nw1 = 2.0\nw9 = 1.0\n")
    assert wb.wait_idle(60)
    assert tab.notes and tab.notes[-1]["title"] == "Preset rejected"
    assert "planner.w9" in tab.notes[-1]["body"] and "bad.toml" in tab.notes[-1]["body"]
    assert wb.drawn_scenario == good
    upload(wb, "broken.toml", b"[planner\nw1 = ")
    assert "valid TOML" in tab.notes[-1]["body"]
    text = Scenario.load("default").set("planner", "w2", 2.6).set("mission", "seed", 3).to_toml()
    upload(wb, "mine.toml", text.encode())
    assert wb.wait_idle(60)
    assert wb.drawn_scenario is not None
    assert wb.drawn_scenario.planner.w2 == 2.6 and wb.drawn_scenario.mission.seed == 3
    assert wb.controls["w2"].value == 2.6 and wb._preset.value == "uploaded: mine.toml"


def test_paper_literal_toggle(fresh: Workbench) -> None:
    wb = fresh
    h = wb.scene.handles["paper"]
    assert not h.visible
    wb.gui_paper.value = True  # type: ignore[misc]
    assert h.visible and np.array(h.points).shape[0] > 10
    wb.gui_paper.value = False  # type: ignore[misc]
    assert not h.visible


def test_serve_command_prints_the_url_warns_on_public_host_and_stops_on_ctrl_c(
        tmp_path: Path, free_port: Callable[[], int]) -> None:
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "workbench.cli", "serve", "--host", "0.0.0.0", "--port", str(port)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    try:
        assert proc.stdout is not None
        line = ""
        deadline = time.time() + 120
        while time.time() < deadline and "http://" not in line:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
        assert re.search(rf"http://\S+:{port}", line), line
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=10) as resp:
            assert resp.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        err = proc.stderr.read() if proc.stderr else ""
        assert "reachable from the network" in err and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()


def test_help_lists_serve() -> None:
    out = subprocess.run([sys.executable, "-m", "workbench.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "serve" in out.stdout
