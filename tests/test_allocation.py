"""Allocators and the PID of the System S controller, against hand-built answers.

``ArmAllocator`` (Eq. 12, pseudoinverse and bounded-QP forms) against the least-squares step built
here from J_a (torsion components of Δq produce no pressure); ``allocate_pra`` (Eq. 14) against hand-computed pressures;
``IncrementalPID`` (velocity form) against a hand computation and the position form it sums to.
"""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft.control.allocation import ArmAllocator, IncrementalPID, allocate_pra
from qpsoft.control.iterative import JacobianSource
from qpsoft.robots.hpn import TORSION_IDX, HPNArm, PRAParams

PERIOD = 0.1  # [s]
W = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])  # the allocator's default rotation weight 0.1 m/rad
TORSION_ARM = np.asarray(TORSION_IDX) - 1  # torsion coordinates among the 20 arm coordinates


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@pytest.fixture(scope="module")
def state(arm: HPNArm) -> dict:
    """Inputs P (12,) well inside the polytope, the arm Jacobian J_c,arm (6, 20) there."""
    P = np.tile([0.4e5, -0.3e5, 1.5e5], 4)
    q = arm.full_q(arm.q_arm_from_inputs(P), 0.0)
    J_arm = JacobianSource(arm)(q)[1][:, 1:]
    return {"P": P, "J_arm": J_arm, "M": J_arm @ arm.J_a}


def fraction(M: np.ndarray, dP: np.ndarray, v: np.ndarray) -> float:
    """‖W M ΔP‖ / ‖W v‖ capped at 1, written out here (the documented meaning of ``scale``)."""
    return min(float(np.linalg.norm(W * (M @ dP)) / np.linalg.norm(W * v)), 1.0)


def max_step(arm: HPNArm) -> float:
    return arm.params.p_rate_max * PERIOD  # [Pa] per cycle


# ----------------------------------------------------------------------------- pseudoinverse form
def test_pinv_step_is_the_least_squares_inverse_of_j_a(arm: HPNArm, state: dict) -> None:
    alloc = ArmAllocator(arm, PERIOD, "pinv")
    dP_true = np.random.default_rng(0).uniform(-0.5, 0.5, 12) * max_step(arm)
    dq = arm.J_a @ dP_true
    v = state["J_arm"] @ dq
    res = alloc.allocate(state["P"], dq, state["J_arm"])
    dP_ls = np.linalg.lstsq(arm.J_a, dq, rcond=None)[0]  # J_a has full column rank: dP_ls = dP_true
    np.testing.assert_allclose(res.P, state["P"] + dP_ls, atol=1e-6)
    np.testing.assert_allclose(res.P, state["P"] + dP_true, atol=1e-6)
    assert res.scale == pytest.approx(1.0, abs=1e-9)
    assert not res.clipped and not res.fallback and res.method == "pinv"


def test_pinv_step_is_scaled_to_the_rate_limit(arm: HPNArm, state: dict) -> None:
    alloc = ArmAllocator(arm, PERIOD, "pinv")
    dP_true = np.zeros(12)
    dP_true[[0, 4, 8]] = [3.0, -1.5, 2.0]  # the largest is 3 × the per-cycle limit
    dP_true *= max_step(arm)
    dq = arm.J_a @ dP_true
    v = state["J_arm"] @ dq
    res = alloc.allocate(state["P"], dq, state["J_arm"])
    np.testing.assert_allclose(res.P, state["P"] + dP_true / 3.0, atol=1e-6)  # direction kept, cut to 1/3
    assert np.max(np.abs(res.P - state["P"])) <= max_step(arm) + 1e-6
    assert res.scale == pytest.approx(1.0 / 3.0, rel=1e-6)
    assert res.scale == pytest.approx(fraction(state["M"], res.P - state["P"], v), rel=1e-9)
    assert res.clipped


def test_pinv_step_out_of_the_polytope_is_clipped_to_the_chamber_range(arm: HPNArm, state: dict) -> None:
    alloc = ArmAllocator(arm, PERIOD, "pinv")
    P = state["P"].copy()
    P[:3] = [0.0, 0.0, arm.params.p_max - 0.2e5]  # segment 1 unbent, every chamber 0.2 bar below p_max
    dP_true = np.zeros(12)
    dP_true[2] = 0.9 * max_step(arm)  # inside the rate limit, 0.07 bar past p_max
    dq = arm.J_a @ dP_true
    v = state["J_arm"] @ dq
    res = alloc.allocate(P, dq, state["J_arm"])
    p = arm.inputs_to_pressures(res.P, strict=False)
    assert np.all(p >= arm.params.p_min - 1.0) and np.all(p <= arm.params.p_max + 1.0)
    G, h = arm.input_polytope()
    assert np.all(G @ res.P <= h + 1.0)
    # valves clip each chamber at p_max: segment 1's common pressure stops there, the rest unchanged
    expected = P.copy()
    expected[2] = arm.params.p_max
    np.testing.assert_allclose(res.P, expected, atol=1e-6)
    assert res.clipped
    assert res.scale == pytest.approx(0.2e5 / dP_true[2], rel=1e-6)  # the step is along one input
    assert res.scale == pytest.approx(fraction(state["M"], res.P - P, v), rel=1e-9)


