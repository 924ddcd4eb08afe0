"""`workbench bench`: the workbench's performance figures (planner, mission, UI, sweeps).

Each section is a function returning a dict of JSON-ready figures; sections are
measured after a warm-up (numba compilation, caches) and report the best of a few
repeats, since the machine's other load only ever makes a repeat slower.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Callable

import numpy as np

Section = Callable[[bool], dict]


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up: compilation and first-touch of buffers
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def bench_planner(quick: bool) -> dict:
    """Planner throughput (t_i, t_f, J*, snap L2/L1, peaks and feasibility), one core."""
    from workbench.planning import plan_interception

    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    for n in (10**3, 10**5, 10**6):
        leaders = rng.uniform(-40.0, 40.0, size=(n, 3))
        vels = rng.uniform(-6.0, 6.0, size=(n, 3))
        repeats = 3 if quick else (50 if n <= 10**3 else 10)

        def run() -> None:
            plan_interception((0.0, 0.0, 0.0), leaders, vels, w1=1.5, w2=1.8, r_s=1.5, paths=False)

        out[str(n)] = n / _best_time(run, repeats)
    return {"planner_hyp_per_s": out}


def bench_mission(quick: bool) -> dict:
    """One 20 s mission (defaults: 500 Hz physics, 50 Hz control, 1 Hz re-plan, 50
    hypotheses, 2000 particles) and batched Monte Carlo throughput on all cores."""
    from workbench.mission import run_missions
    from workbench.scenario import Scenario

    # a docking radius of 1 mm keeps the follower flying (riding the docking point) for
    # the whole 20 s, so the figure is for a full-length flight
    full = Scenario().with_overrides(["mission.time_limit=20", "mission.r_dock=0.001"])
    one = _best_time(lambda: run_missions(full), 2 if quick else 7)
    n = 32 if quick else 400
    mc = Scenario().with_overrides(["mission.time_limit=20"])
    seeds = np.arange(n)
    batch = _best_time(lambda: run_missions(mc, seeds), 1 if quick else 2)
    return {"mission_ms": one * 1e3, "missions_per_s": n / batch}


# --- UI latency: the workbench's own section -----------------------------------

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]

VISIBLE_PROBE_JS = """
() => {
  if (window.__probe) return;
  const canvases = [...document.querySelectorAll('canvas')];
  const canvas = canvases.sort((a, b) => b.width * b.height - a.width * a.height)[0];
  const W = 256, H = 160;
  const small = document.createElement('canvas'); small.width = W; small.height = H;
  const ctx = small.getContext('2d', {willReadFrequently: true});
  const st = window.__probe = {frames: 0, sig: 0, base: null, t0: null, hit: null, last: 0, gaps: []};
  function signature() {
    ctx.clearRect(0, 0, W, H);
    ctx.drawImage(canvas, 0, 0, W, H);
    const d = ctx.getImageData(0, 0, W, H).data;
    let h = 0;
    for (let i = 0; i < d.length; i += 4) h = (Math.imul(h, 31) + d[i] * 7 + d[i + 1] * 3 + d[i + 2]) | 0;
    return h;
  }
  function loop(now) {
    try { st.sig = signature(); } catch (e) { st.err = String(e); }
    st.frames++;
    if (st.last) { st.gaps.push(now - st.last); if (st.gaps.length > 10) st.gaps.shift(); }
    st.last = now;
    if (st.t0 !== null && st.hit === null && st.sig !== st.base) st.hit = performance.now();
    requestAnimationFrame(loop);
  }
  requestAnimationFrame(loop);
  // the clock starts when the pointer goes down on the slider (keys are not used: viser's
  // camera also listens to the arrow keys, which would change the picture by itself)
  document.addEventListener('pointerdown', () => {
    if (st.armed) { st.armed = false; st.base = st.sig; st.hit = null; st.t0 = performance.now(); }
  }, true);
}
"""
"""In-page probe: a hash of the downsampled WebGL canvas every animation frame, and the
time from a click on a slider to the first frame whose pixels differ."""


def slider_thumb(page, label: str):
    """The Playwright locator of the viser slider labelled exactly ``label``."""
    import re

    lab = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$")).first
    target = lab.get_attribute("for")
    return page.locator(f'[id="{target}"] [role=slider]')


def click_slider(page, label: str, fraction: float) -> None:
    """Click the track of the slider labelled ``label`` at ``fraction`` (0..1) of its length."""
    import re

    lab = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$")).first
    track = page.locator(f'[id="{lab.get_attribute("for")}"] .mantine-Slider-track')
    box = track.bounding_box()
    page.mouse.click(box["x"] + fraction * box["width"], box["y"] + box["height"] / 2)


def wait_page_quiet(page, *, timeout_ms: float = 10000) -> None:
    """Wait until the page renders smoothly again (the last 10 frames < 50 ms apart):
    an earlier change's plots may still be drawing, which would delay the next click."""
    try:
        page.wait_for_function(
            "window.__probe.gaps.length >= 10 && Math.max(...window.__probe.gaps) < 50", timeout=timeout_ms
        )
    except Exception:
        pass  # a slow machine: measure anyway


