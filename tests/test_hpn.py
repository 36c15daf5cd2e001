"""qpsoft.robots.hpn: FK (Eq. 2–4), J_c (Eq. 7), torsion mask (Eq. 9), phase (Eq. 10), actuation (Eq. 8)."""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.errors import InputError
from qpsoft.robots import hpn, hpn_actuation, hpn_params
from qpsoft.robots.hpn import N_SEG, NQ, NQ_ARM, Q_PER_SEG, TORSION_IDX, HPNArm

N_RANDOM = 25


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@pytest.fixture(scope="module")
def arm_nt(arm: HPNArm) -> HPNArm:
    return arm.torsion_free()


def random_configs(arm: HPNArm, n: int, seed: int = 0) -> np.ndarray:
    """Configurations uniform in the box of the configuration limits (n, 21)."""
    lim = arm.configuration_limits()
    return np.random.default_rng(seed).uniform(lim.lb, lim.ub, size=(n, NQ))


def random_chamber_pressures(arm: HPNArm, n: int, seed: int = 0) -> np.ndarray:
    p = arm.params
    return np.random.default_rng(seed).uniform(p.p_min, p.p_max, size=(n, 4 * N_SEG))


def seg_index(i: int, k: int) -> int:
    """Index in q of coordinate k ∈ [d1, θx, θy, θz, d2] of segment i (0-based)."""
    return 1 + Q_PER_SEG * i + k


# ----------------------------------------------------------------------------- FK
def test_fk_at_rest_is_a_straight_arm_along_z(arm: HPNArm) -> None:
    T = arm.fk(arm.q0)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.0, 0.55], atol=1e-15)
    np.testing.assert_allclose(arm.fk_arm(arm.q0[1:]), T, atol=1e-15)


def test_fk_matches_the_product_of_eq2_segments(arm: HPNArm) -> None:
    for q in random_configs(arm, 5, seed=3):
        T = lie.transform(lie.rot_z(q[0]))  # Eq. (4)
        for i in range(N_SEG):
            d1, tx, ty, tz, d2 = q[seg_index(i, 0): seg_index(i, 0) + 5]
            R = lie.rot_y(ty) @ lie.rot_x(tx) @ lie.rot_z(tz)
            T = T @ lie.transform(None, [0, 0, d1]) @ lie.transform(R) @ lie.transform(None, [0, 0, d2])
        np.testing.assert_allclose(arm.fk(q), T, atol=1e-14)


def test_base_rotation_rotates_the_whole_arm_about_z(arm: HPNArm) -> None:
    q = random_configs(arm, 1, seed=4)[0]
    q0 = q.copy()
    q0[0] = 0.0
    np.testing.assert_allclose(arm.fk(q), lie.transform(lie.rot_z(q[0])) @ arm.fk(q0), atol=1e-14)


def test_fk_batch_equals_per_call_fk(arm: HPNArm) -> None:
    Q = random_configs(arm, 50, seed=5)
    batch = arm.fk_batch(Q)
    assert batch.shape == (50, 4, 4)
    for q, T in zip(Q, batch):
        np.testing.assert_allclose(T, arm.fk(q), atol=1e-14)


