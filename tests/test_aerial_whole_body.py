"""The whole-body QP of System A: limits, sharing of the EE task, the locked-arm limit, closed loop."""

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.aerial import AerialController, AerialReference, base_reference_for_ee
from qpsoft.control.aerial.wb_limits import ARM, BASE, FORCES
from qpsoft.control.base_allocation import allocate_base_qp
from qpsoft.errors import InputError
from qpsoft.experiments.aerial_sim import simulate
from qpsoft.experiments.common import P_B0, ee_start_point
from qpsoft.experiments.trajectories import CubeTrajectory
from qpsoft.lie import exp_so3
from qpsoft.sim.aerial_plant import AerialPlant
from qpsoft.solvers import solve_qp


@pytest.fixture(scope="module")
def ctl() -> AerialController:
    return AerialController.from_yaml(scheme="whole_body", compensation="measured")


def _hover_ref(ctl: AerialController, offset=(0.0, 0.0, 0.0)) -> AerialReference:
    p_E = ee_start_point(ctl, P_B0, np.eye(3)) + np.asarray(offset)
    z = np.zeros(3)
    return base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p_E, z, z, np.eye(3), z, z)


def _solve(ctl, ref, p=P_B0, R=np.eye(3), v=np.zeros(3), w=np.zeros(3), q=None, qd=np.zeros(3),
           qdd_star=np.zeros(6), locked=False, wb=None):
    wb = wb or ctl.whole_body
    q = ctl.q_nominal if q is None else q
    prob, d0, D = wb.problem(p, R, v, w, q, qd, ref, qdd_star, locked, np.zeros(3), np.zeros(3))
    return prob, solve_qp(prob, "daqp").x, d0, D


def test_scheme_option_and_bad_solver(ctl: AerialController) -> None:
    assert ctl.params.scheme == "whole_body" and ctl.whole_body is not None
    assert AerialController.from_yaml().whole_body is None
    with pytest.raises(InputError, match="scheme"):
        AerialController.from_yaml(scheme="telepathy")


def test_every_limit_holds_on_random_states(ctl: AerialController) -> None:
    rng = np.random.default_rng(0)
    wb = ctl.whole_body
    omav = ctl.omav
    for _ in range(20):
        q = ctl.q_nominal + rng.normal(0, 0.1, 3)
        wb.reset(q)
        wb.qd_cmd = rng.normal(0, 2.0, 3)
        R = exp_so3(rng.normal(0, 0.3, 3))
        ref = _hover_ref(ctl, rng.normal(0, 0.05, 3))
        prob, z, d0, D = _solve(ctl, ref, R=R, v=rng.normal(0, 0.5, 3), w=rng.normal(0, 0.5, 3), q=q,
                                qd=rng.normal(0, 1.0, 3), qdd_star=rng.normal(0, 3.0, 6))
        assert prob.violation(z) < 1e-6
        f = z[FORCES].reshape(6, 2)
        assert np.all(np.hypot(f[:, 0], f[:, 1]) <= omav.params.unit_thrust_max * (1 + 1e-6))
        qdd = z[ARM]
        assert np.all(np.abs(qdd) <= wb.params.servo_accel_max + 1e-6)
        assert np.all(np.abs(wb.qd_cmd + qdd * wb.dt) <= wb.speed_max + 1e-6)
    wb.reset(ctl.q_nominal)


def test_dynamics_equality_is_the_base_inverse_dynamics(ctl: AerialController) -> None:
    wb = ctl.whole_body
    wb.reset(ctl.q_nominal)
    R, w = exp_so3([0.1, -0.2, 0.05]), np.array([0.2, -0.1, 0.3])
    prob, z, d0, D = _solve(ctl, _hover_ref(ctl, (0.02, 0, 0)), R=R, w=w, qdd_star=np.r_[0.5, 0, 0, 0, 0, 0])
    a, dw, qdd = z[0:3], z[3:6], z[ARM]
    u_B = ctl.base.inverse_dynamics(R, w, a, dw, 9.81)
    s = R.T @ (a + [0, 0, 9.81])
    delta = ctl.arm.wrench(s, w, dw, ctl.q_nominal, np.zeros(3), qdd)[0]
    np.testing.assert_allclose(ctl.omav.A @ z[FORCES], u_B - delta, atol=1e-6)


