"""Reproduce Fig. 10 of seed 000: blocked-output roll torque with the end effector locked.

    python experiments/fig10.py --out results/fig10                 # (a) 4 postures, (b) 5 + 5 trials
    python experiments/fig10.py --quick --out results/fig10_quick
    python experiments/fig10.py --no-slip-release --out results/fig10_no_slip_release

Writes torque.csv, fig10.json, fig10.md (our numbers beside the paper's) and fig10.png.
The machinery is qpsoft.experiments.blocked_torque.
"""

from __future__ import annotations

import argparse
import time

from qpsoft.experiments.blocked_torque import BlockedConfig, run_fig10, write_fig10


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--betas", default="0,45,90,135", help="deflection angles [deg] of panel (a)")
    ap.add_argument("--trials", type=int, default=5, help="trials per preset in panel (b)")
    ap.add_argument("--parts", default="a,b", help="panels to run: a, b or a,b")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="results/fig10")
    ap.add_argument("--quick", action="store_true", help="β = 0 and 90 only, 2 trials in (b)")
    ap.add_argument("--no-slip-release", action="store_true",
                    help="sensitivity run with the controller's PRA slip release off")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    betas = (0.0, 90.0) if a.quick else tuple(float(b) for b in a.betas.split(","))
    cfg = BlockedConfig(betas_deg=betas, n_trials=2 if a.quick else a.trials, seed=a.seed,
                        slip_release=not a.no_slip_release)
    tic = time.perf_counter()
    result = run_fig10(cfg, workers=a.workers, progress=not a.no_progress, parts=tuple(a.parts.split(",")))
    paths = write_fig10(result, a.out)
    print(paths["md"].read_text(encoding="utf-8"))
    print(f"{len(result.trials)} tests in {time.perf_counter() - tic:.0f} s; wrote {', '.join(str(p) for p in paths.values())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
