"""The base controller of System A (seed 001, Sec. III-B): pose errors (Eq. 12–13), the PID virtual
acceleration (Eq. 11), the base inverse dynamics (Eq. 10) and the coupling wrench δ (Eq. 9) it
feeds forward with a minus sign.

δ comes from one of

* ``none``: δ = 0 (the decoupled state of the art, Sec. V-B.2),
* ``static``: the arm's weight at the measured configuration only,
* ``measured``: filtered, differentiated measurements (the paper),
* ``reference``: the planned accelerations (beyond the paper): base from the PID virtual
  acceleration q̈*_B, arm from the planned EE motion through the delta's acceleration kinematics.

Frames and units: world F_W (z up), base F_B (body rates and wrenches about its origin), delta F_D;
SI throughout (m, rad, s, N, N m).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...errors import SingularConfigurationError, UnreachableError
from ...lie import hat, vee
from ...robots.aerial_dynamics import ArmDynamics
from ...robots.delta import Delta, DeltaMount
from .filters import MotionEstimate
from .params import AerialControlParams
from .reference import AerialReference, relative_ee_motion
from .status import AerialStepStatus


def pose_errors(p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray,
                ref: AerialReference) -> tuple[np.ndarray, np.ndarray]:
    """(e_B, ė_B) of Eq. (12)–(13), position part in F_W, attitude part in F_B.

    The attitude error is written desired-minus-actual, ½[R_Bᵀ R_B^d − R_B^dᵀ R_B]^∨, the sign that
    matches the position error and Eq. (13) (Eq. 12 as printed has the opposite sign on the
    attitude row, which would make the K_P^B term destabilising).
    """
    Rd = ref.R_B
    vee(R.T @ Rd - Rd.T @ R)  # checks W (the cycle's gated rotations skip it: base_feedback)
    e, de, _ = _pose_error_floats(p, R, v, omega, ref)
    return np.array(e), np.array(de)


def pose_errors_and_relative_attitude(p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray,
                                      ref: AerialReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`pose_errors` of a gated attitude ``R`` and a reference (both proper rotations), with
    R_Bᵀ R_B^d (3×3), which Eq. (11) needs as well."""
    e, de, RtRd = _pose_error_floats(p, R, v, omega, ref)
    return np.array(e), np.array(de), RtRd


def _pose_error_floats(p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray,
                       ref: AerialReference) -> tuple[list[float], list[float], np.ndarray]:
    """(e_B, ė_B) of Eq. (12)–(13) as float lists, and R_Bᵀ R_B^d.

    ``vee`` of the antisymmetric W = R_Bᵀ R_B^d − R_B^dᵀ R_B (|W_ij| ≤ 2 for rotations) is
    ½ [W₃₂ − W₂₃, W₁₃ − W₃₁, W₂₁ − W₁₂], the bits of :func:`qpsoft.lie.vee` without its input checks.
    """
    Rd = ref.R_B
    RtRd = np.dot(R.T, Rd)  # np.dot: the BLAS call of `@` without the ufunc dispatch (the same bits)
    (_, w01, w02), (w10, _, w12), (w20, w21, _) = (RtRd - np.dot(Rd.T, R)).tolist()
    (pr0, pr1, pr2), (p0, p1, p2) = ref.p_B.tolist(), p.tolist()
    (vr0, vr1, vr2), (v0, v1, v2) = ref.v_B.tolist(), v.tolist()
    (o0, o1, o2), (w0, w1, w2) = np.dot(RtRd, ref.omega_B).tolist(), omega.tolist()
    e = [pr0 - p0, pr1 - p1, pr2 - p2, 0.5 * (0.5 * (w21 - w12)), 0.5 * (0.5 * (w02 - w20)), 0.5 * (0.5 * (w10 - w01))]
    return e, [vr0 - v0, vr1 - v1, vr2 - v2, o0 - w0, o1 - w1, o2 - w2], RtRd


