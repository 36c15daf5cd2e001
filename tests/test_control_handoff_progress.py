"""The PRA hand-off's progress watch (``pra.handoff_rate_deg_s``, beyond the paper): a hand-off whose
arm does not close the roll remainder at the set rate is handed back to the PRA."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.controller import SoftArmController
from qpsoft.control.iterative import IterResult
from qpsoft.control.params import load_control_params
from qpsoft.control.stages import PRAHandoff, StepStatus
from qpsoft.control.stages.cycle import ArmReference, Cycle
from qpsoft.experiments.common import controller_arm
from qpsoft.experiments.tuning import ROLL_GRID, apply_gains, current_gains

DEG = np.radians(1.0)


class RemainderIK:
    """Global IK whose free solve asks the PRA for ``theta_g`` [rad]; the held one keeps θ_rot."""

    def __init__(self, theta_g: float) -> None:
        self.theta_g = theta_g

    def __call__(self, q_n: np.ndarray, T_goal: np.ndarray, hold_rot: bool = False) -> IterResult:
        q = q_n.copy()
        q[0] = q_n[0] if hold_rot else self.theta_g
        return IterResult(q, np.zeros(6), 1, True, "converged")


def decide(h: PRAHandoff, ik: RemainderIK, theta_n: float) -> list[str]:
    """One cycle's hand-off decision at the measured θ_n [rad]: the fallbacks it reports."""
    q_n = np.zeros(21)
    q_n[0] = theta_n
    status = StepStatus(t=0.0)
    h.solve(ik, q_n, np.eye(4), theta_n, False, status)
    h.observe(ik.theta_g, theta_n)
    return status.fallbacks


def test_a_hand_off_whose_arm_does_not_close_the_roll_goes_back_to_the_pra():
    h = PRAHandoff(4 * DEG, rate=0.5 * DEG, window=1.0, period=0.1)  # at least 0.5 deg per 1 s window
    ik = RemainderIK(3 * DEG)  # the roll remainder stays 3 deg: the arm's torsion takes none of it
    assert decide(h, ik, 0.0) == ["pra_handoff"] and h.active
    for _ in range(9):
        assert decide(h, ik, 0.0) == ["pra_handoff"]
    assert decide(h, ik, 0.0) == ["pra_handoff_returned"]  # a window without progress: the PRA's
    assert not h.active and h.returned == pytest.approx(3 * DEG)
    assert decide(h, ik, 1 * DEG) == []  # the rotor has taken less than half of it: still the PRA's
    assert decide(h, ik, 2 * DEG) == [] and h.returned == 0.0  # the PRA step sees it take half ...
    assert decide(h, ik, 2 * DEG) == ["pra_handoff"]  # ... so the 1 deg left is a new hand-off
    h.reset()
    assert h.returned == 0.0 and not h.active


def test_a_hand_off_whose_arm_closes_the_roll_is_kept():
    h = PRAHandoff(4 * DEG, rate=0.5 * DEG, window=1.0, period=0.1)
    ik = RemainderIK(3 * DEG)
    decide(h, ik, 0.0)
    for k in range(30):
        ik.theta_g = max(3 * DEG - 0.1 * DEG * (k + 1), 0.2 * DEG)  # the arm takes 1 deg per s, then 0.2 deg are left
        assert decide(h, ik, 0.0) == ["pra_handoff"]
    assert h.active


def test_the_progress_watch_is_off_at_rate_0_and_set_from_the_model_file():
    h = PRAHandoff(4 * DEG)
    ik = RemainderIK(3 * DEG)
    assert all(decide(h, ik, 0.0) == ["pra_handoff"] for _ in range(100))  # as before: kept while it converges
    p = apply_gains(load_control_params(), {"pra_handoff_rate": 0.1})
    assert p.pra_handoff_rate == pytest.approx(0.1 * DEG)
    assert current_gains(p)["pra_handoff_rate"] == pytest.approx(0.1)
    assert "pra_handoff_rate" in ROLL_GRID and ROLL_GRID["pra_handoff_rate"][0] == 0.0
    ctrl = SoftArmController(controller_arm(), params=replace(p, pra_handoff_window=3.0))
    assert ctrl.stages.pra.handoff.rate == p.pra_handoff_rate
    assert ctrl.stages.pra.handoff.window_cycles == round(3.0 / p.period)


