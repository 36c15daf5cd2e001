"""The System A cycle's base allocation with DAQP on arrays formed once
(:class:`~qpsoft.solvers.daqp_form.DaqpForm`), and the form both System A QPs use, whose answer check
runs on plain floats (:class:`CycleDaqpForm`)."""

from __future__ import annotations

import math
from typing import Any

import daqp
import numpy as np

from ...errors import InputError
from ...robots.omav import Allocation, Omav, check_wrench
from ...solvers.daqp_form import BIG, DaqpForm
from ...solvers.qp import FEAS_TOL, QPProblem
from ..base_allocation import allocate_base_qp, base_limits, exact_problem

__all__ = ["CycleDaqpForm", "DaqpForm", "DirectBaseAllocation"]


class CycleDaqpForm(DaqpForm):
    """A :class:`DaqpForm` whose right-hand sides are clipped in place and whose :meth:`solve` judges
    DAQP's answer as :meth:`DaqpForm.solve` does (exit flag ≥ 1, x finite, largest violation ≤
    ``FEAS_TOL`` · max(1, ‖x‖∞)) with fewer array operations: the residuals [G x − h; |A x − b|] in
    one buffer and one maximum over it (for a form with constant rows, first by one compiled test,
    :meth:`use_compiled_check`). Maxima and absolute values are exact, so the verdict is the
    same; a NaN residual (which one maximum would weigh differently from the per-part maxima) goes
    through :meth:`DaqpForm.violation`."""

    def __init__(self, template: QPProblem) -> None:
        super().__init__(template)
        self._residual = np.empty(self.m_G + self.m_A)
        self._residual_eq = self._residual[self.m_G:]
        self._rhs = self._bu[self._nb:]
        self._check: Any = None  # the compiled acceptance test (use_compiled_check)

    def set_h(self, h: np.ndarray) -> None:
        """Right-hand side of G x ≤ h (+∞ allowed: an absent row), clipped to ±``BIG`` in place
        (``numpy.clip``'s element-wise max then min, without its wrapper)."""
        np.minimum(np.maximum(h, -BIG, out=self.h), BIG, out=self.h)

    def set_bounds(self, lb: np.ndarray, ub: np.ndarray) -> None:
        """lb ≤ x ≤ ub (±∞ allowed), clipped to ±``BIG`` in place as :meth:`set_h` does."""
        self.lb[:], self.ub[:] = lb, ub
        nb = self._nb
        upper, lower = self._bu[:nb], self._bl[:nb]
        np.minimum(np.maximum(ub, -BIG, out=upper), BIG, out=upper)
        np.minimum(np.maximum(lb, -BIG, out=lower), BIG, out=lower)

    def set_bounds_of(self, part: slice, lb: np.ndarray, ub: np.ndarray) -> None:
        """lb ≤ x[part] ≤ ub (±∞ allowed), every other bound as it is: :meth:`set_bounds` of the
        bounds with only that part changed."""
        self.lb[part], self.ub[part] = lb, ub
        upper, lower = self._bu[:self._nb][part], self._bl[:self._nb][part]
        np.minimum(np.maximum(ub, -BIG, out=upper), BIG, out=upper)
        np.minimum(np.maximum(lb, -BIG, out=lower), BIG, out=lower)

    def use_compiled_check(self) -> None:
        """Judge answers first by the compiled test of :func:`acceptance_function` (for a form whose
        G, h and A stay as loaded; built here): where it is sure the answer is accepted, else
        :meth:`accepts` decides (the same verdicts)."""
        from ...compiled import FastFunction

        self._check = FastFunction(acceptance_function(self))

    def solve(self) -> np.ndarray | None:
        """x of the QP in the buffers, or None where :meth:`DaqpForm.solve` returns None."""
        x, _, flag, _ = daqp.solve(self.H, self.f, self.rows, self._bu, self._bl, self.sense)
        if flag < 1:
            return None
        x = np.asarray(x, dtype=float)
        check = self._check
        if check is not None:
            buf = check.input
            buf[:self.n], buf[self.n:] = x, self.b
            if check.evaluate()[0] == 1.0:
                return x
        return x if self.accepts(x) else None

    def accepts(self, x: np.ndarray) -> bool:
        """x (n,) is finite and violates no constraint by more than ``FEAS_TOL`` · max(1, ‖x‖∞)."""
        bound = FEAS_TOL * max(1.0, float(np.abs(x).max()))
        if not math.isfinite(float(x.sum())):  # a NaN or ±∞ (or finite entries whose sum overflows): the array test
            return bool(np.isfinite(x).all()) and not self.violation(x) > bound
        v = 0.0
        if self._residual.size:
            r = self._residual
            np.dot(self.rows, x, out=r)  # DaqpForm.violation's product [G; A] x
            r -= self._rhs
            np.abs(self._residual_eq, out=self._residual_eq)
            worst = float(r.max())
            v = self.violation(x) if math.isnan(worst) else max(v, worst)
        if self.has_box:
            v = max(v, float((self.lb - x).max()), float((x - self.ub).max()))
        return not v > bound


