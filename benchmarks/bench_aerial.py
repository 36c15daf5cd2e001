"""Speed benchmark for System A (issue targets: delta FK + Jacobian ≤ 20 µs per call; one plant step
≤ 100 µs, so 30 s at 400 Hz simulate in ≤ 2 s).

Measures, on the same machine in one run, the per-call median [µs] of:

* delta FK, Jacobian, FK + Jacobian in one call (``Delta.fk_jacobian``), IK;
* the coupling wrench δ of the complete and the simplified model (one packed call);
* the pseudoinverse and QP (daqp) wrench allocation of the tilt-rotor base, the QP also in the
  direct DAQP form the control cycle uses;
* one step of the aerial plant (compiled step; the interpreted fallback for comparison);

and the wall time of a 30 s open-loop hover at 400 Hz (12 000 steps, commands re-packed every step);
and the System A control cycle (``AerialController.step``) on the 1 s/edge cube of the default
(imperfect) vehicle, median and p99 against the paper's 5 ms period at 200 Hz, for both schemes in
the same run: ``decoupled`` (estimation filters, Eq. 6 servo targets, Eq. 10–13 base control with δ,
base allocation QP) and ``whole_body`` (the same estimation and PID, then one QP over base
accelerations, servo accelerations and unit forces). ``headroom`` is 5 ms over the median,
``headroom_p99`` 5 ms over the p99.

``--baseline TREE`` also times both schemes' control cycles with the ``qpsoft`` of another checkout (a
``git worktree`` of the old commit) in a child process of the same run; ``--rounds N`` alternates N
rounds of the two and keeps, per tree and scheme, the round with the lowest median (every round's
median and p99 are in the JSON), for a machine shared with other jobs.

Usage::

    python benchmarks/bench_aerial.py --repeat 2000 --out benchmarks/bench_aerial.json [--baseline TREE]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

from qpsoft.control.aerial import SCHEMES, AerialController, AerialReference, base_reference_for_ee
from qpsoft.control.base_allocation import allocate_base_qp
from qpsoft.experiments.aerial_sim import simulate
from qpsoft.experiments.common import P_B0, ee_start_point
from qpsoft.experiments.trajectories import CubeTrajectory
from qpsoft.robots.aerial_dynamics import ArmDynamics, pack_state
from qpsoft.robots.delta import Delta
from qpsoft.robots.omav import Omav
from qpsoft.sim.aerial_plant import AerialPlant, SensorNoise

from _timing import per_call_median_us, run_in_tree

FK_J_TARGET_US = 20.0
STEP_TARGET_US = 100.0
SIM30_TARGET_S = 2.0


class _TimedController:
    """The controller with the wall time of every ``step`` recorded (everything else passes through)."""

    def __init__(self, controller: AerialController) -> None:
        self._controller = controller
        self.times: list[float] = []

    def __getattr__(self, name: str):
        return getattr(self._controller, name)

    def step(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self._controller.step(*args, **kwargs)
        self.times.append(time.perf_counter() - t0)
        return out


def control_cycle_ms(plant: AerialPlant, seed: int, scheme: str) -> dict[str, float]:
    """Median and p99 [ms] of one scheme's controller step over the 1 s/edge cube (active arm, δ measured)."""
    ctl = AerialController.from_yaml(arm_mode="position", compensation="measured", scheme=scheme)
    cube = CubeTrajectory(ee_start_point(ctl, P_B0, np.eye(3)), 0.1, 1.0, 0.5, 12)
    z = np.zeros(3)

    def reference(t: float) -> AerialReference:
        p, v, a = cube(t)
        return base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p, v, a, np.eye(3), z, z)

    timed = _TimedController(ctl)
    simulate(plant, timed, reference, cube.end, np.random.default_rng(seed), progress=False)
    t = np.asarray(timed.times[1:]) * 1e3  # the first step builds the solver workspaces
    return {"median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)), "steps": int(t.size),
            "headroom": float(ctl.params.dt * 1e3 / np.median(t)),
            "headroom_p99": float(ctl.params.dt * 1e3 / np.percentile(t, 99))}


