"""The panel's figures and text readouts of a mission.

The figures are the snapshot's own (`workbench.figures`), laid out for the narrow
panel; the text is built here from the run's metrics.  Pure functions of a
`MissionBatch` (run 0 unless told otherwise), no viser.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from workbench.figures import PANEL_TITLES, panel_figures

if TYPE_CHECKING:
    from workbench.mission.runner import MissionBatch

__all__ = ["PANEL_TITLES", "metrics_markdown", "panel_figures", "verdict_text"]


def _f(value: Any, fmt: str, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:{fmt}}{(' ' + unit) if unit else ''}"


def verdict_text(batch: "MissionBatch", *, run: int = 0) -> str:
    """One line: docked in … s at … m/s, or how it ended."""
    m = batch.metrics[run]
    if m["docked"]:
        return (f"**Docked** in {_f(m['time_to_dock'], '.2f', 's')}, "
                f"contact speed {_f(m['contact_speed'], '.2f', 'm/s')}")
    return f"**Not docked** ({m['status']}): closest {_f(m['miss_distance'], '.2f', 'm')} from the docking point"


def metrics_markdown(batch: "MissionBatch", *, run: int = 0) -> str:
    """The SPEC §7 metrics of one run as a compact markdown table."""
    m = batch.metrics[run]
    sc = batch.scenario
    rows = [
        ("docked", "yes" if m["docked"] else f"no ({m['status']})"),
        ("time to dock", _f(m["time_to_dock"], ".2f", "s")),
        ("miss distance", _f(m["miss_distance"], ".3f", "m")),
        ("contact speed", _f(m["contact_speed"], ".2f", "m/s")),
        ("peak speed", f"{_f(m['peak_speed'], '.2f', 'm/s')} (limit {sc.follower.max_speed:g})"),
        ("peak accel", _f(m["peak_accel"], ".2f", "m/s²")),
        ("peak tilt", f"{_f(m['peak_tilt_deg'], '.1f', '°')} (limit {sc.follower.max_tilt_deg:g})"),
        ("snap xy, flown", _f(m["snap_xy_flown"], ".3g", "m/s⁴")),
        ("snap xy, reference", _f(m["snap_xy_reference"], ".3g", "m/s⁴")),
        ("re-plans", str(m["replans"])),
        ("commit time", _f(m["commit_time"], ".2f", "s")),
    ]
    lines = ["| metric | value |", "|:--|--:|"]
    lines += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)