class DirectBaseAllocation:
    """The decoupled scheme's bounded allocation (:func:`~qpsoft.control.base_allocation.allocate_base_qp`
    without the tilt-rate sector) with its exact problem, min ½ε‖f‖² s.t. A f = w and the thrust
    polygons, in a :class:`CycleDaqpForm` formed once: a cycle writes only w. Where that problem has no
    solution the call goes through :func:`~qpsoft.control.base_allocation.allocate_base_qp`, which
    finds the same and solves the best effort.

    Args:
        omav: the base's allocation model; method: the status's method name (``qp:daqp``).
    """

    def __init__(self, omav: Omav, method: str = "qp:daqp") -> None:
        self.omav, self.method = omav, method
        self._form = CycleDaqpForm(exact_problem(omav, np.zeros(6), base_limits(omav, None, None)))
        self._form.use_compiled_check()

    def __call__(self, wrench: Any) -> Allocation:
        """Unit forces and actuator set-points for the body wrench [N, N m] (F_B).

        Raises:
            InputError: a malformed wrench. NoSolutionFound: even the best effort failed.
        """
        w = wrench if type(wrench) is np.ndarray and wrench.dtype == np.float64 and wrench.shape == (6,) \
            else check_wrench(wrench)
        if not math.isfinite(sum(w.tolist())):  # NaN or ±∞ in it (or finite values whose sum overflows)
            w = check_wrench(w)  # names what is wrong
        self._form.set_b(w)
        x = self._form.solve()
        if x is None:
            return allocate_base_qp(self.omav, w, method=self.method)
        return self.omav.allocation_from_forces(x, w, "exact", self.method, None)


def acceptance_function(form: CycleDaqpForm) -> Any:
    """SX function [x (n); b (m_A)] ↦ 1 where x is surely acceptable for the form's rows as loaded
    (G, h and A as loaded; b the equality's right-hand side): every x_i finite and the largest
    violation max(G x − h, |A x − b|) at most *half* of ``FEAS_TOL`` · max(1, ‖x‖∞), so that the few
    ulps by which this evaluation may differ from :meth:`CycleDaqpForm.accepts`'s products cannot
    change the verdict; 0 where the form's own test must decide. Forms with variable bounds are
    not supported (the System A base allocation has none).

    Raises:
        InputError: the form has variable bounds.
    """
    import casadi as ca

    if form.has_box:
        raise InputError("the compiled acceptance test covers forms without variable bounds")
    n, m_G = form.n, form.m_G
    u = ca.SX.sym("u", n + form.m_A)
    x, b = u[:n], u[n:]
    G, h, A = ca.DM(form.G), ca.DM(form.h), ca.DM(form.A)
    worst = ca.mmax(ca.vertcat(ca.mtimes(G, x) - h, ca.fabs(ca.mtimes(A, x) - b))) if m_G + form.m_A else 0.0
    size = ca.fmax(1.0, ca.mmax(ca.fabs(x)))
    ok = worst <= 0.5 * FEAS_TOL * size
    for i in range(n):
        ok = ca.logic_and(ok, ca.fabs(x[i]) <= 1.7976931348623157e308)
    return ca.Function("base_allocation_accepts", [u], [ca.densify(ok)])