def base_feedback(pid: BasePID, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray,
                  ref: AerialReference, st: AerialStepStatus) -> tuple[np.ndarray, np.ndarray]:
    """(K_D ė + K_P e + K_I ∫e, q̈*_B) [m/s², rad/s²] of one cycle from the gated base state: the pose
    errors (Eq. 12–13), one PID step and Eq. (11), on floats between them (the bits of
    :func:`pose_errors`, :class:`BasePID` and :func:`virtual_acceleration`)."""
    e, de, RtRd = _pose_error_floats(p, R, v, omega, ref)
    fb = pid.step_floats(e, de, st)
    return np.array(fb), np.array(_virtual_floats(ref, RtRd, fb))


@dataclass(frozen=True)
class BaseInertia:
    """Rigid base (airframe + delta mounting base): mass [kg], CoM in F_B [m], inertia about the F_B origin."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @cached_property
    def _com(self) -> list[float]:
        """The CoM [m] as floats (formed once)."""
        return self.com.tolist()

    @cached_property
    def M(self) -> np.ndarray:
        """M_B of Eq. (9) in body coordinates for [a_B (in F_B); ω̇]: 6×6, symmetric positive definite
        (formed once; read only)."""
        m, C = self.mass, hat(self.com)
        return np.block([[m * np.eye(3), -m * C], [m * C, self.inertia]])

    def inverse_dynamics(self, R: np.ndarray, omega: np.ndarray, a_world: np.ndarray, domega: np.ndarray,
                         gravity: float) -> np.ndarray:
        """M_B q̈_B + c_B(q̇_B, q_B) [N, N m] in F_B (Eq. 10 without δ): the actuator wrench that gives
        the base the world acceleration ``a_world`` of its origin and body angular acceleration ``domega``.

        With s = R_Bᵀ(a − g): f = m (s + ω̇×c + ω×(ω×c)), τ = I_o ω̇ + ω×I_o ω + m c×s.
        """
        m, I = self.mass, self.inertia
        a0, a1, a2 = np.asarray(a_world, float).tolist()
        s = np.dot(R.T, [a0 + 0.0, a1 + 0.0, a2 + gravity]).tolist()  # a + g e_z on floats (the same sums)
        c, w, dw = self._com, np.asarray(omega, float).tolist(), np.asarray(domega, float).tolist()
        (s0, s1, s2), (p0, p1, p2), (q0, q1, q2) = s, _cross(dw, c), _cross(w, _cross(w, c))
        (i0, i1, i2), (j0, j1, j2), (k0, k1, k2) = (np.dot(I, domega).tolist(), _cross(w, np.dot(I, omega).tolist()),
                                                    _cross(c, s))
        return np.array([m * (s0 + p0 + q0), m * (s1 + p1 + q1), m * (s2 + p2 + q2),
                         i0 + j0 + m * k0, i1 + j1 + m * k1, i2 + j2 + m * k2])


def _cross(a: list[float], b: list[float]) -> tuple[float, float, float]:
    """a × b of two float 3-lists (the floats :func:`~.reference.cross3` forms)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


class BasePID:
    """The feedback part of Eq. (11), K_D ė + K_P e + K_I ∫e, per axis, with a clamped integral."""

    def __init__(self, params: AerialControlParams) -> None:
        self.kp, self.kd, self.ki, self.dt = params.kp, params.kd, params.ki, params.dt
        # anti-windup: |K_I ∫e| at most integral_limit per axis (no bound on an axis without K_I)
        self.bound = np.divide(params.integral_limit, self.ki, out=np.full(6, np.inf), where=self.ki > 0)
        self._gains = list(zip(self.kd.tolist(), self.kp.tolist(), self.ki.tolist()))
        self._bounds = self.bound.tolist()
        self.integral = np.zeros(6)

    def reset(self, need: np.ndarray | None = None) -> None:
        """Zero the integral or, given ``need`` (6,) [m/s², rad/s²], preload it to supply ``need``."""
        self.integral = np.zeros(6) if need is None else np.divide(need, self.ki, out=np.zeros(6),
                                                                    where=self.ki > 0)

    def __call__(self, e: np.ndarray, de: np.ndarray, st: AerialStepStatus) -> np.ndarray:
        """K_D ė + K_P e + K_I ∫e [m/s², rad/s²] after one period of integration of ``e``."""
        return np.array(self.step_floats(np.asarray(e, float).tolist(), np.asarray(de, float).tolist(), st))

    def step_floats(self, e: list[float], de: list[float], st: AerialStepStatus) -> list[float]:
        """:meth:`__call__` on float lists (the element-wise arithmetic of its array form)."""
        dt, integral, bounds, gains = self.dt, self.integral.tolist(), self._bounds, self._gains
        acc, out, wound = [], [], False
        for i in range(len(bounds)):  # an index loop: no comprehension, zip or generator object per cycle
            x, b = integral[i] + e[i] * dt, bounds[i]
            wound = wound or abs(x) > b
            x = min(max(x, -b), b)  # clipped to ±bound
            acc.append(x)
            kd, kp, ki = gains[i]
            out.append(kd * de[i] + kp * e[i] + ki * x)
        if wound:
            st.messages.append("PID integral at its anti-windup limit")
        self.integral = np.array(acc)
        return out


