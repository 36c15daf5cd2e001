"""The plain-float kernels of the System A cycle against the array code they replace, bit for bit:
the strict IK's workspace test, the gate's attitude check and angle, the PID, the acceleration filter,
the pose errors, Eq. (10), and the whole-body QP written term by term into its DAQP form."""

import numpy as np
import pytest

from qpsoft.control.aerial import AerialController, base_reference_for_ee
from qpsoft.control.aerial.base_control import (
    BasePID,
    pose_errors,
    pose_errors_and_relative_attitude,
    virtual_acceleration,
)
from qpsoft.control.aerial.filters import AccelerationEstimator, LowPass
from qpsoft.control.aerial.gate import rotation_angle, rotation_problem
from qpsoft.control.aerial.reference import AerialReference, cross3
from qpsoft.control.aerial.status import AerialStepStatus
from qpsoft.control.stages.gate import rigid_transform_problem
from qpsoft.errors import SingularConfigurationError, UnreachableError
from qpsoft.experiments.common import P_B0, ee_start_point
from qpsoft.interface import AerialMeasurement
from qpsoft.lie import exp_so3, log_so3, vee
from qpsoft.robots.aerial_dynamics import pack_state
from qpsoft.robots.delta import Delta
from qpsoft.solvers.daqp_form import DaqpForm


@pytest.fixture(scope="module")
def ctl() -> AerialController:
    return AerialController.from_yaml(scheme="whole_body", compensation="measured")


def test_strict_ik_workspace_test_equals_the_margins() -> None:
    delta, rng = Delta.from_yaml(), np.random.default_rng(11)
    verdicts = set()
    for _ in range(3000):
        q = tuple(rng.uniform(delta.q_min - 0.05, delta.q_max + 0.05, 3).tolist())
        try:
            inside = delta.margins(q).minimum() >= 0.0
        except (UnreachableError, SingularConfigurationError) as exc:  # the FK fails: the fast test raises the same
            with pytest.raises(type(exc)):
                delta._within_limits(q)
            continue
        assert delta._within_limits(q) == inside
        verdicts.add(inside)
    assert verdicts == {True, False}


def test_gate_attitude_check_and_angle() -> None:
    rng = np.random.default_rng(12)
    for k in range(500):
        R = exp_so3(rng.normal(0, 1.0, 3)) + (rng.normal(0, 0.03, (3, 3)) if k % 2 else 0.0)
        if k % 7 == 0:
            R = R @ np.diag([1.0, 1.0, -1.0])
        T = np.eye(4)
        T[:3, :3] = R
        assert rotation_problem(R, 0.05) == rigid_transform_problem(T, 0.05)
    for _ in range(200):
        Ra, Rb = exp_so3(rng.normal(0, 1, 3)), exp_so3(rng.normal(0, 1, 3))
        assert rotation_angle(Ra, Rb) == pytest.approx(np.linalg.norm(log_so3(Ra.T @ Rb)), abs=1e-12)


def test_float_pid_and_filter_equal_their_array_recursions(ctl: AerialController) -> None:
    rng, pid = np.random.default_rng(13), BasePID(ctl.params)
    integral = np.zeros(6)
    for _ in range(300):
        e, de = rng.normal(0, 0.5, 6), rng.normal(0, 1, 6)
        out = pid(e, de, AerialStepStatus(t=0.0))
        integral = np.clip(integral + e * pid.dt, -pid.bound, pid.bound)
        np.testing.assert_array_equal(pid.integral, integral)
        np.testing.assert_array_equal(out, pid.kd * de + pid.kp * e + pid.ki * integral)
    f = LowPass(20.0, 200.0, 9)
    x1 = x2 = y1 = y2 = np.zeros(9)
    b, a = f.b, f.a
    for _ in range(100):
        x = rng.normal(size=9)
        y = b[0] * x + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2
        np.testing.assert_array_equal(f(x), y)
        x2, x1, y2, y1 = x1, x, y1, y


