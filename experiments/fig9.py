"""Reproduce Fig. 9 of seed 000: a time-indexed 180° tool roll with the other five DoFs regulated.

    python experiments/fig9.py --out results/fig9
    python experiments/fig9.py --quick --out results/fig9_quick

Writes trace.csv, fig9.json, fig9.md (our numbers beside the paper's) and fig9.png.
The machinery is qpsoft.experiments.roll.
"""

from __future__ import annotations

import argparse
import time

from qpsoft.experiments.roll import RollConfig, run_fig9, write_fig9


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=3, help="sweeps (noise seeds)")
    ap.add_argument("--from-deg", type=float, default=-90.0, help="roll at the start of the sweep [deg]")
    ap.add_argument("--to-deg", type=float, default=90.0, help="roll at the end of the sweep [deg]")
    ap.add_argument("--rate", type=float, default=3.0, help="roll rate [deg/s]")
    ap.add_argument("--step", type=float, default=6.0, help="roll goal step [deg]")
    ap.add_argument("--preset", default="full")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="results/fig9")
    ap.add_argument("--quick", action="store_true", help="one 60° sweep at 6°/s")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.quick:
        cfg = RollConfig(phi_from_deg=-30.0, phi_to_deg=30.0, rate_deg_s=6.0, n_trials=1, hold_s=2.0, seed=a.seed,
                         preset=a.preset, settle_s=30.0)
    else:
        cfg = RollConfig(phi_from_deg=a.from_deg, phi_to_deg=a.to_deg, rate_deg_s=a.rate, step_deg=a.step,
                         n_trials=a.trials, seed=a.seed, preset=a.preset)
    tic = time.perf_counter()
    result = run_fig9(cfg, workers=a.workers, progress=not a.no_progress)
    paths = write_fig9(result, a.out)
    print(paths["md"].read_text(encoding="utf-8"))
    print(f"{len(result.trials)} sweeps in {time.perf_counter() - tic:.0f} s; wrote {', '.join(str(p) for p in paths.values())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
