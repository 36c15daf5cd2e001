"""The tuning protocol of System S: every controller gain the paper leaves open is chosen here, on a
tuning seed whose targets and noise no evaluation ever uses, and then written to
``models/hpn_control.yaml`` with the seed that chose it.

* Targets: the Table II target sampler (plant-reachable poses only) with :data:`TUNING_SEED`;
  evaluation seeds draw disjoint workspace batches (``seed · 1000 + batch``) and noise streams.
* Search: coordinate descent over a grid per gain (:data:`DEFAULT_GRID`), starting from the
  current model file; each candidate runs the Table II trial (regulation to each target from the
  settled initial pose) for the chosen presets and algorithm(s), and is scored lexicographically by
  (failures at 5 mm / 2°, mean time inside 5 mm / 2°, mean steady-state position error).
* The same gains for every preset, as in the paper.

    python experiments/tune_system_s.py --targets 6 --out results/tuning           # search, report
    python experiments/tune_system_s.py --targets 6 --out results/tuning --write   # and write the YAML
    python experiments/tune_system_s.py --roll --roll-trials 2 --out results/tuning_roll --write
    python experiments/tune_system_s.py --algorithm paper --targets 4 --out results/tuning_paper --write

The ``paper`` algorithm (Sec. IV as published: unbounded pseudoinverse steps, valves clip) has its own
PID gains (:data:`PAPER_GAINS`, the ``paper.arm`` / ``paper.pra`` section of the model file): only what
the paper leaves open, the same for its four presets, searched over :data:`PAPER_GRID` with every
preset scored.

The tracking aids act where no Table II trial looks: :func:`tune_roll` chooses them on the Fig. 9 roll
and Fig. 8 of the tuning seed; :mod:`.tuning_settled` re-chooses the arm loop for the settled phase.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..control.params import ControlParams, load_control_params
from ..errors import InputError
from ..params import model_path
from .common import INITIAL_POSE, parallel_map, regulate, settle_at, start_from
from .metrics import trial_metrics

TUNING_SEED = 100  # never an evaluation seed: Table II is evaluated on seeds 0 and 1
EVALUATION_SEEDS = (0, 1)
HUNT_WINDOW_S = 10.0  # [s] the last part of a regulation whose cycles outside 2 mm / 1° are counted
# ControlParams field -> (YAML section.key, SI -> file unit factor, candidate values in file units)
GAINS: dict[str, tuple[str, float]] = {
    "pra_kp": ("pra.kp", 1e-6),  # [Pa/rad] -> [MPa/rad]
    "pra_ki": ("pra.ki", 1e-6),
    "pra_kd": ("pra.kd", 1e-6),
    "arm_kp": ("arm.kp", 1.0),
    "arm_ki": ("arm.ki", 1.0),
    "pra_rate_ff": ("pra.rate_feedforward_Nm", 1.0),  # [N·m]
    "arm_rate_ff": ("arm.rate_feedforward", 1.0),  # [-]
    "arm_deadband_pos": ("arm.deadband_mm", 1e3),  # [m] -> [mm] (chosen by tuning_settled.tune_settled)
    "arm_deadband_rot": ("arm.deadband_deg", 180.0 / math.pi),  # [rad] -> [deg]
    "pra_goal_lead": ("pra.moving_goal_lead", 1.0),  # [-] (chosen by tuning_moving_goal.tune_goal_lead)
    "pra_kick": ("pra.breakaway_kick_Nm", 1.0),  # [N·m]
    "pra_kick_once_per_goal": ("pra.breakaway_once_per_goal", 1.0),  # [0/1]
    "pra_slip_arrival": ("pra.slip_release_arrival_deg", 180.0 / math.pi),  # [deg]
    "pra_handoff_arrival": ("pra.handoff_arrival_deg", 180.0 / math.pi),  # [deg]
    "pra_handoff_rate": ("pra.handoff_rate_deg_s", 180.0 / math.pi),  # [deg/s]
    "pra_handoff_bending": ("pra.handoff_bending", 1.0),  # [0/1]
    "pra_handoff_resume": ("pra.handoff_resume_after_motion", 1.0),  # [0/1]
    "pbks_progress_margin": ("pbks.progress_margin", 1.0),  # [-] (PBKSSettings.progress_margin)
    "pbks_stall_timeout": ("pbks.stall_timeout_cycles", 1.0),  # [cycles] (PBKSSettings.stall_timeout)
}
#: Tunable settings of the nested PBKS settings: name -> PBKSSettings field (integer fields rounded)
PBKS_SETTINGS = {"pbks_progress_margin": "progress_margin", "pbks_stall_timeout": "stall_timeout"}
#: The paper algorithm's gains (Eq. 11 arm, Eq. 13 PRA): the paper publishes none of them.
PAPER_GAINS: dict[str, tuple[str, float]] = {
    "arm_kp": ("paper.arm.kp", 1.0),
    "arm_ki": ("paper.arm.ki", 1.0),
    "arm_kd": ("paper.arm.kd", 1.0),
    "pra_kp": ("paper.pra.kp", 1e-6),  # [Pa/rad] -> [MPa/rad]
    "pra_ki": ("paper.pra.ki", 1e-6),
    "pra_kd": ("paper.pra.kd", 1e-6),
    # [m] the unit of d1, d2 in every pseudoinverse of the paper algorithm (its metric; not a gain, but
    # as open in the paper as the gains)
    "pinv_length_scale": ("paper.pinv_length_scale_m", 1.0),
}
#: Paper-algorithm settings that live beside its gain section: name -> ControlParams field
PAPER_SETTINGS = {"pinv_length_scale": "paper_pinv_length_scale"}
PER_AXIS = ("arm_kp", "arm_ki", "arm_kd")  # one value in the search, the same on all six axes
DEFAULT_GRID: dict[str, tuple[float, ...]] = {
    "pra_kp": (0.02, 0.05, 0.1, 0.2),
    "pra_ki": (0.005, 0.01, 0.02, 0.05),
    "pra_kd": (0.0, 0.02, 0.05, 0.1),
    "arm_ki": (0.2, 0.35, 0.5),
    "arm_kp": (0.1, 0.2, 0.3),
}
#: The paper algorithm's search: the metric of its pseudoinverses first (at 1 m they put every position
#: error into elongation, which saturates P_z), then the arm loop (its steps are unbounded, so the integral
#: gain sets how hard the pseudoinverse drives the valves into their limits), then the PRA loop.
PAPER_GRID: dict[str, tuple[float, ...]] = {
    "pinv_length_scale": (1.0, 1e-2, 1e-3),
    "arm_ki": (0.05, 0.1, 0.2, 0.35, 0.5),
    "arm_kp": (0.0, 0.1, 0.2, 0.4),
    "arm_kd": (0.0, 0.05, 0.1),
    "pra_kp": (0.01, 0.02, 0.05),
    "pra_ki": (0.005, 0.01, 0.02),
    "pra_kd": (0.0, 0.05, 0.1),
}
PAPER_PRESETS = ("full", "no_pbks", "torsion_free", "incremental")
#: The moving-goal feed-forwards and the breakaway kick act where no Table II trial looks (a goal that
#: moves, a rotor stuck at the start of a large PRA move), so they are scored on Fig. 9 and Fig. 8
#: (:func:`tune_roll`); the rotor-bounded arm progress of PBKS and the hand-off's wait for the move's
#: arrival first (a large PRA move that stick-slips: the Fig. 8 overshoot), the hand-off's progress
#: watch (a remainder the arm's torsion closes too slowly goes back to the PRA), then the kick (only a
#: move's first breakaway, or whenever stuck), the feed-forwards then re-checked with them.
ROLL_GRID: dict[str, tuple[float, ...]] = {"pbks_progress_margin": (0.0, 0.01, 0.02, 0.05),
                                           "pra_handoff_arrival": (0.0, 2.0, 3.0),
                                           "pra_handoff_rate": (0.0, 0.01, 0.05, 0.1),
                                           "pra_handoff_bending": (0.0, 1.0),
                                           "pra_handoff_resume": (0.0, 1.0),
                                           "pra_slip_arrival": (0.0, 1.0, 2.0, 5.0, 10.0),
                                           "pra_kick": (0.0, 0.4, 0.45, 0.5),
                                           "pra_kick_once_per_goal": (0.0, 1.0),
                                           "pra_rate_ff": (0.25, 0.3, 0.35),
                                           "arm_rate_ff": (0.25, 0.5, 0.75)}
#: The aids also act in regulation: a candidate is first scored by its Table II failures (5 mm / 2° plus 2 mm / 1°)
#: of ``full``, then over these presets, on the tuning seed's targets, so they cannot buy Fig. 8/9 with them.
ROLL_TABLE2_PRESETS = ("full", "no_pbks", "torsion_free", "incremental")
#: What each tracking measure is divided by in the score: the paper's Fig. 9 means, the Fig. 8 bound.
TRACKING_TARGETS = {"fig9_pos_mm": 4.8, "fig9_tilt_deg": 1.0, "fig8_overshoot_mm": 8.0}
#: Fig. 8 overshoot is scored for each preset PBKS synchronises (the torsion-free ablation too), so
#: the rotor-bounded progress cannot buy ``full``'s overshoot with the ablation's.
ROLL_FIG8_PRESETS = ("full", "torsion_free")


@dataclass(frozen=True)
class TuningTask:
    """One trial of one candidate: everything a worker process needs (picklable)."""

    candidate: dict[str, float]  # gains in file units
    preset: str
    algorithm: str
    target_index: int
    T_goal: np.ndarray
    initial: Any  # common.InitialState
    plant: str
    seed: int
    regulation_s: float
    gains: str = "qpsoft"  # whose gains the candidate sets: "qpsoft" or "paper"


def gain_table(algorithm: str = "qpsoft") -> dict[str, tuple[str, float]]:
    """The tunable gains of ``algorithm``: name -> (model file key, SI -> file unit factor)."""
    if algorithm not in ("qpsoft", "paper"):
        raise InputError(f"algorithm must be 'qpsoft' or 'paper', got {algorithm!r}")
    return PAPER_GAINS if algorithm == "paper" else GAINS


def apply_gains(base: ControlParams, candidate: dict[str, float], algorithm: str = "qpsoft") -> ControlParams:
    """``base`` with the candidate's gains (file units) set for ``algorithm`` (``"paper"``: its own
    gain section, the qpsoft gains untouched); arm gains apply to all six axes."""
    table = gain_table(algorithm)
    changes: dict[str, Any] = {}
    settings: dict[str, Any] = {}
    pbks: dict[str, Any] = {}
    for name, value in candidate.items():
        if name not in table:
            raise InputError(f"unknown gain {name!r} of the {algorithm} algorithm; tunable: {sorted(table)}")
        si = value / table[name][1]
        if algorithm == "qpsoft" and name in PBKS_SETTINGS:
            field = PBKS_SETTINGS[name]
            pbks[field] = round(si) if field == "stall_timeout" else si
        elif algorithm == "paper" and name in PAPER_SETTINGS:
            settings[PAPER_SETTINGS[name]] = si
        else:
            changes[name] = np.full(6, si) if name in PER_AXIS else si
    if algorithm == "paper":
        return replace(base, paper_gains=replace(base.gains("paper"), **changes), **settings)
    if pbks:
        changes["pbks"] = replace(base.pbks, **pbks)
    return replace(base, **changes)


def current_gains(params: ControlParams, algorithm: str = "qpsoft") -> dict[str, float]:
    """The tunable gains of ``algorithm`` in ``params``, file units (arm gains: their common value)."""
    source: Any = params.gains("paper") if algorithm == "paper" else params
    out = {}
    for name, (_, factor) in gain_table(algorithm).items():
        held = PAPER_SETTINGS.get(name) if algorithm == "paper" else None
        if algorithm == "qpsoft" and name in PBKS_SETTINGS:
            source_v: Any = getattr(params.pbks, PBKS_SETTINGS[name])
        else:
            source_v = getattr(params, held) if held else getattr(source, name)
        v = np.atleast_1d(source_v)
        out[name] = float(f"{v[0] * factor:.6g}")  # the file's digits, not the unit conversion's rounding
    return out


def run_tuning_trial(task: TuningTask) -> dict[str, Any]:
    """Regulate from the settled start to one tuning target with the candidate gains."""
    plant, ctrl = start_from(task.initial, task.plant, [task.seed, task.target_index], 0.0, task.preset,
                             params=apply_gains(load_control_params(), task.candidate, task.gains),
                             algorithm=task.algorithm, paper_jacobian="analytic")
    t, ep, er, _ = regulate(ctrl, plant, task.T_goal, task.regulation_s)
    m = trial_metrics(t, ep, er, task.regulation_s)
    # time from which the trial stays inside 5 mm / 2 deg (the regulation time if it never does)
    outside = np.flatnonzero((ep > 5.0) | (er > 2.0))
    t_in = 0.0 if not outside.size else float(t[outside[-1] + 1]) if outside[-1] + 1 < t.size else task.regulation_s
    late = t >= task.regulation_s - HUNT_WINDOW_S  # the settled phase: its share outside 2 mm / 1° (the hunt)
    return {"preset": task.preset, "algorithm": task.algorithm, "target": task.target_index,
            "fail": bool(m.fail_5mm_2deg), "fail_2mm_1deg": bool(m.fail_2mm_1deg), "t_inside_s": t_in,
            "steady_mm": float(m.steady_mm), "steady_deg": float(m.steady_deg),
            "hunt": float(np.mean((ep[late] > 2.0) | (er[late] > 1.0)))}


def score(trials: Sequence[dict[str, Any]]) -> tuple[int, float, float]:
    """(failures, mean time to stay inside 5 mm / 2° [s], mean steady-state error [mm]): lower is better."""
    return (sum(tr["fail"] for tr in trials), float(np.mean([tr["t_inside_s"] for tr in trials])),
            float(np.mean([tr["steady_mm"] for tr in trials])))


@dataclass
class TuningResult:
    """The chosen gains, the search history (candidate, score) and the protocol's settings."""

    best: dict[str, float]
    best_score: tuple[int, float, float]
    history: list[tuple[dict[str, float], tuple[int, float, float]]]
    settings: dict[str, Any]