def test_pinv_step_at_a_saturated_vertex_is_clipped_whole_and_the_next_starts_from_the_applied(
        arm: HPNArm, state: dict) -> None:
    """The paper path's stall on the tuning seed: a segment with every chamber at p_max has no bending
    authority; a step asking more P_z there plus some bending is clipped whole (scale 0, nothing
    applied), and P_{k-1} of the next step is the applied input, not the wanted one (no windup)."""
    alloc = ArmAllocator(arm, PERIOD, "pinv", rate_limit=False)
    P = state["P"].copy()
    P[:3] = [0.0, 0.0, arm.params.p_max]  # segment 1: all four chambers at 3 bar
    dP_true = np.zeros(12)
    dP_true[:3] = [0.3e5, 0.1e5, 2.0e5]  # bending + P_z past the range (|P_x|/2 < ΔP_z)
    dq = arm.J_a @ dP_true
    res = alloc.allocate(P, dq, state["J_arm"])
    np.testing.assert_allclose(res.P, P, atol=1e-6)  # nothing of the step reaches the arm
    assert res.clipped and res.scale == pytest.approx(0.0, abs=1e-9)
    again = alloc.allocate(res.P, dq, state["J_arm"])  # the same demand next cycle: still nothing
    np.testing.assert_allclose(again.P, P, atol=1e-6)
    G, h = arm.input_polytope()
    assert np.all(G @ again.P <= h + 1.0)


# ----------------------------------------------------------------------------- QP form
def test_qp_step_inside_every_limit_is_the_minimum_norm_step_of_the_actuated_task(arm: HPNArm,
                                                                                   state: dict) -> None:
    """Inside every limit: the regularised least-squares ΔP making the task step of Δq's actuated
    part, J_c,arm Δq_act; Δq's torsion components change nothing (they produce no pressure)."""
    alloc = ArmAllocator(arm, PERIOD, "qp:daqp")
    M = state["M"]
    dP_target = np.random.default_rng(1).uniform(-0.2, 0.2, 12) * max_step(arm)
    dq = arm.J_a @ dP_target
    v = M @ dP_target  # the actuated part's task step
    res = alloc.allocate(state["P"], dq, state["J_arm"])
    twisted = dq.copy()
    twisted[TORSION_ARM] = np.random.default_rng(3).uniform(-0.05, 0.05, TORSION_ARM.size)
    np.testing.assert_allclose(alloc.allocate(state["P"], twisted, state["J_arm"]).P, res.P, atol=1e-6)
    # the 6 × 12 task leaves directions free: the regularisation ε ‖x‖² on the scaled step
    # x = ΔP / (rate·dt), ε = 1e-6 × the mean curvature of the task, picks one; built by hand:
    S = max_step(arm)
    A = (W[:, None] * M) * S
    H = A.T @ A
    eps = alloc.reg * np.mean(np.diag(H))
    dP_hand = S * np.linalg.solve(H + eps * np.eye(12), A.T @ (W * v))
    assert np.max(np.abs(dP_hand)) < 0.5 * S  # so no limit is active
    dP = res.P - state["P"]
    np.testing.assert_allclose(dP, dP_hand, atol=1e-6 * S)
    assert res.scale == pytest.approx(1.0, abs=1e-3)
    assert res.scale == pytest.approx(fraction(M, dP, v), rel=1e-9)
    assert not res.clipped and not res.fallback and res.method == "qp:daqp"


def test_qp_step_respects_the_rate_limit_and_reports_the_achieved_fraction(arm: HPNArm, state: dict) -> None:
    alloc = ArmAllocator(arm, PERIOD, "qp:daqp")
    M = state["M"]
    dP_far = np.random.default_rng(2).uniform(-4.0, 4.0, 12) * max_step(arm)  # far beyond one cycle
    v = M @ dP_far
    res = alloc.allocate(state["P"], arm.J_a @ dP_far, state["J_arm"])
    dP = res.P - state["P"]
    assert np.max(np.abs(dP)) <= max_step(arm) * (1 + 1e-6)
    assert np.isclose(np.max(np.abs(dP)), max_step(arm), rtol=1e-4)  # the limit is active
    assert res.clipped
    assert 0.0 < res.scale < 1.0
    assert res.scale == pytest.approx(fraction(M, dP, v), rel=1e-9)
    # and it is the best step the rate limit allows: the unconstrained answer scaled into the box
    # does no better on the task
    dP_ls = np.linalg.pinv(W[:, None] * M) @ (W * v)
    boxed = dP_ls * max_step(arm) / np.max(np.abs(dP_ls))
    assert np.linalg.norm(W * (M @ dP - v)) <= np.linalg.norm(W * (M @ boxed - v)) + 1e-9


