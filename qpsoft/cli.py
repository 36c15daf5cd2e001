"""The ``qpsoft`` command line."""

from __future__ import annotations

import argparse
import importlib.metadata as md
import json
import sys
import time
from typing import Sequence

import numpy as np


def _cmd_info(args: argparse.Namespace) -> int:
    from .params import models_dir
    from .solvers import available_nlp_solvers, available_qp_solvers

    versions = {}
    for pkg in ("qpsoft", "casadi", "osqp", "qpsolvers", "daqp", "proxsuite", "pin", "numpy", "scipy"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    info = {
        "python": sys.version.split()[0],
        "versions": versions,
        "qp_solvers": available_qp_solvers(),
        "nlp_solvers": available_nlp_solvers(),
        "models_dir": str(models_dir()),
        "models": sorted(p.name for p in models_dir().glob("*.yaml")),
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"qpsoft {versions['qpsoft']} on Python {info['python']}")
    for k, v in versions.items():
        print(f"  {k:<10} {v}")
    print(f"QP solvers : {', '.join(info['qp_solvers'])}")
    print(f"NLP solvers: {', '.join(info['nlp_solvers'])}")
    print(f"models in {info['models_dir']}: {', '.join(info['models'])}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from . import lie
    from .robots.hpn import HPNArm

    arm = HPNArm.from_yaml(args.model)
    q = arm.q0
    T, J = arm.fk_jacobian(q)
    np.set_printoptions(precision=4, suppress=True, linewidth=140)
    print(f"{arm} (kinematics backend: {arm.backend})")
    print("FK at the vertical configuration q0, user pose [mm, deg]:", lie.pose_to_user(T))
    print("J_c at q0 (6×21, rows [v; ω] in the end-effector frame):")
    print(J)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        arm.fk_jacobian(q)
    t_an = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n // 20):
        arm.jacobian_fd(q)
    t_fd = (time.perf_counter() - t0) / (n // 20)
    print(f"FK + analytic J_c: {t_an * 1e6:.1f} µs/call; finite-difference J_c: {t_fd * 1e6:.1f} µs/call "
          f"({t_fd / t_an:.0f}× slower)")
    return 0


def _cmd_table2(args: argparse.Namespace) -> int:
    from .control.controller import SolverConfig
    from .experiments.table2 import Table2Config, markdown_table, run_table2, write_outputs

    cfg = Table2Config(n_targets=args.targets, seed=args.seed, presets=tuple(args.presets),
                       regulation_s=args.regulation_s, return_s=args.return_s, plant=args.plant,
                       solvers=SolverConfig(ik=args.ik, allocation=args.allocation))
    print(f"Table II: {cfg.n_targets} targets × {len(cfg.presets)} presets on the '{cfg.plant}' plant "
          f"(seed {cfg.seed}, IK {args.ik}, allocation {args.allocation})")
    result = run_table2(cfg, workers=args.workers, progress=not args.no_progress)
    paths = write_outputs(result, args.out)
    print(markdown_table(result))
    print("written:", ", ".join(str(p) for p in paths.values()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qpsoft", description=__doc__.strip() + " See README.md.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    s = sub.add_parser("info", help="versions, solvers available on this machine, models found")
    s.add_argument("--json", action="store_true", help="print as JSON")
    s.set_defaults(func=_cmd_info)
    s = sub.add_parser("demo", help="kinematics demo: FK at the initial configuration, J_c, timing")
    s.add_argument("--model", default=None, help="HPN model YAML (default: the packaged model)")
    s.set_defaults(func=_cmd_demo)
    from .control.controller import PRESETS

    s = sub.add_parser("table2", help="reproduce Table II (4 presets × workspace targets) on the simulated robot")
    s.add_argument("--targets", type=int, default=30, help="number of targets (paper: 30)")
    s.add_argument("--seed", type=int, default=0, help="seed of targets and noise")
    s.add_argument("--presets", nargs="+", default=list(PRESETS), choices=list(PRESETS))
    s.add_argument("--workers", type=int, default=None, help="parallel processes (default: all cores)")
    s.add_argument("--plant", default="default", choices=["default", "nominal"])
    s.add_argument("--ik", default="qp:daqp", help="global IK: pinv | qp:<solver> | nlp:<solver>")
    s.add_argument("--allocation", default="qp:daqp", help="arm allocation: pinv | qp:<solver>")
    s.add_argument("--regulation-s", type=float, default=30.0, help="regulation time per target [s]")
    s.add_argument("--return-s", type=float, default=20.0, help="return time to the initial pose [s]")
    s.add_argument("--out", default="results/table2", help="output folder (CSV, JSON, Markdown, PNG)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_table2)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from .errors import QpsoftError

    try:
        return int(args.func(args) or 0)
    except QpsoftError as exc:
        print(f"qpsoft: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
