"""Speed of one System S control cycle (estimation + global IK + PBKS + arm step + PRA step).

The default plant is settled at the paper's initial pose [0, 450, 300, −90, 0, 0] with the `full`
preset, then every configuration regulates the same settled plant toward the same seeded protocol
target, one after the other in this run. Per configuration: the median and p99 of the wall time
around ``SoftArmController.step`` and of each stage from ``StepStatus.timings``, also in units of
this machine's FK + J_c call (absolute times differ between machines; ratios measured in one run
do not); the plant's own simulation time is not counted. The default cycle is then profiled
(cProfile) and its three largest costs named, and its QP solves are timed on their own
(``_qp_floor``: the ratio ceiling they set, JSON ``qp_floor``). Targets (issue 13): default ≥ 300×
faster than the paper-faithful configuration (finite differences, small-step pseudoinverse from
q0), its p99 ≤ 3× its median, and the paper algorithm with analytic Jacobians ≥ 20× faster than
with finite differences, with the same iteration counts.

    python benchmarks/bench_control.py [--cycles 100] [--seed 0] [--all] [--nlp] [--repeat 1]
                                       [--baseline TREE] [--out control.json]

``--baseline TREE`` runs the same benchmark with the ``qpsoft`` of another checkout (a ``git worktree``
of the old commit) and with this checkout's, each in a child process of this run, so both sets of
figures come from one machine at one time and from processes alike (the same code timed in a child
and in this long-lived process differed by up to a quarter); with ``--repeat N`` there are N rounds
of the two children, in alternating order, each side keeping per configuration its run with the
lowest median, so a load that drifts during the run weighs on both alike. The JSON then carries
``baseline`` (its merged report) and ``comparison`` (speed-up per configuration, both runs' ratios,
and under ``paired`` the same round by round: the median over rounds of each round's speed-up and
ratios, the steadier figures where the machine's speed drifts); the profile and the QP floor come
from this process.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import platform
import pstats
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from qpsoft import lie
from qpsoft.control import SoftArmController, SolverConfig
from qpsoft.control.runner import run_closed_loop
from qpsoft.experiments.common import INITIAL_POSE
from qpsoft.robots.hpn import NQ, HPNArm
from qpsoft.sim import make_plant

from _qp_floor import print_floor, qp_floor
from _timing import per_call_median_us, run_in_tree

STAGES = ("estimation", "global_ik", "sync", "arm", "pra")
DEFAULT = "qp:daqp (default), cold estimation"
PAPER = "paper-faithful (fd, α=0.1 pinv from q0)"
PAPER_ANALYTIC = "paper, analytic J (α=0.1 pinv from q0)"
REGULATED = (5.0, 2.0)  # [mm, deg] a configuration "regulates" when it ends the timed run within this
TARGETS = {"default_vs_paper_faithful": 300.0, "default_p99_over_median": 3.0, "paper_analytic_vs_fd": 20.0}
PROFILE_TOP = 3


def configurations(every: bool, with_nlp: bool) -> dict[str, SolverConfig]:
    """The timed configurations: the default, the paper's algorithm with both Jacobians, and (with
    ``every``) the other solver combinations."""
    out = {DEFAULT: SolverConfig(),
           "qp:daqp, cold estimation, warm IK": SolverConfig(estimation_warm_start=False, ik_warm_start=True)}
    if every:
        out.update({
            "pinv, analytic J, warm estimation": SolverConfig(ik="pinv", allocation="pinv", estimation_warm_start=True),
            "pinv, analytic J, cold estimation": SolverConfig(ik="pinv", allocation="pinv"),
            "qp:daqp, warm estimation": SolverConfig(estimation_warm_start=True),
            "qp:daqp, warm estimation, warm IK": SolverConfig(estimation_warm_start=True, ik_warm_start=True),
            "qp:daqp, fd J": SolverConfig(jacobian="fd"),
        })
    if with_nlp:
        out["nlp:ipopt IK"] = SolverConfig(ik="nlp:ipopt")
    out[PAPER_ANALYTIC] = replace(SolverConfig.paper_faithful(), jacobian="analytic")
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
    T_goal = sample_targets(Table2Config(n_targets=1, seed=seed)).poses[0]
    return start, T_goal


def fk_jc_unit_us(arm: HPNArm, seed: int) -> float:
    """This machine's unit of time: one compiled FK + J_c call [µs] (median over random configurations)."""
    rng = np.random.default_rng([seed, 3])
    qs = [arm.q0 + rng.normal(0.0, 0.1, NQ) for _ in range(64)]
    return per_call_median_us(arm.fk_jacobian, qs, repeat=200)


