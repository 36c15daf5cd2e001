"""What the default cycle's QP solves cost on their own: a floor under any speed-up of the rest.

The default ``qpsoft`` cycle solves one DAQP problem per bounded IK iteration (Eq. 9 with limits)
and one for the arm's pressure allocation. :func:`qp_floor` records every problem that reaches
``daqp.solve`` while the default configuration regulates the benchmark's target, then times each
problem again alone (the fastest of a few calls, so the figure is a floor). With everything but the
QPs free, the cycle could be no faster than this: ``paper-faithful median / QP time per cycle`` is
the highest default / paper-faithful ratio the QPs, as solved now, allow. The compiled model calls
of the same cycles (FK, J_c and the matrices of each step, :class:`~qpsoft.compiled.FastFunction`)
are counted too and priced at the machine's FK + J_c unit, the cheapest of them, and again at their
own generated code's time (each call evaluated again alone at its recorded input, a trivial
compiled call's overhead taken off): QPs plus model calls are what a cycle with no Python in it at all
would still cost.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Callable

import casadi as ca
import daqp
import numpy as np

from qpsoft.compiled import BACKEND_COMPILED, FastFunction
from qpsoft.control import SoftArmController

from _compiled_qp import compiled_solve_times
from _timing import fastest_call_s

Problem = tuple[np.ndarray, ...]
INF = 1e29  # DAQP's absent bounds are ±1e30 (or ±inf)


def record_problems(run: Callable[[], Any], scope: tuple[type, str] = (SoftArmController, "step"),
                    inputs: list[tuple[FastFunction, np.ndarray]] | None = None) -> tuple[list[Problem], int]:
    """Every (H, f, A, b_upper[, b_lower[, sense]]) that reaches ``daqp.solve`` inside the method
    ``scope`` (class, name; default ``SoftArmController.step``) during ``run()``, as it was passed
    (copies, before the solver writes its working set into ``sense``), and the number of compiled
    calls (:class:`~qpsoft.compiled.FastFunction` evaluations) made there; the plant's are not counted.
    ``inputs``, when given, receives each of those calls as (function, a copy of its input)."""
    owner, name = scope
    solve, evaluate, call, step = daqp.solve, FastFunction.evaluate, FastFunction.__call__, getattr(owner, name)
    seen: list[Problem] = []
    calls, inside = [0], [False]

    def spy(*args: Any, **kwargs: Any) -> Any:  # daqp.solve(H, f, A, bu[, bl[, sense]], ...)
        if inside[0]:
            seen.append(tuple(np.array(a, copy=True) for a in args[:6]))
        return solve(*args, **kwargs)

    def counted(method: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
        def wrapper(self: FastFunction, *args: Any) -> np.ndarray:
            calls[0] += inside[0]
            if inside[0] and inputs is not None:  # __call__(x) or evaluate() of the input buffer
                inputs.append((self, np.array(args[0] if args else self.input, dtype=float, copy=True)))
            return method(self, *args)
        return wrapper

    def scoped(self: Any, *args: Any) -> Any:
        inside[0] = True
        try:
            return step(self, *args)
        finally:
            inside[0] = False

    daqp.solve = spy
    setattr(owner, name, scoped)
    FastFunction.evaluate, FastFunction.__call__ = counted(evaluate), counted(call)
    try:
        run()
    finally:
        daqp.solve = solve
        setattr(owner, name, step)
        FastFunction.evaluate, FastFunction.__call__ = evaluate, call
    return seen, calls[0]


def solve_time_s(problem: Problem, repeat: int) -> float:
    """The fastest of ``repeat`` ``daqp.solve`` calls on one recorded problem [s] (a fresh copy of its
    ``sense``, which the solver overwrites, for each)."""
    return fastest_call_s(daqp.solve, repeat, lambda: problem[:5] + tuple(a.copy() for a in problem[5:]))


def evaluate_time_s(f: FastFunction, x: np.ndarray, repeat: int) -> float:
    """The fastest of ``repeat`` evaluations of ``f`` at ``x`` [s]."""
    f.input[:] = x
    return fastest_call_s(f.evaluate, repeat)


def generated_code_ms(inputs: list[tuple[FastFunction, np.ndarray]], cycles: int, repeat: int = 5) -> float:
    """The recorded compiled calls' own time per cycle [ms]: each call evaluated again alone at its
    recorded input (the fastest of ``repeat``), less a trivial compiled function's evaluation (the
    call's overhead from Python and the clock's), summed and divided by ``cycles``; NaN when the
    functions are not compiled."""
    if not inputs:
        return 0.0
    if any(f.backend != BACKEND_COMPILED for f, _ in inputs):
        return float("nan")
    x = ca.SX.sym("x", 1)
    trivial = FastFunction(ca.Function("floor_trivial_call", [x], [2.0 * x]))
    overhead = evaluate_time_s(trivial, np.ones(1), 1000)
    total = sum(max(evaluate_time_s(f, z, repeat) - overhead, 0.0) for f, z in inputs)
    return total / cycles * 1e3


def unpack(problem: Problem) -> dict[str, np.ndarray]:
    """A recorded DAQP problem (H, f, A, b_upper, b_lower[, sense]) as min ½xᵀHx + fᵀx s.t.
    x_l ≤ x ≤ x_u, r_l ≤ A x ≤ r_u (the first n bounds of DAQP's are the variables')."""
    H, f, A, bu = problem[:4]
    bl = problem[4] if len(problem) > 4 else np.full(bu.size, -np.inf)
    n = H.shape[0]
    if bu.size == A.shape[0]:  # no simple bounds
        x_l, x_u, r_l, r_u = np.full(n, -np.inf), np.full(n, np.inf), bl, bu
    else:
        x_l, x_u, r_l, r_u = bl[:n], bu[:n], bl[n:], bu[n:]
    clean = [np.where(v >= INF, np.inf, np.where(v <= -INF, -np.inf, v)).astype(float) for v in (x_l, x_u, r_l, r_u)]
    return {"H": np.asarray(H, float), "f": np.asarray(f, float), "A": np.asarray(A, float),
            "x_l": clean[0], "x_u": clean[1], "r_l": clean[2], "r_u": clean[3]}


def violation(p: dict[str, np.ndarray], x: np.ndarray) -> float:
    """Largest violation of the bounds and rows at x (inf for a non-finite x)."""
    if x is None or not np.all(np.isfinite(x)):
        return float("inf")
    Ax = p["A"] @ x
    parts = [p["x_l"] - x, x - p["x_u"], p["r_l"] - Ax, Ax - p["r_u"], np.zeros(1)]
    return float(max(np.max(v[np.isfinite(v)], initial=0.0) for v in parts))


def unconstrained_feasible(problem: Problem, tol: float = 1e-9) -> bool:
    """Whether the QP's unconstrained minimiser x = −H⁻¹ f satisfies its bounds and rows (then it is
    the QP's solution and a solver could be skipped)."""
    p = unpack(problem)
    return violation(p, np.linalg.solve(p["H"], -p["f"])) <= tol


