"""State estimation (Sec. IV-B.1): q_n^arm reconstructed from the measured arm-relative pose.

The paper starts every cycle from the vertical q0 (``warm_start=False``); the warm-start variant
starts from the previous estimate and falls back to the cold start when it fails to converge.
"""

from __future__ import annotations

import numpy as np

from ... import lie
from ...robots.hpn import HPNArm
from ..iterative import IterResult, JacobianSource, StepProblem, solve_small_steps
from ..params import IterativeSettings
from .cycle import Cycle, StepStatus


class StateEstimator:
    """Small-step pseudoinverse reconstruction of q_n^arm with the torsion-aware J_c^arm.

    Args:
        arm: controller model.
        jac: FK + Jacobian source shared by the stages.
        settings: iteration settings (α, thresholds [m, rad], iteration cap).
        warm_start: start from the previous estimate instead of q0 (beyond the paper).
        weight: the pseudoinverse metric's diagonal (21,) (:func:`~..iterative.pinv_metric`; ``None``: W = I).
    """

    def __init__(self, arm: HPNArm, jac: JacobianSource, settings: IterativeSettings,
                 warm_start: bool, weight: np.ndarray | None = None) -> None:
        self.arm = arm
        self.jac = jac
        self.settings = settings
        self.warm_start = warm_start
        self.free = arm.active_mask.copy()
        self.free[0] = 0.0  # θ_rot is measured, not estimated
        self.q_est: np.ndarray | None = None  # (20,) last estimate
        self.problem = StepProblem(self.free, weight=weight)  # the pinv small-step problem, built once

    def __repr__(self) -> str:
        return f"StateEstimator(warm_start={self.warm_start}, step_size={self.settings.step_size})"

    def reset(self) -> None:
        """Forget the previous estimate (a fresh trial)."""
        self.q_est = None

    def estimate(self, T_arm: np.ndarray) -> IterResult:
        """q (21,, θ_rot = 0) whose arm-frame pose matches ``T_arm`` (4×4 [m])."""
        warm = self.warm_start and self.q_est is not None
        q_init = np.concatenate([[0.0], self.q_est]) if warm else self.arm.q0.copy()
        res = solve_small_steps(self.jac, q_init, T_arm, self.problem, self.settings)
        if warm and not res.converged:  # a warm start that failed falls back to the paper's cold start
            res = solve_small_steps(self.jac, self.arm.q0.copy(), T_arm, self.problem, self.settings)
        return res

    def cycle(self, T_n: np.ndarray, theta_n: float, T_goal: np.ndarray, goal_fresh: bool,
              status: StepStatus, T_n_arm: np.ndarray | None = None) -> Cycle:
        """The cycle's measured state from a checked measurement (world pose [m], PRA angle [rad]);
        ``T_n_arm``: the pose in S0 when the gate has already formed it."""
        if T_n_arm is None:
            T_n_arm = lie.transform(lie.rot_z(theta_n).T) @ T_n  # S0 frame after PRA rotation (Fig. 4b)
        est = self.estimate(T_n_arm)
        self.q_est = est.q[1:].copy()
        q_n = est.q.copy()  # [θ_n^rot, q_n^arm]: the estimate's θ_rot (held at 0) replaced by the measured one
        q_n[0] = theta_n
        status.estimation_iters, status.estimation_converged = est.iterations, est.converged
        # the solve's final ξ is the residual of q_est against the measured arm-frame pose
        status.estimation_residual_mm, status.estimation_residual_deg = est.error_mm_deg
        if not est.converged:
            status.fallbacks.append("estimation_best_effort")
        return Cycle(status, T_goal, goal_fresh, T_n, theta_n, T_n_arm, self.q_est, q_n)
