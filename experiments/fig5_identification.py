"""Fig. 5: identify the actuation Jacobian J_a on the simulated plant and write it to models/.

    python experiments/fig5_identification.py [--seed 0] [--out results/fig5] [--dry-run]

Writes results/fig5/fig5_identification.{png,csv,json} and rewrites
models/hpn_actuation_jacobian.yaml (unless --dry-run), which the controller's model reads.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from qpsoft.experiments.identification import (
    INPUTS,
    default_model_file,
    identify_actuation_jacobian,
    write_results,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--settle", type=float, default=2.0, help="settling time per level [s]")
    ap.add_argument("--out", type=Path, default=Path("results/fig5"))
    ap.add_argument("--dry-run", action="store_true", help="do not rewrite the model file")
    args = ap.parse_args()
    command = f"python experiments/fig5_identification.py --seed {args.seed} --settle {args.settle:g}"
    result = identify_actuation_jacobian(seed=args.seed, settle_s=args.settle)
    paths = write_results(result, args.out, None if args.dry_run else default_model_file(), command)
    units = {"Px": "deg/bar", "Py": "deg/bar", "Pz": "mm/bar"}
    print(f"{'input':6s} {'segment':>8s} {'slope':>9s} {'unit':>8s} {'intercept':>10s} {'R2':>8s}")
    for name in INPUTS:
        for s, f in enumerate(result.fits[name]):
            print(f"{name:6s} {s + 1:8d} {f.slope:9.4f} {units[name]:>8s} {f.intercept:10.4f} {f.r2:8.5f}")
    for kind, path in paths.items():
        print(f"wrote {kind}: {path}")


if __name__ == "__main__":
    main()
