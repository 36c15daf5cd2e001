"""The System A controller (seed 001, Sec. III): one 200 Hz cycle over the arm, base and allocation stages.

Per cycle (:meth:`AerialController.step`):

1. gate the measurement (:mod:`.gate`): a rejected frame holds the last command, and says why;
2. estimate accelerations (:class:`~.filters.AccelerationEstimator`);
3. arm: servo targets by Eq. (6), velocity commands by Eq. (7)–(8), or the arm held fixed
   (:class:`~.arm_modes.ServoCommander`);
4. base: PID virtual acceleration (Eq. 11) on the pose error (Eq. 12–13), inverse dynamics of the
   base (Eq. 10) minus the coupling wrench δ of Eq. (9) (:mod:`.base_control`);
5. allocation of the body wrench (``pinv`` or ``qp:<solver>``; ``qp:daqp`` without the tilt-rate
   sector calls DAQP directly on arrays formed once, :mod:`.daqp_direct`; a QP that finds no
   solution falls back to the scaled pseudoinverse, reported in the status).

With ``scheme="whole_body"`` steps 3–5 are one QP over base accelerations, servo accelerations and
unit forces (:mod:`.whole_body`); the arm mode ``fixed`` locks the arm in it.

Safe state: after the gate's ``reject_limit`` consecutive rejects the controller sends the *hover
command* instead of the held one: Eq. (10) with zero velocity and only the PID's integral part as
q̈* (what a settled loop holds against the model's offsets), minus the arm's static weight at its
nominal point as δ (δ = 0 when compensation is ``none``, the integral then holds it), at the last
accepted attitude, with the servos sent to the nominal point. A held command keeps the feedback and
feed-forward acceleration demand of its cycle, which open loop keeps accelerating the base; the
hover command demands none at the last known attitude, for the arm posture it was computed for
(the one every protocol's base reference is built around). It is open loop: the base keeps its
velocity and drifts under disturbances until the gate re-acquires the estimate. Recovery (the
gate's ``recover_frames`` consistent frames): the acceleration estimator restarts at the recovering
frame (its backward differences would span the gap), the velocity-mode and whole-body servo
references restart at the held servo target; the PID integral is kept (it did not integrate while
held and holds the offsets the hover command relied on; its anti-windup bound still applies).

Every step is timed against the control period (``cycle_time_s``, ``deadline_overrun``; data-only
flags never include the overrun, which depends on the machine).
"""

from __future__ import annotations

import os
from time import perf_counter
from typing import Any, cast

import numpy as np

