"""The panel's figures and text readouts of a mission.

The figures are the snapshot's own (`workbench.figures`), laid out for the narrow
panel; the text is built here from the run's metrics.  Pure functions of a
`MissionBatch` (run 0 unless told otherwise), no viser.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from workbench.figures import PANEL_TITLES, panel_figures
from workbench.formatting import format_value

if TYPE_CHECKING:
    from workbench.mission.runner import MissionBatch

__all__ = ["PANEL_TITLES", "metrics_markdown", "panel_figures", "verdict_text"]


def _f(value: Any, fmt: str, unit: str = "") -> str:
    return format_value(value, fmt=fmt, unit=unit)


def verdict_text(batch: "MissionBatch", *, run: int = 0) -> str:
    """One line: docked in … s at … m/s, or how it ended."""
    m = batch.metrics[run]
    if m["docked"]:
        return (f"**Docked** in {_f(m['time_to_dock'], '.2f', 's')}, "
                f"contact speed {_f(m['contact_speed'], '.2f', 'm/s')}")
    return f"**Not docked** ({m['end']}): closest {_f(m['closest_approach'], '.2f', 'm')} from the docking point"


def metrics_markdown(batch: "MissionBatch", *, run: int = 0) -> str:
    """The mission metrics of one run as a compact markdown table."""
    m = batch.metrics[run]
    sc = batch.scenario
    rows = [
        ("docked", "yes" if m["docked"] else f"no ({m['end']})"),
        ("time to dock", _f(m["time_to_dock"], ".2f", "s")),
        ("plan vs flight", _f(m["plan_vs_flight"], ".2f")),
        ("closest approach", _f(m["closest_approach"], ".3f", "m")),
        ("contact speed", f"{_f(m['contact_speed'], '.2f', 'm/s')} (limit {sc.mission.max_contact_speed:g})"),
        ("tracking error RMS / max", f"{_f(m['tracking_rms'], '.3f')} / {_f(m['tracking_max'], '.3f', 'm')}"),
        ("time at tilt limit", _f(m["time_at_tilt_limit"], ".2f", "s")),
        ("flown jerk RMS", _f(m["jerk_rms_flown"], ".3g", "m/s³")),
        ("peak speed", f"{_f(m['peak_speed'], '.2f', 'm/s')} (limit {sc.follower.max_speed:g})"),
        ("peak accel", _f(m["peak_accel"], ".2f", "m/s²")),
        ("peak tilt", f"{_f(m['peak_tilt_deg'], '.1f', '°')} (limit {sc.follower.max_tilt_deg:g})"),
        ("snap xy, flown", f"{_f(m['snap_xy_flown'], '.3g', 'm/s⁴')} ({_f(m['snap_filter_hz'], '.2g', 'Hz')} filter)"),
        ("snap xy, reference", _f(m["snap_xy_reference"], ".3g", "m/s⁴")),
        ("re-plans", str(m["replans"])),
        ("commit time", _f(m["commit_time"], ".2f", "s")),
    ]
    lines = ["| metric | value |", "|:--|--:|"]
    lines += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)
