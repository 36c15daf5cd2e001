"""The fast paths of the System A cycle against the general code they stand in for, bit for bit:
DAQP called directly (base allocation, whole-body QP) against :func:`qpsoft.solvers.solve_qp`, the
gate's one-test screening against its full checks, the 9-channel acceleration filter against three
3-channel ones, constant task rows against :class:`~qpsoft.control.tasks.LeastSquaresTask`."""

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.aerial import AerialController, base_reference_for_ee
from qpsoft.control.aerial.daqp_direct import CycleDaqpForm, DaqpForm, DirectBaseAllocation
from qpsoft.control.aerial.filters import AccelerationEstimator, LowPass
from qpsoft.control.aerial.gate import parse_measurement
from qpsoft.control.aerial.wb_limits import ARM, FixedRowsTask, embed
from qpsoft.control.base_allocation import allocate_base_qp, base_limits, exact_problem
from qpsoft.control.tasks import LeastSquaresTask
from qpsoft.errors import InputError, NoSolutionFound
from qpsoft.experiments.common import P_B0, ee_start_point
from qpsoft.interface import AerialMeasurement
from qpsoft.lie import exp_so3
from qpsoft.robots.aerial_dynamics import pack_state
from qpsoft.robots.omav import Omav
from qpsoft.solvers import solve_qp
from qpsoft.solvers.qp import FEAS_TOL


@pytest.fixture(scope="module")
def omav() -> Omav:
    return Omav.from_yaml()


def _wrenches(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Hover-like wrenches and a few far beyond the thrust limits (the saturated case)."""
    out = [np.r_[rng.normal(0, 5, 3) + [0, 0, 53.0], rng.normal(0, 1, 3)] for _ in range(n)]
    return out + [np.array([0.0, 0.0, 2000.0, 0.0, 0.0, 0.0]), np.array([300.0, -200.0, 50.0, 40.0, 0.0, -30.0])]


def test_direct_daqp_form_returns_the_qp_layer_solution(omav: Omav) -> None:
    form = DaqpForm(exact_problem(omav, np.zeros(6), base_limits(omav, None, None)))
    for w in _wrenches(np.random.default_rng(3), 30):
        prob = exact_problem(omav, w, base_limits(omav, None, None))
        form.set_b(w)
        x = form.solve()
        try:
            ref = solve_qp(prob, "daqp").x
        except NoSolutionFound:
            assert x is None
            continue
        np.testing.assert_array_equal(x, ref)


def _daqp_form_verdict(form: DaqpForm, x: np.ndarray) -> bool:
    """DaqpForm.solve's judgement of an answer x (finite, violation within the tolerance)."""
    return bool(np.isfinite(x).all()) and not form.violation(x) > FEAS_TOL * max(1.0, float(np.abs(x).max()))


def test_cycle_form_judges_answers_as_the_daqp_form(omav: Omav) -> None:
    rng = np.random.default_rng(13)
    ctl = AerialController.from_yaml(scheme="whole_body", compensation="measured")
    z = np.zeros(3)
    ref = base_reference_for_ee(ctl.mount, ctl.params.nominal_point, ee_start_point(ctl, P_B0, np.eye(3)), z, z,
                                np.eye(3), z, z)
    wb_prob = ctl.whole_body.problem(P_B0, np.eye(3), z, z, ctl.q_nominal, z, ref, np.zeros(6), False, None, z)[0]
    base_prob = exact_problem(omav, np.r_[0.0, 0.0, 53.0, 0.0, 0.0, 0.0], base_limits(omav, None, None))
    verdicts = set()
    for prob in (base_prob, wb_prob):  # equality and inequality rows; and variable bounds
        form = CycleDaqpForm(prob)
        x0 = form.solve()
        assert x0 is not None and x0.tobytes() == DaqpForm(prob).solve().tobytes()
        for k in range(400):
            scale = 10.0 ** rng.uniform(-9, -3) if k % 2 else 0.0
            x = x0 + scale * rng.normal(size=x0.size)  # about the tolerance, both sides of it
            if k % 50 == 7:
                x[rng.integers(x.size)] = (np.nan, np.inf, -np.inf, 1e308)[k // 50 % 4]
            with np.errstate(over="ignore", invalid="ignore"):  # the 1e308 entry overflows the products
                verdict = form.accepts(x)
                assert verdict == _daqp_form_verdict(form, x)
            verdicts.add(verdict)
        for row in (0, form.m_G, form.m_G + form.m_A - 1):  # a NaN residual in each part of the rows
            saved, form._bu[form._nb + row] = form._bu[form._nb + row], np.nan
            for x in (x0, x0 + 1e-3):
                assert form.accepts(x) == _daqp_form_verdict(form, x)
            form._bu[form._nb + row] = saved
    assert verdicts == {True, False}


def test_dot_has_the_bits_of_matmul_on_the_cycle_shapes() -> None:
    """The cycle forms its small products with numpy.dot, the BLAS call of ``@`` without the ufunc
    dispatch: the same numbers on each operand layout it uses (views, transposes, column slices)."""
    rng = np.random.default_rng(14)
    for _ in range(300):
        R, M, W = rng.normal(size=(3, 3)), rng.normal(size=(6, 9)) * 1e3, rng.normal(size=(3, 24))
        v, x = rng.normal(size=3), rng.normal(size=24)
        for a, b in ((R.T, R), (R, M[:3, :3]), (R.T, v), (R, v), (v, v), (M[:, 0:3], R.T), (-R, R.T),
                     (M.T, M[:, 0]), (W.T, W), (-W.T, v), (M[:, 0:3], v), (rng.normal(size=(30, 24)), x)):
            assert np.dot(a, b).tobytes() == (a @ b).tobytes()


def test_direct_base_allocation_equals_allocate_base_qp(omav: Omav) -> None:
    direct = DirectBaseAllocation(omav)
    statuses = set()
    for w in _wrenches(np.random.default_rng(4), 30):
        a, b = direct(w), allocate_base_qp(omav, w)
        statuses.add(a.status)
        assert (a.status, a.method) == (b.status, b.method)
        for name in ("forces", "tilt", "rotor_speed", "wrench"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert a.residual == b.residual
    assert statuses == {"exact", "saturated"}  # both branches were taken
    with pytest.raises(InputError, match="NaN or inf"):
        direct(np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0]))


def test_whole_body_direct_solve_equals_solve_qp() -> None:
    ctl = AerialController.from_yaml(scheme="whole_body", compensation="measured")
    wb, rng, z = ctl.whole_body, np.random.default_rng(5), np.zeros(3)
    p_E = ee_start_point(ctl, P_B0, np.eye(3))
    for k in range(20):
        ref = base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p_E + rng.normal(0, 0.05, 3),
                                    rng.normal(0, 0.3, 3), rng.normal(0, 1, 3), np.eye(3), z, z)
        R = exp_so3(rng.normal(0, 0.1, 3))
        q = ctl.q_nominal + rng.normal(0, 0.1, 3)
        prob, _, _ = wb.problem(P_B0 + rng.normal(0, 0.02, 3), R, rng.normal(0, 0.2, 3), rng.normal(0, 0.3, 3), q,
                                rng.normal(0, 0.5, 3), ref, rng.normal(0, 1, 6), k % 5 == 4, rng.normal(0, 2, 3),
                                rng.normal(0, 0.3, 3), workspace=k % 3 != 2)
        np.testing.assert_array_equal(wb.solve(prob), solve_qp(prob, "daqp").x)


