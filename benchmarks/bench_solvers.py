"""One seeded Table II target regulated with each QP solver used for both global IK and allocation.

The default plant is settled at the initial pose once (default solver, as Table II does), then the
first target of the seeded Table II sampling (``--seed``, ``--targets``) is regulated with the
``full`` preset for ``--duration`` seconds of robot time by each solver in turn. Printed per solver:
final position and orientation error, the cycles whose bounded IK or allocation QP failed (the
allocation then falls back to the pseudoinverse), and the median control-cycle wall time.

    python benchmarks/bench_solvers.py [--duration 10] [--seed 0] [--targets 4] [--solvers daqp osqp proxqp]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from qpsoft.control.controller import SolverConfig
from qpsoft.errors import QpsoftError
from qpsoft.experiments.table2 import Table2Config, run_trial, sample_targets, settle_initial_state
from qpsoft.solvers import available_qp_solvers

SOLVERS = ("daqp", "osqp", "proxqp")


def regulate(cfg: Table2Config, solver: str, init, target) -> dict[str, float | int]:
    """Final errors, failure counts and median cycle time of one solver on the target."""
    run_cfg = replace(cfg, solvers=SolverConfig(ik=f"qp:{solver}", allocation=f"qp:{solver}"))
    trial = run_trial((run_cfg, init, 0, target, "full"))
    counts = trial["flag_counts"]
    return {
        "final_mm": trial["metrics"]["final_mm"],
        "final_deg": trial["metrics"]["final_deg"],
        "alloc_fallbacks": sum(n for f, n in counts.items() if f == "allocation_qp_failed_pinv_used"),
        "ik_qp_failed": sum(n for f, n in counts.items() if f.startswith("ik_qp_failed")),
        "median_cycle_ms": trial["median_cycle_ms"],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0,
                    help="regulation time per solver [s of robot time]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--targets", type=int, default=4,
                    help="size of the Table II target sampling (the first is used)")
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS))
    args = ap.parse_args(argv)
    missing = [s for s in args.solvers if s not in available_qp_solvers()]
    if args.duration < 5.0 or args.targets < 1 or missing:
        print(f"error: need --duration >= 5, --targets >= 1 and installed solvers (missing: {missing})",
              file=sys.stderr)
        return 2
    try:
        cfg = Table2Config(n_targets=args.targets, seed=args.seed, presets=("full",),
                           regulation_s=args.duration, return_s=0.0)
        target = sample_targets(cfg).poses[0]
        init = settle_initial_state(cfg)
        rows = {s: regulate(cfg, s, init, target) for s in args.solvers}
    except QpsoftError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"Table II target 1 of seed {args.seed}, preset full, {args.duration:g} s; "
          "IK and allocation by the solver")
    print(f"{'solver':<8} {'final mm':>9} {'final deg':>9} {'alloc fallbacks':>15} {'IK QP failed':>12} "
          f"{'median cycle ms':>15}")
    for s, r in rows.items():
        print(f"{s:<8} {r['final_mm']:>9.3f} {r['final_deg']:>9.3f} {r['alloc_fallbacks']:>15d} "
              f"{r['ik_qp_failed']:>12d} {r['median_cycle_ms']:>15.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
