"""The metric of the paper algorithm's pseudoinverses: Δq = W Jᵀ (J W Jᵀ + λ I)⁻¹ ξ with W = s² on the
prismatic coordinates d1, d2 (d in units of s) and 1 on the angles.

W = I is the minimum-norm step bit for bit; the weighted step is the pseudoinverse step in the scaled
coordinates; the compiled forms equal the Python loops; every stage of the paper algorithm reads the
scale from the control settings, the qpsoft algorithm never; Eq. (12) J_a⁺ needs no metric.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpsoft.control.allocation import ArmAllocator
from qpsoft.control.controller import SoftArmController
from qpsoft.control.iterative import (
    JacobianSource,
    StepProblem,
    damped_pinv_step,
    iterate_small_steps,
    pinv_metric,
    small_step_solve,
    solve_small_steps,
)
from qpsoft.control.params import IterativeSettings, load_control_params
from qpsoft.control.pbks import PBKS
from qpsoft.errors import InputError
from qpsoft.experiments import tuning
from qpsoft.lie import unwrap_to
from qpsoft.params import model_path
from qpsoft.robots.hpn import COORDINATE_NAMES, HPNArm

PAPER_STEP = IterativeSettings(0.1, 1e-6, np.radians(5e-4), 400, 1e-6)
PRESETS = ("full", "no_pbks", "torsion_free", "incremental")


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def test_the_metric_scales_only_the_prismatic_coordinates() -> None:
    assert pinv_metric(1.0) is None  # W = I: the minimum-norm step
    w = pinv_metric(1e-3)
    lengths = np.array([n.endswith((" d1", " d2")) for n in COORDINATE_NAMES])
    assert lengths.sum() == 8
    np.testing.assert_array_equal(w[lengths], 1e-6)
    np.testing.assert_array_equal(w[~lengths], 1.0)
    np.testing.assert_array_equal(pinv_metric(1e-3, 20), w[1:])  # the arm coordinates (no θ_rot)
    for bad in (0.0, -1e-3, np.inf, np.nan):
        with pytest.raises(InputError, match="length scale"):
            pinv_metric(bad)


def test_unit_weight_is_the_minimum_norm_step_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        J, e = rng.normal(size=(6, 21)), rng.normal(size=6)
        JJt = J @ J.T
        JJt[np.diag_indices_from(JJt)] += 1e-6
        old = J.T @ np.linalg.solve(JJt, e)  # the step before the metric existed
        np.testing.assert_array_equal(damped_pinv_step(J, e, 1e-6), old)
        np.testing.assert_allclose(damped_pinv_step(J, e, 1e-6, np.ones(21)), old, rtol=1e-12, atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([1.0, 0.1, 1e-2, 1e-3]))
def test_the_weighted_step_is_the_pseudoinverse_in_scaled_coordinates(seed: int, scale: float) -> None:
    """With q = S q̃ (d = s d̃), lstsq's minimum-norm solution of (J S) Δq̃ = ξ mapped back, S Δq̃."""
    rng = np.random.default_rng(seed)
    J, e = rng.normal(size=(6, 21)) * rng.uniform(0.01, 1.0, 21), rng.normal(size=6)
    w = pinv_metric(scale)
    s = np.ones(21) if w is None else np.sqrt(w)
    ref = s * np.linalg.lstsq(J * s, e, rcond=None)[0]
    np.testing.assert_allclose(damped_pinv_step(J, e, 0.0, w), ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())


def test_a_small_length_scale_moves_a_tip_error_into_bending(arm: HPNArm) -> None:
    """The diagnosed failure: at s = 1 m a tip error goes into elongation; at s = 1 mm into bending."""
    q = arm.q0.copy()
    q[2::5] += 0.2  # θx of every segment: a bent arm
    J = JacobianSource(arm)(q)[1][:, 1:]
    e = np.array([0.01, 0.01, 0.01, 0.0, 0.0, 0.0])  # 10 mm along each axis
    lengths = np.array([n.endswith((" d1", " d2")) for n in COORDINATE_NAMES[1:]])
    for scale, elongation_share in ((1.0, 0.5), (1e-3, 0.01)):
        dq = damped_pinv_step(J, e, 1e-12, pinv_metric(scale, 20))
        tip = J * dq  # each coordinate's share of the tip motion
        share = float(np.abs(tip[:3, lengths]).sum() / np.abs(tip[:3]).sum())
        assert (share > elongation_share) if scale == 1.0 else (share < elongation_share), (scale, share)


