"""Kinematics benchmark for System S (issue targets: analytic J_c ≥ 50× faster than finite
differences; FK + J_c ≤ 50 µs median per call from Python).

Measures, in one run on the same random configurations, the per-call median [µs] of:

* FK (``HPNArm.fk``), the analytic J_c (``HPNArm.jacobian``) and both in one call (``fk_jacobian``);
* the paper-faithful finite-difference J_c (``HPNArm.jacobian_fd``: one FK per column);
* the Pinocchio twin's FK + LOCAL frame Jacobian, for comparison;
* batched FK of N configurations (``HPNArm.fk_batch``), reported per configuration.

Usage::

    python benchmarks/bench_kinematics.py --repeat 2000 --out benchmarks/bench_kinematics.json
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from qpsoft.robots.hpn import NQ, HPNArm
from qpsoft.robots.hpn_pinocchio import HPNPinocchio

from _timing import per_call_median_us

SPEEDUP_TARGET = 50.0  # [-] analytic J_c vs finite differences
FK_JC_TARGET_US = 50.0  # [µs] FK + J_c per call


def batch_median_us_per_config(arm: HPNArm, Q: np.ndarray, repeat: int) -> float:
    """Median [µs per configuration] of ``fk_batch`` over N configurations."""
    arm.fk_batch(Q)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        arm.fk_batch(Q)
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times) / len(Q)


def run(repeat: int, batch: int, seed: int) -> dict[str, Any]:
    """Run every measurement; returns the results as a plain dict."""
    arm = HPNArm.from_yaml()
    twin = HPNPinocchio.from_params(arm.params)
    lim = arm.configuration_limits()
    rng = np.random.default_rng(seed)
    configs = rng.uniform(lim.lb, lim.ub, size=(64, NQ))
    Q = rng.uniform(lim.lb, lim.ub, size=(batch, NQ))

    # cross-check before timing: the numbers below are for functions that agree
    q = configs[0]
    err_fd = float(np.max(np.abs(arm.jacobian(q) - arm.jacobian_fd(q))))
    T_pin, J_pin = twin.fk_jacobian(q)
    err_pin = max(float(np.max(np.abs(T_pin - arm.fk(q)))), float(np.max(np.abs(J_pin - arm.jacobian(q)))))

    fd_repeat = max(10, repeat // 10)  # finite differences are ~100× slower per call
    rows = {
        "fk": per_call_median_us(arm.fk, configs, repeat),
        "jacobian": per_call_median_us(arm.jacobian, configs, repeat),
        "fk_jacobian": per_call_median_us(arm.fk_jacobian, configs, repeat),
        "jacobian_fd": per_call_median_us(arm.jacobian_fd, configs, fd_repeat, inner=2),
        "pinocchio_fk_jacobian": per_call_median_us(twin.fk_jacobian, configs, repeat),
        "fk_batch_per_config": batch_median_us_per_config(arm, Q, max(5, repeat // 100)),
    }
    speedup = rows["jacobian_fd"] / rows["jacobian"]
    return {
        "median_us": rows,
        "fd_over_analytic": speedup,
        "targets": {
            "analytic_vs_fd_speedup": {"target": f">= {SPEEDUP_TARGET:g}x", "value": speedup,
                                       "met": bool(speedup >= SPEEDUP_TARGET)},
            "fk_jacobian_us": {"target": f"<= {FK_JC_TARGET_US:g} us", "value": rows["fk_jacobian"],
                               "met": bool(rows["fk_jacobian"] <= FK_JC_TARGET_US)},
        },
        "checks": {"max_abs_jc_minus_fd": err_fd, "max_abs_pinocchio_minus_casadi": err_pin},
        "settings": {"repeat": repeat, "fd_repeat": fd_repeat, "batch_n": batch, "seed": seed},
        "environment": {
            "backend": arm.backend,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "casadi": ca.__version__,
            "pinocchio": pin.__version__,
            "machine": platform.machine(),
            "processor": platform.processor() or "unknown",
        },
    }


def format_table(res: dict[str, Any]) -> str:
    """The results as a fixed-width text table."""
    m = res["median_us"]
    n = res["settings"]["batch_n"]
    labels = [
        ("fk", "FK (HPNArm.fk)"),
        ("jacobian", "J_c analytic (HPNArm.jacobian)"),
        ("fk_jacobian", "FK + J_c (HPNArm.fk_jacobian)"),
        ("jacobian_fd", "J_c finite differences (jacobian_fd)"),
        ("pinocchio_fk_jacobian", "Pinocchio FK + LOCAL frame Jacobian"),
        ("fk_batch_per_config", f"FK batched, N = {n} (per config)"),
    ]
    lines = [f"System S kinematics, backend {res['environment']['backend']}, "
             f"repeat {res['settings']['repeat']}",
             f"{'quantity':<42}{'median [us]':>14}", "-" * 56]
    lines += [f"{label:<42}{m[key]:>14.2f}" for key, label in labels]
    lines.append("-" * 56)
    lines.append(f"{'FD / analytic J_c':<42}{res['fd_over_analytic']:>13.1f}x")
    for name, t in res["targets"].items():
        lines.append(f"target {name} {t['target']}: {'met' if t['met'] else 'NOT met'} ({t['value']:.2f})")
    c = res["checks"]
    lines.append(f"check: max |J_c - J_fd| = {c['max_abs_jc_minus_fd']:.1e}, "
                 f"max |Pinocchio - CasADi| = {c['max_abs_pinocchio_minus_casadi']:.1e}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=2000, help="timing rounds per quantity (default 2000)")
    parser.add_argument("--batch", type=int, default=1000, help="N for batched FK (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random configurations")
    parser.add_argument("--out", type=Path, default=None, help="also write the results to this JSON file")
    args = parser.parse_args(argv)
    if args.repeat < 1 or args.batch < 1:
        parser.error("--repeat and --batch must be positive")
    res = run(args.repeat, args.batch, args.seed)
    print(format_table(res))
    if args.out is not None:
        args.out.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
