"""The workbench in a real browser: headless Chromium (Debian's) driven by Playwright.

Screenshots go to ``test-artifacts/`` (git-ignored) for a person to look at.
"""

from __future__ import annotations

import os
import re
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from workbench._browser import CHROMIUM, CHROMIUM_ARGS, VISIBLE_PROBE_JS, click_slider, slider_thumb

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not os.access(CHROMIUM, os.X_OK),
                       reason=f"no Chromium at {CHROMIUM} (apt-get install chromium)"),
]

ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"
FIVE = ("w1", "w2", "R_s", "Leader speed", "Noise")


@pytest.fixture(scope="module")
def wb(free_port: Callable[[], int]) -> Iterator[Any]:
    from workbench.app.server import Workbench

    bench = Workbench(port=free_port(), plot_delay=0.05)
    assert bench.wait_idle(120)
    yield bench
    bench.stop()


@pytest.fixture(scope="module")
def browser_context() -> Iterator[Any]:
    sync_api = pytest.importorskip("playwright.sync_api")
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_api.sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
            viewport={"width": 1440, "height": 900}, accept_downloads=True,
        )
        yield ctx
        ctx.close()


def open_page(ctx: Any, wb: Any) -> Any:
    page = ctx.new_page()
    page.goto(wb.url)
    slider_thumb(page, "w1").wait_for(timeout=60000)
    page.get_by_text("Docked in").first.wait_for(timeout=60000)
    page.wait_for_timeout(2500)  # first frames, plotly.js
    # viser's own "software WebGL" notice would cover part of the scene in screenshots
    close = page.locator(".mantine-Notification-root button")
    for _ in range(close.count()):
        try:
            close.first.click(timeout=2000)
        except Exception:  # it closed itself meanwhile
            pass
    page.evaluate(VISIBLE_PROBE_JS)
    page.wait_for_timeout(300)
    return page


@pytest.fixture(scope="module")
def page(browser_context: Any, wb: Any) -> Any:
    return open_page(browser_context, wb)


def wait_until(pred: Any, timeout: float = 30.0) -> None:
    """Poll ``pred`` (a browser event reaches the server's thread pool a little later)."""
    deadline = time.time() + timeout
    while not pred():
        if time.time() > deadline:
            raise AssertionError("timed out waiting for the server")
        time.sleep(0.02)


def canvas_sig(page: Any) -> int:
    return int(page.evaluate("window.__probe.sig"))


def wait_canvas_change(page: Any, before: int, timeout_ms: float = 15000) -> None:
    page.wait_for_function(f"window.__probe.sig !== {before}", timeout=timeout_ms, polling=50)


def value_box(page: Any, label: str) -> Any:
    """The number box beside a slider."""
    lab = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$")).first
    target = lab.get_attribute("for")
    return page.locator(f'[id="{target}"]').locator("xpath=../..").locator("input[inputmode=decimal]")


def move_slider(page: Any, label: str, fraction: float) -> float:
    """Click a slider's track; returns its new value once the page shows it."""
    thumb = slider_thumb(page, label)
    before = thumb.get_attribute("aria-valuenow")
    click_slider(page, label, fraction)
    deadline = time.time() + 10
    while thumb.get_attribute("aria-valuenow") == before:
        assert time.time() < deadline, f"slider {label!r} did not move"
        page.wait_for_timeout(20)
    return float(thumb.get_attribute("aria-valuenow"))


def notification_with(page: Any, text: str) -> Any:
    return page.locator(".mantine-Notification-root").filter(has_text=text)


def test_page_loads_with_scene_controls_and_plots(page: Any, wb: Any) -> None:
    for label in (*FIVE, "q", "c", "n_L max", "Seed", "Estimator", "Strategy", "Re-plan period",
                  "Show paper-literal path", "Time (s)", "Speed", "Preset"):
        assert page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$")).count() >= 1, label
    assert page.get_by_role("button", name="Play").count() == 1
    assert page.get_by_text("Position vs time (Fig 7)").count() >= 1
    assert page.evaluate("window.__probe.frames") > 0 and page.evaluate("window.__probe.err || null") is None
    page.screenshot(path=str(ARTIFACTS / "01_loaded.png"))


