"""Constraint pieces of the bounded steps, and :func:`build_qp`, which makes one QP of tasks and limits.

Each limit is built from the cycle's state and gives a :class:`Constraint` (rows G x ≤ h, rows
A x = b, bounds lb ≤ x ≤ ub) in the step's decision variable. Every limit that bounds a step keeps
x = 0 feasible: a state already outside a limit may only move back toward it, so the step QP is
never infeasible because of where the last cycle ended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol, Sequence

import numpy as np

from ..errors import InputError
from ..robots.hpn import ConfigLimits
from ..solvers import QPProblem


@dataclass(frozen=True)
class Constraint:
    """Rows and bounds of one limit in the decision variable (any part may be absent)."""

    G: np.ndarray | None = None
    h: np.ndarray | None = None
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None


class Objective(Protocol):
    def objective(self, n: int) -> tuple[np.ndarray, np.ndarray]: ...


class Limit(Protocol):
    def constraint(self, n: int) -> Constraint: ...


def normalized_rows(limits: ConfigLimits) -> ConfigLimits:
    """The same limits with every row of G q ≤ h scaled to unit norm.

    The polytope rows mapped through J_a carry 1/slope coefficients (up to ~1e8 against ~1 for the
    bending rows); unscaled, an active-set solver misreads the degenerate vertex of the vented
    state (every "needs common pressure" row active) as infeasible.
    """
    if not limits.G.size:
        return limits
    n = np.linalg.norm(limits.G, axis=1)
    n[n == 0] = 1.0
    return replace(limits, G=limits.G / n[:, None], h=limits.h / n)


@dataclass(frozen=True)
class ConfigurationLimit:
    """Configuration limits (bounds and polytope rows of :class:`ConfigLimits`) on a step Δq from q;
    coordinates outside the ``free`` mask stay fixed."""

    limits: ConfigLimits
    q: np.ndarray  # (n_q,) current configuration
    free: np.ndarray  # (n_q,) 1 where the step may move

    def constraint(self, n: int) -> Constraint:
        lim, q = self.limits, self.q
        lb = np.where(self.free > 0, lim.lb - q, 0.0)
        ub = np.where(self.free > 0, lim.ub - q, 0.0)
        lb = np.minimum(lb, 0.0)
        ub = np.maximum(ub, 0.0)
        return Constraint(lim.G, np.maximum(lim.h - lim.G @ q, 0.0), lb=lb, ub=ub)


@dataclass(frozen=True)
class PressurePolytope:
    """G (P + ΔP) ≤ h, the chamber-pressure polytope of the equivalent inputs [Pa], on the scaled
    step x = ΔP / s (s: the column scale)."""

    G: np.ndarray
    h: np.ndarray
    P: np.ndarray  # (12,) current inputs [Pa]
    column_scale: np.ndarray  # (12,) [Pa]

    def constraint(self, n: int) -> Constraint:
        return Constraint(self.G * self.column_scale, np.maximum(self.h - self.G @ self.P, 0.0))


@dataclass(frozen=True)
class RateLimit:
    """|ΔP| ≤ rate · period per input, on the scaled step x = ΔP / s."""

    max_step: float  # [Pa] per cycle
    column_scale: np.ndarray  # (n,) [Pa]

    def constraint(self, n: int) -> Constraint:
        bound = self.max_step / self.column_scale
        return Constraint(lb=-bound, ub=bound)


def _unit_block(block: np.ndarray, unit: int, n: int) -> np.ndarray:
    """Rows acting on the (lateral, vertical) force pair of one tilt unit among n / 2."""
    G = np.zeros((block.shape[0], n))
    G[:, 2 * unit:2 * unit + 2] = block
    return G


@dataclass(frozen=True)
class ThrustPolygon:
    """Each unit's force (f_lat, f_ver) inside an inscribed polygon of ‖F_k‖ ≤ T_max [N]."""

    normals: np.ndarray  # (sides, 2) in (lat, vert)
    offsets: np.ndarray  # (sides,) [N]

    def constraint(self, n: int) -> Constraint:
        units = n // 2
        G = np.vstack([_unit_block(self.normals, k, n) for k in range(units)])
        return Constraint(G, np.concatenate([self.offsets] * units))


@dataclass(frozen=True)
class TiltRateSector:
    """Each unit's force inside the tilt sector it reaches from ``tilt_prev`` at the tilt rate limit:
    two half-planes through 0, T sin(α − lo) ≥ 0 and T sin(hi − α) ≥ 0 (convex for a span < 90°)."""

    tilt_prev: np.ndarray  # (units,) [rad]
    span: float  # [rad] tilt rate limit × period

    def __post_init__(self) -> None:
        if not 0.0 < self.span < 0.5 * math.pi:
            raise InputError(f"tilt sector span must be in (0, pi/2) rad, got {self.span}")

    def constraint(self, n: int) -> Constraint:
        blocks = []
        for k, tilt in enumerate(self.tilt_prev):
            lo, hi = tilt - self.span, tilt + self.span
            rows = np.array([[-math.cos(lo), math.sin(lo)], [math.cos(hi), -math.sin(hi)]])
            blocks.append(_unit_block(rows, k, n))
        return Constraint(np.vstack(blocks), np.zeros(2 * self.tilt_prev.size))


@dataclass(frozen=True)
class WrenchEquality:
    """A f = w: the unit forces realise the requested body wrench exactly [N, N m]."""

    A: np.ndarray  # (6, n) allocation matrix
    wrench: np.ndarray  # (6,)

    def constraint(self, n: int) -> Constraint:
        return Constraint(A=self.A, b=self.wrench)


def _stacked(M: np.ndarray | None, r: np.ndarray | None, M2: np.ndarray | None,
             r2: np.ndarray | None) -> tuple[np.ndarray | None, np.ndarray | None]:
    if M2 is None:
        return M, r
    if M is None:
        return M2, r2
    return np.vstack([M, M2]), np.concatenate([r, r2])


def _intersected(a: np.ndarray | None, b: np.ndarray | None, pick: np.ufunc) -> np.ndarray | None:
    if b is None:
        return a
    return b if a is None else pick(a, b)


def build_qp(n: int, tasks: Sequence[Objective], limits: Sequence[Limit] = ()) -> QPProblem:
    """One QP over n decision variables: the tasks' objectives summed, the limits' rows stacked in
    order and their bounds intersected. Inputs are the controller's own arrays, so the problem is
    not validated again (an inner loop builds one per iteration)."""
    if not tasks:
        raise InputError("build_qp needs at least one task")
    H, c = tasks[0].objective(n)
    for task in tasks[1:]:
        Ht, ct = task.objective(n)
        H, c = H + Ht, c + ct
    G = h = A = b = lb = ub = None
    for limit in limits:
        con = limit.constraint(n)
        G, h = _stacked(G, h, con.G, con.h)
        A, b = _stacked(A, b, con.A, con.b)
        lb, ub = _intersected(lb, con.lb, np.maximum), _intersected(ub, con.ub, np.minimum)
    return QPProblem.unchecked(H, c, G, h, A, b, lb, ub)
