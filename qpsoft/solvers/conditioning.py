"""What the iterative QP solvers (OSQP's ADMM, ProxQP's augmented Lagrangian) need to return the
answer an active-set solver (DAQP) returns: a well-scaled problem and an exact final step.

:func:`condition` removes the variables that bounds fix (``lb = ub``: the coordinates a mask holds),
scales every constraint row to unit norm and the objective to a unit-size Hessian diagonal. None of
this moves the minimiser; it brings every residual the solvers test against their tolerances to O(1).
:func:`polish` then solves the KKT system of the constraints active at the solver's answer, which
turns an answer good to the solver's tolerance into the exact vertex, if that active set is right.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # qp imports this module
    from .qp import QPProblem

ACTIVE_TOL = 1e-6  # a scaled row this close to its bound starts in the polish's working set
KKT_TOL = 1e-9  # residual of the working set's KKT system (scaled) that counts as solved
POLISH_FEAS_TOL = 1e-10  # scaled rows: violation (and negative multiplier) the polish accepts


@dataclass(frozen=True)
class Conditioned:
    """A scaled, reduced problem and the way back to the original variables."""

    problem: QPProblem
    free: np.ndarray  # (n,) bool: the original variables the reduced problem keeps
    x_fixed: np.ndarray  # (n,) the fixed variables' values (zero where free)

    def expand(self, y: np.ndarray) -> np.ndarray:
        """Original variables from the reduced problem's solution ``y``."""
        x = self.x_fixed.copy()
        x[self.free] = y
        return x


def _unit_rows(M: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(M, axis=1)
    norm[norm == 0.0] = 1.0
    return M / norm[:, None], r / norm


def condition(problem: QPProblem) -> Conditioned:
    """The same minimiser, posed over the free variables with unit rows and a unit-size objective."""
    n = problem.n
    fixed = np.zeros(n, dtype=bool)
    if problem.lb is not None and problem.ub is not None:
        fixed = problem.lb == problem.ub
    free = ~fixed
    x0 = np.zeros(n)
    x0[fixed] = problem.lb[fixed] if fixed.any() else 0.0
    P = problem.P[np.ix_(free, free)]
    q = problem.q[free] + problem.P[np.ix_(free, fixed)] @ x0[fixed]
    scale = 1.0 / max(float(np.max(np.abs(np.diag(P)), initial=0.0)), 1e-300)
    G = h = A = b = None
    if problem.G is not None:
        G, h = _unit_rows(problem.G[:, free], problem.h - problem.G[:, fixed] @ x0[fixed])
    if problem.A is not None:
        A, b = _unit_rows(problem.A[:, free], problem.b - problem.A[:, fixed] @ x0[fixed])
    lb = problem.lb[free] if problem.lb is not None else None
    ub = problem.ub[free] if problem.ub is not None else None
    return Conditioned(type(problem).unchecked(P * scale, q * scale, G, h, A, b, lb, ub), free, x0)


def _inequalities(problem: QPProblem) -> tuple[np.ndarray, np.ndarray]:
    """Every inequality as a row of C x ≤ d: G x ≤ h, then −x ≤ −lb and x ≤ ub (finite bounds)."""
    n = problem.n
    rows, rhs = [np.zeros((0, n))], [np.zeros(0)]
    if problem.G is not None:
        rows.append(problem.G)
        rhs.append(problem.h)
    eye = np.eye(n)
    for bound, sign in ((problem.lb, -1.0), (problem.ub, 1.0)):
        if bound is not None:
            fin = np.isfinite(bound)
            rows.append(sign * eye[fin])
            rhs.append(sign * bound[fin])
    return np.vstack(rows), np.concatenate(rhs)


def _kkt(problem: QPProblem, C: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Minimiser and multipliers of the objective subject to C x = d, by least squares (a degenerate
    vertex has dependent rows), and the residual of that linear system."""
    n, m = problem.n, C.shape[0]
    K = np.block([[problem.P, C.T], [C, np.zeros((m, m))]])
    rhs = np.concatenate([-problem.q, d])
    sol, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    return sol[:n], sol[n:], float(np.max(np.abs(K @ sol - rhs), initial=0.0))


def polish(problem: QPProblem, x: np.ndarray) -> np.ndarray:
    """The exact minimiser, by an active-set correction started from the rows active at ``x``.

    Each step solves the KKT system on the working set, then adds the most violated inequality or
    drops the one with the most negative multiplier. It ends when neither exists and the system was
    solved exactly: then the KKT conditions hold, which for a convex QP certifies the minimiser. If
    that takes more than ``2 m + 2`` steps, ``x`` itself is returned.
    """
    Ci, di = _inequalities(problem)
    Ce = problem.A if problem.A is not None else np.zeros((0, problem.n))
    de = problem.b if problem.b is not None else np.zeros(0)
    tol = POLISH_FEAS_TOL * np.maximum(1.0, np.abs(di))
    work = di - Ci @ x <= ACTIVE_TOL * np.maximum(1.0, np.abs(di))
    for _ in range(2 * di.size + 2):
        y, mult, residual = _kkt(problem, np.vstack([Ce, Ci[work]]), np.concatenate([de, di[work]]))
        excess = np.where(work, -np.inf, Ci @ y - di - tol)
        mu = mult[de.size:]
        solved = residual <= KKT_TOL * max(1.0, float(np.max(np.abs(y), initial=0.0)))
        if mu.size and (mu.min() < -POLISH_FEAS_TOL or not solved):
            # a row pulling the wrong way, or rows that contradict each other: the working set is wrong
            work[np.flatnonzero(work)[int(np.argmin(mu))]] = False
        elif excess.size and excess.max() > 0.0:
            work[int(np.argmax(excess))] = True
        else:
            return y if solved else x
    return x