# where on each track to click: a clearly different, valid value (w1 ≈ 2.0, w2 ≈ 2.5,
# R_s ≈ 1.3 m, leader speed 3 m/s, noise 1 m).  Clicks, not arrow keys: viser's camera
# listens to the arrow keys too.
CLICK_AT = {"w1": 0.2, "w2": 0.25, "R_s": 0.12, "Leader speed": 0.2, "Noise": 0.2}


@pytest.mark.parametrize("label", FIVE)
def test_each_named_slider_moves_and_the_scene_changes(page: Any, wb: Any, label: str) -> None:
    thumb = slider_thumb(page, label)
    assert thumb.count() == 1, f"slider {label!r} not found by its label"
    start = float(thumb.get_attribute("aria-valuenow"))
    wb.wait_idle(60)
    seq, sig = wb.stats.drawn_seq, canvas_sig(page)
    moved = move_slider(page, label, CLICK_AT[label])
    assert moved != start
    wait_until(lambda: wb.controls[label].value == pytest.approx(moved))
    assert wb.wait_drawn(seq + 1, 30), "no new scene was drawn"
    assert wb.wait_idle(60)
    drawn = wb.drawn_scenario
    shown = {"w1": drawn.planner.w1, "w2": drawn.planner.w2, "R_s": drawn.planner.r_s,
             "Leader speed": float(np.linalg.norm(drawn.leader.velocity)), "Noise": drawn.estimator.noise}[label]
    assert shown == pytest.approx(moved), "the scene on the server is not the slider's value"
    wait_canvas_change(page, sig)  # and the browser shows something new
    page.mouse.move(700, 880)  # no hint tooltip over the panel
    page.wait_for_timeout(300)
    page.screenshot(path=str(ARTIFACTS / f"02_slider_{label.replace(' ', '_')}.png"))


def test_choose_a_preset(page: Any, wb: Any) -> None:
    from workbench.scenario import Scenario

    lab = page.locator("label").filter(has_text=re.compile(r"^Preset$")).first
    page.locator(f'[id="{lab.get_attribute("for")}"]').click()
    options = page.get_by_role("option")
    names = options.all_inner_texts()
    assert "paper_fig6_speed_3" in names and "default" in names
    sig = canvas_sig(page)
    page.get_by_role("option", name="paper_fig6_speed_3").click()
    wait_until(lambda: wb._preset.value == "paper_fig6_speed_3")
    assert wb.wait_idle(60)
    target = Scenario.load("paper_fig6_speed_3")
    assert wb.drawn_scenario == target
    page.wait_for_function(
        "() => [...document.querySelectorAll('[role=slider]')].some(e => e.getAttribute('aria-valuenow') === '3')"
    )
    assert slider_thumb(page, "Leader speed").get_attribute("aria-valuenow") == "3"
    assert slider_thumb(page, "Noise").get_attribute("aria-valuenow") == "0"
    wait_canvas_change(page, sig)
    page.wait_for_timeout(500)
    page.screenshot(path=str(ARTIFACTS / "03_preset_fig6_speed_3.png"))


def test_save_preset_downloads_a_valid_toml(page: Any, wb: Any) -> None:
    from workbench.scenario import Scenario

    with page.expect_download(timeout=20000) as info:
        page.get_by_role("button", name="Save preset").click()
    download = info.value
    assert download.suggested_filename.endswith(".toml")
    text = Path(download.path()).read_text(encoding="utf-8")
    (ARTIFACTS / f"04_{download.suggested_filename}").write_text(text, encoding="utf-8")
    assert Scenario.from_toml(text) == wb.scenario_from_controls() == wb.drawn_scenario


