"""Objective pieces of the bounded steps: each task says what it wants as ½ xᵀ H x + cᵀ x.

A task is built from the cycle's data (Jacobian, requested step) and knows nothing of solvers;
:func:`~qpsoft.control.limits.build_qp` sums the tasks and stacks the limits into one
:class:`~qpsoft.solvers.QPProblem`. The orientation weight of the pose error lives here only
(:func:`task_weights`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


def task_weights(rotation_weight: float) -> np.ndarray:
    """W = diag(1, 1, 1, w, w, w) of the 6-D pose error (Eq. 5–6): metres against ``rotation_weight``
    [m/rad] times radians."""
    w = float(rotation_weight)
    return np.array([1.0, 1.0, 1.0, w, w, w])


@dataclass(frozen=True)
class LeastSquaresTask:
    """½ ‖W (M x − b)‖² (the ½ of the QP convention; constant dropped).

    Attributes:
        matrix: M (m, n) or, with ``input_map``, the Jacobian J (m, k) of a map J N x.
        target: b (m,).
        weights: diag(W) (m,), or None for W = I.
        input_map: N (k, n) from the decision variable to the Jacobian's coordinates (e.g. J_a times
            a column scaling), so that M = W J N is formed in that order.
    """

    matrix: np.ndarray
    target: np.ndarray
    weights: np.ndarray | None = None
    input_map: np.ndarray | None = None

    def weighted_matrix(self) -> np.ndarray:
        """W M (with ``input_map``: (W J) N)."""
        M = self.matrix if self.weights is None else self.weights[:, None] * self.matrix
        return M if self.input_map is None else M @ self.input_map

    def weighted_target(self) -> np.ndarray:
        return self.target if self.weights is None else self.weights * self.target

    def objective(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(H, c) = ((W M)ᵀ W M, −(W M)ᵀ W b) over n decision variables."""
        WM = self.weighted_matrix()
        if WM.shape[1] != n:
            raise InputError(f"least-squares task has {WM.shape[1]} columns, the problem {n} variables")
        return WM.T @ WM, -WM.T @ self.weighted_target()

    def achieved_fraction(self, x: np.ndarray) -> float:
        """‖W M x‖ / ‖W b‖ capped at 1: how much of the requested step the step x makes (1 for b = 0)."""
        wanted = float(np.linalg.norm(self.weighted_target()))
        return min(float(np.linalg.norm(self.weighted_matrix() @ x)) / max(wanted, 1e-30), 1.0)

    def miss(self, x: np.ndarray) -> float:
        """‖W (M x − b)‖ / ‖W b‖: how far x lands from the requested step, relative (0 for b = 0)."""
        wanted = float(np.linalg.norm(self.weighted_target()))
        off = float(np.linalg.norm(self.weighted_matrix() @ x - self.weighted_target()))
        return off / wanted if wanted > 0.0 else 0.0


def pose_task(jacobian: np.ndarray, step: np.ndarray, rotation_weight: float,
              input_map: np.ndarray | None = None) -> LeastSquaresTask:
    """The weighted pose step ½ ‖W (J N x − ξ)‖² toward a requested 6-D step ξ [m, rad] (Eq. 5–6, 11)."""
    return LeastSquaresTask(jacobian, step, task_weights(rotation_weight), input_map)


@dataclass(frozen=True)
class Regularization:
    """½ μ ‖x‖²: keeps the step unique where the task leaves directions free."""

    weight: float

    def objective(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(μ I, 0) over n decision variables."""
        return self.weight * np.eye(n), np.zeros(n)
