"""The ``workbench`` command line.

Every bad argument ends in one line on stderr naming the argument, the value and the
allowed range, and exit status 2 — never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from workbench.errors import WorkbenchError

if TYPE_CHECKING:
    from workbench.scenario import Scenario


class UsageError(WorkbenchError):
    """A command-line argument is malformed or out of range."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line (exit 2) instead of usage + message."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _vec3(text: str) -> np.ndarray:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three finite numbers), got {text!r}")
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three finite numbers), got {text!r}") from None
    if not np.all(np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three finite numbers), got {text!r}")
    return v


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def _approach(text: str) -> str | np.ndarray:
    if text in ("los", "behind"):
        return text
    try:
        v = _vec3(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected 'los', 'behind' or a non-zero vector X,Y,Z, got {text!r}"
        ) from None
    if not np.any(v):
        raise argparse.ArgumentTypeError(f"expected 'los', 'behind' or a non-zero vector X,Y,Z, got {text!r}")
    return v


# --- plan ---------------------------------------------------------------------------


def plan_report(args: argparse.Namespace) -> dict[str, Any]:
    """Solve one interception (corrected and paper-literal) for `workbench plan`."""
    from workbench.planning import plan_interception
    from workbench.planning.paper_literal import functional_value, paper_literal_plan, paper_literal_relative

    plan = plan_interception(
        args.follower, args.leader[None, :], args.leader_velocity[None, :],
        w1=args.w1, w2=args.w2, r_s=args.rs, q=args.q, approach=args.approach,
    )
    p = plan.packed
    assert p is not None
    t_i, t_f = float(plan.t_i[0]), float(plan.t_f[0])
    switch_point = plan.evaluate([t_i])[0, 0] if t_i > 0 else plan.evaluate([0.0])[0, 0]
    dock_point = plan.evaluate([t_f])[0, 0]
    report: dict[str, Any] = {
        "status": plan.status_name(0),
        "t_i": t_i,
        "t_f": t_f,
        "cost": float(plan.cost[0]),
        "snap_l2": float(plan.snap_l2[0]),
        "snap_l1": float(plan.snap_l1[0]),
        "peak_speed": float(plan.peak_speed[0]),
        "peak_accel": float(plan.peak_accel[0]),
        "peak_tilt_deg": math.degrees(float(plan.peak_tilt[0])),
        "peak_thrust_accel": float(plan.peak_thrust_accel[0]),
        "feasible": bool(plan.feasible[0]),
        "infeasible": plan.infeasibility_names(0),
        "initial_rel_speed": float(plan.initial_rel_speed[0]),
        "corner_speed_jump": float(plan.corner_speed_jump[0]),
        "corner_jerk_jump": float(plan.corner_jerk_jump[0]),
        "separation": float(plan.separation[0]),
        "switch_point": switch_point.tolist(),
        "dock_point": dock_point.tolist(),
    }
    lit = paper_literal_plan(
        args.follower, args.leader[None, :], args.leader_velocity[None, :], w1=args.w1, w2=args.w2, r_s=args.rs
    )
    if lit.exists[0]:
        cost = functional_value(
            paper_literal_relative(lit, 0), t_i=float(lit.t_i[0]), t_f=float(lit.t_f[0]),
            s=lit.s[0], w1=args.w1, w2=args.w2, q=1.0,
        )
        report["paper"] = {"t_i": float(lit.t_i[0]), "t_f": float(lit.t_f[0]), "cost": cost}
    else:
        report["paper"] = {"error": str(lit.reason[0]) or "no paper-literal solution"}
    return report


def _print_plan(report: dict[str, Any]) -> None:
    rows = [
        ("status", report["status"], ""),
        ("t_i (phase switch)", f"{report['t_i']:.4f}", "s"),
        ("t_f (docking)", f"{report['t_f']:.4f}", "s"),
        ("cost J*", f"{report['cost']:.4f}", ""),
        ("snap L2", f"{report['snap_l2']:.4f}", "m/s^3.5"),
        ("peak speed", f"{report['peak_speed']:.3f}", "m/s"),
        ("peak accel", f"{report['peak_accel']:.3f}", "m/s²"),
        ("peak tilt", f"{report['peak_tilt_deg']:.2f}", "deg"),
        ("feasible", "yes" if report["feasible"] else "no: " + ", ".join(report["infeasible"]), ""),
        ("corner speed jump", f"{report['corner_speed_jump']:.3f}", "m/s"),
    ]
    paper = report["paper"]
    if "error" in paper:
        rows.append(("paper-literal", paper["error"], ""))
    else:
        rows.append(("paper-literal t_i / t_f", f"{paper['t_i']:.4f} / {paper['t_f']:.4f}", "s"))
        rows.append(("paper-literal J", f"{paper['cost']:.4f}", f"(corrected is {report['cost']:.4f})"))
    width = max(len(r[0]) for r in rows)
    for name, value, unit in rows:
        print(f"{name:<{width}}  {value} {unit}".rstrip())


