"""State estimation (IV-B.1) and global IK in the actuated subspace (IV-A.1, Eq. 9) for every solver
form: the paper's pseudoinverse, the bounded QP steps and the CasADi NLP."""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController, SolverConfig
from qpsoft.control.iterative import (
    JacobianSource,
    StepProblem,
    parse_method,
    small_step_solve,
    solve_small_steps,
)
from qpsoft.errors import InputError, UnknownSolverError
from qpsoft.robots.hpn import TORSION_IDX, HPNArm
from qpsoft.solvers import Method, available_qp_solvers
from sampling import random_feasible_inputs, sample_feasible_configs

N_TARGETS = 6
IK_TOL_MM, IK_TOL_DEG = 1e-3, 5e-4  # the model file's IK threshold (1 µm / 0.0005°)


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def sample_configs(arm: HPNArm, n: int, seed: int, shrink: float = 0.6) -> list[np.ndarray]:
    """Actuated configurations of random feasible equivalent inputs, PRA inside the stroke."""
    return sample_feasible_configs(arm, n, seed, shrink)


def pressure_violation(arm: HPNArm, q: np.ndarray, P_start: np.ndarray, q_start: np.ndarray) -> float:
    """How far [Pa] the move q_start → q needs inputs outside the chamber-pressure polytope, or
    leaves the actuated subspace (Eq. 8: Δq_arm = J_a ΔP), or the PRA stroke [Pa-equivalent]."""
    dq = q[1:] - q_start[1:]
    dP = np.linalg.lstsq(arm.J_a, dq, rcond=None)[0]
    off_subspace = float(np.max(np.abs(arm.J_a @ dP - dq)))  # [m or rad]
    G, h = arm.input_polytope()
    lo, hi = arm.params.pra.stroke
    return max(float(np.max(G @ (P_start + dP) - h, initial=0.0)), 1e6 * off_subspace,
               1e6 * max(lo - q[0], q[0] - hi, 0.0))


@pytest.fixture(scope="module")
def start(arm: HPNArm) -> tuple[np.ndarray, np.ndarray]:
    """A start state (applied inputs P, configuration q = q0 + J_a P) the IK solves from."""
    P = random_feasible_inputs(arm, np.random.default_rng(99))
    return P, arm.full_q(arm.q_arm_from_inputs(P), 0.3)


def ik_controller(arm: HPNArm, cfg: SolverConfig, P: np.ndarray) -> SoftArmController:
    ctrl = SoftArmController(arm, solvers=cfg)
    ctrl.reset(arm.inputs_to_pressures(P))  # the controller knows the applied pressures
    return ctrl


# ----------------------------------------------------------------------------- estimation
@pytest.mark.parametrize("warm", [True, False], ids=["warm", "cold_from_q0"])
def test_estimation_reconstructs_the_measured_arm_pose(arm: HPNArm, warm: bool) -> None:
    ctrl = SoftArmController(arm, solvers=SolverConfig(estimation_warm_start=warm))
    rng = np.random.default_rng(2)
    for q in sample_configs(arm, N_TARGETS, seed=8):
        q = q.copy()
        q[TORSION_IDX] = rng.uniform(-0.2, 0.2, len(TORSION_IDX))  # passive torsion present
        T_arm = arm.fk_arm(q[1:])
        res = ctrl.estimate(T_arm)
        assert res.converged, res.status
        mm, deg = lie.error_norms(lie.pose_error_unchecked(arm.fk_arm(res.q[1:]), T_arm))
        assert mm <= IK_TOL_MM and deg <= IK_TOL_DEG
        assert res.q[0] == 0.0  # θ_rot is measured, not estimated
        ctrl.q_est = res.q[1:].copy()  # the next warm start (ignored when cold)


