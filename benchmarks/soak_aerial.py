"""Soak of the System A controller: many 200 Hz cycles on the default aerial plant with corrupted frames.

The plant's ``measure()`` is wrapped so that a share of the state estimates (default 20 %) is
corrupted, spread over every class the measurement gate must catch: a reflected or non-orthonormal
attitude, jumps of the base position, velocity, attitude, body rates and servo angles, servo angles
outside the range, impossible servo rates, time stamps going backwards, repeated, NaN or from the
future, non-numeric fields, wrong shapes and non-finite fields. Each jump exceeds the largest
physical motion over the longest gap the gate can see outside its safe state (``reject_limit``
periods, 25 ms; e.g. 36 deg of attitude at the gate's 2000 rad/s^2), so every corrupted frame is
physically impossible. Now and then a burst of consecutive corrupted frames drives the controller
into its safe state and out again. The EE target steps every second, inside the arm's workspace or
far outside it (projected), and the base reference jumps within ±0.1 m (±0.05 m vertically) of the
hover point. Every command is checked against its ranges (rotor speeds, hence unit thrusts; tilt
angles; servo targets). Printed: cycles run, corrupted frames by class, frames rejected by reason,
corrupted frames used as valid (must be 0), commands out of range (must be 0), deadline overruns.

    python benchmarks/soak_aerial.py [--cycles 10000] [--seed 0] [--rate 0.2] [--scheme decoupled]
                                     [--unreachable 0.3]
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from types import SimpleNamespace
from typing import Any

import numpy as np
from _soak import CorruptingPlantBase

from qpsoft import lie
from qpsoft.control.aerial import AerialController, AerialReference
from qpsoft.interface import AerialMeasurement
from qpsoft.sim.aerial_plant import AerialPlant

CLASSES = ("reflection", "not_orthonormal", "position_jump", "velocity_jump", "attitude_jump", "rate_jump",
           "servo_jump", "servo_outside_range", "servo_rate", "time_backwards", "time_repeated", "time_nan",
           "time_future", "non_numeric", "wrong_shape", "non_finite")
GOAL_EVERY = 200  # cycles (1 s at 200 Hz)
UNREACHABLE_SHARE = 0.3
BURST_START = 0.002  # per cycle: a burst of consecutive corrupted frames begins
BURST_LENGTH = (5, 16)  # frames, [lo, hi)
P0 = np.array([0.0, 0.0, 1.5])


def corrupted(kind: str, m: AerialMeasurement, previous: Any, last_t: float, servo_range: tuple[float, float],
              rng: np.random.Generator) -> Any:
    """The clean estimate ``m`` corrupted by ``kind`` (``previous``: the frame delivered before;
    ``last_t``: the plant's stamp of the frame before [s])."""
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    sign = rng.choice([-1.0, 1.0])
    lo, hi = servo_range
    if kind == "reflection":  # a mirrored body axis
        mirror = np.ones(3)
        mirror[rng.integers(0, 3)] = -1.0
        return replace(m, R=m.R @ np.diag(mirror))
    if kind == "not_orthonormal":
        return replace(m, R=m.R @ (np.eye(3) + rng.uniform(0.02, 0.3) * rng.normal(size=(3, 3))))
    if kind == "position_jump":
        return replace(m, p=m.p + rng.uniform(0.05, 1.0) * u)
    if kind == "velocity_jump":
        return replace(m, v=m.v + rng.uniform(3.0, 20.0) * u)
    if kind == "attitude_jump":
        return replace(m, R=m.R @ lie.exp_so3(math.radians(rng.uniform(60.0, 180.0)) * u))
    if kind == "rate_jump":
        return replace(m, gyro=m.gyro + rng.uniform(60.0, 300.0) * u)
    if kind == "servo_jump":  # a jump that stays inside the servo range
        i, step = rng.integers(0, 3), rng.uniform(0.6, 1.5)
        q = m.q.copy()
        q[i] = q[i] + step if q[i] + step <= hi else q[i] - step
        return replace(m, q=q)
    if kind == "servo_outside_range":
        q = m.q.copy()
        q[rng.integers(0, 3)] = hi + rng.uniform(0.2, 2.0) if sign > 0 else lo - rng.uniform(0.2, 2.0)
        return replace(m, q=q)
    if kind == "servo_rate":
        qd = m.qd.copy()
        qd[rng.integers(0, 3)] = sign * rng.uniform(25.0, 200.0)
        return replace(m, qd=qd)
    if kind == "time_backwards":
        return replace(m, t=last_t - rng.uniform(0.001, 1.0))
    if kind == "time_repeated":  # the stream stalls: the frame before, delivered again
        return previous
    if kind == "time_nan":
        return replace(m, t=float("nan"))
    if kind == "time_future":
        return replace(m, t=last_t + rng.uniform(0.1, 100.0))
    if kind == "non_numeric":
        return [replace(m, t="t"), replace(m, p=m.p.astype(str)), replace(m, q=np.array([True, False, True])),
                replace(m, R=[[1.0, 0.0], [0.0]]), replace(m, gyro=None),
                SimpleNamespace(t=m.t, p=m.p, v=m.v)][rng.integers(0, 6)]
    if kind == "wrong_shape":
        return [replace(m, q=np.zeros(4)), replace(m, R=np.eye(4)), replace(m, p=m.p[:2])][rng.integers(0, 3)]
    if kind == "non_finite":
        name = ("p", "R", "v", "gyro", "accel", "q", "qd")[rng.integers(0, 7)]
        x = np.array(getattr(m, name), dtype=float)
        x.flat[rng.integers(0, x.size)] = rng.choice([np.nan, np.inf, -np.inf])
        return replace(m, **{name: x})
    raise ValueError(f"unknown corruption class '{kind}'")


class CorruptingPlant(CorruptingPlantBase):
    """The plant with a ``measure()`` that corrupts a share ``rate`` of the frames (all classes equally
    often), plus bursts of consecutive corrupted frames.

    Attributes:
        kind: the class of the frame delivered last ("" when clean).
    """

    def __init__(self, plant: AerialPlant, rate: float, rng: np.random.Generator,
                 servo_range: tuple[float, float]) -> None:
        super().__init__(plant, rate, rng)
        self.servo_range = servo_range
        self.burst = 0

    def measure(self) -> Any:
        m = self.plant.measure()
        clean_t = m.t
        self.kind = ""
        if self.previous is not None:
            if self.burst == 0 and self.rate > 0.0 and self.rng.uniform() < BURST_START:
                self.burst = int(self.rng.integers(*BURST_LENGTH))
            if self.burst > 0 or self.rng.uniform() < self.rate:
                self.burst = max(self.burst - 1, 0)
                self.kind = CLASSES[self.rng.integers(len(CLASSES))]
                m = corrupted(self.kind, m, self.previous, self.last_t, self.servo_range, self.rng)
        self.previous = m
        self.last_t = max(self.last_t, clean_t)  # the plant's own stamp, whatever was delivered
        return m


@dataclass
class SoakResult:
    cycles: int = 0
    corrupted: Counter = field(default_factory=Counter)  # by class
    rejected: Counter = field(default_factory=Counter)  # by reason
    corrupted_used: Counter = field(default_factory=Counter)  # by class: must stay empty
    clean_rejected: Counter = field(default_factory=Counter)  # by reason
    out_of_range: int = 0
    overruns: int = 0
    safe_states: int = 0
    recoveries: int = 0
    goals: Counter = field(default_factory=Counter)
    max_base_error_m: float = 0.0
    diverged_at: int | None = None
    wall_s: float = 0.0


def in_range(cmd: Any, ctl: AerialController) -> bool:
    """Finite commands of the right shapes: rotor speeds in [0, ω_max] (so every unit thrust within
    its limit), tilt angles in [−π, π], servo targets in the servo range."""
    q, w, tilt = (np.asarray(x, dtype=float) for x in (cmd.q_ref, cmd.rotor_speed, cmd.tilt))
    if q.shape != (3,) or tilt.shape != (6,) or w.shape not in ((6,), (6, 2)):
        return False
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(w)) and np.all(np.isfinite(tilt))):
        return False
    w_max, d = ctl.omav.params.rotor_speed_max, ctl.delta
    return bool(np.all(w >= 0.0) and np.all(w <= w_max + 1e-9) and np.all(np.abs(tilt) <= math.pi + 1e-12)
                and np.all(q >= d.q_min - 1e-12) and np.all(q <= d.q_max + 1e-12))


