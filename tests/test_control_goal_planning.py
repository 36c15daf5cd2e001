"""Goal planning in the controller (ours) and the paper algorithm's iteration budgets.

* A goal that the per-cycle IK from the estimate q_n cannot reach (a local minimum) is reached from
  the constraint-aware plan found once per goal.
* An unreachable goal is regulated to the nearest reachable pose and flagged.
* The paper algorithm plans nothing (its IK starts from q_n), and its small-step estimation converges
  at the initial pose within its budget, reporting the residual.
"""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController
from qpsoft.control.planning import plan_target
from qpsoft.experiments.common import INITIAL_POSE
from qpsoft.robots.hpn import TORSION_IDX, HPNArm
from qpsoft.sim.hpn_plant import make_plant
from sampling import sample_feasible_configs


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def stalling_case(arm: HPNArm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q_n with estimated torsion, inputs P, goal pose) where the IK from q_n stalls > 20 mm off:
    the first such pair of seeded feasible configurations (a local minimum is common: about one pair
    in ten; 40 pairs are searched so that a changed model still yields a case)."""
    qs = sample_feasible_configs(arm, 80, seed=11, shrink=0.95)
    rng = np.random.default_rng(0)
    ik = SoftArmController(arm).stages.global_ik
    for i in range(0, 80, 2):
        q_n = qs[i].copy()
        P = np.linalg.lstsq(arm.J_a, q_n[1:] - arm.q0[1:], rcond=None)[0]
        q_n[TORSION_IDX] = rng.uniform(-0.3, 0.3, len(TORSION_IDX))
        T_goal = arm.fk(qs[i + 1])
        ik.new_goal()
        res = ik.solve(q_n, T_goal, P)  # no plan yet: from q_n only
        if not res.converged and res.error_mm_deg[0] > 20.0:
            return q_n, P, T_goal
    raise AssertionError("no IK from q_n stalled on 40 seeded pairs: the premise of this test is gone")


def test_the_planned_seed_reaches_a_goal_where_the_ik_from_q_n_stalls(arm: HPNArm) -> None:
    q_n, P, T_goal = stalling_case(arm)
    ik = SoftArmController(arm).stages.global_ik
    assert ik is not None and ik.planning
    from_q_n = ik.solve(q_n, T_goal, P)
    assert not from_q_n.converged and from_q_n.error_mm_deg[0] > 20.0  # the local minimum
    plan = ik.planned_goal(q_n, T_goal)
    assert plan.reachable
    planned = ik.solve(q_n, T_goal, P)
    assert planned.converged and "planned seed" in planned.status
    assert planned.error_mm_deg[0] < 1e-2


def test_the_plan_is_found_once_per_goal(arm: HPNArm) -> None:
    ik = SoftArmController(arm).stages.global_ik
    assert ik is not None
    T = arm.fk(sample_feasible_configs(arm, 1, seed=2)[0])
    first = ik.planned_goal(arm.q0, T)
    assert ik.planned_goal(arm.q0, T) is first
    ik.new_goal()
    assert ik.plan is None


def run_steps(ctrl: SoftArmController, T_goal: np.ndarray, n: int) -> list:
    plant = make_plant("nominal")
    plant.reset()
    ctrl.reset()
    ctrl.set_goal(T_goal)
    out = []
    for _ in range(n):
        cmd = ctrl.step(plant.measure())
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(ctrl.params.period)
        out.append(cmd.status)
    return out


def test_an_unreachable_goal_goes_to_the_nearest_pose_flagged(arm: HPNArm) -> None:
    T_far = lie.pose_from_user([0.0, 450.0, 1200.0, -90.0, 0.0, 0.0])  # 0.9 m above the start: out of reach
    ctrl = SoftArmController(arm, preset="full")
    status = run_steps(ctrl, T_far, 2)
    assert all(s.goal_unreachable and "goal_unreachable" in s.flags() for s in status)
    plan = ctrl.stages.global_ik.plan
    assert plan is not None and not plan.reachable and plan.error_mm > 100.0
    # the IK regulates to the nearest reachable pose: its residual is to that pose, not to the request
    assert status[-1].ik_residual_mm < 1.0


def test_the_paper_algorithm_does_not_plan(arm: HPNArm) -> None:
    T_far = lie.pose_from_user([0.0, 450.0, 1200.0, -90.0, 0.0, 0.0])
    ctrl = SoftArmController(arm, preset="full", algorithm="paper")
    assert not ctrl.stages.global_ik.planning
    status = run_steps(ctrl, T_far, 1)
    assert not status[0].goal_unreachable and ctrl.stages.global_ik.plan is None


def test_paper_estimation_converges_at_the_initial_pose_and_reports_its_residual(arm: HPNArm) -> None:
    """The paper's small step from q0 with its own budget reaches the 1 µm threshold (the model file's
    general cap of 60 iterations would stop it ~1 mm short)."""
    ctrl = SoftArmController(arm, algorithm="paper")
    assert ctrl.est_settings.step_size == pytest.approx(0.1) and ctrl.jac.kind == "fd"
    q = plan_target(arm, lie.pose_from_user(INITIAL_POSE), restarts=0).q
    res = ctrl.estimate(arm.fk_arm(q[1:]))
    assert res.converged and res.iterations > 60
    assert res.error_mm_deg[0] <= ctrl.est_settings.tol_pos * 1e3
    status = run_steps(ctrl, lie.pose_from_user(INITIAL_POSE), 1)[0]
    assert status.estimation_converged
    assert status.estimation_residual_mm <= ctrl.est_settings.tol_pos * 1e3 * 1.01
    assert status.ik_converged and status.ik_residual_mm <= ctrl.ik_settings.tol_pos * 1e3 * 1.01
