"""The arm task step (Sec. IV-B.2): Eq. (11) incremental PID in task space, Eq. (12) allocation."""

from __future__ import annotations

import math

import numpy as np

from ... import lie
from ...errors import InputError
from ...robots.hpn import HPNArm
from ..allocation import ArmAllocator, IncrementalPID
from ..iterative import JacobianSource, damped_pinv_step, parse_method
from ..params import ControlParams
from .cycle import ArmReference, Cycle


def limit_task_step(v: np.ndarray, max_pos: float, max_rot: float) -> tuple[np.ndarray, bool]:
    """v (6,) scaled so ‖v_pos‖ ≤ max_pos [m] and ‖v_rot‖ ≤ max_rot [rad]; True when it was scaled."""
    p, r = v[:3], v[3:]
    np_, nr = math.sqrt(p.dot(p)), math.sqrt(r.dot(r))  # np.linalg.norm's sqrt(x·x), same bits
    s = min(1.0, max_pos / np_ if np_ > 0 else 1.0, max_rot / nr if nr > 0 else 1.0)
    cut = s < 1.0
    return (v * s if cut else v), cut  # v · 1 is v, bit for bit


def deadband(e: np.ndarray, band_pos: float, band_rot: float) -> np.ndarray:
    """The task error e (6,) less a dead-band: each part shrunk along itself by its band (position
    [m], rotation [rad]), zero inside it. The shrink is continuous, so the PID sees no step at the
    band's edge; inside the band the incremental PID's output decays to zero (the arm holds)."""
    p, r = e[:3], e[3:]
    np_, nr = math.sqrt(p.dot(p)), math.sqrt(r.dot(r))
    sp = max(0.0, 1.0 - band_pos / np_) if np_ > 0 else 0.0
    sr = max(0.0, 1.0 - band_rot / nr) if nr > 0 else 0.0
    return e * np.array((sp, sp, sp, sr, sr, sr))  # [p sp; r sr], each entry scaled as its part is


def reference_pose(T_n_arm: np.ndarray, e: np.ndarray) -> np.ndarray:
    """T_d = T_n Exp(e) (4×4 [m]): the pose the task error e (6,) of Eq. (5)–(6) points at from T_n^arm."""
    R, p = T_n_arm[:3, :3], T_n_arm[:3, 3]
    T_d = np.eye(4)
    T_d[:3, :3], T_d[:3, 3] = R @ lie.exp_so3_unchecked(e[3:]), p + R @ e[:3]
    return T_d


