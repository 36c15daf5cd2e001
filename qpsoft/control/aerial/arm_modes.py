"""The delta arm's servo commands (seed 001, Sec. III-A): position mode by inverse kinematics from the
measured base pose (Eq. 6), velocity mode by Eq. (7)–(8), and the stage that applies one of them
(or holds the arm at its nominal point) each cycle.

Frames and units: world F_W, base F_B, delta F_D; SI throughout (m, rad, s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import InputError, SingularConfigurationError, UnreachableError
from ...interface import AerialMeasurement
from ...robots.delta import Delta, DeltaMount
from .params import AerialControlParams
from .reference import AerialReference
from .status import AerialStepStatus

ARM_MODES = ("fixed", "position", "velocity")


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
    v, w = np.asarray(v_B, float), np.asarray(omega_B, float)
    v_EB = np.asarray(v_E_d, float) - np.dot(J_E[:, 0:3], v) - np.dot(J_E[:, 3:6], w)  # Eq. (8)
    q_err = np.asarray(q_star, float) - np.asarray(q, float)
    return np.linalg.solve(J_E[:, 6:9], v_EB) + np.asarray(kp, float) * q_err  # Eq. (7)


class ServoCommander:
    """Arm stage: the servo reference of one cycle in the chosen mode.

    Args:
        delta, mount: arm kinematics and its placement in F_B.
        params: the controller settings (nominal point, K_P^D, projection steps, period).
        mode: ``position`` (Eq. 6), ``velocity`` (Eq. 7–8, the velocity command integrated into the
            position reference of a position-mode servo) or ``fixed`` (held at the nominal point).
    """

    def __init__(self, delta: Delta, mount: DeltaMount, params: AerialControlParams, mode: str) -> None:
        if mode not in ARM_MODES:
            raise InputError(f"unknown arm mode '{mode}'; choose one of {ARM_MODES}")
        self.delta, self.mount, self.params, self.mode = delta, mount, params, mode
        self.q_nominal = delta.ik(params.nominal_point, strict=True)
        self._q_ref_int = self.q_nominal.copy()

    def reset(self, q: Any) -> None:
        """Start the integrated velocity-mode reference at the measured servo angles ``q`` [rad]."""
        self._q_ref_int = np.asarray(q, float).copy()

    def command(self, meas: AerialMeasurement, R: np.ndarray, ref: AerialReference,
                st: AerialStepStatus) -> tuple[np.ndarray, np.ndarray | None]:
        """(servo position reference [rad], velocity command [rad/s] or None outside velocity mode)."""
        if self.mode == "fixed":
            return self.q_nominal.copy(), None
        target = np.dot(self.mount.R_D.T, np.dot(R.T, ref.p_E - meas.p) - self.mount.p_D)  # Eq. (3) solved for D_p_E
        q_star, used, ok = project_to_workspace(self.delta, target, self.params.nominal_point,
                                                self.params.projection_iterations)  # Eq. (6)
        if not ok:
            st.arm_reachable = False
            st.arm_projection_m = float(np.linalg.norm(target - used))
            st.messages.append(f"EE target outside the workspace by {st.arm_projection_m * 1e3:.1f} mm: projected")
        if self.mode == "position":
            return q_star, None
        v_E = ref.v_E if ok else np.zeros(3)  # a projected target has no feed-forward velocity
        return self._velocity_command(meas, R, q_star, v_E, st)

    def _velocity_command(self, meas: AerialMeasurement, R: np.ndarray, q_star: np.ndarray, v_E: np.ndarray,
                          st: AerialStepStatus) -> tuple[np.ndarray, np.ndarray]:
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