def virtual_acceleration(ref: AerialReference, R: np.ndarray, pid: np.ndarray,
                         RtRd: np.ndarray | None = None) -> np.ndarray:
    """q̈*_B of Eq. (11) [m/s², rad/s²]: the reference acceleration (world linear; angular moved into
    F_B) plus the feedback ``pid``; ``RtRd``: R_Bᵀ R_B^d when the caller has it."""
    return np.array(_virtual_floats(ref, R.T @ ref.R_B if RtRd is None else RtRd, np.asarray(pid, float).tolist()))


def _virtual_floats(ref: AerialReference, RtRd: np.ndarray, pid: list[float]) -> list[float]:
    """:func:`virtual_acceleration` on floats, given R_Bᵀ R_B^d."""
    (a0, a1, a2), (d0, d1, d2) = ref.a_B.tolist(), np.dot(RtRd, ref.domega_B).tolist()
    p0, p1, p2, p3, p4, p5 = pid
    return [a0 + p0, a1 + p1, a2 + p2, d0 + p3, d1 + p4, d2 + p5]


class CouplingWrench:
    """δ of Eq. (9) [N, N m] (F_B, about its origin) in the configured compensation mode."""

    def __init__(self, arm: ArmDynamics, delta: Delta, mount: DeltaMount, mode: str, gravity: float) -> None:
        self.arm, self.delta, self.mount, self.mode, self.gravity = arm, delta, mount, mode, gravity

    def static(self, R: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The arm's weight alone at servo angles ``q`` [rad] and base attitude ``R``."""
        z = np.zeros(3)
        s = np.dot(R.T, np.array([0.0, 0.0, self.gravity]))
        return self.arm.wrench(s, z, z, q, z, z)[0]

    def __call__(self, est: MotionEstimate, R: np.ndarray, ref: AerialReference, qdd_star: np.ndarray,
                 st: AerialStepStatus) -> np.ndarray:
        """δ for this cycle; ``reference`` falls back to ``measured`` (said in ``st``) when the planned
        EE motion is not realisable."""
        if self.mode == "none":
            return np.zeros(6)
        if self.mode == "static":
            return self.static(R, est.q)
        if self.mode == "reference":
            try:
                p, v, a = relative_ee_motion(self.mount, ref)
                q, qd, qdd = self.delta.joint_motion(p, v, a)
                s = np.dot(R.T, qdd_star[:3] + np.array([0.0, 0.0, self.gravity]))
                return self.arm.wrench(s, est.omega, qdd_star[3:], q, qd, qdd)[0]
            except (UnreachableError, SingularConfigurationError) as exc:
                st.compensation = "measured"
                st.fallback = f"planned EE motion not realisable ({exc}); δ from measurements"
                st.messages.append(st.fallback)
        # the estimator's own finite (3,) arrays: packed without pack_state's checks
        return self.measured(np.concatenate([est.specific_force, est.omega, est.domega, est.q, est.qd, est.qdd]))

    def measured(self, x: np.ndarray) -> np.ndarray:
        """δ of the ``measured`` mode from the estimator's packed motion x (18,)
        (:meth:`~.filters.AccelerationEstimator.update_packed`, finite: not checked again)."""
        return self.arm.wrench_packed(x)[0]