def test_invalid_uploaded_preset_shows_a_message(page: Any, wb: Any, tmp_path: Path) -> None:
    bad = tmp_path / "bad_preset.toml"
    bad.write_text("[planner]\nw1 = 2.0\nw9 = 1.0\n", encoding="utf-8")
    good = wb.drawn_scenario
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name="Load preset file").click()
    chooser.value.set_files(str(bad))
    note = notification_with(page, "planner.w9")
    note.first.wait_for(timeout=20000)
    assert "Preset rejected" in note.first.inner_text()
    assert wb.drawn_scenario == good
    page.screenshot(path=str(ARTIFACTS / "05_invalid_upload.png"))
    note.first.locator("button").first.click()


def test_invalid_value_shows_a_notification_and_keeps_the_scene(page: Any, wb: Any) -> None:
    wb.wait_idle(60)
    good, sig = wb.drawn_scenario, canvas_sig(page)
    box = value_box(page, "R_s")
    box.fill("9")
    box.press("Enter")
    wait_until(lambda: wb.controls["R_s"].value == 9.0)
    note = notification_with(page, "No valid plan")
    note.first.wait_for(timeout=20000)
    assert "R_s = 9" in note.first.inner_text()
    assert wb.wait_idle(60) and wb.drawn_scenario == good
    page.wait_for_timeout(500)
    assert canvas_sig(page) == sig, "the scene changed although the value was invalid"
    page.screenshot(path=str(ARTIFACTS / "06_invalid_value.png"))
    box.fill("1.5")
    box.press("Enter")
    wait_until(lambda: wb.controls["R_s"].value == 1.5)
    assert wb.wait_idle(60)
    assert wb.last_error is None


def test_two_tabs_stay_consistent(browser_context: Any, page: Any, wb: Any) -> None:
    other = open_page(browser_context, wb)
    try:
        wb.wait_idle(60)
        sigs = (canvas_sig(page), canvas_sig(other))
        value = f"{move_slider(page, 'w1', 0.3):g}"
        wait_until(lambda: wb.controls["w1"].value == pytest.approx(float(value)))
        assert wb.wait_idle(60)
        other_thumb = slider_thumb(other, "w1")
        other.wait_for_function(
            "([v]) => [...document.querySelectorAll('[role=slider]')].some(e => e.getAttribute('aria-valuenow') === v)",
            arg=[value], timeout=20000,
        )
        assert other_thumb.get_attribute("aria-valuenow") == value
        assert wb.drawn_scenario.planner.w1 == pytest.approx(float(value)), wb.last_error
        wait_canvas_change(page, sigs[0])
        wait_canvas_change(other, sigs[1])
        # the time scrubber (server state) too
        wb.gui_time.value = 2.0
        other.wait_for_function(
            "() => [...document.querySelectorAll('[role=slider]')].some(e => e.getAttribute('aria-valuenow') === '2')"
        )
        page.wait_for_timeout(500)
        other.wait_for_timeout(500)
        page.screenshot(path=str(ARTIFACTS / "07_tab_one.png"))
        other.screenshot(path=str(ARTIFACTS / "07_tab_two.png"))
    finally:
        other.close()


def test_play_pause_and_scrub(page: Any, wb: Any) -> None:
    wb.gui_time.value = 0.0
    page.get_by_role("button", name="Play").click()
    page.get_by_role("button", name="Pause").wait_for(timeout=10000)
    page.wait_for_timeout(1200)
    t_mid = float(wb.gui_time.value)
    assert t_mid > 0.3
    page.screenshot(path=str(ARTIFACTS / "08_playing.png"))
    page.get_by_role("button", name="Pause").click()
    page.get_by_role("button", name="Play").wait_for(timeout=10000)
    stopped = float(wb.gui_time.value)
    page.wait_for_timeout(400)
    assert float(wb.gui_time.value) == stopped
    d = wb.scene.data
    np.testing.assert_allclose(wb.scene.handles["follower"].position, d.follower_p[d.row(stopped)], atol=1e-5)


