"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/<script>.py``)."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from collections.abc import Callable, Sequence
from typing import Any


def fastest_call_s(fn: Callable[..., Any], repeat: int, make_args: Callable[[], tuple] = tuple) -> float:
    """The fastest of ``repeat`` calls ``fn(*make_args())`` [s]; the arguments are made before each
    call, outside the clock (for a solver that overwrites one of them)."""
    best = float("inf")
    for _ in range(repeat):
        args = make_args()
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def per_call_median_us(fn: Callable[[Any], Any], args: Sequence[Any], repeat: int, inner: int = 10) -> float:
    """Median over ``repeat`` rounds of the mean time [µs] of ``inner`` calls of ``fn``, cycling over
    ``args`` (after a warm-up on the first 20)."""
    calls = list(args)
    for a in calls[:20]:
        fn(a)
    n = len(calls)
    # the arguments of each round are sliced out beforehand so the timed loop only calls fn
    batches = [[calls[(r * inner + j) % n] for j in range(inner)] for r in range(min(repeat, n))]
    rounds = []
    for r in range(repeat):
        batch = batches[r % len(batches)]
        t0 = time.perf_counter()
        for a in batch:
            fn(a)
        rounds.append((time.perf_counter() - t0) / inner)
    return 1e6 * statistics.median(rounds)


def run_in_tree(script: str, tree: str | Path, argv: Sequence[str]) -> dict[str, Any]:
    """Run benchmark ``script`` (a path) with the ``qpsoft`` of checkout ``tree`` (a ``git worktree``
    of an old commit) in a child process, with ``argv`` and ``--out FILE``; returns the JSON it wrote,
    with ``tree`` added. The child runs in this run, so both figures come from one machine at one time."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "baseline.json"
        env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
        subprocess.run([sys.executable, str(script), *argv, "--out", str(out)], env=env, check=True,
                       stdout=subprocess.DEVNULL)
        record = json.loads(out.read_text())
    record["tree"] = str(tree)
    return record
