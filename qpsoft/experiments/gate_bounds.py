"""The measurement gate's motion bounds, derived from the plant instead of chosen by eye.

The jump gate (:mod:`qpsoft.control.stages.gate`) bounds how far the end effector (in the arm frame,
relative to the PRA rotor), its orientation and θ_rot can move between two accepted frames. This
protocol runs every preset (by default under the ``qpsoft`` algorithm, whose steps are capped; the
paper algorithm's uncapped steps move the tip up to ~3x faster, and such frames are re-acquired
through the safe state) on the tuning seed's targets (never an evaluation
seed, :mod:`.tuning`), records the *true* motion between consecutive control cycles, and sets each
end-effector bound to ``margin`` × the largest rate seen (noise has its own allowance in the gate).
The PRA rate bound stays physical (the rotor's open-loop rate under full differential pressure): a
held command followed by a release moves the rotor faster than any regulation run does, and a bound
from the closed loop rejected such valid frames. Its closed-loop peak is reported beside it.

    python experiments/derive_gate_bounds.py --targets 4 --out results/gate_bounds [--write]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import lie
from ..control import SoftArmController
from ..control.runner import run_cycles
from ..control.stages.gate import parse_frame
from ..errors import InputError
from ..interface import Measurement
from .common import controller_arm, parallel_map, seeded_plant
from .tuning import EVALUATION_SEEDS, TUNING_SEED, write_model_values

GATE_KEYS = {"ee_speed": "measurement_gate.max_ee_speed_m_per_s",
             "angular_rate": "measurement_gate.max_angular_rate_deg_per_s",
             "pra_rate": "measurement_gate.max_pra_rate_deg_per_s"}

WRITTEN = ("ee_speed", "angular_rate")  # the PRA rate bound is physical (module docstring)


@dataclass(frozen=True)
class RateTask:
    preset: str
    algorithm: str
    target_index: int
    T_goal: np.ndarray
    initial: Any
    plant: str
    seed: int
    duration_s: float


def _true_frame(plant: Any) -> Any:
    """The plant's true pose as a gate frame (the gate's own arm-frame formula)."""
    tr = plant.truth()
    _, frame = parse_frame(Measurement(tr.t, tr.T_world_ee, tr.theta_rot, True), 1e-6)
    return frame


def peak_rates(task: RateTask) -> dict[str, float]:
    """Largest true end-effector speed [m/s], angular rate and PRA rate [deg/s] between cycles."""
    plant = seeded_plant(task.plant, [task.seed, task.target_index])
    init = task.initial
    init.reset(plant)
    # the paper algorithm with the analytic J_c: the same iterates as its finite differences, faster
    ctrl = SoftArmController(controller_arm(), preset=task.preset, algorithm=task.algorithm,
                             jacobian="analytic" if task.algorithm == "paper" else None)
    ctrl.reset(init.arm_commands, init.pra_commands)
    ctrl.set_goal(task.T_goal)
    frames = [_true_frame(plant)]
    period = ctrl.params.period
    run_cycles(plant, ctrl, int(round(task.duration_s / period)), period,
               on_cycle=lambda c: frames.append(_true_frame(plant)) and None)
    v = w = r = 0.0
    for a, b in zip(frames[:-1], frames[1:]):
        dt = b.t - a.t
        if dt <= 0.0:
            continue
        v = max(v, np.linalg.norm(b.T_arm[:3, 3] - a.T_arm[:3, 3]) / dt)
        w = max(w, math.degrees(np.linalg.norm(lie.pose_error_unchecked(a.T_arm, b.T_arm)[3:])) / dt)
        r = max(r, math.degrees(abs(b.theta_rot - a.theta_rot)) / dt)
    return {"ee_speed": v, "angular_rate": w, "pra_rate": r}


def derive_gate_bounds(n_targets: int = 4, presets: Sequence[str] | None = None,
                       algorithms: Sequence[str] = ("qpsoft",), duration_s: float = 20.0,
                       margin: float = 3.0, plant: str = "default", seed: int = TUNING_SEED,
                       workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Run the protocol (module docstring): the peak rates seen and the bounds ``margin`` × peak.

    Raises:
        InputError: an evaluation seed, ``margin`` < 1, or bad counts/durations.
    """
    from ..control.presets import PRESETS
    from .table2 import Table2Config, sample_targets, settle_initial_state

    if seed in EVALUATION_SEEDS:
        raise InputError(f"seed {seed} is an evaluation seed {EVALUATION_SEEDS}; derive the bounds on another")
    if not (n_targets >= 1 and 1.0 <= margin < math.inf and 1.0 <= duration_s < math.inf):
        raise InputError(f"n_targets >= 1, margin >= 1 and duration_s >= 1 s required, got "
                         f"{n_targets}, {margin}, {duration_s}")
    presets = tuple(presets or PRESETS)
    cfg = Table2Config(seed=seed, n_targets=n_targets, plant=plant, return_s=0.0)
    targets = sample_targets(cfg).poses
    init = settle_initial_state(cfg)
    tasks = [RateTask(p, a, k, T, init, plant, seed, duration_s)
             for a in algorithms for p in presets for k, T in enumerate(targets)]
    runs = parallel_map(peak_rates, tasks, workers, progress, "gate-bound runs")
    peak = {k: max(r[k] for r in runs) for k in GATE_KEYS}
    return {"settings": {"seed": seed, "n_targets": n_targets, "presets": list(presets),
                         "algorithms": list(algorithms), "duration_s": duration_s, "margin": margin,
                         "plant": plant},
            "peak": peak, "bounds": {k: margin * v for k, v in peak.items()},
            "per_run": [{"preset": t.preset, "algorithm": t.algorithm, "target": t.target_index, **r}
                        for t, r in zip(tasks, runs)]}


def write_gate_bounds(result: dict[str, Any], path: Any = None) -> Any:
    """Write the derived bounds into the control model file, with the protocol in the reason."""
    s = result["settings"]
    values = {GATE_KEYS[k]: float(f"{v:.3g}") for k, v in result["bounds"].items() if k in WRITTEN}
    reason = (f"{s['margin']:g} x the peak true rate over {s['n_targets']} tuning-seed-{s['seed']} targets, every "
              f"preset under {'/'.join(s['algorithms'])} on the {s['plant']} plant "
              "(experiments/derive_gate_bounds.py)")
    return write_model_values(values, reason, path)