def spread(samples: list[float]) -> dict[str, float]:
    """Median and p99 [ms] of samples in seconds (NaN when there are none)."""
    if not samples:
        return {"median_ms": float("nan"), "p99_ms": float("nan")}
    return {"median_ms": float(np.median(samples) * 1e3), "p99_ms": float(np.percentile(samples, 99) * 1e3)}


def time_config(arm: HPNArm, cfg: SolverConfig, start: dict, T_goal: np.ndarray, cycles: int, seed: int,
                profiler: cProfile.Profile | None = None) -> dict:
    """Regulate the settled plant toward ``T_goal`` for ``cycles`` cycles, timing each controller step
    (and profiling it, when a profiler is given)."""
    plant = make_plant("default", seed=np.random.default_rng([seed, 2]))
    plant.reset(start["arm"], start["pra"], start["theta"])
    ctrl = SoftArmController(arm, preset="full", solvers=cfg)
    ctrl.reset(start["arm_cmd"], start["pra_cmd"])
    ctrl.set_goal(T_goal)
    ctrl.step(plant.measure())  # first call: allocations, solver set-up (not timed)
    ctrl.reset(start["arm_cmd"], start["pra_cmd"])
    ctrl.set_goal(T_goal)
    wall, cpu, stages, iters, flagged = [], [], {s: [] for s in STAGES}, [], 0
    for _ in range(cycles):
        m = plant.measure()
        c0 = time.process_time()  # outside the wall-time window: a CPU clock read costs ~1 µs
        if profiler is not None:
            profiler.enable()
        t0 = time.perf_counter()
        cmd = ctrl.step(m)
        t1 = time.perf_counter()
        if profiler is not None:
            profiler.disable()
        cpu.append(time.process_time() - c0)
        wall.append(t1 - t0)
        st = cmd.status
        if not st.measurement_lost:
            for s in STAGES:
                stages[s].append(st.timings.get(s, 0.0))
        iters.append([st.estimation_iters, st.ik_iters])
        flagged += bool(st.flags())
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(ctrl.params.period)
    err = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))
    cycle = spread(wall)
    return {
        "median_cycle_ms": cycle["median_ms"], "p99_cycle_ms": cycle["p99_ms"],
        "p90_cycle_ms": float(np.percentile(wall, 90) * 1e3),
        "median_cycle_cpu_ms": float(np.median(cpu) * 1e3),
        "stages": {s: spread(v) for s, v in stages.items()},
        "cycles": cycles, "cycles_flagged": flagged, "iterations": iters,
        "final_error_mm_deg": [float(err[0]), float(err[1])],
    }


def top_costs(profiler: cProfile.Profile, cycles: int, n: int = PROFILE_TOP) -> list[dict[str, Any]]:
    """The ``n`` functions with the largest own time in a profile, per cycle [ms] and as a share."""
    stats = pstats.Stats(profiler).stats  # {(file, line, name): (cc, nc, tottime, cumtime, callers)}
    total = sum(v[2] for v in stats.values())
    rows = sorted(stats.items(), key=lambda kv: kv[1][2], reverse=True)[:n]
    return [{"function": f"{Path(f).name}:{line}({name})", "calls_per_cycle": v[1] / cycles,
             "own_ms_per_cycle": v[2] / cycles * 1e3, "share": v[2] / total if total > 0 else 0.0}
            for (f, line, name), v in rows]


def same_iterations(a: dict, b: dict) -> float:
    """Fraction of cycles in which two runs took the same (estimation, IK) iteration counts."""
    pairs = list(zip(a["iterations"], b["iterations"]))
    return sum(x == y for x, y in pairs) / len(pairs) if pairs else float("nan")