def test_float_base_control_equals_the_array_expressions(ctl: AerialController) -> None:
    rng, base = np.random.default_rng(14), ctl.base
    for _ in range(200):
        R, Rd = exp_so3(rng.normal(0, 0.5, 3)), exp_so3(rng.normal(0, 0.5, 3))
        p, v, w, dw, a = (rng.normal(size=3) for _ in range(5))
        ref = AerialReference(*(rng.normal(size=3) for _ in range(6)), Rd, rng.normal(size=3), rng.normal(size=3))
        e, de = pose_errors(p, R, v, w, ref)
        e_fast, de_fast, RtRd = pose_errors_and_relative_attitude(p, R, v, w, ref)
        np.testing.assert_array_equal(e_fast, e)
        np.testing.assert_array_equal(de_fast, de)
        np.testing.assert_array_equal(RtRd, R.T @ Rd)
        np.testing.assert_array_equal(e, np.concatenate([ref.p_B - p, 0.5 * vee(R.T @ Rd - Rd.T @ R)]))
        np.testing.assert_array_equal(de, np.concatenate([ref.v_B - v, R.T @ Rd @ ref.omega_B - w]))
        pid = rng.normal(size=6)
        np.testing.assert_array_equal(virtual_acceleration(ref, R, pid),
                                      np.concatenate([ref.a_B, R.T @ Rd @ ref.domega_B]) + pid)
        m, c, I = base.mass, base.com, base.inertia
        s = R.T @ (a + np.array([0.0, 0.0, 9.81]))
        f = m * (s + cross3(dw, c) + cross3(w, cross3(w, c)))
        tau = I @ dw + cross3(w, I @ w) + m * cross3(c, s)
        np.testing.assert_array_equal(base.inverse_dynamics(R, w, a, dw, 9.81), np.concatenate([f, tau]))


def _buffers(form: DaqpForm) -> list[np.ndarray]:
    out = [form.H, form.f, form.rows, form.h, form.b, form._bu, form._bl, form.sense]  # DAQP's packed arrays too
    return out + ([form.lb, form.ub] if form.has_box else [])


@pytest.mark.parametrize("compensate", [True, False])
def test_whole_body_forms_hold_the_stacked_problem(ctl: AerialController, compensate: bool) -> None:
    wb, rng, z = ctl.whole_body, np.random.default_rng(15), np.zeros(3)
    wb.compensate = compensate
    try:
        p_E = ee_start_point(ctl, P_B0, np.eye(3))
        for k in range(40):
            ref = base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p_E + rng.normal(0, 0.05, 3),
                                        rng.normal(0, 0.3, 3), rng.normal(0, 1, 3), np.eye(3), z, z)
            locked = k % 4 == 3
            sector = (rng.normal(0, 0.3, 6), 0.05) if k % 3 == 1 else None
            args = (P_B0 + rng.normal(0, 0.02, 3), exp_so3(rng.normal(0, 0.1, 3)), rng.normal(0, 0.2, 3),
                    rng.normal(0, 0.3, 3), ctl.q_nominal + rng.normal(0, 0.1, 3), rng.normal(0, 0.5, 3), ref)
            qdd_star, fv, a_int = rng.normal(0, 1, 6), rng.normal(0, 2, 3), rng.normal(0, 0.3, 3)
            wb.q_cmd, wb.qd_cmd = ctl.q_nominal + rng.normal(0, 0.05, 3), rng.normal(0, 0.2, 3)
            prob = wb.problem(*args, qdd_star, locked, fv, a_int, sector)[0]
            terms = wb._terms(*args, locked, fv, a_int, sector, True)
            x = wb._direct.solve(terms, qdd_star, lambda prob=prob: prob)
            form = wb._direct._forms[(locked, sector is not None)][0]
            for got, want in zip(_buffers(form), _buffers(DaqpForm(prob))):
                np.testing.assert_array_equal(got, want)
            want_x = DaqpForm(prob).solve()
            assert (x is None) == (want_x is None)
            if x is not None:
                assert x.tobytes() == want_x.tobytes()
        assert len(wb._direct._forms) == 4  # every layout was met, and later cycles wrote into it
    finally:
        wb.compensate = True
        wb.reset(ctl.q_nominal)