def random_reference(rng: np.random.Generator, ctl: AerialController,
                     unreachable: float = UNREACHABLE_SHARE) -> tuple[str, AerialReference]:
    """A hover reference near P0 with an EE target inside the arm's reach or, with probability
    ``unreachable``, 0.3–0.6 m outside it."""
    p_B = P0 + np.r_[rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.05, 0.05)]
    nominal = p_B + ctl.mount.p_D + ctl.mount.R_D @ ctl.params.nominal_point
    if rng.uniform() < unreachable:
        d = rng.normal(size=3)
        far = nominal + d / np.linalg.norm(d) * rng.uniform(0.3, 0.6)
        return "unreachable", AerialReference.hover(p_B, np.eye(3), far)
    return "reachable", AerialReference.hover(p_B, np.eye(3), nominal + rng.uniform(-0.05, 0.05, 3))


def soak(cycles: int = 10_000, seed: int = 0, rate: float = 0.2, scheme: str = "decoupled",
         unreachable: float = UNREACHABLE_SHARE) -> SoakResult:
    """Run ``cycles`` control cycles with a share ``rate`` of corrupted frames and a share
    ``unreachable`` of EE targets outside the arm's reach; count what happened."""
    rng = np.random.default_rng([seed, 21])
    ctl = AerialController.from_yaml(scheme=scheme)
    inner = AerialPlant.from_yaml()
    ref = AerialReference.hover(P0, np.eye(3), P0 + ctl.mount.p_D + ctl.mount.R_D @ ctl.params.nominal_point)
    inner.reset(ref.p_B, ref.R_B, ctl.q_nominal, rng=np.random.default_rng([seed, 22]))
    plant = CorruptingPlant(inner, rate, np.random.default_rng([seed, 23]), (ctl.delta.q_min, ctl.delta.q_max))
    ctl.reset(inner.measure())
    res = SoakResult()
    was_safe = False
    start = time.perf_counter()
    for k in range(cycles):
        if k % GOAL_EVERY == 0 and k > 0:
            kind, ref = random_reference(rng, ctl, unreachable)
            res.goals[kind] += 1
        m = plant.measure()
        cmd, st = ctl.step(m, ref)
        _count(res, plant.kind, st)
        res.safe_states += st.safe_state and not was_safe
        was_safe = st.safe_state
        res.out_of_range += not in_range(cmd, ctl)
        plant.command(cmd)
        plant.advance(ctl.params.dt)
        res.cycles += 1
        if not np.all(np.isfinite(inner.x)):
            res.diverged_at = k
            break
        res.max_base_error_m = max(res.max_base_error_m, float(np.linalg.norm(inner.p - ref.p_B)))
    res.wall_s = time.perf_counter() - start
    return res


