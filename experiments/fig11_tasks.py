"""The three roll-critical tasks of seed 000, Fig. 11, in simulation: door handle, lightbulb, pouring.

    python experiments/fig11_tasks.py --out results/fig11_tasks
    python experiments/fig11_tasks.py --quick --out results/fig11_tasks_quick

Writes traces.csv, tasks.json, tasks.md (measured beside what the paper shows) and fig11_tasks.png.
The machinery is qpsoft.experiments.tasks.
"""

from __future__ import annotations

import argparse
import time

from qpsoft.experiments.tasks import TASKS, TaskConfig, run_tasks, write_tasks


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default=",".join(TASKS), help="comma-separated: door, lightbulb, pouring")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="results/fig11_tasks")
    ap.add_argument("--quick", action="store_true",
                    help="short versions: 30° door turn, 300° bulb roll, 45° pour, shorter holds")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    cfg = (TaskConfig(seed=a.seed, turn_deg=30.0, bulb_total_deg=300.0, pour_deg=45.0, hold_s=2.0,
                      translate_s=12.0, settle_s=30.0) if a.quick else TaskConfig(seed=a.seed))
    tic = time.perf_counter()
    results = run_tasks(cfg, tuple(a.tasks.split(",")), workers=a.workers, progress=not a.no_progress)
    paths = write_tasks(cfg, results, a.out)
    print(paths["md"].read_text(encoding="utf-8"))
    print(f"{len(results)} tasks in {time.perf_counter() - tic:.0f} s; wrote {', '.join(str(p) for p in paths.values())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