def test_qp_step_respects_the_pressure_polytope(arm: HPNArm, state: dict) -> None:
    alloc = ArmAllocator(arm, PERIOD, "qp:daqp")
    M = state["M"]
    P = np.tile([0.0, 0.0, arm.params.p_max - 0.1e5], 4)  # unbent, every chamber 0.1 bar below p_max
    dP_want = np.tile([0.0, 0.0, 0.9 * max_step(arm)], 4)  # extend every segment: past p_max
    res = alloc.allocate(P, arm.J_a @ dP_want, state["J_arm"])
    G, h = arm.input_polytope()
    assert np.all(G @ res.P <= h + 1e-3)
    assert np.any(G @ (P + dP_want) > h)  # the requested step would not have
    p = arm.inputs_to_pressures(res.P)  # strict: every chamber in range
    assert np.all(p <= arm.params.p_max + 1.0)
    assert np.max(G @ res.P - h) > -1.0  # a polytope row is active at the answer
    assert res.clipped and res.scale < 0.9  # extension needs common pressure: at most 0.1 of 0.27 bar
    assert res.scale == pytest.approx(fraction(M, res.P - P, M @ dP_want), rel=1e-9)


# ----------------------------------------------------------------------------- PRA, Eq. (14)
PRA = PRAParams(stroke=(-2.356, 2.356), k_tau=1.667e-5, p_min=0.0, p_max=4.5e5, bias=2.25e5)


def test_pra_allocation_splits_the_step_and_keeps_the_mean() -> None:
    c = allocate_pra(2.5e5, 2.0e5, 0.2e5, PRA)
    assert (c.p_r, c.p_l, c.clipped) == (pytest.approx(2.6e5), pytest.approx(1.9e5), False)
    c = allocate_pra(2.25e5, 2.25e5, -1.0e5, PRA)
    assert (c.p_r, c.p_l, c.clipped) == (pytest.approx(1.75e5), pytest.approx(2.75e5), False)


def test_pra_allocation_limits_the_differential_so_both_stay_in_range() -> None:
    c = allocate_pra(2.25e5, 2.25e5, 5.0e5, PRA)  # half span 2.25 bar: differential ≤ 4.5 bar
    assert (c.p_r, c.p_l, c.clipped) == (pytest.approx(4.5e5), pytest.approx(0.0, abs=1e-6), True)
    # mean 3.5 bar: the top bound leaves 1 bar each way, so the differential is cut to ±2 bar
    c = allocate_pra(4.0e5, 3.0e5, 5.0e5, PRA)
    assert (c.p_r, c.p_l, c.clipped) == (pytest.approx(4.5e5), pytest.approx(2.5e5), True)
    c = allocate_pra(4.0e5, 3.0e5, -9.0e5, PRA)
    assert (c.p_r, c.p_l, c.clipped) == (pytest.approx(2.5e5), pytest.approx(4.5e5), True)
    rng = np.random.default_rng(4)
    for _ in range(200):
        p_r, p_l = rng.uniform(PRA.p_min, PRA.p_max, 2)
        c = allocate_pra(p_r, p_l, rng.uniform(-6e5, 6e5), PRA)
        assert PRA.p_min - 1e-6 <= min(c.p_r, c.p_l) and max(c.p_r, c.p_l) <= PRA.p_max + 1e-6
        assert 0.5 * (c.p_r + c.p_l) == pytest.approx(0.5 * (p_r + p_l))


# ----------------------------------------------------------------------------- incremental PID
def test_incremental_pid_is_the_velocity_form_by_hand() -> None:
    pid = IncrementalPID(2.0, 0.5, 0.25)
    # k = 0 (no history: e_{-1} = e_{-2} = e_0): Ki e_0 = 0.5
    # k = 1: 2 (3 − 1) + 0.5·3 + 0.25 (3 − 2 + 1) = 6
    # k = 2: 2 (2 − 3) + 0.5·2 + 0.25 (2 − 6 + 1) = −1.75
    # k = 3: 2 (−1 − 2) + 0.5·(−1) + 0.25 (−1 − 4 + 3) = −7
    out = [float(pid(e)) for e in (1.0, 3.0, 2.0, -1.0)]
    assert out == pytest.approx([0.5, 6.0, -1.75, -7.0])
    pid.reset()
    assert float(pid(4.0)) == pytest.approx(0.5 * 4.0)  # history forgotten
    assert float(pid(4.0)) == pytest.approx(0.5 * 4.0)  # constant error: integral term only


def test_incremental_pid_sums_to_the_position_form_per_axis() -> None:
    kp, ki, kd = np.array([0.2, 1.0, 0.0]), np.array([0.35, 0.1, 2.0]), np.array([0.0, 0.3, 0.5])
    pid = IncrementalPID(kp, ki, kd)
    e = np.random.default_rng(5).normal(size=(12, 3))
    u = np.array([pid(ek) for ek in e])
    # Σ u_j = Kp (e_k − e_0) + Ki Σ e_j + Kd (e_k − e_{k−1}), with e_{−1} = e_0
    e_prev = np.vstack([e[:1], e[:-1]])
    position = kp * (e - e[0]) + ki * np.cumsum(e, axis=0) + kd * (e - e_prev)
    np.testing.assert_allclose(np.cumsum(u, axis=0), position, atol=1e-12)
