"""Speed of the System S plant: 30 s of simulated time under a 10 Hz command stream.

Prints wall time, real-time factor and Newton iterations per arm-equilibrium solve for the default
plant (valves + PRA at the integration rate, arm equilibrium at the 60 Hz frame rate) in its free,
payload and locked-end modes, and for the nominal plant. Target (issue 13): the default plant at
≥ 200× real time free and ≥ 50× locked.

    python benchmarks/bench_plant.py [--seconds 30] [--seed 0] [--repeat 1] [--out FILE] [--baseline TREE]

``--out`` writes JSON with ``real_time_factor.free`` / ``.locked`` and their wall seconds;
``--baseline TREE`` also times the free and locked rows with the ``qpsoft`` of another checkout (a
``git worktree`` of the old commit) in a child process of the same run, alternating with this tree's
rows round by round (``--repeat`` rounds, the fastest kept), so both figures come from one machine at
one time, and adds ``baseline`` and ``speedup`` to the JSON. Each row also reports the CPU time of
the process (``cpu_time_factor``: simulated seconds per CPU second), steadier under load.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from qpsoft.sim.hpn_plant import make_plant

from _timing import run_in_tree

BAR = 1e5


def command_stream(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Slow sweeps through the chamber range on every segment and a PRA roll back and forth."""
    phase = np.arange(16) * np.pi / 8
    arm = 1.5 * BAR * (1.0 + 0.8 * np.sin(2 * np.pi * 0.05 * t + phase))
    dp = 0.3e6 * np.sin(2 * np.pi * 0.1 * t)
    pra = np.array([0.225e6 + dp / 2, 0.225e6 - dp / 2])
    return arm, pra


def run(seconds: float, seed: int, kind: str, mode: str) -> dict[str, float]:
    plant = make_plant(kind, seed=seed)
    if mode == "payload 0.5 kg":
        plant.set_payload(0.5)
    if mode == "locked end":
        plant.lock_end()
    if hasattr(plant, "newton_log"):
        plant.newton_log.clear()
    period = 0.1
    steps = round(seconds / period)
    c0, t0 = time.process_time(), time.perf_counter()
    for k in range(steps):
        plant.measure()
        plant.command(*command_stream(k * period))
        plant.advance(period)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    its = np.array(getattr(plant, "newton_log", []), dtype=float)  # the nominal plant solves nothing
    return {"wall": wall, "rtf": seconds / wall, "cpu": cpu, "rtf_cpu": seconds / cpu, "solves": len(its),
            "it_mean": its.mean() if its.size else float("nan"), "it_max": its.max() if its.size else float("nan")}


ROWS = [("default", "free"), ("default", "payload 0.5 kg"), ("default", "locked end"), ("nominal", "free")]
KEY_ROWS = {"free": ("default", "free"), "locked": ("default", "locked end")}  # the issue's two figures


def summary(results: dict[tuple[str, str], dict[str, float]], seconds: float) -> dict:
    """The JSON record: real-time factors and wall seconds of the free and locked default plant."""
    rows = {key: results[row] for key, row in KEY_ROWS.items() if row in results}
    return {"sim_seconds": seconds,
            "real_time_factor": {key: r["rtf"] for key, r in rows.items()},
            "wall_s": {key: r["wall"] for key, r in rows.items()},
            # simulated seconds per CPU second of this process: steadier on a machine other jobs load
            "cpu_time_factor": {key: r["rtf_cpu"] for key, r in rows.items()},
            "newton_iterations_per_solve": {key: r["it_mean"] for key, r in rows.items()}}


def time_baseline(tree: str, seconds: float, seed: int, repeat: int) -> dict:
    """The free and locked rows timed with the ``qpsoft`` of checkout ``tree`` (a child process)."""
    return run_in_tree(__file__, tree, ["--seconds", str(seconds), "--seed", str(seed), "--repeat", str(repeat),
                                        "--key-rows-only"])


def print_row(label: str, kind: str, mode: str, seconds: float, r: dict[str, float]) -> None:
    print(f"{label:9s} {kind:8s} {mode:15s} {seconds:8.1f} {r['wall']:9.3f} {r['rtf']:7.1f} {r['rtf_cpu']:8.1f} "
          f"{r['solves']:7d} {r['it_mean']:16.2f} {r['it_max']:4.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="write the JSON record here")
    ap.add_argument("--baseline", help="a checkout of the old code to time in the same run")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time each row this many times and keep the fastest (a loaded machine)")
    ap.add_argument("--key-rows-only", action="store_true", help=argparse.SUPPRESS)  # the baseline child
    args = ap.parse_args()
    rows = list(KEY_ROWS.values()) if args.key_rows_only else ROWS
    print(f"{'code':9s} {'plant':8s} {'mode':15s} {'sim [s]':>8s} {'wall [s]':>9s} {'RTF':>7s} {'RTF cpu':>8s} "
          f"{'solves':>7s} {'Newton it/solve':>16s} {'max':>4s}")
    results: dict = {}
    baseline = None
    # with a baseline, its child and this tree's rows alternate round by round (the fastest of each
    # kept), so that a change of the machine's load during the run hits both
    rounds, inner = (args.repeat, 1) if args.baseline else (1, args.repeat)
    for _ in range(rounds):
        if args.baseline:
            b = time_baseline(args.baseline, args.seconds, args.seed, 1)
            if baseline is None or all(b["wall_s"][k] < baseline["wall_s"][k] for k in KEY_ROWS):
                baseline = b
        for kind, mode in rows:
            r = min((run(args.seconds, args.seed, kind, mode) for _ in range(inner)), key=lambda r: r["wall"])
            if (kind, mode) not in results or r["wall"] < results[kind, mode]["wall"]:
                results[kind, mode] = r
    for kind, mode in rows:
        print_row("this", kind, mode, args.seconds, results[kind, mode])
    record = summary(results, args.seconds)
    record["repeat"] = args.repeat
    if baseline is not None:
        for key, (kind, mode) in KEY_ROWS.items():
            b = {"wall": baseline["wall_s"][key], "rtf": baseline["real_time_factor"][key],
                 "rtf_cpu": baseline.get("cpu_time_factor", {}).get(key, float("nan")), "solves": -1,
                 "it_mean": baseline["newton_iterations_per_solve"][key], "it_max": float("nan")}
            print_row("baseline", kind, mode, args.seconds, b)
        record["baseline"] = baseline
        record["speedup"] = {key: record["real_time_factor"][key] / baseline["real_time_factor"][key]
                             for key in KEY_ROWS}
        print("speedup over the baseline: " + ", ".join(f"{k} {v:.2f}x" for k, v in record["speedup"].items()))
        if "cpu_time_factor" in baseline:
            record["cpu_speedup"] = {key: record["cpu_time_factor"][key] / baseline["cpu_time_factor"][key]
                                     for key in KEY_ROWS}
            print("CPU-time speedup: " + ", ".join(f"{k} {v:.2f}x" for k, v in record["cpu_speedup"].items()))
    if args.out is not None:
        args.out.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
