"""Interception path planning: the corrected closed form and the paper-literal mode."""

from workbench.planning.interception import (
    FEASIBLE,
    INFEASIBILITY_NAMES,
    INFEASIBLE_ACCEL,
    INFEASIBLE_SPEED,
    INFEASIBLE_START_JUMP,
    INFEASIBLE_THRUST,
    INFEASIBLE_TILT,
    STATUS_INSIDE,
    STATUS_INVALID,
    STATUS_NAMES,
    STATUS_OK,
    FollowerLimits,
    InterceptionPlan,
    plan_interception,
    validate_weights,
)
from workbench.planning.reference import PATH_SIZE, evaluate_paths, reference_at

__all__ = [
    "FEASIBLE",
    "INFEASIBILITY_NAMES",
    "INFEASIBLE_ACCEL",
    "INFEASIBLE_SPEED",
    "INFEASIBLE_START_JUMP",
    "INFEASIBLE_THRUST",
    "INFEASIBLE_TILT",
    "PATH_SIZE",
    "STATUS_INSIDE",
    "STATUS_INVALID",
    "STATUS_NAMES",
    "STATUS_OK",
    "FollowerLimits",
    "InterceptionPlan",
    "plan_interception",
    "evaluate_paths",
    "reference_at",
    "validate_weights",
]
