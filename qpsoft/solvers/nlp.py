"""The NLP layer: CasADi ``nlpsol`` problems built once and re-solved with new parameters.

    minimise f(x, p)   s.t.  lbg ≤ g(x, p) ≤ ubg,  lbx ≤ x ≤ ubx

:class:`NLPSolver` builds the solver in its constructor (the expensive part) and :meth:`solve`
re-solves with new parameters, bounds and a warm start from the previous primal and dual solution.
"""

from __future__ import annotations

import functools
import re
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InputError, NoSolutionFound, UnknownSolverError

NLP_SOLVERS = ("ipopt", "sqpmethod", "fatrop")

_QUIET: dict[str, dict[str, Any]] = {
    "ipopt": {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False},
    "sqpmethod": {"print_header": False, "print_iteration": False, "print_status": False,
                  "print_time": False, "qpsol": "qrqp",
                  "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                    "error_on_fail": False}},
    "fatrop": {"print_time": False, "fatrop.print_level": 0},
}


@functools.lru_cache(maxsize=1)
def _probe_nlp_solvers() -> tuple[str, ...]:
    out = []
    for name in NLP_SOLVERS:
        try:
            if ca.has_nlpsol(name):
                out.append(name)
        except RuntimeError:
            continue
    return tuple(out)


def available_nlp_solvers() -> list[str]:
    """NLP solver plugins CasADi can load on this machine."""
    return list(_probe_nlp_solvers())


def _first_line(exc: BaseException) -> str:
    """The first line of a CasADi error without its source-file prefix (``…/options.cpp:255: ``)."""
    line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return re.sub(r"^.*\.[ch]pp:\d+:\s*", "", line)


def _numeric(x: Any, name: str) -> np.ndarray:
    """``x`` as a float array; InputError naming ``name`` for non-numeric or ragged input."""
    try:
        return np.asarray(x, dtype=float)
    except (ValueError, TypeError) as exc:
        raise InputError(f"NLP {name} must be numeric, got {type(x).__name__}: {exc}") from exc


def _symbol_size(e: Any, name: str) -> int:
    """Number of entries of a CasADi column expression; InputError for anything else."""
    if not isinstance(e, (ca.SX, ca.MX)):
        raise InputError(f"NLP {name} must be a CasADi SX/MX expression, got {type(e).__name__}")
    return int(e.numel())


def _bounds(lo: Any, hi: Any, n: int, name: str) -> dict[str, Any]:
    """Lower and upper bounds on ``name`` (scalars or ``n``-vectors, ±inf allowed, no NaN, lo ≤ hi),
    passed on as given."""
    a, b = _numeric(lo, f"lower bound on {name}"), _numeric(hi, f"upper bound on {name}")
    for v, side in ((a, "lower"), (b, "upper")):
        if v.size not in (1, n) or v.ndim > 2 or np.any(np.isnan(v)):
            raise InputError(f"NLP {side} bound on {name} must be a scalar or {n} numbers without NaN, "
                             f"got shape {v.shape}")
    if np.any(a.ravel() > b.ravel()):
        raise InputError(f"NLP bounds on {name} are inconsistent: a lower bound exceeds its upper bound")
    return {f"lb{name}": lo, f"ub{name}": hi}


@dataclass
class NLPSolution:
    x: np.ndarray
    f: float
    g: np.ndarray
    found: bool
    status: str
    solver: str
    iterations: int
    solve_time: float  # [s]
    lam_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(default_factory=lambda: np.zeros(0))


class NLPSolver:
    """A CasADi NLP compiled once.

    Args:
        x: decision variables (SX/MX column).
        f: objective expression.
        g: constraint expressions (column) or ``None``.
        p: parameter symbols or ``None``.
        solver: one of :func:`available_nlp_solvers`.
        options: solver options merged over quiet defaults.
    """

    def __init__(self, x: Any, f: Any, g: Any = None, p: Any = None, solver: str = "ipopt",
                 options: dict[str, Any] | None = None) -> None:
        avail = available_nlp_solvers()
        if solver not in avail:
            raise UnknownSolverError(solver, avail, "NLP")
        if options is not None and not isinstance(options, dict):
            raise InputError(f"NLP options must be a dict, got {type(options).__name__}")
        self.solver_name = solver
        self.nx = _symbol_size(x, "x")
        self.np = _symbol_size(p, "p") if p is not None else 0
        self.ng = _symbol_size(g, "g") if g is not None else 0
        if self.nx == 0:
            raise InputError("NLP x must have at least one decision variable")
        nlp: dict[str, Any] = {"x": x, "f": f}
        if g is not None:
            nlp["g"] = g
        if p is not None:
            nlp["p"] = p
        opts = dict(_QUIET.get(solver, {}))
        opts.update(options or {})
        try:
            self._solver = ca.nlpsol(f"nlp_{solver}", solver, nlp, opts)
        except (RuntimeError, NotImplementedError, TypeError) as exc:  # CasADi: bad expression or option
            raise InputError(f"NLP set-up with '{solver}' failed: {_first_line(exc)}") from exc
        self._x = np.zeros(self.nx)
        self._lam_x = np.zeros(self.nx)
        self._lam_g = np.zeros(self.ng)
        self.solves = 0

    def _call(self, args: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        """One call of the compiled solver; a CasADi error (a plugin that throws on a failed
        factorisation or evaluation) becomes NoSolutionFound with the error chained."""
        try:
            res = self._solver(**args)
        except RuntimeError as exc:
            raise NoSolutionFound(self, None, f"CasADi error: {_first_line(exc)}", self.solver_name) from exc
        return res, self._solver.stats()

    def solve(self, x0: Any = None, p: Any = None, lbx: Any = -np.inf, ubx: Any = np.inf,
              lbg: Any = -np.inf, ubg: Any = np.inf, warm: bool = True, raise_on_fail: bool = True) -> NLPSolution:
        """Solve from ``x0`` (default: the previous solution) with parameters ``p``.

        With ``warm`` the previous multipliers seed the solver too; if that solve fails it is
        repeated once from the primal start alone.

        Raises:
            InputError: a start, parameter or bound vector that is not numeric, of the wrong size, NaN,
                or with a lower bound above its upper bound.
            NoSolutionFound: the solver failed (with the best iterate as ``.result``) unless
                ``raise_on_fail`` is False; or CasADi itself raised (always; the error chained).
        """
        x0 = self._x if x0 is None else _numeric(x0, "x0").ravel()
        if x0.shape != (self.nx,) or not np.all(np.isfinite(x0)):
            raise InputError(f"NLP x0 must be finite with shape ({self.nx},)")
        args: dict[str, Any] = {"x0": x0, **_bounds(lbx, ubx, self.nx, "x")}
        if self.ng:
            args.update(_bounds(lbg, ubg, self.ng, "g"))
        if self.np:
            pv = _numeric(p, "parameters").ravel()
            if pv.shape != (self.np,) or not np.all(np.isfinite(pv)):
                raise InputError(f"NLP parameters must be finite with shape ({self.np},)")
            args["p"] = pv
        if warm and self.solves:
            args["lam_x0"] = self._lam_x
            if self.ng:
                args["lam_g0"] = self._lam_g
        t0 = time.perf_counter()
        res, stats = self._call(args)
        if "lam_x0" in args and not stats.get("success", False):
            # multipliers from other parameters can stall an active-set QP subsolver (qrqp inside
            # sqpmethod hits its iteration limit on a singular KKT system): retry from x0 alone
            args.pop("lam_x0")
            args.pop("lam_g0", None)
            res, stats = self._call(args)
        dt = time.perf_counter() - t0
        x = np.asarray(res["x"]).ravel()
        g = np.asarray(res["g"]).ravel() if self.ng else np.zeros(0)
        found = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x)))
        sol = NLPSolution(x, float(res["f"]), g, found, str(stats.get("return_status", "")), self.solver_name,
                          int(stats.get("iter_count", -1)), dt,
                          np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel())
        self.solves += 1
        if found:
            self._x, self._lam_x = x, sol.lam_x
            if self.ng:
                self._lam_g = sol.lam_g
        elif raise_on_fail:
            raise NoSolutionFound(self, sol, sol.status, self.solver_name)
        return sol
