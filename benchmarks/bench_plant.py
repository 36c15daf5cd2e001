"""Speed of the System S plant: 30 s of simulated time under a 10 Hz command stream.

Prints wall time, real-time factor and Newton iterations per arm-equilibrium solve for the default
plant (valves + PRA at the integration rate, arm equilibrium at the 60 Hz frame rate) in its free,
payload and locked-end modes, and for the nominal plant. Target (issue 3): 30 s in ≤ 2 s wall.

    python benchmarks/bench_plant.py [--seconds 30] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from qpsoft.sim.hpn_plant import make_plant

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
    t0 = time.perf_counter()
    for k in range(steps):
        plant.measure()
        plant.command(*command_stream(k * period))
        plant.advance(period)
    wall = time.perf_counter() - t0
    its = np.array(getattr(plant, "newton_log", []), dtype=float)  # the nominal plant solves nothing
    return {"wall": wall, "rtf": seconds / wall, "solves": len(its),
            "it_mean": its.mean() if its.size else float("nan"), "it_max": its.max() if its.size else float("nan")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rows = [("default", "free"), ("default", "payload 0.5 kg"), ("default", "locked end"), ("nominal", "free")]
    print(f"{'plant':8s} {'mode':15s} {'sim [s]':>8s} {'wall [s]':>9s} {'RTF':>7s} {'solves':>7s} "
          f"{'Newton it/solve':>16s} {'max':>4s}")
    for kind, mode in rows:
        r = run(args.seconds, args.seed, kind, mode)
        print(f"{kind:8s} {mode:15s} {args.seconds:8.1f} {r['wall']:9.3f} {r['rtf']:7.1f} {r['solves']:7d} "
              f"{r['it_mean']:16.2f} {r['it_max']:4.0f}")


if __name__ == "__main__":
    main()
