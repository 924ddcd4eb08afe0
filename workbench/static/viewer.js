// The snapshot report page: reads the manifest (inlined by `workbench export`, or
// snapshot.json beside this page) and lists the figures, metrics and files, and plays
// mission.viser in viser's shipped client (an iframe on viser-client/index.html).
"use strict";

(function () {
  function el(tag, attrs, children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined) continue;
      if (k === "text") node.textContent = v;
      else node.setAttribute(k, v);
    }
    for (const c of children || []) node.appendChild(c);
    return node;
  }

  function notice(text, kind) {
    document.getElementById("notices").appendChild(el("p", { class: "notice " + (kind || ""), text: text }));
  }

  function renderPlayer(data) {
    const box = document.getElementById("player");
    if (!data.player) return;
    box.textContent = "";
    if (location.protocol === "file:") {
      notice("The replay needs a web server (browsers block file:// fetches): run " +
        "'python -m http.server --directory <this folder>' and open http://127.0.0.1:8000/.", "warn");
    }
    box.appendChild(el("iframe", { id: "player-frame", src: data.player, title: "Mission replay (viser)",
      allow: "fullscreen" }));
  }

  function renderMetrics(data) {
    const table = document.getElementById("metrics");
    const m = data.metrics;
    if (!m) return;
    const head = el("tr", {}, m.columns.map((c) => el("th", { text: c })));
    table.appendChild(el("thead", {}, [head]));
    table.appendChild(el("tbody", {}, m.rows.map((r) =>
      el("tr", {}, r.map((v, i) => el(i ? "td" : "th", { text: v, scope: i ? null : "row" }))))));
  }

  function renderFigures(data) {
    const box = document.getElementById("figures");
    for (const f of data.figures || []) {
      const links = [el("a", { href: f.html, text: "interactive (HTML)" })];
      if (f.png) links.push(el("a", { href: f.png, text: "PNG" }));
      if (f.svg) links.push(el("a", { href: f.svg, text: "SVG" }));
      const body = f.png
        ? el("a", { href: f.html, class: "thumb" }, [el("img", { src: f.png, alt: f.title, loading: "lazy" })])
        : el("iframe", { src: f.html, title: f.title, loading: "lazy", class: "figure-frame" });
      box.appendChild(el("figure", { class: "card", id: "figure-" + f.name }, [
        body, el("figcaption", {}, [el("span", { class: "caption", text: f.title }), el("span", { class: "links" }, links)]),
      ]));
    }
  }

  function renderFiles(data) {
    const list = document.getElementById("files");
    for (const name of data.files || []) list.appendChild(el("li", {}, [el("a", { href: name, text: name })]));
  }

  function render(data) {
    if (data.title) document.getElementById("title").textContent = data.title;
    const sc = data.scenario || {};
    document.getElementById("description").textContent = sc.description || "";
    document.getElementById("verdict").textContent = data.verdict || "";
    document.getElementById("meta").textContent = [
      sc.name && "preset " + sc.name, sc.strategy && "strategy " + sc.strategy,
      sc.seed !== undefined && "seed " + sc.seed, data.created && "exported " + data.created,
      data.workbench_version && "workbench " + data.workbench_version,
    ].filter(Boolean).join(" · ");
    for (const n of data.notices || []) notice(n, "warn");
    if (data.view) {
      document.getElementById("view-img").src = data.view;
      document.getElementById("view").hidden = false;
    }
    renderPlayer(data);
    renderMetrics(data);
    renderFigures(data);
    renderFiles(data);
    document.body.dataset.ready = "1";
  }

  async function main() {
    let data = null;
    try {
      data = JSON.parse(document.getElementById("snapshot-data").textContent || "null");
    } catch (e) {
      data = null;
    }
    if (!data) {
      try {
        const r = await fetch("snapshot.json");
        if (!r.ok) throw new Error(r.status + " " + r.statusText);
        data = await r.json();
      } catch (e) {
        notice("No snapshot here: snapshot.json could not be read (" + e + "). " +
          "Write one with 'workbench export PRESET --out DIR'.", "error");
        return;
      }
    }
    render(data);
  }

  main();
})();