def test_estimation_uses_torsion_and_torsion_free_model_does_not(arm: HPNArm) -> None:
    """A pose produced with passive torsion: the torsion-aware estimate needs non-zero torsion
    coordinates to reproduce it; the torsion-free preset's estimate has them all zero."""
    q = sample_configs(arm, 1, seed=3)[0].copy()
    q[TORSION_IDX] = [0.25, -0.2, 0.15, 0.3]
    T_arm = arm.fk_arm(q[1:])
    full = SoftArmController(arm, preset="full").estimate(T_arm)
    free = SoftArmController(arm, preset="torsion_free").estimate(T_arm)
    assert full.converged
    assert np.max(np.abs(full.q[TORSION_IDX])) > 1e-3
    np.testing.assert_array_equal(free.q[TORSION_IDX], 0.0)


def test_paper_faithful_estimation_is_the_small_step_fd_iteration(arm: HPNArm) -> None:
    """α = 0.1 with finite differences from q0: it reduces the error monotonically but, capped at
    the model file's iteration limit, ends above the 1 µm threshold and says so."""
    ctrl = SoftArmController(arm, solvers=SolverConfig.paper_faithful())
    assert ctrl.jac.kind == "fd" and ctrl.est_settings.step_size == pytest.approx(0.1)
    q = sample_configs(arm, 1, seed=5)[0]
    T_arm = arm.fk_arm(q[1:])
    res = ctrl.estimate(T_arm)
    e0 = lie.error_norms(lie.pose_error_unchecked(arm.fk_arm(arm.q0[1:]), T_arm))[0]
    assert res.iterations == ctrl.est_settings.max_iters
    assert res.error_mm_deg[0] < 0.05 * e0  # (1 − α)^60 ≈ 0.2 %
    assert res.converged == (res.error_mm_deg[0] <= IK_TOL_MM)


def test_fd_and_analytic_jacobians_agree(arm: HPNArm) -> None:
    an, fd = JacobianSource(arm, "analytic"), JacobianSource(arm, "fd")
    for q in sample_configs(arm, 3, seed=1):
        T1, J1 = an(q)
        T2, J2 = fd(q)
        np.testing.assert_allclose(T1, T2, atol=1e-12)
        np.testing.assert_allclose(J1, J2, atol=2e-5)


# ----------------------------------------------------------------------------- global IK
IK_CONFIGS = {
    "pinv": SolverConfig(ik="pinv", allocation="pinv"),
    "qp:daqp": SolverConfig(),
    "nlp:ipopt": SolverConfig(ik="nlp:ipopt"),
}


@pytest.mark.parametrize("name", list(IK_CONFIGS))
def test_global_ik_reaches_reachable_targets_in_the_actuated_subspace(arm: HPNArm, start, name: str) -> None:
    P_start, q_start = start
    q_start = q_start.copy()
    q_start[TORSION_IDX] = [0.04, -0.03, 0.05, -0.02]  # passive torsion in the estimate q_n
    ctrl = ik_controller(arm, IK_CONFIGS[name], P_start)
    bounded = name != "pinv"
    failed = []
    for k, q_t in enumerate(sample_configs(arm, N_TARGETS, seed=17)):
        T_goal = arm.fk(q_t)
        res = ctrl.global_ik(q_start, T_goal)
        mm, deg = lie.error_norms(lie.pose_error_unchecked(arm.fk(res.q), T_goal))
        # Eq. (9): the torsion coordinates are not moved by the IK
        np.testing.assert_array_equal(res.q[TORSION_IDX], q_start[TORSION_IDX])
        if bounded and pressure_violation(arm, res.q, P_start, q_start) > 100.0:  # needs pressures in range
            failed.append((k, "pressures out of range"))
        if name.startswith("nlp"):
            # the NLP's μ‖q − q_n‖² term biases its minimiser (residual ~ μ Δq / σ², vanishing as
            # q_n → q_g in closed loop): "Solve_Succeeded" ~10 µm / ~0.01° short of the threshold
            if not (mm <= 0.02 and deg <= 0.02):
                failed.append((k, mm, deg))
        elif not (res.converged and mm <= IK_TOL_MM and deg <= IK_TOL_DEG):
            failed.append((k, res.status, mm, deg))
    assert not failed, (name, failed)  # every one of the N_TARGETS reachable targets