@pytest.mark.parametrize("scale", [1.0, 1e-2])
def test_the_compiled_weighted_solve_equals_the_python_loop(arm: HPNArm, scale: float) -> None:
    """Iterate for iterate. (At s = 1 mm the lengths' directions of J W Jᵀ are ~1e-6, the size of the
    damping λ², so the compiled and numpy solves part at ~1e-5 over a few hundred steps, both converged.)"""
    jac = JacobianSource(arm)
    rng = np.random.default_rng(5)
    w = pinv_metric(scale)
    for k in range(4):
        q = arm.q0.copy()
        q[1:] += rng.normal(0.0, 0.1, 20) * arm.torsion_mask[1:]
        T, free = arm.fk(q), arm.torsion_mask.copy()
        fast = solve_small_steps(jac, arm.q0, T, StepProblem(free, weight=w), PAPER_STEP)
        ref = iterate_small_steps(jac, arm.q0, T, StepProblem(free, weight=w), PAPER_STEP)
        assert (fast.status, fast.iterations) == (ref.status, ref.iterations), k
        np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-9)
        ones = small_step_solve(jac, arm.q0, T, free, PAPER_STEP, weight=np.ones(21))
        if w is None:  # W given as ones: the W = I iterates
            np.testing.assert_allclose(ones.q, fast.q, rtol=0, atol=1e-12)


def test_the_compiled_weighted_pbks_target_equals_the_python_loop(arm: HPNArm) -> None:
    """The real-time target with the metric (small steps and phase correction) compiled and looped."""
    pbks = PBKS(arm, load_control_params().pbks, "realtime", False, weight=pinv_metric(1e-2))
    unit = PBKS(arm, load_control_params().pbks, "realtime", False)
    rng = np.random.default_rng(7)
    differs = 0
    for k in range(10):
        q_n = arm.q0[1:] + rng.normal(0.0, 0.15, 20) * arm.torsion_mask[1:]
        q_g = arm.q0[1:] + rng.normal(0.0, 0.15, 20) * arm.torsion_mask[1:]
        phi_n, phi_g = arm.phase(q_n), arm.phase(q_g)
        phi_d = phi_n + rng.uniform(0.2, 0.8) * (unwrap_to(phi_g, phi_n) - phi_n)
        T_goal, side = arm.fk_arm(q_g), float(np.sign(phi_d - phi_n))
        fast = pbks._realtime_compiled(q_n, q_g, T_goal, phi_n, phi_d, side)
        ref = pbks._realtime_loop(q_n, q_g, T_goal, phi_n, phi_d, side)
        assert fast[1] == ref[1], k
        np.testing.assert_allclose(fast[0], ref[0], rtol=0, atol=1e-10)
        if fast[1] == "realtime:crossed":
            assert abs(arm.phase(fast[0]) - phi_d) < 1e-8  # Φ(q_d) = φ_d in either metric
            differs += not np.allclose(fast[0], unit._realtime_compiled(q_n, q_g, T_goal, phi_n, phi_d, side)[0])
    assert differs > 0