def ratios_of(configs: dict[str, dict]) -> dict[str, float]:
    """The issue's ratios from the DEFAULT, PAPER and PAPER_ANALYTIC figures (medians and p99 [ms])."""
    default, paper, analytic = configs[DEFAULT], configs[PAPER], configs[PAPER_ANALYTIC]
    return {
        "default_vs_paper_faithful": paper["median_cycle_ms"] / default["median_cycle_ms"],
        "default_p99_over_median": default["p99_cycle_ms"] / default["median_cycle_ms"],
        "paper_analytic_vs_fd": paper["median_cycle_ms"] / analytic["median_cycle_ms"],
    }


def targets_met(ratios: dict[str, float]) -> dict[str, bool]:
    """Whether each ratio meets its target (the p99 ratio from above, the others from below)."""
    return {k: (v <= TARGETS[k] if k == "default_p99_over_median" else v >= TARGETS[k]) for k, v in ratios.items()}


def merge_runs(reports: list[dict[str, Any]]) -> dict[str, Any]:
    """Reports of repeated runs as one: per configuration the run with the lowest median, and the
    ratios and targets of those figures (the rest from the first report)."""
    merged = dict(reports[0])
    configs: dict[str, dict] = {}
    for rep in reports:
        for name, c in rep["configurations"].items():
            if name not in configs or c["median_cycle_ms"] < configs[name]["median_cycle_ms"]:
                configs[name] = c
    merged["configurations"] = configs
    merged["ratios"] = ratios_of(configs)
    merged["targets_met"] = targets_met(merged["ratios"])
    merged["runs"] = len(reports)
    return merged


def build_report(results: dict[str, dict], unit_us: float, profile: list[dict[str, Any]],
                 meta: dict[str, Any]) -> dict[str, Any]:
    """The JSON report: per-configuration medians and p99 (ms and FK + J_c units), the issue's ratios
    with their targets, and the default cycle's largest costs. ``results`` needs the DEFAULT, PAPER
    and PAPER_ANALYTIC entries of :func:`time_config`."""
    paper, analytic = results[PAPER], results[PAPER_ANALYTIC]
    ratios = ratios_of(results)
    to_units = 1e3 / unit_us
    configs = {}
    for name, r in results.items():
        c = {k: v for k, v in r.items() if k != "iterations"}
        c["median_cycle_units"] = r["median_cycle_ms"] * to_units
        c["stage_median_units"] = {s: v["median_ms"] * to_units for s, v in r["stages"].items()}
        configs[name] = c
    return {
        **meta,
        "unit": {"fk_jc_us": unit_us, "what": "one compiled FK + J_c call on this machine"},
        "configurations": configs,
        "ratios": ratios,
        "targets": TARGETS,
        "targets_met": targets_met(ratios),
        "paper_analytic_vs_fd_same_iterations": same_iterations(paper, analytic),
        "profile_default": profile,
    }


def print_table(report: dict[str, Any]) -> None:
    """The report as a table: cycle and stage medians / p99 [ms], the ratios and the profile."""
    head = (f"{'configuration':42s} {'median':>8s} {'p99':>8s} {'units':>7s} "
            + " ".join(f"{s:>15s}" for s in STAGES))
    print(f"\ncycle: wall time around controller.step [ms]; units: FK + J_c calls "
          f"({report['unit']['fk_jc_us']:.2f} us); stages: median / p99 [ms] from StepStatus.timings")
    print(head)
    print("-" * len(head))
    for name, r in report["configurations"].items():
        st = " ".join(f"{r['stages'][s]['median_ms']:7.3f}/{r['stages'][s]['p99_ms']:<7.3f}" for s in STAGES)
        print(f"{name:42s} {r['median_cycle_ms']:8.3f} {r['p99_cycle_ms']:8.3f} {r['median_cycle_units']:7.0f} {st}")
    print()
    for k, v in report["ratios"].items():
        bound = "<=" if k == "default_p99_over_median" else ">="
        print(f"{k:28s} {v:8.2f}   target {bound} {report['targets'][k]:g}: "
              f"{'met' if report['targets_met'][k] else 'NOT met'}")
    print(f"paper algorithm, analytic vs fd: same iteration counts in "
          f"{100 * report['paper_analytic_vs_fd_same_iterations']:.0f}% of cycles")
    print("final errors after the timed cycles [mm, deg]: "
          + "; ".join(f"{n}: {r['final_error_mm_deg'][0]:.2f}, {r['final_error_mm_deg'][1]:.2f}"
                      for n, r in report["configurations"].items()))
    print("default cycle, largest own costs (cProfile; a function's own time includes the C extension "
          "calls it makes, e.g. DAQP, and a compiled call's the generated C code):")
    for row in report["profile_default"]:
        print(f"  {row['function']:60s} {row['own_ms_per_cycle']:8.3f} ms/cycle  {100 * row['share']:5.1f}%  "
              f"{row['calls_per_cycle']:.1f} calls/cycle")


