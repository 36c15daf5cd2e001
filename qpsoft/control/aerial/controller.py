"""The System A controller (seed 001, Sec. III): one 200 Hz cycle over the arm, base and allocation stages.

Per cycle (:meth:`AerialController.step`):

1. validate the measurement (a NaN or lost estimate holds the last command, and says so);
2. estimate accelerations (:class:`~.filters.AccelerationEstimator`);
3. arm: servo targets by Eq. (6), velocity commands by Eq. (7)–(8), or the arm held fixed
   (:class:`~.arm_modes.ServoCommander`);
4. base: PID virtual acceleration (Eq. 11) on the pose error (Eq. 12–13), inverse dynamics of the
   base (Eq. 10) minus the coupling wrench δ of Eq. (9) (:mod:`.base_control`);
5. allocation of the body wrench (``pinv`` or ``qp:<solver>``; a QP that finds no solution falls
   back to the scaled pseudoinverse, reported in the status).

With ``scheme="whole_body"`` steps 3–5 are one QP over base accelerations, servo accelerations and
unit forces (:mod:`.whole_body`); the arm mode ``fixed`` locks the arm in it.
"""

from __future__ import annotations

import os
from typing import Any, cast

import numpy as np

from ...errors import InputError, NoSolutionFound, NotARotationError
from ...interface import AerialCommand, AerialMeasurement
from ...lie import as_rotation
from ...params import ModelReader, model_path
from ...robots.aerial_dynamics import ArmDynamics, ArmInertia
from ...robots.delta import Delta, DeltaMount
from ...robots.omav import Allocation, Omav
from ..base_allocation import allocate_base_qp
from .arm_modes import ServoCommander
from .base_control import BaseInertia, BasePID, CouplingWrench, pose_errors, virtual_acceleration
from .filters import AccelerationEstimator
from .params import ROBOT_FILE, AerialControlParams
from .reference import AerialReference
from .status import AerialStepStatus, check_measurement_shapes, finite_measurement, servo_reading_problem
from .whole_body import WholeBodyQP


