"""Derive the measurement gate's motion bounds from the plant's true motion on the tuning seed and,
with ``--write``, record them in models/hpn_control.yaml. See qpsoft.experiments.gate_bounds.

    python experiments/derive_gate_bounds.py --targets 3 --duration-s 15 --out results/gate_bounds [--write]
"""

import json
import sys

from qpsoft.experiments.cli_args import ArgumentParser, non_negative_int, positive_int, report_errors
from qpsoft.experiments.gate_bounds import derive_gate_bounds, write_gate_bounds
from qpsoft.experiments.output import check_out_dir
from qpsoft.experiments.tuning import TUNING_SEED


def main(argv: list[str]) -> int:
    ap = ArgumentParser(prog="derive_gate_bounds", description="Derive the measurement gate's motion bounds "
                        "on the tuning seed.")
    ap.add_argument("--targets", type=positive_int, default=3, help="tuning targets (default 3)")
    ap.add_argument("--seed", type=non_negative_int, default=TUNING_SEED, help=f"tuning seed (default {TUNING_SEED})")
    ap.add_argument("--duration-s", type=float, default=15.0, help="regulation time per run [s]")
    ap.add_argument("--margin", type=float, default=3.0, help="bound = margin x peak true rate (default 3)")
    ap.add_argument("--workers", type=positive_int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--out", default="results/gate_bounds", help="output folder")
    ap.add_argument("--quick", action="store_true", help="a smoke run: 1 target, 2 s, full preset (never written)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--write", action="store_true", help="write the bounds into models/hpn_control.yaml")
    args = ap.parse_args(argv)

    def run() -> int:
        out = check_out_dir(args.out)
        quick = {"n_targets": 1, "duration_s": 2.0, "presets": ("full",), "algorithms": ("qpsoft",)} if args.quick else {}
        res = derive_gate_bounds(**{"n_targets": args.targets, "duration_s": args.duration_s, **quick},
                                 margin=args.margin, seed=args.seed, workers=args.workers,
                                 progress=not args.no_progress)
        (out / "gate_bounds.json").write_text(json.dumps(res, indent=2))
        p, b = res["peak"], res["bounds"]
        print(f"peak true rates: end effector {p['ee_speed']:.3f} m/s, orientation {p['angular_rate']:.1f} deg/s, "
              f"PRA {p['pra_rate']:.1f} deg/s -> bounds {b['ee_speed']:.3f} m/s, {b['angular_rate']:.1f} deg/s, "
              f"{b['pra_rate']:.1f} deg/s")
        if args.write and not args.quick:
            print(f"wrote {write_gate_bounds(res)}")
        return 0

    return report_errors("derive_gate_bounds", run)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