def _cmd_plan(args: argparse.Namespace) -> int:
    report = plan_report(args)
    if args.json:
        print(json.dumps(report))
    else:
        _print_plan(report)
    return 0


# --- derive, bench ------------------------------------------------------------------


def _cmd_derive(args: argparse.Namespace) -> int:
    from workbench.planning.symbolic import derivation_text

    orders = (1, 2, 3) if args.order is None else (args.order,)
    print(derivation_text(unicode=not args.ascii, orders=orders))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from workbench.bench import run_bench

    if args.profile:
        from workbench.bench import run_profile

        return run_profile(as_json=args.json, quick=args.quick)
    return run_bench(only=args.only, as_json=args.json, quick=args.quick)


def _progress_bar(label: str, enabled: bool):
    """A one-line progress bar on stderr (only when asked and stderr is worth drawing on)."""
    if not enabled:
        return None
    state = {"last": -1}

    def show(fraction: float) -> None:
        pct = int(fraction * 100)
        if pct == state["last"]:
            return
        state["last"] = pct
        bar = "#" * (pct // 4)
        sys.stderr.write(f"\r{label} [{bar:<25}] {pct:3d}%")
        if pct >= 100:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def load_scenario(preset: str, overrides: Sequence[str]) -> "Scenario":
    from workbench.scenario import Scenario

    return Scenario.load(preset).with_overrides(overrides)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _cmd_run(args: argparse.Namespace) -> int:
    from workbench.mission import run_missions

    scenario = load_scenario(args.preset, args.set)
    if args.seeds < 1:
        raise UsageError("--seeds must be an integer ≥ 1")
    seeds = np.arange(args.seeds, dtype=np.int64) + scenario.mission.seed
    bar = _progress_bar(f"{args.seeds} missions", args.seeds > 1 and not args.quiet)
    batch = run_missions(scenario, seeds, progress=bar)
    result = batch.to_json()
    if args.json:
        print(json.dumps(result))
        return 0
    cols = ["seed", "end", "time_to_dock", "plan_vs_flight", "contact_speed", "closest_approach", "tracking_rms",
            "time_at_tilt_limit", "jerk_rms_flown", "peak_tilt_deg", "snap_xy_flown", "replans"]
    rows = [[_fmt(m[c]) for c in cols] for m in result["missions"]]
    widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(cols)]
    print("  ".join(c.rjust(w) for c, w in zip(cols, widths)))
    for r in rows:
        print("  ".join(v.rjust(w) for v, w in zip(r, widths)))
    summ = result["summary"]
    print(f"success rate {summ['success_rate'] * 100:.0f}% of {summ['missions']}; "
          f"median time to dock {_fmt(summ.get('time_to_dock_median'))} s, "
          f"median contact speed {_fmt(summ.get('contact_speed_median'))} m/s")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from workbench.sweep import format_summary, run_sweep

    result = run_sweep(
        args.preset, vary=args.vary, seeds=args.seeds, out=args.out, scheduler=args.scheduler,
        workers=args.workers, overrides=args.set, batch_size=args.batch_size, png=not args.no_png,
        stream=sys.stderr, show_progress=not args.quiet,
    )
    if not args.quiet:
        print(format_summary(result))
    what = f"{result.flown} flown" + (", the rest resumed from disk" if result.resumed else "")
    print(f"sweep: {len(result.rows)} missions ({what}) -> {result.out}", file=sys.stderr)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from workbench.export import export_scenario

    scenario = load_scenario(args.preset, args.set)
    try:
        result = export_scenario(scenario, args.out)
    except OSError as exc:
        raise UsageError(f"cannot write the snapshot to --out {args.out!r}: {exc.strerror or exc}") from None
    for line in (result.image_error, result.viewer_error):
        if line:
            print(f"workbench export: {line}", file=sys.stderr)
    print(f"wrote {len(result.files)} files to {args.out}; view offline: python -m http.server --directory {args.out}")
    return 0 if result.complete else 1


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from workbench.reproduce import reproduce

    if args.seeds < 1:
        raise UsageError("--seeds must be an integer ≥ 1")
    bar = _progress_bar("reproducing the paper", not args.quiet)
    try:
        result = reproduce(args.out, seeds=args.seeds, progress=(lambda f, _what: bar(f)) if bar else None)
    except OSError as exc:
        raise UsageError(f"cannot write the report to --out {args.out!r}: {exc.strerror or exc}") from None
    if result.image_error:
        print(f"workbench reproduce: {result.image_error}", file=sys.stderr)
    print(f"wrote {args.out}/report.html and report.json ({len(result.rows)} rows, {len(result.figures)} figure files)")
    return 0 if result.image_error is None else 1