def time_baseline(tree: str, args: argparse.Namespace) -> dict[str, Any]:
    """One round of the same benchmark with the ``qpsoft`` of checkout ``tree`` (a ``git worktree`` of
    the old commit, or this one) in a child process of this run: its report."""
    argv = ["--cycles", str(args.cycles), "--seed", str(args.seed), "--repeat", "1", "--no-floor"]  # one round
    return run_in_tree(__file__, tree, argv + ["--all"] * args.all + ["--nlp"] * args.nlp)


def compare(report: dict[str, Any], baseline: dict[str, Any]) -> dict[str, Any]:
    """This run against the baseline's: per configuration the baseline's median and p99 over this
    one's (> 1: faster now), and both runs' ratios."""
    now, old = report["configurations"], baseline["configurations"]
    speedup = {name: {"median": old[name]["median_cycle_ms"] / now[name]["median_cycle_ms"],
                      "p99": old[name]["p99_cycle_ms"] / now[name]["p99_cycle_ms"]}
               for name in now if name in old}
    return {"speedup": speedup, "ratios": {"this": report["ratios"], "baseline": baseline["ratios"]}}


def print_comparison(report: dict[str, Any]) -> None:
    """The baseline's cycle figures beside this run's, and both runs' ratios."""
    old = report["baseline"]["configurations"]
    print(f"\nbaseline ({report['baseline']['tree']}) against this tree, same run [ms]:")
    print(f"{'configuration':42s} {'old median':>10s} {'old p99':>8s} {'median':>8s} {'p99':>8s} {'speedup':>8s}")
    for name, r in report["configurations"].items():
        if name in old:
            print(f"{name:42s} {old[name]['median_cycle_ms']:10.3f} {old[name]['p99_cycle_ms']:8.3f} "
                  f"{r['median_cycle_ms']:8.3f} {r['p99_cycle_ms']:8.3f} "
                  f"{report['comparison']['speedup'][name]['median']:7.2f}x")
    for k in report["ratios"]:
        print(f"{k:28s} baseline {report['baseline']['ratios'][k]:8.2f}   this {report['ratios'][k]:8.2f}")


def time_here(arm: HPNArm, start: dict, T_goal: np.ndarray, args: argparse.Namespace) -> dict[str, dict]:
    """Each configuration timed ``args.repeat`` times in this process: per configuration the run
    with the lowest median."""
    results: dict[str, dict] = {}
    for _ in range(args.repeat):
        for name, cfg in configurations(args.all, args.nlp).items():
            r = time_config(arm, cfg, start, T_goal, args.cycles, args.seed)
            if name not in results or r["median_cycle_ms"] < results[name]["median_cycle_ms"]:
                results[name] = r
    return results


def paired(here: list[dict[str, Any]], old: list[dict[str, Any]]) -> dict[str, Any]:
    """Round-by-round figures of the two trees (the rounds' reports in order): per configuration the
    median over rounds of the baseline's median over this tree's (> 1: faster now) and the rounds in
    which this tree was faster; per tree the median over rounds of each ratio of the issue. Two
    children of one round ran back to back, so a machine whose speed drifts weighs on both alike."""
    out: dict[str, Any] = {"rounds": len(here), "speedup": {}}
    for name in here[0]["configurations"]:
        r = [o["configurations"][name]["median_cycle_ms"] / h["configurations"][name]["median_cycle_ms"]
             for h, o in zip(here, old) if name in o["configurations"]]
        if r:
            out["speedup"][name] = {"median": float(np.median(r)), "faster_rounds": sum(x > 1.0 for x in r)}
    for side, runs in (("this", here), ("baseline", old)):
        out[f"ratios_{side}"] = {k: float(np.median([rep["ratios"][k] for rep in runs])) for k in TARGETS}
    return out


