"""System A control (seed 001, Sec. III): delta servo commands and the base inverse-dynamics controller.

Per 200 Hz cycle (:meth:`AerialController.step`):

1. validate the measurement (a NaN or lost estimate holds the last command, and says so);
2. estimate accelerations: accelerometer, differentiated gyro and servo rates, each through a
   second-order low-pass (Sec. III-B, "some opportune filtering");
3. arm: servo position targets by inverse kinematics from the *measured* base pose (Eq. 6), or
   velocity commands by Eq. (7)–(8), or the arm held fixed at its nominal point;
4. base: PID virtual acceleration (Eq. 11) on the pose error (Eq. 12–13), inverse dynamics of the
   base (Eq. 10) minus the coupling wrench δ of Eq. (9), which is computed from

   * ``none``: δ = 0 (the decoupled state of the art, Sec. V-B.2),
   * ``static``: the arm's weight at the measured configuration only,
   * ``measured``: filtered, differentiated measurements (the paper),
   * ``reference``: the planned accelerations (beyond the paper): base from the PID virtual
     acceleration q̈*_B, arm from the planned EE motion through the delta's acceleration kinematics;

5. allocation of the body wrench through :class:`~qpsoft.robots.omav.Omav` (pinv or bounded QP;
   a QP that finds no solution falls back to the scaled pseudoinverse, reported in the status).

Everything a step clips, projects or substitutes is reported in its :class:`AerialStepStatus`.
Frames and units: world F_W (z up), base F_B (body rates and wrenches about its origin), delta F_D;
SI throughout (m, rad, s, N, N m).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import (
    InputError,
    ModelFileError,
    NoSolutionFound,
    NotARotationError,
    SingularConfigurationError,
    UnreachableError,
)
from ..interface import AerialCommand, AerialMeasurement
from ..lie import as_rotation, hat, vee
from ..params import ModelReader, model_path
from ..robots.aerial_dynamics import ArmDynamics, ArmInertia
from ..robots.delta import Delta, DeltaMount
from ..robots.omav import Allocation, Omav
from ..solvers import check_solver
from .base_allocation import allocate_base_qp

CONTROL_FILE = "delta_omav_control.yaml"
ROBOT_FILE = "delta_omav.yaml"
ARM_MODES = ("fixed", "position", "velocity")
COMPENSATION_MODES = ("none", "static", "measured", "reference")
ALLOCATION_METHODS = ("pinv", "qp")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs tens of microseconds per call; this loop runs at 200 Hz)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class AerialControlParams:
    """Controller settings (SI) from ``models/delta_omav_control.yaml``.

    Attributes:
        rate_hz: control rate [Hz].
        kp, kd, ki: (6,) PID gains of Eq. (11) for [position; attitude] [1/s², 1/s, 1/s³].
        integral_limit: (6,) largest |K_I ∫e| per axis [m/s², rad/s²] (anti-windup).
        nominal_point: EE point in F_D [m] the fixed arm holds and the base references are built around.
        kp_velocity: (3,) K_P^D of Eq. (7) [1/s].
        projection_iterations: bisection steps when an EE target leaves the workspace.
        accel_cutoff_hz: low-pass cutoff of the estimated accelerations [Hz].
        compensation: one of :data:`COMPENSATION_MODES`.
        arm_model: body set for δ (``simplified`` or ``complete``).
        allocation: ``pinv`` or ``qp``.
        solver: QP solver name (qpsolvers) for the bounded allocation.
        tilt_rate_limit: also keep each tilt within its rate limit of the last command in the QP.
    """

    rate_hz: float
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    integral_limit: np.ndarray
    nominal_point: np.ndarray
    kp_velocity: np.ndarray
    projection_iterations: int
    accel_cutoff_hz: float
    compensation: str = "measured"
    arm_model: str = "simplified"
    allocation: str = "qp"
    solver: str = "daqp"
    tilt_rate_limit: bool = False

    def __post_init__(self) -> None:
        for name, n in (("kp", 6), ("kd", 6), ("ki", 6), ("integral_limit", 6), ("nominal_point", 3),
                        ("kp_velocity", 3)):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,) or not np.all(np.isfinite(a)):
                raise InputError(f"{name} must be a finite ({n},) array, got {a}")
            if name != "nominal_point" and np.any(a < 0):
                raise InputError(f"{name} must be >= 0, got {a}")
            object.__setattr__(self, name, a)
        if self.compensation not in COMPENSATION_MODES:
            raise InputError(f"unknown compensation '{self.compensation}'; choose one of {COMPENSATION_MODES}")
        if self.arm_model not in ("simplified", "complete"):
            raise InputError(f"unknown arm model '{self.arm_model}'; choose 'simplified' or 'complete'")
        if self.allocation not in ALLOCATION_METHODS:
            raise InputError(f"unknown allocation '{self.allocation}'; choose one of {ALLOCATION_METHODS}")
        if not self.rate_hz > 0:
            raise InputError(f"rate_hz must be > 0, got {self.rate_hz}")
        if not 0 < self.accel_cutoff_hz < 0.5 * self.rate_hz:
            raise InputError(f"accel_cutoff_hz must lie in (0, {0.5 * self.rate_hz}) Hz, got {self.accel_cutoff_hz}")
        if self.allocation == "qp":
            check_solver(self.solver)

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.rate_hz

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None, **overrides: Any) -> AerialControlParams:
        """Settings of a control file (default: the packaged one); keyword arguments override fields."""
        m = ModelReader(model_path(CONTROL_FILE) if path is None else path)
        lin, ang = (m.scalar(f"base.integral_limit_{k}", positive=True)
                    for k in ("linear_m_s2", "angular_rad_s2"))

        def gains(kind: str, unit_p: str, unit_a: str) -> np.ndarray:
            return np.concatenate([m.array(f"base.{kind}_position_{unit_p}", shape=(3,), lo=0.0),
                                   m.array(f"base.{kind}_attitude_{unit_a}", shape=(3,), lo=0.0)])

        strings = {}
        for key, name in (("compensation.mode", "compensation"), ("compensation.model", "arm_model"),
                          ("allocation.method", "allocation"), ("allocation.solver", "solver")):
            strings[name] = m.text(key)
        flag = m._node("allocation.tilt_rate_limit")
        if not isinstance(flag, bool):
            raise ModelFileError(m.path, "allocation.tilt_rate_limit", "expected true or false")
        kw: dict[str, Any] = dict(
            rate_hz=m.scalar("rate_hz", positive=True),
            kp=gains("kp", "s2", "s2"), kd=gains("kd", "s", "s"), ki=gains("ki", "s3", "s3"),
            integral_limit=np.array([lin] * 3 + [ang] * 3),
            nominal_point=m.array("arm.nominal_point_m", shape=(3,)),
            kp_velocity=m.array("arm.kp_velocity_mode_s", shape=(3,), lo=0.0),
            projection_iterations=int(m.scalar("arm.projection_iterations", lo=1, hi=200)),
            accel_cutoff_hz=m.scalar("estimation.accel_cutoff_hz", positive=True),
            tilt_rate_limit=flag, **strings,
        )
        if overrides:
            kw.update(overrides)
            return cls(**kw)
        try:
            return cls(**kw)
        except InputError as exc:
            raise ModelFileError(m.path, "compensation/allocation/estimation", str(exc)) from exc


# ----------------------------------------------------------------------------- references
@dataclass(frozen=True)
class AerialReference:
    """Desired motion at one instant (SI): EE point in F_W and the base pose and its derivatives.

    Attributes:
        p_E, v_E, a_E: EE position [m], velocity [m/s], acceleration [m/s²] in F_W.
        p_B, v_B, a_B: base position, velocity, acceleration in F_W.
        R_B: base attitude W_R_B^d.
        omega_B, domega_B: base body rate [rad/s] and its derivative [rad/s²], in F_B^d.
    """

    p_E: np.ndarray
    v_E: np.ndarray
    a_E: np.ndarray
    p_B: np.ndarray
    v_B: np.ndarray
    a_B: np.ndarray
    R_B: np.ndarray
    omega_B: np.ndarray
    domega_B: np.ndarray

    def __post_init__(self) -> None:
        for name in ("p_E", "v_E", "a_E", "p_B", "v_B", "a_B", "omega_B", "domega_B"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3,):
                raise InputError(f"reference {name} must have shape (3,), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"reference {name} contains NaN or inf: {a}")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "R_B", as_rotation(self.R_B, "reference R_B"))

    @classmethod
    def hover(cls, p_B: Any, R_B: Any, p_E: Any) -> AerialReference:
        """A base at rest at (p_B, R_B) with the EE held at p_E."""
        z = np.zeros(3)
        return cls(np.asarray(p_E, float), z, z, np.asarray(p_B, float), z, z, np.asarray(R_B, float), z, z)


def relative_ee_motion(mount: DeltaMount, ref: AerialReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planned EE position, velocity and acceleration in F_D [m, m/s, m/s²] from the reference.

    With d = R_Bᵀ(p_E − p_B) (Eq. 3 solved for B_p_E) and Ṙ_B = R_B [ω]×:
    ḋ = R_Bᵀ Δv − ω × d,  d̈ = R_Bᵀ Δa − 2 ω × R_Bᵀ Δv − ω̇ × d + ω × (ω × d).
    """
    R, w, dw = ref.R_B, ref.omega_B, ref.domega_B
    d = R.T @ (ref.p_E - ref.p_B)
    dv = R.T @ (ref.v_E - ref.v_B)
    d_dot = dv - _cross(w, d)
    d_ddot = R.T @ (ref.a_E - ref.a_B) - 2.0 * _cross(w, dv) - _cross(dw, d) + _cross(w, _cross(w, d))
    RD = mount.R_D.T
    return RD @ (d - mount.p_D), RD @ d_dot, RD @ d_ddot