def qp_floor(run: Callable[[], Any], cycles: int, paper_faithful_ms: float, unit_us: float,
             repeat: int = 5, scope: tuple[type, str] = (SoftArmController, "step"),
             compiled: bool = True) -> dict[str, Any]:
    """The QP solves of ``run()`` (``cycles`` control cycles): how many per cycle, their sizes
    (variables, constraint rows besides the variables' bounds), their time per cycle [ms] and the
    ratio ceiling they set against the paper-faithful median cycle ``paper_faithful_ms``; then the
    same with the compiled calls per cycle added at ``unit_us`` [µs] each (both counted inside
    ``scope``, see :func:`record_problems`); with ``compiled``, the same QPs solved in generated C
    code (:mod:`_compiled_qp`; NaN where that cannot be built) with the model calls added."""
    inputs: list[tuple[FastFunction, np.ndarray]] = []
    problems, calls = record_problems(run, scope, inputs)
    model_c_ms = generated_code_ms(inputs, cycles, repeat) if compiled else float("nan")
    times = np.array([solve_time_s(p, repeat) for p in problems]) if problems else np.zeros(0)
    qp_ms = float(times.sum() / cycles * 1e3)
    model_ms = calls / cycles * unit_us * 1e-3
    sizes = Counter(f"{p[0].shape[0]} variables, {p[2].shape[0]} rows" for p in problems)
    in_c = compiled_solve_times(problems, repeat) if compiled else None
    c_ms = float(in_c.sum() / cycles * 1e3) if in_c is not None else float("nan")
    free = Counter(f"{p[0].shape[0]} variables, {p[2].shape[0]} rows" for p in problems if unconstrained_feasible(p))
    return {
        "unconstrained_step_feasible": {k: free.get(k, 0) for k in sizes},
        "compiled_qp_ms_per_cycle": c_ms,
        "ceiling_compiled_qp_with_model_calls": paper_faithful_ms / (c_ms + model_ms) if in_c is not None
        else float("nan"),
        "solves_per_cycle": len(problems) / cycles,
        "sizes": dict(sizes),
        "median_solve_us": float(np.median(times) * 1e6) if times.size else float("nan"),
        "qp_ms_per_cycle": qp_ms,
        "ceiling_vs_paper_faithful": paper_faithful_ms / qp_ms if qp_ms > 0 else float("inf"),
        "compiled_calls_per_cycle": calls / cycles,
        "qp_and_model_ms_per_cycle": qp_ms + model_ms,
        "ceiling_with_model_calls": paper_faithful_ms / (qp_ms + model_ms) if qp_ms + model_ms > 0 else float("inf"),
        # the model calls' own generated code, without the call from Python: what a cycle written
        # wholly in generated code would still spend on them
        "model_calls_c_ms_per_cycle": model_c_ms,
        "ceiling_qp_and_model_c": paper_faithful_ms / (qp_ms + model_c_ms) if qp_ms + model_c_ms > 0
        else float("inf"),
    }


