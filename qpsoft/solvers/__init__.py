"""One solver layer: QPs through qpsolvers (+ a persistent OSQP), NLPs through CasADi nlpsol."""

from .nlp import NLP_SOLVERS, NLPSolution, NLPSolver, available_nlp_solvers
from .qp import QPProblem, QPSolution, WarmOSQP, available_qp_solvers, check_solver, solve_qp

__all__ = [
    "NLP_SOLVERS",
    "NLPSolution",
    "NLPSolver",
    "QPProblem",
    "QPSolution",
    "WarmOSQP",
    "available_nlp_solvers",
    "available_qp_solvers",
    "check_solver",
    "solve_qp",
]
