"""The default planner stage: the order-1 closed form or the smooth planner, by order.

`DockingPlanner` implements `workbench.stages.Planner`: the mission hands it start
states (position, velocity, acceleration) and leader hypotheses row by row, and it
answers with one optimal two-phase path per row, packed in the common modal layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.errors import ParameterError
from workbench.planning.interception import FollowerLimits, InterceptionPlan, plan_interception
from workbench.stages import PlanBatch


@dataclass(frozen=True)
class PlannerSettings:
    """Planner parameters shared by every candidate.

    Args:
        w1, w2: Phase time weights (> 0).
        r_s: Safety radius, m.
        q: Phase-1 position weight, 1/s².
        docking_offset: Docking point relative to the leader, m, (3,).
        inside: ``"direct"`` or ``"exact"`` planning inside R_s (order 1).
        limits: Follower limits for the feasibility outcomes.
        order: 1 the paper's closed form; 2 or 3 the state-aware smooth planner.
        c2, c3: Acceleration and jerk weights of the smooth planner (s², s⁴).
        contact_speed: Closing speed at contact of the smooth planner, m/s.
        weight_auto: Raise the smooth planner's top weight until each path is flyable.
    """

    w1: float
    w2: float
    r_s: float
    q: float = 1.0
    docking_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inside: str = "direct"
    limits: FollowerLimits = field(default_factory=FollowerLimits)
    order: int = 1
    c2: float = 0.0
    c3: float = 1.0
    contact_speed: float = 0.0
    weight_auto: bool = False

    def __post_init__(self) -> None:
        if self.order not in (1, 2, 3):
            raise ParameterError("order", self.order, "1, 2 or 3")


class DockingPlanner:
    """Plans with `plan_interception` (order 1) or `plan_smooth` (orders 2, 3).

    Order 1 plans from the start position only (its path sets its own initial
    velocity; the jump to the follower's velocity is reported and checked against
    ``limits.max_start_jump``); orders 2 and 3 take the start velocity (and for 3 the
    acceleration) as boundary conditions.

    Args:
        settings: The planner's parameters.
    """

    def __init__(self, settings: PlannerSettings) -> None:
        self.settings = settings
        self.order = settings.order

    def plan(
        self,
        start_position: np.ndarray,
        start_velocity: np.ndarray,
        start_acceleration: np.ndarray,
        leaders: np.ndarray,
        leader_velocities: np.ndarray,
        *,
        approach: np.ndarray | str,
        t0: float,
        warm_start: np.ndarray | None = None,
        phase2_only: np.ndarray | None = None,
    ) -> PlanBatch:
        p = self.settings
        if p.order == 1:
            plan: InterceptionPlan = plan_interception(
                start_position, leaders, leader_velocities, w1=p.w1, w2=p.w2, r_s=p.r_s, q=p.q,
                approach=approach, docking_offset=p.docking_offset, follower_velocity=start_velocity,
                inside=p.inside, limits=p.limits, t0=t0,
            )
            return plan
        from workbench.planning.smooth import plan_smooth

        return plan_smooth(
            start_position, leaders, leader_velocities, w1=p.w1, w2=p.w2, r_s=p.r_s, q=p.q, order=p.order,
            c2=p.c2, c3=p.c3, contact_speed=p.contact_speed, approach=approach, docking_offset=p.docking_offset,
            follower_velocity=start_velocity, follower_accel=start_acceleration, limits=p.limits,
            weight_auto=p.weight_auto, warm_start=warm_start, phase2_only=phase2_only, t0=t0,
        )