def print_floor(floor: dict[str, Any], default_ms: float) -> None:
    """The floor as two lines under the benchmark's table."""
    sizes = "; ".join(f"{n} of {k}, {floor['unconstrained_step_feasible'][k]} of them with a feasible "
                      f"unconstrained minimiser" for k, n in floor["sizes"].items())
    print(f"default cycle's QP solves alone: {floor['solves_per_cycle']:.2f} per cycle ({sizes}), median "
          f"{floor['median_solve_us']:.1f} us each, {floor['qp_ms_per_cycle']:.3f} ms per cycle "
          f"({100 * floor['qp_ms_per_cycle'] / default_ms:.0f}% of the default median)")
    print(f"  with everything but these QPs free, default / paper-faithful could reach at most "
          f"{floor['ceiling_vs_paper_faithful']:.0f}x; with its {floor['compiled_calls_per_cycle']:.1f} compiled "
          f"model calls per cycle too (at the FK + J_c unit), {floor['qp_and_model_ms_per_cycle']:.3f} ms: at most "
          f"{floor['ceiling_with_model_calls']:.0f}x")
    if floor["model_calls_c_ms_per_cycle"] == floor["model_calls_c_ms_per_cycle"]:
        print(f"  the model calls' own generated code (a trivial compiled call's overhead taken off): "
              f"{floor['model_calls_c_ms_per_cycle']:.3f} ms per cycle; with the QPs, at most "
              f"{floor['ceiling_qp_and_model_c']:.0f}x")
    if floor["compiled_qp_ms_per_cycle"] == floor["compiled_qp_ms_per_cycle"]:
        print(f"  the same QPs solved inside generated C code: {floor['compiled_qp_ms_per_cycle']:.3f} ms per cycle; "
              f"with the model calls, at most {floor['ceiling_compiled_qp_with_model_calls']:.0f}x")
