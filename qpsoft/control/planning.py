"""Constraint-aware target planning for System S (beyond the paper).

* :func:`plan_target` — is a requested pose reachable under the configuration limits (pressure
  polytope through J_a, Table I bending limits, PRA stroke)? If not, the nearest reachable pose (in
  the weighted pose-error sense of Eq. 6) and the limits that bind there.
* :func:`plan_roll` — a tool roll beyond the PRA's 270° stroke as release-and-reset strokes (the
  paper's lightbulb did 3 × 200° by hand), each inside the stroke, with the reset moves between them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import lie
from ..errors import InputError
from ..robots.hpn import HPNArm
from .iterative import JacobianSource, binding_constraints, small_step_solve
from .params import IterativeSettings

MAX_ROLL_STROKES = 1000  # a longer roll plan is a unit slip (degrees as radians), not a task


def _count(x: object, name: str, minimum: int) -> int:
    """An integer ≥ ``minimum`` (a bool is not one); InputError naming ``name`` otherwise."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)) or x < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {x!r}")
    return int(x)


def _positive(x: object, name: str) -> float:
    v = lie.as_scalar(x, name)
    if v <= 0.0:
        raise InputError(f"{name} must be > 0, got {v}")
    return v


@dataclass
class TargetPlan:
    """Result of :func:`plan_target` (poses 4×4 in the world frame [m])."""

    reachable: bool
    T_requested: np.ndarray
    T_nearest: np.ndarray
    q: np.ndarray  # configuration reaching T_nearest (21,)
    error_mm: float  # remaining position error of T_nearest to the request
    error_deg: float
    binding: list[str] = field(default_factory=list)

    def summary(self) -> str:
        if self.reachable:
            return "reachable"
        return (f"unreachable: nearest pose {lie.pose_to_user(self.T_nearest).round(1)} is "
                f"{self.error_mm:.1f} mm / {self.error_deg:.2f} deg away; binding: {', '.join(self.binding) or 'none'}")


def plan_target(arm: HPNArm, T_goal: np.ndarray, q_start: np.ndarray | None = None, solver: str = "daqp",
                tol_mm: float = 0.05, tol_deg: float = 0.01, restarts: int = 4, seed: int = 0,
                rotation_weight: float = 0.1, max_iters: int = 200) -> TargetPlan:
    """Bounded IK (QP steps in the actuated subspace, Eq. 9) from ``q_start`` and a few seeded restarts.

    Returns the best plan found; ``reachable`` when it is within ``tol_mm`` / ``tol_deg``.

    Raises:
        InputError: a non-numeric, non-finite or non-positive tolerance or weight, a negative count,
            a ``T_goal`` that is no transform or a ``q_start`` that is no configuration of ``arm``.
    """
    if not isinstance(arm, HPNArm):
        raise InputError(f"arm must be an HPNArm, got {type(arm).__name__}")
    T_goal = lie.as_transform(T_goal, "T_goal")
    tol_mm, tol_deg = _positive(tol_mm, "tol_mm"), _positive(tol_deg, "tol_deg")
    if lie.as_scalar(rotation_weight, "rotation_weight") < 0.0:
        raise InputError(f"rotation_weight must be >= 0, got {rotation_weight}")
    restarts, seed = _count(restarts, "restarts", 0), _count(seed, "seed", 0)
    max_iters = _count(max_iters, "max_iters", 1)
    limits = arm.configuration_limits()
    jac = JacobianSource(arm)
    settings = IterativeSettings(1.0, tol_mm * 1e-3 * 0.1, np.radians(tol_deg) * 0.1, max_iters, 1e-6)
    rng = np.random.default_rng(seed)
    starts = [arm.check_q(lie.as_array(q_start, "q_start"), "q_start") if q_start is not None else arm.q0.copy()]
    for _ in range(restarts):
        q = arm.q0.copy()
        lo = np.where(np.isfinite(limits.lb), limits.lb, -1.0)
        hi = np.where(np.isfinite(limits.ub), limits.ub, 1.0)
        q = np.where(arm.torsion_mask > 0, lo + 0.5 * (hi - lo) * (1.0 + 0.5 * rng.uniform(-1, 1, q.size)), q)
        q[arm.torsion_mask == 0] = 0.0
        starts.append(q)
    best = None
    for q0 in starts:
        q0 = np.clip(q0, limits.lb, limits.ub)
        res = small_step_solve(jac, q0, T_goal, arm.torsion_mask, settings, f"qp:{solver}", limits,
                               rotation_weight)
        mm, deg = lie.error_norms(res.residual)
        score = mm + deg * rotation_weight * 1e3 * np.pi / 180.0
        if best is None or score < best[0]:
            best = (score, res, mm, deg)
        if mm <= tol_mm and deg <= tol_deg:
            break
    assert best is not None
    _, res, mm, deg = best
    reachable = mm <= tol_mm and deg <= tol_deg
    binding = [] if reachable else binding_constraints(limits, res.q, arm.torsion_mask, tol=1e-6)
    return TargetPlan(reachable, T_goal, arm.fk(res.q), res.q, mm, deg, binding)


