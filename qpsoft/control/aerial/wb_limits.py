"""Limits and tasks of the whole-body QP of System A (:mod:`.whole_body`), each building its rows
over the stacked decision variable z = [a_B (3), ω̇_B (3), q̈_D (3), f (12)] with array operations only.

Units: a_B [m/s²] (F_W), ω̇_B [rad/s²] (F_B), q̈_D [rad/s²], f the (lateral, vertical) force of each
tilt unit [N].
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..limits import Constraint

N_BASE, N_ARM, N_FORCES = 6, 3, 12
N_Z = N_BASE + N_ARM + N_FORCES
BASE, ARM, FORCES = slice(0, 6), slice(6, 9), slice(9, 21)


def embed(block: np.ndarray, part: slice) -> np.ndarray:
    """Rows ``block`` acting on one part of z, zero elsewhere."""
    M = np.zeros((block.shape[0], N_Z))
    M[:, part] = block
    return M


@dataclass(frozen=True)
class ServoAccelerationBounds:
    """Box on q̈_D [rad/s²] keeping the commanded servo motion (q, q̇) within the servo speed ``speed_max``
    [rad/s] after one period ``dt`` [s], inside the range [q_min, q_max] [rad] after a braking horizon
    ``horizon`` [s] (q + q̇ T + ½ q̈ T²), and under ``accel_max`` [rad/s²]. Where the rows conflict (a
    state already past a bound) the box closes on its upper end, the nearest feasible point."""

    q: np.ndarray
    qd: np.ndarray
    q_min: float
    q_max: float
    speed_max: float
    accel_max: float
    horizon: float
    dt: float

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds on q̈_D [rad/s²], each the tightest of the three rows (plain floats,
        the element-wise arithmetic of the array form)."""
        T, dt, v, a = self.horizon, self.dt, self.speed_max, self.accel_max
        T2 = T ** 2
        lo, hi = [], []
        for q, qd in zip(self.q.tolist(), self.qd.tolist()):
            u = min((v - qd) / dt, 2.0 * (self.q_max - q - qd * T) / T2, a)
            lo.append(min(max((-v - qd) / dt, 2.0 * (self.q_min - q - qd * T) / T2, -a), u))
            hi.append(u)
        return np.array(lo), np.array(hi)

    def constraint(self, n: int) -> Constraint:
        lo, hi = self.bounds()
        lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
        lb[ARM], ub[ARM] = lo, hi
        return Constraint(lb=lb, ub=ub)


@dataclass(frozen=True)
class WorkspaceBox:
    """The delta's EE point (F_D) after the braking horizon T [s] inside the box ``centre`` ± ``half_width``
    [m], linearised: p + J (q̇ T + ½ q̈ T²) within the box (the largest box about the nominal point
    that lies inside the reachable workspace)."""

    p: np.ndarray
    jacobian: np.ndarray
    qd: np.ndarray
    centre: np.ndarray
    half_width: float
    horizon: float

    def constraint(self, n: int) -> Constraint:
        block, h = self.rows()
        return Constraint(embed(block, ARM), h)

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows' q̈_D block (6, 3) and right-hand side (6,) [m]: ±½T² J q̈ ≤ ±(centre − drift) + half width."""
        T = self.horizon
        drift = self.p + np.dot(self.jacobian, self.qd) * T
        JT = 0.5 * T ** 2 * self.jacobian
        h = np.concatenate([self.centre + self.half_width - drift, drift - (self.centre - self.half_width)])
        return np.concatenate((JT, -JT)), h  # numpy.vstack of the two (6, 3) blocks


@dataclass(frozen=True)
class EmbeddedRows:
    """Constant inequality rows G_f f ≤ h_f on the unit forces (the thrust polygon, built once)."""

    G: np.ndarray
    h: np.ndarray

    def constraint(self, n: int) -> Constraint:
        return Constraint(self.G, self.h)


def tilt_sector_rows(tilt_prev: np.ndarray, span: float) -> tuple[np.ndarray, np.ndarray]:
    """Each unit's force inside the sector it reaches from ``tilt_prev`` [rad] within ``span`` [rad]:
    T sin(α − lo) ≥ 0 and T sin(hi − α) ≥ 0 as rows on z (the same half-planes as
    :class:`~qpsoft.control.limits.TiltRateSector`, vectorised)."""
    lo, hi = tilt_prev - span, tilt_prev + span
    G = np.zeros((12, N_Z))
    units = np.arange(6)
    col = FORCES.start + 2 * units
    G[2 * units, col], G[2 * units, col + 1] = -np.cos(lo), np.sin(lo)
    G[2 * units + 1, col], G[2 * units + 1, col + 1] = np.cos(hi), -np.sin(hi)
    return G, np.zeros(12)


@dataclass(frozen=True)
class FixedRowsTask:
    """½‖W (M z − b)‖² of a task whose rows W M are constant (the base, posture and regularisation
    tasks): W M and its Gram matrix formed once, the target b set each cycle. Its objective is
    :meth:`~qpsoft.control.tasks.LeastSquaresTask.objective`'s, (H, c) = ((W M)ᵀ W M, −(W M)ᵀ W b).

    Attributes:
        weighted: W M (m, N_Z); gram: (W M)ᵀ W M; weights: diag W (m,); target: b (m,).
    """

    weighted: np.ndarray
    gram: np.ndarray
    weights: np.ndarray
    target: np.ndarray

    @classmethod
    def of(cls, matrix: np.ndarray, weights: np.ndarray, target: np.ndarray | None = None) -> FixedRowsTask:
        """The task of rows ``matrix`` and weights ``weights`` (target zero unless given)."""
        WM = weights[:, None] * matrix
        return cls(WM, WM.T @ WM, weights, np.zeros(matrix.shape[0]) if target is None else target)

    def at(self, target: np.ndarray) -> FixedRowsTask:
        """The same rows with target ``target``."""
        return FixedRowsTask(self.weighted, self.gram, self.weights, target)

    def objective(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        return self.gram, self.linear(self.target)

    def linear(self, target: np.ndarray) -> np.ndarray:
        """The objective's linear term −(W M)ᵀ W b for the target b = ``target``."""
        return np.dot(self._neg_weighted_T, self.weights * target)

    @cached_property
    def _neg_weighted_T(self) -> np.ndarray:
        """−(W M)ᵀ, formed once (the layout ``-weighted.T`` has, so the same BLAS product)."""
        return -self.weighted.T


@dataclass(frozen=True)
class BaseDynamicsEquality:
    """Eq. (10) with the arm's coupling wrench linear in the accelerations (Eq. 9):
    A f = M_B [R_Bᵀ a_B; ω̇_B] + h_B − (D z + δ₀), stacked as E z = e."""

    E: np.ndarray
    e: np.ndarray

    def constraint(self, n: int) -> Constraint:
        return Constraint(A=self.E, b=self.e)
