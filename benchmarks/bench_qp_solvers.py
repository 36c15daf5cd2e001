"""The default cycle's own QPs solved by every dense QP solver at hand: is any cheaper than DAQP?

The QP floor of ``bench_control.py`` (``_qp_floor.py``) says that the default ``qpsoft`` cycle's
DAQP solves alone cap its speed-up over the paper-faithful cycle. This benchmark records the same
problems (the bounded global IK's steps, Eq. 9 with limits, and the arm allocation, Eq. 12, while
the default configuration regulates the benchmark's target) and times each of them, alone, through
each installed solver's own interface: DAQP (dual active set, the default), quadprog
(Goldfarb–Idnani dual active set), ProxQP (dense proximal augmented Lagrangian), PIQP (dense
proximal interior point) and OSQP (ADMM). quadprog and PIQP are not dependencies of qpsoft
(``pip install quadprog piqp`` adds them); a solver that is not installed is reported as such.

Each problem is converted to the solver's form before the clock starts (the conversion is not
counted, for any solver), then solved ``--repeat`` times and the fastest call kept, so every
figure is a floor. Where a solver takes a tolerance it is asked for ``--tol``/100 (absolute):
ProxQP and OSQP, first-order and proximal methods, need many iterations for that on the
allocation problems, whose variables are pressures in Pa. OSQP and PIQP are set up and solved inside the timed call, since every problem
brings new matrices. A solution counts as agreeing with DAQP's when it satisfies the problem's
bounds and rows to ``--tol`` and its objective is within ``--tol`` of DAQP's (relative, floored
at 1)::

    python benchmarks/bench_qp_solvers.py [--cycles 100] [--seed 0] [--repeat 5] [--out FILE]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path
from typing import Any, Callable

import numpy as np

from qpsoft.control.controller import SolverConfig
from qpsoft.robots.hpn import HPNArm

from _qp_floor import Problem, record_problems, unpack, violation
from _timing import fastest_call_s
from bench_control import settle, time_config

SOLVERS = ("daqp", "quadprog", "proxqp", "piqp", "osqp")
MODULES = {"daqp": "daqp", "quadprog": "quadprog", "proxqp": "proxsuite", "piqp": "piqp", "osqp": "osqp"}


def objective(p: dict[str, np.ndarray], x: np.ndarray) -> float:
    """½ xᵀ H x + fᵀ x."""
    return float(0.5 * x @ p["H"] @ x + p["f"] @ x)


def agrees(p: dict[str, np.ndarray], x: np.ndarray, x_ref: np.ndarray, tol: float) -> bool:
    """x solves the problem as well as DAQP's x_ref: feasible to ``tol`` and its objective within ``tol``
    (relative, floored at 1). H = J̃ᵀJ̃ + μI is nearly singular off the task's six directions, so
    solvers may return steps that differ there by more than ``tol`` at the same objective."""
    f, f_ref = objective(p, x), objective(p, x_ref)
    return violation(p, x) <= tol and abs(f - f_ref) <= tol * max(1.0, abs(f_ref))


def prepare_daqp(p: dict[str, np.ndarray], problem: Problem) -> Callable[[], np.ndarray]:
    import daqp

    args = problem[:5]
    sense = problem[5] if len(problem) > 5 else np.zeros(problem[3].size, dtype=np.int32)

    def solve() -> np.ndarray:
        return daqp.solve(*args, sense.copy())[0]
    return solve


def prepare_quadprog(p: dict[str, np.ndarray], problem: Problem) -> Callable[[], np.ndarray]:
    import quadprog

    n = p["H"].shape[0]
    eye = np.eye(n)
    eq = np.isfinite(p["x_l"]) & (p["x_l"] == p["x_u"])  # a fixed coordinate: an equality
    rows: list[np.ndarray] = [eye[eq]]
    rhs: list[np.ndarray] = [p["x_l"][eq]]
    for M, lo, hi, skip in ((eye, p["x_l"], p["x_u"], eq), (p["A"], p["r_l"], p["r_u"], None)):
        keep = np.ones(M.shape[0], bool) if skip is None else ~skip
        up, down = keep & np.isfinite(hi), keep & np.isfinite(lo)
        rows += [-M[up], M[down]]  # quadprog: Cᵀx ≥ b
        rhs += [-hi[up], lo[down]]
    C, b, meq = np.ascontiguousarray(np.vstack(rows).T), np.concatenate(rhs), int(eq.sum())
    G, a = p["H"], -p["f"]

    def solve() -> np.ndarray:
        return quadprog.solve_qp(G, a, C, b, meq)[0]
    return solve


def prepare_proxqp(p: dict[str, np.ndarray], problem: Problem, tol: float) -> Callable[[], np.ndarray]:
    from proxsuite import proxqp

    big = 1e20  # ProxQP's stand-in for infinity
    box = [np.clip(v, -big, big) for v in (p["x_l"], p["x_u"])]
    rows = [np.clip(v, -big, big) for v in (p["r_l"], p["r_u"])]
    H, f, A = p["H"], p["f"], np.ascontiguousarray(p["A"])

    def solve() -> np.ndarray:
        return proxqp.dense.solve(H, f, A=None, b=None, C=A, l=rows[0], u=rows[1], l_box=box[0], u_box=box[1],
                                  eps_abs=tol * 1e-2, eps_rel=0.0).x
    return solve


def prepare_piqp(p: dict[str, np.ndarray], problem: Problem, tol: float) -> Callable[[], np.ndarray]:
    import piqp

    H, f = np.asfortranarray(p["H"]), p["f"]
    G = np.asfortranarray(p["A"])

    def solve() -> np.ndarray:
        s = piqp.DenseSolver()
        s.settings.eps_abs, s.settings.eps_rel = tol * 1e-2, 0.0
        s.setup(H, f, None, None, G, p["r_l"], p["r_u"], p["x_l"], p["x_u"])
        s.solve()
        return np.array(s.result.x)
    return solve


def prepare_osqp(p: dict[str, np.ndarray], problem: Problem, tol: float) -> Callable[[], np.ndarray]:
    import osqp
    from scipy import sparse

    n = p["H"].shape[0]
    P = sparse.csc_matrix(np.triu(p["H"]))
    A = sparse.csc_matrix(np.vstack([np.eye(n), p["A"]]))
    lo, hi = np.concatenate([p["x_l"], p["r_l"]]), np.concatenate([p["x_u"], p["r_u"]])

    def solve() -> np.ndarray:
        s = osqp.OSQP()
        s.setup(P, p["f"], A, lo, hi, eps_abs=tol * 1e-2, eps_rel=0.0, polishing=False, verbose=False,
                max_iter=100_000)
        return np.array(s.solve().x)
    return solve


def prepare(solver: str, problem: Problem, tol: float) -> Callable[[], np.ndarray]:
    """A call that solves ``problem`` with ``solver``, everything converted beforehand."""
    p = unpack(problem)
    if solver == "daqp":
        return prepare_daqp(p, problem)
    if solver == "quadprog":
        return prepare_quadprog(p, problem)
    return {"proxqp": prepare_proxqp, "piqp": prepare_piqp, "osqp": prepare_osqp}[solver](p, problem, tol)


def fastest(call: Callable[[], np.ndarray], repeat: int) -> tuple[float, np.ndarray | None]:
    """The fastest of ``repeat`` calls [s] and the solution (NaN and None when the solver raised)."""
    try:
        x = call()
    except Exception:  # a solver's own failure (infeasible, numerical) is counted, not fatal
        return float("nan"), None
    return fastest_call_s(call, repeat), x


def kind_of(problem: Problem) -> str:
    n, m = problem[0].shape[0], problem[2].shape[0]
    return f"{n} variables, {m} rows"


def compare_solvers(problems: list[Problem], cycles: int, solvers: tuple[str, ...], repeat: int,
                    tol: float) -> dict[str, Any]:
    """Each installed solver on every recorded problem: time per solve and per cycle, agreement with DAQP."""
    reference = [fastest(prepare("daqp", pr, tol), 1)[1] for pr in problems]
    out: dict[str, Any] = {}
    for solver in solvers:
        if importlib.util.find_spec(MODULES[solver]) is None:
            out[solver] = {"installed": False}
            continue
        times, agree, by_kind = [], 0, {}
        for pr, x_ref in zip(problems, reference):
            t, x = fastest(prepare(solver, pr, tol), repeat)
            ok = x is not None and x_ref is not None and agrees(unpack(pr), x, x_ref, tol)
            agree += ok
            times.append(t)
            by_kind.setdefault(kind_of(pr), []).append(t)
        finite = [t for t in times if np.isfinite(t)]
        out[solver] = {
            "installed": True, "solved": len(finite), "agree_with_daqp": agree, "problems": len(problems),
            "median_us": float(np.median(finite) * 1e6) if finite else float("nan"),
            "per_cycle_ms": float(np.sum(finite) / cycles * 1e3),  # of the problems it solved
            "median_us_by_kind": {k: float(np.nanmedian(v) * 1e6) for k, v in sorted(by_kind.items())},
        }
    return out


def print_solvers(report: dict[str, Any]) -> None:
    kinds = sorted({k for r in report["solvers"].values() if r.get("installed") for k in r["median_us_by_kind"]})
    head = f"{'solver':9s} {'median [us]':>11s} {'per cycle [ms]':>14s} {'agree':>9s}  " + "  ".join(
        f"{k:>22s}" for k in kinds)
    print(f"{report['problems']} QPs recorded in {report['cycles']} default cycles "
          f"({report['problems'] / report['cycles']:.2f} per cycle); fastest of {report['repeat']} calls each, "
          f"agreement with DAQP to {report['tol']:g}")
    print(head)
    print("(per cycle: the solves it completed; agree: solved as well as DAQP, see the module doc)")
    print("-" * len(head))
    for solver, r in report["solvers"].items():
        if not r["installed"]:
            print(f"{solver:9s} not installed")
            continue
        by = "  ".join(f"{r['median_us_by_kind'].get(k, float('nan')):22.1f}" for k in kinds)
        print(f"{solver:9s} {r['median_us']:11.1f} {r['per_cycle_ms']:14.3f} "
              f"{r['agree_with_daqp']:4d}/{r['problems']:<4d}  {by}")
    d = report["solvers"]["daqp"]
    best = min((r["per_cycle_ms"], s) for s, r in report["solvers"].items()
               if r.get("installed") and r["agree_with_daqp"] == r["problems"])
    print(f"fastest per cycle among the solvers that solved every problem as well as DAQP: {best[1]} "
          f"({best[0]:.3f} ms; DAQP {d['per_cycle_ms']:.3f} ms)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=100, help="default control cycles whose QPs are recorded")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=5, help="calls per problem and solver; the fastest is kept")
    ap.add_argument("--tol", type=float, default=1e-6, help="agreement with DAQP's solution and feasibility")
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS), choices=SOLVERS)
    ap.add_argument("--out", type=Path, help="write the JSON record here")
    a = ap.parse_args()
    arm = HPNArm.from_yaml()
    start, T_goal = settle(arm, a.seed)
    problems, _ = record_problems(lambda: time_config(arm, SolverConfig(), start, T_goal, a.cycles, a.seed))
    report = {"cycles": a.cycles, "problems": len(problems), "repeat": a.repeat, "tol": a.tol,
              "solvers": compare_solvers(problems, a.cycles, tuple(dict.fromkeys(["daqp", *a.solvers])),
                                         a.repeat, a.tol)}
    print_solvers(report)
    if a.out:
        a.out.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
