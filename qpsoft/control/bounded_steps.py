"""The bounded (``qp:daqp``) small-step iteration without per-iteration problem assembly.

Each iteration of :func:`~qpsoft.control.iterative.solve_small_steps` with a bounded step solves

    min ½‖W(J̃ Δq − α ξ)‖² + ½ μ ‖Δq‖²   s.t. lb ≤ q + Δq ≤ ub, G (q + Δq) ≤ h, fixed coordinates at 0

(Eq. 5–7, 9). The generic path builds a :class:`~qpsoft.solvers.QPProblem` from task and limit
objects and solves it through the checked QP layer every iteration. Here the QP's matrices are
formed with the same numpy expressions as :meth:`~qpsoft.control.tasks.LeastSquaresTask.objective`,
the bounds into buffers allocated once per solve, and DAQP is called directly on the same rows: the
steps are the generic path's bit for bit (a closed loop amplifies any rounding difference). The answer is judged as the QP layer judges it: a DAQP exit flag below 1, a
non-finite step or a constraint violation above ``FEAS_TOL`` fails the step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import daqp
import numpy as np

from .. import lie
from ..robots.hpn import NQ, ConfigLimits
from . import compiled_steps
from .tasks import task_weights

FEAS_TOL = 1e-6  # the QP layer's default feasibility tolerance (relative to max(1, max |Δq|))
INF = 1e30  # DAQP's stand-in for an absent bound


@dataclass
class BoundedOutcome:
    """Raw outcome of the bounded iteration (wrapped into an ``IterResult`` by the caller)."""

    q: np.ndarray
    residual: np.ndarray
    iterations: int
    status: str


class DaqpStep:
    """One bounded step QP per iteration over fixed limits, its buffers allocated once per solve.

    The QP is the generic path's, row for row (bounds first, then G Δq ≤ h − G q), so DAQP meets
    the same problem and takes the same active-set path.

    Args:
        limits: configuration limits with unit-norm polytope rows (``normalized_rows``).
        free: (21,) 0/1 mask of the coordinates a step may move.
        rotation_weight: [m/rad] orientation weight W of the pose task.
        regularization: μ of ½ μ ‖Δq‖².
    """

    def __init__(self, limits: ConfigLimits, free: np.ndarray, rotation_weight: float,
                 regularization: float) -> None:
        self.lim = limits
        self.free = free > 0
        self.W = task_weights(rotation_weight)
        self.reg_I = regularization * np.eye(NQ)
        self.G = np.ascontiguousarray(limits.G) if limits.G.size else np.zeros((0, NQ))
        m = self.G.shape[0]
        self.bu = np.empty(NQ + m)
        self.bl = np.full(NQ + m, -INF)
        self.sense = np.zeros(NQ + m, dtype=np.int32)

    def solve(self, Jm: np.ndarray, target: np.ndarray, q: np.ndarray) -> np.ndarray | None:
        """Δq for the masked Jacobian ``Jm`` (6, 21) and requested step ``target`` (6,) at q; None on failure."""
        WM = self.W[:, None] * Jm  # H and c as LeastSquaresTask.objective + Regularization form them
        H = WM.T @ WM + self.reg_I
        c = -WM.T @ (self.W * target)
        lb = np.minimum(np.where(self.free, self.lim.lb - q, 0.0), 0.0)
        ub = np.maximum(np.where(self.free, self.lim.ub - q, 0.0), 0.0)
        h = np.maximum(self.lim.h - self.G @ q, 0.0)
        self.bl[:NQ] = np.where(np.isinf(lb), -INF, lb)
        self.bu[:NQ] = np.where(np.isinf(ub), INF, ub)
        self.bu[NQ:] = np.where(np.isinf(h), INF, h)
        x, _, flag, _ = daqp.solve(H, c, self.G, self.bu, self.bl, self.sense)
        x = np.asarray(x, dtype=float)
        if flag < 1 or not np.all(np.isfinite(x)):
            return None
        viol = max(float(np.max(self.G @ x - h, initial=0.0)), float(np.max(lb - x, initial=0.0)),
                   float(np.max(x - ub, initial=0.0)))
        if viol > FEAS_TOL * max(1.0, float(np.max(np.abs(x), initial=0.0))):
            return None
        return x


def iterate_bounded(evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], q_init: np.ndarray,
                    T_target: np.ndarray, step: DaqpStep, alpha: float, max_iters: int,
                    converged: Callable[[np.ndarray], bool], max_joint_step: float) -> BoundedOutcome:
    """The bounded small-step loop (same stops and counts as the generic loop) with :class:`DaqpStep`;
    ``evaluate(q)`` gives FK (4×4) and J_c (6, 21)."""
    mask = step.free.astype(float)
    q = np.array(q_init, dtype=float)
    e = np.zeros(6)
    it = 0
    for it in range(1, max_iters + 1):
        T, J = evaluate(q)
        e = lie.pose_error_unchecked(T, T_target)  # Eq. (5)–(6)
        if converged(e):
            return BoundedOutcome(q, e, it - 1, "converged")
        dq = step.solve(J * mask, alpha * e, q)
        if dq is None:
            return BoundedOutcome(q, e, it, "qp_failed")
        big = float(np.max(np.abs(dq)))
        if big > max_joint_step:
            dq *= max_joint_step / big
        if float(np.max(np.abs(dq))) < compiled_steps.STALL_STEP:
            return BoundedOutcome(q, e, it, "stalled")
        q = q + dq
    T, _ = evaluate(q)
    e = lie.pose_error_unchecked(T, T_target)
    return BoundedOutcome(q, e, it, "converged" if converged(e) else "max_iters")
