"""Tracking a time-indexed roll (seed 000 Fig. 9): the moving goal, the PRA rate feed-forward and
the arm reference feed-forward of the ``qpsoft`` algorithm, and that the ``paper`` algorithm has none
of them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController
from qpsoft.control.params import load_control_params
from qpsoft.control.stages import FrictionFeedForward, PRAController, PRAHandoff, RateFeedForward, StepStatus
from qpsoft.control.stages.pra import BreakawayKick
from qpsoft.errors import InputError
from qpsoft.experiments import fig9_roll, roll
from qpsoft.experiments.common import INITIAL_POSE, controller_arm
from qpsoft.experiments.tuning import ROLL_GRID, apply_gains, current_gains

PERIOD = 0.1


@pytest.fixture(scope="module")
def arm():
    return controller_arm()


def test_rate_feedforward_follows_the_goal_direction_and_fades_when_it_stops(arm):
    pra = arm.params.pra
    ff = RateFeedForward(torque=0.25, band=np.radians(1.0), smoothing=5.0, period=PERIOD)
    theta = 0.0
    for _ in range(60):  # a goal moving at +3 deg/s
        theta += np.radians(3.0) * PERIOD
        d = ff.direction(theta)
    assert d == pytest.approx(np.tanh(3.0), rel=1e-3)
    assert ff.differential(d, pra) == pytest.approx(0.25 / pra.k_tau * d)
    for _ in range(60):  # the goal stops: the aid fades out
        d = ff.direction(theta)
    assert abs(d) < 1e-3
    ff.reset()
    assert ff.direction(-1.0) == 0.0  # no rate known from a single angle


def test_a_moving_goal_keeps_the_rotor_pushed_along_even_when_it_is_ahead(arm):
    params = load_control_params()
    pra = PRAController(arm.params.pra, params, None, None, FrictionFeedForward(0.2, np.radians(0.5)),
                        RateFeedForward(0.3, np.radians(1.0), 5.0, PERIOD))
    pra.reset(np.array([arm.params.pra.bias] * 2))
    pra.step(0.0, 0.0, StepStatus(t=0.0), 0.0)
    assert pra.p_pra_cmd[0] == pra.p_pra_cmd[1]  # a fixed goal: no rate feed-forward
    pra.follow_moving_goal()
    theta_g = 0.0
    for _ in range(40):
        theta_g += np.radians(3.0) * PERIOD
        # the rotor is 1 deg ahead of its reference: the error feed-forward alone would brake it
        pra.step(theta_g, theta_g + np.radians(1.0), StepStatus(t=0.0), theta_g)
    diff = pra.p_pra_cmd[0] - pra.p_pra_cmd[1]
    state = pra.p_pra[0] - pra.p_pra[1]
    # sent minus PID state: the kinetic friction in the direction of the goal's motion, the error's blended out
    assert diff - state == pytest.approx(0.3 / arm.params.pra.k_tau * np.tanh(3.0), rel=0.02)


def test_a_rotor_stuck_far_from_its_reference_is_kicked_with_the_breakaway_torque(arm):
    pra = arm.params.pra
    kick = BreakawayKick(torque=0.4, min_error=np.radians(2.0), still=np.radians(0.5), window=1)
    assert kick.differential(np.radians(-5.0), 0.0, pra) == pytest.approx(-0.4 / pra.k_tau)  # stuck, far
    assert kick.differential(np.radians(1.0), 0.0, pra) is None  # near its reference: no kick
    assert kick.differential(np.radians(5.0), np.radians(2.0), pra) is None  # it moved 2 deg: sliding
    assert kick.differential(np.radians(5.0), np.radians(2.1), pra) == pytest.approx(0.4 / pra.k_tau)
    # over a 3-cycle window a rotor crawling 0.3 deg a cycle (a 3 deg/s roll) is sliding, not stuck
    crawl = BreakawayKick(torque=0.4, min_error=np.radians(2.0), still=np.radians(0.5), window=3)
    kicks = [crawl.differential(np.radians(3.0), np.radians(0.3 * k), pra) for k in range(8)]
    assert kicks[0] is not None and all(k is None for k in kicks[2:])
    status = StepStatus(t=0.0)
    ctrl = PRAController(pra, load_control_params(), None, None, FrictionFeedForward(0.2, np.radians(0.5)), None,
                         BreakawayKick(0.4, np.radians(2.0), np.radians(0.5)))
    ctrl.reset(np.array([pra.bias] * 2))
    ctrl.step(np.radians(10.0), 0.0, status)
    sent = ctrl.p_pra_cmd[0] - ctrl.p_pra_cmd[1]
    assert sent == pytest.approx(0.4 / pra.k_tau)  # the breakaway torque, whatever the PID state holds
    assert "pra_breakaway_kick" in status.fallbacks


def test_the_handoff_is_suspended_while_the_goal_moves_and_back_on_a_new_goal(arm):
    params = load_control_params()
    handoff = PRAHandoff(np.radians(4.0))
    pra = PRAController(arm.params.pra, params, handoff, None, None)
    calls = []

    def solve(q_n, T_goal, hold_rot=False):
        calls.append(hold_rot)
        return SimpleNamespace(q=np.concatenate([[q_n[0] + np.radians(1.0)], q_n[1:]]), converged=True,
                               residual=np.zeros(6))

    q_n = np.zeros(21)
    handoff.solve(solve, q_n, np.eye(4), 0.0, False, StepStatus(t=0.0))
    assert calls == [False, True]  # a 1 deg PRA increment is handed to the arm
    pra.follow_moving_goal()
    calls.clear()
    handoff.solve(solve, q_n, np.eye(4), 0.0, False, StepStatus(t=0.0))
    assert calls == [False]  # a moving goal's per-cycle increment is the PRA's
    pra.new_goal()
    calls.clear()
    handoff.solve(solve, q_n, np.eye(4), 0.0, False, StepStatus(t=0.0))
    assert calls == [False, True]


def test_arm_feedforward_is_the_reference_increment_only_while_the_goal_moves(arm):
    ctrl = SoftArmController(arm, params=apply_gains(load_control_params(), {"arm_rate_ff": 0.5}))
    step = ctrl.stages.arm
    T_n = arm.fk_arm(arm.q0[1:])
    cyc = SimpleNamespace(T_n_arm=T_n)
    T_d0 = T_n @ lie.transform(lie.rot_z(0.02), [0.01, 0.0, 0.0])
    T_d1 = T_d0 @ lie.transform(lie.rot_z(0.01), [0.0, 0.002, 0.0])
    e0, e1 = lie.pose_error_unchecked(T_n, T_d0), lie.pose_error_unchecked(T_n, T_d1)
    assert np.all(step._feedforward(cyc, e0) == 0.0) and np.all(step._feedforward(cyc, e1) == 0.0)  # fixed goal
    step.follow_moving_goal()
    step._feedforward(cyc, e0)
    ff = step._feedforward(cyc, e1)
    assert ff == pytest.approx(0.5 * (e1 - e0), abs=1e-12)
    step.new_goal()
    assert np.all(step._feedforward(cyc, e1) == 0.0)


def test_the_paper_algorithm_has_no_tracking_aids(arm):
    ctrl = SoftArmController(arm, algorithm="paper", jacobian="analytic")
    st = ctrl.stages
    assert st.pra.rate is None and st.pra.friction is None and st.pra.handoff is None and st.pra.kick is None
    assert st.arm.rate_ff == 0.0
    ours = SoftArmController(arm)
    assert ours.stages.pra.rate is not None and ours.stages.arm.rate_ff > 0.0


def test_move_goal_needs_a_goal_and_keeps_the_synchronisation(arm):
    ctrl = SoftArmController(arm)
    T0 = lie.pose_from_user(INITIAL_POSE)
    with pytest.raises(InputError):
        ctrl.move_goal(T0)
    ctrl.set_goal(T0)
    pbks = ctrl.pbks
    pbks.reset(arm.q0[1:], 0.0)
    state = pbks.state
    ctrl.move_goal(roll.rolled(T0, 1.0))
    assert pbks.state is state and ctrl.T_goal == pytest.approx(roll.rolled(T0, 1.0))


def test_the_roll_tuning_grid_is_in_the_model_file():
    gains = current_gains(load_control_params())
    for name, values in ROLL_GRID.items():
        assert gains[name] in values  # the written value is one the tuning script chose from


def test_fig9_default_reference_moves_every_cycle():
    cfg = fig9_roll.RollConfig()
    assert cfg.step_deg == 0.0
    with pytest.raises(InputError):
        fig9_roll.RollConfig(step_deg=-1.0)


def test_a_continuous_roll_moves_the_goal_every_cycle_and_holds_it_as_a_fixed_goal():
    """The hold after a continuous roll is a fixed goal (set_goal), so the controller regulates it as one
    (hand-off back, moving-goal aids off) instead of tracking a goal that no longer moves."""
    calls: list[tuple[str, float]] = []
    T_base = lie.pose_from_user(INITIAL_POSE)

    class Ctrl:
        params = SimpleNamespace(period=PERIOD)

        def set_goal(self, T):
            calls.append(("set", roll.roll_and_tilt(T_base, T)[0]))

        def move_goal(self, T):
            calls.append(("move", roll.roll_and_tilt(T_base, T)[0]))

        def step(self, m):
            return SimpleNamespace(status=SimpleNamespace(flags=lambda: ""))

    class Plant:
        t = 0.0

        def measure(self):
            return None

        def command(self, cmd):
            pass

        def advance(self, h, **_):
            self.t += h

        def truth(self):
            return SimpleNamespace(t=self.t, T_world_ee=T_base, theta_rot=0.0)

    tr = roll.track_roll(Ctrl(), Plant(), T_base, 0.0, 3.0, 6.0, step_deg=0.0, hold_s=0.3)
    assert [c[0] for c in calls] == ["set"] + ["move"] * 4 + ["set"]  # 5 moving cycles, then the hold
    assert [round(c[1], 6) for c in calls] == [0.6, 1.2, 1.8, 2.4, 3.0, 3.0]
    assert tr.t.size == 8 and np.all(tr.phi_ref_deg[5:] == 3.0)
