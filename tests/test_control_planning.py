"""Constraint-aware target planning and release-and-reset roll plans (qpsoft.control.planning)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.planning import plan_roll, plan_target
from qpsoft.errors import InputError, UnknownSolverError
from qpsoft.robots.hpn import Q_PER_SEG, HPNArm
from sampling import limits_violation as violation, sample_feasible_configs

N_REACHABLE = 6


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def sample_reachable(arm: HPNArm, n: int, seed: int, shrink: float = 0.6) -> list[np.ndarray]:
    """Poses of random feasible equivalent inputs and PRA angles inside the stroke."""
    return [arm.fk(q) for q in sample_feasible_configs(arm, n, seed, shrink)]


def test_sampled_reachable_poses_are_reachable(arm: HPNArm) -> None:
    for T in sample_reachable(arm, N_REACHABLE, seed=21):
        plan = plan_target(arm, T)
        assert plan.reachable, plan.summary()
        assert plan.binding == []
        assert plan.error_mm <= 0.05 and plan.error_deg <= 0.01
        assert plan.summary() == "reachable"
        lim = arm.configuration_limits()
        assert violation(lim, plan.q) <= 1e-5  # the plan's configuration honours every limit
        np.testing.assert_allclose(arm.fk(plan.q), plan.T_nearest, atol=1e-12)


def test_unreachable_height_gives_full_extension_and_length_bounds(arm: HPNArm) -> None:
    lim = arm.configuration_limits()
    q_top = arm.q0.copy()
    for i in range(4):  # every segment at full common pressure: the highest straight pose
        b = 1 + Q_PER_SEG * i
        q_top[b], q_top[b + 4] = lim.ub[b], lim.ub[b + 4]
    z_top = arm.fk(q_top)[2, 3]
    T_req = lie.transform(np.eye(3), [0.0, 0.0, z_top + 0.2])
    plan = plan_target(arm, T_req)
    assert not plan.reachable
    assert plan.T_nearest[2, 3] == pytest.approx(z_top, abs=1e-4)
    assert plan.error_mm == pytest.approx(200.0, abs=0.1)
    assert any("upper bound" in b for b in plan.binding), plan.binding
    assert "unreachable" in plan.summary() and "binding" in plan.summary()
    assert violation(lim, plan.q) <= 1e-5


def test_unreachable_far_pose_nearest_is_reachable_and_closer_than_samples(arm: HPNArm) -> None:
    T_req = lie.pose_from_user([0.0, 900.0, 100.0, -90.0, 0.0, 0.0])  # beyond the arm's reach
    plan = plan_target(arm, T_req)
    assert not plan.reachable
    assert plan.binding, "an unreachable request must name the limits that bind"
    lim = arm.configuration_limits()
    assert violation(lim, plan.q) <= 1e-4  # [rad, m]: the bounded steps' feasibility tolerance
    # the nearest pose is itself reachable
    assert plan_target(arm, plan.T_nearest, q_start=plan.q).reachable
    # and no sampled reachable pose is nearer (in the position sense) than it
    d_near = np.linalg.norm(plan.T_nearest[:3, 3] - T_req[:3, 3])
    for T in sample_reachable(arm, 20, seed=4):
        assert np.linalg.norm(T[:3, 3] - T_req[:3, 3]) >= d_near - 1e-6


def test_plan_target_rejects_bad_input(arm: HPNArm) -> None:
    with pytest.raises(InputError):
        plan_target(arm, np.full((4, 4), np.nan))
    with pytest.raises(InputError):
        plan_target(arm, np.eye(3))


# ----------------------------------------------------------------------------- roll plans
@pytest.mark.parametrize("theta_now_deg", [0.0, -135.0, 100.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_600_deg_roll_is_three_or_more_strokes_with_resets(arm: HPNArm, theta_now_deg: float, sign: float) -> None:
    stroke = arm.params.pra.stroke
    plan = plan_roll(sign * np.radians(600.0), np.radians(theta_now_deg), stroke)
    strokes = plan.strokes
    assert len(strokes) >= 3
    assert sum(m.tool_roll for m in strokes) == pytest.approx(sign * np.radians(600.0))
    lo, hi = stroke
    assert hi - lo == pytest.approx(np.radians(270.0))
    theta = np.radians(theta_now_deg)
    for k, m in enumerate(plan.moves):
        assert m.theta_from == pytest.approx(theta)  # moves chain without jumps
        assert lo <= min(m.theta_from, m.theta_to) and max(m.theta_from, m.theta_to) <= hi
        if m.kind == "stroke":
            assert m.tool_roll == pytest.approx(m.theta_to - m.theta_from)
            assert np.sign(m.tool_roll) == sign
        else:
            assert m.kind == "reset" and m.tool_roll == 0.0
        theta = m.theta_to
    # between two strokes there is always a reset (the gripper releases and the PRA returns)
    kinds = [m.kind for m in plan.moves]
    for a, b in itertools.pairwise(kinds):
        assert not (a == "stroke" and b == "stroke")
    assert len(plan.describe()) == len(plan.moves)


def test_small_roll_is_one_stroke(arm: HPNArm) -> None:
    plan = plan_roll(np.radians(60.0), 0.0, arm.params.pra.stroke)
    assert [m.kind for m in plan.moves] == ["stroke"]
    assert plan.moves[0].theta_to == pytest.approx(np.radians(60.0))


def test_plan_roll_rejects_bad_input(arm: HPNArm) -> None:
    stroke = arm.params.pra.stroke
    with pytest.raises(InputError):
        plan_roll(np.nan, 0.0, stroke)
    with pytest.raises(InputError):
        plan_roll(np.radians(600.0), np.radians(200.0), stroke)  # PRA outside its stroke
    with pytest.raises(InputError):
        plan_roll(np.radians(600.0), 0.0, stroke, margin=np.radians(140.0))


# ----------------------------------------------------------------------------- bad input, typed
STROKE = (0.0, np.radians(270.0))


def test_plan_roll_is_bounded():
    from qpsoft.control.planning import MAX_ROLL_STROKES

    with pytest.raises(InputError, match="total_roll.*strokes"):
        plan_roll(1e12, 0.1, STROKE)
    span = STROKE[1] - STROKE[0] - 2 * np.radians(5.0)
    plan = plan_roll(MAX_ROLL_STROKES * span, 0.1, STROKE)  # the largest allowed still plans
    assert len(plan.strokes) == MAX_ROLL_STROKES
    assert sum(m.tool_roll for m in plan.strokes) == pytest.approx(MAX_ROLL_STROKES * span)


def test_plan_roll_rejects_a_negative_margin():
    with pytest.raises(InputError, match="margin"):
        plan_roll(np.radians(600.0), 0.1, STROKE, margin=-0.1)


@pytest.mark.parametrize("kwargs, name", [
    ({"total_roll": "lots"}, "total_roll"), ({"total_roll": np.nan}, "total_roll"),
    ({"theta_now": [0.1, 0.2]}, "theta_now"), ({"theta_now": None}, "theta_now"),
    ({"theta_now": 10.0}, "theta_now"), ({"stroke": (0.0,)}, "stroke"), ({"stroke": (0.0, np.inf)}, "stroke"),
    ({"stroke": "wide"}, "stroke"), ({"stroke": (4.0, 0.0)}, "stroke"), ({"margin": "5 deg"}, "margin"),
])
def test_plan_roll_bad_arguments_are_named(kwargs, name):
    args = {"total_roll": np.radians(600.0), "theta_now": 0.1, "stroke": STROKE, **kwargs}
    with pytest.raises(InputError) as exc:
        plan_roll(**args)
    assert name in str(exc.value)


@pytest.mark.parametrize("kwargs, name", [
    ({"tol_mm": 0.0}, "tol_mm"), ({"tol_deg": "x"}, "tol_deg"), ({"restarts": -1}, "restarts"),
    ({"restarts": 1.5}, "restarts"), ({"max_iters": 0}, "max_iters"), ({"rotation_weight": -1.0}, "rotation_weight"),
    ({"seed": -3}, "seed"), ({"T_goal": np.ones((4, 4))}, "T_goal"), ({"T_goal": [[1.0], [2.0, 3.0]]}, "T_goal"),
    ({"solver": "nosuch"}, "nosuch"),
])
def test_plan_target_bad_arguments_are_named(arm, kwargs, name):
    args = {"T_goal": arm.fk(arm.q0), **kwargs}
    with pytest.raises((InputError, UnknownSolverError)) as exc:
        plan_target(arm, **args)
    assert name in str(exc.value)


def test_plan_target_needs_an_arm():
    with pytest.raises(InputError, match="HPNArm"):
        plan_target("arm", np.eye(4))
