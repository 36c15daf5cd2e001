"""Soak of the System S controller: many cycles on the default plant with corrupted frames.

The plant's ``measure()`` is wrapped so that a share of the frames (default 20 %) is corrupted,
spread over every class the measurement gate must catch: a reflection (det R = −1), a bad last
row, a non-orthonormal rotation, θ_rot outside the stroke, a 0.5 m jump, a time stamp going
backwards, a repeated frame, a NaN time stamp, non-numeric fields and a dropout. Goals change every
few seconds, reachable ones and ones far outside the workspace. Every command is checked against
the valve ranges. Printed: cycles run, corrupted frames by class, frames rejected, corrupted frames
used as valid (must be 0), commands out of range (must be 0), deadline overruns flagged.

    python benchmarks/soak_control.py [--cycles 10000] [--seed 0] [--rate 0.2] [--preset full]
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from _soak import CorruptingPlantBase

from qpsoft import lie
from qpsoft.control import SoftArmController
from qpsoft.interface import Measurement
from qpsoft.sim import make_plant
from qpsoft.sim.workspace import sample_workspace

CLASSES = ("reflection", "bad_last_row", "not_orthonormal", "theta_outside_stroke", "jump", "time_backwards",
           "time_repeated", "time_nan", "non_numeric", "dropout")
JUMP_M = 0.5
GOAL_EVERY = 50  # cycles (5 s at 10 Hz)
UNREACHABLE_SHARE = 0.3


def corrupted(kind: str, m: Measurement, previous: Any, last_t: float, stroke: tuple[float, float],
              rng: np.random.Generator) -> Any:
    """The clean frame ``m`` corrupted by ``kind`` (``previous``: the frame delivered before;
    ``last_t``: the newest finite time stamp delivered [s])."""
    T = np.array(m.T_world_ee, dtype=float)
    if kind == "reflection":  # a marker swap mirrors one body axis
        mirror = np.ones(3)
        mirror[rng.integers(0, 3)] = -1.0
        T[:3, :3] = T[:3, :3] @ np.diag(mirror)
    elif kind == "bad_last_row":
        T[3, rng.integers(0, 4)] += rng.choice([-1.0, 1.0]) * rng.uniform(0.01, 1.0)
    elif kind == "not_orthonormal":
        T[:3, :3] = T[:3, :3] @ (np.eye(3) + rng.uniform(0.02, 0.3) * rng.normal(size=(3, 3)))
    elif kind == "theta_outside_stroke":
        side = rng.choice([0, 1])
        theta = stroke[side] + (1.0 if side else -1.0) * math.radians(rng.uniform(10.0, 200.0))
        return Measurement(m.t, T, theta, True)
    elif kind == "jump":
        d = rng.normal(size=3)
        T[:3, 3] += JUMP_M * d / np.linalg.norm(d)
    elif kind == "time_backwards":
        return Measurement(last_t - rng.uniform(0.01, 1.0), T, m.theta_rot, True)
    elif kind == "time_repeated":  # the stream stalls: the frame before, delivered again
        return previous
    elif kind == "time_nan":
        return Measurement(float("nan"), T, m.theta_rot, True)
    elif kind == "non_numeric":
        return [Measurement("t", T, m.theta_rot, True), Measurement(m.t, T.astype(str), m.theta_rot, True),
                Measurement(m.t, T, "0.1 rad", True), Measurement(m.t, [[1.0, 0.0], [0.0]], m.theta_rot, True),
                Measurement(m.t, T, None, True)][rng.integers(0, 5)]
    elif kind == "dropout":
        return Measurement(m.t, np.full((4, 4), np.nan), float("nan"), False)
    return Measurement(m.t, T, m.theta_rot, True)


class CorruptingPlant(CorruptingPlantBase):
    """A plant whose ``measure()`` corrupts a share ``rate`` of the frames, all classes equally often.

    Attributes:
        kind: the class of the frame delivered last ("" when clean).
    """

    def __init__(self, plant: Any, rate: float, rng: np.random.Generator) -> None:
        super().__init__(plant, rate, rng)
        self.stroke = tuple(plant.params.hpn.pra.stroke)

    def measure(self) -> Any:
        m = self.plant.measure()
        self.kind = ""
        if self.previous is not None and self.rng.uniform() < self.rate:
            self.kind = CLASSES[self.rng.integers(len(CLASSES))]
            m = corrupted(self.kind, m, self.previous, self.last_t, self.stroke, self.rng)
        self.previous = m
        t = getattr(m, "t", None)
        if isinstance(t, float) and math.isfinite(t):
            self.last_t = max(self.last_t, t)
        return m


@dataclass
class SoakResult:
    cycles: int = 0
    corrupted: Counter = field(default_factory=Counter)  # by class
    rejected: Counter = field(default_factory=Counter)  # by reason
    lost: int = 0
    corrupted_used: Counter = field(default_factory=Counter)  # by class: must stay empty
    clean_rejected: int = 0
    out_of_range: int = 0
    overruns: int = 0
    safe_states: int = 0
    goals: Counter = field(default_factory=Counter)
    wall_s: float = 0.0


def random_goal(rng: np.random.Generator, reachable: list[np.ndarray]) -> tuple[str, np.ndarray]:
    """A plant-reachable pose from ``reachable``, or one 0.9–1.5 m from the base in any orientation."""
    if rng.uniform() < UNREACHABLE_SHARE:
        d = rng.normal(size=3)
        return "unreachable", lie.transform(lie.exp_so3(rng.uniform(-np.pi, np.pi, 3)),
                                            d / np.linalg.norm(d) * rng.uniform(0.9, 1.5))
    return "reachable", reachable[rng.integers(len(reachable))]


def in_range(cmd: Any, hpn: Any) -> bool:
    """Finite commands of the right shapes inside the arm and PRA valve ranges."""
    a, p = np.asarray(cmd.arm_pressures), np.asarray(cmd.pra_pressures)
    return (a.shape == (16,) and p.shape == (2,) and bool(np.all(np.isfinite(a)) and np.all(np.isfinite(p)))
            and bool(np.all(a >= hpn.p_min) and np.all(a <= hpn.p_max))
            and bool(np.all(p >= hpn.pra.p_min) and np.all(p <= hpn.pra.p_max)))


def soak(cycles: int = 10_000, seed: int = 0, rate: float = 0.2, preset: str = "full") -> SoakResult:
    """Run ``cycles`` control cycles with a share ``rate`` of corrupted frames; count what happened."""
    rng = np.random.default_rng([seed, 11])
    inner = make_plant("default", seed=seed)
    inner.reset()
    hpn = inner.params.hpn
    plant = CorruptingPlant(inner, rate, np.random.default_rng([seed, 12]))
    reachable = list(sample_workspace(64, seed=seed, modes=("uniform",)).T_world_ee)
    ctrl = SoftArmController(preset=preset)
    ctrl.reset()
    res = SoakResult()
    was_safe = False
    start = time.perf_counter()
    for k in range(cycles):
        if k % GOAL_EVERY == 0:
            kind, T_goal = random_goal(rng, reachable)
            ctrl.set_goal(T_goal)
            res.goals[kind] += 1
        m = plant.measure()
        cmd = ctrl.step(m)
        st = cmd.status
        _count(res, plant.kind, st)
        res.safe_states += st.safe_state and not was_safe
        was_safe = st.safe_state
        res.out_of_range += not in_range(cmd, hpn)
        plant.command(cmd)
        plant.advance(ctrl.params.period)
        res.cycles += 1
    res.wall_s = time.perf_counter() - start
    return res


def _count(res: SoakResult, kind: str, st: Any) -> None:
    res.overruns += st.deadline_overrun
    res.lost += st.measurement_lost
    if st.measurement_rejected:
        res.rejected[st.measurement_rejected] += 1
    used = not (st.measurement_lost or st.measurement_rejected)
    if kind:
        res.corrupted[kind] += 1
        if used:
            res.corrupted_used[kind] += 1
    elif st.measurement_rejected:
        res.clean_rejected += 1


def report(res: SoakResult) -> str:
    """The soak figures as text."""
    lines = [f"cycles run: {res.cycles} in {res.wall_s:.1f} s",
             f"goals: {dict(res.goals)}",
             f"corrupted frames: {sum(res.corrupted.values())} "
             f"({sum(res.corrupted.values()) / max(res.cycles, 1):.1%}); by class:"]
    lines += [f"  {c}: {res.corrupted[c]}" for c in CLASSES]
    lines += [f"frames rejected: {sum(res.rejected.values())}; by reason: {dict(sorted(res.rejected.items()))}",
              f"frames lost (dropouts, held): {res.lost}",
              f"clean frames held by the gate (safe state / recovery): {res.clean_rejected}",
              f"safe state entered: {res.safe_states} times",
              f"corrupted frames used as valid: {sum(res.corrupted_used.values())} {dict(res.corrupted_used)}",
              f"commands out of the valve range: {res.out_of_range}",
              f"deadline overruns flagged: {res.overruns}"]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rate", type=float, default=0.2, help="share of corrupted frames")
    ap.add_argument("--preset", default="full")
    args = ap.parse_args()
    if args.cycles < 1 or args.seed < 0 or not 0.0 <= args.rate <= 1.0:
        ap.error("need --cycles >= 1, --seed >= 0 and --rate in [0, 1]")
    res = soak(args.cycles, args.seed, args.rate, args.preset)
    print(report(res))
    if sum(res.corrupted_used.values()) or res.out_of_range:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
