"""Reproduce Fig. 8 of seed 000: repeated regulation at one representative target (200 mm, 60° roll).

    python experiments/fig8.py --out results/fig8            # 10 trials × 4 presets + 2 payloads
    python experiments/fig8.py --quick --out results/fig8_quick

Writes trials.csv, curves.csv, fig8.json, fig8.md (our numbers beside the paper's) and fig8.png.
The machinery is qpsoft.experiments.fig8.
"""

from __future__ import annotations

import argparse
import time

from qpsoft.control.controller import PRESETS
from qpsoft.experiments.fig8 import Fig8Config, markdown_summary, run_fig8, write_outputs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10, help="trials per condition (noise seeds)")
    ap.add_argument("--presets", default=",".join(PRESETS), help="comma-separated presets for panel (a)")
    ap.add_argument("--payloads", default="0,0.2,0.5", help="comma-separated payloads [kg] for panel (b)")
    ap.add_argument("--duration", type=float, default=30.0, help="regulation time per trial [s]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None, help="processes (default: all cores; 1 = in process)")
    ap.add_argument("--out", default="results/fig8", help="output folder")
    ap.add_argument("--quick", action="store_true", help="2 trials, 22 s: a smoke run of the whole pipeline")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    cfg = Fig8Config(n_trials=2 if a.quick else a.trials, seed=a.seed, presets=tuple(a.presets.split(",")),
                     payloads_kg=tuple(float(x) for x in a.payloads.split(",")),
                     duration_s=22.0 if a.quick else a.duration)
    tic = time.perf_counter()
    result = run_fig8(cfg, workers=a.workers, progress=not a.no_progress)
    paths = write_outputs(result, a.out)
    print(markdown_summary(result))
    print(f"\n{len(result.trials)} trials in {time.perf_counter() - tic:.0f} s; wrote {', '.join(str(p) for p in paths.values())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