def base_reference_for_ee(mount: DeltaMount, nominal_point: Any, p_E: Any, v_E: Any, a_E: Any, R_B: Any,
                          omega_B: Any, domega_B: Any) -> AerialReference:
    """Base trajectory that keeps the EE reference at the nominal point of the arm's workspace
    (Sec. V, footnote 6): p_B = p_E − R_B r with r = B_p_D + B_R_D p_nom, differentiated exactly."""
    R = as_rotation(R_B, "R_B")
    w, dw = np.asarray(omega_B, float), np.asarray(domega_B, float)
    r = mount.p_D + mount.R_D @ np.asarray(nominal_point, float)
    p_E, v_E, a_E = (np.asarray(x, float) for x in (p_E, v_E, a_E))
    p_B = p_E - R @ r
    v_B = v_E - R @ _cross(w, r)
    a_B = a_E - R @ (_cross(dw, r) + _cross(w, _cross(w, r)))
    return AerialReference(p_E, v_E, a_E, p_B, v_B, a_B, R, w, dw)


# ----------------------------------------------------------------------------- the paper's laws
def project_to_workspace(delta: Delta, target: np.ndarray, inside: np.ndarray,
                         iterations: int = 30) -> tuple[np.ndarray, np.ndarray, bool]:
    """Servo angles for ``target`` [m] in F_D, or for the farthest reachable point on the segment
    from ``inside`` (a reachable point) toward it. Returns (q, point used, target reachable?)."""
    try:
        return delta.ik(target, strict=True), target, True
    except UnreachableError:
        pass
    lo, hi = 0.0, 1.0
    q_best = delta.ik(inside, strict=True)
    best = inside
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        pt = inside + mid * (target - inside)
        try:
            q_best, best = delta.ik(pt, strict=True), pt
            lo = mid
        except UnreachableError:
            hi = mid
    return q_best, best, False


