"""Plan one path

Plan the optimal two-phase interception path from a hovering follower to a leader that
flies a straight line, print its numbers, and sample it. The path is the corrected
closed form of docs/method.md: no equation is solved.

    python examples/01_plan_one_path.py
    python examples/01_plan_one_path.py --leader 20,5,10 --speed 5 --w1 2
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from workbench.planning import plan_interception


def main(
    *,
    follower: tuple[float, float, float] = (-2.0, -6.0, 9.0),
    leader: tuple[float, float, float] = (0.0, 0.0, 10.0),
    speed: float = 4.0,
    w1: float = 1.5,
    w2: float = 1.8,
    r_s: float = 1.5,
) -> None:
    """Plan from ``follower`` (m) to a leader at ``leader`` (m) flying +x at ``speed`` (m/s).

    Args:
        follower: Follower position now, m.
        leader: Leader position now, m.
        speed: Leader speed along +x, m/s.
        w1: Phase-1 time weight (the relative speed at the switch is √w1, m/s).
        w2: Phase-2 time weight (the final relative speed is √w2, m/s).
        r_s: Safety radius, m.
    """
    # one hypothesis here; the planner takes any number of them at once, (N, 3)
    plan = plan_interception(follower, [leader], [[speed, 0.0, 0.0]], w1=w1, w2=w2, r_s=r_s)
    outcomes = plan.infeasibility_names(0)
    rows = {
        "status": plan.status_name(0),
        "t_i (phase switch)": f"{plan.t_i[0]:.4f} s",
        "t_f (docking)": f"{plan.t_f[0]:.4f} s",
        "cost J*": f"{plan.cost[0]:.4f}",
        "smooth-part snap": f"{plan.snap_l2[0]:.4f} m/s^3.5",
        "peak speed": f"{plan.peak_speed[0]:.3f} m/s",
        "peak tilt": f"{math.degrees(plan.peak_tilt[0]):.2f} deg",
        "feasible": "yes" if not outcomes else "no: " + ", ".join(outcomes),
    }
    for label, value in rows.items():
        print(f"{label:<20}{value}")

    # evaluate the absolute path: position, velocity (order 0, 1) at chosen times
    times = np.linspace(0.0, float(plan.t_f[0]), 6)
    position = plan.evaluate(times, order=0)[0]
    velocity = plan.evaluate(times, order=1)[0]
    print("     t (s)   x (m)    y (m)    z (m)   |v| (m/s)")
    for t, p, v in zip(times, position, velocity):
        print(f"  {t:8.3f} {p[0]:8.3f} {p[1]:8.3f} {p[2]:8.3f} {np.linalg.norm(v):9.3f}")


def _vec(text: str) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in text.split(","))
    return (x, y, z)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--follower", type=_vec, default=(-2.0, -6.0, 9.0), help="X,Y,Z in m")
    parser.add_argument("--leader", type=_vec, default=(0.0, 0.0, 10.0), help="X,Y,Z in m")
    parser.add_argument("--speed", type=float, default=4.0, help="leader speed along +x, m/s")
    parser.add_argument("--w1", type=float, default=1.5)
    parser.add_argument("--w2", type=float, default=1.8)
    parser.add_argument("--rs", type=float, default=1.5, help="safety radius, m")
    a = parser.parse_args()
    main(follower=a.follower, leader=a.leader, speed=a.speed, w1=a.w1, w2=a.w2, r_s=a.rs)
