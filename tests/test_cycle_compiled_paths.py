"""The compiled shortcuts of the System S cycle (PBKS step 1, the step-5 target's pose, chamber
pressures from equivalent inputs, the arm allocation QP's judgement) and the gate's plain-float
tests give the values and flags of the numpy paths they replace, bit for bit, and fail where those fail."""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control import compiled_allocation, compiled_pbks
from qpsoft.control.allocation import ArmAllocator
from qpsoft.control.params import load_control_params
from qpsoft.control.pbks import PBKS
from qpsoft.errors import InputError
from qpsoft.robots import hpn_actuation as actuation
from qpsoft.robots.hpn import HPNArm
from qpsoft.solvers.daqp_form import BIG
from qpsoft.solvers.qp import FEAS_TOL


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def _bent(arm: HPNArm, rng: np.random.Generator, scale: float = 0.3) -> np.ndarray:
    return arm.q0[1:] + rng.normal(0.0, scale, 20)


def test_phases_are_those_of_the_packed_kinematics(arm: HPNArm) -> None:
    f = compiled_pbks.phases_function(arm)
    rng = np.random.default_rng(11)
    for k in range(300):
        qa, qb = _bent(arm, rng), _bent(arm, rng)
        out = f(np.concatenate([qa, qb]))
        ea, eb = arm.evaluate(arm.full_q(qa)), arm.evaluate(arm.full_q(qb))
        assert np.array_equal(out[compiled_pbks.PH_N], [ea.phase, ea.T_arm[0, 3], ea.T_arm[1, 3]]), k
        assert np.array_equal(out[compiled_pbks.PH_G], [eb.phase, eb.T_arm[0, 3], eb.T_arm[1, 3]]), k
        assert np.array_equal(out[compiled_pbks.PH_T].reshape(4, 4, order="F"), eb.T_arm), k


@pytest.mark.filterwarnings("ignore:overflow encountered in matmul:RuntimeWarning")  # the huge input's x·x test
def test_pbks_step_one_rejects_non_finite_and_misshapen_configurations(arm: HPNArm) -> None:
    pbks = PBKS(arm, load_control_params().pbks)
    q = arm.q0[1:].copy()
    for bad in (np.nan, np.inf, 1e200):
        q_bad = q.copy()
        q_bad[3] = bad
        with pytest.raises(InputError, match="NaN or inf"):
            pbks.step(q_bad, 0.0, q, 0.0)
        with pytest.raises(InputError, match="NaN or inf"):
            pbks.step(q, 0.0, q_bad, 0.0)
    with pytest.raises(InputError, match="shape"):
        pbks.step(q[:19], 0.0, q, 0.0)


def test_step_five_target_pose_is_fk_of_the_corrected_target(arm: HPNArm) -> None:
    """Whenever the compiled target crosses φ_d, its pose output is fk_arm of its q_d, bit for bit;
    otherwise the target is q_g with q_g's pose."""
    pbks = PBKS(arm, load_control_params().pbks)
    rng = np.random.default_rng(12)
    crossed = 0
    for k in range(60):
        q_n, q_g = _bent(arm, rng, 0.2), _bent(arm, rng, 0.2)
        phi_n, phi_g = arm.phase(q_n), arm.phase(q_g)
        phi_d = phi_n + rng.uniform(0.1, 0.9) * lie.wrap_angle(phi_g - phi_n)
        T_goal = arm.fk_arm(q_g)
        q_d, status, T_d = pbks._realtime_compiled_pose(q_n, q_g, T_goal, phi_n, phi_d, float(np.sign(phi_d - phi_n)))
        assert T_d is not None, k
        if status == "realtime:crossed":
            crossed += 1
            assert np.array_equal(T_d, arm.fk_arm(q_d)), k
        else:
            assert np.array_equal(q_d, q_g) and T_d is T_goal, k
    assert crossed > 30


def test_pbks_result_carries_the_pose_of_its_target(arm: HPNArm) -> None:
    pbks = PBKS(arm, load_control_params().pbks)
    rng = np.random.default_rng(13)
    q_n = _bent(arm, rng, 0.2)
    pbks.reset(q_n, 0.0)
    for k in range(20):
        q_g = _bent(arm, rng, 0.2)
        res = pbks.step(q_g, 0.3, q_n, 0.01 * k)
        assert res.T_d_arm is not None and np.array_equal(res.T_d_arm, arm.fk_arm(res.q_d_arm)), (k, res.status)


