"""What one System A control step reports (every clip, projection, hold and substitution), and the
checks of the measurement it starts from."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...interface import AerialMeasurement


@dataclass
class AerialStepStatus:
    """What one control step did, and everything it had to clip, project or substitute.

    Attributes:
        t: measurement time [s].
        measurement_ok: the measurement was finite; if not, ``held`` is True and the last command kept.
        arm_mode: ``fixed``, ``position`` or ``velocity``.
        arm_reachable: the EE target lay inside the workspace; if not, the arm was sent to the
            nearest point on the way to it and ``arm_projection_m`` says how far that was from the target.
        servo_clipped: a velocity-mode reference was clipped to the servo range.
        compensation: the mode actually used for δ (``reference`` falls back to ``measured`` when the
            planned EE motion is unreachable; ``fallback`` then says why).
        allocation: :class:`~qpsoft.robots.omav.Allocation` status (``exact`` or ``saturated``).
        allocation_residual: ‖wrench realised − wrench requested‖ [N, N m].
        qdd_star: (6,) virtual acceleration of Eq. (11) (world linear, body angular).
        pid: (6,) its feedback part (K_D ė + K_P e + K_I ∫e).
        delta: (6,) coupling wrench fed forward [N, N m] (F_B, about its origin).
        u_B: (6,) requested base wrench of Eq. (10) [N, N m] in F_B.
        q_ref: (3,) servo position reference sent [rad]; qd_ref: velocity command [rad/s] (velocity mode).
        messages: human-readable notes of every substitution this step.
    """

    t: float
    measurement_ok: bool = True
    held: bool = False
    arm_mode: str = "position"
    arm_reachable: bool = True
    arm_projection_m: float = 0.0
    servo_clipped: bool = False
    compensation: str = "none"
    fallback: str | None = None
    allocation: str = "exact"
    allocation_residual: float = 0.0
    qdd_star: np.ndarray = field(default_factory=lambda: np.zeros(6))
    pid: np.ndarray = field(default_factory=lambda: np.zeros(6))
    delta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    u_B: np.ndarray = field(default_factory=lambda: np.zeros(6))
    q_ref: np.ndarray = field(default_factory=lambda: np.zeros(3))
    qd_ref: np.ndarray | None = None
    messages: list[str] = field(default_factory=list)

    @property
    def saturated(self) -> bool:
        """The rotors could not realise the requested wrench."""
        return self.allocation != "exact"

    @property
    def ok(self) -> bool:
        """Nothing was clipped, projected, held or substituted."""
        return (self.measurement_ok and self.arm_reachable and not self.servo_clipped and not self.saturated
                and self.fallback is None)


def finite_measurement(meas: AerialMeasurement) -> bool:
    """Every field of the measurement is finite (a lost estimate is not)."""
    parts = (meas.p, meas.R, meas.v, meas.gyro, meas.accel, meas.q, meas.qd)
    return math.isfinite(meas.t) and all(np.all(np.isfinite(np.asarray(x, float))) for x in parts)


SERVO_READING_MARGIN_RAD = math.radians(10.0)  # encoder readings this far past the servo range are not physical
SERVO_RATE_MAX_RAD_S = 20.0  # 2.5× the XM430-W210's no-load speed (7.9 rad/s): a faster reading is corrupt


def servo_reading_problem(meas: AerialMeasurement, q_min: float, q_max: float) -> str | None:
    """Why the servo readings cannot be real (angle past the range plus a margin, rate past the motor's
    capability), or ``None`` when they can."""
    q, qd = np.asarray(meas.q, float), np.asarray(meas.qd, float)
    if np.any(q < q_min - SERVO_READING_MARGIN_RAD) or np.any(q > q_max + SERVO_READING_MARGIN_RAD):
        return f"servo angles {np.round(q, 3).tolist()} rad outside the range [{q_min:.3f}, {q_max:.3f}] rad"
    if np.any(np.abs(qd) > SERVO_RATE_MAX_RAD_S):
        return f"servo rates {np.round(qd, 2).tolist()} rad/s beyond {SERVO_RATE_MAX_RAD_S:g} rad/s"
    return None


def check_measurement_shapes(meas: AerialMeasurement) -> None:
    """Raise :class:`~qpsoft.errors.InputError` naming the first field of the wrong type or shape."""
    if not isinstance(meas, AerialMeasurement):
        raise InputError(f"expected an AerialMeasurement, got {type(meas).__name__}")
    for name, shape in (("p", (3,)), ("R", (3, 3)), ("v", (3,)), ("gyro", (3,)), ("accel", (3,)), ("q", (3,)),
                        ("qd", (3,))):
        a = np.asarray(getattr(meas, name))
        if a.shape != shape:
            raise InputError(f"measurement {name} must have shape {shape}, got {a.shape}")