def print_paired(p: dict[str, Any]) -> None:
    """The round-by-round figures of :func:`paired`."""
    print(f"\nround by round ({p['rounds']} rounds; median over rounds of baseline / this, "
          f"rounds this tree was faster):")
    for name, v in p["speedup"].items():
        print(f"  {name:42s} {v['median']:6.2f}x  {v['faster_rounds']}/{p['rounds']}")
    for k in TARGETS:
        print(f"  {k:28s} median over rounds: baseline {p['ratios_baseline'][k]:8.2f}   this {p['ratios_this'][k]:8.2f}")


def time_both_trees(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """``args.repeat`` rounds of two child processes, this checkout's and the baseline's, in
    alternating order, so both trees are timed in the same conditions (a child process against this
    long-lived one differed by up to a quarter on the same code): (this tree's merged report, the
    baseline's, and the round-by-round figures of :func:`paired`)."""
    this_tree = str(Path(__file__).resolve().parents[1])
    here: list[dict[str, Any]] = []
    old: list[dict[str, Any]] = []
    for k in range(args.repeat):
        pair = [(here, this_tree), (old, args.baseline)]
        for runs, tree in (pair if k % 2 else pair[::-1]):
            runs.append(time_baseline(tree, args))
    return merge_runs(here), merge_runs(old), paired(here, old)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=100, help="control cycles timed per configuration")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--all", action="store_true", help="also time the other solver combinations")
    ap.add_argument("--nlp", action="store_true", help="also time the nlp:ipopt IK configuration")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time each configuration this many times and keep the run with the lowest median")
    ap.add_argument("--baseline", help="a checkout of the old code to time in the same run; both trees are "
                                       "then timed in child processes, round by round")
    ap.add_argument("--out", type=Path, default=None, help="write the report as JSON")
    ap.add_argument("--no-floor", action="store_true",
                    help="skip the QP floor (the child processes skip it: an old tree may lack what it patches)")
    args = ap.parse_args()

    arm = HPNArm.from_yaml()
    start, T_goal = settle(arm, args.seed)
    print(f"settled at the initial pose: {start['error'][0]:.3f} mm / {start['error'][1]:.3f} deg; "
          f"target {np.round(lie.pose_to_user(T_goal), 1).tolist()}; {args.cycles} cycles each")
    profiler = cProfile.Profile()
    time_config(arm, SolverConfig(), start, T_goal, args.cycles, args.seed, profiler)
    meta = {"machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                        "compiled": arm.backend},
            "initial_pose": list(INITIAL_POSE), "target_pose": lie.pose_to_user(T_goal).tolist(),
            "cycles": args.cycles, "repeat": args.repeat}
    baseline = None
    if args.baseline:
        report, baseline, rounds = time_both_trees(args)
        report.update(meta, profile_default=top_costs(profiler, args.cycles))
    else:
        report = build_report(time_here(arm, start, T_goal, args), fk_jc_unit_us(arm, args.seed),
                              top_costs(profiler, args.cycles), meta)
    configs = report["configurations"]
    if not args.no_floor:
        report["qp_floor"] = qp_floor(lambda: time_config(arm, SolverConfig(), start, T_goal, args.cycles, args.seed),
                                      args.cycles, configs[PAPER]["median_cycle_ms"], report["unit"]["fk_jc_us"])
    print_table(report)
    if not args.no_floor:
        print_floor(report["qp_floor"], configs[DEFAULT]["median_cycle_ms"])
    if baseline is not None:
        report["baseline"] = baseline
        report["comparison"] = {**compare(report, baseline), "paired": rounds}
        print_comparison(report)
        print_paired(rounds)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2))
        print(f"wrote {args.out}")

if __name__ == "__main__":
    main()