def _pressure_cases(arm: HPNArm, n: int) -> list[np.ndarray]:
    lo, hi = arm.params.p_min, arm.params.p_max
    rng = np.random.default_rng(14)
    out = []
    for k in range(n):
        if k % 2:  # from chamber pressures in range: inside the polytope
            out.append(arm.pressures_to_inputs(rng.uniform(lo, hi, 16)))
            continue
        P = rng.uniform(-1.0, 1.0, 12) * (hi - lo) * (0.3, 1.0, 2.0)[k % 3]
        P[2::3] = rng.uniform(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo), 4)
        out.append(P)
    return out


def test_compiled_pressures_are_the_numpy_pressures(arm: HPNArm) -> None:
    lo, hi = arm.params.p_min, arm.params.p_max
    inside = 0
    for k, P in enumerate(_pressure_cases(arm, 3000)):
        assert np.array_equal(arm.inputs_to_pressures(P, strict=False),
                              actuation.inputs_to_pressures(P, lo, hi, strict=False)), k
        try:
            ref = actuation.inputs_to_pressures(P, lo, hi)
        except InputError as exc:
            with pytest.raises(InputError) as got:
                arm.inputs_to_pressures(P)
            assert str(got.value) == str(exc), k
            continue
        inside += 1
        assert np.array_equal(arm.inputs_to_pressures(P), ref), k
    assert inside > 1500


def test_compiled_pressures_reject_non_finite_inputs_and_take_lists(arm: HPNArm) -> None:
    for bad in (np.nan, np.inf, -np.inf):
        P = np.zeros(12)
        P[4] = bad
        for strict in (True, False):
            with pytest.raises(InputError, match="NaN or inf"):
                arm.inputs_to_pressures(P, strict=strict)
    P = _pressure_cases(arm, 1)[0] * 0.1
    assert np.array_equal(arm.inputs_to_pressures(list(P), strict=False), arm.inputs_to_pressures(P, strict=False))
    with pytest.raises(InputError, match="12 entries"):
        arm.inputs_to_pressures(np.zeros(11))


def test_finite_floats_pass_as_scalar_and_wrap_as_numpy_mod() -> None:
    rng = np.random.default_rng(15)
    for a in np.concatenate([rng.normal(0.0, 20.0, 2000), [0.0, -0.0, np.pi, -np.pi, 3 * np.pi]]).tolist():
        assert lie.as_scalar(a, "a") == a
        ref = float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))
        assert lie.wrap_angle(a) == ref and np.signbit(lie.wrap_angle(a)) == np.signbit(ref)
    for bad in (np.nan, np.inf, -np.inf, True):
        with pytest.raises(InputError):
            lie.as_scalar(bad, "a")


def _judged_reference(alloc: ArmAllocator, P: np.ndarray, task) -> object:
    """The allocation QP judged by ``DaqpForm.solve`` (the form before the shortcut)."""
    form, bound, eye = alloc._daqp_form()
    WM, wt = task.weighted_matrix(), task.weighted_target()
    H_task = WM.T @ WM
    form.H[:] = H_task + alloc.reg * max(float(H_task.trace()) / H_task.shape[0], 1e-12) * eye
    form.f[:] = -WM.T @ wt + 0.0
    h = np.maximum(alloc.h - alloc.G @ P, 0.0)
    np.minimum(h, BIG, out=form.h)
    x = form.solve()
    if x is None:
        return None
    active = bool((np.abs(x) > bound - 1e-7).any()) or bool((form.G @ x >= h - 1e-6 * np.maximum(1.0, np.abs(h))).any())
    return P + x * alloc.column_scale, active


def test_allocation_qp_judgement_is_daqp_forms(arm: HPNArm) -> None:
    alloc = ArmAllocator(arm, 0.02, "qp:daqp")
    rng = np.random.default_rng(16)
    clipped = 0
    for k in range(200):
        P = arm.pressures_to_inputs(rng.uniform(arm.params.p_min, arm.params.p_max, 16))
        J = arm.jacobian(np.concatenate([[0.0], _bent(arm, rng, 0.2)]))[:, 1:]
        dq = rng.normal(0.0, 10.0 ** rng.uniform(-4, -1), 20)
        task = alloc._actuated_task(J, dq)
        ref = _judged_reference(alloc, P, task)
        res = alloc._daqp(P, task)
        assert res is not None and ref is not None, k
        assert np.array_equal(res.P, ref[0]) and res.clipped == ref[1], k
        clipped += res.clipped
    assert 0 < clipped < 200


