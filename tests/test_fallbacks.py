"""Every fallback path of the System S controller and plant, made to happen.

Estimation capped at one iteration (best effort, flagged), global IK that does not converge (flagged;
the model limits' second opinion when the actuation limits are too strict), the allocation QP failing
(the scaled pseudoinverse step, flagged), the NLP capped at one iteration (its status reported), and
the plant's arm equilibrium capped at one Newton step (``EquilibriumError``).
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control import allocation as allocation_module
from qpsoft.control import iterative as iterative_module
from qpsoft.control.allocation import ArmAllocator
from qpsoft.control.controller import SoftArmController, SolverConfig
from qpsoft.control.iterative import small_step_solve
from qpsoft.errors import EquilibriumError, NoSolutionFound
from qpsoft.interface import Measurement
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim.hpn_plant import ArmStatics, load_plant_params, with_overrides
from qpsoft.sim.workspace import sample_workspace
from qpsoft.solvers import daqp_form as daqp_form_module
from qpsoft.solvers.nlp import NLPSolver

T_INITIAL = lie.pose_from_user([0.0, 450.0, 300.0, -90.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def bent_inputs(r: float = 0.8e5, pz: float = 1.5e5) -> np.ndarray:
    return np.tile([r, 0.3 * r, pz], 4)


def measurement_of(arm: HPNArm, P: np.ndarray, theta: float = 0.2) -> Measurement:
    """The exact frame of the controller model at inputs P (12,) [Pa] and PRA angle θ [rad]."""
    return Measurement(0.0, arm.fk(arm.full_q(arm.q_arm_from_inputs(P), theta)), theta, True)


def started(arm: HPNArm, P: np.ndarray, solvers: SolverConfig | None = None, preset: str = "full"
            ) -> SoftArmController:
    ctrl = SoftArmController(arm, preset=preset, solvers=solvers)
    ctrl.reset(arm.inputs_to_pressures(P))
    return ctrl


def assert_command_in_range(arm: HPNArm, cmd) -> None:
    p, pra = arm.params, arm.params.pra
    assert np.all(np.isfinite(cmd.arm_pressures)) and np.all(np.isfinite(cmd.pra_pressures))
    assert np.all(cmd.arm_pressures >= p.p_min) and np.all(cmd.arm_pressures <= p.p_max)
    assert np.all(cmd.pra_pressures >= pra.p_min) and np.all(cmd.pra_pressures <= pra.p_max)


# ----------------------------------------------------------------------------- estimation
def test_estimation_capped_at_one_iteration_is_best_effort_and_flagged(arm: HPNArm) -> None:
    P = bent_inputs()
    ctrl = started(arm, P, SolverConfig(estimation_warm_start=True))
    est = ctrl.stages.estimator
    est.settings = replace(est.settings, max_iters=1)  # no pose off q0 is reached in one step
    ctrl.set_goal(T_INITIAL)
    cmd = ctrl.step(measurement_of(arm, P))
    st = cmd.status
    assert not st.estimation_converged and st.estimation_iters == 1
    assert "estimation_best_effort" in st.fallbacks
    assert "estimation_not_converged" in st.flags() and not st.nominal
    assert_command_in_range(arm, cmd)
    # the cycle went on with the best-effort estimate: one step from q0 toward the measured pose
    T_arm = lie.transform(lie.rot_z(-0.2)) @ measurement_of(arm, P).T_world_ee  # undo the PRA rotation
    q_one = small_step_solve(ctrl.jac, arm.q0.copy(), T_arm, est.free, est.settings).q
    np.testing.assert_allclose(ctrl.last["q_n"][1:], q_one[1:], atol=1e-12)
    assert ctrl.last["q_n"][0] == 0.2


# ----------------------------------------------------------------------------- global IK
def test_unreachable_goal_flags_the_ik_and_keeps_commands_in_range(arm: HPNArm) -> None:
    P = bent_inputs()
    ctrl = started(arm, P)
    ctrl.set_goal(lie.pose_from_user([0, 900, 100, -90, 0, 0]))
    cmd = ctrl.step(measurement_of(arm, P))
    st = cmd.status
    assert not st.ik_converged and st.ik_status != "converged"
    assert f"ik_{st.ik_status}" in st.flags().split(";") and not st.nominal
    assert st.ik_binding  # it names the limits it stopped at
    assert ctrl.stages.global_ik.q_g_prev is None  # a non-converged q_g is never a warm start
    assert_command_in_range(arm, cmd)


def test_too_strict_actuation_limits_get_the_model_limits_second_opinion(arm: HPNArm) -> None:
    """The applied inputs say every chamber is at p_max while the estimate q_n is the vented q0: the
    actuation limits (headroom of the applied pressures) allow no extension, so an extended goal is
    out of their reach; the model's absolute limits reach it, and the status says which limits."""
    P_applied = np.tile([0.0, 0.0, arm.params.p_max], 4)
    ctrl = started(arm, P_applied)
    q_n = arm.q0.copy()
    T_goal = arm.fk(arm.full_q(arm.q_arm_from_inputs(bent_inputs(0.3e5, 1.5e5)), 0.0))
    strict = small_step_solve(ctrl.jac, q_n, T_goal, arm.torsion_mask, ctrl.ik_settings, "qp:daqp",
                              ctrl.ik_limits(q_n), ctrl.params.rotation_weight, ctrl.params.ik_regularization)
    assert not strict.converged  # the first opinion fails
    res = ctrl.global_ik(q_n, T_goal)
    assert res.status.endswith("(model limits)"), res.status
    assert res.converged
    assert lie.error_norms(res.residual)[0] < lie.error_norms(strict.residual)[0]
    assert arm.configuration_limits().violation(res.q) <= 100.0  # polytope rows in Pa: ≤ 1 mbar


