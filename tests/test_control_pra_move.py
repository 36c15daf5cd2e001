"""The start of a large PRA move (seed 000 Fig. 8): the breakaway kick on a move's first breakaway
only, the slip release and the hand-off that wait for the rotor's arrival at the goal's PRA angle;
none is part of the ``paper`` algorithm."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.controller import SoftArmController
from qpsoft.control.params import load_control_params
from qpsoft.control.stages import PRAController, SlipRelease, StepStatus
from qpsoft.control.iterative import IterResult
from qpsoft.control.stages.pra import BreakawayKick, PRAHandoff
from qpsoft.experiments.common import controller_arm
from qpsoft.experiments.tuning import ROLL_GRID, apply_gains, current_gains


@pytest.fixture(scope="module")
def arm():
    return controller_arm()


def kick(once: bool) -> BreakawayKick:
    return BreakawayKick(torque=0.4, min_error=np.radians(2.0), still=np.radians(0.5), window=1, once_per_goal=once)


def test_the_kick_fires_once_per_goal_not_while_regulating(arm):
    pra = arm.params.pra
    once, every = kick(True), kick(False)
    # stuck 10 deg short, breaks free (slides 3 deg), sticks again 4 deg short, later noise at rest
    angles = [0.0, 0.0, 3.0, 6.0, 6.0, 6.0]
    errors = [10.0, 10.0, 7.0, 4.0, 4.0, 4.0]
    fired_once = [once.differential(np.radians(e), np.radians(a), pra) is not None for a, e in zip(angles, errors)]
    fired_every = [every.differential(np.radians(e), np.radians(a), pra) is not None for a, e in zip(angles, errors)]
    assert fired_once == [True, True, False, False, False, False]  # the first breakaway only
    assert fired_every == [True, True, False, False, True, True]  # whenever stuck
    ctrl = PRAController(pra, load_control_params(), None, None, None, None, once)
    ctrl.new_goal()  # a new goal arms it again
    assert once.armed and once.differential(np.radians(10.0), 0.0, pra) is not None


def test_noise_at_rest_near_the_reference_does_not_disarm_the_kick(arm):
    pra = arm.params.pra
    k = kick(True)
    for a in (0.0, 0.6, 0.0, 0.6):  # 0.6 deg jumps of the measured angle while |e| < 2 deg
        assert k.differential(np.radians(1.0), np.radians(a), pra) is None
    assert k.armed
    k.differential(np.radians(8.0), np.radians(0.6), pra)  # the goal asks for a move: still stuck
    assert k.differential(np.radians(8.0), np.radians(0.6), pra) is not None


def test_the_controller_sets_the_kick_mode_from_the_model_file(arm):
    params = replace(load_control_params(), pra_kick=0.45, pra_kick_once_per_goal=1.0)
    assert SoftArmController(arm, params=params).stages.pra.kick.once_per_goal
    params = replace(params, pra_kick_once_per_goal=0.0)
    assert not SoftArmController(arm, params=params).stages.pra.kick.once_per_goal


def breakaway(ctrl: PRAController, bias: float, theta_g: float | None) -> list[str]:
    """A rotor breaking free toward θ_d = 0.05 rad (0.04 rad in one cycle); its second cycle's fallbacks."""
    ctrl.reset(np.array([bias + 2e4, bias - 2e4]))
    ctrl.step(0.05, 0.0, StepStatus(t=0.0), theta_g)
    second = StepStatus(t=0.1)
    ctrl.step(0.05, 0.04, second, theta_g)
    return second.fallbacks