def test_allocation_qp_on_a_non_finite_task_fails_to_the_pinv_fallback(arm: HPNArm) -> None:
    alloc = ArmAllocator(arm, 0.02, "qp:daqp")
    P = np.zeros(12)
    J = arm.jacobian(arm.q0)[:, 1:].copy()
    J[2, 5] = np.nan
    task = alloc._actuated_task(J, np.full(20, 1e-3))
    assert alloc._daqp(P, task) is None
    assert _judged_reference(alloc, P, task) is None


def _numpy_judgement(x: np.ndarray, G: np.ndarray, h: np.ndarray, bound: np.ndarray, P: np.ndarray,
                     S: np.ndarray) -> tuple[bool, bool, np.ndarray]:
    """DaqpForm.solve's judgement and the allocation's activity tests, as numpy forms them."""
    if not np.isfinite(x).all():
        return False, False, P
    Gx, hc = G @ x, np.minimum(h, BIG)
    viol = max(0.0, float((Gx - hc).max()), float((-bound - x).max()), float((x - bound).max()))
    ok = not viol > FEAS_TOL * max(1.0, float(np.abs(x).max()))
    active = bool((np.abs(x) > bound - 1e-7).any()) or bool((Gx >= h - 1e-6 * np.maximum(1.0, np.abs(h))).any())
    return ok, active, P + x * S


def test_allocation_judge_is_the_numpy_judgement_with_its_failures() -> None:
    n, m = 12, 48
    rng = np.random.default_rng(17)
    G = rng.normal(size=(m, n))
    bound, S = np.ones(n), np.full(n, 2500.0)
    judge = compiled_allocation.judge_function(n, m, bound, S)
    L = compiled_allocation.layout(n, m)
    seen = {"ok": 0, "failed": 0, "active": 0}
    for k in range(400):
        x = rng.uniform(-1.0, 1.0, n) * (0.5, 1.0, 1.0 + 1e-9, 1.5)[k % 4]
        if k % 17 == 0:
            x[k % n] = (np.nan, np.inf, -np.inf)[k % 3]
        h = np.abs(rng.normal(0.0, 3.0, m)) * (k % 5 > 0)  # mostly violated
        if k % 3:  # feasible rows, one of them active when k is even
            Gx = G @ np.nan_to_num(x, posinf=0.0, neginf=0.0)
            h = np.abs(Gx) + rng.uniform(0.0, 1.0, m)
            if k % 2 == 0:  # a row active at x
                j = int(np.argmax(Gx))
                h[j] = max(Gx[j], 0.0)
        if k % 4 == 2:
            x[1] = 1.0 + 1e-9  # at the bound, inside the tolerance
        P = rng.normal(0.0, 1e5, n)
        judge.input[L["x"]], judge.input[L["h"]], judge.input[L["P"]] = x, h, P
        judge.input[L["Gx"]] = G @ x
        out = judge.evaluate()
        ok, active, P_new = _numpy_judgement(x, G, h, bound, P, S)
        assert (out[0] == 1.0) == ok, k
        if ok:
            assert (out[1] == 1.0) == active and np.array_equal(out[2:], P_new), k
        seen["ok" if ok else "failed"] += 1
        seen["active"] += ok and active
    assert min(seen.values()) > 20, seen


