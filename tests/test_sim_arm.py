"""The plant's quasi-static arm: Table I geometry and stiffness from the chamber forces, torsion,
payload sag, Newton residual."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st_
from hypothesis.extra import numpy as hnp

from qpsoft.errors import InputError
from qpsoft.sim.hpn_plant import (
    ArmStatics,
    follower_wrench_stiffness,
    load_plant_params,
    with_overrides,
)

BAR = 1e5
# a unit built exactly to drawing: no fabrication scatter, no twist coupling
PERFECT = {"azimuth_scatter": 0.0, "area_scatter": 0.0, "stiffness_scatter": 0.0, "helix_scatter": 0.0,
           "helix_angle": 0.0, "bend_twist_coupling": 0.0}


@pytest.fixture(scope="module")
def params():
    return load_plant_params()


def statics(params, **overrides) -> ArmStatics:
    p = with_overrides(params, **overrides)
    return ArmStatics(p.hpn, p.arm, p.chambers, p.honeycomb)


def solve(st: ArmStatics, p16: np.ndarray, theta: float = 0.0, **kw):
    x_rest, k = st.rest_and_stiffness(p16)
    eq = st.solve(theta, x_rest, k, **kw)
    T, segs = st.poses(theta, eq.x)
    return eq, T, segs


def tip_bending(T_rel: np.ndarray) -> float:
    """Angle between a segment's base and end axes [rad]."""
    return math.acos(max(-1.0, min(1.0, T_rel[2, 2])))


def test_straight_unpressurised_arm_is_055_m(params) -> None:
    st = statics(params, gravity=False)
    eq, T, _ = solve(st, np.zeros(16))
    assert np.allclose(T[:3, :3], np.eye(3), atol=1e-12)
    assert T[:3, 3] == pytest.approx([0.0, 0.0, 0.55], abs=1e-12)
    assert eq.residual <= params.arm.residual_tol


def test_model_has_at_least_four_sub_elements_per_segment(params) -> None:
    st = statics(params)
    assert st.m >= 4
    assert st.nq == 1 + 4 * (4 * st.m + 1)
    with pytest.raises(InputError):
        with_overrides(params, sub_elements=3)


@pytest.mark.parametrize("seg", range(4))
def test_full_common_pressure_gives_table_i_elongation(params, seg) -> None:
    """The axial stiffness in the plant file is the one that makes Table I's elongation."""
    st = statics(params, gravity=False, **PERFECT)
    p = np.zeros(16)
    p[4 * seg: 4 * seg + 4] = 3.0 * BAR
    _, _, segs = solve(st, p)
    length = np.linalg.norm(segs[seg + 1][:3, 3] - segs[seg][:3, 3])
    L0 = params.hpn.length[seg]
    assert length / L0 - 1.0 == pytest.approx(params.hpn.elongation[seg], rel=0.02)


@pytest.mark.parametrize("seg", range(4))
@pytest.mark.parametrize("chamber", [1, 2, 3, 0])
def test_one_full_chamber_bends_by_its_moment_near_table_i(params, seg, chamber) -> None:
    """M = p A r on the honeycomb: the bend follows the chamber geometry, within 30 % of Table I."""
    st = statics(params, gravity=False, **PERFECT)
    p = np.zeros(16)
    p[4 * seg + chamber] = 3.0 * BAR
    _, _, segs = solve(st, p)
    T_rel = np.linalg.solve(segs[seg], segs[seg + 1])
    c, a = params.chambers, params.arm.bending_saturation
    moment = 3.0 * BAR * math.pi * c.airbag_size[seg] ** 2 / 4 * c.lever_arm[seg]
    scale = 1.0 + params.arm.stiffness_pressure_gain * (0.75 - 1.5) / 1.5  # mean pressure 0.75 bar
    expected = moment / (params.hpn.k_bend[seg] * scale) * math.tanh(a) / a
    assert tip_bending(T_rel) == pytest.approx(expected, rel=1e-6)
    assert tip_bending(T_rel) == pytest.approx(params.hpn.max_bending[seg], rel=0.3)
    # shared chamber convention: the segment bends away from the pressurised chamber
    away = -np.array([math.cos(math.radians(90 * chamber)), math.sin(math.radians(90 * chamber))])
    tip_dir = T_rel[:2, 2] / np.linalg.norm(T_rel[:2, 2])
    assert tip_dir @ away == pytest.approx(1.0, abs=1e-9)