# ----------------------------------------------------------------------------- J_c
def central_difference_jacobian(arm: HPNArm, q: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """d/dq pose_error(T(q), T(q + dq)) at dq = 0 by central differences (Eq. 6–7)."""
    T0 = arm.fk(q)
    J = np.empty((6, NQ))
    for j in range(NQ):
        dq = np.zeros(NQ)
        dq[j] = h
        J[:, j] = (lie.pose_error(T0, arm.fk(q + dq)) - lie.pose_error(T0, arm.fk(q - dq))) / (2 * h)
    return J


def test_analytic_jc_matches_the_papers_finite_differences(arm: HPNArm) -> None:
    for q in random_configs(arm, N_RANDOM, seed=6):
        np.testing.assert_allclose(arm.jacobian(q), arm.jacobian_fd(q), atol=1e-6, rtol=0)


def test_analytic_jc_matches_central_differences_of_the_pose_error(arm: HPNArm) -> None:
    for q in random_configs(arm, N_RANDOM, seed=7):
        np.testing.assert_allclose(arm.jacobian(q), central_difference_jacobian(arm, q), atol=1e-6, rtol=0)


def test_jc_at_rest(arm: HPNArm) -> None:
    J = arm.jacobian(arm.q0)
    # every prismatic coordinate extends the straight arm along the tip's z axis
    for i in range(N_SEG):
        for k in (0, 4):
            np.testing.assert_allclose(J[:, seg_index(i, k)], [0, 0, 1, 0, 0, 0], atol=1e-15)
    # θ_rot and every torsion spin the tip about its own z axis
    for j in [0, *TORSION_IDX]:
        np.testing.assert_allclose(J[:, j], [0, 0, 0, 0, 0, 1], atol=1e-15)


def test_evaluate_and_fk_jacobian_agree_with_single_calls(arm: HPNArm) -> None:
    q = random_configs(arm, 1, seed=8)[0]
    T, J = arm.fk_jacobian(q)
    ev = arm.evaluate(q)
    np.testing.assert_array_equal(T, arm.fk(q))
    np.testing.assert_array_equal(J, arm.jacobian(q))
    np.testing.assert_array_equal(ev.T, T)
    np.testing.assert_array_equal(ev.J, J)
    np.testing.assert_allclose(ev.T_arm, arm.fk_arm(q[1:]), atol=1e-15)
    assert ev.phase == pytest.approx(arm.phase(q[1:]))


def test_results_are_copies_not_views_of_a_shared_buffer(arm: HPNArm) -> None:
    qa, qb = random_configs(arm, 2, seed=9)
    Ta = arm.fk(qa)
    Ja = arm.jacobian(qa)
    arm.fk_jacobian(qb)
    np.testing.assert_array_equal(Ta, arm.fk(qa))
    np.testing.assert_array_equal(Ja, arm.jacobian(qa))


# ----------------------------------------------------------------------------- torsion (Eq. 9)
def test_torsion_indices() -> None:
    np.testing.assert_array_equal(TORSION_IDX, [4, 9, 14, 19])


def test_torsion_mask_zeroes_exactly_the_torsion_columns(arm: HPNArm) -> None:
    q = random_configs(arm, 1, seed=10)[0]
    J = arm.jacobian(q)
    Jm = arm.jacobian_masked(q)
    assert np.all(np.abs(J[:, TORSION_IDX]).max(axis=0) > 1e-3)
    np.testing.assert_array_equal(Jm[:, TORSION_IDX], 0.0)
    others = np.setdiff1d(np.arange(NQ), TORSION_IDX)
    np.testing.assert_array_equal(Jm[:, others], J[:, others])


def test_torsion_free_variant_ignores_theta_z(arm: HPNArm, arm_nt: HPNArm) -> None:
    for q in random_configs(arm, 5, seed=11):
        q_flat = q.copy()
        q_flat[TORSION_IDX] = 0.0
        np.testing.assert_allclose(arm_nt.fk(q), arm.fk(q_flat), atol=1e-14)
        J_nt = arm_nt.jacobian(q)
        np.testing.assert_array_equal(J_nt[:, TORSION_IDX], 0.0)
        np.testing.assert_allclose(J_nt, arm.jacobian_masked(q_flat), atol=1e-14)
        np.testing.assert_allclose(arm_nt.jacobian_fd(q), J_nt, atol=1e-6)
    lim = arm_nt.configuration_limits()
    np.testing.assert_array_equal(lim.lb[TORSION_IDX], 0.0)
    np.testing.assert_array_equal(lim.ub[TORSION_IDX], 0.0)
    assert arm_nt.torsion is False and arm.torsion is True


# ----------------------------------------------------------------------------- phase (Eq. 10)
def bent(arm: HPNArm, k: int, angle: float) -> np.ndarray:
    """q_arm at rest with the first segment bent by ``angle`` about coordinate k (1: θx, 2: θy)."""
    q = arm.q0.copy()
    q[seg_index(0, k)] = angle
    return q[1:]


def test_phase_sign_convention(arm: HPNArm) -> None:
    q_x = bent(arm, 2, 0.3)  # θy > 0: tip toward +x
    assert arm.fk_arm(q_x)[0, 3] > 0
    assert arm.phase(q_x) == pytest.approx(np.pi / 2)
    q_y = bent(arm, 1, -0.3)  # θx < 0: tip toward +y
    assert arm.fk_arm(q_y)[1, 3] > 0
    assert arm.phase(q_y) == pytest.approx(0.0, abs=1e-12)
    assert arm.phase(bent(arm, 2, -0.3)) == pytest.approx(-np.pi / 2)
    assert abs(arm.phase(bent(arm, 1, 0.3))) == pytest.approx(np.pi)


def test_phase_ignores_the_base_rotation(arm: HPNArm) -> None:
    q = random_configs(arm, 1, seed=12)[0]
    T_arm = arm.fk_arm(q[1:])
    assert arm.phase(q[1:]) == pytest.approx(np.arctan2(T_arm[0, 3], T_arm[1, 3]))


def test_phase_gradient_matches_finite_differences(arm: HPNArm) -> None:
    q_arm = random_configs(arm, 1, seed=13)[0][1:]
    phi, g = arm.phase_gradient(q_arm)
    assert phi == pytest.approx(arm.phase(q_arm))
    h = 1e-6
    fd = np.array([(arm.phase(q_arm + h * e) - arm.phase(q_arm - h * e)) / (2 * h) for e in np.eye(NQ_ARM)])
    np.testing.assert_allclose(g, fd, atol=1e-7)


# ----------------------------------------------------------------------------- actuation (Eq. 8)
def test_actuation_jacobian_structure(arm: HPNArm) -> None:
    J = arm.J_a
    assert J.shape == (NQ_ARM, 3 * N_SEG)
    s = arm.params.slopes
    for i in range(N_SEG):
        block = J[Q_PER_SEG * i: Q_PER_SEG * (i + 1), 3 * i: 3 * i + 3]
        expected = np.zeros((5, 3))
        expected[0, 2], expected[1, 0], expected[2, 1], expected[4, 2] = (
            s.dd1_dPz[i], s.dtheta_x_dPx[i], s.dtheta_y_dPy[i], s.dd2_dPz[i])
        np.testing.assert_array_equal(block, expected)
        np.testing.assert_array_equal(block[3], 0.0)  # torsion is passive
    assert np.count_nonzero(J) == 4 * N_SEG


def test_pressures_inputs_round_trip_on_feasible_inputs(arm: HPNArm) -> None:
    G, h = arm.input_polytope()
    lo, hi = arm.params.p_min, arm.params.p_max
    for p in random_chamber_pressures(arm, 200, seed=14):
        P = arm.pressures_to_inputs(p)
        assert np.all(G @ P <= h + 1e-6)
        p_back = arm.inputs_to_pressures(P)
        assert np.all(p_back >= lo) and np.all(p_back <= hi)
        np.testing.assert_allclose(arm.pressures_to_inputs(p_back), P, atol=1e-6)


def test_polytope_is_exactly_the_reachable_set_of_inputs(arm: HPNArm) -> None:
    # P drawn from a box around the polytope: feasible ones map back exactly, the others are refused
    d = arm.params.p_max - arm.params.p_min
    rng = np.random.default_rng(15)
    n_in = n_out = 0
    for _ in range(400):
        P = np.ravel([[rng.uniform(-d, d), rng.uniform(-d, d), rng.uniform(0.0, d)] for _ in range(N_SEG)])
        P[3:] = np.tile([0.0, 0.0, 0.5 * d], N_SEG - 1)  # only the first segment varies
        if arm.inputs_feasible(P):
            n_in += 1
            p = arm.inputs_to_pressures(P)
            assert np.all(p >= arm.params.p_min) and np.all(p <= arm.params.p_max)
            np.testing.assert_allclose(arm.pressures_to_inputs(p), P, atol=1e-6)
        else:
            n_out += 1
            with pytest.raises(InputError, match="polytope"):
                arm.inputs_to_pressures(P)
    assert n_in > 50 and n_out > 50


def test_infeasible_inputs_are_rejected(arm: HPNArm) -> None:
    d = arm.params.p_max - arm.params.p_min
    P = np.tile([0.0, 0.0, 0.5 * d], N_SEG)
    assert arm.inputs_feasible(P)
    for bad in ([1.1 * d, 0, 0.5 * d], [0, 0, 1.1 * d], [0.5 * d, 0.5 * d, 0.05 * d], [0, 0, -0.01 * d]):
        Q = P.copy()
        Q[3:6] = bad
        assert not arm.inputs_feasible(Q)
        with pytest.raises(InputError, match="segment 2"):
            arm.inputs_to_pressures(Q)


# ----------------------------------------------------------------------------- limits
def test_configuration_limits_contain_the_rest_pose(arm: HPNArm) -> None:
    lim = arm.configuration_limits()
    assert lim.violation(arm.q0) <= 1e-6  # rows from the pressure polytope are in Pa
    assert len(lim.names) == lim.G.shape[0] == lim.h.size
    assert np.all(lim.lb <= lim.ub)


def test_configuration_limits_contain_the_actuation_model_image(arm: HPNArm) -> None:
    """q_arm_from_inputs(P) of feasible P satisfies every limit that comes from the pressures; the
    Table I bending limits (box and magnitude) are physical limits on top and may cut it further."""
    lim = arm.configuration_limits()
    from_pressures = np.array(["bending magnitude" not in n for n in lim.names])
    bend = np.concatenate([[1 + Q_PER_SEG * i + 1, 1 + Q_PER_SEG * i + 2] for i in range(N_SEG)])
    max_bend = np.repeat(arm.params.max_bending, 2)
    n_inside = 0
    for p in random_chamber_pressures(arm, 300, seed=16):
        q = np.concatenate([[0.0], arm.q_arm_from_inputs(arm.pressures_to_inputs(p))])
        assert np.all(lim.G[from_pressures] @ q <= lim.h[from_pressures] + 1e-6)
        others = np.setdiff1d(np.arange(NQ), bend)
        assert np.all(q[others] >= lim.lb[others] - 1e-12) and np.all(q[others] <= lim.ub[others] + 1e-12)
        within_table_i = np.all(np.abs(q[bend]) <= max_bend) and all(
            abs(q[bend[2 * i]]) + abs(q[bend[2 * i + 1]]) <= np.sqrt(2.0) * arm.params.max_bending[i]
            for i in range(N_SEG))
        if within_table_i:
            n_inside += 1
            assert lim.violation(q) <= 1e-6
    assert n_inside > 30


def test_actuation_functions_build_the_arms_limits_from_its_parameters(arm: HPNArm, arm_nt: HPNArm) -> None:
    for a in (arm, arm_nt):
        lim, ref = hpn_actuation.configuration_limits(a.params, a.torsion), a.configuration_limits()
        for f in ("lb", "ub", "G", "h"):
            np.testing.assert_array_equal(getattr(lim, f), getattr(ref, f))
        assert lim.names == ref.names
    G, h, names = hpn_actuation.input_polytope(arm.params.p_min, arm.params.p_max)
    G_arm, h_arm = arm.input_polytope()
    np.testing.assert_array_equal(G, G_arm)
    np.testing.assert_array_equal(h, h_arm)
    assert len(names) == G.shape[0] == 12 * N_SEG
    np.testing.assert_array_equal(hpn_actuation.actuation_jacobian(arm.params.slopes), arm.J_a)


def test_actuation_limits_admit_exactly_the_pressure_steps_that_stay_feasible(arm: HPNArm) -> None:
    """From (q_n, P), q_n + [0, J_a ΔP] satisfies the limits iff P + ΔP lies in the polytope (Eq. 8),
    whatever the model error in q_n; samples within 10 Pa of the polytope's boundary are skipped."""
    rng = np.random.default_rng(18)
    G_P, h_P = arm.input_polytope()
    d = arm.params.p_max - arm.params.p_min
    P = arm.pressures_to_inputs(random_chamber_pressures(arm, 1, seed=18)[0])
    q_n = np.concatenate([[0.1], arm.q_arm_from_inputs(P) + 1e-3 * rng.standard_normal(NQ_ARM)])
    lim = arm.actuation_limits(q_n, P)
    assert len(lim.names) == lim.G.shape[0] == lim.h.size
    n_in = n_out = 0
    for _ in range(300):
        dP = rng.uniform(-0.3 * d, 0.3 * d, 3 * N_SEG)
        slack = np.min(h_P - G_P @ (P + dP))
        if abs(slack) < 10.0:
            continue
        q = q_n + np.concatenate([[0.0], arm.J_a @ dP])
        if slack > 0:
            n_in += 1
            assert lim.violation(q) <= 1.0
        else:
            n_out += 1
            assert lim.violation(q) > 1.0
    assert n_in > 20 and n_out > 20


def test_torsion_free_actuation_limits_pin_the_torsion(arm_nt: HPNArm) -> None:
    lim = arm_nt.actuation_limits(arm_nt.q0, np.zeros(3 * N_SEG))
    np.testing.assert_array_equal(lim.lb[TORSION_IDX], 0.0)
    np.testing.assert_array_equal(lim.ub[TORSION_IDX], 0.0)


def test_hpn_still_exports_the_names_of_its_parts() -> None:
    """The parameters and the actuation live in their own modules; every public name stays importable
    from ``qpsoft.robots.hpn`` and is the same object there."""
    for part in (hpn_params, hpn_actuation):
        shared = [name for name in hpn.__all__ if hasattr(part, name)]
        assert shared and all(getattr(hpn, name) is getattr(part, name) for name in shared)
    assert all(hasattr(hpn, name) for name in hpn.__all__)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("q", [np.zeros(20), np.zeros(22), np.zeros((21, 1)), np.full(21, np.nan),
                               np.r_[np.inf, np.zeros(20)]])
def test_bad_configurations_raise_input_error(arm: HPNArm, q: np.ndarray) -> None:
    for fn in (arm.fk, arm.jacobian, arm.fk_jacobian, arm.evaluate, arm.jacobian_fd, arm.jacobian_masked):
        with pytest.raises(InputError):
            fn(q)


def test_bad_arm_configurations_and_batches_raise_input_error(arm: HPNArm) -> None:
    with pytest.raises(InputError, match="shape"):
        arm.phase(np.zeros(21))
    with pytest.raises(InputError, match="NaN"):
        arm.fk_arm(np.full(20, np.nan))
    with pytest.raises(InputError, match="shape"):
        arm.fk_batch(np.zeros((5, 20)))
    with pytest.raises(InputError, match="NaN"):
        arm.fk_batch(np.full((5, 21), np.nan))


def test_bad_pressures_and_inputs_raise_input_error(arm: HPNArm) -> None:
    with pytest.raises(InputError, match="shape"):
        arm.pressures_to_inputs(np.zeros(12))
    with pytest.raises(InputError, match="NaN"):
        arm.pressures_to_inputs(np.full(16, np.nan))
    with pytest.raises(InputError, match="12 entries"):
        arm.inputs_to_pressures(np.zeros(16))
    with pytest.raises(InputError, match="NaN"):
        arm.inputs_to_pressures(np.full(12, np.nan))
    with pytest.raises(InputError):
        arm.q_arm_from_inputs(np.zeros(11))


def test_repr_names_the_variant(arm: HPNArm, arm_nt: HPNArm) -> None:
    assert "torsion=True" in repr(arm) and "torsion=False" in repr(arm_nt)
