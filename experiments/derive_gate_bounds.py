"""Derive the measurement gate's motion bounds from the plant's true motion on the tuning seed and,
with ``--write``, record them in models/hpn_control.yaml. See qpsoft.experiments.gate_bounds.

    python experiments/derive_gate_bounds.py --targets 4 --out results/gate_bounds [--write]
"""

import argparse
import json
import sys
from pathlib import Path

from qpsoft.errors import QpsoftError
from qpsoft.experiments.gate_bounds import derive_gate_bounds, write_gate_bounds
from qpsoft.experiments.tuning import TUNING_SEED


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Derive the measurement gate's motion bounds on the tuning seed.")
    ap.add_argument("--targets", type=int, default=4, help="tuning targets (default 4)")
    ap.add_argument("--seed", type=int, default=TUNING_SEED, help=f"tuning seed (default {TUNING_SEED})")
    ap.add_argument("--duration-s", type=float, default=20.0, help="regulation time per run [s]")
    ap.add_argument("--margin", type=float, default=3.0, help="bound = margin x peak true rate (default 3)")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--out", type=Path, default=Path("results/gate_bounds"), help="output folder")
    ap.add_argument("--write", action="store_true", help="write the bounds into models/hpn_control.yaml")
    args = ap.parse_args(argv)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        res = derive_gate_bounds(args.targets, duration_s=args.duration_s, margin=args.margin, seed=args.seed,
                                 workers=args.workers)
    except QpsoftError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    (args.out / "gate_bounds.json").write_text(json.dumps(res, indent=2))
    p, b = res["peak"], res["bounds"]
    print(f"peak true rates: end effector {p['ee_speed']:.3f} m/s, orientation {p['angular_rate']:.1f} deg/s, "
          f"PRA {p['pra_rate']:.1f} deg/s -> bounds {b['ee_speed']:.3f} m/s, {b['angular_rate']:.1f} deg/s, "
          f"{b['pra_rate']:.1f} deg/s")
    if args.write:
        print(f"wrote {write_gate_bounds(res)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
