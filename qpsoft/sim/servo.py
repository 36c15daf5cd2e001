"""Position-mode smart servo (Dynamixel XM430-W210 class): internal PID, torque–speed envelope.

The motor torque is the internal PID on the position error, limited by a linear DC-motor envelope:
with stall torque τ_s and no-load speed ω_0 the torque available in the direction of motion falls
to zero at ω_0 (which is the speed limit), braking torque is capped at τ_s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import casadi as ca

from ..params import ModelReader, model_path

MODEL_FILE = "delta_omav.yaml"


@dataclass(frozen=True)
class ServoParams:
    """Servo constants (SI): PID gains, torque–speed envelope, reflected inertia, viscous friction."""

    stall_torque: float  # [N m]
    no_load_speed: float  # [rad/s]
    rotor_inertia: float  # [kg m²] reflected through the gear train
    kp: float  # [N m/rad]
    ki: float  # [N m/(rad s)]
    kd: float  # [N m s/rad]
    viscous: float  # [N m s/rad]

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> ServoParams:
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        return cls(
            stall_torque=m.scalar("servo.stall_torque_Nm", positive=True),
            no_load_speed=m.scalar("servo.no_load_speed_rad_s", positive=True),
            rotor_inertia=m.scalar("servo.rotor_inertia_kgm2", lo=0.0),
            kp=m.scalar("servo.kp_Nm_per_rad", positive=True),
            ki=m.scalar("servo.ki_Nm_per_rad_s", lo=0.0),
            kd=m.scalar("servo.kd_Nms_per_rad", lo=0.0),
            viscous=m.scalar("servo.viscous_Nms_per_rad", lo=0.0),
        )


def servo_torque(params: ServoParams, q_ref: Any, q: Any, qd: Any, integral: Any) -> tuple[Any, Any]:
    """Motor torque [N m] and the integrator's rate for CasADi (or float) arguments, elementwise.

    The PID output is clipped to the envelope [lo(q̇), hi(q̇)]; the integrator stops while the
    output is clipped in the direction of its error (anti-windup).
    """
    e = q_ref - q
    u = params.kp * e + params.ki * integral - params.kd * qd
    r = qd / params.no_load_speed
    hi = params.stall_torque * ca.fmin(1.0, ca.fmax(0.0, 1.0 - r))
    lo = -params.stall_torque * ca.fmin(1.0, ca.fmax(0.0, 1.0 + r))
    tau = ca.fmin(hi, ca.fmax(lo, u))
    windup = ca.logic_or(ca.logic_and(u > hi, e > 0), ca.logic_and(u < lo, e < 0))
    return tau, ca.if_else(windup, 0.0, e)