from ...errors import InputError, NoSolutionFound
from ...interface import AerialCommand, AerialMeasurement
from ...params import ModelReader, model_path
from ...robots.aerial_dynamics import ArmDynamics, ArmInertia
from ...robots.delta import Delta, DeltaMount
from ...robots.omav import Allocation, Omav
from ..base_allocation import allocate_base_qp
from .arm_modes import ServoCommander
from .base_control import BaseInertia, BasePID, CouplingWrench, base_feedback
from .daqp_direct import DirectBaseAllocation
from .filters import AccelerationEstimator
from .gate import AerialGate, AerialGateSettings, AerialVerdict, Frame, load_aerial_gate_settings
from .params import ROBOT_FILE, AerialControlParams
from .reference import AerialReference
from .status import AerialStepStatus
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
        gate: measurement gate limits (default: ``measurement_gate`` of ``models/delta_omav_control.yaml``).
    """

    def __init__(self, params: AerialControlParams, delta: Delta, mount: DeltaMount, omav: Omav, arm: ArmDynamics,
                 base: BaseInertia, arm_mode: str = "position", gravity: float = 9.81,
                 whole_body: WholeBodyQP | None = None, gate: AerialGateSettings | None = None) -> None:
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
        self.gate = AerialGate(gate if gate is not None else load_aerial_gate_settings(), (delta.q_min, delta.q_max))
        self.gate.prepare_compiled()  # compiled kernels are built with the controller, not in its cycles
        self._safe: AerialCommand | None = None  # the hover command while the safe state lasts
        self._periods = 1  # control periods since the last accepted frame
        # the bounded allocation without the tilt sector, its DAQP arrays formed once
        self._direct_allocation = DirectBaseAllocation(omav, params.allocation) if params.allocation == "qp:daqp" else None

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
        return cls(params, delta, mount, omav, arm, base, arm_mode, g, wb, load_aerial_gate_settings(control_path))

    # ------------------------------------------------------------------ state
    def reset(self, meas: AerialMeasurement, preload: bool = True) -> None:
        """Start from a measured hover: filters at steady state, integrators zero or, with ``preload``
        and δ = 0, holding the arm's static weight (what a settled integrator would hold). The gate
        forgets every frame (a fresh trial).

        Raises:
            InputError: ``meas`` fails the gate's static checks (naming the reason).
        """
        self.gate.reset()
        reason, detail, frame = self.gate.screen(meas)
        if frame is None:
            raise InputError(f"reset needs a usable measurement: {detail} ({reason})")
        self._reset_state(frame.meas, preload)

    def _reset_state(self, meas: AerialMeasurement, preload: bool) -> None:
        """Every internal state from the gated estimate ``meas`` (the gate's own state untouched)."""
        self.estimator.reset(meas)
        self.pid.reset()
        self.servo.reset(meas.q)
        self._last, self._safe, self._periods = None, None, 1
        self._tilt_prev = np.zeros(6)
        if self.whole_body is not None:
            self.whole_body.reset(meas.q if self.arm_mode != "fixed" else self.q_nominal)
        if preload and self.params.compensation == "none":
            R = meas.R
            # [a_B in F_B; ω̇] the PID must supply to hold the arm's weight
            acc = np.linalg.solve(self.base.M, -self.coupling.static(R, meas.q))
            self.pid.reset(np.concatenate([R @ acc[:3], acc[3:]]))

    # ------------------------------------------------------------------ one cycle
    def step(self, meas: AerialMeasurement, ref: AerialReference,
             f_virtual: Any | None = None) -> tuple[AerialCommand, AerialStepStatus]:
        """One control cycle: (command, status), the step's wall time against the period in the status.

        Args:
            meas: the state estimate; a frame the gate rejects holds the last command (the status
                names the reason), in the safe state the hover command is sent.
            ref: the desired motion at ``meas.t``.
            f_virtual: optional extra world force [N] the base controller is told it must produce
                (a "virtual disturbance" injected in the controller); ``None`` for none.

        Raises:
            InputError: a reference of the wrong type, a non-finite virtual force, or a first
                measurement the gate rejects (no command to hold yet).
        """
        start = perf_counter()
        cmd, st = self._cycle(meas, ref, f_virtual)
        st.cycle_time_s = perf_counter() - start
        st.deadline_overrun = st.cycle_time_s > self.params.dt
        return cmd, st

    def _cycle(self, meas: Any, ref: AerialReference, f_virtual: Any | None) -> tuple[AerialCommand, AerialStepStatus]:
        """The gate's verdict on ``meas``, then the held or hover command, or the stages."""
        fv = self._check_inputs(ref, f_virtual)
        verdict = self.gate.check(meas)
        frame = verdict.frame
        st = AerialStepStatus(t=frame.t if frame is not None else _time_stamp(meas), arm_mode=self.arm_mode,
                              compensation=self.params.compensation, safe_state=verdict.safe_state)
        if frame is None:
            return self._held(verdict, st), st
        meas, R = frame.meas, frame.meas.R
        if self._last is None:
            self._reset_state(meas, preload=True)
        elif verdict.recovered:
            self._reinitialise(meas, st)
        packed = self.whole_body is not None or self.params.compensation == "measured"
        # the filtered motion: packed for δ of the measured mode (the whole body only advances the filters)
        est = self.estimator.update_packed(meas, self._periods) if packed else self.estimator.update(meas, self._periods)
        self._periods = 1
        pid, qdd_star = base_feedback(self.pid, meas.p, R, meas.v, meas.gyro, ref, st)  # Sec. III-B, Eq. (11)
        st.qdd_star, st.pid = qdd_star, pid
        if self.whole_body is not None:
            return self._whole_body_step(meas, R, ref, qdd_star, fv, st)
        q_ref, qd_ref = self.servo.command(meas, R, ref, st)  # Sec. III-A
        delta_w = self.coupling.measured(est) if packed else self.coupling(est, R, ref, qdd_star, st)
        # Eq. (10): u_B = M_B q̈*_B + c_B − δ, plus the virtual force moved into F_B
        u_B = self.base.inverse_dynamics(R, meas.gyro, qdd_star[:3], qdd_star[3:], self.gravity) - delta_w
        if fv is not None:  # none given: nothing to subtract (skipped, not a zero product)
            u_B[:3] -= np.dot(R.T, fv)
        alloc = self._allocate(u_B, st)
        cmd = AerialCommand(q_ref, alloc.rotor_speed.copy(), alloc.tilt.copy())
        st.qdd_star, st.pid, st.delta, st.u_B, st.q_ref, st.qd_ref = qdd_star, pid, delta_w, u_B, q_ref, qd_ref
        self._last = cmd
        return cmd, st

    def _held(self, verdict: AerialVerdict, st: AerialStepStatus) -> AerialCommand:
        """A rejected frame: the last command or, in the safe state, the hover command (said in ``st``)."""
        if self._last is None:
            self.gate.reset()  # nothing accepted yet: a first frame neither counts nor starts the lock-out
            raise InputError(f"the first measurement is not usable: {verdict.detail} ({verdict.reason}); "
                             "no safe command to hold")
        self._periods += 1
        st.measurement_ok, st.held, st.measurement_rejected = False, True, verdict.reason
        st.messages.append(f"measurement rejected ({verdict.reason}): {verdict.detail}; holding the last command")
        if verdict.safe_state:
            if self._safe is None:
                self._safe = self._hover_command(cast(Frame, self.gate.last), st)
            st.messages.append("safe state: hover command at the last accepted attitude, arm at its nominal point")
            self._last = self._safe
        st.q_ref = np.asarray(self._last.q_ref, float).copy()
        return self._last

    def _hover_command(self, last: Frame, st: AerialStepStatus) -> AerialCommand:
        """The safe state's command (module docstring): Eq. (10) at the last accepted attitude with
        zero velocity, q̈* = K_I ∫e and δ the arm's static weight at its nominal point."""
        R = last.meas.R
        hold = self.pid.ki * self.pid.integral  # [m/s² world; rad/s² body]
        u_B = self.base.inverse_dynamics(R, np.zeros(3), hold[:3], hold[3:], self.gravity)
        if self.params.compensation != "none":
            u_B = u_B - self.coupling.static(R, self.q_nominal)
        alloc = self._allocate(u_B, st)
        st.u_B = u_B
        return AerialCommand(self.q_nominal.copy(), alloc.rotor_speed.copy(), alloc.tilt.copy())

    def _reinitialise(self, meas: AerialMeasurement, st: AerialStepStatus) -> None:
        """Leaving the safe state (module docstring): estimator restarted at ``meas``, servo references
        at the held target; the PID integral kept."""
        q_held = np.asarray(cast(AerialCommand, self._last).q_ref, float)
        self.estimator.reset(meas)
        self.servo.reset(q_held)
        if self.whole_body is not None:
            self.whole_body.reset(q_held)
        self._safe, self._periods = None, 1
        st.recovered = True
        st.messages.append("safe state left: estimator and servo references re-initialised")

    def _whole_body_step(self, meas: AerialMeasurement, R: np.ndarray, ref: AerialReference, qdd_star: np.ndarray,
                         fv: np.ndarray | None, st: AerialStepStatus) -> tuple[AerialCommand, AerialStepStatus]:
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

    def _check_inputs(self, ref: AerialReference, f_virtual: Any | None) -> np.ndarray | None:
        """The virtual force [N] as a (3,) array (None when none is given), after checking the reference."""
        if not isinstance(ref, AerialReference):
            raise InputError(f"expected an AerialReference, got {type(ref).__name__}")
        if f_virtual is None:
            return None
        fv = np.asarray(f_virtual, dtype=float)
        if fv.shape != (3,) or not np.isfinite(fv).all():
            raise InputError(f"f_virtual must be a finite (3,) force, got {fv}")
        return fv

    def _allocate(self, u_B: np.ndarray, st: AerialStepStatus) -> Allocation:
        """Rotor speeds and tilts for the body wrench ``u_B`` [N, N m] (F_B), every substitution in ``st``."""
        p = self.params
        try:
            sector = p.tilt_rate_limit and self._last is not None
            if p.allocation == "pinv":
                alloc = self.omav.allocate_pinv(u_B)
            elif not sector and self._direct_allocation is not None:
                alloc = self._direct_allocation(u_B)
            else:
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


def _time_stamp(m: Any) -> float:
    """The frame's time stamp [s] for the status, NaN when it has none usable."""
    try:
        return float(m.t)
    except (AttributeError, TypeError, ValueError):
        return float("nan")
