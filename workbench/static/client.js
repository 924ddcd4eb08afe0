// The workbench's additions to viser's browser client (sent once, run in every tab).
//
// * the tab title;
// * a stand-in for plotly.js until the real library arrives: the server sends it to a
//   tab only after that tab shows its controls, so the 3.6 MB library does not hold the
//   first paint back; figures drawn meanwhile are queued and drawn on arrival;
// * keyboard: Space plays/pauses, [ and ] step to the previous/next re-plan;
// * a time cursor on every plot over time, and click-to-seek on them;
// * number boxes: keys that are not part of a number are refused with a visible notice
//   (the box would silently drop them), and the boxes are wide enough to show the value;
// * the upload notice says the file was received and is being checked (the verdict
//   follows), rather than "uploaded successfully" before a rejection.
(() => {
  if (window.__workbench) return;
  const W = (window.__workbench = { t: null, plotlyReady: false, keys: 0, seeks: 0, notices: 0 });
  const TITLE = "Aerial Docking Workbench";

  // --- title ---------------------------------------------------------------------------
  const keepTitle = () => { if (document.title !== TITLE) document.title = TITLE; };
  keepTitle();
  const titleEl = document.querySelector("title");
  if (titleEl) new MutationObserver(keepTitle).observe(titleEl, { childList: true, characterData: true, subtree: true });

  // --- styles ---------------------------------------------------------------------------
  const css = document.createElement("style");
  css.textContent = `
    /* the number box beside each slider: wide enough for an exact value */
    .mantine-NumberInput-root[style*="width: 3rem"] { width: 4.6rem !important; }
    /* markdown tables (re-plans, metrics, inspection): columns apart, rows easy to follow */
    table { font-size: 12px; }
    table th, table td { padding: 1px 4px; }
    table td { white-space: nowrap; }
    table tbody tr:nth-child(even) { background: rgba(0, 0, 0, 0.035); }
    #wb-input-notice { position: fixed; left: 50%; bottom: 18px; transform: translateX(-50%); z-index: 10000;
      background: #fff4e5; color: #663c00; border: 1px solid #f0b35c; border-radius: 6px;
      padding: 8px 14px; font: 13px/1.4 sans-serif; box-shadow: 0 2px 10px rgba(0,0,0,.15); max-width: 460px; }
  `;
  document.head.appendChild(css);

  // --- tell the server this tab has painted its controls -------------------------------------
  // (it then sends plotly.js and shows the mission; see workbench/app/webclient.py)
  const READY = "workbench: tab ready";
  let readyButton = null;
  new MutationObserver(() => {
    if (!readyButton || !readyButton.isConnected) {
      readyButton = [...document.querySelectorAll("button")].find((x) => x.textContent.trim() === READY) || null;
    }
    if (!readyButton) return;
    const box = readyButton.parentElement || readyButton;
    if (box.style.display !== "none") box.style.display = "none";  // kept hidden through re-renders
    if (W.ready) return;
    W.ready = true;
    const b = readyButton;
    requestAnimationFrame(() => requestAnimationFrame(() => b.click()));
  }).observe(document.body, { childList: true, subtree: true, attributes: true, attributeFilter: ["style"] });

  // --- plotly.js, deferred ------------------------------------------------------------------
  const pending = new Map();
  let real = null;
  const stub = {
    react(div, data, layout, config) { pending.set(div, [data, layout, config]); return Promise.resolve(div); },
    newPlot(div, data, layout, config) { return stub.react(div, data, layout, config); },
    purge(div) { pending.delete(div); },
    relayout() { return Promise.resolve(); },
  };
  if (window.Plotly === undefined) {
    Object.defineProperty(window, "Plotly", {
      configurable: true,
      get() { return real || stub; },
      set(v) {
        real = v;
        W.plotlyReady = true;
        for (const [div, a] of pending) if (div.isConnected) v.react(div, a[0], a[1], a[2]);
        pending.clear();
      },
    });
  } else {
    W.plotlyReady = true;
  }

  // --- finding viser's inputs by their label -------------------------------------------------
  function inputRoot(label) {
    const lab = [...document.querySelectorAll("label")].find((l) => l.textContent.trim() === label);
    const id = lab && lab.getAttribute("for");
    return id ? document.getElementById(id) : null;
  }
  function timeNow() {
    const root = inputRoot("Time (s)");
    const thumb = root && root.querySelector("[role=slider]");
    const v = thumb ? parseFloat(thumb.getAttribute("aria-valuenow")) : NaN;
    return Number.isFinite(v) ? v : null;
  }
  function setBox(label, value) {
    const root = inputRoot(label);
    const box = root && root.parentElement && root.parentElement.querySelector("input:not([type=hidden])");
    if (!box) return false;
    const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
    setter.call(box, String(value));
    box.dispatchEvent(new Event("input", { bubbles: true }));
    return true;
  }
  W.seek = (t) => { W.seeks++; return setBox("Time (s)", Math.max(0, t).toFixed(2)); };

  function clickButton(...texts) {
    for (const text of texts) {
      const b = [...document.querySelectorAll("button")].find((x) => x.textContent.trim() === text && !x.disabled);
      if (b) { b.click(); return true; }
    }
    return false;
  }

  // --- keyboard ------------------------------------------------------------------------------
  const typing = (el) => el && (el.tagName === "INPUT" || el.tagName === "TEXTAREA" || el.tagName === "SELECT" ||
                                el.isContentEditable);
  window.addEventListener("keydown", (ev) => {
    if (ev.ctrlKey || ev.metaKey || ev.altKey || typing(ev.target)) return;
    let done = false;
    if (ev.code === "Space" || ev.key === " ") done = clickButton("Play", "Pause");
    else if (ev.key === "[") done = clickButton("◀ re-plan");
    else if (ev.key === "]") done = clickButton("re-plan ▶");
    if (done) { W.keys++; ev.preventDefault(); ev.stopPropagation(); }
  }, true);
  // a focused button would also "click" itself on Space's key-up
  window.addEventListener("keyup", (ev) => {
    if ((ev.code === "Space" || ev.key === " ") && ev.target && ev.target.tagName === "BUTTON") ev.preventDefault();
  }, true);

  // --- number boxes: refuse what is not a number, visibly --------------------------------------
  let noticeTimer = null;
  function notice(text) {
    let el = document.getElementById("wb-input-notice");
    if (!el) { el = document.createElement("div"); el.id = "wb-input-notice"; document.body.appendChild(el); }
    el.textContent = text;
    el.style.display = "block";
    W.notices++;
    clearTimeout(noticeTimer);
    noticeTimer = setTimeout(() => { el.style.display = "none"; }, 5000);
  }
  window.addEventListener("keydown", (ev) => {
    const el = ev.target;
    if (!el || el.tagName !== "INPUT" || !el.closest(".mantine-NumberInput-root")) return;
    if (ev.ctrlKey || ev.metaKey || ev.altKey || ev.key.length !== 1) return;
    if (/[0-9.\-]/.test(ev.key)) return;
    ev.preventDefault();
    ev.stopPropagation();
    const hint = /[eE]/.test(ev.key) ? " Write the number in full (1e6 is 1000000)." : "";
    notice(`“${ev.key}” is not part of a number: this box takes digits, “.” and “-” only; ` +
           `the value in use is unchanged.${hint}`);
  }, true);
  window.addEventListener("paste", (ev) => {
    const el = ev.target;
    if (!el || el.tagName !== "INPUT" || !el.closest(".mantine-NumberInput-root")) return;
    const text = (ev.clipboardData && ev.clipboardData.getData("text")) || "";
    if (!/^\s*-?\d*\.?\d*\s*$/.test(text)) {
      ev.preventDefault();
      notice(`“${text.slice(0, 20)}” is not a plain number: the value in use is unchanged.`);
    }
  }, true);

  // --- upload notice ------------------------------------------------------------------------
  const RECEIVED = "File received; the workbench is checking it (its verdict follows).";
  new MutationObserver((records) => {
    for (const r of records) {
      for (const n of r.addedNodes) {
        const walker = document.createTreeWalker(n, NodeFilter.SHOW_TEXT);
        const texts = n.nodeType === Node.TEXT_NODE ? [n] : [];
        while (walker.nextNode()) texts.push(walker.currentNode);
        for (const t of texts) if (t.nodeValue && t.nodeValue.trim() === "File uploaded successfully.") t.nodeValue = RECEIVED;
      }
      if (r.type === "characterData" && r.target.nodeValue && r.target.nodeValue.trim() === "File uploaded successfully.") {
        r.target.nodeValue = RECEIVED;
      }
    }
  }).observe(document.body, { childList: true, subtree: true, characterData: true });

  // --- time cursor and click-to-seek on the plots ------------------------------------------------
  function plots() {
    return [...document.querySelectorAll(".js-plotly-plot")].filter(
      (d) => d.layout && d.layout.meta && d.layout.meta.time_cursor);
  }
  function cursorIndex(div) {
    const shapes = (div.layout && div.layout.shapes) || [];
    return shapes.findIndex((s) => s && s.name === "time-cursor");
  }
  function moveCursor(div, t) {
    const i = cursorIndex(div);
    if (i < 0 || !real) return;
    const s = div.layout.shapes[i];
    if (s.x0 === t && s.x1 === t) return;
    real.relayout(div, { [`shapes[${i}].x0`]: t, [`shapes[${i}].x1`]: t });
  }
  function hook(div) {
    if (div.__wbHooked || !div.on) return;
    div.__wbHooked = true;
    div.on("plotly_click", (ev) => {
      const p = ev && ev.points && ev.points[0];
      if (p && typeof p.x === "number") W.seek(p.x);
    });
    div.on("plotly_afterplot", () => { if (W.t !== null) moveCursor(div, W.t); });
  }
  let last = null;
  setInterval(() => {
    if (!real) return;
    const t = timeNow();
    const divs = plots();
    for (const d of divs) hook(d);
    if (t === null) return;
    W.t = t;
    if (t === last) return;
    last = t;
    for (const d of divs) moveCursor(d, t);
  }, 80);
})();
