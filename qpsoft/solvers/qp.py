"""The QP layer: one problem type, solvers named by string, and a persistent warm-started OSQP.

Problem (all arrays SI, dense or scipy sparse)::

    minimise ½ xᵀ P x + qᵀ x   s.t.  G x ≤ h,  A x = b,  lb ≤ x ≤ ub

:func:`solve_qp` calls DAQP directly and dispatches every other solver qpsolvers finds on this
machine on the conditioned problem of :mod:`qpsoft.solvers.conditioning`, polishing its answer to
the exact minimiser, so that every solver returns the same vertex. :class:`WarmOSQP` keeps one OSQP
workspace alive across control cycles (fixed sparsity; only vectors and matrix values change),
warm-started from the previous primal/dual solution. P must be symmetric positive semidefinite:
every solve checks it (some back-ends report a stationary point of a non-convex QP as solved).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from ..errors import InputError, NoSolutionFound, UnknownSolverError
from ..lie import as_array
from .conditioning import condition, polish


def available_qp_solvers() -> list[str]:
    """QP solver names (qpsolvers' names) installed on this machine."""
    return sorted(qpsolvers.available_solvers)


FEAS_TOL = 1e-6  # default constraint violation a solution may have, relative to max(1, ‖x‖∞)
CONVEX_TOL = 1e-9  # asymmetry and negative eigenvalues of P allowed, relative to max |P_ij|


def _float_array(x: Any, name: str) -> np.ndarray:
    """``x`` (dense or scipy sparse) as a float array; InputError naming ``name`` for non-numeric or ragged input."""
    return as_array(x.toarray() if sp.issparse(x) else x, f"QP {name}")


def check_symmetric(P: np.ndarray, name: str = "P") -> float:
    """Raise InputError unless ``P`` is symmetric within :data:`CONVEX_TOL` (relative to its largest
    entry: solvers read one triangle only); the largest entry otherwise."""
    scale = float(np.max(np.abs(P), initial=0.0))
    asym = float(np.max(np.abs(P - P.T), initial=0.0))
    if asym > CONVEX_TOL * scale:
        raise InputError(f"QP {name} is not symmetric (max |P - Pᵀ| = {asym:.3g}): the problem is not convex")
    return scale


def check_convex(P: np.ndarray, name: str = "P") -> None:
    """Raise InputError unless ``P`` is symmetric positive semidefinite within :data:`CONVEX_TOL`
    (relative to its largest entry): every backend assumes a convex QP, and some (ProxQP, OSQP's
    warm workspace) otherwise report a stationary point as the minimiser."""
    scale = check_symmetric(P, name)
    if not P.size:
        return
    try:  # P + δI positive definite ⇔ λ_min(P) > −δ; a Cholesky factorisation is the cheap test
        np.linalg.cholesky(P + (CONVEX_TOL * scale + 1e-300) * np.eye(P.shape[0]))
    except np.linalg.LinAlgError:
        lam = float(np.linalg.eigvalsh(0.5 * (P + P.T))[0])
        if lam < -CONVEX_TOL * scale:
            raise InputError(f"QP {name} is not positive semidefinite (smallest eigenvalue {lam:.3g}): "
                             "the problem is not convex")


def _arr(x: Any, name: str, shape: tuple[int, ...], allow_inf: bool = False) -> np.ndarray:
    a = _float_array(x, name)
    if a.shape != shape:
        raise InputError(f"QP {name} must have shape {shape}, got {a.shape}")
    bad = np.isnan(a) if allow_inf else ~np.isfinite(a)
    if np.any(bad):
        raise InputError(f"QP {name} contains {'NaN' if allow_inf else 'NaN or inf'}")
    return a


@dataclass
class QPProblem:
    """A quadratic program; validated on construction (numeric, shapes, NaN; inf allowed in h, lb, ub;
    P symmetric positive semidefinite)."""

    P: Any
    q: Any
    G: Any = None
    h: Any = None
    A: Any = None
    b: Any = None
    lb: Any = None
    ub: Any = None

    def __post_init__(self) -> None:
        self.q = _float_array(self.q, "q").ravel()
        n = self.q.size
        if not np.all(np.isfinite(self.q)):
            raise InputError("QP q contains NaN or inf")
        self.P = _arr(self.P, "P", (n, n))
        check_convex(self.P)
        if (self.G is None) != (self.h is None):
            raise InputError("QP G and h must be given together")
        if (self.A is None) != (self.b is None):
            raise InputError("QP A and b must be given together")
        if self.G is not None:
            G = np.atleast_2d(_float_array(self.G, "G"))
            m = G.shape[0]
            self.G = _arr(G, "G", (m, n))
            self.h = _arr(_float_array(self.h, "h").ravel(), "h", (m,), allow_inf=True)
        if self.A is not None:
            A = np.atleast_2d(_float_array(self.A, "A"))
            m = A.shape[0]
            self.A = _arr(A, "A", (m, n))
            self.b = _arr(_float_array(self.b, "b").ravel(), "b", (m,))
        if self.lb is not None:
            self.lb = _arr(_float_array(self.lb, "lb").ravel(), "lb", (n,), allow_inf=True)
        if self.ub is not None:
            self.ub = _arr(_float_array(self.ub, "ub").ravel(), "ub", (n,), allow_inf=True)
        if self.lb is not None and self.ub is not None and np.any(self.lb > self.ub):
            i = int(np.argmax(self.lb > self.ub))
            raise InputError(f"QP bounds are inconsistent: lb[{i}] = {self.lb[i]} > ub[{i}] = {self.ub[i]}")

    @classmethod
    def unchecked(cls, P: np.ndarray, q: np.ndarray, G: np.ndarray | None = None, h: np.ndarray | None = None,
                  A: np.ndarray | None = None, b: np.ndarray | None = None, lb: np.ndarray | None = None,
                  ub: np.ndarray | None = None) -> "QPProblem":
        """A problem from trusted float arrays of the right shapes, without validation (inner loops)."""
        obj = cls.__new__(cls)
        obj.P, obj.q, obj.G, obj.h, obj.A, obj.b, obj.lb, obj.ub = P, q, G, h, A, b, lb, ub
        return obj

    @property
    def n(self) -> int:
        return int(self.q.size)

    def objective(self, x: np.ndarray) -> float:
        return float(0.5 * x @ self.P @ x + self.q @ x)

    def violation(self, x: np.ndarray) -> float:
        """Largest constraint violation at x (0 when feasible)."""
        v = 0.0
        if self.G is not None:
            v = max(v, float(np.max(self.G @ x - self.h, initial=0.0)))
        if self.A is not None:
            v = max(v, float(np.max(np.abs(self.A @ x - self.b), initial=0.0)))
        if self.lb is not None:
            v = max(v, float(np.max(self.lb - x, initial=0.0)))
        if self.ub is not None:
            v = max(v, float(np.max(x - self.ub, initial=0.0)))
        return v


@dataclass
class QPSolution:
    """What a QP solver returned."""

    x: np.ndarray
    found: bool
    status: str
    solver: str
    objective: float
    solve_time: float  # [s] wall time of the solver call
    violation: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict)


