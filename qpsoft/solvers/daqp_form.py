"""DAQP on arrays formed once: the small dense QPs of the control cycles, solved as :func:`solve_qp` does.

:func:`~qpsoft.solvers.solve_qp` hands DAQP a problem it packs anew on every call: box bounds first
(DAQP's simple bounds), then the rows G x ≤ h, then A x = b (sense 5), infinite bounds as ±1e30,
after a convexity test of P and before a feasibility judgement of the answer. :class:`DaqpForm`
is that packing with its buffers formed once: a cycle writes only the parts that change into
them, and :meth:`DaqpForm.solve` judges the answer as :func:`~qpsoft.solvers.solve_qp` does (exit
flag, finite, violation at most ``FEAS_TOL`` · max(1, ‖x‖∞)). The packed arrays are the same
numbers, so DAQP returns the same x bit for bit (``tests/test_aerial_fast_paths.py`` checks it).
The convexity test is left out: the caller forms P as a sum of Gram matrices plus ε I, ε > 0.
"""

from __future__ import annotations

from typing import Any

import daqp
import numpy as np

from .qp import FEAS_TOL, QPProblem

BIG = 1e30  # DAQP's stand-in for an infinite bound


class DaqpForm:
    """The DAQP arrays of one QP layout: bounds on every variable (when the template has any), then
    ``m_G`` inequality rows, then ``m_A`` equality rows.

    Attributes:
        H, f: objective ½ xᵀ H x + fᵀ x (written by the caller each cycle, or constant).
        rows: (m_G + m_A, n) the stacked [G; A]; ``G``, ``A`` are views of it.
        h, b: right-hand sides (views of the upper-bound buffer).
        lb, ub: variable bounds (views; ±∞ where absent), or None without bounds.
    """

    def __init__(self, template: QPProblem) -> None:
        n = template.n
        self.n = n
        self.has_box = template.lb is not None or template.ub is not None
        self.m_G = 0 if template.G is None else template.h.size
        self.m_A = 0 if template.A is None else template.b.size
        nb = n if self.has_box else 0
        self._nb = nb
        m = self.m_G + self.m_A
        self.H = np.ascontiguousarray(template.P, dtype=float).copy()
        self.f = np.ascontiguousarray(template.q, dtype=float).copy()
        self.rows = np.zeros((m, n))
        self.G, self.A = self.rows[:self.m_G], self.rows[self.m_G:]
        self._bu, self._bl = np.empty(nb + m), np.empty(nb + m)
        self.sense = np.zeros(nb + m, dtype=np.int32)
        self.sense[nb + self.m_G:] = 5
        self._bl[nb:nb + self.m_G] = -BIG
        self.h, self.b = self._bu[nb:nb + self.m_G], self._bu[nb + self.m_G:]
        self._b_lo = self._bl[nb + self.m_G:]
        self.lb = np.full(n, -np.inf) if self.has_box else None
        self.ub = np.full(n, np.inf) if self.has_box else None
        self.load(template)

    def load(self, problem: QPProblem) -> None:
        """Copy every part of ``problem`` (same layout as the template) into the buffers."""
        self.H[:] = problem.P
        self.f[:] = problem.q
        if self.m_G:
            self.G[:] = problem.G
            self.set_h(problem.h)
        if self.m_A:
            self.A[:] = problem.A
            self.set_b(problem.b)
        if self.has_box:
            self.set_bounds(problem.lb if problem.lb is not None else np.full(self.n, -np.inf),
                            problem.ub if problem.ub is not None else np.full(self.n, np.inf))

    def set_h(self, h: np.ndarray) -> None:
        """Right-hand side of G x ≤ h (+∞ allowed: an absent row)."""
        self.h[:] = np.clip(h, -BIG, BIG)

    def set_b(self, b: np.ndarray) -> None:
        """Right-hand side of A x = b."""
        self.b[:] = b
        self._b_lo[:] = b

    def set_bounds(self, lb: np.ndarray, ub: np.ndarray) -> None:
        """lb ≤ x ≤ ub (±∞ allowed)."""
        self.lb[:], self.ub[:] = lb, ub
        nb = self._nb
        self._bu[:nb] = np.clip(ub, -BIG, BIG)
        self._bl[:nb] = np.clip(lb, -BIG, BIG)

    def violation(self, x: np.ndarray) -> float:
        """Largest constraint violation at x (:meth:`QPProblem.violation` on the buffers, the rows'
        residuals from one product with [G; A])."""
        r = self.rows @ x - self._bu[self._nb:]  # [G x − h; A x − b]
        v = 0.0
        if self.m_G:
            v = max(v, float(r[:self.m_G].max()))
        if self.m_A:
            v = max(v, float(np.abs(r[self.m_G:]).max()))
        if self.has_box:
            v = max(v, float((self.lb - x).max()), float((x - self.ub).max()))
        return v

    def solve_raw(self) -> tuple[np.ndarray, int, Any]:
        """DAQP on the buffers as they are: (x, exit flag, DAQP's info), unjudged."""
        x, _, flag, info = daqp.solve(self.H, self.f, self.rows, self._bu, self._bl, self.sense)
        return np.asarray(x, dtype=float), int(flag), info

    def solve(self) -> np.ndarray | None:
        """x of the QP in the buffers, or None where :func:`~qpsoft.solvers.solve_qp` would raise
        NoSolutionFound (exit flag < 1, a non-finite x, or a violation beyond the tolerance)."""
        x, flag, _ = self.solve_raw()
        if flag < 1 or not np.isfinite(x).all():
            return None
        if self.violation(x) > FEAS_TOL * max(1.0, float(np.abs(x).max())):
            return None
        return x
