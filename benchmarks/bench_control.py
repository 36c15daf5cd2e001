"""Speed of one System S control cycle (estimation + global IK + PBKS + arm step + PRA step).

The default plant is settled at the paper's initial pose [0, 450, 300, −90, 0, 0] with the `full`
preset, then every configuration regulates the same settled plant toward the same seeded protocol
target, one after the other in this run. Per configuration: the median wall time around
``SoftArmController.step`` and the median of each stage from ``StepStatus.timings``; the plant's own
simulation time is not counted. Targets (issue 4): the fastest configuration ≤ 1 ms and ≥ 30× faster
than the paper-faithful one (finite-difference Jacobians, small-step pseudoinverse from q0).

    python benchmarks/bench_control.py [--cycles 100] [--seed 0] [--nlp] [--out control.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from qpsoft import lie
from qpsoft.control import SoftArmController, SolverConfig
from qpsoft.control.runner import run_closed_loop
from qpsoft.robots.hpn import HPNArm
from qpsoft.experiments.common import INITIAL_POSE
from qpsoft.sim import make_plant

STAGES = ("estimation", "global_ik", "sync", "arm", "pra")
PAPER = "paper-faithful (fd, α=0.1 pinv from q0)"
REGULATED = (5.0, 2.0)  # [mm, deg] a configuration "regulates" when it ends the timed run within this


def configurations(with_nlp: bool) -> dict[str, SolverConfig]:
    out = {
        "pinv, analytic J, warm estimation": SolverConfig(ik="pinv", allocation="pinv", estimation_warm_start=True),
        "pinv, analytic J, cold estimation": SolverConfig(ik="pinv", allocation="pinv", estimation_warm_start=False),
        "qp:daqp, warm estimation": SolverConfig(estimation_warm_start=True),
        "qp:daqp (default), cold estimation": SolverConfig(),
        "qp:daqp, cold estimation, warm IK": SolverConfig(estimation_warm_start=False, ik_warm_start=True),
        "qp:daqp, warm estimation, warm IK": SolverConfig(estimation_warm_start=True, ik_warm_start=True),
        "qp:daqp, fd J": SolverConfig(jacobian="fd"),
    }
    if with_nlp:
        out["nlp:ipopt IK"] = SolverConfig(ik="nlp:ipopt")
    out[PAPER] = SolverConfig.paper_faithful()
    return out


def settle(arm: HPNArm, seed: int) -> tuple[dict, np.ndarray]:
    """The settled start at the initial pose and one seeded protocol target."""
    from qpsoft.experiments.table2 import Table2Config, sample_targets

    T0 = lie.pose_from_user(INITIAL_POSE)
    plant = make_plant("default", seed=np.random.default_rng([seed, 1]))
    plant.reset()
    ctrl = SoftArmController(arm, preset="full")
    ctrl.reset()
    run_closed_loop(ctrl, plant, T0, 30.0)
    tr = plant.truth()
    start = {"arm": tr.arm_pressures_Pa.copy(), "pra": tr.pra_pressures_Pa.copy(), "theta": float(tr.theta_rot),
             "arm_cmd": tr.arm_commands_Pa.copy(), "pra_cmd": tr.pra_commands_Pa.copy(),
             "error": lie.error_norms(lie.pose_error_unchecked(tr.T_world_ee, T0))}
    T_goal = sample_targets(Table2Config(n_targets=1, seed=seed))[0]
    return start, T_goal


def time_config(arm: HPNArm, cfg: SolverConfig, start: dict, T_goal: np.ndarray, cycles: int, seed: int) -> dict:
    plant = make_plant("default", seed=np.random.default_rng([seed, 2]))
    plant.reset(start["arm"], start["pra"], start["theta"])
    ctrl = SoftArmController(arm, preset="full", solvers=cfg)
    ctrl.reset(start["arm_cmd"], start["pra_cmd"])
    ctrl.set_goal(T_goal)
    ctrl.step(plant.measure())  # first call: allocations, solver set-up (not timed)
    ctrl.reset(start["arm_cmd"], start["pra_cmd"])
    ctrl.set_goal(T_goal)
    wall, cpu, stages, flagged = [], [], {s: [] for s in STAGES}, 0
    for _ in range(cycles):
        m = plant.measure()
        t0, c0 = time.perf_counter(), time.process_time()
        cmd = ctrl.step(m)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        st = cmd.status
        if not st.measurement_lost:
            for s in STAGES:
                stages[s].append(st.timings.get(s, 0.0))
        flagged += bool(st.flags())
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(ctrl.params.period)
    err = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))
    return {
        "median_cycle_ms": float(np.median(wall) * 1e3),
        "p90_cycle_ms": float(np.percentile(wall, 90) * 1e3),
        "median_cycle_cpu_ms": float(np.median(cpu) * 1e3),
        "stage_median_ms": {s: float(np.median(v) * 1e3) if v else float("nan") for s, v in stages.items()},
        "stage_sum_median_ms": float(np.median(np.sum([stages[s] for s in STAGES], axis=0)) * 1e3),
        "cycles": cycles,
        "cycles_flagged": flagged,
        "final_error_mm_deg": [float(err[0]), float(err[1])],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=100, help="control cycles timed per configuration")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nlp", action="store_true", help="also time the nlp:ipopt IK configuration")
    ap.add_argument("--out", type=Path, default=None, help="write the numbers as JSON")
    args = ap.parse_args()

    arm = HPNArm.from_yaml()
    start, T_goal = settle(arm, args.seed)
    print(f"settled at the initial pose: {start['error'][0]:.3f} mm / {start['error'][1]:.3f} deg; "
          f"target {np.round(lie.pose_to_user(T_goal), 1).tolist()}; {args.cycles} cycles each")
    results = {name: time_config(arm, cfg, start, T_goal, args.cycles, args.seed)
               for name, cfg in configurations(args.nlp).items()}

    head = f"{'configuration':40s} {'cycle':>8s} {'p90':>8s} {'cpu':>8s} " + " ".join(f"{s:>10s}" for s in STAGES)
    print("\nmedian times [ms] (cycle: wall time around controller.step; stages: StepStatus.timings)")
    print(head)
    print("-" * len(head))
    for name, r in results.items():
        print(f"{name:40s} {r['median_cycle_ms']:8.3f} {r['p90_cycle_ms']:8.3f} {r['median_cycle_cpu_ms']:8.3f} "
              + " ".join(f"{r['stage_median_ms'][s]:10.3f}" for s in STAGES))
    fast_name = min((n for n in results if n != PAPER), key=lambda n: results[n]["median_cycle_ms"])
    fast, paper = results[fast_name]["median_cycle_ms"], results[PAPER]["median_cycle_ms"]
    ratio = paper / fast
    cpu_ratio = results[PAPER]["median_cycle_cpu_ms"] / results[fast_name]["median_cycle_cpu_ms"]
    print(f"\nfastest: {fast_name}: {fast:.3f} ms  (target <= 1 ms: {'met' if fast <= 1.0 else 'NOT met'})")
    print(f"paper-faithful: {paper:.3f} ms; ratio {ratio:.1f}x  (target >= 30x: {'met' if ratio >= 30 else 'NOT met'}); "
          f"CPU-time ratio {cpu_ratio:.1f}x")
    regulating = [n for n, r in results.items() if n != PAPER
                  and r["final_error_mm_deg"][0] <= REGULATED[0] and r["final_error_mm_deg"][1] <= REGULATED[1]]
    fast_ok = min(regulating, key=lambda n: results[n]["median_cycle_ms"]) if regulating else None
    if fast_ok is not None:
        print(f"fastest that regulates (<= {REGULATED[0]:g} mm / {REGULATED[1]:g} deg after the timed cycles): "
              f"{fast_ok}: {results[fast_ok]['median_cycle_ms']:.3f} ms, "
              f"ratio {paper / results[fast_ok]['median_cycle_ms']:.1f}x")
    print("final errors after the timed cycles [mm, deg]: "
          + "; ".join(f"{n}: {r['final_error_mm_deg'][0]:.2f}, {r['final_error_mm_deg'][1]:.2f}"
                      for n, r in results.items()))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({
            "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
            "initial_pose": list(INITIAL_POSE), "target_pose": lie.pose_to_user(T_goal).tolist(),
            "configurations": results, "fastest": fast_name, "fastest_median_cycle_ms": fast,
            "paper_faithful_median_cycle_ms": paper, "ratio": ratio, "cpu_time_ratio": cpu_ratio,
            "fastest_regulating": fast_ok,
            "targets_met": {"fastest_le_1ms": fast <= 1.0, "ratio_ge_30": ratio >= 30.0},
        }, indent=2))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