def coordinate_search(evaluate: Any, start: dict[str, float], grid: dict[str, Sequence[float]],
                      sweeps: int = 1) -> tuple[dict[str, float], tuple, list]:
    """Coordinate descent: for each gain in turn, try each grid value with the others at the best so
    far and keep the best. ``evaluate(candidate) -> score`` (lower is better); each candidate is
    evaluated once (cached)."""
    cache: dict[tuple, tuple] = {}
    history: list = []

    def cost(c: dict[str, float]) -> tuple:
        key = tuple(sorted(c.items()))
        if key not in cache:
            cache[key] = evaluate(c)
            history.append((dict(c), cache[key]))
        return cache[key]

    best = dict(start)
    best_cost = cost(best)
    for _ in range(sweeps):
        for name, values in grid.items():
            for v in values:
                c = {**best, name: float(v)}
                s = cost(c)
                if s < best_cost:
                    best, best_cost = c, s
    return best, best_cost, history


def tune(n_targets: int = 6, presets: Sequence[str] = ("full",), algorithms: Sequence[str] = ("qpsoft",),
         regulation_s: float = 20.0, plant: str = "default", seed: int = TUNING_SEED,
         grid: dict[str, Sequence[float]] | None = None, workers: int | None = None,
         progress: bool = True, gains: str = "qpsoft", start: dict[str, float] | None = None) -> TuningResult:
    """Run the tuning protocol (module docstring) and return the chosen gains of ``gains``
    (``"qpsoft"``: the qpsoft algorithm's, :data:`DEFAULT_GRID`; ``"paper"``: the paper
    algorithm's own, :data:`PAPER_GRID`), scored on ``algorithms`` × ``presets``; the search walks
    ``grid`` in its order from the model file's values, ``start`` (file units) overriding some.

    Raises:
        InputError: ``seed`` is an evaluation seed, or bad counts/durations.
    """
    from .table2 import Table2Config, sample_targets, settle_initial_state

    if seed in EVALUATION_SEEDS:
        raise InputError(f"seed {seed} is an evaluation seed {EVALUATION_SEEDS}; tuning must use another")
    if not (n_targets >= 1 and 5.0 <= regulation_s < math.inf):
        raise InputError(f"n_targets >= 1 and regulation_s >= 5 s required, got {n_targets}, {regulation_s}")
    first = current_gains(load_control_params(), gains)
    if set(start or {}) - set(first):
        raise InputError(f"start: not tunable {gains} settings: {sorted(set(start or {}) - set(first))}")
    first.update(start or {})
    cfg = Table2Config(seed=seed, n_targets=n_targets, plant=plant, regulation_s=regulation_s, return_s=0.0)
    targets = sample_targets(cfg).poses
    init = settle_initial_state(cfg)
    grid = dict(grid or (PAPER_GRID if gain_table(gains) is PAPER_GAINS else DEFAULT_GRID))

    def evaluate(candidate: dict[str, float]) -> tuple:
        tasks = [TuningTask(candidate, p, a, k, T, init, plant, seed, regulation_s, gains)
                 for a in algorithms for p in presets for k, T in enumerate(targets)]
        s = score(parallel_map(run_tuning_trial, tasks, workers, False))
        if progress:
            print(f"  {candidate} -> failures {s[0]}, time inside 5 mm/2 deg {s[1]:.1f} s, steady {s[2]:.2f} mm",
                  flush=True)
        return s

    best, best_score, history = coordinate_search(evaluate, first, grid)
    settings = {"seed": seed, "start": first, "n_targets": n_targets, "presets": list(presets), "algorithms": list(algorithms),
                "gains": gains, "paper_jacobian": "analytic",  # the paper algorithm's J_c: same iterates as fd
                "regulation_s": regulation_s, "plant": plant, "grid": {k: list(v) for k, v in grid.items()},
                "initial_pose": list(INITIAL_POSE)}
    return TuningResult(best, best_score, history, settings)


