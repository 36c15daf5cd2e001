"""The System A cycle's base allocation with DAQP on arrays formed once (:class:`~qpsoft.solvers.daqp_form.DaqpForm`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...robots.omav import Allocation, Omav, check_wrench
from ...solvers.daqp_form import DaqpForm
from ..base_allocation import allocate_base_qp, base_limits, exact_problem

__all__ = ["DaqpForm", "DirectBaseAllocation"]


class DirectBaseAllocation:
    """The decoupled scheme's bounded allocation (:func:`~qpsoft.control.base_allocation.allocate_base_qp`
    without the tilt-rate sector) with its exact problem, min ½ε‖f‖² s.t. A f = w and the thrust
    polygons, in a :class:`DaqpForm` formed once: a cycle writes only w. Where that problem has no
    solution the call goes through :func:`~qpsoft.control.base_allocation.allocate_base_qp`, which
    finds the same and solves the best effort.

    Args:
        omav: the base's allocation model; method: the status's method name (``qp:daqp``).
    """

    def __init__(self, omav: Omav, method: str = "qp:daqp") -> None:
        self.omav, self.method = omav, method
        self._form = DaqpForm(exact_problem(omav, np.zeros(6), base_limits(omav, None, None)))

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
