"""Driving headless Chromium through Playwright: the UI latency bench and the browser tests.

Not part of the workbench's own functionality: `workbench bench --only ui` and the test
suite share these so that both measure and click the page the same way.
"""

from __future__ import annotations

from typing import Any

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


def slider_thumb(page: Any, label: str) -> Any:
    """The Playwright locator of the viser slider labelled exactly ``label``."""
    import re

    lab = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$")).first
    target = lab.get_attribute("for")
    return page.locator(f'[id="{target}"] [role=slider]')


def click_slider(page: Any, label: str, fraction: float) -> None:
    """Click the track of the slider labelled ``label`` at ``fraction`` (0..1) of its length."""
    import re

    lab = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$")).first
    track = page.locator(f'[id="{lab.get_attribute("for")}"] .mantine-Slider-track')
    box = track.bounding_box()
    page.mouse.click(box["x"] + fraction * box["width"], box["y"] + box["height"] / 2)


def wait_page_quiet(page: Any, *, timeout_ms: float = 10000) -> None:
    """Wait until the page renders smoothly again (the last 10 frames < 50 ms apart):
    an earlier change's plots may still be drawing, which would delay the next click."""
    try:
        page.wait_for_function(
            "window.__probe.gaps.length >= 10 && Math.max(...window.__probe.gaps) < 50", timeout=timeout_ms
        )
    except Exception:
        pass  # a slow machine: measure anyway