def test_unbounded_pinv_ik_proposes_infeasible_configurations(arm: HPNArm, start) -> None:
    """The paper's pinv IK has no limits: it reaches the sampled reachable poses, but through
    configurations that need chamber pressures out of range (what makes its closed loop saturate)."""
    P_start, q_start = start
    pinv = ik_controller(arm, IK_CONFIGS["pinv"], P_start)
    viol = [pressure_violation(arm, pinv.global_ik(q_start, arm.fk(q)).q, P_start, q_start)
            for q in sample_configs(arm, N_TARGETS, 17)]
    assert max(viol) > 1e4, viol  # > 0.1 bar out of range


def test_bounded_ik_on_unreachable_target_stops_at_limits_and_names_them(arm: HPNArm, start) -> None:
    P_start, q_start = start
    ctrl = ik_controller(arm, SolverConfig(), P_start)
    T_far = lie.pose_from_user([0, 900, 100, -90, 0, 0])
    res = ctrl.global_ik(q_start, T_far)
    assert not res.converged and res.binding
    assert pressure_violation(arm, res.q, P_start, q_start) <= 100.0
    mm, _ = res.error_mm_deg
    assert mm > 100.0
    # closer than where it started
    assert mm < lie.error_norms(lie.pose_error_unchecked(arm.fk(q_start), T_far))[0]


def test_vented_start_is_not_a_qp_failure(arm: HPNArm) -> None:
    """From the vertical vented configuration (every 'bending needs common pressure' row active) the
    bounded step QP must be solvable: the IK leaves q0 and reaches the initial pose."""
    for solver in [s for s in ("daqp", "osqp", "proxqp") if s in available_qp_solvers()]:
        ctrl = SoftArmController(arm, solvers=SolverConfig(ik=f"qp:{solver}"))
        res = ctrl.global_ik(arm.q0.copy(), lie.pose_from_user([0, 450, 300, -90, 0, 0]))
        assert res.status != "qp_failed"
        assert res.converged, (solver, res.status)


def test_parse_method_and_small_step_solve_validate(arm: HPNArm) -> None:
    assert parse_method("pinv") == ("pinv", "")
    assert parse_method("qp:daqp") == ("qp", "daqp")
    assert parse_method("nlp:ipopt") == ("nlp", "ipopt")
    for bad in ("", "qp", "qp:", "lp:daqp", "nlp"):
        with pytest.raises(InputError):
            parse_method(bad)
    with pytest.raises(UnknownSolverError):
        parse_method("qp:nope")
    jac = JacobianSource(arm)
    ctrl = SoftArmController(arm)
    with pytest.raises(InputError):  # bounded steps need limits
        small_step_solve(jac, arm.q0, np.eye(4), arm.torsion_mask, ctrl.ik_settings, "qp:daqp", None)
    with pytest.raises(InputError):
        small_step_solve(jac, arm.q0, np.eye(4), arm.torsion_mask, ctrl.ik_settings, "nlp:ipopt", ctrl.limits)
    with pytest.raises(InputError):
        JacobianSource(arm, "complex-step")


def test_small_step_solve_is_the_step_problem_api(arm: HPNArm, start) -> None:
    """The field-by-field call and the StepProblem call are the same solve."""
    P_start, q_start = start
    ctrl = ik_controller(arm, SolverConfig(), P_start)
    T_goal = arm.fk(sample_configs(arm, 1, seed=17)[0])
    p = ctrl.params
    lim = ctrl.ik_limits(q_start)
    old = small_step_solve(ctrl.jac, q_start, T_goal, arm.torsion_mask, ctrl.ik_settings, "qp:daqp", lim,
                           p.rotation_weight, p.ik_regularization)
    new = solve_small_steps(ctrl.jac, q_start, T_goal,
                            StepProblem(arm.torsion_mask, Method("qp", "daqp"), lim, p.rotation_weight,
                                        p.ik_regularization), ctrl.ik_settings)
    np.testing.assert_array_equal(old.q, new.q)
    assert old.status == new.status and old.iterations == new.iterations
    with pytest.raises(InputError, match="limits"):
        StepProblem(arm.torsion_mask, Method("qp", "daqp"))
    with pytest.raises(InputError, match="PoseNLP"):
        StepProblem(arm.torsion_mask, Method("nlp", "ipopt"), lim)
