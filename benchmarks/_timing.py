"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/<script>.py``)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any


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