def run_roll_tuning_trial(task: tuple[Any, ...]) -> dict[str, Any]:
    """The Fig. 9 roll (−90° → +90° at 3°/s, goal moving) on the tuning seed's plant and noise with the candidate's
    gains (a fifth item True: its settle too): mean position [mm] and non-roll [deg] errors in motion."""
    from .. import lie
    from .fig9_roll import RollConfig
    from .roll import rolled, track_roll

    candidate, plant, seed, trial, *own = task
    cfg, params = RollConfig(seed=seed, plant=plant), apply_gains(load_control_params(), candidate)
    T_base = lie.pose_from_user(INITIAL_POSE)
    init = settle_at(rolled(T_base, cfg.phi_from_deg), [seed, 999_998], cfg.settle_s, plant,
                     params=params if own and own[0] else None)
    p, ctrl = start_from(init, plant, [seed, 9, trial], 0.0, "full", params=params)
    tr = track_roll(ctrl, p, T_base, cfg.phi_from_deg, cfg.phi_to_deg, cfg.rate_deg_s, 0.0, 0.0)
    return {"mean_pos_mm": float(np.mean(tr.e_pos_mm)), "mean_tilt_deg": float(np.mean(tr.e_tilt_deg))}


def run_fig8_tuning_trial(task: tuple[Any, ...]) -> dict[str, Any]:
    """The Fig. 8 regulation (200 mm and 60° of roll from the initial pose) of a preset (the task's
    fifth item, default full) for 10 s on the tuning seed's plant and noise: its position overshoot
    [mm]. A sixth item True: the settle runs the candidate's gains too."""
    from .. import lie
    from .fig8 import fig8_target
    from .metrics import overshoot

    candidate, plant, seed, trial, preset, own = (*task, *("full", False)[len(task) - 4:])
    params = apply_gains(load_control_params(), candidate)
    init = settle_at(lie.pose_from_user(INITIAL_POSE), [seed, 999_999, 0], 40.0, plant, params=params if own else None)
    p, ctrl = start_from(init, plant, [seed, 8, trial], 0.0, preset, params=params)
    ep = regulate(ctrl, p, fig8_target(), 10.0)[1]
    return {"overshoot_mm": overshoot(ep)}