def test_the_slip_release_waits_for_the_rotor_to_reach_the_goal_angle(arm):
    pra, base = arm.params.pra, load_control_params()
    slip = SlipRelease(base.pra_slip_threshold, base.pra_slip_lookahead)
    ctrl = PRAController(pra, replace(base, pra_slip_arrival=np.radians(2.0)), None, slip, None)
    assert "pra_slip_release" not in breakaway(ctrl, pra.bias, theta_g=np.radians(60.0))  # mid-move: kept
    assert "pra_slip_release" in breakaway(ctrl, pra.bias, theta_g=0.05)  # at the goal's angle: released
    ctrl.reset(np.array([pra.bias] * 2))
    ctrl.step(0.0, 0.0, StepStatus(t=0.0), 0.01)  # arrived ...
    assert not ctrl.in_move
    ctrl.step(0.0, 0.0, StepStatus(t=0.1), np.radians(60.0))  # ... and stays so until a new goal
    assert not ctrl.in_move
    ctrl.new_goal()
    assert ctrl.in_move
    ctrl.follow_moving_goal()  # a moving goal is tracked, not reached
    assert not ctrl.in_move
    off = PRAController(pra, replace(base, pra_slip_arrival=0.0), None, SlipRelease(base.pra_slip_threshold,
                                                                                    base.pra_slip_lookahead), None)
    assert "pra_slip_release" in breakaway(off, pra.bias, theta_g=np.radians(60.0))  # 0: as before


def test_the_paper_algorithm_has_neither_aid(arm):
    params = apply_gains(load_control_params(), {"pra_kick": 0.45, "pra_kick_once_per_goal": 1.0,
                                                 "pra_slip_arrival": 5.0})
    st = SoftArmController(arm, params=params, algorithm="paper", jacobian="analytic").stages
    assert st.pra.kick is None and st.pra.slip is None  # the arrival setting has no release to delay


def test_the_roll_grid_tunes_both_settings_in_file_units():
    assert {"pra_slip_arrival", "pra_kick_once_per_goal"} <= set(ROLL_GRID)
    p = apply_gains(load_control_params(), {"pra_slip_arrival": 5.0})
    assert p.pra_slip_arrival == pytest.approx(np.radians(5.0))
    assert current_gains(p)["pra_slip_arrival"] == pytest.approx(5.0)


class FakeIK:
    """Global IK that asks the PRA for ``theta_g`` [rad] (free) or holds it (``hold_rot``); records calls."""

    def __init__(self, theta_g: float) -> None:
        self.theta_g, self.calls = theta_g, []

    def __call__(self, q_n: np.ndarray, T_goal: np.ndarray, hold_rot: bool = False) -> IterResult:
        self.calls.append(hold_rot)
        q = q_n.copy()
        q[0] = q_n[0] if hold_rot else self.theta_g
        return IterResult(q, np.zeros(6), 1, True, "converged")


def handed_off(h: PRAHandoff, theta_n: float, theta_g: float) -> bool:
    """One hand-off decision at the measured θ_n for a free-IK θ_g [rad]: did the arm take it?"""
    q_n = np.zeros(21)
    q_n[0] = theta_n
    status = StepStatus(t=0.0)
    h.solve(FakeIK(theta_g), q_n, np.eye(4), theta_n, False, status)
    return "pra_handoff" in status.fallbacks


def test_the_hand_off_waits_for_a_new_goals_rotor_to_arrive(arm):
    two, deg = np.radians(2.0), np.radians(1.0)
    h = PRAHandoff(np.radians(4.0), arrival=two)
    assert not handed_off(h, 0.0, 30 * deg)  # a new goal's large PRA move (30 deg) ...
    h.observe(30 * deg, 27 * deg)
    assert h.deferred and not handed_off(h, 27 * deg, 30 * deg)  # ... stuck 3 deg short: still the PRA's
    h.observe(30 * deg, 29 * deg)  # it has come within 2 deg
    assert not h.deferred and handed_off(h, 29 * deg, 30 * deg)  # small increments: the arm's
    h.reset()  # a new goal: wait again ...
    assert h.deferred
    assert handed_off(h, 0.0, 3 * deg) and not h.deferred  # ... unless its PRA move is small from the start
    off = PRAHandoff(np.radians(4.0))  # arrival 0: as before
    assert not off.deferred and handed_off(off, 0.0, 3 * deg)
    # the controller sets it from the model file
    params = replace(load_control_params(), pra_handoff_arrival=two)
    ctrl = SoftArmController(arm, params=params)
    assert ctrl.stages.pra.handoff.arrival == two and ctrl.stages.pra.handoff.deferred
    pra = ctrl.stages.pra
    pra.step(0.0, 0.0, StepStatus(t=0.0), np.radians(0.5))  # the PRA step reports the arrival
    assert not pra.handoff.deferred
    assert SoftArmController(arm, params=params, algorithm="paper", jacobian="analytic").stages.pra.handoff is None
