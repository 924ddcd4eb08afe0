"""Multirotor vehicle parameters and 6-DOF rigid-body dynamics (docs/model.md#vehicle)."""

from workbench.dynamics.rigid_body import (
    STATE_SIZE,
    integrate_open_loop,
    quat_from_euler,
    rk4_step,
    trim_attitude,
    trim_state,
)
from workbench.dynamics.vehicle import N_PARAMS, VehicleParams

__all__ = [
    "N_PARAMS",
    "STATE_SIZE",
    "VehicleParams",
    "integrate_open_loop",
    "quat_from_euler",
    "rk4_step",
    "trim_attitude",
    "trim_state",
]