class ArmTaskStep:
    """Δq^arm = (J_c^arm)⁺ PID(e_k) (Eq. 11), then ΔP^arm from Δq^arm (Eq. 12).

    Args:
        arm: controller model.
        params: gains (Eq. 11), period, the per-cycle task step limit and the pinv damping.
        jac: FK + Jacobian source shared by the stages.
        allocation: ``"pinv"`` (Eq. 12 as published) or ``"qp:<solver>"`` (bounded, task space).
        limit_step: cap the task step per cycle (``params.arm_max_step_*``), beyond the paper.
        rate_limit: scale a pseudoinverse ΔP to the valves' per-cycle slew (False: the paper's).
        rate_feedforward: feed a moving reference's increment forward (``params.arm_rate_ff``), beyond
            the paper.
        weight: the Eq. (11) pseudoinverse's metric diagonal (21,) (:func:`~..iterative.pinv_metric`;
            ``None``: W = I). Eq. (12) needs none: each column of J_a drives either the two lengths
            d1, d2 of one segment (P_z) or one bending angle (P_x, P_y), so a W with one scale on all
            lengths leaves its least-squares ΔP unchanged.
        deadband: toward a fixed goal the PID acts on the task error less ``params.arm_deadband_*``
            (:func:`deadband`), beyond the paper: an error inside the sensor noise and the TPU's
            hysteresis play is not chased (a correction there can release the play in a jump of a
            few mm, and the loop hunts). A goal that moves (``follow_moving_goal``) is tracked
            without it: it never settles, and a band would only add lag.
    """

    def __init__(self, arm: HPNArm, params: ControlParams, jac: JacobianSource, allocation: str,
                 limit_step: bool, rate_limit: bool = True, rate_feedforward: bool = False,
                 weight: np.ndarray | None = None, deadband: bool = False) -> None:
        if parse_method(allocation)[0] == "nlp":  # also checks that the solver is installed
            raise InputError(f"allocation must be 'pinv' or 'qp:<solver>', got '{allocation}'")
        self.arm, self.jac = arm, jac
        self.params = params
        self.damping = params.estimation.damping
        self.limit_step = limit_step
        self.weight, self.weight_arm = weight, (None if weight is None else weight[1:])
        self.allocator = ArmAllocator(arm, params.period, allocation, rotation_weight=params.rotation_weight,
                                      rate_limit=rate_limit)
        self.pid = IncrementalPID(params.arm_kp, params.arm_ki, params.arm_kd)
        self.P = np.zeros(12)  # equivalent inputs applied [Pa]
        self.saturated = False  # the last allocation had to cut its step
        self.rate_ff = params.arm_rate_ff if rate_feedforward else 0.0  # [-] (0: off)
        self.band = (params.arm_deadband_pos, params.arm_deadband_rot) if deadband else (0.0, 0.0)  # [m], [rad]
        self.moving_goal = False  # the goal moves with a time-indexed reference (move_goal)
        self.T_d_prev: tuple[np.ndarray, np.ndarray] | None = None  # last cycle's (T_n^arm, e): its T_d^arm

    def __repr__(self) -> str:
        return f"ArmTaskStep(allocation={self.allocator.method!r}, limit_step={self.limit_step})"

    def reset(self, P: np.ndarray) -> None:
        """Start from the applied inputs P (12,) [Pa] with a fresh PID."""
        self.P = P
        self.pid.reset()
        self.saturated = False
        self.new_goal()

    def new_goal(self) -> None:
        """A new (fixed) goal: no reference feed-forward."""
        self.moving_goal, self.T_d_prev = False, None

    def follow_moving_goal(self) -> None:
        """The goal moves on (time-indexed reference): feed the reference's increment forward."""
        self.moving_goal = True

    def _feedforward(self, cyc: Cycle, e: np.ndarray) -> np.ndarray:
        """ξ_ff (6,): ``rate_ff`` times the arm reference's motion since the last cycle, in the frame of
        e (T_d = T_n Exp(e), Eq. 5–6), so a reference that moves at a steady rate is followed without
        the PI loop's ramp lag; zero unless the goal moves. The last cycle's reference is kept as
        (T_n^arm, e) and its pose T_d formed only when a moving goal needs it."""
        prev, self.T_d_prev = self.T_d_prev, (cyc.T_n_arm.copy(), e.copy())
        if not (self.moving_goal and self.rate_ff > 0.0 and prev is not None):
            return np.zeros(6)
        return self.rate_ff * (e - lie.pose_error_unchecked(cyc.T_n_arm, reference_pose(*prev)))

    def step(self, cyc: Cycle, ref: ArmReference, actuated_only: bool = False) -> float:
        """Update P from the reference; returns the θ_rot share of the step [rad] (0 unless through_rotor).

        ``actuated_only``: Eq. (11) through the actuated columns only (the torsion columns zeroed, as
        global IK's J̃_c of Eq. 9), for a PRA hand-off: its held IK planned the roll through bending,
        which the torsion-aware J_c⁺ would instead give the unactuated torsion (no pressure, Eq. 12)."""
        status = cyc.status
        banded = (self.band[0] > 0.0 or self.band[1] > 0.0) and not self.moving_goal  # a moving goal never settles
        e_pid = deadband(ref.e, *self.band) if banded else ref.e
        v = self.pid(e_pid) + (self._feedforward(cyc, ref.e) if not ref.through_rotor else 0.0)
        if self.limit_step:
            v, status.task_step_limited = limit_task_step(v, self.params.arm_max_step_pos,
                                                          self.params.arm_max_step_rot)
        J = self.jac.jacobian(cyc.q_n)
        if ref.through_rotor:
            dq = damped_pinv_step(J, v, self.damping, self.weight)  # through J_c incl. the θ_rot column
            dq_arm, J_arm = dq[1:], J[:, 1:]
            d_rot = float(dq[0])
        else:
            J_arm = J[:, 1:] * self.allocator.actuated if actuated_only else J[:, 1:]
            dq_arm = damped_pinv_step(J_arm, v, self.damping, self.weight_arm)  # Eq. (11)
            d_rot = 0.0
        alloc = self.allocator.allocate(self.P, dq_arm, J_arm)  # Eq. (12)
        self.P = alloc.P
        status.arm_clipped, status.arm_scale = alloc.clipped, alloc.scale
        self.saturated = alloc.clipped
        if alloc.fallback:
            status.fallbacks.append("allocation_qp_failed_pinv_used")
        return d_rot