def _cmd_serve(args: argparse.Namespace) -> int:
    try:
        from workbench.app import serve
    except ImportError:
        print("workbench serve: the browser UI is not built yet (see the open UI issue); "
              "try 'workbench plan --help'", file=sys.stderr)
        return 1
    return serve(preset=args.preset, host=args.host, port=args.port)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="workbench", description="Aerial Docking Workbench (no command: serve the browser UI)")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("plan", help="solve one interception path from the command line")
    p.add_argument("--follower", type=_vec3, required=True, metavar="X,Y,Z", help="follower position, m")
    p.add_argument("--leader", type=_vec3, required=True, metavar="X,Y,Z", help="leader position, m")
    p.add_argument("--leader-velocity", type=_vec3, required=True, metavar="VX,VY,VZ", help="m/s")
    p.add_argument("--w1", type=_positive, default=1.5, help="phase-1 time weight (> 0)")
    p.add_argument("--w2", type=_positive, default=1.8, help="phase-2 time weight (> 0)")
    p.add_argument("--rs", type=_positive, default=1.5, help="safety radius R_s, m (> 0)")
    p.add_argument("--q", type=_positive, default=1.0, help="phase-1 position weight (> 0)")
    p.add_argument("--approach", type=_approach, default="los", help="los | behind | X,Y,Z")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_plan)

    r = sub.add_parser("run", help="run missions headless and print their metrics")
    r.add_argument("preset", help="a preset file or the name of a shipped preset")
    r.add_argument("--seeds", type=int, default=1, help="number of seeded missions (seed, seed+1, ...)")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a field")
    r.add_argument("--json", action="store_true", help='print {"missions": [...], "summary": {...}}')
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    w = sub.add_parser("sweep", help="Monte Carlo parameter sweep on Dask (embedded cluster, or --scheduler)")
    w.add_argument("preset", help="a preset file or the name of a shipped preset")
    w.add_argument("--vary", action="append", default=[], required=True, metavar="KEY=SPEC",
                   help="a scalar key and its values: a list 0.5,1,2 or a range START:STOP:COUNT "
                        "(ends included); repeat for more axes (the grid is their product)")
    w.add_argument("--seeds", type=int, required=True, help="seeded missions per grid point (seed, seed+1, ...)")
    w.add_argument("--out", required=True, metavar="DIR", help="output directory (re-run to resume)")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler, tcp://host:port (default: an embedded LocalCluster)")
    w.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: cores)")
    w.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a field")
    w.add_argument("--batch-size", type=int, default=None, help="missions per work unit (default: automatic)")
    w.add_argument("--no-png", action="store_true", help="skip the PNG export of the plots (HTML only)")
    w.add_argument("--quiet", action="store_true", help="no progress bar or summary table")
    w.set_defaults(func=_cmd_sweep)

    x = sub.add_parser("export", help="write a snapshot of a mission: figures, recording, metrics, offline viewer")
    x.add_argument("preset", help="a preset file or the name of a shipped preset")
    x.add_argument("--out", required=True, metavar="DIR", help="output folder (serve it with python -m http.server)")
    x.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a field")
    x.set_defaults(func=_cmd_export)

    rp = sub.add_parser("reproduce", help="run every paper experiment; write report.html/report.json and figures")
    rp.add_argument("--out", required=True, metavar="DIR", help="output folder")
    rp.add_argument("--seeds", type=int, default=10, help="seeds per statistical experiment (default 10)")
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    rp.set_defaults(func=_cmd_reproduce)

    d = sub.add_parser("derive", help="print the symbolic derivations of the planners (sympy, checked)")
    d.add_argument("--order", type=int, choices=(1, 2, 3), default=None,
                   help="1: the corrected two-phase path (the paper's eqs 1-14); 2, 3: the smooth path "
                        "of that derivative order (default: all three)")
    d.add_argument("--ascii", action="store_true", help="ASCII only (no Unicode box characters)")
    d.set_defaults(func=_cmd_derive)

    b = sub.add_parser("bench", help="measure the planner, mission and UI performance figures")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--only", default=None, help="comma-separated sections (e.g. planner)")
    b.add_argument("--quick", action="store_true", help="fewer repeats (for smoke tests)")
    b.add_argument("--profile", action="store_true",
                   help="print each mission stage's share of a 400-mission batch (order 1 and 3) instead")
    b.set_defaults(func=_cmd_bench)

    s = sub.add_parser("serve", help="serve the browser workbench (the default command)")
    s.add_argument("--preset", default=None,
                   help="a preset file or shipped preset name (default: presets/default.toml)")
    s.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1; 0.0.0.0 exposes it to the network)")
    s.add_argument("--port", type=int, default=8080, help="TCP port (default 8080)")
    s.set_defaults(func=_cmd_serve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; ``argv`` defaults to ``sys.argv[1:]``.

    The ``workbench`` command with no arguments serves the UI (``workbench serve``);
    an explicit empty ``argv`` (``main([])``, as from Python) prints the help instead.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        if argv is not None:
            parser.print_help()
            return 0
        args = parser.parse_args(["serve"])
    try:
        return int(args.func(args) or 0)
    except WorkbenchError as exc:
        print(f"workbench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