def servo_position_targets(delta: Delta, mount: DeltaMount, p_B: Any, R_B: Any, p_E_d: Any) -> np.ndarray:
    """q_D* = h_E⁻¹(W_p_B, W_R_B, W_p_E^d) [rad] (Eq. 6), from the measured base pose.

    Raises:
        UnreachableError: the point lies outside the workspace (servo range, buffer, swing, fold).
    """
    return mount.joint_targets(delta, p_B, R_B, p_E_d, strict=True)


def servo_velocity_commands(delta: Delta, mount: DeltaMount, R_B: Any, v_B: Any, omega_B: Any, q: Any,
                            q_star: Any, v_E_d: Any, kp: Any) -> np.ndarray:
    """q̇_D* [rad/s] of Eq. (7)–(8) for velocity-controlled servos.

    Args:
        R_B, v_B, omega_B: measured base attitude, world velocity [m/s], body rate [rad/s].
        q: measured servo angles [rad]; q_star: position targets of Eq. (6).
        v_E_d: desired EE velocity in F_W [m/s]; kp: (3,) K_P^D [1/s].
    """
    J_E = mount.ee_jacobian(delta, R_B, q)  # Eq. (4): [J_PB | J_RB | J_D]
    v_EB = np.asarray(v_E_d, float) - J_E[:, 0:3] @ np.asarray(v_B, float) - J_E[:, 3:6] @ np.asarray(omega_B, float)  # Eq. (8)
    return np.linalg.solve(J_E[:, 6:9], v_EB) + np.asarray(kp, float) * (np.asarray(q_star, float) - np.asarray(q, float))  # Eq. (7)


