"""The small-step pseudoinverse iteration shared by state estimation, global IK and PBKS (Sec. IV),
and its bounded (QP) and NLP forms.

One routine, :func:`solve_small_steps`, iterates ``q ← q + α J⁺ ξ`` with ξ = pose_error(T(q), T_target)
(Eq. 5–6) over the columns a mask leaves free. Its ``method`` picks how each step is computed:

* ``"pinv"``  – the paper's (damped) pseudoinverse step, no bounds;
* ``"qp:<solver>"`` – the same least-squares step as a bounded QP: configuration limits (pressure
  polytope through J_a, Table I bending limits, PRA stroke) hold at every iterate, and a target that
  cannot be reached converges to the nearest reachable pose, with the binding limits reported;
* ``"nlp:<solver>"`` is handled by :class:`PoseNLP` (whole problem at once, CasADi nlpsol).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

try:  # LAPACK gesv without np.linalg.solve's per-call set-up (a private module of numpy: optional)
    from numpy.linalg import _umath_linalg
except ImportError:  # pragma: no cover - another numpy layout: the public solve, the same routine
    _umath_linalg = None

from .. import lie
from ..compiled import FastFunction
from ..errors import InputError, NoSolutionFound
from ..robots.hpn import COORDINATE_NAMES, NQ, ConfigLimits, HPNArm
from ..solvers import Method, NLPSolver, parse_method, solve_qp
from . import compiled_bounded, compiled_steps
from .limits import ConfigurationLimit, build_qp, normalized_rows
from .params import IterativeSettings
from .tasks import Regularization, pose_task, task_weights

MAX_JOINT_STEP = 0.5  # [rad or m] per iteration: keeps full Gauss-Newton steps in the linear range


@dataclass
class IterResult:
    """Outcome of one iterative solve."""

    q: np.ndarray
    residual: np.ndarray  # final ξ (6,)
    iterations: int
    converged: bool
    status: str
    binding: list[str] = field(default_factory=list)

    @property
    def error_mm_deg(self) -> tuple[float, float]:
        """The final residual's (position [mm], orientation [deg]) norms (:func:`residual_norms`)."""
        return residual_norms(self.residual)


def residual_norms(e: np.ndarray) -> tuple[float, float]:
    """``lie.error_norms`` of a solve's float (6,) residual ξ: (‖ξ_pos‖ [mm], ‖ξ_rot‖ [deg]), the norms
    taken as sqrt(x·x) like ``np.linalg.norm`` (the same bits) without its checks; a residual whose
    norms are not finite goes through ``lie.error_norms``, which says what is wrong."""
    p, r = e[:3], e[3:]
    mm, deg = math.sqrt(p.dot(p)) * 1e3, math.degrees(math.sqrt(r.dot(r)))
    if not (math.isfinite(mm) and math.isfinite(deg)):
        return lie.error_norms(e)
    return mm, deg


def damped_pinv_step(J: np.ndarray, e: np.ndarray, damping: float, weight: np.ndarray | None = None) -> np.ndarray:
    """W Jᵀ (J W Jᵀ + λ² I)⁻¹ e: the (weighted) pseudoinverse solution, regularised near rank loss.

    ``weight``: the diagonal of the metric W (n,) (``None``: W = I, the minimum-norm step). The
    weighted step is the pseudoinverse step in the coordinates q̃ = W^(-1/2) q, mapped back
    (:func:`pinv_metric`: the prismatic coordinates in units of a length scale)."""
    JW = J if weight is None else J * weight  # W = I: J Jᵀ exactly as the minimum-norm step forms it
    JJt = JW @ J.T
    JJt.flat[::JJt.shape[0] + 1] += damping  # the diagonal, element by element
    return JW.T @ solve_spd(JJt, e)


