"""Global IK in the actuated subspace (Sec. IV-A.1, Eq. 9): the goal configuration q_g.

Reinitialised every cycle from q_n (the paper's), or, with goal planning (beyond the paper), from the
goal configuration that :func:`~qpsoft.control.planning.plan_target` finds once per new goal by a
constraint-aware multi-start search: a cycle whose IK from q_n stalls in a local minimum near the
estimate starts again from the plan, and an unreachable goal is replaced by the nearest reachable
pose (flag ``goal_unreachable``). ``method`` is ``"pinv"`` (the paper's small-step
pseudoinverse), ``"qp:<solver>"`` (bounded steps: configuration limits hold at every iterate) or
``"nlp:<solver>"`` (the whole problem at once). The bounded forms take their limits from the
pressure headroom left by the applied pressures (``"actuation"``) or from the model (``"model"``);
with actuation limits a bounded solve that does not converge gets the model limits' second opinion.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...robots.hpn import ConfigLimits, HPNArm
from ..iterative import IterResult, JacobianSource, PoseNLP, StepProblem, parse_method, solve_small_steps
from ..params import IterativeSettings
from ..planning import TargetPlan, plan_target
from ..presets import IK_LIMITS, check_choice
from .cycle import Cycle, StepStatus


class IKSolve(Protocol):
    """``solve(q_n, T_goal, hold_rot=False)``: one global IK solve (the controller's ``global_ik``)."""

    def __call__(self, q_n: np.ndarray, T_goal: np.ndarray, hold_rot: bool = False) -> IterResult: ...


class Handoff(Protocol):
    """A stiction aid that may re-solve global IK with θ_rot held (see :class:`~.pra.PRAHandoff`)."""

    def solve(self, solve: IKSolve, q_n: np.ndarray, T_goal: np.ndarray, theta_n: float, arm_saturated: bool,
              status: StepStatus) -> IterResult: ...


STALL_SCORE = 1.0  # [mm + deg] an unconverged IK ending farther than this is stalled: try the plan


@dataclass
class Goal:
    """The goal configuration of one cycle."""

    q: np.ndarray  # q_g (21,)
    theta: float  # θ_g, q_g[0] clipped to the PRA stroke [rad]


def ik_score(res: IterResult) -> float:
    """Weighted residual for comparing IK results: mm + deg."""
    mm, deg = res.error_mm_deg
    return mm + deg


class GlobalIK:
    """Eq. (9) solved from q_n every cycle.

    Args:
        arm: controller model.
        jac: FK + Jacobian source shared by the stages.
        settings: iteration settings (α, thresholds, cap).
        method: ``"pinv"``, ``"qp:<solver>"`` or ``"nlp:<solver>"``.
        limits: ``"actuation"`` or ``"model"`` (bounded forms only).
        warm_start: start from the previous cycle's q_g (torsion from q_n), beyond the paper.
        rotation_weight: [m/rad] orientation weight of the bounded forms.
        regularization: step regularisation of the bounded forms.
        plan: plan the goal configuration once per new goal and seed every cycle's IK from it.
        weight: the ``pinv`` step's metric diagonal (21,) (:func:`~..iterative.pinv_metric`; ``None``: W = I).
    """

    def __init__(self, arm: HPNArm, jac: JacobianSource, settings: IterativeSettings, method: str,
                 limits: str, warm_start: bool, rotation_weight: float, regularization: float,
                 plan: bool = False, weight: np.ndarray | None = None) -> None:
        self.method = parse_method(method)  # parsed (and the solver checked) once, not per cycle
        self.kind, self.solver = self.method
        check_choice(limits, IK_LIMITS, "ik_limits")
        self.arm, self.jac, self.settings = arm, jac, settings
        self.limits_kind, self.warm_start = limits, warm_start
        self.rotation_weight, self.regularization = rotation_weight, regularization
        self.weight = weight
        # the NLP is built on the constraint matrix; 'actuation' limits share it and change only h
        self.model_limits = arm.configuration_limits()
        self.limits = (arm.actuation_limits(arm.q0, np.zeros(12)) if limits == "actuation"
                       else self.model_limits)
        self.free = arm.torsion_mask.copy()
        self.free_hold = self.free.copy()
        self.free_hold[0] = 0.0
        self.nlp, self.nlp_hold = (
            (PoseNLP(arm, free, self.limits, self.solver, rotation_weight, regularization)
             for free in (self.free, self.free_hold)) if self.kind == "nlp" else (None, None))
        self.q_g_prev: np.ndarray | None = None
        self.planning = plan
        self.plan: TargetPlan | None = None  # this goal's plan (None: not planned yet)

    def __repr__(self) -> str:
        method = "pinv" if self.kind == "pinv" else f"{self.kind}:{self.solver}"
        return (f"GlobalIK(method={method!r}, limits={self.limits_kind!r}, warm_start={self.warm_start}, "
                f"plan={self.planning})")

    def new_goal(self) -> None:
        """Drop the warm start and the plan of the previous goal."""
        self.q_g_prev = None
        self.plan = None

    def planned_goal(self, q_n: np.ndarray, T_goal: np.ndarray) -> TargetPlan:
        """This goal's plan, found once from q_n (21,) toward ``T_goal`` (4×4 world [m])."""
        if self.plan is None:
            self.plan = plan_target(self.arm, T_goal, q_start=q_n, rotation_weight=self.rotation_weight)
        return self.plan

    def limits_at(self, q_n: np.ndarray, P: np.ndarray) -> ConfigLimits:
        """The bounded IK's limits this cycle, from q_n (21,) and the applied inputs P (12,) [Pa]."""
        if self.limits_kind == "actuation":
            return self.arm.actuation_limits(q_n, P)
        return self.model_limits

    def _seeds(self, q_n: np.ndarray, free: np.ndarray) -> Iterator[np.ndarray]:
        """Where this cycle's IK may start, in order: q_n (the paper's) or, warm-started, the free
        coordinates of the previous q_g; then, with a plan, the plan's free coordinates. The others
        (torsion, a held θ_rot) always come from q_n. Each seed is formed when it is asked for."""
        yield q_n if (not self.warm_start or self.q_g_prev is None) else np.where(free > 0, self.q_g_prev, q_n)
        if self.plan is not None:
            yield np.where(free > 0, self.plan.q, q_n)

    def solve(self, q_n: np.ndarray, T_goal: np.ndarray, P: np.ndarray, hold_rot: bool = False) -> IterResult:
        """q_g from q_n (21,) toward ``T_goal`` (4×4 world [m]); ``hold_rot`` keeps θ_rot at q_n[0].

        A start that does not converge (a local minimum near the estimate) is followed by the next
        seed (the plan); the best result is returned."""
        if self.nlp is not None:
            nlp = self.nlp_hold if hold_rot else self.nlp
            return nlp.solve(q_n, T_goal, self.settings, self.limits_at(q_n, P))
        free = self.free_hold if hold_rot else self.free
        best: IterResult | None = None
        for k, q_init in enumerate(self._seeds(q_n, free)):
            res = self._solve_from(q_init, q_n, T_goal, P, free)
            if k > 0:
                res.status = f"{res.status} (planned seed)"
            if best is None or ik_score(res) < ik_score(best):
                best = res
            if best.converged or ik_score(best) < STALL_SCORE:
                break  # converged, or only short of the thresholds: not a local minimum to escape
        assert best is not None
        return best

    def _solve_from(self, q_init: np.ndarray, q_n: np.ndarray, T_goal: np.ndarray, P: np.ndarray,
                    free: np.ndarray) -> IterResult:
        """One small-step solve from ``q_init`` (bounded: the model limits' second opinion)."""
        if self.kind == "pinv":
            return solve_small_steps(self.jac, q_init, T_goal, StepProblem(free, weight=self.weight), self.settings)
        res = solve_small_steps(self.jac, q_init, T_goal, self._bounded(free, self.limits_at(q_n, P)), self.settings)
        if not res.converged and self.limits_kind == "actuation":
            # the estimate q_n is one of many configurations with the measured pose, so its pressure
            # headroom can be too strict: the model's absolute limits are the second opinion
            alt = solve_small_steps(self.jac, q_init, T_goal, self._bounded(free, self.model_limits),
                                    self.settings)
            if ik_score(alt) < ik_score(res):
                alt.status = f"{alt.status} (model limits)"
                return alt
        return res

    def _bounded(self, free: np.ndarray, limits: ConfigLimits) -> StepProblem:
        """The bounded step problem over ``free`` within ``limits``."""
        return StepProblem(free, self.method, limits, self.rotation_weight, self.regularization)

    def _goal_ik(self, cyc: Cycle, T_goal: np.ndarray, solve: IKSolve, handoff: Handoff | None,
                 arm_saturated: bool) -> IterResult:
        """This cycle's IK toward ``T_goal``, through the PRA hand-off when there is one."""
        if handoff is not None:
            return handoff.solve(solve, cyc.q_n, T_goal, cyc.theta_n, arm_saturated, cyc.status)
        return solve(cyc.q_n, T_goal)

    def goal(self, cyc: Cycle, solve: IKSolve, handoff: Handoff | None, arm_saturated: bool) -> Goal:
        """This cycle's q_g and θ_g, through the PRA hand-off when there is one."""
        status = cyc.status
        plan = self.planned_goal(cyc.q_n, cyc.T_goal) if self.planning else None
        ik = self._goal_ik(cyc, cyc.T_goal, solve, handoff, arm_saturated)
        binding: list[str] = []
        if plan is not None and not plan.reachable and not ik.converged:
            # neither the plan nor this cycle's IK reaches the goal: regulate to the nearest reachable
            # pose instead, saying what binds there
            status.goal_unreachable = True
            ik, binding = self._goal_ik(cyc, plan.T_nearest, solve, handoff, arm_saturated), plan.binding
        status.ik_status, status.ik_iters, status.ik_converged = ik.status, ik.iterations, ik.converged
        status.ik_residual_mm, status.ik_residual_deg = ik.error_mm_deg
        self.q_g_prev = ik.q.copy() if ik.converged else None
        status.ik_binding = ik.binding or binding
        lo, hi = self.arm.params.pra.stroke
        theta_g = float(min(max(float(ik.q[0]), lo), hi))  # np.clip of one float, the same value
        status.theta_d_clipped = theta_g != ik.q[0]
        return Goal(ik.q, theta_g)

