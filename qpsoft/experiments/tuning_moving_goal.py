"""Choosing the PRA's moving-goal lead λ (``pra.moving_goal_lead``) on the Fig. 9 roll of the tuning
seed (never an evaluation seed), as :mod:`.tuning` chooses the other gains:

    python experiments/tune_system_s.py --goal-lead --roll-trials 3 --out results/tuning_goal_lead --write

While a time-indexed goal moves, the rotor is sent toward θ_d + λ (θ_g − θ_d) instead of PBKS's θ_d
(:meth:`~qpsoft.control.stages.pra.PRAController.step`). The lead acts only while the goal moves, so
Table II and Fig. 8 (fixed goals) take the same code path with any λ; only the Fig. 9 roll scores it.

The mean position error of the roll is not smooth in λ: a rotor that leads too little keeps most of
the lag, one that leads too much runs ahead of the arm's reference and falls into stick-slip (a mean
of ~17 mm). So each λ is scored by its worst noise seed and, as a plateau check, by the worst of its
grid neighbours too: a value is chosen only where the grid around it also tracks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from .common import parallel_map
from .tuning import EVALUATION_SEEDS, TRACKING_TARGETS, TUNING_SEED, TuningResult, run_roll_tuning_trial

#: λ candidates [-] (0: off, PBKS's θ_d as in Alg. 1; 1: the goal's θ_g)
LEAD_GRID: tuple[float, ...] = (0.0, 0.25, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.75)


def lead_score(runs: Sequence[dict[str, float]]) -> float:
    """The worst noise seed's mean position [mm] / 4.8 + mean non-roll error [deg] / 1.0 (the paper's
    Fig. 9 means): lower is better."""
    t = TRACKING_TARGETS
    return float(max(r["mean_pos_mm"] / t["fig9_pos_mm"] + r["mean_tilt_deg"] / t["fig9_tilt_deg"] for r in runs))


def plateau_scores(grid: Sequence[float], scores: Sequence[float]) -> list[float]:
    """Each grid value's score as the worst of itself and its neighbours in ``grid`` (sorted)."""
    order = np.argsort(grid)
    s = np.asarray(scores, dtype=float)[order]
    worst = [float(max(s[max(i - 1, 0):i + 2])) for i in range(s.size)]
    out = [0.0] * s.size
    for rank, i in enumerate(order):
        out[i] = worst[rank]
    return out


def tune_goal_lead(seed: int = TUNING_SEED, n_trials: int = 3, grid: Sequence[float] = LEAD_GRID,
                   plant: str = "default", workers: int | None = None, progress: bool = True) -> TuningResult:
    """Run the Fig. 9 roll (−90° → +90° at 3°/s, goal moving every cycle, ``full``) of the tuning
    seed with ``n_trials`` noise seeds for every λ of ``grid`` and choose the λ of the lowest plateau
    score (:func:`plateau_scores` of :func:`lead_score`; ties: the smaller λ). The score is
    ``(plateau score, own score)``.

    Raises:
        InputError: ``seed`` is an evaluation seed, no trials, or a λ outside [0, 1].
    """
    if seed in EVALUATION_SEEDS:
        raise InputError(f"seed {seed} is an evaluation seed {EVALUATION_SEEDS}; tuning must use another")
    if n_trials < 1 or not grid or not all(0.0 <= v <= 1.0 for v in grid):
        raise InputError(f"n_trials >= 1 and a grid inside [0, 1] are required, got {n_trials}, {list(grid)}")
    tasks = [({"pra_goal_lead": float(v)}, plant, seed, i) for v in grid for i in range(n_trials)]
    runs = parallel_map(run_roll_tuning_trial, tasks, workers, False)
    per = [runs[k * n_trials:(k + 1) * n_trials] for k in range(len(grid))]
    own = [lead_score(r) for r in per]
    plateau = plateau_scores(grid, own)
    history = []
    for v, r, s, p in zip(grid, per, own, plateau):
        pos = [round(x["mean_pos_mm"], 3) for x in r]
        tilt = [round(x["mean_tilt_deg"], 3) for x in r]
        history.append(({"pra_goal_lead": float(v)}, (p, s, pos, tilt)))
        if progress:
            print(f"  lead {v:g}: Fig. 9 mean position {pos} mm, non-roll {tilt} deg -> score {s:.3f}, "
                  f"plateau {p:.3f}", flush=True)
    k = min(range(len(grid)), key=lambda i: (plateau[i], own[i], grid[i]))
    settings = {"seed": seed, "task": "fig9 roll -90 -> +90 deg at 3 deg/s, goal moving every cycle, full",
                "plant": plant, "n_trials": n_trials, "grid": [float(v) for v in grid],
                "score": "worst trial of pos/4.8 mm + tilt/1.0 deg, then worst over the grid neighbours"}
    return TuningResult({"pra_goal_lead": float(grid[k])}, (plateau[k], own[k]), history, settings)
