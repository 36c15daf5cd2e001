"""The qpsoft command line: the experiments of both papers, sweeps, replays and the reproduction report."""

from __future__ import annotations

import argparse
import importlib.metadata as md
import json
import sys
import time
from collections.abc import Sequence

import numpy as np


def _version() -> str:
    """The installed qpsoft version ("unknown" when run from a source tree that is not installed)."""
    try:
        return md.version("qpsoft")
    except md.PackageNotFoundError:
        return "unknown"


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


def build_parser() -> argparse.ArgumentParser:
    from .experiments.cli_args import ArgumentParser, add_command_arguments, execute
    from .experiments.fig8 import COMMAND as FIG8
    from .experiments.fig9_roll import COMMAND as FIG9
    from .experiments.fig10_blocked_torque import COMMAND as FIG10
    from .experiments.fig11_tasks import COMMAND as FIG11
    from .experiments.reproduce import add_parser as add_reproduce
    from .experiments.sweep import COMMAND as SWEEP
    from .experiments.table2 import COMMAND as TABLE2
    from .viz.cli import COMMAND as VIEW

    p = ArgumentParser(prog="qpsoft", description=__doc__.strip() + " See README.md.")
    p.add_argument("--version", action="version", version=f"qpsoft {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    s = sub.add_parser("info", help="versions, solvers available on this machine, models found")
    s.add_argument("--json", action="store_true", help="print as JSON")
    s.set_defaults(func=_cmd_info)
    s = sub.add_parser("demo", help="kinematics demo: FK at the initial configuration, J_c, timing")
    s.add_argument("--model", default=None, help="HPN model YAML (default: the packaged model)")
    s.set_defaults(func=_cmd_demo)
    for cmd in (TABLE2, FIG8, FIG9, FIG10, FIG11):  # the System S experiments, each with --algorithm
        s = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        add_command_arguments(s, cmd)
        s.set_defaults(func=lambda args, cmd=cmd: execute(cmd, args))
    for cmd in (SWEEP,):
        s = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        add_command_arguments(s, cmd)
        s.set_defaults(func=lambda args, cmd=cmd: execute(cmd, args))
    s = sub.add_parser(VIEW.name, help=VIEW.help, description=VIEW.help)
    VIEW.add_arguments(s)
    s.set_defaults(func=VIEW.run)
    add_reproduce(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from .experiments.cli_args import report_errors

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return report_errors("qpsoft", lambda: args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
