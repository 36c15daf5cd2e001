"""Wall time of the Table II reproduction against the robot time it simulates (issue target: 6000 s of
robot time — 30 targets × 4 presets × (30 s + 20 s) — in ≤ 60 s on 2 cores, ≥ 100× real time).

Runs ``qpsoft table2`` with ``--targets N --workers W`` into a temporary folder and reports its wall
time (the whole command: target sampling, the settle at the initial pose, the trials, the report),
the robot time of its trials and their ratio, and the CPU time of the command and its workers
(core-seconds, steadier than the wall time on a machine that other jobs load). ``--baseline TREE`` times the same command with the
``qpsoft`` of another checkout (a ``git worktree`` of the old commit) in the same run, first, so both
figures come from one machine at one time::

    python benchmarks/bench_table2.py [--targets 4] [--workers 2] [--baseline TREE] [--repeat 1] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from qpsoft.experiments.tuning import TUNING_SEED

PRESETS = 4
REGULATION_S, RETURN_S = 30.0, 20.0  # the protocol's (paper: 30 s, and 20 s back to the start)


def time_table2(tree: Path, targets: int, workers: int, seed: int) -> dict[str, float]:
    """Wall time [s] of ``qpsoft table2`` run with the package of ``tree`` in a child process."""
    env = dict(os.environ, PYTHONPATH=str(tree.resolve()))
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "qpsoft", "table2", "--targets", str(targets), "--workers", str(workers),
               "--seed", str(seed), "--no-progress", "--out", str(Path(tmp) / "t2")]
        u0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=tree)
        wall = time.perf_counter() - t0
        u1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    # core-seconds of the command and every process it waited for (its Dask workers): on a machine
    # that other jobs load, a steadier figure than the wall time
    cpu = (u1.ru_utime - u0.ru_utime) + (u1.ru_stime - u0.ru_stime)
    robot = targets * PRESETS * (REGULATION_S + RETURN_S)
    return {"wall_s": wall, "cpu_s": cpu, "robot_s": robot, "real_time_factor": robot / wall,
            "robot_s_per_cpu_s": robot / cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=4, help="targets (paper: 30)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=TUNING_SEED,
                    help="base seed (default: the tuning seed, so that timing evaluates nothing)")
    ap.add_argument("--baseline", type=Path, help="a checkout of the old code to time in the same run")
    ap.add_argument("--out", type=Path, help="write the JSON record here")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each tree, alternated; the fastest is kept")
    a = ap.parse_args()
    here = Path(__file__).resolve().parents[1]
    record: dict = {"targets": a.targets, "workers": a.workers, "seed": a.seed}
    rows = ([("baseline", a.baseline)] if a.baseline else []) + [("this", here)]
    print(f"{'code':9s} {'targets':>7s} {'workers':>7s} {'robot [s]':>10s} {'wall [s]':>9s} {'RTF':>7s} "
          f"{'CPU [s]':>8s} {'robot/CPU':>9s}")
    for _ in range(a.repeat):
        for label, tree in rows:  # alternated, so that a change of the machine's load hits both
            r = time_table2(tree, a.targets, a.workers, a.seed)
            if label not in record or r["wall_s"] < record[label]["wall_s"]:
                record[label] = r
            print(f"{label:9s} {a.targets:7d} {a.workers:7d} {r['robot_s']:10.0f} {r['wall_s']:9.1f} "
                  f"{r['real_time_factor']:7.1f} {r['cpu_s']:8.1f} {r['robot_s_per_cpu_s']:9.1f}")
    if a.baseline:
        record["speedup"] = record["baseline"]["wall_s"] / record["this"]["wall_s"]
        record["cpu_speedup"] = record["baseline"]["cpu_s"] / record["this"]["cpu_s"]
        print(f"speedup over the baseline (fastest of {a.repeat}): wall {record['speedup']:.2f}x, "
              f"CPU time {record['cpu_speedup']:.2f}x")
    if a.out:
        a.out.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