@pytest.mark.parametrize("preset", PRESETS)
def test_every_paper_stage_reads_the_scale_and_qpsoft_none(arm: HPNArm, preset: str) -> None:
    params = replace(load_control_params(), paper_pinv_length_scale=1e-3)
    w = pinv_metric(1e-3)
    ctrl = SoftArmController(arm, params=params, preset=preset, algorithm="paper", jacobian="analytic")
    s = ctrl.stages
    np.testing.assert_array_equal(s.estimator.problem.weight, w)
    np.testing.assert_array_equal(s.arm.weight, w)
    np.testing.assert_array_equal(s.arm.weight_arm, w[1:])
    if s.global_ik is not None:
        np.testing.assert_array_equal(s.global_ik.weight, w)
    if preset == "full" or preset == "torsion_free":
        np.testing.assert_array_equal(s.sync.pbks.weight, w)
    ours = SoftArmController(arm, params=params, preset=preset).stages
    assert ours.estimator.problem.weight is None and ours.arm.weight is None
    assert ours.global_ik is None or ours.global_ik.weight is None
    unit = SoftArmController(arm, params=replace(params, paper_pinv_length_scale=1.0), preset=preset,
                             algorithm="paper", jacobian="analytic").stages
    assert unit.estimator.problem.weight is None and unit.arm.weight is None


def test_a_metric_is_refused_for_a_bounded_step(arm: HPNArm) -> None:
    from qpsoft.solvers import parse_method

    with pytest.raises(InputError, match="'pinv' step only"):
        StepProblem(arm.torsion_mask, parse_method("qp:daqp"), arm.configuration_limits(), weight=np.ones(21))
    with pytest.raises(InputError, match="positive"):
        StepProblem(arm.torsion_mask, weight=np.zeros(21))


def test_eq12_allocation_needs_no_metric(arm: HPNArm) -> None:
    """Each J_a column drives one segment's d1 and d2 together (P_z) or one bending angle (P_x, P_y), so
    the least-squares ΔP of Eq. (12) is the same in any metric with one scale on all lengths."""
    alloc = ArmAllocator(arm, 0.1, "pinv")
    lengths = np.array([n.endswith((" d1", " d2")) for n in COORDINATE_NAMES[1:]])
    nz = np.abs(arm.J_a) > 0
    assert not any(nz[lengths, j].any() and nz[~lengths, j].any() for j in range(12))  # lengths or angles
    rng = np.random.default_rng(2)
    for _ in range(10):
        dq = rng.normal(size=20) * np.where(lengths, 1e-3, 1e-2)  # d1 ≠ d2: an inconsistent request
        for scale in (1e-2, 1e-3):
            m = 1.0 / np.sqrt(pinv_metric(scale, 20))  # the residual in units of s
            weighted = np.linalg.lstsq(arm.J_a * m[:, None], dq * m, rcond=None)[0]
            np.testing.assert_allclose(weighted, alloc.J_a_pinv @ dq, rtol=1e-9, atol=1e-9 * np.abs(weighted).max())


def test_the_scale_is_read_from_the_file_and_round_trips_through_the_tuning_writer(tmp_path) -> None:
    base = load_control_params()
    assert base.pinv_length_scale("qpsoft") == 1.0
    assert base.pinv_length_scale("paper") == base.paper_pinv_length_scale
    f = tmp_path / "hpn_control.yaml"
    f.write_text(model_path("hpn_control.yaml").read_text())
    chosen = {**tuning.current_gains(base, "paper"), "pinv_length_scale": 0.001}
    tuning.write_gains(chosen, seed=123, path=f, how="--algorithm paper", algorithm="paper")
    p = load_control_params(f)
    assert p.paper_pinv_length_scale == 0.001
    assert tuning.current_gains(p, "paper") == pytest.approx(chosen)
    line = next(x for x in f.read_text().splitlines() if "pinv_length_scale_m" in x)
    assert "value: 0.001," in line and "tuning seed 123" in line
    applied = tuning.apply_gains(base, {"pinv_length_scale": 0.01}, "paper")
    assert applied.paper_pinv_length_scale == 0.01
    np.testing.assert_array_equal(applied.paper_gains.arm_ki, base.paper_gains.arm_ki)
    with pytest.raises(InputError, match="unknown gain"):
        tuning.apply_gains(base, {"pinv_length_scale": 0.01})  # the qpsoft algorithm has no such setting
    with pytest.raises(InputError, match="paper_pinv_length_scale"):
        replace(base, paper_pinv_length_scale=0.0)
