"""The per-call shortcuts of the control cycle give the bits of the numpy calls they replace, and a
compiled function's own buffers are shared with no other caller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.compiled import FastFunction
from qpsoft.control.allocation import allocate_pra
from qpsoft.control.compiled_bounded import CompiledBoundedSteps, bounded_function
from qpsoft.control.iterative import MAX_JOINT_STEP, damped_pinv_step, residual_norms, solve_spd
from qpsoft.control.stages.arm import limit_task_step, reference_pose
from qpsoft.errors import InputError
from qpsoft.robots.hpn import HPNArm


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def _reference_damped_step(J: np.ndarray, e: np.ndarray, damping: float, weight: np.ndarray | None) -> np.ndarray:
    JW = J if weight is None else J * weight
    JJt = JW @ J.T
    JJt[np.diag_indices_from(JJt)] += damping
    return JW.T @ np.linalg.solve(JJt, e)


def test_damped_step_has_the_bits_of_np_linalg_solve() -> None:
    rng = np.random.default_rng(5)
    for k in range(200):
        J = rng.normal(size=(6, 20)) * 10.0 ** rng.uniform(-3, 1)
        e = rng.normal(size=6) * 10.0 ** rng.uniform(-6, 0)
        w = None if k % 2 else rng.uniform(1e-6, 1.0, 20)
        assert np.array_equal(damped_pinv_step(J, e, 1e-6, w), _reference_damped_step(J, e, 1e-6, w)), k


def test_a_singular_system_still_raises() -> None:
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        solve_spd(np.zeros((3, 3)), np.ones(3))


def test_residual_norms_are_lie_error_norms_bit_for_bit() -> None:
    rng = np.random.default_rng(6)
    for _ in range(500):
        e = rng.normal(size=6) * 10.0 ** rng.uniform(-12, 2)
        assert residual_norms(e) == lie.error_norms(e)
    with pytest.raises(InputError):
        residual_norms(np.array([np.nan, 0, 0, 0, 0, 0]))
    huge = np.array([1e200, 1e200, 0, 0, 0, 0])  # x·x overflows: the scaled norm of lie.error_norms
    with pytest.warns(RuntimeWarning, match="overflow"):
        assert residual_norms(huge) == lie.error_norms(huge)


def test_task_step_cap_and_pra_differential_keep_their_values() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        v = rng.normal(size=6) * 10.0 ** rng.uniform(-4, 0)
        out, cut = limit_task_step(v, 2e-3, 0.02)
        p, r = float(np.linalg.norm(v[:3])), float(np.linalg.norm(v[3:]))
        s = min(1.0, 2e-3 / p if p > 0 else 1.0, 0.02 / r if r > 0 else 1.0)
        assert np.array_equal(out, v * s) and cut == (s < 1.0)


def test_pra_differential_is_clipped_as_np_clip_does(arm: HPNArm) -> None:
    pra = arm.params.pra
    rng = np.random.default_rng(8)
    for _ in range(300):
        p_r, p_l = rng.uniform(pra.p_min, pra.p_max, 2)
        d = rng.normal() * (pra.p_max - pra.p_min)
        cmd = allocate_pra(p_r, p_l, d, pra)
        mean = 0.5 * (p_r + p_l)
        half = min(mean - pra.p_min, pra.p_max - mean)
        diff = float(np.clip((p_r - p_l) + d, -2.0 * half, 2.0 * half))
        assert (cmd.p_r, cmd.p_l) == (mean + 0.5 * diff, mean - 0.5 * diff)


def test_reference_pose_is_the_pose_the_error_points_at(arm: HPNArm) -> None:
    T_n = arm.fk_arm(arm.q0[1:])
    T_d = T_n @ lie.transform(lie.rot_z(0.03), [0.01, -0.02, 0.005])
    e = lie.pose_error_unchecked(T_n, T_d)
    np.testing.assert_allclose(reference_pose(T_n, e), T_d, atol=1e-12)


def test_own_buffers_are_not_shared(arm: HPNArm) -> None:
    shared = bounded_function(arm, 0, MAX_JOINT_STEP)
    a, b = shared.own_buffers(), shared.own_buffers()
    assert isinstance(a, FastFunction) and a.function is shared.function
    assert a.input is not b.input and a.output is not b.output and a.input is not shared.input
    a.input[:] = 1.0
    assert not np.any(b.input) and not np.any(shared.input)
    x = np.zeros(a.n_in)
    x[:21] = arm.q0
    a.input[:] = x
    np.testing.assert_array_equal(a.evaluate(), shared(x))


def test_two_bounded_loops_on_one_function_do_not_disturb_each_other(arm: HPNArm) -> None:
    T = arm.fk(arm.q0 + 0.02)
    lim = arm.configuration_limits()
    m = lim.G.shape[0]
    one, two = CompiledBoundedSteps(arm, m, MAX_JOINT_STEP), CompiledBoundedSteps(arm, m, MAX_JOINT_STEP)
    for steps in (one, two):
        steps.set_problem(T, arm.torsion_mask.astype(float), (1.0, 1e-6, 1e-5), 0.1, 1e-6, lim)
    ref = one.solve(arm.q0, 60)
    two.set_problem(arm.fk(arm.q0 - 0.02), arm.torsion_mask.astype(float), (1.0, 1e-6, 1e-5), 0.1, 1e-6, lim)
    two.solve(arm.q0, 60)
    again = one.solve(arm.q0, 60)
    assert again.status == ref.status and again.iterations == ref.iterations
    assert np.array_equal(again.q, ref.q) and math.isfinite(float(again.residual[0]))
