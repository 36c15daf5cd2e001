"""The controller's stages one at a time: the pass-through synchronizer, the incremental reference,
the task step limit, each stiction aid on its own, and the paper algorithm in closed loop."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController, get_preset
from qpsoft.control.iterative import IterResult
from qpsoft.control.params import ControlParams, load_control_params
from qpsoft.control.presets import PRASpec
from qpsoft.control.runner import run_closed_loop
from qpsoft.control.stages import (FrictionFeedForward, Goal, IncrementalReference, PassThrough, PRAController,
                                   PRAHandoff, SlipRelease, StepStatus, limit_task_step)
from qpsoft.control.stages.arm import deadband
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim.hpn_plant import make_plant

T_INITIAL = lie.pose_from_user([0.0, 450.0, 300.0, -90.0, 0.0, 0.0])
# the nominal plant's PRA is a frictionless static spring (as in test_control_closed_loop)
NOMINAL_PRA = {"pra_kp": 0.05e6, "pra_ki": 0.12e6, "pra_kd": 0.0, "pra_friction_ff": 0.0, "pra_handoff": 0.0,
               "pra_slip_threshold": 0.0}


def nominal_params() -> ControlParams:
    """Packaged settings with the PRA loop of the nominal plant's static PRA; the paper algorithm runs
    with the same gains here (its own, chosen on the default plant's dynamic PRA, are not for this plant)."""
    p = replace(load_control_params(), **NOMINAL_PRA)
    return replace(p, paper_gains=p.gains("qpsoft"))


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@pytest.fixture(scope="module")
def params() -> ControlParams:
    return load_control_params()


def a_cycle(arm: HPNArm, theta_n: float = 0.4, goal_fresh: bool = True):
    """The estimator's cycle for the pose of a feasible configuration, and that configuration."""
    P = np.tile([2.0e4, -1.0e4, 1.2e5], 4)
    q = arm.full_q(arm.q_arm_from_inputs(P), theta_n)
    ctrl = SoftArmController(arm)
    cyc = ctrl.stages.estimator.cycle(arm.fk(q), theta_n, T_INITIAL, goal_fresh, StepStatus(t=0.0))
    return cyc, q


# ----------------------------------------------------------------------------- synchronizers
def test_pass_through_gives_q_d_equal_to_q_g(arm: HPNArm) -> None:
    cyc, q = a_cycle(arm)
    q_g = q + 0.01
    sync = PassThrough(arm)
    q_d, theta_d = sync.targets(cyc, Goal(q_g, 0.3))
    np.testing.assert_array_equal(q_d, q_g[1:])
    assert theta_d == 0.3
    ref = sync.reference(cyc, Goal(q_g, 0.3))
    np.testing.assert_array_equal(ref.e, lie.pose_error_unchecked(cyc.T_n_arm, arm.fk_arm(q_g[1:])))
    assert not ref.through_rotor
    assert sync.rotor_reference(cyc, 0.123) == 0.3  # the arm step's θ_rot share is not used


def test_incremental_reference_integrates_the_rotor_share_inside_the_stroke(arm: HPNArm) -> None:
    cyc, _ = a_cycle(arm, theta_n=0.4)
    sync = IncrementalReference(arm)
    ref = sync.reference(cyc, None)
    assert ref.through_rotor
    np.testing.assert_array_equal(ref.e, lie.pose_error_unchecked(cyc.T_n, cyc.T_goal))
    assert sync.rotor_reference(cyc, 0.05) == pytest.approx(0.45)
    assert not cyc.status.theta_d_clipped
    hi = arm.params.pra.stroke[1]
    assert sync.rotor_reference(cyc, 10.0) == hi and cyc.status.theta_d_clipped
    later, _ = a_cycle(arm, theta_n=0.4, goal_fresh=False)
    sync.reference(later, None)
    assert sync.theta_ref == hi  # carried across cycles toward the same goal
    sync.new_goal()
    sync.reference(later, None)
    assert sync.theta_ref == 0.4  # a new goal restarts from the measured angle


def test_task_step_limit_scales_the_whole_step() -> None:
    v = np.array([0.03, 0.04, 0.0, 0.0, 0.0, 0.2])
    out, limited = limit_task_step(v, 0.025, 1.0)
    assert limited and np.linalg.norm(out[:3]) == pytest.approx(0.025)
    np.testing.assert_allclose(out[[0, 1, 5]], 0.5 * v[[0, 1, 5]])
    same, limited = limit_task_step(v, 1.0, 1.0)
    assert not limited and np.array_equal(same, v)


def test_deadband_shrinks_each_part_along_itself_and_is_zero_inside() -> None:
    e = np.array([0.003, 0.004, 0.0, 0.0, 0.0, 0.002])  # 5 mm, 0.002 rad
    out = deadband(e, 0.001, 0.0005)
    np.testing.assert_allclose(np.linalg.norm(out[:3]), 0.004)  # 5 mm less the 1 mm band
    np.testing.assert_allclose(out[:3] / np.linalg.norm(out[:3]), e[:3] / 0.005)
    np.testing.assert_allclose(out[3:], [0.0, 0.0, 0.0015])
    assert not np.any(deadband(np.array([0.0009, 0, 0, 0.0004, 0, 0]), 0.001, 0.0005))  # both inside
    assert not np.any(deadband(np.zeros(6), 0.001, 0.0005))
    np.testing.assert_array_equal(deadband(e, 0.0, 0.0), e)
    for x in (0.999e-3, 1.001e-3):  # continuous at the band's edge: no step for the PID
        assert np.linalg.norm(deadband(np.array([x, 0, 0, 0, 0, 0]), 1e-3, 0.0)) < 2e-6


def test_deadband_is_a_qpsoft_option_the_paper_algorithm_lacks(arm: HPNArm, params: ControlParams) -> None:
    p = replace(params, arm_deadband_pos=0.001, arm_deadband_rot=np.radians(0.1))
    assert SoftArmController(arm, p).stages.arm.band == (0.001, np.radians(0.1))
    assert SoftArmController(arm, p, algorithm="paper").stages.arm.band == (0.0, 0.0)
    off = replace(get_preset("full"), arm=replace(get_preset("full").arm, deadband=False))
    assert SoftArmController(arm, p, preset=off).stages.arm.band == (0.0, 0.0)


def test_deadband_holds_the_arm_toward_a_fixed_goal_and_not_toward_a_moving_one(arm: HPNArm,
                                                                                params: ControlParams) -> None:
    from qpsoft.control.stages.cycle import ArmReference

    p = replace(params, arm_deadband_pos=0.001, arm_deadband_rot=np.radians(0.13))
    cyc, _ = a_cycle(arm)
    e = np.array([0.0006, 0.0, 0.0, 0.0, 0.0, 0.0])  # 0.6 mm: inside the 1 mm band
    P0 = arm.pressures_to_inputs(np.full(16, 1.0e5))
    moved = {}
    for moving in (False, True):
        step = SoftArmController(arm, p).stages.arm
        step.reset(P0.copy())
        if moving:
            step.follow_moving_goal()
        step.step(cyc, ArmReference(e))
        moved[moving] = float(np.max(np.abs(step.P - P0)))
    assert moved[False] == 0.0  # the fixed goal's error is inside the band: no pressure change
    assert moved[True] > 0.0  # tracked in full while the goal moves


# ----------------------------------------------------------------------------- stiction aids
@pytest.mark.parametrize("handoff,slip,friction", list(itertools.product([False, True], repeat=3)))
def test_each_stiction_aid_toggles_independently(arm: HPNArm, handoff: bool, slip: bool, friction: bool) -> None:
    preset = replace(get_preset("full"), pra=PRASpec(handoff, slip, friction))
    pra = SoftArmController(arm, preset=preset).stages.pra
    assert isinstance(pra.handoff, PRAHandoff) == handoff
    assert isinstance(pra.slip, SlipRelease) == slip
    assert isinstance(pra.friction, FrictionFeedForward) == friction


def pra_controller(arm: HPNArm, params: ControlParams, **aids) -> PRAController:
    return PRAController(arm.params.pra, params, aids.get("handoff"), aids.get("slip"), aids.get("friction"))


def test_friction_feedforward_acts_on_the_command_only(arm: HPNArm, params: ControlParams) -> None:
    on = pra_controller(arm, params, friction=FrictionFeedForward(params.pra_friction_ff, params.pra_friction_band))
    off = pra_controller(arm, params)
    for c in (on, off):
        c.reset(np.array([arm.params.pra.bias] * 2))
        c.step(np.radians(1.0), 0.0, StepStatus(t=0.0))
    np.testing.assert_array_equal(on.p_pra, off.p_pra)  # the PID state is the same
    np.testing.assert_array_equal(off.p_pra_cmd, off.p_pra)
    assert (on.p_pra_cmd[0] - on.p_pra_cmd[1]) > (on.p_pra[0] - on.p_pra[1])  # pushes toward θ_d


def test_slip_release_drops_the_stiction_torque_on_a_breakaway(arm: HPNArm, params: ControlParams) -> None:
    bias = arm.params.pra.bias
    results = {}
    for name, slip in (("on", SlipRelease(params.pra_slip_threshold, params.pra_slip_lookahead)), ("off", None)):
        c = pra_controller(arm, params, slip=slip)
        c.reset(np.array([bias + 2e4, bias - 2e4]))  # torque built up toward positive θ
        first, second = StepStatus(t=0.0), StepStatus(t=0.1)
        c.step(0.05, 0.0, first)
        c.step(0.05, 0.04, second)  # the rotor broke free: 0.04 rad in one cycle, 0.01 rad to go
        results[name] = (second.fallbacks, c.p_pra.copy())
        assert "pra_slip_release" not in first.fallbacks
    assert "pra_slip_release" in results["on"][0] and "pra_slip_release" not in results["off"][0]
    push_on, push_off = (float(p[0] - p[1]) for _, p in results.values())
    assert abs(push_on) < abs(push_off)


def fake_ik(theta_free: float, theta_n: float, calls: list):
    def solve(q_n: np.ndarray, T_goal: np.ndarray, hold_rot: bool = False) -> IterResult:
        calls.append(hold_rot)
        q = q_n.copy()
        q[0] = theta_n if hold_rot else theta_free
        return IterResult(q, np.zeros(6), 1, True, "converged")
    return solve


def test_pra_handoff_holds_the_rotor_for_small_increments(arm: HPNArm) -> None:
    q_n, theta_n = arm.q0.copy(), 0.0
    handoff = PRAHandoff(np.radians(4.0))
    calls: list = []
    status = StepStatus(t=0.0)
    res = handoff.solve(fake_ik(np.radians(1.0), theta_n, calls), q_n, T_INITIAL, theta_n, False, status)
    assert res.q[0] == theta_n and calls == [False, True] and "pra_handoff" in status.fallbacks
    assert handoff.active
    calls.clear()
    handoff.solve(fake_ik(np.radians(1.0), theta_n, calls), q_n, T_INITIAL, theta_n, False, StepStatus(t=0.1))
    assert calls == [True]  # while active, one held solve per cycle
    for theta_free, saturated in ((np.radians(10.0), False), (np.radians(1.0), True)):
        handoff.reset()
        calls.clear()
        status = StepStatus(t=0.2)
        res = handoff.solve(fake_ik(theta_free, theta_n, calls), q_n, T_INITIAL, theta_n, saturated, status)
        assert res.q[0] == theta_free and calls == [False] and not status.fallbacks


def test_without_handoff_global_ik_solves_once(arm: HPNArm) -> None:
    ctrl = SoftArmController(arm, preset=replace(get_preset("full"), pra=PRASpec(handoff=False)))
    cyc, q = a_cycle(arm, theta_n=0.0)
    calls: list = []
    goal = ctrl.stages.global_ik.goal(cyc, fake_ik(np.radians(1.0), 0.0, calls), ctrl.stages.pra.handoff, False)
    assert calls == [False] and goal.theta == pytest.approx(np.radians(1.0))


# ----------------------------------------------------------------------------- paper algorithm
@pytest.mark.slow
def test_paper_algorithm_regulates_on_the_nominal_plant(arm: HPNArm) -> None:
    """Sec. IV as published (pinv estimation, IK and allocation, Alg. 1 with principal phases, no
    stiction aids), from the settled initial pose to poses of nearby feasible inputs. The gains are
    :func:`nominal_params`' (the structure is under test; with the paper algorithm's own, slower gains
    the incremental preset is at 0.04 mm / 0.02 deg after 60 s on this plant)."""
    p = nominal_params()
    plant = make_plant("nominal")
    plant.reset()
    settle = SoftArmController(arm, p)
    settle.reset()
    run_closed_loop(settle, plant, T_INITIAL, 30.0)
    t = plant.truth()
    start = (t.arm_commands_Pa.copy(), t.pra_commands_Pa.copy(), float(t.theta_rot))
    rng = np.random.default_rng(1)
    P_s = arm.pressures_to_inputs(start[0])
    goals = [arm.fk(arm.full_q(arm.q_arm_from_inputs(P_s + rng.uniform(-1, 1, 12) * 0.1 * arm.params.p_max),
                               start[2] + np.radians(20.0))) for _ in range(2)]
    for preset, T in itertools.product(("full", "incremental"), goals):
        plant = make_plant("nominal")
        plant.reset(*start)
        ctrl = SoftArmController(arm, p, preset=preset, algorithm="paper")
        ctrl.reset(start[0], start[1])
        e0_mm = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T))[0]
        tr = run_closed_loop(ctrl, plant, T, 20.0)
        assert e0_mm > 100.0  # before the first cycle (with d in mm one cycle can take 100 mm off)
        assert np.all(tr.err_pos_mm[-10:] <= 0.05) and np.all(tr.err_rot_deg[-10:] <= 0.01), (
            preset, tr.err_pos_mm[-1], tr.err_rot_deg[-1])


def test_gate_arm_frame_rotation_and_rigid_checks_match_the_checked_forms() -> None:
    """The gate's unchecked R_z(θ)ᵀ has the entries of ``lie.transform(lie.rot_z(θ).T)`` bit for bit,
    and its triple-product determinant tells a reflection from a rotation."""
    from qpsoft.control.stages.gate import arm_frame_rotation, rigid_transform_problem

    rng = np.random.default_rng(4)
    for theta in np.concatenate([rng.uniform(-3.5, 3.5, 50), [0.0, np.pi, -np.pi / 2]]):
        np.testing.assert_array_equal(arm_frame_rotation(theta), lie.transform(lie.rot_z(theta).T))
    T = lie.transform(lie.rot_z(0.3) @ lie.rot_x(0.2), [0.1, 0.2, 0.3])
    assert rigid_transform_problem(T, 1e-3) == ""
    mirrored = T.copy()
    mirrored[:3, 0] *= -1.0
    assert rigid_transform_problem(mirrored, 1e-3) == "reflection"