def _click_to_visible_ms(page, label: str, fraction: float, *, timeout_ms: float = 8000) -> float | None:
    """Click a slider; ms until the 3-D canvas shows a change (None: no change seen)."""
    wait_page_quiet(page)
    page.evaluate("() => { const s = window.__probe; s.t0 = null; s.hit = null; s.armed = true; }")
    click_slider(page, label, fraction)
    try:
        page.wait_for_function("window.__probe.hit !== null", timeout=timeout_ms, polling=20)
    except Exception:
        return None
    return float(page.evaluate("window.__probe.hit - window.__probe.t0"))


def _trivial_server(port: int):
    """A viser page with one slider that moves one box: the latency floor."""
    import contextlib
    import io

    import viser

    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner
        server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    slider = server.gui.add_slider("x", min=-3.0, max=3.0, step=0.01, initial_value=0.0)
    box = server.scene.add_box("/box", color=(220, 40, 40), dimensions=(0.6, 0.6, 0.6))

    @slider.on_update
    def _(_: object) -> None:
        box.position = (float(slider.value), 0.0, 0.0)

    return server


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _first_load_s(ctx, url: str, label: str) -> float:
    """Seconds from navigating a fresh tab to ``url`` until the slider ``label`` is visible."""
    page = ctx.new_page()
    try:
        t = time.perf_counter()
        page.goto(url)
        slider_thumb(page, label).wait_for(state="visible", timeout=60000)
        return time.perf_counter() - t
    finally:
        page.close()


