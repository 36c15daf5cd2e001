"""Bounded allocation of the base's body wrench to its six tilt units (seed 001, Sec. IV-A).

The robot model (:class:`~qpsoft.robots.omav.Omav`) gives the allocation matrix, the thrust polygon
and the pseudoinverse; here the same limits become a QP built from tasks and limits and solved by
any QP solver.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InputError, NoSolutionFound
from ..robots.omav import Allocation, Omav, check_wrench
from ..solvers import QPProblem, parse_method, solve_qp
from .limits import Limit, ThrustPolygon, TiltRateSector, WrenchEquality, build_qp
from .tasks import LeastSquaresTask, Regularization

N_FORCES = 12  # (lateral, vertical) force of each of the six units


def _checked_tilt(tilt_prev: Any, dt: float | None) -> np.ndarray | None:
    if tilt_prev is None:
        return None
    tp = np.asarray(tilt_prev, dtype=float)
    if tp.shape != (6,) or not np.all(np.isfinite(tp)):
        raise InputError(f"tilt_prev must be a finite (6,) array, got {tp}")
    if dt is None or not dt > 0:
        raise InputError(f"dt must be > 0 with tilt_prev, got {dt}")
    return tp


def base_limits(omav: Omav, tilt_prev: np.ndarray | None, dt: float | None) -> list[Limit]:
    """Each unit inside its thrust polygon and, given ``tilt_prev`` [rad] and ``dt`` [s], inside the
    tilt sector it reaches at the tilt rate limit (left out when that sector spans 90° or more: then
    it is not convex, and not binding)."""
    limits: list[Limit] = [ThrustPolygon(omav.polygon_normals, omav.polygon_offsets)]
    if tilt_prev is not None and dt is not None:
        span = omav.params.tilt_rate_max * dt
        if span < 0.5 * math.pi:
            limits.append(TiltRateSector(tilt_prev, span))
    return limits


def exact_problem(omav: Omav, wrench: np.ndarray, limits: list[Limit]) -> QPProblem:
    """min ½ε‖f‖² s.t. A f = w and the limits."""
    eps = omav.params.regularization
    return build_qp(N_FORCES, [Regularization(eps)], [*limits, WrenchEquality(omav.A, wrench)])


def best_effort_problem(omav: Omav, wrench: np.ndarray, limits: list[Limit]) -> QPProblem:
    """min ½‖A f − w‖² + ½ε‖f‖² s.t. the limits."""
    eps = omav.params.regularization
    return build_qp(N_FORCES, [LeastSquaresTask(omav.A, wrench), Regularization(eps)], limits)


def allocate_base_qp(omav: Omav, wrench: Any, tilt_prev: Any | None = None, dt: float | None = None,
                     method: str = "qp:daqp") -> Allocation:
    """Bounded allocation of a body wrench [N, N m] (F_B).

    First the exact problem (:func:`exact_problem`); if that is infeasible, the best effort
    (:func:`best_effort_problem`) under the same limits, reported as ``saturated``.

    Raises:
        InputError: a malformed wrench, ``tilt_prev`` or ``dt``, or a method other than ``qp:<solver>``.
        UnknownSolverError: the solver is not installed.
        NoSolutionFound: even the best effort failed.
    """
    w = check_wrench(wrench)
    solver = parse_method(method, ("qp",)).solver
    tp = _checked_tilt(tilt_prev, dt)
    limits = base_limits(omav, tp, dt)
    try:
        sol = solve_qp(exact_problem(omav, w, limits), solver=solver)
        return omav.allocation_from_forces(sol.x, w, "exact", method, tp)
    except NoSolutionFound:
        pass
    sol = solve_qp(best_effort_problem(omav, w, limits), solver=solver)
    return omav.allocation_from_forces(sol.x, w, "saturated", method, tp)
