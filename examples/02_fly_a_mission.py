"""Fly a mission and plot it

Fly a few seeded missions of a shipped preset headless (batched: many seeds cost little
more than one), print their metrics (docs/metrics.md), and write the paper's Fig 7 view
of the first one, x(t) and y(t) with the re-plan instants, as a self-contained HTML page.

    python examples/02_fly_a_mission.py --seeds 4 --out mission.html
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from workbench.figures import figure_xy
from workbench.mission import run_missions
from workbench.scenario import Scenario


def main(*, preset: str = "default", seeds: int = 4, out: Path = Path("mission.html"),
         overrides: tuple[str, ...] = ()) -> None:
    """Fly ``seeds`` missions of ``preset`` and write the first one's x/y figure to ``out``.

    Args:
        preset: A shipped preset name or a TOML file.
        seeds: Number of missions (seeds counted up from the preset's own).
        out: HTML file for the figure.
        overrides: ``section.key=value`` changes to the preset.
    """
    scenario = Scenario.load(preset).with_overrides(overrides)
    batch = run_missions(scenario, np.arange(seeds) + scenario.mission.seed)
    for seed, m in zip(batch.seeds, batch.metrics):
        when = f"docked at {m['time_to_dock']:.2f} s" if m["docked"] else "did not dock"
        print(f"seed {int(seed)}: {when}, peak tilt {m['peak_tilt_deg']:.1f} deg, {m['replans']} re-plans")
    summary = batch.summary()
    print(f"success rate {summary['success_rate']:.0%} of {summary['missions']}")

    figure = figure_xy(batch, run=0)
    figure.write_html(out, include_plotlyjs=True)  # works offline
    print(f"wrote {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path("mission.html"))
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    a = parser.parse_args()
    main(preset=a.preset, seeds=a.seeds, out=a.out, overrides=tuple(a.overrides))