def test_bending_hardens_mildly_with_differential_pressure(params) -> None:
    st = statics(params, **PERFECT)
    levels = np.linspace(0.0, 1.0, 11)
    theta_x = []
    for u in levels:
        p = np.full(16, 1.5 * BAR)
        p[1], p[3] = 1.5 * BAR * (1 + u), 1.5 * BAR * (1 - u)  # pure differential: the mean stays
        theta_x.append(st.segment_rest_state(p)[0][0, 0])
    theta_x = np.array(theta_x)
    slopes = np.diff(theta_x)
    assert np.all(slopes > 0) and np.all(np.diff(slopes) < 0)  # monotone, concave
    linear = levels * slopes[0] / (levels[1] - levels[0])
    deviation = np.max(np.abs(theta_x - linear)) / theta_x[-1]
    assert 0.02 < deviation < 0.15  # mild


def test_stiffness_equals_table_i_at_15_bar(params) -> None:
    st = statics(params, gravity=False, **PERFECT)
    p = np.full(16, 1.5 * BAR)
    tau = 0.05  # small moment about the tool x axis on the straight arm
    _, T, _ = solve(st, p, wrench_local=np.array([0, 0, 0, tau, 0, 0]))
    bend = math.atan2(T[2, 1], T[1, 1])
    assert bend == pytest.approx(tau * np.sum(1.0 / params.hpn.k_bend), rel=0.01)


@pytest.mark.parametrize("tau", [0.2, 1.0, -2.0])
def test_pure_tool_torque_twists_by_series_torsional_compliance(params, tau) -> None:
    st = statics(params, gravity=False, **PERFECT)
    _, T, _ = solve(st, np.full(16, 1.5 * BAR), wrench_local=np.array([0, 0, 0, 0, 0, tau]))
    twist = math.atan2(T[1, 0], T[0, 0])
    assert twist == pytest.approx(tau * np.sum(1.0 / params.hpn.k_torsion), rel=0.01)
    assert T[:2, 3] == pytest.approx([0.0, 0.0], abs=1e-9)  # pure twist, no bending


def test_stiffness_grows_with_mean_pressure(params) -> None:
    st = statics(params, gravity=False, **PERFECT)
    twists = []
    for level in (0.5, 1.5, 2.5):
        _, T, _ = solve(st, np.full(16, level * BAR), wrench_local=np.array([0, 0, 0, 0, 0, 0.5]))
        twists.append(math.atan2(T[1, 0], T[0, 0]))
    assert twists[0] > twists[1] > twists[2] > 0


def test_sag_grows_monotonically_with_payload(params) -> None:
    st = statics(params)
    p = np.zeros(16)
    p[[1, 5, 9]] = 2.0 * BAR  # bent toward -y, so gravity acts across the arm
    z, x0 = [], None
    for mass in (0.0, 0.1, 0.2, 0.35, 0.5):
        st.set_payload(mass)
        eq, T, _ = solve(st, p, x0=x0)
        assert eq.residual <= params.arm.residual_tol
        z.append(T[2, 3])
        x0 = eq.x
    assert np.all(np.diff(z) < 0)
    assert z[0] - z[-1] > 0.005  # 0.5 kg visibly sags the bent arm


def test_gravity_axis_is_configurable(params) -> None:
    up = statics(params)
    hang = statics(params, gravity_direction=np.array([0.0, 0.0, 1.0]))
    _, T_up, _ = solve(up, np.zeros(16))
    _, T_hang, _ = solve(hang, np.zeros(16))
    assert T_up[2, 3] < 0.55 < T_hang[2, 3]  # compressed standing, stretched hanging


def test_gravity_torque_on_pra_vanishes_about_a_vertical_axis(params) -> None:
    st = statics(params)
    p = np.zeros(16)
    p[[2, 6]] = 3.0 * BAR
    eq, _, _ = solve(st, p, theta=0.7)
    assert abs(eq.tau_load) < 1e-9
    side = statics(params, gravity_direction=np.array([1.0, 0.0, 0.0]))
    eq_side, _, _ = solve(side, p, theta=0.7)
    assert abs(eq_side.tau_load) > 1e-3