def test_rotation_part_and_rigid_test_keep_their_bits(arm: HPNArm) -> None:
    rng = np.random.default_rng(18)
    for k in range(300):
        A = arm.fk(arm.q0 + rng.normal(0.0, 0.3, 21))
        B = arm.fk(arm.q0 + rng.normal(0.0, 0.3, 21))
        assert np.array_equal(lie.rotation_error_unchecked(A, B), lie.pose_error_unchecked(A, B)[3:]), k
    from qpsoft.control.stages.gate import rigid_transform_problem
    T = arm.fk(arm.q0)
    assert rigid_transform_problem(T, 1e-6) == ""
    for k, (r, c, d) in enumerate([(3, 0, 1e-3), (3, 3, -1e-3), (3, 2, 1e-9), (0, 0, 1e-2), (1, 2, -0.5)]):
        Tp = T.copy()
        Tp[r, c] += d
        ref = "bad_last_row" if np.abs(Tp[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-6 else None
        got = rigid_transform_problem(Tp, 1e-6)
        assert got == ref if ref else got != "bad_last_row", (k, got)
    R = T[:3, :3].copy()
    R[:, 0] *= -1.0
    Tr = T.copy()
    Tr[:3, :3] = R
    assert rigid_transform_problem(Tr, 1e-6) == "reflection"


def _numpy_log_so3(R: np.ndarray) -> np.ndarray:
    """Log(R) with the rotation's entries read as numpy scalars and np.trace (the form before the
    plain-float reading), for the branch away from π."""
    a = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (np.trace(R) - 1.0)
    s2 = float(a @ a)
    if s2 < 1e-8:
        return a * (1.0 + s2 / 6.0 + 3.0 * s2 * s2 / 40.0)
    s = np.sqrt(s2)
    return a * (np.arctan2(s, c) / s)


def test_log_so3_reads_the_rotation_as_floats_with_the_same_bits() -> None:
    rng = np.random.default_rng(19)
    for k in range(3000):
        w = rng.normal(size=3) * 10.0 ** rng.uniform(-9.0, 0.4)
        R = lie.exp_so3(w) @ lie.exp_so3(rng.normal(size=3) * 1e-3)
        if 0.5 * (np.trace(R) - 1.0) >= -0.99:  # the near-π branch reads R as an array, as before
            assert np.array_equal(lie.log_so3(R), _numpy_log_so3(R)), k


def test_actuation_limits_share_read_only_bounds_and_the_ik_reads_them_once(arm: HPNArm) -> None:
    from qpsoft.control.compiled_bounded import CompiledBoundedSteps
    rng = np.random.default_rng(20)
    a = arm.actuation_limits(arm.q0, np.zeros(12))
    b = arm.actuation_limits(arm.q0 + rng.normal(0.0, 0.05, 21), np.full(12, 1e3))
    assert a.lb is b.lb and a.ub is b.ub
    with pytest.raises(ValueError):
        a.lb[0] = 0.0
    steps, fresh = CompiledBoundedSteps(arm, a.h.size, 0.5), CompiledBoundedSteps(arm, a.h.size, 0.5)
    T = arm.fk(arm.q0)
    settings = (0.5, 1e-3, 1e-2)
    steps.set_problem(T, arm.torsion_mask, settings, 0.1, 1e-6, a)
    steps.set_problem(T, arm.torsion_mask, settings, 0.1, 1e-6, b)  # bounds reused, h new
    fresh.set_problem(T, arm.torsion_mask, settings, 0.1, 1e-6, b)
    assert np.array_equal(steps.z, fresh.z)
    model = arm.configuration_limits()
    on_model = CompiledBoundedSteps(arm, model.h.size, 0.5)
    on_model.set_problem(T, arm.torsion_mask, settings, 0.1, 1e-6, model)
    model.lb[5] -= 0.01  # writable bounds are read on every call
    on_model.set_problem(T, arm.torsion_mask, settings, 0.1, 1e-6, model)
    assert on_model._lb[5] == model.lb[5]


def test_the_arm_step_jacobian_at_q_n_is_the_bounded_solves_and_fk_jacobians(arm: HPNArm) -> None:
    from qpsoft.control.iterative import JacobianSource, StepProblem, parse_method, solve_small_steps
    from qpsoft.control.params import IterativeSettings
    jac = JacobianSource(arm, "analytic")
    rng = np.random.default_rng(21)
    settings = IterativeSettings(0.5, 1e-3, 1e-2, 10, 1e-6)
    hits = 0
    for k in range(20):
        q_n = arm.q0 + rng.normal(0.0, 0.2, 21)
        limits = arm.actuation_limits(q_n, np.zeros(12))
        problem = StepProblem(arm.torsion_mask, parse_method("qp:daqp"), limits, 0.1, 1e-6)
        solve_small_steps(jac, q_n, arm.fk(arm.q0 + rng.normal(0.0, 0.2, 21)), problem, settings)
        J = jac.jacobian(q_n)
        hits += any(s.q_init_bytes == q_n.tobytes() for s in jac._bounded.values())
        ref = jac(q_n)[1]
        assert np.array_equal(J, ref) and J.flags.c_contiguous == ref.flags.c_contiguous, k
        other = q_n + 1e-3
        assert np.array_equal(jac.jacobian(other), jac(other)[1]), k
    assert hits == 20
    fd = JacobianSource(arm, "fd")
    assert np.array_equal(fd.jacobian(arm.q0), fd(arm.q0)[1])