def _osqp_polish_key() -> str:
    """OSQP renamed 'polish' to 'polishing' in 1.0."""
    try:
        import osqp

        return "polish" if str(getattr(osqp, "__version__", "1")).startswith("0.") else "polishing"
    except ImportError:  # pragma: no cover
        return "polishing"


_POLISH = _osqp_polish_key()

# Defaults for the problems :func:`~qpsoft.solvers.conditioning.condition` hands over (unit rows, unit
# Hessian diagonal): tight enough that the active set is read right, after which the polish makes the
# answer exact. Looser OSQP tolerances misread near-active rows; tighter ones cost iterations only.
_SOLVER_DEFAULTS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-8, "eps_rel": 1e-8, _POLISH: False, "max_iter": 40000, "verbose": False},
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9, "verbose": False},
}
_SPARSE_SOLVERS = {"osqp", "scs", "clarabel", "piqp", "highs", "qpalm"}


def check_solver(name: str) -> str:
    """Validate a QP solver name against those installed."""
    avail = available_qp_solvers()
    if name not in avail:
        raise UnknownSolverError(name, avail, "QP")
    return name


def _checked(problem: QPProblem, x: np.ndarray, solver: str, dt: float, feas_tol: float,
             extras: dict[str, Any]) -> QPSolution:
    """The solution, or NoSolutionFound when x violates the constraints by more than ``feas_tol``."""
    viol = problem.violation(x)
    out = QPSolution(x, True, "solved", solver, problem.objective(x), dt, viol, extras)
    if viol > feas_tol * max(1.0, float(np.max(np.abs(x), initial=0.0))):
        out.found = False
        out.status = f"constraint violation {viol:.3g}"
        raise NoSolutionFound(problem, out, out.status, solver)
    return out