def test_float_sphere_intersection_equals_the_generic_kernel() -> None:
    from qpsoft.robots.delta_geometry import FLOAT_OPS, sphere_intersection, sphere_intersection_floats

    delta, rng = Delta.from_yaml(), np.random.default_rng(16)
    for _ in range(2000):
        q = rng.uniform(delta.q_min, delta.q_max, 3).tolist()
        elbows = tuple(delta._elbow(i, q[i]) for i in range(3))
        try:
            want = sphere_intersection(elbows, delta.l_D, FLOAT_OPS)
        except (ValueError, ZeroDivisionError) as exc:
            with pytest.raises(type(exc)):
                sphere_intersection_floats(elbows, delta.l_D)
            continue
        assert sphere_intersection_floats(elbows, delta.l_D) == want
    with pytest.raises(ZeroDivisionError):
        sphere_intersection_floats(((0.0, 0.0, 0.0),) * 3, 1.0)


def test_base_feedback_equals_pose_errors_pid_and_eq_11(ctl: AerialController) -> None:
    from qpsoft.control.aerial.base_control import base_feedback

    rng = np.random.default_rng(17)
    fast, slow = BasePID(ctl.params), BasePID(ctl.params)
    for _ in range(200):
        R, Rd = exp_so3(rng.normal(0, 0.3, 3)), exp_so3(rng.normal(0, 0.3, 3))
        p, v, w = (rng.normal(0, 0.2, 3) for _ in range(3))
        ref = AerialReference(*(rng.normal(0, 0.2, 3) for _ in range(6)), Rd, rng.normal(size=3), rng.normal(size=3))
        st_fast, st_slow = AerialStepStatus(t=0.0), AerialStepStatus(t=0.0)
        pid, qdd_star = base_feedback(fast, p, R, v, w, ref, st_fast)
        pid_ref = slow(*pose_errors(p, R, v, w, ref), st_slow)
        np.testing.assert_array_equal(pid, pid_ref)
        np.testing.assert_array_equal(qdd_star, virtual_acceleration(ref, R, pid_ref))
        np.testing.assert_array_equal(fast.integral, slow.integral)
        assert st_fast.messages == st_slow.messages


def test_servo_reference_integration_equals_the_clipped_arrays(ctl: AerialController) -> None:
    wb, rng = ctl.whole_body, np.random.default_rng(18)
    try:
        for _ in range(300):
            q, qd, qdd = ctl.q_nominal + rng.normal(0, 1.0, 3), rng.normal(0, 8.0, 3), rng.normal(0, 500.0, 3)
            wb.q_cmd, wb.qd_cmd = q.copy(), qd.copy()
            wb._integrate(qdd, False)
            qd_new = np.clip(qd + qdd * wb.dt, -wb.speed_max, wb.speed_max)
            q_new = q + 0.5 * (qd + qd_new) * wb.dt
            clipped = np.clip(q_new, wb.delta.q_min, wb.delta.q_max)
            qd_new[clipped != q_new] = 0.0
            np.testing.assert_array_equal(wb.q_cmd, clipped)
            np.testing.assert_array_equal(wb.qd_cmd, qd_new)
    finally:
        wb.reset(ctl.q_nominal)


def test_packed_estimate_is_the_motion_estimate_packed() -> None:
    """update_packed's (18,) array is the MotionEstimate of update packed as pack_state packs it, from
    two estimators fed the same frames (rejected frames in between included: periods > 1)."""
    rng = np.random.default_rng(15)
    a, b = AccelerationEstimator(20.0, 200.0), AccelerationEstimator(20.0, 200.0)
    for k in range(200):
        m = AerialMeasurement(t=0.005 * k, p=rng.normal(size=3), R=np.eye(3), v=rng.normal(size=3),
                              gyro=rng.normal(size=3), accel=rng.normal(size=3), q=rng.normal(size=3),
                              qd=rng.normal(size=3))
        periods = 1 + (k % 7 == 3)
        est, x = a.update(m, periods), b.update_packed(m, periods)
        ref = pack_state(est.specific_force, est.omega, est.domega, est.q, est.qd, est.qdd)
        assert x.tobytes() == ref.tobytes()