@dataclass(frozen=True)
class RollMove:
    """One move of a roll plan: a ``stroke`` (gripper closed: the tool rolls with the PRA) or a
    ``reset`` (gripper open: the PRA returns while the tool stays)."""

    kind: str  # "stroke" | "reset"
    theta_from: float  # [rad] PRA angle
    theta_to: float
    tool_roll: float  # [rad] roll the tool gains in this move (0 for resets)


@dataclass
class RollPlan:
    total_roll: float  # [rad]
    moves: list[RollMove]

    @property
    def strokes(self) -> list[RollMove]:
        return [m for m in self.moves if m.kind == "stroke"]

    def describe(self) -> list[str]:
        return [f"{m.kind:6s} θ_rot {np.degrees(m.theta_from):7.1f}° → {np.degrees(m.theta_to):7.1f}°"
                + (f"  (tool roll {np.degrees(m.tool_roll):+.1f}°)" if m.kind == "stroke" else "  (released)")
                for m in self.moves]


def plan_roll(total_roll: float, theta_now: float, stroke: tuple[float, float],
              margin: float = np.radians(5.0)) -> RollPlan:
    """Split a tool roll [rad] into equal strokes inside the PRA stroke, with resets between.

    A roll that fits in the travel left from ``theta_now`` is one stroke. Otherwise each stroke
    starts at one end of the usable stroke (``margin`` inside each end stop), and the number of
    strokes is the fewest whose equal share fits the usable span; a reset precedes the first stroke
    if the PRA is not already at its start.

    Raises:
        InputError (naming the argument): a non-numeric or non-finite argument, a negative
            ``margin`` (strokes would run past the end stops), a reversed or empty usable stroke,
            ``theta_now`` outside the stroke, or a roll needing more than ``MAX_ROLL_STROKES`` strokes.
    """
    total_roll, theta_now = lie.as_scalar(total_roll, "total_roll"), lie.as_scalar(theta_now, "theta_now")
    margin = lie.as_scalar(margin, "margin")
    stroke_arr = lie.as_array(stroke, "stroke")
    if stroke_arr.shape != (2,) or not np.all(np.isfinite(stroke_arr)):
        raise InputError(f"stroke must be two finite angles (lo, hi) [rad], got {stroke!r}")
    if margin < 0.0:
        raise InputError(f"margin must be >= 0 rad (a negative one plans past the end stops), got {margin}")
    lo, hi = float(stroke_arr[0]) + margin, float(stroke_arr[1]) - margin
    if hi <= lo:
        raise InputError(f"stroke {stroke!r} less the margin {margin} rad at each end is empty")
    if not stroke_arr[0] <= theta_now <= stroke_arr[1]:
        raise InputError(f"theta_now = {np.degrees(theta_now):.1f}° is outside the stroke")
    s = 1.0 if total_roll >= 0 else -1.0
    amount = abs(total_roll)
    room = (hi - theta_now) if s > 0 else (theta_now - lo)
    if amount <= room + 1e-12:
        return RollPlan(total_roll, [RollMove("stroke", theta_now, theta_now + s * amount, s * amount)])
    span = hi - lo
    if amount / span > MAX_ROLL_STROKES:
        raise InputError(f"total_roll = {total_roll:.6g} rad needs more than {MAX_ROLL_STROKES} strokes of "
                         f"{span:.3g} rad (a roll in degrees passed as radians?)")
    n = int(np.ceil(amount / span - 1e-12))
    share = amount / n
    start = lo if s > 0 else hi
    moves: list[RollMove] = []
    theta = theta_now
    for _ in range(n):
        if abs(theta - start) > 1e-12:
            moves.append(RollMove("reset", theta, start, 0.0))
        end = start + s * share
        moves.append(RollMove("stroke", start, end, s * share))
        theta = end
    return RollPlan(total_roll, moves)