def _tracking_trial(task: tuple[Any, ...]) -> dict[str, Any]:
    run = run_roll_tuning_trial if task[0] == "fig9" else run_fig8_tuning_trial
    return run(task[1:])


def tune_roll(plant: str = "default", seed: int = TUNING_SEED, n_trials: int = 1,
              grid: dict[str, Sequence[float]] | None = None, workers: int | None = None,
              progress: bool = True, n_targets: int = 3, regulation_s: float = 30.0) -> TuningResult:
    """Choose the tracking aids (:data:`ROLL_GRID`, one coordinate sweep from the model file's values)
    on the Fig. 9 roll and the Fig. 8 regulation of the tuning seed's plant and ``n_trials`` noise
    seeds, scored by (Table II failures of ``full``, then over :data:`ROLL_TABLE2_PRESETS`, on
    ``n_targets`` tuning targets, Σ measure / target over :data:`TRACKING_TARGETS` (Fig. 8 for each of
    :data:`ROLL_FIG8_PRESETS`), Fig. 9 mean position [mm], ``full``'s Fig. 8 overshoot [mm]); the other
    gains stay as in the model file.

    Raises:
        InputError: ``seed`` is an evaluation seed.
    """
    if seed in EVALUATION_SEEDS:
        raise InputError(f"seed {seed} is an evaluation seed {EVALUATION_SEEDS}; tuning must use another")
    from .table2 import Table2Config, sample_targets, settle_initial_state

    grid = dict(grid or ROLL_GRID)
    cfg = Table2Config(seed=seed, n_targets=n_targets, plant=plant, regulation_s=regulation_s, return_s=0.0)
    targets, init = sample_targets(cfg).poses, settle_initial_state(cfg)

    def evaluate(candidate: dict[str, float]) -> tuple:
        table2 = [TuningTask(candidate, p, "qpsoft", k, T, init, plant, seed, regulation_s)
                  for p in ROLL_TABLE2_PRESETS for k, T in enumerate(targets)]
        # Table II failures at 5 mm / 2° and at 2 mm / 1° (the bar for ``full``), counted together
        trials = parallel_map(run_tuning_trial, table2, workers, False)
        fails = sum(tr["fail"] + tr["fail_2mm_1deg"] for tr in trials)
        full = sum(tr["fail"] + tr["fail_2mm_1deg"] for tr in trials if tr["preset"] == "full")  # the bar
        tasks = ([("fig9", candidate, plant, seed, i) for i in range(n_trials)]
                 + [("fig8", candidate, plant, seed, i, p) for p in ROLL_FIG8_PRESETS for i in range(n_trials)])
        runs = parallel_map(_tracking_trial, tasks, workers, False)
        pos = float(np.mean([r["mean_pos_mm"] for r in runs[:n_trials]]))
        tilt = float(np.mean([r["mean_tilt_deg"] for r in runs[:n_trials]]))
        overs = [float(np.mean([r["overshoot_mm"] for r in runs[n_trials * (j + 1):n_trials * (j + 2)]]))
                 for j in range(len(ROLL_FIG8_PRESETS))]  # per preset of ROLL_FIG8_PRESETS, full first
        t = TRACKING_TARGETS
        over = overs[0]
        s = (full, fails, pos / t["fig9_pos_mm"] + tilt / t["fig9_tilt_deg"] + sum(overs) / t["fig8_overshoot_mm"],
             pos, over)
        if progress:
            print(f"  {candidate} -> Table II failures full {full}, all presets {fails}, score {s[2]:.3f}: Fig. 9 {pos:.2f} mm / {tilt:.2f} "
                  f"deg, Fig. 8 overshoot {' / '.join(f'{o:.2f}' for o in overs)} mm {ROLL_FIG8_PRESETS}", flush=True)
        return s

    start = {k: current_gains(load_control_params())[k] for k in grid}
    best, best_score, history = coordinate_search(evaluate, start, grid)
    settings = {"seed": seed, "tasks": ["fig9 roll -90 -> +90 deg at 3 deg/s, goal moving every cycle",
                                        f"fig8 {', '.join(ROLL_FIG8_PRESETS)}, 10 s"],
                "targets": TRACKING_TARGETS, "plant": plant, "n_trials": n_trials,
                "table2": {"presets": list(ROLL_TABLE2_PRESETS), "n_targets": n_targets, "regulation_s": regulation_s},
                "grid": {k: list(v) for k, v in grid.items()}}
    return TuningResult(best, best_score, history, settings)


