"""What the default cycle's QP solves cost on their own: a floor under any speed-up of the rest.

The default ``qpsoft`` cycle solves one DAQP problem per bounded IK iteration (Eq. 9 with limits)
and one for the arm's pressure allocation. :func:`qp_floor` records every problem that reaches
``daqp.solve`` while the default configuration regulates the benchmark's target, then times each
problem again alone (the fastest of a few calls, so the figure is a floor). With everything but the
QPs free, the cycle could be no faster than this: ``paper-faithful median / QP time per cycle`` is
the highest default / paper-faithful ratio the QPs, as solved now, allow.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any, Callable

import daqp
import numpy as np

Problem = tuple[np.ndarray, ...]


def record_problems(run: Callable[[], Any]) -> list[Problem]:
    """Every (H, f, A, b_upper, b_lower, sense) that reaches ``daqp.solve`` during ``run()``, as it
    was passed (copies, before the solver writes its working set into ``sense``)."""
    solve = daqp.solve
    seen: list[Problem] = []

    def spy(H, f, A, bu, bl, sense, *args, **kwargs):  # noqa: ANN001, ANN202 - daqp's own signature
        seen.append(tuple(np.array(a, copy=True) for a in (H, f, A, bu, bl, sense)))
        return solve(H, f, A, bu, bl, sense, *args, **kwargs)

    daqp.solve = spy
    try:
        run()
    finally:
        daqp.solve = solve
    return seen


def solve_time_s(problem: Problem, repeat: int) -> float:
    """The fastest of ``repeat`` ``daqp.solve`` calls on one recorded problem [s]."""
    H, f, A, bu, bl, sense = problem
    best = float("inf")
    for _ in range(repeat):
        s = sense.copy()
        t0 = time.perf_counter()
        daqp.solve(H, f, A, bu, bl, s)
        best = min(best, time.perf_counter() - t0)
    return best


def qp_floor(run: Callable[[], Any], cycles: int, paper_faithful_ms: float, repeat: int = 5) -> dict[str, Any]:
    """The QP solves of ``run()`` (``cycles`` control cycles): how many per cycle, their sizes
    (variables, constraint rows besides the variables' bounds), their time per cycle [ms] and the ratio ceiling they set against the
    paper-faithful median cycle ``paper_faithful_ms``."""
    problems = record_problems(run)
    times = np.array([solve_time_s(p, repeat) for p in problems]) if problems else np.zeros(0)
    qp_ms = float(times.sum() / cycles * 1e3)
    sizes = Counter(f"{p[0].shape[0]} variables, {p[2].shape[0]} rows" for p in problems)
    return {
        "solves_per_cycle": len(problems) / cycles,
        "sizes": dict(sizes),
        "median_solve_us": float(np.median(times) * 1e6) if times.size else float("nan"),
        "qp_ms_per_cycle": qp_ms,
        "ceiling_vs_paper_faithful": paper_faithful_ms / qp_ms if qp_ms > 0 else float("inf"),
    }


def print_floor(floor: dict[str, Any], default_ms: float) -> None:
    """The floor as two lines under the benchmark's table."""
    sizes = "; ".join(f"{n} of {k}" for k, n in floor["sizes"].items())
    print(f"default cycle's QP solves alone: {floor['solves_per_cycle']:.2f} per cycle ({sizes}), median "
          f"{floor['median_solve_us']:.1f} us each, {floor['qp_ms_per_cycle']:.3f} ms per cycle "
          f"({100 * floor['qp_ms_per_cycle'] / default_ms:.0f}% of the default median)")
    print(f"  with everything but these QPs free, default / paper-faithful could reach at most "
          f"{floor['ceiling_vs_paper_faithful']:.0f}x")