def _measurement(rng: np.random.Generator, t=0.25) -> AerialMeasurement:
    return AerialMeasurement(t=t, p=rng.normal(size=3), R=exp_so3(rng.normal(0, 0.3, 3)), v=rng.normal(size=3),
                             gyro=rng.normal(size=3), accel=rng.normal(size=3), q=np.array([0.3, 0.4, 0.5]),
                             qd=rng.normal(size=3))


def test_gate_screening_in_one_test_equals_the_full_checks() -> None:
    m = _measurement(np.random.default_rng(6))
    fast = parse_measurement(m)
    full = parse_measurement(replace(m, t=np.array(m.t)))  # a 0-d array stamp takes the full checks
    assert fast[:2] == full[:2] == ("", "")
    for name in ("t", "p", "R", "v", "gyro", "accel", "q", "qd"):
        np.testing.assert_array_equal(getattr(fast[2], name), getattr(full[2], name))
    assert type(parse_measurement(replace(m, t=np.float64(m.t)))[2].t) is float
    for field, bad, reason in (("gyro", np.array([0.0, np.inf, 0.0]), "non_finite"),
                               ("R", np.full((3, 3), np.nan), "non_finite"), ("q", np.zeros(2), "wrong_shape"),
                               ("t", float("nan"), "time_not_finite"), ("p", np.array([1, 2, 3]), "")):
        assert parse_measurement(replace(m, **{field: bad}))[0] == reason
    big = replace(m, p=np.array([1e308, 1e308, 0.0]))  # finite numbers whose sum overflows
    assert parse_measurement(big)[0] == ""


def test_one_nine_channel_filter_equals_three_filters() -> None:
    rng = np.random.default_rng(7)
    est, dt = AccelerationEstimator(20.0, 200.0), 1.0 / 200.0
    f_s, f_dw, f_qdd = (LowPass(20.0, 200.0, 3) for _ in range(3))
    m = _measurement(rng, 0.0)
    est.reset(m)
    f_s.reset(m.accel)
    prev = (m.gyro, m.qd)
    for k in range(1, 40):
        m = _measurement(rng, k * dt)
        e = est.update(m)
        np.testing.assert_array_equal(e.specific_force, f_s(m.accel))
        np.testing.assert_array_equal(e.domega, f_dw((m.gyro - prev[0]) / dt))
        np.testing.assert_array_equal(e.qdd, f_qdd((m.qd - prev[1]) / dt))
        prev = (m.gyro, m.qd)


def test_constant_rows_task_has_the_least_squares_objective() -> None:
    rng = np.random.default_rng(8)
    M, w, b = embed(rng.normal(size=(3, 3)), ARM), rng.uniform(0.5, 2.0, 3), rng.normal(size=3)
    H, c = FixedRowsTask.of(M, w).at(b).objective(M.shape[1])
    H_ref, c_ref = LeastSquaresTask(M, b, w).objective(M.shape[1])
    np.testing.assert_array_equal(H, H_ref)
    np.testing.assert_array_equal(c, c_ref)


def test_pack_state_names_the_bad_part() -> None:
    z = np.zeros(3)
    with pytest.raises(InputError, match="qd contains NaN"):
        pack_state(z, z, z, z, np.array([0.0, np.nan, 0.0]), z)
    with pytest.raises(InputError, match="omega must have shape"):
        pack_state(z, np.zeros(2), z, z, z, z)
