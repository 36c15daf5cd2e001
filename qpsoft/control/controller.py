"""The System S controller (Fig. 6): estimate → global IK → synchronise → arm step + PRA step.

:class:`SoftArmController` talks to a robot only through measurements (``t``, ``T_world_ee``,
``theta_rot``, ``valid``) and returns pressure commands, so the simulator and a real robot are
interchangeable. The cycle is a short pipeline over the stages a :class:`~.presets.Preset` names
(:mod:`qpsoft.control.stages`); every step returns a :class:`StepStatus` that reports clipping,
fallbacks, infeasibility and lost measurements; nothing is cut silently.

Every frame passes the measurement gate (:mod:`.stages.gate`) first: a lost frame (dropout) or a
rejected one holds the last command, flagged ``measurement_lost`` or
``measurement_rejected:<reason>``; after ``reject_limit`` consecutive rejects the controller is in
the safe state (PRA and arm pressures held, flag ``safe_state``) until the gate re-acquires a
consistent pose, from which estimation and PBKS restart. Every step is timed against the control
period (``StepStatus.cycle_time_s``, ``deadline_overrun``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import lie
from ..errors import InputError
from ..interface import N_ARM_CHAMBERS, N_PRA_CHAMBERS, check_pressures
from ..robots.hpn import ConfigLimits, HPNArm
from .allocation import ArmAllocator
from .iterative import IterResult, JacobianSource, parse_method, pinv_metric
from .params import ControlParams, IterativeSettings, load_control_params
from .pbks import PBKS
from .presets import JACOBIANS, PRESETS, Preset, SolverConfig, check_choice, get_preset
from .stages import (LOST, ArmTaskStep, Command, FrictionFeedForward, GateSettings, GlobalIK, IncrementalReference,
                     MeasurementGate, PassThrough, PBKSSynchronizer, PRAController, PRAHandoff, SlipRelease,
                     StateEstimator, StepStatus, Synchronizer, load_gate_settings)
from .stages.pra import BreakawayKick, RateFeedForward

__all__ = ["PRESETS", "Command", "Preset", "SoftArmController", "SolverConfig", "Stages", "StepStatus",
           "build_stages", "get_preset"]


@dataclass
class Stages:
    """The stage objects of one controller, built from a preset."""

    jac: JacobianSource
    estimator: StateEstimator
    global_ik: GlobalIK | None
    sync: Synchronizer
    arm: ArmTaskStep
    pra: PRAController


def _settings(base: IterativeSettings, step_size: float | None) -> IterativeSettings:
    return base if step_size is None else replace(base, step_size=step_size)


def build_stages(preset: Preset, arm: HPNArm, params: ControlParams) -> Stages:
    """The stages ``preset`` names, on the controller model ``arm`` with the settings ``params``."""
    params = params.for_algorithm(preset.algorithm)  # the paper algorithm runs with its own gains
    jac = JacobianSource(arm, preset.jacobian)
    est, ik = preset.estimation, preset.global_ik
    est_base, ik_base = params.iteration_settings(preset.algorithm)
    w = pinv_metric(params.pinv_length_scale(preset.algorithm))  # every pseudoinverse's metric (None: W = I)
    estimator = StateEstimator(arm, jac, _settings(est_base, est.step_size), est.warm_start, w)
    global_ik = None if ik is None else GlobalIK(
        arm, jac, _settings(ik_base, ik.step_size), ik.method, ik.limits, ik.warm_start,
        params.rotation_weight, params.ik_regularization, ik.plan, w if ik.method == "pinv" else None)
    s = preset.sync
    sync: Synchronizer
    if s.variant == "pbks":
        exact_nlp = parse_method(s.exact_solver)[1] if s.exact_solver else None
        pbks = PBKS(arm, params.pbks, s.mode, s.unwrap_phase, preset.jacobian, exact_nlp, w)
        sync = PBKSSynchronizer(arm, pbks)
    else:
        sync = PassThrough(arm) if s.variant == "pass_through" else IncrementalReference(arm)
    a, p = preset.pra, params
    pra = PRAController(
        arm.params.pra, params,
        PRAHandoff(p.pra_handoff, p.pra_handoff_arrival, p.pra_handoff_rate, p.pra_handoff_window, p.period,
                   p.pra_handoff_bending >= 0.5, p.pra_handoff_resume >= 0.5) if a.handoff else None,
        SlipRelease(p.pra_slip_threshold, p.pra_slip_lookahead) if a.slip_release else None,
        FrictionFeedForward(p.pra_friction_ff, p.pra_friction_band) if a.friction_feedforward else None,
        RateFeedForward(p.pra_rate_ff, p.pra_rate_band, p.pra_rate_smoothing, p.period)
        if a.rate_feedforward and p.pra_rate_ff > 0.0 else None,
        BreakawayKick(p.pra_kick, p.pra_kick_min_error, p.pra_slip_threshold, round(p.pra_kick_window))
        if a.breakaway_kick and p.pra_kick > 0.0 else None)
    arm_step = ArmTaskStep(arm, params, jac, preset.arm.allocation, preset.arm.limit_step, preset.arm.rate_limit,
                           preset.arm.rate_feedforward, w, preset.arm.deadband)
    return Stages(jac, estimator, global_ik, sync, arm_step, pra)


class SoftArmController:
    """The System S pose controller.

    Args:
        arm: controller model (default: the packaged HPN model). A torsion-free preset derives its
            own torsion-free variant from it.
        params: shared settings/gains (default: ``models/hpn_control.yaml``).
        preset: a registered name (``"full"``, ``"no_pbks"``, ``"torsion_free"``, ``"incremental"``,
            ...) or a :class:`~.presets.Preset`.
        solvers: solver settings applied onto the preset's stages (``None``: the preset's own).
        algorithm: ``"qpsoft"`` (the preset as given) or ``"paper"`` (every stage in its paper form;
            takes no ``solvers``).
        gate: measurement gate limits (default: ``measurement_gate`` of ``models/hpn_control.yaml``).
        jacobian: ``"analytic"`` or ``"fd"`` in place of the preset's (``None``: the preset's; the paper
            form uses finite differences, the analytic J_c gives the same iterates ~30x faster).
    """

    def __init__(self, arm: HPNArm | None = None, params: ControlParams | None = None,
                 preset: str | Preset = "full", solvers: SolverConfig | None = None,
                 algorithm: str = "qpsoft", gate: GateSettings | None = None, jacobian: str | None = None) -> None:
        chosen = get_preset(preset, algorithm)
        if jacobian is not None:
            check_choice(jacobian, JACOBIANS, "jacobian")
            chosen = replace(chosen, jacobian=jacobian)
        if solvers is not None:
            if algorithm == "paper":
                raise InputError("algorithm='paper' fixes every solver setting; pass solvers=None")
            chosen = solvers.configure(chosen)
        self.preset = chosen
        base = arm if arm is not None else HPNArm.from_yaml()
        self.arm = base.torsion_free() if (base.torsion and not chosen.torsion) else base
        self.params = params if params is not None else load_control_params()
        self.stages = build_stages(chosen, self.arm, self.params)
        self.gate = MeasurementGate(gate if gate is not None else load_gate_settings(), self.arm.params.pra.stroke)
        self.T_goal: np.ndarray | None = None
        self._goal_fresh = False
        self.last: dict[str, Any] = {}

    # ------------------------------------------------------------------ what the stages hold
    @property
    def jac(self) -> JacobianSource:
        """The FK + Jacobian source the stages share."""
        return self.stages.jac

    @property
    def est_settings(self) -> IterativeSettings:
        """State estimation iteration settings."""
        return self.stages.estimator.settings

    @property
    def ik_settings(self) -> IterativeSettings:
        """Global IK iteration settings (the estimation's when the preset has no global IK)."""
        ik = self.stages.global_ik
        return ik.settings if ik is not None else self.params.ik

    @property
    def limits(self) -> ConfigLimits:
        """The bounded IK's limits as built (model limits without global IK)."""
        ik = self.stages.global_ik
        return ik.limits if ik is not None else self.arm.configuration_limits()

    @property
    def q_est(self) -> np.ndarray | None:
        """The last arm estimate q_n^arm (20,) (the warm-start variant starts from it)."""
        return self.stages.estimator.q_est

    @q_est.setter
    def q_est(self, q: np.ndarray | None) -> None:
        self.stages.estimator.q_est = q

    @property
    def P(self) -> np.ndarray:
        """Equivalent arm inputs (12,) [Pa] the controller last commanded."""
        return self.stages.arm.P

    @property
    def allocator(self) -> ArmAllocator:
        """The arm pressure allocator (Eq. 12)."""
        return self.stages.arm.allocator

    @property
    def pbks(self) -> PBKS | None:
        """The Alg. 1 state machine, when the preset synchronises with PBKS."""
        sync = self.stages.sync
        return sync.pbks if isinstance(sync, PBKSSynchronizer) else None

    # ------------------------------------------------------------------ set-up
    def reset(self, arm_pressures: np.ndarray | None = None, pra_pressures: np.ndarray | None = None) -> None:
        """Start from the currently applied pressures (default: arm vented, PRA at its bias)."""
        pra = self.arm.params.pra
        if arm_pressures is None:
            arm_pressures = np.zeros(16)
        P = self.arm.pressures_to_inputs(check_pressures(arm_pressures, N_ARM_CHAMBERS, self.arm.params.p_min,
                                                         self.arm.params.p_max, "arm pressures"))
        p_pra = check_pressures(pra_pressures if pra_pressures is not None else [pra.bias, pra.bias],
                                N_PRA_CHAMBERS, pra.p_min, pra.p_max, "PRA pressures")
        self.stages.arm.reset(P)
        self.stages.pra.reset(p_pra)
        self.stages.estimator.reset()
        self.stages.sync.new_goal()
        self.gate.reset()
        self._goal_fresh = True

    def _reinitialise(self) -> None:
        """Leaving the safe state: fresh PIDs on the held pressures, estimation and PBKS restarted."""
        st = self.stages
        st.arm.reset(st.arm.P)
        st.pra.reset(st.pra.p_pra)
        st.estimator.reset()
        if st.global_ik is not None:
            st.global_ik.new_goal()
        st.sync.new_goal()
        self._goal_fresh = True

    def set_goal(self, T_goal: Any) -> None:
        """A new goal pose (4×4, world frame [m]); restarts PBKS synchronisation."""
        self.T_goal = lie.as_transform(T_goal, "T_goal").copy()
        self._goal_fresh = True
        if self.stages.global_ik is not None:
            self.stages.global_ik.new_goal()
        self.stages.pra.new_goal()
        self.stages.arm.new_goal()
        self.stages.sync.new_goal()

    def move_goal(self, T_goal: Any) -> None:
        """The goal of a time-indexed reference moves on (4×4, world frame [m]): the same motion
        continued, so PBKS, the goal plan and the PID states carry on (:meth:`set_goal` restarts
        them). While the goal moves, the PRA hand-off is suspended: the PRA follows the moving goal
        (with the rate feed-forward) instead of handing each per-cycle increment to the arm, and the
        arm feeds its reference's increment forward."""
        if self.T_goal is None:
            raise InputError("set_goal() must be called before move_goal()")
        self.T_goal = lie.as_transform(T_goal, "T_goal").copy()
        self.stages.pra.follow_moving_goal()
        self.stages.arm.follow_moving_goal()
        self.stages.sync.follow_moving_goal()

    # ------------------------------------------------------------------ stages callable alone
    def _hold(self, status: StepStatus) -> Command:
        P, p_pra = self.stages.arm.P, self.stages.pra.p_pra_cmd
        return Command(self.arm.inputs_to_pressures(P), p_pra.copy(), status)

    def measurement_ok(self, m: Any) -> bool:
        """A frame the gate's static checks pass: valid, numeric, finite, a rigid 4×4 transform, θ_rot
        inside the stroke plus margin (time order and jumps need the gate's history)."""
        return self.gate.screen(m)[1] is not None

    def estimate(self, T_arm: np.ndarray) -> IterResult:
        """IV-B.1: torsion-aware reconstruction of q_n_arm from the measured arm-relative pose."""
        return self.stages.estimator.estimate(T_arm)

    def _ik(self) -> GlobalIK:
        if self.stages.global_ik is None:
            raise InputError(f"preset '{self.preset.name}' has no global IK stage")
        return self.stages.global_ik

    def ik_limits(self, q_n: np.ndarray) -> ConfigLimits:
        """The bounded IK's limits this cycle (see :attr:`GlobalIKSpec.limits`)."""
        return self._ik().limits_at(q_n, self.stages.arm.P)

    def global_ik(self, q_n: np.ndarray, T_goal: np.ndarray, hold_rot: bool = False) -> IterResult:
        """IV-A.1: goal configuration q_g in the actuated subspace (Eq. 9), reinitialised from q_n.

        ``hold_rot`` keeps θ_rot at its measured value (the PRA hand-off)."""
        return self._ik().solve(q_n, T_goal, self.stages.arm.P, hold_rot)

    # ------------------------------------------------------------------ the cycle
    def step(self, m: Any) -> Command:
        """One control cycle from a measurement (``t``, ``T_world_ee``, ``theta_rot``, ``valid``).

        The status says what happened, including the step's wall time against the period."""
        if self.T_goal is None:
            raise InputError("set_goal() must be called before step()")
        start = time.perf_counter()
        cmd = self._cycle(m)
        st = cmd.status
        st.cycle_time_s = time.perf_counter() - start
        st.deadline_overrun = st.cycle_time_s > self.params.period
        return cmd

    def _cycle(self, m: Any) -> Command:
        """The gate's verdict on ``m``, then the held command or the stage pipeline."""
        verdict = self.gate.check(m)
        frame = verdict.frame
        status = StepStatus(t=frame.t if frame is not None else _time_stamp(m), safe_state=verdict.safe_state)
        if frame is None:
            if verdict.reason == LOST:
                status.measurement_lost = True
            else:
                status.measurement_rejected = verdict.reason
            status.fallbacks.append("hold_last_command")
            return self._hold(status)
        if verdict.recovered:
            self._reinitialise()
            status.fallbacks.append("safe_state_recovered")
        st, clock = self.stages, time.perf_counter
        t_est = clock()  # the stage boundaries [s], for StepStatus.timings
        cyc = st.estimator.cycle(frame.T_world_ee, frame.theta_rot, self.T_goal, self._goal_fresh, status,
                                 frame.T_arm)
        t_ik = clock()
        goal = None if st.global_ik is None else st.global_ik.goal(cyc, self.global_ik, st.pra.handoff,
                                                                     st.arm.saturated)
        t_sync = clock() if goal is not None else t_ik
        ref = st.sync.reference(cyc, goal)
        self._goal_fresh = False
        t_arm = clock()
        held = st.pra.handoff is not None and st.pra.handoff.arm_bends  # the PRA held: the arm bends the roll
        theta_d = st.sync.rotor_reference(cyc, st.arm.step(cyc, ref, held))
        t_pra = clock()
        theta_d = st.pra.step(theta_d, cyc.theta_n, status, None if goal is None else goal.theta)
        t_end = clock()
        timings = status.timings
        timings["estimation"] = t_ik - t_est
        if goal is not None:
            timings["global_ik"] = t_sync - t_ik
        timings["sync"], timings["arm"], timings["pra"] = t_arm - t_sync, t_pra - t_arm, t_end - t_pra
        self.last = {"theta_d": theta_d, "e_arm": ref.e, "q_n": cyc.q_n}
        return self._hold(status)


def _time_stamp(m: Any) -> float:
    """The frame's time stamp [s] for the status, NaN when it has none usable."""
    try:
        return float(m.t)
    except (AttributeError, TypeError, ValueError):
        return float("nan")