def solve_spd(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for a small float (n, n) A and (n,) b: LAPACK's gesv, the routine and the bits of
    ``np.linalg.solve``, called without its per-call error-state set-up (a damped J Jᵀ is positive
    definite, so the solve succeeds). A singular A (a non-finite x) goes through ``np.linalg.solve``,
    which raises ``LinAlgError``."""
    if _umath_linalg is None:
        return np.linalg.solve(A, b)
    x = _umath_linalg.solve1(A, b, signature="dd->d")
    if not np.isfinite(x).all():
        return np.linalg.solve(A, b)
    return x


def pinv_metric(length_scale: float, n_q: int = NQ) -> np.ndarray | None:
    """The diagonal of W for the pseudoinverse steps with the prismatic coordinates d1, d2 of every
    segment in units of ``length_scale`` s [m]: with d = s d̃ (q = S q̃), the minimum-norm step in q̃
    mapped back is S J̃⁺ ξ = S² Jᵀ (J S² Jᵀ)⁻¹ ξ, so W = S²: s² on d1, d2 (each unit of length costs
    1/s² in ‖Δq‖²_W⁻¹), 1 on the angles (θ_rot, θx, θy, θz). ``None`` (W = I) at s = 1 m; s = 1e-3 is
    d in mm, which makes elongation 10⁶ times dearer than at s = 1 m. ``n_q``: 21 (with θ_rot) or 20.

    Raises:
        InputError: a non-positive or non-finite scale, or another coordinate count.
    """
    if not (np.isfinite(length_scale) and length_scale > 0.0):
        raise InputError(f"pinv length scale must be a positive length [m], got {length_scale}")
    if n_q not in (NQ, NQ - 1):
        raise InputError(f"pinv_metric: {NQ} or {NQ - 1} coordinates, got {n_q}")
    if length_scale == 1.0:
        return None
    names = COORDINATE_NAMES[NQ - n_q:]
    return np.array([length_scale**2 if name.endswith((" d1", " d2")) else 1.0 for name in names])


def _converged(e: np.ndarray, s: IterativeSettings) -> bool:
    return float(np.linalg.norm(e[:3])) < s.tol_pos and float(np.linalg.norm(e[3:])) < s.tol_rot


class JacobianSource:
    """FK + J_c at q, analytic (compiled) or the paper's finite differences."""

    def __init__(self, arm: HPNArm, kind: str = "analytic") -> None:
        if kind not in ("analytic", "fd"):
            raise InputError(f"jacobian must be 'analytic' or 'fd', got {kind!r}")
        self.arm = arm
        self.kind = kind
        self._packed = np.zeros(compiled_steps.N_IN)  # the compiled solve's input, reused every call
        self._bounded: dict[int, compiled_bounded.CompiledBoundedSteps] = {}
        self._pinv: dict[int, FastFunction] = {}  # the compiled pinv solve per iteration cap

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.kind == "analytic":
            T, J = self.arm.fk_jacobian(q)
            return T, J * self.arm.active_mask
        return self.arm.fk(q), self.arm.jacobian_fd(q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_c at q (21,) as :meth:`__call__` gives it; analytic, at the q a bounded solve of this source
        started from last (the cycle's q_n), the J_c that solve's first compiled call formed there."""
        if self.kind == "analytic":
            for steps in self._bounded.values():
                if steps.q_init_bytes and steps.q_init_bytes == q.tobytes():
                    # C-ordered as fk_jacobian's copy: the products formed with J follow its layout
                    return steps.J_init.reshape(6, NQ, order="F").copy() * self.arm.active_mask
        return self(q)[1]

    def bounded_steps(self, m: int) -> compiled_bounded.CompiledBoundedSteps:
        """The compiled bounded (``qp:daqp``) iteration for m polytope rows, built once per source."""
        steps = self._bounded.get(m)
        if steps is None:
            steps = self._bounded[m] = compiled_bounded.CompiledBoundedSteps(self.arm, m, MAX_JOINT_STEP)
        return steps

    def pinv_solve(self, q_init: np.ndarray, T_target: np.ndarray, free: np.ndarray,
                   settings: IterativeSettings, weight: np.ndarray | None = None) -> IterResult:
        """The whole ``pinv`` small-step solve in one compiled call (analytic J_c only); ``weight``:
        the metric's diagonal (21,) (``None``: W = I)."""
        f = self._pinv.get(settings.max_iters)
        if f is None:
            f = self._pinv[settings.max_iters] = compiled_steps.small_step_function(self.arm, settings.max_iters,
                                                                                   MAX_JOINT_STEP)
        compiled_steps.pack_input(self._packed, q_init, T_target, free * self.arm.active_mask, settings.step_size,
                                  settings.tol_pos, settings.tol_rot, settings.damping, weight)
        out = f(self._packed)
        status = compiled_steps.STATUS[float(out[-1])]
        return IterResult(out[:NQ].copy(), out[NQ:NQ + 6].copy(), int(out[NQ + 6]), status == "converged", status)


def binding_constraints(limits: ConfigLimits, q: np.ndarray, free: np.ndarray, tol: float = 1e-7) -> list[str]:
    """Names of the limits active at q (bounds on free coordinates and polytope rows)."""
    out: list[str] = []
    for j in np.flatnonzero(free):
        name = COORDINATE_NAMES[j] if q.size == len(COORDINATE_NAMES) else f"q[{j}]"
        if q[j] <= limits.lb[j] + tol:
            out.append(f"{name} at lower bound")
        elif q[j] >= limits.ub[j] - tol:
            out.append(f"{name} at upper bound")
    if limits.G.size:
        act = limits.G @ q >= limits.h - tol * np.maximum(1.0, np.abs(limits.h))
        out.extend(limits.names[i] for i in np.flatnonzero(act) if "tied" not in limits.names[i])
    return list(dict.fromkeys(out))  # unique, in order


@dataclass(frozen=True)
class StepProblem:
    """What a small-step solve works on: the coordinates it may move, how it steps, within which limits.

    Attributes:
        free: (21,) 0/1 mask of coordinates the iteration may move (Eq. 9 zeroes the torsion ones).
        method: ``pinv`` or ``qp:<solver>`` (bounded step; needs ``limits``).
        limits: configuration limits held at every iterate of a bounded step.
        rotation_weight: [m/rad] orientation weight of the bounded step's pose task.
        regularization: weight of ½ ‖Δq‖² in the bounded step.
        weight: (21,) diagonal of the ``pinv`` step's metric W (:func:`pinv_metric`; ``None``: W = I).
    """

    free: np.ndarray
    method: Method = Method("pinv", "")
    limits: ConfigLimits | None = None
    rotation_weight: float = 1.0
    regularization: float = 1e-6
    weight: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.method.kind == "nlp":
            raise InputError("small-step solves take 'pinv' or 'qp:<solver>'; use PoseNLP for 'nlp:<solver>'")
        if self.method.kind == "qp" and self.limits is None:
            raise InputError("a bounded ('qp:') step needs configuration limits")
        if self.weight is not None and self.method.kind != "pinv":
            raise InputError("a pseudoinverse metric (weight) applies to the 'pinv' step only")
        if self.weight is not None and (np.shape(self.weight) != np.shape(self.free) or np.any(self.weight <= 0)):
            raise InputError(f"pinv weight must be positive with the mask's shape {np.shape(self.free)}, "
                             f"got shape {np.shape(self.weight)}")


def solve_small_steps(jac: JacobianSource, q_init: np.ndarray, T_target: np.ndarray, problem: StepProblem,
                      settings: IterativeSettings,
                      stop: Callable[[np.ndarray, np.ndarray], bool] | None = None) -> IterResult:
    """Iterate Δq = α J̃⁺ ξ from ``q_init`` toward ``T_target`` (4×4 [m]) over ``problem.free``.

    With analytic Jacobians and no ``stop``, the ``pinv`` method runs as one compiled call
    (:mod:`~qpsoft.control.compiled_steps`) and ``qp:daqp`` through :mod:`~qpsoft.control.compiled_bounded`;
    every other form runs :func:`iterate_small_steps`.

    Args:
        jac: FK + Jacobian source (world frame; pass θ_rot = 0 and free[0] = 0 for arm-frame solves).
        stop: optional predicate ``stop(q_prev, q)`` ending the iteration early (PBKS phase crossing).
    """
    size = q_init.size if isinstance(q_init, np.ndarray) else np.size(q_init)
    fast = jac.kind == "analytic" and stop is None and size == NQ
    if fast and problem.method.kind == "pinv":
        return jac.pinv_solve(np.asarray(q_init, dtype=float), T_target, np.asarray(problem.free, dtype=float),
                              settings, problem.weight)
    if fast and problem.method == Method("qp", "daqp"):
        return _solve_bounded_daqp(jac, q_init, T_target, problem, settings)
    return iterate_small_steps(jac, q_init, T_target, problem, settings, stop)


def _solve_bounded_daqp(jac: JacobianSource, q_init: np.ndarray, T_target: np.ndarray, problem: StepProblem,
                        settings: IterativeSettings) -> IterResult:
    """The ``qp:daqp`` form of :func:`iterate_small_steps` through :mod:`~qpsoft.control.compiled_bounded`."""
    if problem.limits is None:
        raise InputError("a bounded ('qp:') step needs configuration limits")
    steps = jac.bounded_steps(problem.limits.G.shape[0] if problem.limits.G.size else 0)
    steps.set_problem(T_target, problem.free.astype(float), (settings.step_size, settings.tol_pos, settings.tol_rot),
                      problem.rotation_weight, problem.regularization, problem.limits)
    out = steps.solve(np.asarray(q_init, dtype=float), settings.max_iters)
    converged = out.status == "converged"
    binding = [] if converged else binding_constraints(problem.limits, out.q, problem.free)
    return IterResult(out.q, out.residual, out.iterations, converged, out.status, binding)


def iterate_small_steps(jac: JacobianSource, q_init: np.ndarray, T_target: np.ndarray, problem: StepProblem,
                        settings: IterativeSettings,
                        stop: Callable[[np.ndarray, np.ndarray], bool] | None = None) -> IterResult:
    """:func:`solve_small_steps` as a Python loop, one FK + J_c call per iteration (every method; the
    reference the compiled ``pinv`` solve is tested against)."""
    q = np.array(q_init, dtype=float)
    mask = problem.free.astype(float)
    bounded = problem.method.kind == "qp"
    qp_limits = normalized_rows(problem.limits) if bounded else None
    e = np.zeros(6)
    status = "max_iters"
    it = 0
    for it in range(1, settings.max_iters + 1):
        T, J = jac(q)
        e = lie.pose_error_unchecked(T, T_target)
        if _converged(e, settings):
            status = "converged"
            it -= 1
            break
        Jm = J * mask
        if not bounded:
            dq = settings.step_size * damped_pinv_step(Jm, e, settings.damping, problem.weight)
        else:
            dq = bounded_step(Jm, settings.step_size * e, ConfigurationLimit(qp_limits, q, mask), problem)
            if dq is None:
                status = "qp_failed"
                break
        big = float(np.max(np.abs(dq)))
        if big > MAX_JOINT_STEP:
            dq *= MAX_JOINT_STEP / big
        if float(np.max(np.abs(dq))) < 1e-12:
            status = "stalled"
            break
        q_prev = q
        q = q + dq
        if stop is not None and stop(q_prev, q):
            status = "stopped"
            break
    else:
        T, _ = jac(q)
        e = lie.pose_error_unchecked(T, T_target)
        if _converged(e, settings):
            status = "converged"
    limits = problem.limits
    converged = status == "converged"
    binding = [] if (limits is None or converged) else binding_constraints(limits, q, problem.free)
    return IterResult(q, e, it, converged, status, binding)


def small_step_solve(jac: JacobianSource, q_init: np.ndarray, T_target: np.ndarray, free: np.ndarray,
                     settings: IterativeSettings, method: str = "pinv", limits: ConfigLimits | None = None,
                     rotation_weight: float = 1.0, regularization: float = 1e-6,
                     stop: Callable[[np.ndarray, np.ndarray], bool] | None = None,
                     weight: np.ndarray | None = None) -> IterResult:
    """:func:`solve_small_steps` with the problem given field by field (``method`` as text)."""
    problem = StepProblem(free, parse_method(method), limits, rotation_weight, regularization, weight)
    return solve_small_steps(jac, q_init, T_target, problem, settings, stop)


def bounded_step(J: np.ndarray, target: np.ndarray, limit: ConfigurationLimit,
                 problem: StepProblem) -> np.ndarray | None:
    """min ½‖W(J Δq − target)‖² + ½ reg ‖Δq‖²  s.t. the limits at q + Δq, masked coordinates fixed;
    None when the solver fails."""
    n = limit.q.size
    tasks = [pose_task(J, target, problem.rotation_weight), Regularization(problem.regularization)]
    qp = build_qp(n, tasks, [limit])
    try:
        return solve_qp(qp, problem.method.solver).x
    except NoSolutionFound:
        return None


class PoseNLP:
    """Whole-problem IK as a CasADi NLP, built once per (arm, free mask) and re-solved each cycle.

    minimise ‖W ξ(q)‖² + μ ‖q − q_n‖²  s.t. lb ≤ q ≤ ub, G q ≤ h, fixed coordinates at q_n,
    with ξ(q) = pose_error(T(q), T_goal) (Eq. 5–6) and parameters (q_n, T_goal).
    """

    def __init__(self, arm: HPNArm, free: np.ndarray, limits: ConfigLimits, solver: str = "ipopt",
                 rotation_weight: float = 0.1, regularization: float = 1e-6, arm_frame: bool = False) -> None:
        self.arm = arm
        self.arm_frame = arm_frame
        self.free = free.astype(bool)
        self.limits = limits
        q = ca.SX.sym("q", arm.n_q)
        qn = ca.SX.sym("qn", arm.n_q)
        Tg = ca.SX.sym("Tg", 4, 4)
        fk = arm._fk_arm if arm_frame else arm._fk
        xi = lie.ca_pose_error(fk(q), Tg)
        W = ca.DM(task_weights(rotation_weight))
        f = ca.sumsqr(W * xi) + regularization * ca.sumsqr(q - qn)
        g = ca.mtimes(ca.DM(limits.G), q) if limits.G.size else None
        self._nlp = NLPSolver(q, f, g, ca.vertcat(qn, ca.vec(Tg)), solver,
                              {"ipopt.tol": 1e-14, "ipopt.max_iter": 200} if solver == "ipopt" else None)
        self.solver = solver

    def solve(self, q_n: np.ndarray, T_goal: np.ndarray, settings: IterativeSettings,
              limits: ConfigLimits | None = None) -> IterResult:
        """Solve from q_n; ``limits`` may update the bounds and right-hand sides h (same G as built)."""
        lim = self.limits if limits is None else limits
        if lim.G.shape != self.limits.G.shape:
            raise InputError("PoseNLP: the limits' constraint matrix differs from the one it was built with")
        lbx = np.where(self.free, lim.lb, q_n)
        ubx = np.where(self.free, lim.ub, q_n)
        x0 = np.clip(q_n, lbx, ubx)
        sol = self._nlp.solve(x0, np.concatenate([q_n, T_goal.ravel(order="F")]), lbx, ubx,
                              -np.inf, np.maximum(lim.h, lim.G @ x0) if lim.G.size else np.inf,
                              raise_on_fail=False)
        q = sol.x if np.all(np.isfinite(sol.x)) else x0
        T = self.arm.fk_arm(q[1:]) if self.arm_frame else self.arm.fk(q)
        e = lie.pose_error_unchecked(T, T_goal)
        conv = _converged(e, settings)
        binding = [] if conv else binding_constraints(lim, q, self.free.astype(float), tol=1e-6)
        return IterResult(q, e, sol.iterations, conv, "converged" if conv else f"nlp:{sol.status}", binding)