def solve_qp(problem: QPProblem, solver: str = "daqp", initvals: np.ndarray | None = None,
             feas_tol: float = FEAS_TOL, **options: Any) -> QPSolution:
    """Solve ``problem`` with the named solver.

    DAQP (active set) gets the problem as built. Every other solver gets it conditioned (fixed
    variables removed, unit rows, unit-size objective) and its answer polished on the active set it
    found (:mod:`qpsoft.solvers.conditioning`), so all return the same vertex to ~1e-9.

    Raises:
        InputError: ``problem`` is not a :class:`QPProblem`, its P is not symmetric positive
            semidefinite (checked for every solver, DAQP included), or ``feas_tol`` / ``initvals``
            are not finite numbers of the right size.
        UnknownSolverError: the solver is not installed (the message lists those that are).
        NoSolutionFound: the solver returned no solution, or one violating the constraints by more
            than ``feas_tol``; ``.result`` carries the solver's best effort (may be ``None``).
    """
    _check_call(problem, feas_tol)
    check_solver(solver)
    check_convex(problem.P)  # DAQP too returns a point for a slightly indefinite P
    if solver == "daqp" and not options and initvals is None:
        return _solve_daqp(problem, feas_tol)
    opts = dict(_SOLVER_DEFAULTS.get(solver, {}))
    opts.update(options)
    cond = condition(problem)
    red = cond.problem
    t0 = time.perf_counter()
    if red.n == 0:  # every variable fixed by its bounds
        return _checked(problem, cond.expand(np.zeros(0)), solver, 0.0, feas_tol, {})
    mats = [red.P, red.G, red.A]
    if solver in _SPARSE_SOLVERS:
        mats = [sp.csc_matrix(m) if m is not None else None for m in mats]
    prob = qpsolvers.Problem(mats[0], red.q, mats[1], red.h, mats[2], red.b, red.lb, red.ub)
    init = None if initvals is None else _arr(_float_array(initvals, "initvals").ravel(), "initvals",
                                              (problem.n,))[cond.free]
    try:
        with warnings.catch_warnings():  # inexact answers are polished and judged below
            warnings.simplefilter("ignore", UserWarning)
            sol = qpsolvers.solve_problem(prob, solver=solver, initvals=init, **opts)
    except Exception as exc:  # solver back-ends raise their own types
        raise NoSolutionFound(problem, None, f"solver error: {exc}", solver) from exc
    # a finite answer is polished and judged by its violation even if the solver flagged it: ProxQP
    # reports "primal infeasible" on some degenerate vertices that are feasible
    if sol.x is None or not np.all(np.isfinite(sol.x)):
        raise NoSolutionFound(problem, sol, "infeasible or not solved", solver)
    x = cond.expand(polish(red, np.asarray(sol.x, dtype=float)))
    return _checked(problem, x, solver, time.perf_counter() - t0, feas_tol, {})


def _check_call(problem: Any, feas_tol: Any) -> None:
    """The arguments every solve takes: a :class:`QPProblem` and a finite, positive tolerance."""
    if not isinstance(problem, QPProblem):
        raise InputError(f"problem must be a QPProblem, got {type(problem).__name__}")
    if not isinstance(feas_tol, (int, float)) or isinstance(feas_tol, bool) or not 0.0 < feas_tol < np.inf:
        raise InputError(f"feas_tol must be a finite number > 0, got {feas_tol!r}")


def _solve_daqp(problem: QPProblem, feas_tol: float) -> QPSolution:
    """DAQP called directly on the problem packed by :class:`~.daqp_form.DaqpForm` (box bounds first,
    DAQP's simple bounds, then G x ≤ h, then A x = b): the small dense QPs, without the generic wrapper."""
    from .daqp_form import DaqpForm  # imports this module

    form = DaqpForm(problem)
    t0 = time.perf_counter()
    x, flag, info = form.solve_raw()
    dt = time.perf_counter() - t0
    if flag < 1 or not np.all(np.isfinite(x)):
        raise NoSolutionFound(problem, None, f"daqp exit flag {flag}", "daqp")
    return _checked(problem, x, "daqp", dt, feas_tol, {"info": info})