def test_warm_start_needs_few_newton_iterations(params) -> None:
    st = statics(params)
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 3.0 * BAR, 16)
    eq, _, _ = solve(st, p)
    p2 = p + rng.uniform(-0.05, 0.05, 16) * BAR
    x_rest, k = st.rest_and_stiffness(np.clip(p2, 0, 3 * BAR))
    eq2 = st.solve(0.0, x_rest, k, x0=eq.x)
    # simplified Newton on the reused matrix: more, cheaper steps than Newton's 2-3
    assert eq2.iterations <= 6 and eq2.residual <= params.arm.residual_tol
    st._factor = None  # a fresh Newton matrix at the warm start reaches the same equilibrium
    fresh = st.solve(0.0, x_rest, k, x0=eq.x)
    assert fresh.residual <= params.arm.residual_tol
    np.testing.assert_allclose(eq2.x, fresh.x, rtol=0.0, atol=1e-9)


def test_reused_newton_matrix_is_rebuilt_when_the_stiffness_changes(params) -> None:
    """A matrix built at one pressure level is not reused at a very different one (the chord would
    contract slowly): the solve rebuilds it and still converges to the tolerance."""
    st = statics(params)
    eq, _, _ = solve(st, np.full(16, 0.2 * BAR))
    old = st._factor
    x_rest, k = st.rest_and_stiffness(np.full(16, 2.8 * BAR))
    eq2 = st.solve(0.0, x_rest, k, x0=eq.x)
    assert st._factor is not old and eq2.residual <= params.arm.residual_tol


def test_axis_inertia_equals_the_crba_entry(params) -> None:
    st = statics(params)
    rng = np.random.default_rng(5)
    for _ in range(5):
        eq, _, _ = solve(st, rng.uniform(0.0, 3.0 * BAR, 16))
        theta = rng.uniform(-2.0, 2.0)
        M = pin.crba(st.model, st.data, st.full_q(theta, eq.x))
        assert st.axis_inertia(theta, eq.x) == pytest.approx(M[0, 0], rel=1e-12)


def test_follower_wrench_stiffness_matches_finite_differences(params) -> None:
    st = statics(params)
    rng = np.random.default_rng(1)
    q = np.r_[0.3, st.rest_and_stiffness(rng.uniform(0, 3e5, 16))[0] + rng.normal(0, 0.05, st.nq - 1)]
    w = rng.normal(size=6)
    model, data = st.model, st.data

    def gen_force(qq: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(model, data, qq)
        return pin.getJointJacobian(model, data, st.tool, pin.ReferenceFrame.LOCAL).T @ w

    h = 1e-6
    fd = np.stack([(gen_force(q + h * e) - gen_force(q - h * e)) / (2 * h) for e in np.eye(st.nq)], axis=1)
    pin.computeJointJacobians(model, data, q)
    Jw = pin.getJointJacobian(model, data, st.tool, pin.ReferenceFrame.WORLD)
    D = follower_wrench_stiffness(Jw, data.oMi[st.tool].homogeneous, w)
    assert np.max(np.abs(D - fd)) < 1e-7


def test_locked_end_returns_reaction_wrench(params) -> None:
    st = statics(params, gravity=False, **PERFECT)
    x_rest, k = st.rest_and_stiffness(np.zeros(16))
    T_lock, _ = st.poses(0.0, x_rest)
    theta = 0.2
    eq = st.solve(theta, x_rest, k, T_lock=T_lock)
    T, _ = st.poses(theta, eq.x)
    assert np.allclose(T, T_lock, atol=1e-9)
    k_eq = 1.0 / np.sum(1.0 / (params.hpn.k_torsion * (1 - params.arm.stiffness_pressure_gain)))
    assert eq.lam[5] == pytest.approx(-k_eq * theta, rel=0.01)  # ground resists the twist
    assert eq.tau_load == pytest.approx(-k_eq * theta, rel=0.01)


@settings(max_examples=25, deadline=None)
@given(
    p=hnp.arrays(np.float64, 16, elements=st_.floats(0.0, 3.0 * BAR)),
    theta=st_.floats(-2.3, 2.3),
    payload=st_.sampled_from([0.0, 0.2, 0.5]),
)
def test_equilibrium_converges_below_tolerance_anywhere(params, p, theta, payload) -> None:
    st = statics(params)
    st.set_payload(payload)
    eq, T, _ = solve(st, p, theta=theta)
    assert eq.residual <= params.arm.residual_tol
    assert np.all(np.isfinite(T)) and np.linalg.norm(T[:3, 3]) < 0.8