def base_inertia(m: ModelReader, omav: Omav, mount: DeltaMount) -> BaseInertia:
    """Airframe plus the delta's mounting base (a point mass at B_p_D) from the robot file."""
    m_db = m.scalar("masses.delta_base_kg", lo=0.0)
    mass = omav.params.mass + m_db
    p_D = mount.p_D
    return BaseInertia(mass, m_db * p_D / mass,
                       omav.params.inertia + m_db * ((p_D @ p_D) * np.eye(3) - np.outer(p_D, p_D)))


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
        whole_body: the whole-body QP, required with ``params.scheme == "whole_body"``.
    """

    def __init__(self, params: AerialControlParams, delta: Delta, mount: DeltaMount, omav: Omav, arm: ArmDynamics,
                 base: BaseInertia, arm_mode: str = "position", gravity: float = 9.81,
                 whole_body: WholeBodyQP | None = None) -> None:
        if (params.scheme == "whole_body") != (whole_body is not None):
            raise InputError(f"scheme '{params.scheme}' needs a whole-body QP exactly when it is 'whole_body'")
        servo = ServoCommander(delta, mount, params, arm_mode)
        if arm.model != params.arm_model:
            raise InputError(f"arm model '{arm.model}' differs from the settings' '{params.arm_model}'")
        self.params, self.delta, self.mount, self.omav, self.arm, self.base = params, delta, mount, omav, arm, base
        self.arm_mode, self.gravity = arm_mode, float(gravity)
        self.servo = servo
        self.q_nominal = servo.q_nominal
        self.estimator = AccelerationEstimator(params.accel_cutoff_hz, params.rate_hz)
        self.pid = BasePID(params)
        self.coupling = CouplingWrench(arm, delta, mount, params.compensation, self.gravity)
        self._last: AerialCommand | None = None
        self._tilt_prev = np.zeros(6)
        self.whole_body = whole_body

    def __repr__(self) -> str:
        p = self.params
        return (f"AerialController({p.scheme}, arm={self.arm_mode}, compensation={p.compensation} [{p.arm_model}], "
                f"allocation={p.allocation}, {p.rate_hz:g} Hz)")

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
        base, g = base_inertia(m, omav, mount), m.scalar("environment.gravity_m_s2", lo=0.0)
        wb = None
        if params.scheme == "whole_body":
            wb = WholeBodyQP.from_yaml(control_path, robot_path, delta=delta, mount=mount, omav=omav, arm=arm, base=base,
                                       q_nominal=delta.ik(params.nominal_point, strict=True), dt=params.dt,
                                       method=params.allocation if params.allocation != "pinv" else "qp:daqp",
                                       compensate=params.compensation != "none", gravity=g, compiled=compiled)
        return cls(params, delta, mount, omav, arm, base, arm_mode, g, wb)

    # ------------------------------------------------------------------ state
    def reset(self, meas: AerialMeasurement, preload: bool = True) -> None:
        """Start from a measured hover: filters at steady state, integrators zero or, with ``preload``
        and δ = 0, holding the arm's static weight (what a settled integrator would hold)."""
        check_measurement_shapes(meas)
        if not finite_measurement(meas):
            raise InputError("reset needs a finite measurement")
        self.estimator.reset(meas)
        self.pid.reset()
        self.servo.reset(meas.q)
        self._last = None
        self._tilt_prev = np.zeros(6)
        if self.whole_body is not None:
            self.whole_body.reset(meas.q if self.arm_mode != "fixed" else self.q_nominal)
        if preload and self.params.compensation == "none":
            R = as_rotation(meas.R, "measurement R")
            # [a_B in F_B; ω̇] the PID must supply to hold the arm's weight
            acc = np.linalg.solve(self.base.M, -self.coupling.static(R, meas.q))
            self.pid.reset(np.concatenate([R @ acc[:3], acc[3:]]))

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
        fv = self._check_inputs(meas, ref, f_virtual)
        st = AerialStepStatus(t=float(meas.t), arm_mode=self.arm_mode, compensation=self.params.compensation)
        R = self._measured_attitude(meas, st)
        if R is None:
            return cast(AerialCommand, self._last), st
        if self._last is None:
            self.reset(meas, preload=True)
        est = self.estimator.update(meas)
        e, de = pose_errors(meas.p, R, meas.v, meas.gyro, ref)  # Sec. III-B
        pid = self.pid(e, de, st)
        qdd_star = virtual_acceleration(ref, R, pid)  # Eq. (11)
        st.qdd_star, st.pid = qdd_star, pid
        if self.whole_body is not None:
            return self._whole_body_step(meas, R, ref, qdd_star, fv, st)
        q_ref, qd_ref = self.servo.command(meas, R, ref, st)  # Sec. III-A
        delta_w = self.coupling(est, R, ref, qdd_star, st)
        # Eq. (10): u_B = M_B q̈*_B + c_B − δ, plus the virtual force moved into F_B
        u_B = self.base.inverse_dynamics(R, meas.gyro, qdd_star[:3], qdd_star[3:], self.gravity) - delta_w
        u_B[:3] -= R.T @ fv
        alloc = self._allocate(u_B, st)
        cmd = AerialCommand(q_ref, alloc.rotor_speed.copy(), alloc.tilt.copy())
        st.qdd_star, st.pid, st.delta, st.u_B, st.q_ref, st.qd_ref = qdd_star, pid, delta_w, u_B, q_ref, qd_ref
        self._last = cmd
        return cmd, st

    def _whole_body_step(self, meas: AerialMeasurement, R: np.ndarray, ref: AerialReference, qdd_star: np.ndarray,
                         fv: np.ndarray, st: AerialStepStatus) -> tuple[AerialCommand, AerialStepStatus]:
        """Arm, base and allocation as one QP (:class:`~.whole_body.WholeBodyQP`)."""
        wb = cast(WholeBodyQP, self.whole_body)
        sector = None
        if self.params.tilt_rate_limit and self._last is not None:
            sector = (self._tilt_prev, self.omav.params.tilt_rate_max * self.params.dt)
        try:
            res = wb.step(meas.p, R, meas.v, meas.gyro, meas.q, meas.qd, ref, qdd_star, self.arm_mode == "fixed", fv,
                          self.pid.ki[:3] * self.pid.integral[:3], sector, self._tilt_prev)
        except NoSolutionFound as exc:  # the same documented fallback as the decoupled allocation
            st.fallback = f"whole-body QP failed ({exc.status}): last command held"
            st.messages.append(st.fallback)
            st.held = True
            return cast(AerialCommand, self._last), st
        st.messages.extend(res.notes)
        alloc = res.allocation
        st.allocation, st.allocation_residual = alloc.status, alloc.residual
        self._tilt_prev = alloc.tilt.copy()
        cmd = AerialCommand(wb.q_cmd.copy(), alloc.rotor_speed.copy(), alloc.tilt.copy())
        st.delta, st.u_B, st.q_ref, st.qd_ref = res.delta, res.wrench, wb.q_cmd.copy(), wb.qd_cmd.copy()
        self._last = cmd
        return cmd, st

    def _check_inputs(self, meas: AerialMeasurement, ref: AerialReference, f_virtual: Any | None) -> np.ndarray:
        """The virtual force [N] as a (3,) array, after checking the measurement shapes and the reference."""
        check_measurement_shapes(meas)
        if not isinstance(ref, AerialReference):
            raise InputError(f"expected an AerialReference, got {type(ref).__name__}")
        fv = np.zeros(3) if f_virtual is None else np.asarray(f_virtual, dtype=float)
        if fv.shape != (3,) or not np.all(np.isfinite(fv)):
            raise InputError(f"f_virtual must be a finite (3,) force, got {fv}")
        return fv

    def _measured_attitude(self, meas: AerialMeasurement, st: AerialStepStatus) -> np.ndarray | None:
        """W_R_B of a usable measurement, or None when the last command must be held (said in ``st``)."""
        if not finite_measurement(meas):
            if self._last is None:
                raise InputError("the first measurement is not finite: no safe command to hold")
            st.measurement_ok, st.held = False, True
            st.messages.append("non-finite measurement: holding the last command")
            st.q_ref = np.asarray(self._last.q_ref, float).copy()
            return None
        try:
            R = as_rotation(meas.R, "measurement R", tol=1e-4)
        except NotARotationError:
            if self._last is None:
                raise
            st.measurement_ok, st.held = False, True
            st.messages.append("measured attitude is not a rotation: holding the last command")
            return None
        problem = servo_reading_problem(meas, self.delta.q_min, self.delta.q_max)
        if problem is not None:
            if self._last is None:
                raise InputError(f"the first measurement is not usable: {problem}")
            st.measurement_ok, st.held = False, True
            st.messages.append(f"{problem}: holding the last command")
            st.q_ref = np.asarray(self._last.q_ref, float).copy()
            return None
        return R

    def _allocate(self, u_B: np.ndarray, st: AerialStepStatus) -> Allocation:
        """Rotor speeds and tilts for the body wrench ``u_B`` [N, N m] (F_B), every substitution in ``st``."""
        p = self.params
        try:
            if p.allocation == "pinv":
                alloc = self.omav.allocate_pinv(u_B)
            else:
                sector = p.tilt_rate_limit and self._last is not None
                alloc = allocate_base_qp(self.omav, u_B, tilt_prev=self._tilt_prev if sector else None,
                                         dt=p.dt if sector else None, method=p.allocation)
        except NoSolutionFound as exc:  # documented fallback: the pseudoinverse, scaled to the thrust limit
            alloc = self.omav.allocate_pinv(u_B)
            st.fallback = f"allocation QP failed ({exc.status}): pseudoinverse allocation used"
            st.messages.append(st.fallback)
        st.allocation, st.allocation_residual = alloc.status, alloc.residual
        if alloc.saturated:
            st.messages.append(f"allocation saturated (residual {alloc.residual:.3g})")
        self._tilt_prev = alloc.tilt.copy()
        return alloc