def pose_errors(p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray,
                ref: AerialReference) -> tuple[np.ndarray, np.ndarray]:
    """(e_B, ė_B) of Eq. (12)–(13), position part in F_W, attitude part in F_B.

    The attitude error is written desired-minus-actual, ½[R_Bᵀ R_B^d − R_B^dᵀ R_B]^∨, the sign that
    matches the position error and Eq. (13) (Eq. 12 as printed has the opposite sign on the
    attitude row, which would make the K_P^B term destabilising).
    """
    Rd = ref.R_B
    e_R = 0.5 * vee(R.T @ Rd - Rd.T @ R)
    e = np.concatenate([ref.p_B - p, e_R])
    de = np.concatenate([ref.v_B - v, R.T @ Rd @ ref.omega_B - omega])
    return e, de


@dataclass(frozen=True)
class BaseInertia:
    """Rigid base (airframe + delta mounting base): mass [kg], CoM in F_B [m], inertia about the F_B origin."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @property
    def M(self) -> np.ndarray:
        """M_B of Eq. (9) in body coordinates for [a_B (in F_B); ω̇]: 6×6, symmetric positive definite."""
        m, C = self.mass, hat(self.com)
        return np.block([[m * np.eye(3), -m * C], [m * C, self.inertia]])

    def inverse_dynamics(self, R: np.ndarray, omega: np.ndarray, a_world: np.ndarray, domega: np.ndarray,
                         gravity: float) -> np.ndarray:
        """M_B q̈_B + c_B(q̇_B, q_B) [N, N m] in F_B (Eq. 10 without δ): the actuator wrench that gives
        the base the world acceleration ``a_world`` of its origin and body angular acceleration ``domega``.

        With s = R_Bᵀ(a − g): f = m (s + ω̇×c + ω×(ω×c)), τ = I_o ω̇ + ω×I_o ω + m c×s.
        """
        m, c, I = self.mass, self.com, self.inertia
        s = R.T @ (a_world + np.array([0.0, 0.0, gravity]))
        f = m * (s + _cross(domega, c) + _cross(omega, _cross(omega, c)))
        tau = I @ domega + _cross(omega, I @ omega) + m * _cross(c, s)
        return np.concatenate([f, tau])


# ----------------------------------------------------------------------------- estimation
class LowPass:
    """Second-order Butterworth low-pass per channel (bilinear transform with pre-warping).

    Args:
        cutoff_hz: −3 dB frequency [Hz]; rate_hz: sample rate [Hz]; n: channels.
    """

    def __init__(self, cutoff_hz: float, rate_hz: float, n: int) -> None:
        if not 0 < cutoff_hz < 0.5 * rate_hz:
            raise InputError(f"cutoff {cutoff_hz} Hz must lie below the Nyquist frequency {0.5 * rate_hz} Hz")
        K = math.tan(math.pi * cutoff_hz / rate_hz)
        norm = 1.0 / (1.0 + math.sqrt(2.0) * K + K * K)
        self.b = np.array([K * K * norm, 2.0 * K * K * norm, K * K * norm])
        self.a = np.array([2.0 * (K * K - 1.0) * norm, (1.0 - math.sqrt(2.0) * K + K * K) * norm])
        self.n = n
        self.reset(np.zeros(n))

    def reset(self, value: np.ndarray) -> None:
        """Start at steady state on ``value``."""
        v = np.asarray(value, float).copy()
        self._x1, self._x2, self._y1, self._y2 = v.copy(), v.copy(), v.copy(), v.copy()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        b, a = self.b, self.a
        y = b[0] * x + b[1] * self._x1 + b[2] * self._x2 - a[0] * self._y1 - a[1] * self._y2
        self._x2, self._x1 = self._x1, np.asarray(x, float).copy()
        self._y2, self._y1 = self._y1, y
        return y

    def phase_delay(self, f_hz: float, rate_hz: float) -> float:
        """Phase lag of the filter at ``f_hz`` expressed as a time delay [s] (for reports)."""
        z = np.exp(-1j * 2 * math.pi * f_hz / rate_hz)
        H = (self.b[0] + self.b[1] * z + self.b[2] * z * z) / (1.0 + self.a[0] * z + self.a[1] * z * z)
        return float(-np.angle(H) / (2 * math.pi * f_hz))


@dataclass(frozen=True)
class MotionEstimate:
    """Filtered motion the coupling wrench needs (SI, body quantities in F_B)."""

    specific_force: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class AccelerationEstimator:
    """Sec. III-B: accelerometer, and gyro and servo rates differentiated by backward differences,
    each low-pass filtered (the filter delay is what limits the compensation at higher frequencies)."""

    def __init__(self, cutoff_hz: float, rate_hz: float) -> None:
        self.dt = 1.0 / rate_hz
        self._f_s, self._f_dw, self._f_qdd = (LowPass(cutoff_hz, rate_hz, 3) for _ in range(3))
        self._prev: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, meas: AerialMeasurement) -> None:
        self._f_s.reset(meas.accel)
        self._f_dw.reset(np.zeros(3))
        self._f_qdd.reset(np.zeros(3))
        self._prev = (meas.gyro.copy(), meas.qd.copy())

    def update(self, meas: AerialMeasurement) -> MotionEstimate:
        if self._prev is None:
            self.reset(meas)
        w0, qd0 = self._prev  # type: ignore[misc]
        dw = self._f_dw((meas.gyro - w0) / self.dt)
        qdd = self._f_qdd((meas.qd - qd0) / self.dt)
        s = self._f_s(meas.accel)
        self._prev = (meas.gyro.copy(), meas.qd.copy())
        return MotionEstimate(s, meas.gyro.copy(), dw, meas.q.copy(), meas.qd.copy(), qdd)


# ----------------------------------------------------------------------------- status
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


def _finite_measurement(meas: AerialMeasurement) -> bool:
    parts = (meas.p, meas.R, meas.v, meas.gyro, meas.accel, meas.q, meas.qd)
    return math.isfinite(meas.t) and all(np.all(np.isfinite(np.asarray(x, float))) for x in parts)


def _check_measurement_shapes(meas: AerialMeasurement) -> None:
    if not isinstance(meas, AerialMeasurement):
        raise InputError(f"expected an AerialMeasurement, got {type(meas).__name__}")
    for name, shape in (("p", (3,)), ("R", (3, 3)), ("v", (3,)), ("gyro", (3,)), ("accel", (3,)), ("q", (3,)),
                        ("qd", (3,))):
        a = np.asarray(getattr(meas, name))
        if a.shape != shape:
            raise InputError(f"measurement {name} must have shape {shape}, got {a.shape}")


# ----------------------------------------------------------------------------- the controller
class AerialController:
    """Sec. III controller of the delta arm on the tilt-rotor base, at ``params.rate_hz``.

    Args:
        params: gains and modes (:class:`AerialControlParams`).
        delta, mount: arm kinematics and its placement in F_B.
        omav: the base's allocation.
        arm: coupling-wrench model (body set ``params.arm_model``).
        base: rigid-base mass properties (airframe + delta mounting base).
        arm_mode: ``position`` (Eq. 6, servo position mode), ``velocity`` (Eq. 7–8; the velocity
            command is integrated into the position reference of a position-mode servo), or
            ``fixed`` (arm held at the nominal point: the fixed-manipulator baseline).
        gravity: [m/s²].
    """

    def __init__(self, params: AerialControlParams, delta: Delta, mount: DeltaMount, omav: Omav, arm: ArmDynamics,
                 base: BaseInertia, arm_mode: str = "position", gravity: float = 9.81) -> None:
        if arm_mode not in ARM_MODES:
            raise InputError(f"unknown arm mode '{arm_mode}'; choose one of {ARM_MODES}")
        if arm.model != params.arm_model:
            raise InputError(f"arm model '{arm.model}' differs from the settings' '{params.arm_model}'")
        self.params, self.delta, self.mount, self.omav, self.arm, self.base = params, delta, mount, omav, arm, base
        self.arm_mode, self.gravity = arm_mode, float(gravity)
        self.q_nominal = delta.ik(params.nominal_point, strict=True)
        self.estimator = AccelerationEstimator(params.accel_cutoff_hz, params.rate_hz)
        self._integral = np.zeros(6)
        self._last: AerialCommand | None = None
        self._q_ref_int = self.q_nominal.copy()
        self._tilt_prev = np.zeros(6)

    def __repr__(self) -> str:
        p = self.params
        return (f"AerialController(arm={self.arm_mode}, compensation={p.compensation} [{p.arm_model}], "
                f"allocation={p.allocation}{':' + p.solver if p.allocation == 'qp' else ''}, {p.rate_hz:g} Hz)")

    @classmethod
    def from_yaml(cls, control_path: str | os.PathLike[str] | None = None,
                  robot_path: str | os.PathLike[str] | None = None, arm_mode: str = "position",
                  compiled: bool = True, **overrides: Any) -> AerialController:
        """The controller of the packaged (or given) control and robot files; ``overrides`` replace
        :class:`AerialControlParams` fields (e.g. ``compensation="reference"``, ``allocation="pinv"``)."""
        params = AerialControlParams.from_yaml(control_path, **overrides)
        m = ModelReader(model_path(ROBOT_FILE) if robot_path is None else robot_path)
        delta, mount = Delta.from_yaml(robot_path), DeltaMount.from_yaml(robot_path)
        arm = ArmDynamics(delta, mount, ArmInertia.from_yaml(delta, robot_path), params.arm_model, compiled=compiled)
        omav = Omav.from_yaml(robot_path)
        m_db = m.scalar("masses.delta_base_kg", lo=0.0)
        mass = omav.params.mass + m_db
        p_D = mount.p_D
        base = BaseInertia(mass, m_db * p_D / mass,
                           omav.params.inertia + m_db * ((p_D @ p_D) * np.eye(3) - np.outer(p_D, p_D)))
        return cls(params, delta, mount, omav, arm, base, arm_mode, m.scalar("environment.gravity_m_s2", lo=0.0))

    # ------------------------------------------------------------------ state
    def reset(self, meas: AerialMeasurement, preload: bool = True) -> None:
        """Start from a measured hover: filters at steady state, integrators zero or, with ``preload``
        and δ = 0, holding the arm's static weight (what a settled integrator would hold)."""
        _check_measurement_shapes(meas)
        if not _finite_measurement(meas):
            raise InputError("reset needs a finite measurement")
        self.estimator.reset(meas)
        self._integral = np.zeros(6)
        self._q_ref_int = np.asarray(meas.q, float).copy()
        self._last = None
        self._tilt_prev = np.zeros(6)
        if preload and self.params.compensation == "none":
            R = as_rotation(meas.R, "measurement R")
            d_static = self._static_delta(R, meas.q)
            acc = np.linalg.solve(self.base.M, -d_static)  # [a_B in F_B; ω̇] the PID must supply
            need = np.concatenate([R @ acc[:3], acc[3:]])
            ki = self.params.ki
            self._integral = np.divide(need, ki, out=np.zeros(6), where=ki > 0)

    def _static_delta(self, R: np.ndarray, q: np.ndarray) -> np.ndarray:
        z = np.zeros(3)
        s = R.T @ np.array([0.0, 0.0, self.gravity])
        return self.arm.wrench(s, z, z, q, z, z)[0]

    # ------------------------------------------------------------------ one cycle
    def step(self, meas: AerialMeasurement, ref: AerialReference,
             f_virtual: Any | None = None) -> tuple[AerialCommand, AerialStepStatus]:
        """One control cycle: (command, status).

        Args:
            meas: the state estimate (shapes are checked; a non-finite estimate holds the last command).
            ref: the desired motion at ``meas.t``.
            f_virtual: optional extra world force [N] the base controller is told it must produce
                (a "virtual disturbance" injected in the controller); ``None`` for none.

        Raises:
            InputError: wrong measurement shapes, a reference of the wrong type, a non-finite
                virtual force, or a non-finite first measurement.
        """
        _check_measurement_shapes(meas)
        if not isinstance(ref, AerialReference):
            raise InputError(f"expected an AerialReference, got {type(ref).__name__}")
        fv = np.zeros(3) if f_virtual is None else np.asarray(f_virtual, dtype=float)
        if fv.shape != (3,) or not np.all(np.isfinite(fv)):
            raise InputError(f"f_virtual must be a finite (3,) force, got {fv}")
        st = AerialStepStatus(t=float(meas.t), arm_mode=self.arm_mode, compensation=self.params.compensation)
        if not _finite_measurement(meas):
            if self._last is None:
                raise InputError("the first measurement is not finite: no safe command to hold")
            st.measurement_ok, st.held = False, True
            st.messages.append("non-finite measurement: holding the last command")
            st.q_ref = np.asarray(self._last.q_ref, float).copy()
            return self._last, st
        try:
            R = as_rotation(meas.R, "measurement R", tol=1e-4)
        except NotARotationError:
            if self._last is None:
                raise
            st.measurement_ok, st.held = False, True
            st.messages.append("measured attitude is not a rotation: holding the last command")
            return self._last, st
        if self._last is None:
            self.reset(meas, preload=True)
        est = self.estimator.update(meas)
        p = self.params

        # --- arm (Sec. III-A)
        q_ref, qd_ref = self._arm_command(meas, R, ref, st)

        # --- base (Sec. III-B): Eq. (11) on the errors of Eq. (12)-(13)
        e, de = pose_errors(meas.p, R, meas.v, meas.gyro, ref)
        self._integral += e * p.dt
        lim = p.integral_limit
        ki = p.ki
        bound = np.divide(lim, ki, out=np.full(6, np.inf), where=ki > 0)
        if np.any(np.abs(self._integral) > bound):
            st.messages.append("PID integral at its anti-windup limit")
        self._integral = np.clip(self._integral, -bound, bound)
        pid = p.kd * de + p.kp * e + ki * self._integral
        ff = np.concatenate([ref.a_B, R.T @ ref.R_B @ ref.domega_B])
        qdd_star = ff + pid
        delta_w = self._coupling(est, R, meas, ref, qdd_star, st)
        # Eq. (10): u_B = M_B q̈*_B + c_B − δ, plus the virtual force moved into F_B
        u_B = self.base.inverse_dynamics(R, meas.gyro, qdd_star[:3], qdd_star[3:], self.gravity) - delta_w
        u_B[:3] -= R.T @ fv

        try:
            alloc = self._allocate(u_B)
        except NoSolutionFound as exc:  # documented fallback: the pseudoinverse, scaled to the thrust limit
            alloc = self.omav.allocate_pinv(u_B)
            st.fallback = f"allocation QP failed ({exc.status}): pseudoinverse allocation used"
            st.messages.append(st.fallback)
        st.allocation, st.allocation_residual = alloc.status, alloc.residual
        if alloc.saturated:
            st.messages.append(f"allocation saturated (residual {alloc.residual:.3g})")
        self._tilt_prev = alloc.tilt.copy()
        cmd = AerialCommand(q_ref, alloc.rotor_speed.copy(), alloc.tilt.copy())
        st.qdd_star, st.pid, st.delta, st.u_B, st.q_ref, st.qd_ref = qdd_star, pid, delta_w, u_B, q_ref, qd_ref
        self._last = cmd
        return cmd, st

    def _arm_command(self, meas: AerialMeasurement, R: np.ndarray, ref: AerialReference,
                     st: AerialStepStatus) -> tuple[np.ndarray, np.ndarray | None]:
        if self.arm_mode == "fixed":
            return self.q_nominal.copy(), None
        target = self.mount.R_D.T @ (R.T @ (ref.p_E - meas.p) - self.mount.p_D)  # Eq. (3) solved for D_p_E
        q_star, used, ok = project_to_workspace(self.delta, target, self.params.nominal_point,
                                                self.params.projection_iterations)  # Eq. (6)
        if not ok:
            st.arm_reachable = False
            st.arm_projection_m = float(np.linalg.norm(target - used))
            st.messages.append(f"EE target outside the workspace by {st.arm_projection_m * 1e3:.1f} mm: projected")
        if self.arm_mode == "position":
            return q_star, None
        v_E = ref.v_E if ok else np.zeros(3)  # a projected target has no feed-forward velocity
        try:
            qd_star = servo_velocity_commands(self.delta, self.mount, R, meas.v, meas.gyro, meas.q, q_star, v_E,
                                              self.params.kp_velocity)  # Eq. (7)-(8)
        except (SingularConfigurationError, UnreachableError, np.linalg.LinAlgError):
            qd_star = self.params.kp_velocity * (q_star - meas.q)
            st.fallback = "velocity feed-forward dropped: J_D singular at the measured joints"
            st.messages.append(st.fallback)
        q_next = self._q_ref_int + qd_star * self.params.dt
        clipped = np.clip(q_next, self.delta.q_min, self.delta.q_max)
        if np.any(clipped != q_next):
            st.servo_clipped = True
            st.messages.append("velocity-mode reference clipped to the servo range")
        self._q_ref_int = clipped
        return clipped.copy(), qd_star

    def _coupling(self, est: MotionEstimate, R: np.ndarray, meas: AerialMeasurement, ref: AerialReference,
                  qdd_star: np.ndarray, st: AerialStepStatus) -> np.ndarray:
        """δ of Eq. (9) for the configured mode [N, N m] (F_B, about its origin)."""
        mode = self.params.compensation
        if mode == "none":
            return np.zeros(6)
        if mode == "static":
            return self._static_delta(R, est.q)
        if mode == "reference":
            try:
                p, v, a = relative_ee_motion(self.mount, ref)
                q, qd, qdd = self.delta.joint_motion(p, v, a)
                s = R.T @ (qdd_star[:3] + np.array([0.0, 0.0, self.gravity]))
                return self.arm.wrench(s, est.omega, qdd_star[3:], q, qd, qdd)[0]
            except (UnreachableError, SingularConfigurationError) as exc:
                st.compensation = "measured"
                st.fallback = f"planned EE motion not realisable ({exc}); δ from measurements"
                st.messages.append(st.fallback)
        return self.arm.wrench(est.specific_force, est.omega, est.domega, est.q, est.qd, est.qdd)[0]

    def _allocate(self, u_B: np.ndarray) -> Allocation:
        if self.params.allocation == "pinv":
            return self.omav.allocate_pinv(u_B)
        sector = self.params.tilt_rate_limit and self._last is not None
        return allocate_base_qp(self.omav, u_B, tilt_prev=self._tilt_prev if sector else None,
                                dt=self.params.dt if sector else None, method=f"qp:{self.params.solver}")
