"""The solver layer: what a step is solved with, and the solvers themselves.

* :class:`QPProblem` / :func:`solve_qp` / :class:`WarmOSQP`: quadratic programs through qpsolvers
  (DAQP called directly; the iterative solvers on a conditioned problem with an exact polish, so
  every solver returns the same vertex), and a persistent warm-started OSQP workspace;
* :class:`NLPSolver`: nonlinear programs through CasADi nlpsol;
* :func:`parse_method`: the one spelling of a step method, ``pinv``, ``qp:<solver>`` or
  ``nlp:<solver>``, checked against the solvers installed.
"""

from .method import METHOD_KINDS, Method, parse_method, split_method
from .nlp import NLP_SOLVERS, NLPSolution, NLPSolver, available_nlp_solvers
from .qp import QPProblem, QPSolution, WarmOSQP, available_qp_solvers, check_solver, solve_qp

__all__ = [
    "METHOD_KINDS",
    "Method",
    "NLP_SOLVERS",
    "NLPSolution",
    "NLPSolver",
    "QPProblem",
    "QPSolution",
    "WarmOSQP",
    "available_nlp_solvers",
    "available_qp_solvers",
    "check_solver",
    "parse_method",
    "split_method",
    "solve_qp",
]