class WarmOSQP:
    """A persistent OSQP workspace for a QP whose sparsity pattern stays fixed.

    The constraint matrix is stacked as ``[G; A; I]`` with bounds ``[-inf, h] / [b, b] / [lb, ub]``
    (only the blocks present in the first problem). :meth:`solve` updates the numeric values,
    warm-starts from the previous solution and re-solves without a new setup.
    """

    def __init__(self, problem: QPProblem, **settings: Any) -> None:
        """Set up the workspace from the first problem.

        Raises:
            InputError: ``problem`` is not a convex :class:`QPProblem`, or OSQP rejects a setting or
                the set-up (the OSQP error chained as the cause).
        """
        import osqp

        _check_call(problem, 1.0)
        check_convex(problem.P)
        self.n = problem.n
        self._m = (problem.h.size if problem.G is not None else 0, problem.b.size if problem.A is not None else 0)
        self._layout = (problem.G is not None, problem.A is not None, problem.lb is not None or problem.ub is not None)
        P, q, C, lo, hi = self._stack(problem)
        self._P_pattern = P
        self._C_pattern = C
        opts: dict[str, Any] = dict(verbose=False, eps_abs=1e-8, eps_rel=1e-8, warm_starting=True, max_iter=20000)
        opts[_POLISH] = True
        opts.update(settings)
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P=P, q=q, A=C, l=lo, u=hi, **opts)
        except Exception as exc:  # OSQP raises ValueError for settings and its own type for set-up
            raise InputError(f"WarmOSQP: OSQP set-up failed: {exc}") from exc
        self.solves = 0

    def _stack(self, problem: QPProblem) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray]:
        n = problem.n
        has_G, has_A, has_box = self._layout
        if (problem.G is not None, problem.A is not None,
                problem.lb is not None or problem.ub is not None) != self._layout:
            raise InputError("WarmOSQP: the problem's constraint blocks differ from the first problem's")
        m = (problem.h.size if has_G else 0, problem.b.size if has_A else 0)
        if n != self.n or m != self._m:
            raise InputError(f"WarmOSQP: the problem has {n} variables and (G, A) rows {m}; the workspace "
                             f"was set up for {self.n} and {self._m}")
        blocks, lo, hi = [], [], []
        if has_G:
            blocks.append(problem.G); lo.append(np.full(problem.h.size, -np.inf)); hi.append(problem.h)
        if has_A:
            blocks.append(problem.A); lo.append(problem.b); hi.append(problem.b)
        if has_box:
            blocks.append(np.eye(n))
            lo.append(problem.lb if problem.lb is not None else np.full(n, -np.inf))
            hi.append(problem.ub if problem.ub is not None else np.full(n, np.inf))
        C = np.vstack(blocks) if blocks else np.zeros((0, n))
        # keep a full dense pattern so value updates never change the sparsity
        P = sp.csc_matrix(np.triu(problem.P) + np.triu(np.full((n, n), 1e-300)))
        Cs = sp.csc_matrix(C + np.where(C == 0, 1e-300, 0.0)) if C.size else sp.csc_matrix(C)
        return P, problem.q, Cs, np.concatenate(lo) if lo else np.zeros(0), np.concatenate(hi) if hi else np.zeros(0)

    def solve(self, problem: QPProblem) -> QPSolution:
        """Update values from ``problem`` (same shape/blocks as the first) and solve, warm-started.

        Raises:
            InputError: not a convex :class:`QPProblem` of the first problem's size and blocks.
            NoSolutionFound: OSQP ended without a solution (infeasible, iteration limit, or an OSQP
                error, chained as the cause).
        """
        _check_call(problem, 1.0)
        check_convex(problem.P)
        P, q, C, lo, hi = self._stack(problem)
        t0 = time.perf_counter()
        try:
            self._solver.update(q=q, l=lo, u=hi, Px=P.data, Ax=C.data)
            res = self._solver.solve()
        except Exception as exc:  # OSQP's own error types
            raise NoSolutionFound(problem, None, f"OSQP error: {exc}", "osqp-warm") from exc
        dt = time.perf_counter() - t0
        self.solves += 1
        status = str(res.info.status)
        x = np.asarray(res.x, dtype=float) if res.x is not None else np.full(self.n, np.nan)
        ok = status.startswith("solved") and np.all(np.isfinite(x))
        sol = QPSolution(x, ok, status, "osqp-warm", problem.objective(x) if ok else np.inf, dt,
                         problem.violation(x) if ok else np.inf, {"iterations": int(res.info.iter)})
        if not ok:
            raise NoSolutionFound(problem, sol, status, "osqp-warm")
        return sol
