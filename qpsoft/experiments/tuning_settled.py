"""Choosing the arm loop's gains and dead-band for the settled phase of a regulation, on the Table II
targets of the tuning seed (never an evaluation seed), as :mod:`.tuning` chooses the other gains:

    python experiments/tune_system_s.py --settled --out results/tuning_settled --write

Near its goal the Eq. (11) loop chases an arm-frame error read one cycle late through 0.2 mm of
marker noise and the rotor-heading noise, and the plant answers a small pressure change through its
TPU hysteresis play, sometimes in a jump of a few mm: the loop hunts, and whether a trial fails
2 mm / 1° depends on where the hunt stands at t = 30 s. The search scores that directly.

Each candidate is scored on ``n_targets`` Table II targets of the tuning seed with ``full``,
``no_pbks`` and ``torsion_free`` (the presets that settle; the same gains for all presets, as every
gain) by

1. whether its Fig. 9 roll or Fig. 8 regulation (tuning seed) misses the paper's means
   (:data:`~.tuning.TRACKING_TARGETS`): a candidate that does ranks after every one that does not;
2. the Table II failures at 5 mm / 2° plus those at 2 mm / 1°;
3. the hunt: the share of the cycles of the last 10 s outside 2 mm / 1°, averaged over the trials
   (the chance that a trial read at an instant of its settled phase fails the high-accuracy bar);
4. the mean steady-state position error [mm].

Every start (the Table II, Fig. 9 and Fig. 8 settles) is settled by the candidate's own controller,
as the packaged controller settles it once the candidate is written. The search is
:func:`~.tuning.coordinate_search` over :data:`SETTLED_GRID` from the model file's
values. The dead-band (:func:`~qpsoft.control.stages.arm.deadband`) enters as one value, its
position band [mm]; its orientation band keeps the ratio of the arm-frame noise
(:data:`DEADBAND_DEG_PER_MM`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import lie
from ..control.params import load_control_params
from ..errors import InputError
from .common import INITIAL_POSE, parallel_map, settle_at
from .tuning import (
    EVALUATION_SEEDS,
    HUNT_WINDOW_S,
    TRACKING_TARGETS,
    TUNING_SEED,
    TuningResult,
    TuningTask,
    _tracking_trial,
    apply_gains,
    coordinate_search,
    current_gains,
    run_tuning_trial,
)

#: the orientation band per mm of position band: the arm-frame noise, ~1.4 mm (0.2 mm of marker noise
#: and 0.15 deg of rotor heading at a 0.55 m reach) against ~0.18 deg (0.1 + 0.15 deg)
DEADBAND_DEG_PER_MM = 0.13
SETTLED_GRID: dict[str, tuple[float, ...]] = {
    "arm_kp": (0.05, 0.1, 0.2, 0.3),
    "arm_ki": (0.2, 0.25, 0.35, 0.5),
    "arm_deadband": (0.0, 0.25, 0.5, 1.0, 1.5),  # [mm] position band (orientation: DEADBAND_DEG_PER_MM of it)
}
SETTLED_PRESETS = ("full", "no_pbks", "torsion_free")


def gains_of(candidate: dict[str, float]) -> dict[str, float]:
    """The tunable gains (file units, :data:`~.tuning.GAINS` names) of a search candidate: its
    ``arm_deadband`` [mm] as the position and orientation bands."""
    out = {k: v for k, v in candidate.items() if k != "arm_deadband"}
    if "arm_deadband" in candidate:
        mm = float(candidate["arm_deadband"])
        out.update(arm_deadband_pos=mm, arm_deadband_rot=round(DEADBAND_DEG_PER_MM * mm, 6))
    return out


def settled_score(trials: Sequence[dict[str, Any]], fig9: tuple[float, float],
                  fig8_mm: float) -> tuple[int, int, float, float]:
    """(misses the Fig. 9 / Fig. 8 bar (0/1), Table II failures (both bars), mean hunt share, mean
    steady position [mm]): lower is better."""
    t = TRACKING_TARGETS
    miss = int(fig9[0] > t["fig9_pos_mm"] or fig9[1] > t["fig9_tilt_deg"] or fig8_mm > t["fig8_overshoot_mm"])
    fails = sum(tr["fail"] + tr["fail_2mm_1deg"] for tr in trials)
    return (miss, fails, float(np.mean([tr["hunt"] for tr in trials])),
            float(np.mean([tr["steady_mm"] for tr in trials])))


def tune_settled(seed: int = TUNING_SEED, n_targets: int = 30, grid: dict[str, Sequence[float]] | None = None,
                 presets: Sequence[str] = SETTLED_PRESETS, regulation_s: float = 30.0, plant: str = "default",
                 workers: int | None = None, progress: bool = True) -> TuningResult:
    """Coordinate search (module doc) over ``grid`` (default :data:`SETTLED_GRID`) from the model
    file's values, on ``n_targets`` Table II targets of the tuning seed and its Fig. 9 / Fig. 8 runs.
    ``best`` holds the :data:`~.tuning.GAINS` names (file units); each history entry's score carries a
    record (the ``full`` preset's failures and hunt, Fig. 9 and Fig. 8).

    Raises:
        InputError: ``seed`` is an evaluation seed, a grid name that is not searchable, a negative
            band or bad counts.
    """
    from .table2 import Table2Config, sample_targets

    if seed in EVALUATION_SEEDS:
        raise InputError(f"seed {seed} is an evaluation seed {EVALUATION_SEEDS}; tuning must use another")
    grid = dict(grid or SETTLED_GRID)
    if set(grid) - set(SETTLED_GRID) or min(grid.get("arm_deadband", (0.0,))) < 0.0:
        raise InputError(f"grid: names of {sorted(SETTLED_GRID)} with bands >= 0 are required, got {grid}")
    if not (n_targets >= 1 and HUNT_WINDOW_S < regulation_s < math.inf):
        raise InputError(f"n_targets >= 1 and regulation_s > {HUNT_WINDOW_S} s required, got {n_targets}, {regulation_s}")
    cfg = Table2Config(seed=seed, n_targets=n_targets, plant=plant, regulation_s=regulation_s, return_s=0.0)
    targets, T0 = sample_targets(cfg).poses, lie.pose_from_user(INITIAL_POSE)
    now = current_gains(load_control_params())
    start = {k: (now["arm_deadband_pos"] if k == "arm_deadband" else now[k]) for k in grid}
    records: dict[tuple, dict[str, Any]] = {}

    def evaluate(c: dict[str, float]) -> tuple:
        g = gains_of(c)
        # every start is settled by the candidate's own controller, as the packaged one will settle it
        init = settle_at(T0, [seed, 999_999], cfg.settle_s, plant, params=apply_gains(load_control_params(), g))
        tasks = [TuningTask(g, p, "qpsoft", k, T, init, plant, seed, regulation_s)
                 for p in presets for k, T in enumerate(targets)]
        trials = parallel_map(run_tuning_trial, tasks, workers, False)
        runs = parallel_map(_tracking_trial, [("fig9", g, plant, seed, 0, True),
                                              ("fig8", g, plant, seed, 0, "full", True)], workers, False)
        fig9 = (runs[0]["mean_pos_mm"], runs[0]["mean_tilt_deg"])
        s = settled_score(trials, fig9, runs[1]["overshoot_mm"])
        full = [tr for tr in trials if tr["preset"] == "full"]
        rec = {"full_failures": sum(tr["fail"] + tr["fail_2mm_1deg"] for tr in full),
               "full_hunt": round(float(np.mean([tr["hunt"] for tr in full])), 4),
               "fig9_mm_deg": [round(x, 3) for x in fig9], "fig8_overshoot_mm": round(runs[1]["overshoot_mm"], 3)}
        records[tuple(sorted(c.items()))] = rec
        if progress:
            print(f"  {c} -> failures {s[1]} (full {rec['full_failures']}), hunt {s[2]:.4f} (full {rec['full_hunt']:.4f}), "
                  f"steady {s[3]:.3f} mm, Fig. 9 {fig9[0]:.2f} mm / {fig9[1]:.2f} deg, Fig. 8 "
                  f"{runs[1]['overshoot_mm']:.2f} mm", flush=True)
        return s

    best, best_score, history = coordinate_search(evaluate, start, grid)
    history = [(c, (*s, records[tuple(sorted(c.items()))])) for c, s in history]
    settings = {"seed": seed, "start": start, "n_targets": n_targets, "presets": list(presets),
                "regulation_s": regulation_s, "plant": plant, "grid": {k: list(v) for k, v in grid.items()},
                "hunt_window_s": HUNT_WINDOW_S, "deadband_deg_per_mm": DEADBAND_DEG_PER_MM,
                "score": "(misses Fig. 9 / Fig. 8 bar, Table II failures at both bars, mean hunt share, mean steady mm)"}
    return TuningResult(gains_of(best), best_score, history, settings)
