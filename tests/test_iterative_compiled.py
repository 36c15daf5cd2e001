"""The compiled small-step solves against the Python reference loop, and analytic against finite-
difference Jacobians in the paper's small-step iteration."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from qpsoft.control import compiled_steps
from qpsoft.control.iterative import (
    MAX_JOINT_STEP,
    JacobianSource,
    StepProblem,
    iterate_small_steps,
    small_step_solve,
    solve_small_steps,
)
from qpsoft.control.params import IterativeSettings
from qpsoft.robots.hpn import HPNArm
from qpsoft.solvers import parse_method

GAUSS_NEWTON = IterativeSettings(1.0, 1e-6, np.radians(5e-4), 60, 1e-6)
PAPER_STEP = IterativeSettings(0.1, 1e-6, np.radians(5e-4), 60, 1e-6)


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def _random_target(arm: HPNArm, rng: np.random.Generator, spread: float) -> np.ndarray:
    q = arm.q0.copy()
    q[1:] += rng.normal(0.0, spread, 20)
    q[0] = rng.uniform(-1.0, 1.0)
    return arm.fk(q)


@pytest.mark.parametrize("settings", [GAUSS_NEWTON, PAPER_STEP], ids=["alpha=1", "alpha=0.1"])
def test_compiled_pinv_equals_the_python_loop(arm: HPNArm, settings: IterativeSettings) -> None:
    jac = JacobianSource(arm)
    rng = np.random.default_rng(7)
    for k in range(12):
        T = _random_target(arm, rng, 0.15)
        free = arm.torsion_mask.copy()
        if k % 2:
            free[0] = 0.0  # the arm-frame form (estimation, hold_rot)
        q_init = arm.q0 + rng.normal(0.0, 0.05, arm.n_q) * free
        fast = solve_small_steps(jac, q_init, T, StepProblem(free), settings)
        ref = iterate_small_steps(jac, q_init, T, StepProblem(free), settings)
        assert (fast.status, fast.iterations, fast.converged) == (ref.status, ref.iterations, ref.converged), k
        np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.residual, ref.residual, rtol=0, atol=1e-10)


def test_compiled_pinv_reports_a_stall_and_the_cap(arm: HPNArm) -> None:
    jac = JacobianSource(arm)
    T = _random_target(arm, np.random.default_rng(3), 0.15)
    frozen = np.zeros(arm.n_q)  # nothing may move: the first step is zero
    stalled = solve_small_steps(jac, arm.q0, T, StepProblem(frozen), GAUSS_NEWTON)
    assert (stalled.status, stalled.iterations) == ("stalled", 1)
    capped = solve_small_steps(jac, arm.q0, T, StepProblem(arm.torsion_mask),
                               IterativeSettings(0.1, 1e-6, np.radians(5e-4), 3, 1e-6))
    ref = iterate_small_steps(jac, arm.q0, T, StepProblem(arm.torsion_mask),
                              IterativeSettings(0.1, 1e-6, np.radians(5e-4), 3, 1e-6))
    assert (capped.status, capped.iterations, capped.converged) == ("max_iters", 3, False)
    np.testing.assert_allclose(capped.q, ref.q, rtol=0, atol=1e-12)


def test_compiled_pinv_on_the_torsion_free_arm(arm: HPNArm) -> None:
    flat = arm.torsion_free()
    jac = JacobianSource(flat)
    T = _random_target(flat, np.random.default_rng(11), 0.1)
    fast = solve_small_steps(jac, flat.q0, T, StepProblem(flat.active_mask), GAUSS_NEWTON)
    ref = iterate_small_steps(jac, flat.q0, T, StepProblem(flat.active_mask), GAUSS_NEWTON)
    assert (fast.status, fast.iterations) == (ref.status, ref.iterations)
    np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-9)


def test_virtual_machine_form_equals_the_compiled_one(arm: HPNArm) -> None:
    """Without a C compiler the same CasADi function runs on the virtual machine: same numbers."""
    f_vm = compiled_steps.build_small_step_function(arm, 20, MAX_JOINT_STEP)
    f_c = compiled_steps.small_step_function(arm, 20, MAX_JOINT_STEP)
    z = compiled_steps.pack_input(np.zeros(compiled_steps.N_IN), arm.q0, _random_target(arm, np.random.default_rng(5), 0.1),
                                  arm.torsion_mask, 1.0, 1e-6, 1e-5, 1e-6)
    np.testing.assert_allclose(np.asarray(f_vm(ca.DM(z))).ravel(), f_c(z), rtol=0, atol=1e-12)


def test_bounded_daqp_steps_equal_the_generic_qp_path(arm: HPNArm) -> None:
    jac = JacobianSource(arm)
    rng = np.random.default_rng(2)
    method = parse_method("qp:daqp")
    for k in range(10):
        T = _random_target(arm, rng, 0.1)
        q_n = arm.q0.copy()
        q_n[1:] += rng.normal(0.0, 0.03, 20)
        limits = arm.configuration_limits() if k % 2 else arm.actuation_limits(q_n, np.full(12, 2e4))
        problem = StepProblem(arm.torsion_mask.copy(), method, limits, 0.1, 1e-6)
        fast = solve_small_steps(jac, q_n, T, problem, GAUSS_NEWTON)
        ref = iterate_small_steps(jac, q_n, T, problem, GAUSS_NEWTON)
        # the same QPs in the same order (matrices formed in compiled code): the same stops and
        # iteration counts, the iterates to rounding carried through the steps
        assert (fast.status, fast.iterations, fast.binding) == (ref.status, ref.iterations, ref.binding), k
        np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-8)
        np.testing.assert_allclose(fast.residual, ref.residual, rtol=0, atol=1e-8)
        # the bounds hold, or (for a start outside them) the iterate moved no further out
        moved = arm.torsion_mask > 0
        assert np.all(fast.q[moved] >= np.minimum(limits.lb, q_n)[moved] - 1e-9), k
        assert np.all(fast.q[moved] <= np.maximum(limits.ub, q_n)[moved] + 1e-9), k


def test_paper_iteration_analytic_equals_finite_differences(arm: HPNArm) -> None:
    """The paper's α = 0.1 pseudoinverse steps from q0: same iterations, same estimate, either Jacobian."""
    rng = np.random.default_rng(4)
    free = arm.active_mask.copy()
    free[0] = 0.0
    for _ in range(3):
        q = arm.q0.copy()
        q[1:] += rng.normal(0.0, 0.1, 20)
        T = arm.fk(q)  # θ_rot = 0: the arm-frame pose estimation reconstructs
        analytic = small_step_solve(JacobianSource(arm, "analytic"), arm.q0, T, free, PAPER_STEP)
        fd = small_step_solve(JacobianSource(arm, "fd"), arm.q0, T, free, PAPER_STEP)
        assert (analytic.status, analytic.iterations) == (fd.status, fd.iterations)
        np.testing.assert_allclose(analytic.q, fd.q, rtol=0, atol=1e-5)


