"""Choose the System S controller gains on the tuning seed (never an evaluation seed) and,
with ``--write``, record them in models/hpn_control.yaml. See qpsoft.experiments.tuning.

    python experiments/tune_system_s.py --targets 6 --out results/tuning
    python experiments/tune_system_s.py --targets 6 --out results/tuning --write
"""

import argparse
import json
import sys
from pathlib import Path

from qpsoft.errors import QpsoftError
from qpsoft.experiments.tuning import TUNING_SEED, tune, write_gains


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Tune the System S gains on the tuning seed.")
    ap.add_argument("--targets", type=int, default=6, help="tuning targets (default 6)")
    ap.add_argument("--seed", type=int, default=TUNING_SEED, help=f"tuning seed (default {TUNING_SEED})")
    ap.add_argument("--presets", nargs="+", default=["full"], help="presets scored (default: full)")
    ap.add_argument("--algorithms", nargs="+", default=["qpsoft"], choices=["qpsoft", "paper"],
                    help="algorithms scored (default: qpsoft)")
    ap.add_argument("--regulation-s", type=float, default=20.0, help="regulation time per target [s]")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--out", type=Path, default=Path("results/tuning"), help="output folder")
    ap.add_argument("--write", action="store_true", help="write the chosen gains into models/hpn_control.yaml")
    args = ap.parse_args(argv)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        res = tune(args.targets, args.presets, args.algorithms, args.regulation_s, seed=args.seed,
                   workers=args.workers)
    except QpsoftError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    doc = {"settings": res.settings, "best": res.best, "best_score": res.best_score,
           "history": [{"candidate": c, "score": s} for c, s in res.history]}
    (args.out / "tuning.json").write_text(json.dumps(doc, indent=2))
    print(f"chosen: {res.best}  score (failures, time inside 5 mm/2 deg [s], steady [mm]) {res.best_score}")
    if args.write:
        print(f"wrote {write_gains(res.best, args.seed)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