def test_a_held_hand_off_asks_the_arm_to_bend_the_roll():
    h = PRAHandoff(4 * DEG, bending=True)
    ik = RemainderIK(3 * DEG)
    assert decide(h, ik, 0.0) == ["pra_handoff"] and h.holding and h.arm_bends
    h.reset()  # a new goal ...
    ik.theta_g = 10 * DEG  # ... with a large PRA increment: the free IK, the PRA's
    assert decide(h, ik, 0.0) == [] and not h.holding and not h.arm_bends
    off = PRAHandoff(4 * DEG)  # bending 0: as before
    assert decide(off, RemainderIK(3 * DEG), 0.0) == ["pra_handoff"] and off.holding and not off.arm_bends
    p = apply_gains(load_control_params(), {"pra_handoff_bending": 1.0})
    assert SoftArmController(controller_arm(), params=p).stages.pra.handoff.bending


def test_the_arm_step_bends_a_roll_error_through_its_actuated_coordinates():
    ctrl = SoftArmController(controller_arm(), params=load_control_params())
    arm = ctrl.stages.arm
    model = controller_arm()
    q_n = model.q0.copy()
    q_n[[2, 7, 13, 17]] = [0.5, 0.5, 0.5, -0.3]  # a bent posture (θx, θx, θy, θx of segments 1-4 [rad])
    T_arm = model.fk_arm(q_n[1:])
    e = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.02])  # 1.1 deg of roll about the tool axis
    J_arm = arm.jac(q_n)[1][:, 1:]
    achieved = []
    for actuated_only in (False, True):
        arm.reset(np.zeros(12))
        cyc = Cycle(StepStatus(t=0.0), model.fk(q_n), True, model.fk(q_n), 0.0, T_arm, q_n[1:].copy(), q_n)
        arm.step(cyc, ArmReference(e), actuated_only)
        achieved.append(float((J_arm @ (model.J_a @ arm.P))[5]))
    # the torsion-aware step leaves the roll to the unactuated torsion; the actuated step bends it
    assert achieved[1] > 0.0 and achieved[1] > 2.0 * abs(achieved[0])


def test_a_hand_off_suspended_for_a_moving_goal_resumes_once_it_holds_still():
    h = PRAHandoff(4 * DEG, window=1.0, period=0.1, resume=True)
    ik = RemainderIK(2 * DEG)  # the rotor stuck 2 deg from the goal's PRA angle
    T = np.eye(4)
    for k in range(5):  # the goal moves every cycle: the PRA follows it
        h.active, h.suspended = False, True  # PRAController.follow_moving_goal, every cycle
        T = T.copy()
        T[0, 3] = 0.001 * k
        assert decide_at(h, ik, 0.0, T) == []
    for _ in range(9):  # it holds still: not yet a window
        h.active, h.suspended = False, True
        assert decide_at(h, ik, 0.0, T) == []
    h.active, h.suspended = False, True
    assert decide_at(h, ik, 0.0, T) == ["pra_handoff"]  # a window still: regulated as a fixed goal
    off = PRAHandoff(4 * DEG, window=1.0, period=0.1)  # resume 0: suspended until a new goal
    for _ in range(30):
        off.active, off.suspended = False, True
        assert decide_at(off, ik, 0.0, T) == []
    p = apply_gains(load_control_params(), {"pra_handoff_resume": 1.0})
    assert SoftArmController(controller_arm(), params=p).stages.pra.handoff.resume


def decide_at(h: PRAHandoff, ik: RemainderIK, theta_n: float, T_goal: np.ndarray) -> list[str]:
    """:func:`decide` toward the goal pose ``T_goal`` (4×4)."""
    q_n = np.zeros(21)
    q_n[0] = theta_n
    status = StepStatus(t=0.0)
    h.solve(ik, q_n, T_goal, theta_n, False, status)
    return status.fallbacks