def _least_disturbed(rounds: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    """Per scheme, the figures of the round with the lowest median, with every round's median and p99."""
    out = {}
    for scheme in rounds[0]:
        best = dict(min((r[scheme] for r in rounds), key=lambda c: c["median_ms"]))
        best["rounds"] = [{"median_ms": r[scheme]["median_ms"], "p99_ms": r[scheme]["p99_ms"]} for r in rounds]
        out[scheme] = best
    return out


def compared_cycles(tree: str | None, seed: int, rounds: int) -> tuple[dict | None, dict[str, dict[str, float]]]:
    """(the baseline's record or None, this tree's control cycles): ``rounds`` alternating rounds, the
    baseline's child process first in each, so both trees see the machine at nearly the same times."""
    base_rounds, own_rounds = [], []
    for _ in range(max(rounds, 1)):
        if tree:
            base_rounds.append(run_in_tree(__file__, tree, ["--seed", str(seed), "--cycle-only"]))
        own_rounds.append({scheme: control_cycle_ms(AerialPlant.from_yaml(), seed, scheme) for scheme in SCHEMES})
    baseline = None
    if tree:
        baseline = dict(base_rounds[0], control_cycle=_least_disturbed([r["control_cycle"] for r in base_rounds]))
    return baseline, _least_disturbed(own_rounds)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2000, help="timing rounds per entry")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    ap.add_argument("--baseline", help="a checkout of the old code whose control cycles to time in the same run")
    ap.add_argument("--rounds", type=int, default=1,
                    help="alternating rounds of the baseline's and this tree's control cycles; each tree's figures "
                         "are those of its round with the lowest median (the least disturbed on a shared machine)")
    ap.add_argument("--cycle-only", action="store_true", help=argparse.SUPPRESS)  # the baseline child
    args = ap.parse_args(argv)
    if args.cycle_only:
        cycle = {scheme: control_cycle_ms(AerialPlant.from_yaml(), args.seed, scheme) for scheme in SCHEMES}
        args.out.write_text(json.dumps({"control_cycle": cycle}, indent=2))
        return 0
    baseline, cycle = compared_cycles(args.baseline, args.seed, args.rounds)
    rng = np.random.default_rng(args.seed)
    rows: list[tuple[str, float, str]] = []

    delta = Delta.from_yaml()
    pts = delta.sample_workspace(200, rng)
    qs = [delta.ik(p) for p in pts]
    rows.append(("delta FK", per_call_median_us(delta.fk, qs, args.repeat), "µs/call"))
    rows.append(("delta Jacobian", per_call_median_us(delta.jacobian, qs, args.repeat), "µs/call"))
    fkj = per_call_median_us(delta.fk_jacobian, qs, args.repeat)
    rows.append(("delta FK + Jacobian", fkj, f"µs/call (target ≤ {FK_J_TARGET_US:g})"))
    rows.append(("delta IK", per_call_median_us(delta.ik, list(pts), args.repeat), "µs/call"))

    xs = [pack_state(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), q, rng.normal(size=3),
                     rng.normal(size=3)) for q in qs]
    for model in ("complete", "simplified"):
        for compiled in (False, True):
            arm = ArmDynamics.from_yaml(model, compiled=compiled)
            kind = "compiled" if arm.compiled else "interpreted"
            rows.append((f"coupling wrench δ ({model}, {kind})", per_call_median_us(arm.wrench_fun, xs, args.repeat),
                         "µs/call"))

    omav = Omav.from_yaml()
    ws = [np.r_[rng.normal(0, 5, 3) + [0, 0, 53.0], rng.normal(0, 1, 3)] for _ in range(200)]
    rows.append(("allocation pinv", per_call_median_us(omav.allocate_pinv, ws, args.repeat), "µs/call"))
    qp_us = per_call_median_us(partial(allocate_base_qp, omav), ws, max(args.repeat // 10, 50))
    rows.append(("allocation QP (daqp)", qp_us, "µs/call"))
    from qpsoft.control.aerial.daqp_direct import DirectBaseAllocation  # here: a baseline tree may lack it

    rows.append(("allocation QP (daqp, direct form of the control cycle)",
                 per_call_median_us(DirectBaseAllocation(omav), ws, args.repeat), "µs/call"))

    t0 = time.perf_counter()
    plant = AerialPlant.from_yaml(noise=SensorNoise())
    build_s = time.perf_counter() - t0
    q0 = delta.ik([0.0, 0.0, 0.24])
    plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)  # applies the hover command
    step = per_call_median_us(lambda _: plant.advance(plant.dt), [None], args.repeat)
    rows.append((f"plant step ({'compiled' if plant.compiled else 'interpreted'})", step,
                 f"µs/step (target ≤ {STEP_TARGET_US:g})"))
    interp = AerialPlant.from_yaml(noise=SensorNoise(), compiled=False)
    interp.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    rows.append(("plant step (interpreted)", per_call_median_us(lambda _: interp.advance(interp.dt), [None],
                                                                max(args.repeat // 10, 50)), "µs/step"))
    plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    n = round(30.0 / plant.dt)
    t0 = time.perf_counter()
    for _ in range(n):
        plant.advance(plant.dt)
    sim30 = time.perf_counter() - t0
    rows.append((f"30 s at {1 / plant.dt:.0f} Hz ({n} steps)", sim30, f"s wall (target ≤ {SIM30_TARGET_S:g})"))
    rows.append(("plant build (incl. C compile or cache load)", build_s, "s"))
    for scheme, c in cycle.items():
        rows.append((f"control cycle, {scheme}: median", c["median_ms"], f"ms ({c['steps']} steps)"))
        rows.append((f"control cycle, {scheme}: p99", c["p99_ms"], "ms"))
        rows.append((f"control cycle, {scheme}: headroom vs 5 ms (median)", c["headroom"], "x"))
        rows.append((f"control cycle, {scheme}: headroom vs 5 ms (p99)", c["headroom_p99"], "x"))

    if baseline is not None:
        for scheme, c in baseline["control_cycle"].items():
            rows.append((f"baseline control cycle, {scheme}: median / p99", c["median_ms"], f"/ {c['p99_ms']:.3f} ms"))
            rows.append((f"baseline control cycle, {scheme}: headroom vs 5 ms (p99)", c["headroom_p99"], "x"))
            new = cycle[scheme]
            rows.append((f"speed-up over the baseline, {scheme}: median / p99", c["median_ms"] / new["median_ms"],
                         f"/ {c['p99_ms'] / new['p99_ms']:.2f} x"))
    print(f"System A speed — {platform.processor() or platform.machine()}, Python {sys.version.split()[0]}")
    w = max(len(r[0]) for r in rows)
    for name, val, unit in rows:
        print(f"  {name:<{w}}  {val:10.2f}  {unit}")
    ok = fkj <= FK_J_TARGET_US and step <= STEP_TARGET_US and sim30 <= SIM30_TARGET_S
    print("targets met" if ok else "targets NOT met")
    if args.out is not None:
        out = {name: val for name, val, _ in rows}
        out["control_cycle"] = cycle
        if baseline is not None:
            out["baseline"] = baseline
        args.out.write_text(json.dumps(out, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