def test_metrics_tab_plots_and_paper_literal_path(page: Any, wb: Any) -> None:
    page.get_by_role("tab", name="Metrics").click()
    page.get_by_text("time to dock").first.wait_for(timeout=10000)
    assert page.get_by_text("closest approach").count() >= 1
    page.screenshot(path=str(ARTIFACTS / "09_metrics_tab.png"))
    page.get_by_role("tab", name="Plots").click()
    page.get_by_text("Tilt and thrust vs limits").first.scroll_into_view_if_needed()
    page.wait_for_timeout(500)
    page.screenshot(path=str(ARTIFACTS / "10_plots_lower.png"))
    sig = canvas_sig(page)
    lab = page.locator("label").filter(has_text=re.compile(r"^Show paper-literal path$")).first
    page.locator(f'[id="{lab.get_attribute("for")}"]').click()
    wait_until(lambda: wb.gui_paper.value)
    assert wb.scene.handles["paper"].visible
    wait_canvas_change(page, sig)
    page.mouse.move(700, 880)
    page.wait_for_timeout(300)
    page.screenshot(path=str(ARTIFACTS / "11_paper_literal.png"))
    page.locator(f'[id="{lab.get_attribute("for")}"]').click()
    wait_until(lambda: not wb.gui_paper.value)


def test_snapshot_button_downloads_the_export_zip(page: Any, wb: Any, tmp_path: Path) -> None:
    import io
    import json
    import zipfile

    from PIL import Image

    from workbench.export import write_snapshot

    assert wb.wait_idle(60)
    wait_until(lambda: wb._others_of is wb.batch, timeout=60)  # the comparison runs of the plots
    page.mouse.move(700, 880)
    with page.expect_download(timeout=120000) as info:
        page.get_by_role("button", name="Snapshot").click()
        notification_with(page, "Building the snapshot").first.wait_for(timeout=10000)
        page.screenshot(path=str(ARTIFACTS / "12_snapshot_working.png"))
    download = info.value
    assert download.suggested_filename == "snapshot.zip"
    notification_with(page, "snapshot.zip").first.wait_for(timeout=10000)  # green: it was sent complete
    page.screenshot(path=str(ARTIFACTS / "12_snapshot_done.png"))
    data = Path(download.path()).read_bytes()
    (ARTIFACTS / "12_snapshot.zip").write_bytes(data)
    assert wb.last_snapshot_error is None, wb.last_snapshot_error
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        names = zf.namelist()
        root = names[0].split("/")[0]
        files = {n[len(root) + 1:]: zf.read(n) for n in names}
    # what `workbench export` writes for the same mission (its own 3-D view aside)
    expected = write_snapshot(wb.batch, tmp_path / "export", view_png=b"", others=wb.others)
    assert expected.complete
    written = {p.relative_to(tmp_path / "export").as_posix() for p in (tmp_path / "export").rglob("*") if p.is_file()}
    assert set(files) == written
    from workbench.figures import FIGURE_TITLES

    for name in FIGURE_TITLES:
        for ext in ("html", "png", "svg"):
            assert f"{name}.{ext}" in files, f"{name}.{ext}"
    for name in ("view.png", "scenario.toml", "metrics.json", "mission.viser", "index.html", "snapshot.json"):
        assert name in files, name
    for name, blob in files.items():
        if name.endswith(".png"):
            img = np.asarray(Image.open(io.BytesIO(blob)).convert("RGB"), dtype=np.int16)
            assert img.shape[0] > 100 and img.shape[1] > 100, name
            assert img.std() > 5 and len(np.unique(img.reshape(-1, 3), axis=0)) > 20, f"{name} looks blank"
    view = np.asarray(Image.open(io.BytesIO(files["view.png"])))
    assert view.shape[:2] == (720, 1280)
    metrics = json.loads(files["metrics.json"])
    assert metrics and json.loads(files["snapshot.json"])["notices"] == []
    from workbench.scenario import Scenario

    assert Scenario.from_toml(files["scenario.toml"].decode("utf-8")) == wb.batch.scenario
    (ARTIFACTS / "12_snapshot_view.png").write_bytes(files["view.png"])