def bench_ui(quick: bool) -> dict:
    """UI latency: control change → new scene flushed (server side, no browser); first
    page load → the first control visible; and slider click → change visible in headless
    Chromium, the workbench against a trivial viser page moving one box, all measured in
    this run."""
    import contextlib
    import io
    import os
    import statistics
    import tempfile

    from workbench.app.server import Workbench

    out: dict = {}
    wb = Workbench(port=_free_port())
    try:
        wb.wait_idle(120)
        labels = ("w1", "w2", "R_s", "Noise σ", "Leader speed")
        n = 10 if quick else 40
        before = len(wb.stats.flush_ms)
        for i in range(n):
            label = labels[i % len(labels)]
            handle = wb.controls[label]
            step = 2 * handle.step if (i // len(labels)) % 2 == 0 else -2 * handle.step
            wb.set_control(label, round(float(handle.value) + step, 4))
            wb.wait_idle(60)
        flushes = list(wb.stats.flush_ms)[before:]
        missions = list(wb.stats.mission_ms)[-len(flushes):] if flushes else []
        out["ui_flush_ms"] = statistics.median(flushes) if flushes else None
        # how much of it is the mission itself (the core), and how much the UI adds
        out["ui_flush_mission_ms"] = statistics.median(missions) if missions else None

        if not os.access(CHROMIUM, os.X_OK):
            out["ui_visible_extra_ms"] = out["ui_first_load_s"] = None
            out["ui_visible_note"] = f"skipped: no Chromium at {CHROMIUM}"
            return out
        from playwright.sync_api import sync_playwright

        trivial = _trivial_server(_free_port())
        try:
            with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
                ctx = p.chromium.launch_persistent_context(
                    profile, executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
                    viewport={"width": 1280, "height": 800},
                )
                first = wb.controls["w1"].label  # the label as the page shows it, with its unit
                wb.wait_idle(60)  # the comparison runs behind the plots are done: a quiet server
                sites = (("trivial", f"http://127.0.0.1:{trivial.get_port()}", "x"), ("workbench", wb.url, first))
                loads: dict[str, list[float]] = {"trivial": [], "workbench": []}
                for _ in range(3 if quick else 8):  # interleaved, so load drifts hit both
                    for name, url, label in sites:
                        loads[name].append(_first_load_s(ctx, url, label))
                        time.sleep(1.0)  # the closed tab's last frames
                out["ui_first_load_s"] = statistics.median(loads["workbench"])
                out["ui_first_load_trivial_s"] = statistics.median(loads["trivial"])
                pages = {}
                for name, url, label in sites:
                    page = ctx.new_page()
                    page.goto(url)
                    thumb = slider_thumb(page, label)
                    thumb.wait_for(timeout=60000)
                    page.wait_for_timeout(3000)  # first render, plotly.js, fonts
                    page.evaluate(VISIBLE_PROBE_JS)
                    pages[name] = (page, label)
                wb.wait_idle(60)
                trials = 6 if quick else 20
                samples: dict[str, list[float]] = {"trivial": [], "workbench": []}
                misses = {"trivial": 0, "workbench": 0}
                for i in range(trials):
                    # fresh slider positions (w1 from about 1.0 up to 4.0): no result is a repeat
                    fraction = 0.1 + 0.3 * i / max(trials - 1, 1)
                    for name in ("trivial", "workbench"):  # interleaved, so load drifts hit both
                        page, label = pages[name]
                        page.bring_to_front()
                        page.wait_for_timeout(400)
                        ms = _click_to_visible_ms(page, label, fraction)
                        if ms is None:
                            misses[name] += 1
                        else:
                            samples[name].append(ms)
                        wb.wait_idle(60)
                ctx.close()
        finally:
            with contextlib.redirect_stdout(io.StringIO()):  # "(viser) Server stopped"
                trivial.stop()
        med = {k: (statistics.median(v) if v else None) for k, v in samples.items()}
        out["ui_visible_ms"] = {"trivial": med["trivial"], "workbench": med["workbench"]}
        if med["trivial"] is not None and med["workbench"] is not None:
            out["ui_visible_extra_ms"] = med["workbench"] - med["trivial"]
        else:
            out["ui_visible_extra_ms"] = None
            out["ui_visible_note"] = f"no visible change detected in some trials: {misses}"
        return out
    finally:
        wb.stop()


def bench_sweep(quick: bool) -> dict:
    """Sweep throughput through the embedded Dask cluster (workers = cores, warmed first)
    against the batched simulator's own rate in this process on one batch of the same
    number of missions; their ratio is ``sweep_efficiency``.  Missions fly the full 20 s
    (1 mm docking radius), so every grid point costs the same."""
    import os
    import tempfile
    from pathlib import Path

    from workbench.mission import run_missions
    from workbench.sweep import BatchStore, auto_batch_size, execute, open_client, plan_jobs, plan_sweep, warm_worker

    n_seeds = 32 if quick else 200
    plan = plan_sweep("default", vary=["planner.w1=1.5,2.0"], seeds=n_seeds,
                      overrides=["mission.time_limit=20", "mission.r_dock=0.001"])
    total = plan.n_missions
    seeds = np.arange(total, dtype=np.int64) + plan.base.mission.seed
    workers = os.cpu_count() or 1
    size = auto_batch_size(total, plan.n_seeds, workers)
    repeats = 1 if quick else 3
    warm_worker(plan.scenarios[0].to_toml())  # the kernels in numba's cache before the workers start
    best_ref = best_sweep = float("inf")
    with open_client(workers=workers) as client:
        client.run(warm_worker, plan.scenarios[0].to_toml())  # each worker process compiles/loads once
        run_missions(plan.scenarios[0], seeds[:16])  # and this one (threads included)
        for _ in range(repeats):  # interleaved, so the machine's other load hits both alike
            t = time.perf_counter()
            run_missions(plan.scenarios[0], seeds)
            best_ref = min(best_ref, time.perf_counter() - t)
            with tempfile.TemporaryDirectory() as tmp:
                store = BatchStore(Path(tmp))
                jobs = plan_jobs(plan, {}, batch_size=size)
                t = time.perf_counter()
                execute(client, plan, jobs, store)
                best_sweep = min(best_sweep, time.perf_counter() - t)
    sweep_rate, ref_rate = total / best_sweep, total / best_ref
    return {
        "sweep_missions_per_s": sweep_rate,
        "sweep_inprocess_missions_per_s": ref_rate,
        "sweep_efficiency": sweep_rate / ref_rate,
        "sweep_setup": {"missions": total, "batch_size": size, "workers": workers},
    }


SECTIONS: dict[str, Section] = {
    "planner": bench_planner,
    "mission": bench_mission,
    "ui": bench_ui,
    "sweep": bench_sweep,
}

TARGETS = {
    "planner_hyp_per_s": ("≥ 1e7 hypotheses/s at N = 1e6 (one core)", lambda v: v["1000000"] >= 1e7),
    "mission_ms": ("≤ 20 ms", lambda v: v <= 20.0),
    "missions_per_s": ("≥ 500 missions/s (2 cores)", lambda v: v >= 500.0),
    "ui_flush_ms": ("≤ 30 ms median", lambda v: v is not None and v <= 30.0),
    "ui_visible_extra_ms": ("≤ 100 ms median over a trivial viser page", lambda v: v is not None and v <= 100.0),
    "ui_first_load_s": ("≤ 2 s median, page load to the first control visible", lambda v: v is not None and v <= 2.0),
    "sweep_efficiency": ("≥ 0.8 of the in-process batched rate", lambda v: v >= 0.8),
}


def _fmt_figure(value: object) -> str:
    return f"{value:,.4g}" if isinstance(value, (int, float)) else str(value)


def run_bench(*, only: str | None, as_json: bool, quick: bool) -> int:
    """Run the benchmark sections and print them (as a table, or one JSON object)."""
    names = list(SECTIONS) if not only else [s.strip() for s in only.split(",") if s.strip()]
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        print(
            f"workbench bench: error: --only {','.join(unknown)} is not a section; "
            f"choose from {', '.join(SECTIONS)}",
            file=sys.stderr,
        )
        return 2
    results: dict = {}
    for name in names:
        results.update(SECTIONS[name](quick))
    if as_json:
        print(json.dumps(results))
        return 0
    for key, value in results.items():
        target = TARGETS.get(key)
        verdict = ""
        if target is not None:
            verdict = f"   target {target[0]}: {'met' if target[1](value) else 'NOT met'}"
        if isinstance(value, dict):
            print(f"{key}:{verdict}")
            for k, v in value.items():
                print(f"  {k:>10}: {_fmt_figure(v)}")
        else:
            print(f"{key}: {_fmt_figure(value)}{verdict}")
    return 0