# ----------------------------------------------------------------------------- allocation
def failing_solve_qp(*args, **kwargs):
    raise NoSolutionFound(None, None, "forced failure", "daqp")


def failing_daqp_solve(H, c, *args, **kwargs):
    """DAQP's answer when it finds no solution: a negative exit flag."""
    return np.zeros(len(c)), 0.0, -1, {}


def force_allocation_qp_failure(monkeypatch) -> None:
    """Make the allocation QP fail, on the generic QP layer and on the DAQP form the allocator solves
    itself (only the buffered form's DAQP, which System S uses for allocation alone: the IK's QPs
    still solve)."""
    monkeypatch.setattr(allocation_module, "solve_qp", failing_solve_qp)
    monkeypatch.setattr(daqp_form_module, "daqp", SimpleNamespace(solve=failing_daqp_solve))


def test_allocation_qp_failure_falls_back_to_the_pinv_step(arm: HPNArm, monkeypatch) -> None:
    P = bent_inputs()
    J_arm = ctrl_jacobian(arm, P)
    dq = arm.J_a @ np.full(12, 1e3)
    expected = ArmAllocator(arm, 0.1, "pinv").allocate(P, dq, J_arm)
    force_allocation_qp_failure(monkeypatch)
    res = ArmAllocator(arm, 0.1, "qp:daqp").allocate(P, dq, J_arm)
    assert res.fallback and res.method == "pinv"
    np.testing.assert_array_equal(res.P, expected.P)
    assert res.scale == expected.scale and res.clipped == expected.clipped


def ctrl_jacobian(arm: HPNArm, P: np.ndarray) -> np.ndarray:
    return SoftArmController(arm).jac(arm.full_q(arm.q_arm_from_inputs(P), 0.0))[1][:, 1:]


