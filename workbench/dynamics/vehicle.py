"""Multirotor vehicle parameters (docs/model.md#vehicle), packed into a flat array for numba kernels.

Defaults are the public Freyja simulator's values for the paper's vehicle, except the
drag coefficient (Freyja's 0.25 N/(m/s)² caps level flight near 5 m/s at 35°
tilt; the workbench default is 0.1).

Packed layout (`VehicleParams.pack`, float64, length `N_PARAMS`):

=============== ===== ===============================================
constant        index meaning
=============== ===== ===============================================
P_MASS          0     mass m, kg
P_JX, P_JY, P_JZ 1-3  principal inertia, kg·m²
P_KDRAG         4     body drag coefficient k_d, N/(m/s)²
P_TMAX          5     maximum thrust, N
P_TILT          6     maximum commanded tilt, rad
P_VMAX          7     maximum speed, m/s (inf: none); `g_kin` never accelerates past it
P_ATT_KP        8     roll/pitch PID proportional gain, N·m/rad
P_ATT_KI        9     roll/pitch PID integral gain, N·m/(rad·s)
P_ATT_KD        10    roll/pitch PID derivative gain, N·m·s/rad
P_ATT_N         11    derivative filter coefficient N, rad/s
P_YAW_KP        12    yaw-rate P gain, N·m/(rad/s)
P_MOTOR_TAU     13    first-order thrust lag time constant, s (0 = none)
P_DRAG_MODEL    14    drag coefficient the outer loop feeds forward, N/(m/s)² (0 = none)
P_BIAS_TAU      15    disturbance-observer time constant, s (0 = observer off)
=============== ===== ===============================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from workbench import GRAVITY
from workbench.errors import ParameterError, require_finite

P_MASS = 0
P_JX = 1
P_JY = 2
P_JZ = 3
P_KDRAG = 4
P_TMAX = 5
P_TILT = 6
P_VMAX = 7
P_ATT_KP = 8
P_ATT_KI = 9
P_ATT_KD = 10
P_ATT_N = 11
P_YAW_KP = 12
P_MOTOR_TAU = 13
P_DRAG_MODEL = 14
P_BIAS_TAU = 15
N_PARAMS = 16

DEFAULT_BIAS_TAU = 0.5
"""Default disturbance-observer time constant, s (see `VehicleParams.bias_tau`)."""


@dataclass(frozen=True)
class VehicleParams:
    """Physical and inner-loop parameters of one multirotor (SI units).

    Args:
        mass: Mass m, kg (> 0).
        inertia: Principal moments of inertia (Jx, Jy, Jz), kg·m² (each > 0); the
            default is a solid sphere of radius 0.2 m, 2/5·m·r².
        drag_coefficient: Body drag k_d in ``f_d = -k_d |v| v`` (world frame), N/(m/s)² (>= 0).
        thrust_to_weight: Maximum thrust over weight m·g (> 1, default 2).
        max_tilt: Maximum commanded tilt of the thrust axis, rad (in (0, π/2), default 35°).
        max_speed: Speed limit, m/s (> 0; default ``inf``, none).  The outer loop holds it
            (`workbench.control.attitude.g_kin_force` stops accelerating along the
            velocity as the speed nears it), and the planner's feasibility checks use it.
        att_kp: Roll/pitch PID P gain, N·m/rad (> 0).
        att_ki: Roll/pitch PID I gain, N·m/(rad·s) (>= 0).
        att_kd: Roll/pitch PID D gain, N·m·s/rad (>= 0).
        att_filter_n: Derivative filter coefficient N of ``D·N·s/(s+N)``, rad/s (> 0).
        yaw_rate_kp: Yaw-rate P gain, N·m/(rad/s) (> 0).
        motor_tau: Thrust first-order lag time constant, s (>= 0; 0 = no lag).
        drag_compensation: Feed the vehicle's own drag ``k_d |v| v`` forward in `g_kin` (a
            perfect drag model).  On for the leader so it holds its straight line.
        drag_model: The drag coefficient the outer loop *believes* and feeds forward,
            N/(m/s)² (>= 0), overriding ``drag_compensation``; None = ``drag_coefficient``
            when ``drag_compensation`` is on, else 0.  The paper's follower does not model
            drag (0); a wrong value studies model error (the observer absorbs the rest).
        bias_tau: Time constant of the outer loop's acceleration-disturbance observer, s
            (>= 0; 0 turns it off).  The observer (`workbench.control.disturbance`, after
            Freyja's LQR with bias estimation) estimates an unknown, slowly varying
            acceleration ``d̂`` per axis from the velocity the commanded acceleration should
            have produced, and the control subtracts it: the follower does not model drag,
            but it learns whatever constant-ish acceleration acts on it (drag at the current
            speed, wind, a mass error).  On (0.5 s) by default, for the follower; the leader
            feeds its drag forward instead and is built with ``bias_tau=0``.
    """

    mass: float = 0.85
    inertia: tuple[float, float, float] = (0.0136, 0.0136, 0.0136)
    drag_coefficient: float = 0.1
    thrust_to_weight: float = 2.0
    max_tilt: float = math.radians(35.0)
    max_speed: float = math.inf
    att_kp: float = 0.42485
    att_ki: float = 0.10425
    att_kd: float = 0.36199
    att_filter_n: float = 146.0
    yaw_rate_kp: float = 0.23
    motor_tau: float = 0.0
    drag_compensation: bool = False
    drag_model: float | None = None
    bias_tau: float = DEFAULT_BIAS_TAU

    def __post_init__(self) -> None:
        positive = ("mass", "att_kp", "att_filter_n", "yaw_rate_kp")
        nonneg = ("drag_coefficient", "att_ki", "att_kd", "motor_tau", "bias_tau")
        try:
            vmax = float(self.max_speed)
        except (TypeError, ValueError):
            vmax = math.nan
        if not vmax > 0.0:  # NaN fails too; inf means no limit
            raise ParameterError("max_speed", self.max_speed, "a number > 0 (inf: no limit)")
        object.__setattr__(self, "max_speed", vmax)
        for name in positive:
            v = require_finite(name, getattr(self, name))
            if not v > 0.0:
                raise ParameterError(name, getattr(self, name), "a finite number > 0")
            object.__setattr__(self, name, v)
        for name in nonneg:
            v = require_finite(name, getattr(self, name))
            if not v >= 0.0:
                raise ParameterError(name, getattr(self, name), "a finite number >= 0")
            object.__setattr__(self, name, v)
        ttw = require_finite("thrust_to_weight", self.thrust_to_weight)
        if not ttw > 1.0:
            # below 1 the vehicle cannot hover, so nothing downstream makes sense
            raise ParameterError("thrust_to_weight", self.thrust_to_weight, "a finite number > 1")
        object.__setattr__(self, "thrust_to_weight", ttw)
        tilt = require_finite("max_tilt", self.max_tilt)
        if not 0.0 < tilt < 0.5 * math.pi:
            raise ParameterError("max_tilt", self.max_tilt, "in (0, pi/2) rad")
        object.__setattr__(self, "max_tilt", tilt)
        try:
            inertia = tuple(self.inertia)
        except TypeError:
            raise ParameterError("inertia", self.inertia, "three finite numbers > 0") from None
        if len(inertia) != 3:
            raise ParameterError("inertia", self.inertia, "three finite numbers > 0")
        checked = []
        for i, j in enumerate(inertia):
            v = require_finite(f"inertia[{i}]", j)
            if not v > 0.0:
                raise ParameterError(f"inertia[{i}]", j, "a finite number > 0")
            checked.append(v)
        object.__setattr__(self, "inertia", tuple(checked))
        object.__setattr__(self, "drag_compensation", bool(self.drag_compensation))
        if self.drag_model is not None:
            v = require_finite("drag_model", self.drag_model)
            if not v >= 0.0:
                raise ParameterError("drag_model", self.drag_model, "a finite number >= 0")
            object.__setattr__(self, "drag_model", v)

    @property
    def drag_feedforward(self) -> float:
        """The drag coefficient the outer loop feeds forward, N/(m/s)²."""
        if self.drag_model is not None:
            return self.drag_model
        return self.drag_coefficient if self.drag_compensation else 0.0

    @property
    def thrust_max(self) -> float:
        """Maximum thrust, N (``thrust_to_weight · m · g``)."""
        return self.thrust_to_weight * self.mass * GRAVITY

    def pack(self) -> np.ndarray:
        """The parameters as a float64 array of length `N_PARAMS` (indices in the module doc)."""
        out = np.empty(N_PARAMS, dtype=np.float64)
        out[P_MASS] = self.mass
        out[P_JX], out[P_JY], out[P_JZ] = self.inertia
        out[P_KDRAG] = self.drag_coefficient
        out[P_TMAX] = self.thrust_max
        out[P_TILT] = self.max_tilt
        out[P_VMAX] = self.max_speed
        out[P_ATT_KP] = self.att_kp
        out[P_ATT_KI] = self.att_ki
        out[P_ATT_KD] = self.att_kd
        out[P_ATT_N] = self.att_filter_n
        out[P_YAW_KP] = self.yaw_rate_kp
        out[P_MOTOR_TAU] = self.motor_tau
        out[P_DRAG_MODEL] = self.drag_feedforward
        out[P_BIAS_TAU] = self.bias_tau
        return out

    def terminal_speed(self, tilt: float | None = None) -> float:
        """Level-flight speed where drag balances the thrust's horizontal part, m/s.

        Args:
            tilt: Tilt angle, rad (default `max_tilt`).  ``inf`` when there is no drag.
        """
        th = self.max_tilt if tilt is None else float(tilt)
        if self.drag_coefficient == 0.0:
            return math.inf
        return math.sqrt(self.mass * GRAVITY * math.tan(th) / self.drag_coefficient)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the constructor fields, in order."""
        return tuple(f.name for f in fields(cls))
