"""Wall time of the Table II reproduction against the robot time it simulates (issue target: 6000 s of
robot time — 30 targets × 4 presets × (30 s + 20 s) — in ≤ 60 s on 2 cores, ≥ 100× real time).

Runs ``qpsoft table2`` with ``--targets N --workers W`` into a temporary folder and reports its wall
time (the whole command: target sampling, the settle at the initial pose, the trials, the report),
the robot time of its trials and their ratio. ``--baseline TREE`` times the same command with the
``qpsoft`` of another checkout (a ``git worktree`` of the old commit) in the same run, first, so both
figures come from one machine at one time::

    python benchmarks/bench_table2.py [--targets 4] [--workers 2] [--baseline TREE] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PRESETS = 4
REGULATION_S, RETURN_S = 30.0, 20.0  # the protocol's (paper: 30 s, and 20 s back to the start)


def time_table2(tree: Path, targets: int, workers: int, seed: int) -> dict[str, float]:
    """Wall time [s] of ``qpsoft table2`` run with the package of ``tree`` in a child process."""
    env = dict(os.environ, PYTHONPATH=str(tree.resolve()))
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "qpsoft", "table2", "--targets", str(targets), "--workers", str(workers),
               "--seed", str(seed), "--no-progress", "--out", str(Path(tmp) / "t2")]
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=tree)
        wall = time.perf_counter() - t0
    robot = targets * PRESETS * (REGULATION_S + RETURN_S)
    return {"wall_s": wall, "robot_s": robot, "real_time_factor": robot / wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=4, help="targets (paper: 30)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--baseline", type=Path, help="a checkout of the old code to time in the same run")
    ap.add_argument("--out", type=Path, help="write the JSON record here")
    a = ap.parse_args()
    here = Path(__file__).resolve().parents[1]
    record: dict = {"targets": a.targets, "workers": a.workers, "seed": a.seed}
    rows = ([("baseline", a.baseline)] if a.baseline else []) + [("this", here)]
    print(f"{'code':9s} {'targets':>7s} {'workers':>7s} {'robot [s]':>10s} {'wall [s]':>9s} {'RTF':>7s}")
    for label, tree in rows:
        r = time_table2(tree, a.targets, a.workers, a.seed)
        record[label] = r
        print(f"{label:9s} {a.targets:7d} {a.workers:7d} {r['robot_s']:10.0f} {r['wall_s']:9.1f} "
              f"{r['real_time_factor']:7.1f}")
    if a.baseline:
        record["speedup"] = record["baseline"]["wall_s"] / record["this"]["wall_s"]
        print(f"speedup over the baseline: {record['speedup']:.2f}x")
    if a.out:
        a.out.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
