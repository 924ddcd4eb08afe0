"""Outer-loop LQR, the acceleration → attitude map g_kin and the inner attitude loop (docs/model.md#control)."""

from workbench.control.attitude import N_CTRL, attitude_pid, g_kin, init_controller_state
from workbench.control.disturbance import bias_gain, bias_update, record_achieved
from workbench.control.lqr import (
    FREYJA_Q,
    FREYJA_R,
    axis_gains,
    continuous_lqr_gain,
    double_integrator,
    lqr_gain,
)

__all__ = [
    "FREYJA_Q",
    "FREYJA_R",
    "N_CTRL",
    "attitude_pid",
    "axis_gains",
    "bias_gain",
    "bias_update",
    "continuous_lqr_gain",
    "double_integrator",
    "g_kin",
    "init_controller_state",
    "lqr_gain",
    "record_achieved",
]