def _count(res: SoakResult, kind: str, st: Any) -> None:
    res.overruns += st.deadline_overrun
    res.recoveries += st.recovered
    if st.measurement_rejected:
        res.rejected[st.measurement_rejected] += 1
    if kind:
        res.corrupted[kind] += 1
        if not st.measurement_rejected:
            res.corrupted_used[kind] += 1
    elif st.measurement_rejected:
        res.clean_rejected[st.measurement_rejected] += 1


def report(res: SoakResult) -> str:
    """The soak figures as text."""
    n_bad = sum(res.corrupted.values())
    lines = [f"cycles run: {res.cycles} in {res.wall_s:.1f} s" + (f" (plant diverged at cycle {res.diverged_at})"
                                                                   if res.diverged_at is not None else ""),
             f"references: {dict(res.goals)}",
             f"corrupted frames: {n_bad} ({n_bad / max(res.cycles, 1):.1%}); by class:"]
    lines += [f"  {c}: {res.corrupted[c]}" for c in CLASSES]
    lines += [f"frames rejected: {sum(res.rejected.values())}; by reason: {dict(sorted(res.rejected.items()))}",
              f"clean frames held by the gate: {sum(res.clean_rejected.values())} {dict(res.clean_rejected)}",
              f"safe state entered: {res.safe_states} times, left: {res.recoveries} times",
              f"corrupted frames used as valid: {sum(res.corrupted_used.values())} {dict(res.corrupted_used)}",
              f"commands out of range: {res.out_of_range}",
              f"largest true base distance from its reference (its steps reach 0.3 m): "
              f"{res.max_base_error_m * 1e3:.1f} mm",
              f"deadline overruns flagged (wall time, this machine): {res.overruns}"]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rate", type=float, default=0.2, help="share of corrupted frames")
    ap.add_argument("--scheme", default="decoupled", choices=("decoupled", "whole_body"))
    ap.add_argument("--unreachable", type=float, default=UNREACHABLE_SHARE,
                    help="share of EE targets 0.3-0.6 m outside the arm's reach")
    args = ap.parse_args()
    if args.cycles < 1 or args.seed < 0 or not (0.0 <= args.rate <= 1.0 and 0.0 <= args.unreachable <= 1.0):
        ap.error("need --cycles >= 1, --seed >= 0, --rate and --unreachable in [0, 1]")
    res = soak(args.cycles, args.seed, args.rate, args.scheme, args.unreachable)
    print(report(res))
    if sum(res.corrupted_used.values()) or res.out_of_range or res.diverged_at is not None:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