@pytest.mark.parametrize("unwrap", [True, False], ids=["unwrapped", "principal"])
def test_compiled_pbks_target_equals_the_python_loop(arm: HPNArm, unwrap: bool) -> None:
    """PBKS's real-time target (small steps, phase-crossing stop, Newton phase correction) in one
    compiled call: the same status and q_d as the Python loop, crossings and misses both."""
    from qpsoft.control.params import load_control_params
    from qpsoft.control.pbks import PBKS
    from qpsoft.lie import unwrap_to

    pbks = PBKS(arm, load_control_params().pbks, "realtime", unwrap)
    rng = np.random.default_rng(7)
    statuses = set()
    for k in range(16):
        q_n = arm.q0[1:] + rng.normal(0.0, 0.15, 20) * arm.torsion_mask[1:]
        q_g = arm.q0[1:] + rng.normal(0.0, 0.15, 20) * arm.torsion_mask[1:]
        phi_n, phi_g = arm.phase(q_n), arm.phase(q_g)
        phi_g = unwrap_to(phi_g, phi_n) if unwrap else phi_g
        phi_d = phi_n + rng.uniform(-0.2, 1.1) * (phi_g - phi_n)  # some beyond φ_g: never crossed
        T_goal, side = arm.fk_arm(q_g), float(np.sign(phi_d - phi_n))
        fast = pbks._realtime_compiled(q_n, q_g, T_goal, phi_n, phi_d, side)
        ref = pbks._realtime_loop(q_n, q_g, T_goal, phi_n, phi_d, side)
        assert fast[1] == ref[1], k
        np.testing.assert_allclose(fast[0], ref[0], rtol=0, atol=1e-10)
        statuses.add(ref[1])
    assert statuses == {"realtime:crossed", "realtime:converged"}
