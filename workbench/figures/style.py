"""One plotting style for every figure the workbench exports (colours, fonts, layouts).

Figures are built as plain plotly dicts and wrapped in a ``go.Figure`` at the end
(`make_subplots` is slow); rows and columns are laid out with explicit axis domains.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import plotly.graph_objects as go

LEADER = "#1f6fd1"
FOLLOWER = "#e8710a"
PLAN = "#16a046"
CANDIDATE = "rgba(130,135,150,0.35)"
SWITCH = "#c81ea0"
REPLAN = "rgba(60,60,60,0.55)"
LIMIT = "#c0392b"
NAIVE = "#8e44ad"
NO_REPLAN = "#7f8c8d"
PAPER = "#b000c8"
STRATEGY = {"greedy": FOLLOWER, "naive": NAIVE, "no-replan": NO_REPLAN}
SEQUENCE = ("#1f6fd1", "#e8710a", "#16a046", "#c81ea0", "#8e44ad", "#7f8c8d", "#d4a017", "#17becf")
"""Colours for sweeps (one per parameter value)."""

LEADER_RGB = (31, 111, 209)
FOLLOWER_RGB = (232, 113, 10)
PLAN_RGB = (22, 160, 70)
CANDIDATE_RGB = (150, 155, 170)
SWITCH_RGB = (200, 30, 160)
"""The same colours as 0-255 RGB tuples, for viser scenes (the UI and the recording)."""
_VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=np.float64)


def weight_colors(weights: np.ndarray) -> np.ndarray:
    """Viridis colours (uint8, (N, 3)) of weights scaled to their maximum."""
    w = np.asarray(weights, dtype=np.float64)
    top = float(np.max(w)) if w.size else 0.0
    x = np.clip(w / top if top > 0 else np.zeros_like(w), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    lo = np.minimum(x.astype(int), len(_VIRIDIS) - 2)
    frac = (x - lo)[:, None]
    return (_VIRIDIS[lo] * (1 - frac) + _VIRIDIS[lo + 1] * frac).astype(np.uint8)


FONT = "Arial, Helvetica, sans-serif"
WIDTH = 960
"""Default export width of a figure, px."""


def base_layout(*, title: str, height: int = 460, width: int = WIDTH, hover: str = "x unified") -> dict[str, Any]:
    """The shared layout: white template, title top left, legend in one row above the plot."""
    return {
        "title": {"text": title, "font": {"size": 16}, "x": 0.01, "xanchor": "left", "y": 0.97},
        "width": width,
        "height": height,
        "margin": {"l": 70, "r": 24, "t": 92, "b": 56},
        "legend": {"orientation": "h", "yanchor": "bottom", "y": 1.02, "x": 0.0, "font": {"size": 12},
                   "bgcolor": "rgba(255,255,255,0.6)"},
        "font": {"family": FONT, "size": 13, "color": "#222"},
        "template": "plotly_white",
        "hovermode": hover,
    }


def axis(title: str, **extra: Any) -> dict[str, Any]:
    """An axis with a title (give the unit in parentheses) and light grid lines."""
    return {"title": {"text": title}, "showline": True, "linecolor": "#888", "mirror": True,
            "zeroline": False, "gridcolor": "#e6e6e6", **extra}


def stacked_layout(*, title: str, ylabels: Sequence[str], xlabel: str = "t (s)", height: int | None = None,
                   gap: float = 0.08) -> dict[str, Any]:
    """Rows sharing one x axis (time): ``xaxis``/``yaxis`` on top, ``xaxis{n}``/``yaxis{n}`` below."""
    n = len(ylabels)
    layout = base_layout(title=title, height=height or (260 + 180 * n))
    h = (1.0 - gap * (n - 1)) / n
    for k, label in enumerate(ylabels):
        suffix = "" if k == 0 else str(k + 1)
        top = 1.0 - k * (h + gap)
        layout[f"yaxis{suffix}"] = axis(label, domain=[max(top - h, 0.0), top], anchor=f"x{suffix}")
        last = k == n - 1
        layout[f"xaxis{suffix}"] = axis(xlabel if last else "", anchor=f"y{suffix}", showticklabels=last,
                                        **({"matches": "x"} if k else {}))
    return layout


def grid_layout(*, title: str, titles: Sequence[str], xlabel: str, ylabel: str, height: int = 470,
                gap: float = 0.06, equal: bool = False) -> dict[str, Any]:
    """Panels side by side (one row); subplot titles as annotations."""
    n = len(titles)
    layout = base_layout(title=title, height=height, hover="closest")
    layout["margin"].update(t=80, b=130)
    layout["legend"].update(yanchor="top", y=-0.2)
    w = (1.0 - gap * (n - 1)) / n
    notes = []
    for k, sub in enumerate(titles):
        suffix = "" if k == 0 else str(k + 1)
        left = k * (w + gap)
        layout[f"xaxis{suffix}"] = axis(xlabel, domain=[left, left + w], anchor=f"y{suffix}")
        extra: dict[str, Any] = {"scaleanchor": f"x{suffix}", "scaleratio": 1} if equal else {}
        layout[f"yaxis{suffix}"] = axis(ylabel if k == 0 else "", anchor=f"x{suffix}", **extra)
        notes.append({"text": sub, "x": left + w / 2, "y": 1.0, "xref": "paper", "yref": "paper",
                      "xanchor": "center", "yanchor": "bottom", "showarrow": False, "font": {"size": 13}})
    layout["annotations"] = notes
    return layout


def axes_of(row: int) -> dict[str, str]:
    """Trace axis references of row/panel ``row`` (1-based)."""
    suffix = "" if row == 1 else str(row)
    return {"xaxis": f"x{suffix}", "yaxis": f"y{suffix}"}


def line(x: Any, y: Any, name: str, color: str, *, width: float = 2.2, dash: str | None = None, row: int = 1,
         legend: bool = True, group: str | None = None, mode: str = "lines", **extra: Any) -> dict[str, Any]:
    """A scatter trace as a dict (numpy arrays are passed through)."""
    trace: dict[str, Any] = {
        "type": "scatter", "mode": mode, "x": x, "y": y, "name": name, "showlegend": legend,
        "line": {"color": color, "width": width, **({"dash": dash} if dash else {})},
        **axes_of(row), **extra,
    }
    if group:
        trace["legendgroup"] = group
    return trace


def markers(x: Any, y: Any, name: str, color: str, *, size: float = 8, symbol: str = "circle-open", row: int = 1,
            legend: bool = True, group: str | None = None, **extra: Any) -> dict[str, Any]:
    """Markers only (e.g. the paper's black circles at re-plan instants)."""
    trace = line(x, y, name, color, row=row, legend=legend, group=group, mode="markers", **extra)
    trace["marker"] = {"color": color, "size": size, "symbol": symbol, "line": {"width": 2, "color": color}}
    return trace


def vlines(times: Sequence[float], lo: float, hi: float, *, name: str = "re-plan", row: int = 1,
           legend: bool = True, color: str = REPLAN) -> dict[str, Any]:
    """Dotted vertical lines at ``times`` spanning [lo, hi], as one trace."""
    x: list[float | None] = []
    y: list[float | None] = []
    for t in times:
        x += [float(t), float(t), None]
        y += [lo, hi, None]
    return line(x, y, name, color, width=1.0, dash="dot", row=row, legend=legend, group=name, hoverinfo="skip")


def hline(x0: float, x1: float, value: float, name: str, *, row: int = 1, legend: bool = True,
          color: str = LIMIT, dash: str = "dash") -> dict[str, Any]:
    """A horizontal reference line (a limit) from ``x0`` to ``x1``."""
    return line([x0, x1], [value, value], name, color, width=1.3, dash=dash, row=row, legend=legend, group=name)


def span(*arrays: Any) -> tuple[float, float]:
    """Finite range of the arrays, padded by 5 %."""
    vals = np.concatenate([np.ravel(np.asarray(a, dtype=np.float64)) for a in arrays]) if arrays else np.zeros(1)
    vals = vals[np.isfinite(vals)]
    if not vals.size:
        return 0.0, 1.0
    lo, hi = float(vals.min()), float(vals.max())
    pad = 0.05 * (hi - lo or 1.0)
    return lo - pad, hi + pad


def polylines(paths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, S, 3) polylines → x, y, z with NaN separators (one trace for many lines)."""
    p = np.asarray(paths, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    gap = np.full((p.shape[0], 1, 3), np.nan)
    flat = np.concatenate([p, gap], axis=1).reshape(-1, 3)
    return flat[:, 0], flat[:, 1], flat[:, 2]


_VALIDATE = threading.local()


@contextlib.contextmanager
def unvalidated() -> Iterator[None]:
    """Build figures without plotly's property validation inside this block (this thread).

    Validation is ~90 % of a figure's build time; the UI panel rebuilds its figures on
    every change, from trace dicts this module writes (tests check they validate).
    """
    before = getattr(_VALIDATE, "off", False)
    _VALIDATE.off = True
    try:
        yield
    finally:
        _VALIDATE.off = before


def figure(data: list[dict[str, Any]], layout: dict[str, Any]) -> "go.Figure":
    """Wrap trace and layout dicts in a ``go.Figure`` (see `unvalidated`; `compact` when `panel` is on)."""
    import plotly.graph_objects as go

    panel = getattr(_VALIDATE, "panel", None)
    if panel is not None:
        layout = compact(layout, title=panel)
        data = [hover_with_units(tr, layout) for tr in data]
    if not getattr(_VALIDATE, "off", False):
        return go.Figure(data=data, layout=layout)
    if isinstance(layout.get("template"), str):  # plotly.js knows no template names: resolve it
        layout = {**layout, "template": _template(layout["template"])}
    return go.Figure(data=data, layout=layout, _validate=False)


@functools.lru_cache(maxsize=8)
def _template(name: str) -> dict[str, Any]:
    import plotly.io as pio

    return pio.templates[name].to_plotly_json()


@contextlib.contextmanager
def panel(title: str) -> Iterator[None]:
    """Figures built inside this block (this thread) get the narrow UI-panel layout and ``title``."""
    before = getattr(_VALIDATE, "panel", None)
    _VALIDATE.panel = title
    try:
        yield
    finally:
        _VALIDATE.panel = before


TIME_CURSOR = "time-cursor"
"""Name of the vertical line the UI moves to the time on screen (panel figures with a t axis)."""


def _unit(title: Any) -> str:
    text = title.get("text", "") if isinstance(title, dict) else str(title or "")
    if text.endswith(")") and "(" in text:
        return text[text.rindex("(") + 1 : -1]
    return ""


def hover_with_units(trace: dict[str, Any], layout: dict[str, Any]) -> dict[str, Any]:
    """A scatter trace whose hover text is formatted and carries its axis unit (as set in the axis title)."""
    if trace.get("type") != "scatter" or "hovertemplate" in trace or trace.get("hoverinfo") == "skip":
        return trace
    ysuffix = str(trace.get("yaxis", "y"))[1:]
    xsuffix = str(trace.get("xaxis", "x"))[1:]
    yu = _unit(layout.get(f"yaxis{ysuffix}", {}).get("title"))
    xu = _unit(layout.get(f"xaxis{xsuffix}", {}).get("title"))
    if not xu:  # stacked rows title only the bottom x axis
        xu = _unit(layout.get(f"xaxis{len([k for k in layout if k.startswith('xaxis')]) or ''}", {}).get("title"))
    name = str(trace.get("name", "")).replace("%", "%%")
    x = "%{x:.2f}" + (f" {xu}" if xu else "")
    y = "%{y:.4~g}" + (f" {yu}" if yu else "")
    unified = str(layout.get("hovermode", "")).startswith("x")
    text = f"{name}: {y}" if unified else f"{name}<br>{x}, {y}"
    return {**trace, "hovertemplate": text + "<extra></extra>"}


def compact(layout: dict[str, Any], *, title: str | None = None) -> dict[str, Any]:
    """``layout`` resized for the UI's side panel (~360 px wide, width follows the panel).

    Figures over time get a time cursor (a vertical line named `TIME_CURSOR` the UI
    moves) and their x values in the hover header to two decimals.
    """
    out = dict(layout)
    xaxes = [k for k in out if k.startswith("xaxis")]
    if any(_unit(out[k].get("title")) == "s" and str(out[k].get("title", {}).get("text", "")).startswith("t")
           for k in xaxes):
        cursor = {"type": "line", "name": TIME_CURSOR, "xref": "x", "yref": "paper", "x0": 0.0, "x1": 0.0,
                  "y0": 0.0, "y1": 1.0, "layer": "above", "line": {"color": "rgba(200,30,30,0.8)", "width": 1.5}}
        out["shapes"] = [cursor, *out.get("shapes", [])]
        out["meta"] = {**(out.get("meta") or {}), "time_cursor": True}
        for k in xaxes:
            out[k] = {**out[k], "hoverformat": ".2f"}
    out.pop("width", None)
    rows = sum(1 for k in out if k.startswith("yaxis"))
    out["height"] = 340 if rows > 1 else 300
    out["margin"] = {"l": 50, "r": 12, "t": 56, "b": 38}
    out["title"] = {**out["title"], "font": {"size": 13}, "x": 0.02, "y": 0.98,
                    **({"text": title} if title is not None else {})}
    # the legend in rows above the plot (below it when subplot titles sit above): a side
    # legend would squeeze the narrow panel's plot
    below = bool(out.get("annotations"))
    out["legend"] = {**out["legend"], "font": {"size": 10}, "orientation": "h", "x": 0.0,
                     "y": -0.12 if below else 1.02, "xanchor": "left", "yanchor": "top" if below else "bottom"}
    out["font"] = {**out["font"], "size": 10}
    return out