_SECTION = re.compile(r"^(?P<indent>\s*)(?P<key>\w+):\s*(#.*)?$")
_VALUE = re.compile(r"^(?P<indent>\s*)(?P<key>\w+): \{value: (?P<value>\[[^\]]*\]|[^,]+),(?P<rest>.*)$")


def write_gains(best: dict[str, float], seed: int, path: str | Path | None = None, how: str = "",
                algorithm: str = "qpsoft") -> Path:
    """Write the chosen gains of ``algorithm`` into the control model file (in place, comments kept;
    ``"paper"``: its ``paper.arm`` / ``paper.pra`` section), with a reason naming the tuning script
    and seed (``how``: the command's option, e.g. ``--roll``)."""
    table = gain_table(algorithm)
    values = {table[n][0]: ([v] * 6 if n in PER_AXIS else v) for n, v in best.items()}
    script = "experiments/tune_system_s.py" + (f" {how}" if how else "")
    what = " with every preset of the paper algorithm scored" if algorithm == "paper" else ""
    return write_model_values(values, f"chosen by {script} on tuning seed {seed} (coordinate "
                              f"search{what}, its targets never evaluated); shared by all presets", path)


def write_model_values(values: dict[str, Any], reason: str, path: str | Path | None = None) -> Path:
    """Set ``section.key`` entries of a model file (default: ``hpn_control.yaml``) in place, comments and
    the other entries kept; each entry becomes ``key: {value: V, source: assumed, reason: REASON}``.

    Raises:
        InputError: a key is not in the file.
    """
    path = Path(path) if path is not None else model_path("hpn_control.yaml")
    lines = path.read_text(encoding="utf-8").splitlines()
    wanted = dict(values)
    sections: list[tuple[int, str]] = []  # (indent, name) of the open (nested) sections
    i = 0
    while i < len(lines):
        line = lines[i]
        head = _SECTION.match(line)
        if head:
            indent = len(head["indent"])
            sections = [s for s in sections if s[0] < indent] + [(indent, head["key"])]
        m = _VALUE.match(line)
        if m:
            sections = [s for s in sections if s[0] < len(m["indent"])]
        key = ".".join([name for _, name in sections] + [m["key"]]) if m and sections else None
        if key in wanted:
            v = wanted.pop(key)
            text = f"[{', '.join(_g(x) for x in v)}]" if isinstance(v, (list, tuple)) else _g(v)
            lines[i] = f'{m["indent"]}{m["key"]}: {{value: {text}, source: assumed, reason: "{reason}"}}'
            if not m["rest"].rstrip().endswith("}"):
                while i + 1 < len(lines) and lines[i + 1].startswith(m["indent"] + "  "):
                    done = lines[i + 1].rstrip().endswith("}")
                    del lines[i + 1]  # the old entry's continuation lines
                    if done:
                        break
        i += 1
    if wanted:
        raise InputError(f"{path}: keys not found: {sorted(wanted)}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _g(v: float) -> str:
    return f"{float(v):.6g}"
