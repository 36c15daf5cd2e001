"""What the iterative QP solvers (OSQP's ADMM, ProxQP's augmented Lagrangian) need to return the
answer an active-set solver (DAQP) returns: a well-scaled problem and an exact final step.

:func:`condition` removes the variables that bounds fix (``lb = ub``: the coordinates a mask holds),
scales every constraint row to unit norm and the objective to a unit-size Hessian diagonal. None of
this moves the minimiser; it brings every residual the solvers test against their tolerances to O(1).
:func:`polish` then runs active-set corrections from the solver's answer, which turn an answer
good to the solver's tolerance into the exact vertex, certified by the KKT conditions; an answer it
cannot certify is handed back unchanged, for :func:`~qpsoft.solvers.solve_qp` to judge by its
constraint violation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

if TYPE_CHECKING:  # qp imports this module
    from .qp import QPProblem

ACTIVE_TOL = 1e-6  # a scaled row this close to its bound starts in the polish's working set
START_TOL = 1e-7  # a solver's answer violating the scaled rows by at most this starts the polish as is
KKT_TOL = 1e-9  # residual of the working set's KKT system (scaled) that counts as solved
POLISH_FEAS_TOL = 1e-9  # violation of the scaled rows the polished point may have
MULTIPLIER_TOL = 1e-9  # a multiplier above −this counts as nonnegative (unit-size objective)
INDEPENDENT_TOL = 1e-9  # pivots below this fraction of the largest mark a dependent row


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


def _independent(Ce: np.ndarray, Cc: np.ndarray) -> np.ndarray:
    """Which candidate rows Cc to keep so that [Ce; kept] are linearly independent (QR with column
    pivoting on the candidates' parts outside Ce's row space): a working set with dependent rows
    has no unique multipliers, and the method could cycle on them."""
    keep = np.zeros(Cc.shape[0], dtype=bool)
    if not Cc.size:
        return keep
    if Ce.size:
        Q = np.linalg.qr(Ce.T)[0]
        Cc = Cc - (Cc @ Q) @ Q.T
    _, R, piv = scipy.linalg.qr(Cc.T, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    if diag.size and diag[0] > 0.0:
        keep[piv[: int(np.sum(diag > INDEPENDENT_TOL * diag[0]))]] = True
    return keep


def _feasible_start(problem: QPProblem, x: np.ndarray, Ci: np.ndarray, di: np.ndarray) -> np.ndarray | None:
    """x itself if it (nearly) meets every row; else, when x = 0 is feasible and there are no
    equalities (every bounded step: Δ = 0 is always allowed), the point t x with the largest t ≤ 1
    that is feasible; else None."""
    if problem.violation(x) <= START_TOL:
        return x
    if problem.A is not None or np.any(di < 0.0):
        return None
    Cx = Ci @ x
    over = Cx > di
    return x * float(np.min(di[over] / Cx[over]))


def _certified(problem: QPProblem, y: np.ndarray, mu: np.ndarray, residual: float) -> bool:
    """The KKT conditions at y: the working set's system solved, every row met, no inequality
    multiplier negative. For a convex QP this certifies the minimiser."""
    size = max(1.0, float(np.max(np.abs(y), initial=0.0)))
    return (residual <= KKT_TOL * size and problem.violation(y) <= POLISH_FEAS_TOL * size
            and (not mu.size or mu.min() >= -MULTIPLIER_TOL))


def _working_set_correction(problem: QPProblem, x: np.ndarray, Ci: np.ndarray, di: np.ndarray,
                            Ce: np.ndarray, de: np.ndarray) -> np.ndarray | None:
    """From the rows active at x (feasible or not): solve the working set's KKT system, then drop the
    row with the most negative multiplier (or one of rows that contradict each other), else add the
    most violated row, until neither is left; None if that takes more than ``2 m + 2`` steps."""
    tol = POLISH_FEAS_TOL * np.maximum(1.0, np.abs(di))
    work = di - Ci @ x <= ACTIVE_TOL * np.maximum(1.0, np.abs(di))
    for _ in range(2 * di.size + 2):
        y, mult, residual = _kkt(problem, np.vstack([Ce, Ci[work]]), np.concatenate([de, di[work]]))
        excess = np.where(work, -np.inf, Ci @ y - di - tol)
        mu = mult[de.size:]
        solved = residual <= KKT_TOL * max(1.0, float(np.max(np.abs(y), initial=0.0)))
        if mu.size and (mu.min() < -MULTIPLIER_TOL or not solved):
            work[np.flatnonzero(work)[int(np.argmin(mu))]] = False
        elif excess.size and excess.max() > 0.0:
            work[int(np.argmax(excess))] = True
        else:
            return y if _certified(problem, y, mu, residual) else None
    return None


def _primal_active_set(problem: QPProblem, x: np.ndarray, Ci: np.ndarray, di: np.ndarray,
                       Ce: np.ndarray, de: np.ndarray) -> np.ndarray | None:
    """A primal active-set method from a feasible point near x, its working set an independent subset
    of the rows active there. Each step minimises on the working set's face (rows held at their
    current values, so iterates stay feasible): a step blocked by another row adds that row; at the
    face's minimiser a negative multiplier drops its row, and none ends it. The final working set's
    KKT system is then solved with the exact bounds; None if no feasible start exists, the method
    does not end within ``4 m + 4`` steps, or that point is not certified."""
    z = _feasible_start(problem, x, Ci, di)
    if z is None:
        return None
    work = di - Ci @ z <= ACTIVE_TOL * np.maximum(1.0, np.abs(di))
    work[work] = _independent(Ce, Ci[work])
    dropped, stalled, f_best = -1, 0, np.inf
    for _ in range(4 * di.size + 4):
        C = np.vstack([Ce, Ci[work]])
        y, mult, _ = _kkt(problem, C, C @ z)
        p = y - z
        Cp = Ci @ p
        blocking = ~work & (Cp > 0.0)
        if dropped >= 0:  # the row just dropped cannot block the step off it (only rounding says so)
            blocking[dropped] = False
        dropped = -1
        ratios = np.where(blocking, (di - Ci @ z) / np.where(blocking, Cp, 1.0), np.inf)
        k = int(np.argmin(ratios)) if ratios.size else -1
        if k >= 0 and ratios[k] < 1.0:
            z = z + max(float(ratios[k]), 0.0) * p
            work[k] = True
            continue
        z = y  # the face's minimiser: optimal unless a row pulls the wrong way
        mu = mult[de.size:]
        f = problem.objective(z)
        stalled = stalled + 1 if f >= f_best - 1e-12 * max(1.0, abs(f_best)) else 0
        f_best = min(f, f_best)
        if not mu.size or mu.min() >= -MULTIPLIER_TOL or stalled > 3 * problem.n:
            break  # optimal, or no progress left among the dependent rows of a degenerate vertex
        # the most negative multiplier; while stalled on a degenerate vertex the lowest index (Bland's
        # rule), which cannot cycle
        j = int(np.argmax(mu < -MULTIPLIER_TOL)) if stalled else int(np.argmin(mu))
        dropped = int(np.flatnonzero(work)[j])
        work[dropped] = False
    else:
        return None
    C = np.vstack([Ce, Ci[work]])
    y, mult, residual = _kkt(problem, C, np.concatenate([de, di[work]]))
    return y if _certified(problem, y, mult[de.size:], residual) else None


def polish(problem: QPProblem, x: np.ndarray) -> np.ndarray:
    """The exact minimiser near a solver's answer ``x``, certified by the KKT conditions: first a
    working-set correction from the rows active at x, then, if that does not end on a certified
    point, a primal active-set method. ``x`` itself when neither does: a feasible but suboptimal
    point is never passed off as the solution."""
    Ci, di = _inequalities(problem)
    Ce = problem.A if problem.A is not None else np.zeros((0, problem.n))
    de = problem.b if problem.b is not None else np.zeros(0)
    for method in (_working_set_correction, _primal_active_set):
        y = method(problem, x, Ci, di, Ce, de)
        if y is not None:
            return y
    return x
