"""Tasks and limits build the bounded steps' QPs (tested on the matrices, apart from any solver), and
every bounded step gives the same solution with every QP solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.allocation import STEP_MISS_TOL, ArmAllocator
from qpsoft.control.base_allocation import allocate_base_qp, base_limits, best_effort_problem, exact_problem
from qpsoft.control.iterative import JacobianSource, StepProblem, bounded_step, damped_pinv_step
from qpsoft.control.limits import (
    ConfigurationLimit,
    PressurePolytope,
    RateLimit,
    ThrustPolygon,
    TiltRateSector,
    WrenchEquality,
    build_qp,
    normalized_rows,
)
from qpsoft.control.params import load_control_params
from qpsoft.control.tasks import LeastSquaresTask, Regularization, pose_task, task_weights
from qpsoft.errors import InputError
from qpsoft.robots.hpn import HPNArm
from qpsoft.robots.omav import Omav
from qpsoft.solvers import Method, available_qp_solvers
from sampling import random_feasible_inputs, sample_feasible_configs

SOLVERS = [s for s in ("daqp", "osqp", "proxqp") if s in available_qp_solvers()]
# Stated agreement with DAQP. IK step [rad or m]: DAQP itself meets the polytope rows only to its
# primal tolerance (~1e-6) on degenerate vertices, which moves its step by up to ~5e-5 in the
# weakly regularised directions; the others' polished vertex is exact. Allocation: the scaled step
# ΔP / (rate·dt); base allocation: unit forces [N].
IK_STEP_TOL = 1e-4
ALLOC_STEP_TOL = 1e-6
BASE_FORCE_TOL = 1e-6


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@pytest.fixture(scope="module")
def omav() -> Omav:
    return Omav.from_yaml()


# ----------------------------------------------------------------------------- tasks
def test_task_weights_are_the_pose_error_weights() -> None:
    np.testing.assert_array_equal(task_weights(0.1), [1, 1, 1, 0.1, 0.1, 0.1])


def test_least_squares_task_objective_and_step_measures() -> None:
    rng = np.random.default_rng(0)
    J, N, b = rng.normal(size=(6, 5)), rng.normal(size=(5, 4)), rng.normal(size=6)
    task = pose_task(J, b, 0.5, input_map=N)
    W = np.diag(task_weights(0.5))
    H, c = task.objective(4)
    np.testing.assert_allclose(H, (W @ J @ N).T @ (W @ J @ N), rtol=1e-12)
    np.testing.assert_allclose(c, -(W @ J @ N).T @ (W @ b), rtol=1e-12)
    x = np.linalg.lstsq(W @ J @ N, W @ b, rcond=None)[0]
    assert task.achieved_fraction(2 * x) == 1.0  # capped
    assert task.achieved_fraction(np.zeros(4)) == 0.0 and task.miss(np.zeros(4)) == pytest.approx(1.0)
    assert task.miss(x) == pytest.approx(np.linalg.norm(W @ (J @ N @ x - b)) / np.linalg.norm(W @ b))
    assert LeastSquaresTask(J, np.zeros(6)).miss(np.ones(5)) == 0.0
    with pytest.raises(InputError, match="columns"):
        task.objective(5)
    Hr, cr = Regularization(0.3).objective(3)
    np.testing.assert_array_equal(Hr, 0.3 * np.eye(3))
    np.testing.assert_array_equal(cr, np.zeros(3))


# ----------------------------------------------------------------------------- limits
def test_configuration_limit_keeps_zero_feasible_and_masked_coordinates_fixed(arm: HPNArm) -> None:
    lim = normalized_rows(arm.configuration_limits())
    np.testing.assert_allclose(np.linalg.norm(lim.G, axis=1), 1.0)
    q = arm.q0.copy()
    q[0] = lim.ub[0] + 0.2  # outside the PRA stroke: may only move back
    free = arm.torsion_mask.copy()
    con = ConfigurationLimit(lim, q, free).constraint(q.size)
    assert con.ub[0] == 0.0 and con.lb[0] == pytest.approx(lim.lb[0] - q[0])
    np.testing.assert_array_equal(con.lb[free == 0], 0.0)
    np.testing.assert_array_equal(con.ub[free == 0], 0.0)
    assert np.all(con.h >= 0.0) and np.all(con.G @ np.zeros(q.size) <= con.h)
    np.testing.assert_allclose(con.h, np.maximum(lim.h - lim.G @ q, 0.0))


def test_pressure_polytope_and_rate_limit_on_the_scaled_step(arm: HPNArm) -> None:
    G, h = arm.input_polytope()
    P = random_feasible_inputs(arm, np.random.default_rng(3))
    S = np.full(12, 2.0e4)
    con = PressurePolytope(G, h, P, S).constraint(12)
    np.testing.assert_array_equal(con.G, G * S)
    np.testing.assert_allclose(con.h, h - G @ P)  # P inside: the headroom
    outside = P.copy()
    outside[2] = -5e5  # far outside: only back toward the polytope
    assert np.all(PressurePolytope(G, h, outside, S).constraint(12).h >= 0.0)
    rate = RateLimit(1.0e4, S).constraint(12)
    np.testing.assert_array_equal(rate.ub, 0.5)
    np.testing.assert_array_equal(rate.lb, -0.5)
    assert rate.G is None and rate.A is None


def test_thrust_polygon_and_tilt_sector_rows(omav: Omav) -> None:
    poly = ThrustPolygon(omav.polygon_normals, omav.polygon_offsets).constraint(12)
    sides = omav.params.polygon_sides
    assert poly.G.shape == (6 * sides, 12)
    # unit 2's rows act on its own (lateral, vertical) pair only
    np.testing.assert_array_equal(poly.G[2 * sides:3 * sides, 4:6], omav.polygon_normals)
    assert not np.any(poly.G[2 * sides:3 * sides, :4]) and not np.any(poly.G[2 * sides:3 * sides, 6:])
    T = omav.params.unit_thrust_max
    inside = np.tile([0.0, 0.9 * T * math.cos(math.pi / sides)], 6)
    assert np.all(poly.G @ inside <= poly.h)
    assert np.any(poly.G @ np.tile([0.0, 1.01 * T], 6) > poly.h)
    tilt = np.full(6, 0.2)
    sector = TiltRateSector(tilt, 0.05).constraint(12)
    assert sector.G.shape == (12, 12) and np.all(sector.h == 0.0)
    force = lambda a: np.tile([math.sin(a), math.cos(a)], 6) * 10.0  # noqa: E731
    assert np.all(sector.G @ force(0.22) <= 1e-12)
    assert np.any(sector.G @ force(0.3) > 0.0) and np.any(sector.G @ force(0.1) > 0.0)
    with pytest.raises(InputError, match="span"):
        TiltRateSector(tilt, 2.0)


def test_base_limits_leave_out_a_sector_too_wide_to_be_convex(omav: Omav) -> None:
    assert len(base_limits(omav, None, None)) == 1
    assert len(base_limits(omav, np.zeros(6), 0.005)) == 2
    assert len(base_limits(omav, np.zeros(6), 10.0)) == 1


# ----------------------------------------------------------------------------- build_qp
def test_build_qp_sums_tasks_stacks_rows_and_intersects_bounds() -> None:
    rng = np.random.default_rng(1)
    M, b = rng.normal(size=(3, 4)), rng.normal(size=3)
    G1, G2 = rng.normal(size=(2, 4)), rng.normal(size=(1, 4))
    A = rng.normal(size=(1, 4))
    task = LeastSquaresTask(M, b)

    class Rows:
        def __init__(self, G, h, lb=None, ub=None):
            self.G, self.h, self.lb, self.ub = G, h, lb, ub

        def constraint(self, n):
            from qpsoft.control.limits import Constraint

            return Constraint(self.G, self.h, lb=self.lb, ub=self.ub)

    qp = build_qp(4, [task, Regularization(0.1)],
                  [Rows(G1, np.ones(2), lb=-np.ones(4)), WrenchEquality(A, np.zeros(1)),
                   Rows(G2, np.full(1, 2.0), lb=np.full(4, -0.5), ub=np.full(4, 3.0))])
    np.testing.assert_allclose(qp.P, M.T @ M + 0.1 * np.eye(4))
    np.testing.assert_allclose(qp.q, -M.T @ b)
    np.testing.assert_array_equal(qp.G, np.vstack([G1, G2]))  # in the limits' order
    np.testing.assert_array_equal(qp.h, [1.0, 1.0, 2.0])
    np.testing.assert_array_equal(qp.A, A)
    np.testing.assert_array_equal(qp.lb, np.full(4, -0.5))  # the tighter bound
    np.testing.assert_array_equal(qp.ub, np.full(4, 3.0))
    bare = build_qp(4, [task])
    assert bare.G is None and bare.A is None and bare.lb is None and bare.ub is None
    with pytest.raises(InputError, match="task"):
        build_qp(4, [])


def _ik_case(arm: HPNArm, k: int) -> tuple[np.ndarray, np.ndarray, ConfigurationLimit]:
    """A bounded IK step from an actuated start (k = 0: the vented vertical q0) toward a sampled pose."""
    jac = JacobianSource(arm)
    if k == 0:
        P, q = np.zeros(12), arm.q0.copy()
    else:
        P = random_feasible_inputs(arm, np.random.default_rng(40 + k))
        q = arm.full_q(arm.q_arm_from_inputs(P), 0.2)
    T_goal = arm.fk(sample_feasible_configs(arm, 1, seed=60 + k)[0])
    free = arm.torsion_mask.astype(float)
    T, J = jac(q)
    limit = ConfigurationLimit(normalized_rows(arm.actuation_limits(q, P)), q, free)
    return J * free, lie.pose_error_unchecked(T, T_goal), limit


def test_ik_step_problem_is_the_weighted_least_squares_step(arm: HPNArm) -> None:
    """The built matrices are exactly the formula min ½‖W(J Δq − ξ)‖² + ½ μ‖Δq‖² (bit for bit)."""
    J, e, limit = _ik_case(arm, 1)
    w, reg = 0.1, 1e-6
    qp = build_qp(J.shape[1], [pose_task(J, e, w), Regularization(reg)], [limit])
    W = task_weights(w)
    JW = J * W[:, None]
    np.testing.assert_array_equal(qp.P, JW.T @ JW + reg * np.eye(J.shape[1]))
    np.testing.assert_array_equal(qp.q, -JW.T @ (W * e))
    con = limit.constraint(J.shape[1])
    np.testing.assert_array_equal(qp.G, con.G)
    np.testing.assert_array_equal(qp.lb, con.lb)


# ----------------------------------------------------------------------------- every solver, same step
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("case", range(4))
def test_bounded_ik_step_is_the_same_with_every_solver(arm: HPNArm, solver: str, case: int) -> None:
    J, e, limit = _ik_case(arm, case)
    ref = bounded_step(J, e, limit, StepProblem(limit.free, Method("qp", "daqp"), limit.limits, 0.1))
    dq = bounded_step(J, e, limit, StepProblem(limit.free, Method("qp", solver), limit.limits, 0.1))
    assert ref is not None and dq is not None, solver
    np.testing.assert_allclose(dq, ref, atol=IK_STEP_TOL)


def _alloc_cases(arm: HPNArm) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """(P, Δq_arm, J_arm, v): small and rate-limited steps from actuated inputs and from vented."""
    jac = JacobianSource(arm)
    rng = np.random.default_rng(5)
    out = []
    for P, size in ((np.zeros(12), 0.01), (np.zeros(12), 0.2), (random_feasible_inputs(arm, rng), 0.005),
                    (random_feasible_inputs(arm, rng), 0.2)):
        q = arm.full_q(arm.q_arm_from_inputs(P), 0.0)
        J_arm = jac(q)[1][:, 1:]
        v = size * rng.normal(size=6)
        out.append((P, damped_pinv_step(J_arm, v, 1e-6), J_arm, v))
    return out


@pytest.mark.parametrize("solver", SOLVERS)
def test_arm_allocation_is_the_same_with_every_solver_and_never_falls_back(arm: HPNArm, solver: str) -> None:
    period = load_control_params().period
    ref_alloc = ArmAllocator(arm, period, "qp:daqp", rotation_weight=0.1)
    alloc = ArmAllocator(arm, period, f"qp:{solver}", rotation_weight=0.1)
    for P, dq, J_arm, v in _alloc_cases(arm):
        ref, res = ref_alloc.allocate(P, dq, J_arm), alloc.allocate(P, dq, J_arm)
        # ΔP = 0 is always feasible: no solver may report the QP as failed
        assert not res.fallback and res.method == f"qp:{solver}"
        np.testing.assert_allclose((res.P - P) / alloc.max_step, (ref.P - P) / alloc.max_step,
                                   atol=ALLOC_STEP_TOL)
        assert res.clipped == ref.clipped and res.scale == pytest.approx(ref.scale, abs=1e-6)


def _base_cases(omav: Omav) -> list[tuple[np.ndarray, np.ndarray | None, float | None]]:
    hover = omav.allocate_pinv([0, 0, 50.0, 0, 0, 0]).tilt
    return [(np.array([1.0, -2.0, 48.0, 0.3, -0.2, 0.1]), None, None),  # feasible
            (np.array([0.0, 0.0, 400.0, 0.0, 0.0, 0.0]), None, None),  # more than the units can lift
            (np.array([20.0, 0.0, 50.0, 0.0, 0.0, 0.0]), hover, 0.005),  # tilt-rate limited
            (np.array([20.0, 0.0, 50.0, 0.0, 0.0, 0.0]), hover, 0.2)]


@pytest.mark.parametrize("solver", SOLVERS)
def test_base_allocation_is_the_same_with_every_solver(omav: Omav, solver: str) -> None:
    for w, tilt, dt in _base_cases(omav):
        ref = allocate_base_qp(omav, w, tilt, dt)
        a = allocate_base_qp(omav, w, tilt, dt, method=f"qp:{solver}")
        assert a.status == ref.status and a.method == f"qp:{solver}"
        np.testing.assert_allclose(a.forces, ref.forces, atol=BASE_FORCE_TOL)


def test_base_problems_are_built_from_the_allocation_matrix(omav: Omav) -> None:
    w = np.array([0.0, 0.0, 50.0, 0.0, 0.0, 0.0])
    limits = base_limits(omav, None, None)
    eps = omav.params.regularization
    exact = exact_problem(omav, w, limits)
    np.testing.assert_array_equal(exact.P, eps * np.eye(12))
    np.testing.assert_array_equal(exact.A, omav.A)
    np.testing.assert_array_equal(exact.b, w)
    best = best_effort_problem(omav, w, limits)
    np.testing.assert_array_equal(best.P, omav.A.T @ omav.A + eps * np.eye(12))
    np.testing.assert_array_equal(best.q, -omav.A.T @ w)
    assert best.A is None and best.G.shape == exact.G.shape
    with pytest.raises(InputError, match="method"):
        allocate_base_qp(omav, w, method="pinv")


# ----------------------------------------------------------------------------- one status meaning
def _actuated_task(arm: HPNArm, J_arm: np.ndarray, dq: np.ndarray):
    """The task step of Δq's actuated part, J_c,arm Δq_act (torsion components make no pressure),
    written from the definition, independently of the allocator."""
    dq_act = dq * arm.torsion_mask[1:]
    return pose_task(J_arm, J_arm @ dq_act, 0.1, input_map=arm.J_a)


def test_allocation_scale_is_the_task_step_fraction_in_both_forms(arm: HPNArm) -> None:
    period = load_control_params().period
    pinv, qp = ArmAllocator(arm, period, "pinv", rotation_weight=0.1), ArmAllocator(arm, period, "qp:daqp",
                                                                                      rotation_weight=0.1)
    for P, dq, J_arm, v in _alloc_cases(arm):
        for alloc in (pinv, qp):
            res = alloc.allocate(P, dq, J_arm)
            task = _actuated_task(arm, J_arm, dq)
            assert res.scale == pytest.approx(task.achieved_fraction(res.P - P), rel=1e-9), alloc.method
            if res.scale < 1.0 - 1e-6:
                assert res.clipped, (alloc.method, res.scale)
        res = pinv.allocate(P, dq, J_arm)
        # the pseudoinverse step reports a cut whenever it lands off the actuated task step
        if task.miss(res.P - P) > STEP_MISS_TOL:
            assert res.clipped


def test_an_uncut_pseudoinverse_step_that_misses_v_is_reported(arm: HPNArm) -> None:
    """A small step from actuated inputs (no rate limit, no valve clipping) still lands off v,
    because J_a⁺ Δq is Δq's part in the actuated subspace: reported as cut, scale = its fraction."""
    period = load_control_params().period
    pinv = ArmAllocator(arm, period, "pinv", rotation_weight=0.1)
    P = random_feasible_inputs(arm, np.random.default_rng(11))
    J_arm = JacobianSource(arm)(arm.full_q(arm.q_arm_from_inputs(P), 0.0))[1][:, 1:]
    v = 2e-4 * np.random.default_rng(12).normal(size=6)
    dq = damped_pinv_step(J_arm, v, 1e-6)
    res = pinv.allocate(P, dq, J_arm)
    task = _actuated_task(arm, J_arm, dq)
    assert np.max(np.abs(res.P - P)) < pinv.max_step  # not rate limited
    np.testing.assert_allclose(res.P, P + pinv.J_a_pinv @ dq, atol=1.0)  # nor clipped by a valve
    assert task.miss(res.P - P) > STEP_MISS_TOL and res.clipped
    assert res.scale == pytest.approx(task.achieved_fraction(res.P - P))