def test_allocation_qp_failure_in_a_cycle_is_flagged(arm: HPNArm, monkeypatch) -> None:
    P = bent_inputs()
    ctrl = started(arm, P)
    ctrl.set_goal(T_INITIAL)
    force_allocation_qp_failure(monkeypatch)
    cmd = ctrl.step(measurement_of(arm, P))
    assert "allocation_qp_failed_pinv_used" in cmd.status.fallbacks
    assert "allocation_qp_failed_pinv_used" in cmd.status.flags() and not cmd.status.nominal
    assert_command_in_range(arm, cmd)
    assert not np.array_equal(ctrl.stages.arm.P, P)  # the pinv step was applied, not a hold


# ----------------------------------------------------------------------------- NLP
def one_iteration_nlp(monkeypatch) -> None:
    """Every NLP the control package builds from now on stops after one Ipopt iteration."""
    def capped(x, f, g=None, p=None, solver="ipopt", options=None):
        return NLPSolver(x, f, g, p, solver, {**(options or {}), "ipopt.max_iter": 1})
    monkeypatch.setattr(iterative_module, "NLPSolver", capped)


def test_nlp_ik_capped_at_one_iteration_reports_its_status(arm: HPNArm, monkeypatch) -> None:
    one_iteration_nlp(monkeypatch)
    P = bent_inputs()
    ctrl = started(arm, P, SolverConfig(ik="nlp:ipopt"))
    q_n = arm.full_q(arm.q_arm_from_inputs(P), 0.2)
    T_goal = arm.fk(arm.full_q(arm.q_arm_from_inputs(bent_inputs(-0.5e5, 2.0e5)), -0.4))
    res = ctrl.global_ik(q_n, T_goal)
    assert not res.converged
    assert res.status == "nlp:Maximum_Iterations_Exceeded", res.status
    assert res.iterations == 1 and np.all(np.isfinite(res.q))
    ctrl.set_goal(T_goal)
    cmd = ctrl.step(measurement_of(arm, P))
    assert "ik_nlp:Maximum_Iterations_Exceeded" in cmd.status.flags().split(";")
    assert_command_in_range(arm, cmd)


def test_nlp_solver_failure_raises_with_the_best_iterate() -> None:
    x = ca.SX.sym("x", 2)
    rosenbrock = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    nlp = NLPSolver(x, rosenbrock, options={"ipopt.max_iter": 1})
    with pytest.raises(NoSolutionFound) as info:
        nlp.solve(np.array([-1.2, 1.0]))
    assert info.value.status == "Maximum_Iterations_Exceeded" and info.value.solver == "ipopt"
    assert info.value.result.iterations == 1 and not info.value.result.found
    sol = nlp.solve(np.array([-1.2, 1.0]), raise_on_fail=False)
    assert not sol.found and sol.status == "Maximum_Iterations_Exceeded"


# ----------------------------------------------------------------------------- plant statics
def test_equilibrium_capped_at_one_newton_step_raises(arm: HPNArm) -> None:
    p = with_overrides(load_plant_params(), newton_max_iterations=1)
    st = ArmStatics(p.hpn, p.arm, p.chambers, p.honeycomb)
    x_rest, k = st.rest_and_stiffness(arm.inputs_to_pressures(bent_inputs()))
    with pytest.raises(EquilibriumError, match="did not converge in 1 Newton steps"):
        st.solve(0.0, x_rest, k)
    # the same solve with the packaged cap converges: the cap, not the problem, made it fail
    full = load_plant_params()
    eq = ArmStatics(full.hpn, full.arm, full.chambers, full.honeycomb).solve(0.0, x_rest, k)
    assert 1 < eq.iterations <= full.arm.newton_max_iterations and eq.residual <= full.arm.residual_tol


def test_workspace_sampling_counts_failed_equilibria() -> None:
    s = sample_workspace(4, seed=0, modes=("uniform",), newton_max_iterations=1)
    assert s.failed == 4 and len(s.T_world_ee) == 0 and len(s.theta_rot) == 0


def test_workspace_with_every_equilibrium_failed_still_has_positions() -> None:
    s = sample_workspace(2, seed=0, modes=("uniform",), newton_max_iterations=1)
    assert s.positions.shape == (0, 3)
