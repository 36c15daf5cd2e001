"""qpsoft.solvers: every installed QP/NLP solver gives the same answer; failures are typed."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from qpsoft.errors import InputError, NoSolutionFound, UnknownSolverError
from qpsoft.solvers import (
    Method,
    NLPSolver,
    QPProblem,
    WarmOSQP,
    available_nlp_solvers,
    available_qp_solvers,
    check_solver,
    parse_method,
    solve_qp,
)
from qpsoft.solvers.conditioning import condition, polish

QP_SOLVERS = available_qp_solvers()
NLP_SOLVERS = available_nlp_solvers()
TOL = 1e-6


# ----------------------------------------------------------------------------- a bounded QP
def bounded_qp(shift: float = 0.0) -> QPProblem:
    """4 variables, 2 inequalities, 1 equality and box bounds; several constraints are active."""
    M = np.array([[2.0, 0.3, 0.0, 0.1], [0.0, 1.5, 0.4, 0.0], [0.2, 0.0, 1.0, 0.3], [0.0, 0.1, 0.0, 1.2]])
    return QPProblem(
        P=M.T @ M + 0.1 * np.eye(4),
        q=np.array([-4.0, -3.0, 1.0, -2.0]) + shift,
        G=np.array([[1.0, 1.0, 0.0, 0.0], [0.0, -1.0, 1.0, 1.0]]),
        h=np.array([1.5, 0.8]),
        A=np.array([[1.0, -1.0, 1.0, 1.0]]),
        b=np.array([0.5]),
        lb=np.full(4, -1.0),
        ub=np.array([1.0, 1.0, 1.0, 0.6]),
    )


def kkt_certificate(prob: QPProblem, x: np.ndarray, act_tol: float = 1e-7) -> float:
    """Stationarity residual with the sign of every active inequality's multiplier checked.

    Solves  P x + q + Gₐᵀ μ + Aᵀ λ + (box)ᵀ ν = 0  for the multipliers of the active set at x by least
    squares; returns the residual norm, or inf if an inequality multiplier has the wrong sign.
    """
    rows, signs = [], []
    for g, h in zip(prob.G, prob.h):
        if g @ x > h - act_tol:
            rows.append(g); signs.append(1.0)
    for i in range(prob.n):
        e = np.eye(prob.n)[i]
        if x[i] > prob.ub[i] - act_tol:
            rows.append(e); signs.append(1.0)
        elif x[i] < prob.lb[i] + act_tol:
            rows.append(-e); signs.append(1.0)
    n_ineq = len(rows)
    rows += list(prob.A)
    C = np.array(rows)
    grad = prob.P @ x + prob.q
    mult, *_ = np.linalg.lstsq(C.T, -grad, rcond=None)
    if np.any(mult[:n_ineq] < -1e-6):
        return np.inf
    return float(np.linalg.norm(grad + C.T @ mult))


@pytest.fixture(scope="module")
def qp_reference() -> np.ndarray:
    prob = bounded_qp()
    x = solve_qp(prob, QP_SOLVERS[0]).x
    assert kkt_certificate(prob, x) < 1e-7
    return x


def test_the_qp_is_not_trivial(qp_reference: np.ndarray) -> None:
    prob = bounded_qp()
    x_free = np.linalg.solve(prob.P, -prob.q)
    assert prob.violation(x_free) > 0.1  # the constraints change the answer
    n_active = np.sum(prob.G @ qp_reference > prob.h - 1e-7) + np.sum(
        (qp_reference > prob.ub - 1e-7) | (qp_reference < prob.lb + 1e-7))
    assert n_active >= 1


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_every_qp_solver_gives_the_same_answer(solver: str, qp_reference: np.ndarray) -> None:
    prob = bounded_qp()
    sol = solve_qp(prob, solver)
    assert sol.found and sol.status == "solved" and sol.solver == solver
    np.testing.assert_allclose(sol.x, qp_reference, atol=TOL)
    assert sol.violation <= TOL
    assert sol.objective == pytest.approx(prob.objective(qp_reference), abs=TOL)
    assert kkt_certificate(prob, sol.x, act_tol=1e-6) < 1e-5


def test_warm_osqp_gives_the_same_answer_and_reuses_its_workspace(qp_reference: np.ndarray) -> None:
    warm = WarmOSQP(bounded_qp())
    workspace = warm._solver
    sol = warm.solve(bounded_qp())
    assert sol.found and sol.solver == "osqp-warm"
    np.testing.assert_allclose(sol.x, qp_reference, atol=TOL)
    moved = bounded_qp(shift=0.7)
    sol2 = warm.solve(moved)
    np.testing.assert_allclose(sol2.x, solve_qp(moved, QP_SOLVERS[0]).x, atol=TOL)
    assert warm.solves == 2 and warm._solver is workspace
    with pytest.raises(InputError, match="blocks"):
        warm.solve(QPProblem(P=np.eye(4), q=np.zeros(4)))


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_infeasible_qp_raises_no_solution_found(solver: str) -> None:
    prob = QPProblem(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, 0.0], [-1.0, 0.0]]), h=np.array([-1.0, -1.0]))
    with pytest.raises(NoSolutionFound) as exc:
        solve_qp(prob, solver)
    assert exc.value.solver == solver and exc.value.problem is prob


def test_infeasible_qp_in_warm_osqp_raises_no_solution_found() -> None:
    prob = QPProblem(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, 0.0], [-1.0, 0.0]]), h=np.array([-1.0, -1.0]))
    with pytest.raises(NoSolutionFound, match="infeasible"):
        WarmOSQP(prob).solve(prob)


def test_unknown_qp_solver_lists_the_available_ones() -> None:
    with pytest.raises(UnknownSolverError) as exc:
        solve_qp(bounded_qp(), "no_such_solver")
    for name in QP_SOLVERS:
        assert name in str(exc.value)
    assert exc.value.available == QP_SOLVERS and "no_such_solver" in str(exc.value)
    with pytest.raises(UnknownSolverError):
        check_solver("quadprog_typo")
    assert check_solver(QP_SOLVERS[0]) == QP_SOLVERS[0]


def badly_scaled_qp() -> QPProblem:
    """The shape of a bounded step: rows in Pa next to unit rows, two coordinates fixed by their
    bounds, a tiny regularisation, x = 0 feasible on a degenerate vertex (three rows active at 0)."""
    M = np.array([[1.0, 0.5, 0.0, 0.2, 0.0], [0.0, 1.0, 0.3, 0.0, 0.1], [0.2, 0.0, 1.0, 0.4, 0.0]])
    return QPProblem(
        P=1e-3 * (M.T @ M + 1e-6 * np.eye(5)),
        q=-1e-3 * M.T @ np.array([1.0, -2.0, 0.5]),
        G=np.array([[1.2e5, 1.2e5, 0.0, 0.0, 0.0], [0.0, -1.0, 1.0, 0.0, 0.0],
                    [-1.2e5, 0.0, -1.2e5, 0.0, 0.0]]),
        h=np.zeros(3),
        lb=np.array([-1.0, -1.0, -1.0, 0.0, 0.25]),
        ub=np.array([1.0, 1.0, 1.0, 0.0, 0.25]),
    )


def test_conditioning_keeps_the_minimiser_and_scales_to_unit_size() -> None:
    prob = badly_scaled_qp()
    cond = condition(prob)
    red = cond.problem
    assert red.n == 3 and list(cond.free) == [True, True, True, False, False]
    np.testing.assert_allclose(np.linalg.norm(red.G, axis=1), 1.0)
    assert np.max(np.abs(np.diag(red.P))) == pytest.approx(1.0)
    y = solve_qp(red, "daqp").x
    np.testing.assert_allclose(cond.expand(y), solve_qp(prob, "daqp").x, atol=1e-9)
    assert cond.expand(y)[4] == 0.25


def test_polish_returns_the_exact_vertex_from_a_rough_answer(qp_reference: np.ndarray) -> None:
    prob = bounded_qp()
    rough = qp_reference + 3e-8 * np.array([1.0, -1.0, 0.5, 1.0])  # what an ADMM answer looks like
    np.testing.assert_allclose(polish(prob, rough), qp_reference, atol=1e-12)
    # with x = 0 feasible, a start far off still ends on the KKT point (rows added and dropped)
    red = condition(badly_scaled_qp()).problem
    exact = solve_qp(red, "daqp").x
    np.testing.assert_allclose(polish(red, np.full(3, 0.3)), exact, atol=1e-8)
    # an infeasible start far off (an equality it misses): the working-set correction still ends there
    np.testing.assert_allclose(polish(prob, np.full(4, 5.0)), qp_reference, atol=1e-10)


def test_polish_hands_back_what_it_cannot_certify() -> None:
    """A problem with no feasible point: no KKT point exists, so the answer comes back unchanged."""
    prob = QPProblem(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, 0.0], [-1.0, 0.0]]),
                     h=np.array([-1.0, -1.0]))
    x = np.array([0.3, 0.0])
    np.testing.assert_array_equal(polish(prob, x), x)


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_every_qp_solver_solves_the_badly_scaled_degenerate_step(solver: str) -> None:
    prob = badly_scaled_qp()
    ref = solve_qp(prob, "daqp").x
    sol = solve_qp(prob, solver)
    np.testing.assert_allclose(sol.x, ref, atol=1e-8)
    assert sol.violation <= 1e-9


def test_parse_method_is_the_one_spelling() -> None:
    assert parse_method("pinv") == Method("pinv", "") and str(parse_method("pinv")) == "pinv"
    assert parse_method("qp:daqp") == ("qp", "daqp") and str(parse_method("qp:daqp")) == "qp:daqp"
    assert parse_method("nlp:ipopt") == ("nlp", "ipopt")
    for bad in ("", "qp", "qp:", "lp:daqp", "nlp", "pinv:daqp"):
        with pytest.raises(InputError, match="method"):
            parse_method(bad)
    with pytest.raises(InputError, match="'pinv' or 'qp:<solver>'"):
        parse_method("nlp:ipopt", ("pinv", "qp"))
    with pytest.raises(UnknownSolverError):
        parse_method("qp:nope")
    with pytest.raises(UnknownSolverError, match="NLP"):
        parse_method("nlp:nope")


@pytest.mark.parametrize("field", ["P", "q", "G", "h", "A", "b", "lb", "ub"])
def test_nan_in_qp_data_raises_input_error(field: str) -> None:
    good = bounded_qp()
    data = {k: np.array(getattr(good, k), dtype=float) for k in ("P", "q", "G", "h", "A", "b", "lb", "ub")}
    data[field].flat[0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        QPProblem(**data)


def test_malformed_qp_data_raises_input_error() -> None:
    with pytest.raises(InputError, match="shape"):
        QPProblem(P=np.eye(3), q=np.zeros(4))
    with pytest.raises(InputError, match="together"):
        QPProblem(P=np.eye(2), q=np.zeros(2), G=np.eye(2))
    with pytest.raises(InputError, match="inconsistent"):
        QPProblem(P=np.eye(2), q=np.zeros(2), lb=np.ones(2), ub=np.zeros(2))
    with pytest.raises(InputError, match="NaN or inf"):
        QPProblem(P=np.eye(2), q=np.zeros(2), A=np.eye(2), b=[0.0, np.inf])


# ----------------------------------------------------------------------------- a bounded NLP
X = ca.SX.sym("x", 2)
PAR = ca.SX.sym("p", 2)
F = (X[0] - PAR[0]) ** 2 + (X[1] - PAR[1]) ** 2 + 0.5 * X[0] * X[1]
G_NLP = ca.vertcat(X[0] + X[1], X[0] ** 2 + X[1] ** 2)
NLP_BOUNDS = dict(lbx=[-1.0, -1.0], ubx=[1.5, 1.5], lbg=[-np.inf, -np.inf], ubg=[1.2, 2.0])
P_FIRST, P_SECOND = [2.0, 1.0], [-2.0, 0.5]
# closed forms: first x0 + x1 = 1.2 is active and x0 − x1 = 2 (p0 − p1) / 1.5; then x0 = −1 and x1 = p1 + 1/4
X_FIRST = np.array([19.0 / 15.0, -1.0 / 15.0])
X_SECOND = np.array([-1.0, 0.75])


def test_nlp_closed_forms_are_optima() -> None:
    # stationarity along the active constraint and feasibility of the hand-derived optima
    x = X_FIRST
    grad = np.array([2 * (x[0] - 2.0) + 0.5 * x[1], 2 * (x[1] - 1.0) + 0.5 * x[0]])
    assert grad[0] == pytest.approx(grad[1]) and grad[0] < 0  # ∇f ∥ −(1, 1): pushes against x0 + x1 ≤ 1.2
    assert x.sum() == pytest.approx(1.2)
    x = X_SECOND
    assert 2 * (x[1] - 0.5) + 0.5 * x[0] == pytest.approx(0.0)
    assert 2 * (x[0] + 2.0) + 0.5 * x[1] > 0  # pushes against x0 ≥ −1


@pytest.mark.parametrize("solver", NLP_SOLVERS)
def test_every_nlp_solver_gives_the_same_answer_and_resolves_without_rebuilding(solver: str) -> None:
    nlp = NLPSolver(X, F, G_NLP, PAR, solver=solver)
    built = nlp._solver
    sol = nlp.solve(x0=[0.0, 0.0], p=P_FIRST, **NLP_BOUNDS)
    assert sol.found and sol.solver == solver
    np.testing.assert_allclose(sol.x, X_FIRST, atol=TOL)
    sol2 = nlp.solve(p=P_SECOND, **NLP_BOUNDS)  # warm start from the first solution
    assert sol2.found
    np.testing.assert_allclose(sol2.x, X_SECOND, atol=TOL)
    assert nlp._solver is built and nlp.solves == 2


@pytest.mark.parametrize("solver", NLP_SOLVERS)
def test_nlp_without_constraints_or_parameters(solver: str) -> None:
    nlp = NLPSolver(X, (X[0] - 3.0) ** 2 + (X[1] + 0.2) ** 2, solver=solver)
    sol = nlp.solve(x0=[0.0, 0.0], lbx=[-1.0, -1.0], ubx=[1.0, 1.0])
    np.testing.assert_allclose(sol.x, [1.0, -0.2], atol=TOL)


def test_nlp_solvers_include_the_three_casadi_plugins() -> None:
    assert set(NLP_SOLVERS) <= {"ipopt", "sqpmethod", "fatrop"}
    assert "ipopt" in NLP_SOLVERS


def test_unknown_nlp_solver_lists_the_available_ones() -> None:
    with pytest.raises(UnknownSolverError) as exc:
        NLPSolver(X, F, G_NLP, PAR, solver="snopt_typo")
    assert "NLP" in str(exc.value)
    for name in NLP_SOLVERS:
        assert name in str(exc.value)


def test_infeasible_nlp_raises_no_solution_found() -> None:
    nlp = NLPSolver(X, F, G_NLP, PAR, solver="ipopt")
    bounds = dict(NLP_BOUNDS, lbg=[5.0, -np.inf], ubg=[np.inf, np.inf])
    with pytest.raises(NoSolutionFound) as exc:
        nlp.solve(x0=[0.0, 0.0], p=P_FIRST, **bounds)
    assert exc.value.solver == "ipopt" and not exc.value.result.found
    sol = nlp.solve(x0=[0.0, 0.0], p=P_FIRST, raise_on_fail=False, **bounds)
    assert not sol.found


def test_nan_in_nlp_data_raises_input_error() -> None:
    nlp = NLPSolver(X, F, G_NLP, PAR, solver="ipopt")
    with pytest.raises(InputError, match="parameters"):
        nlp.solve(x0=[0.0, 0.0], p=[np.nan, 1.0], **NLP_BOUNDS)
    with pytest.raises(InputError, match="x0"):
        nlp.solve(x0=[np.inf, 0.0], p=P_FIRST, **NLP_BOUNDS)
    with pytest.raises(InputError, match="x0"):
        nlp.solve(x0=[0.0, 0.0, 0.0], p=P_FIRST, **NLP_BOUNDS)
    with pytest.raises(InputError, match="parameters"):
        nlp.solve(x0=[0.0, 0.0], p=[1.0], **NLP_BOUNDS)


# ----------------------------------------------------------------------------- bad input, typed
NON_CONVEX = [np.diag([1.0, -1.0]), np.array([[1.0, 2.0], [0.0, 1.0]]), np.array([[0.0, 1.0], [1.0, 0.0]])]


@pytest.mark.parametrize("P", NON_CONVEX, ids=["indefinite", "asymmetric", "saddle"])
def test_a_non_convex_problem_is_rejected_by_every_backend(P):
    box = dict(lb=-np.ones(2), ub=np.ones(2))
    with pytest.raises(InputError, match="not convex"):
        QPProblem(P, np.zeros(2), **box)
    trusted = QPProblem.unchecked(P, np.zeros(2), lb=box["lb"], ub=box["ub"])
    for solver in QP_SOLVERS:  # proxqp reported x = 0 as solved
        with pytest.raises(InputError, match="not convex"):
            solve_qp(trusted, solver)
    with pytest.raises(InputError, match="not convex"):
        WarmOSQP(trusted)
    warm = WarmOSQP(QPProblem(np.eye(2), np.zeros(2), **box))
    with pytest.raises(InputError, match="not convex"):
        warm.solve(trusted)


def test_semidefinite_and_rounded_hessians_are_convex():
    J = np.random.default_rng(0).normal(size=(3, 5))
    H = J.T @ J  # rank 3: eigenvalues ~ ±1e-16 where 0
    assert solve_qp(QPProblem(H, np.ones(5), lb=-np.ones(5), ub=np.ones(5))).found


@pytest.mark.parametrize("field, value", [
    ("P", [[1.0, 0.0], [0.0]]), ("P", "identity"), ("q", ["a", "b"]), ("q", None), ("G", [[1, 2], [3]]),
    ("h", "x"), ("A", {"a": 1}), ("lb", [object(), 1.0]), ("ub", [[1.0], [2.0, 3.0]]),
])
def test_non_numeric_or_ragged_input_is_an_input_error(field, value):
    kw = dict(P=np.eye(2), q=np.zeros(2), G=np.ones((1, 2)), h=np.ones(1), A=np.ones((1, 2)), b=np.zeros(1),
              lb=-np.ones(2), ub=np.ones(2))
    kw[field] = value
    with pytest.raises(InputError, match=f"QP {field}"):
        QPProblem(**kw)


def test_solve_qp_checks_its_own_arguments():
    good = QPProblem(np.eye(2), np.zeros(2), lb=-np.ones(2), ub=np.ones(2))
    with pytest.raises(InputError, match="QPProblem"):
        solve_qp({"P": np.eye(2)})
    for tol in (-1.0, 0.0, np.nan, "1e-6"):
        with pytest.raises(InputError, match="feas_tol"):
            solve_qp(good, feas_tol=tol)
    with pytest.raises(InputError, match="initvals"):
        solve_qp(good, "osqp", initvals=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="initvals"):
        solve_qp(good, "osqp", initvals=["a", "b"])


def test_warm_osqp_set_up_and_size_errors_are_typed_with_the_cause():
    good = QPProblem(np.eye(2), np.zeros(2), lb=-np.ones(2), ub=np.ones(2))
    with pytest.raises(InputError, match="set-up") as exc:
        WarmOSQP(good, no_such_setting=1)
    assert exc.value.__cause__ is not None
    with pytest.raises(InputError, match="QPProblem"):
        WarmOSQP("P")
    warm = WarmOSQP(good)
    with pytest.raises(InputError, match="3 variables"):
        warm.solve(QPProblem(np.eye(3), np.zeros(3), lb=-np.ones(3), ub=np.ones(3)))
    with pytest.raises(InputError, match="constraint blocks"):
        warm.solve(QPProblem(np.eye(2), np.zeros(2)))
    infeasible = QPProblem(np.eye(2), np.zeros(2), A=np.ones((2, 2)), b=[0.0, 1.0])
    with pytest.raises(NoSolutionFound, match="infeasible"):
        WarmOSQP(infeasible).solve(infeasible)
    assert warm.solve(good).found  # still usable after the rejected calls


def test_nlp_set_up_option_size_and_infeasibility_errors_are_typed():
    x = ca.SX.sym("x", 2)
    with pytest.raises(InputError, match="Unknown option: nosuch") as exc:
        NLPSolver(x, ca.sumsqr(x), options={"nosuch": 1})
    assert isinstance(exc.value.__cause__, RuntimeError)
    with pytest.raises(InputError, match="SX/MX"):
        NLPSolver(np.zeros(2), 0.0)
    with pytest.raises(InputError, match="options must be a dict"):
        NLPSolver(x, ca.sumsqr(x), options=[("a", 1)])
    nlp = NLPSolver(x, ca.sumsqr(x - 1.0), x[0] + x[1])
    with pytest.raises(InputError, match="lower bound on x"):
        nlp.solve([0.0, 0.0], lbx=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="x0 must be numeric"):
        nlp.solve(["a", "b"])
    with pytest.raises(InputError, match="inconsistent"):
        nlp.solve([0.0, 0.0], lbx=1.0, ubx=0.0)
    with pytest.raises(InputError, match="upper bound on g"):
        nlp.solve([0.0, 0.0], ubg=np.nan)
    with pytest.raises(NoSolutionFound):  # x = 0 but x0 + x1 >= 1
        nlp.solve([0.0, 0.0], lbx=0.0, ubx=0.0, lbg=1.0, ubg=2.0)
    assert nlp.solve([0.0, 0.0], lbg=-np.inf, ubg=np.inf).x == pytest.approx([1.0, 1.0], abs=1e-6)