def test_the_ee_error_is_shared_between_base_and_arm(ctl: AerialController) -> None:
    wb = ctl.whole_body
    wb.reset(ctl.q_nominal)
    ref = _hover_ref(ctl)
    ref = replace(ref, p_E=ref.p_E + [0.01, 0.0, 0.0])  # the EE 1 cm short in x; the base on its reference
    prob, z, _, _ = _solve(ctl, ref)
    a_base = z[0:3]
    J = ctl.mount.R_D @ ctl.delta.jacobian(ctl.q_nominal)
    a_arm = J @ z[ARM]
    assert a_base[0] > 0.1 and a_arm[0] > 0.1  # both move the EE toward its target
    total = a_base[0] + a_arm[0]
    assert total == pytest.approx(wb.params.ee_kp[0] * 0.01, rel=0.3)
    # the arm, the lighter and less penalised, takes the larger share
    assert a_arm[0] > a_base[0]


def test_locked_arm_equals_the_base_only_allocation(ctl: AerialController) -> None:
    """Arm locked and no EE task: the QP is the decoupled base controller, Eq. (10) then the allocation."""
    wb = ctl.whole_body
    wb_params = wb.params
    wb.params = replace(wb_params, weight_ee=0.0)
    try:
        wb.reset(ctl.q_nominal)
        R, w = exp_so3([0.05, 0.1, 0.0]), np.array([0.1, 0.0, -0.2])
        qdd_star = np.array([0.3, -0.2, 0.5, 1.0, -0.5, 0.2])
        prob, z, d0, D = _solve(ctl, _hover_ref(ctl, (0.03, 0.0, 0.0)), R=R, w=w, qdd_star=qdd_star, locked=True)
        np.testing.assert_allclose(z[ARM], 0.0, atol=1e-9)
        np.testing.assert_allclose(z[BASE], qdd_star, atol=1e-3)
        s = R.T @ (qdd_star[:3] + [0, 0, 9.81])
        delta = ctl.arm.wrench(s, w, qdd_star[3:], ctl.q_nominal, np.zeros(3), np.zeros(3))[0]
        u_B = ctl.base.inverse_dynamics(R, w, qdd_star[:3], qdd_star[3:], 9.81) - delta
        alloc = allocate_base_qp(ctl.omav, u_B)
        np.testing.assert_allclose(ctl.omav.A @ z[FORCES], u_B, rtol=2e-4, atol=1e-3)  # ε‖f‖² trades ~1e-5
        np.testing.assert_allclose(z[FORCES], alloc.forces.ravel(), atol=1e-2)
    finally:
        wb.params = wb_params


def test_workspace_box_stops_the_arm(ctl: AerialController) -> None:
    """Far outside the reachable box, the arm's planned point stays inside it (braking horizon)."""
    wb = ctl.whole_body
    wb.reset(ctl.q_nominal)
    ref = _hover_ref(ctl)
    ref = replace(ref, p_E=ref.p_E + [0.5, 0.0, 0.0])
    prob, z, _, _ = _solve(ctl, ref)
    T = wb.params.horizon
    p_next = ctl.delta.fk(ctl.q_nominal) + ctl.delta.jacobian(ctl.q_nominal) @ (0.5 * T ** 2 * z[ARM])
    centre = ctl.delta.fk(ctl.q_nominal)
    assert np.all(np.abs(p_next - centre) <= wb.params.workspace_half_width + 1e-6)


@pytest.mark.parametrize("scheme", ["decoupled", "whole_body"])
def test_closed_loop_on_the_imperfect_vehicle_is_stable(scheme: str) -> None:
    plant = AerialPlant.from_yaml()
    assert len(plant.imperfections.active()) == 6
    c = AerialController.from_yaml(arm_mode="position", compensation="none", scheme=scheme)
    cube = CubeTrajectory(ee_start_point(c, P_B0, np.eye(3)), 0.1, 1.0, 1.0, 2)
    z = np.zeros(3)

    def reference(t: float) -> AerialReference:
        p, v, a = cube(t)
        return base_reference_for_ee(c.mount, c.params.nominal_point, p, v, a, np.eye(3), z, z)

    r = simulate(plant, c, reference, cube.end + 0.5, np.random.default_rng(0))
    assert not r.unstable
    w = r.window(*cube.route_window)
    assert np.sqrt(np.mean(r.ee_error[w] ** 2)) < 0.02
    assert r.base_error.max() < 0.05


def test_warm_started_osqp_matches_daqp(ctl: AerialController) -> None:
    """The persistent OSQP workspace, warm-started cycle to cycle, finds DAQP's solution."""
    c = AerialController.from_yaml(scheme="whole_body", compensation="measured", allocation="qp:osqp")
    assert c.whole_body.solver == "osqp"
    for offset in ((0.01, 0.0, 0.0), (0.012, -0.003, 0.002)):
        ref = _hover_ref(c, offset)
        prob, z_daqp, _, _ = _solve(c, ref)
        z_osqp = c.whole_body.solve(prob)
        np.testing.assert_allclose(z_osqp, z_daqp, atol=1e-4)
    assert c.whole_body._warm is not None and c.whole_body._warm.solves == 2
