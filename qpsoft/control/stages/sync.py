"""Synchronizers: the arm and PRA references of one cycle, from the goal.

* :class:`PBKSSynchronizer` — progress-based kinematic synchronisation (Alg. 1) of q_g and θ_g;
* :class:`PassThrough` — q_d = q_g and θ_d = θ_g (PBKS disabled);
* :class:`IncrementalReference` — no global IK: the arm regulates the 6-D error to the goal pose
  through J_c including the θ_rot column, and θ_d integrates the θ_rot share of that step (the
  incremental-control baseline of Table II).

Each returns the :class:`~.cycle.ArmReference` of Eq. (11) before the arm step and θ_d after it.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ... import lie
from ...errors import InputError
from ...robots.hpn import HPNArm
from ..pbks import PBKS
from .cycle import ArmReference, Cycle
from .global_ik import Goal


class Synchronizer(Protocol):
    """A synchronizer stage: the arm reference before the arm step, θ_d after it."""

    def new_goal(self) -> None: ...

    def follow_moving_goal(self) -> None: ...

    def reference(self, cyc: Cycle, goal: Goal | None) -> ArmReference: ...

    def rotor_reference(self, cyc: Cycle, d_rot: float) -> float: ...


class PassThrough:
    """q_d = q_g, θ_d = θ_g: the arm tracks the global IK goal directly."""

    def __init__(self, arm: HPNArm) -> None:
        self.arm = arm
        self.theta_d = 0.0

    def __repr__(self) -> str:
        return "PassThrough()"

    def new_goal(self) -> None:
        """Nothing to restart."""

    def follow_moving_goal(self) -> None:
        """The goal moves with a time-indexed reference (:meth:`SoftArmController.move_goal`): nothing
        to change."""

    def targets(self, cyc: Cycle, goal: Goal) -> tuple[np.ndarray, float]:
        """(q_d^arm (20,), θ_d [rad])."""
        return goal.q[1:], goal.theta

    def reference(self, cyc: Cycle, goal: Goal | None) -> ArmReference:
        """e_k of Eq. (11): the measured arm pose to T_d^arm = fk(q_d^arm)."""
        if goal is None:
            raise InputError(f"{self!r} needs the global IK goal q_g; the preset has no global IK")
        q_d_arm, self.theta_d = self.targets(cyc, goal)
        return ArmReference(lie.pose_error_unchecked(cyc.T_n_arm, self.target_pose(q_d_arm)))

    def target_pose(self, q_d_arm: np.ndarray) -> np.ndarray:
        """T_d^arm = fk(q_d^arm) (4×4 [m]) of q_d^arm (20,)."""
        return self.arm.fk_arm(q_d_arm)

    def rotor_reference(self, cyc: Cycle, d_rot: float) -> float:
        """θ_d [rad] of this cycle (the arm step's θ_rot share is not used)."""
        return self.theta_d


class PBKSSynchronizer(PassThrough):
    """Alg. 1: q_d and θ_d advance toward q_g and θ_g with each other's progress.

    Args:
        pbks: the Alg. 1 state machine (mode, phase unwrapping and settings are its own).
    """

    def __init__(self, arm: HPNArm, pbks: PBKS) -> None:
        super().__init__(arm)
        self.pbks = pbks
        self._T_d: np.ndarray | None = None  # T_d^arm of this cycle's PBKS target, when it formed one

    def follow_moving_goal(self) -> None:
        """The goal moves (:meth:`SoftArmController.move_goal`): no rotor-bounded progress until the
        next goal (:meth:`~qpsoft.control.pbks.PBKS.follow_moving_goal`)."""
        self.pbks.follow_moving_goal()

    def __repr__(self) -> str:
        return f"PBKSSynchronizer(mode={self.pbks.mode!r}, unwrap={self.pbks.unwrap})"

    def targets(self, cyc: Cycle, goal: Goal) -> tuple[np.ndarray, float]:
        if cyc.goal_fresh:
            self.pbks.reset(cyc.q_est, cyc.theta_n)
        sync = self.pbks.step(goal.q[1:], goal.theta, cyc.q_est, cyc.theta_n)
        status = cyc.status
        status.pbks_status, status.k_arm, status.k_rot = sync.status, sync.k_arm, sync.k_rot
        self._T_d = sync.T_d_arm
        return sync.q_d_arm, sync.theta_d

    def target_pose(self, q_d_arm: np.ndarray) -> np.ndarray:
        """T_d^arm of q_d^arm (20,): the pose PBKS formed on the way (its compiled target, or q_g's
        phase evaluation), else fk(q_d^arm) (4×4 [m]); a non-finite q_d^arm still meets fk's check."""
        T = self._T_d
        if T is None or not math.isfinite(q_d_arm @ q_d_arm):
            return self.arm.fk_arm(q_d_arm)
        return T


class IncrementalReference:
    """No global IK: e_k is the world-frame error to the goal; θ_d integrates the θ_rot share."""

    def __init__(self, arm: HPNArm) -> None:
        self.arm = arm
        self.theta_ref: float | None = None

    def __repr__(self) -> str:
        return "IncrementalReference()"

    def new_goal(self) -> None:
        """Restart θ_d from the next measured angle."""
        self.theta_ref = None

    def reference(self, cyc: Cycle, goal: Goal | None) -> ArmReference:
        """The 6-D error to the goal (world pose), regulated through J_c incl. the θ_rot column."""
        if self.theta_ref is None or cyc.goal_fresh:
            self.theta_ref = cyc.theta_n
        return ArmReference(lie.pose_error_unchecked(cyc.T_n, cyc.T_goal), through_rotor=True)

    def rotor_reference(self, cyc: Cycle, d_rot: float) -> float:
        """θ_d [rad]: the previous reference plus the task step's θ_rot share, inside the stroke."""
        if self.theta_ref is None:
            raise InputError("rotor_reference() before reference() in this cycle")
        ref = self.theta_ref + d_rot
        self.theta_ref = float(np.clip(ref, *self.arm.params.pra.stroke))
        cyc.status.theta_d_clipped = self.theta_ref != ref
        return self.theta_ref
