"""Re-run one System S trial of a Table II result folder and record the plant's truth per cycle.

A Table II trial is deterministic from its seeds: the config in ``table2.json`` gives the targets
(:func:`~qpsoft.experiments.table2.sample_targets`), the settled start
(:func:`~qpsoft.experiments.table2.settle_initial_state`) and the trial's noise seed ``[seed, k]``;
:func:`record_table2_trial` rebuilds that trial from those public pieces and the closed-loop runner,
recording after every control cycle the arm base and segment end poses, the end-effector pose, the
PRA angle and the goal. The recorded errors are checked against ``curves.csv`` of the folder.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from .. import lie
from ..errors import InputError

#: Largest difference [mm] between the re-run's position error and the folder's ``curves.csv``
#: still called a reproduction: the trial is bit-deterministic, so any real change of the code or
#: the models since the folder was written shows far above it.
REPRODUCTION_TOL_MM = 1e-2


@dataclass(frozen=True)
class Curve:
    """One time series shown beside the scene: ``values`` (one per frame) in ``unit``; ``log``: plot
    on a logarithmic axis."""

    name: str
    unit: str
    values: np.ndarray
    log: bool = False


@dataclass
class SoftArmReplay:
    """A recorded System S run, one row per frame (frame 0: the state before the first cycle).

    Attributes:
        title: what was run. t: (N,) [s] since the trial start.
        T_world_segments: (N, n_seg + 1, 4, 4) arm base and segment end poses [m].
        T_world_ee: (N, 4, 4) end-effector pose [m]. T_goal: (N, 4, 4) the goal in force [m].
        theta_rot: (N,) PRA angle [rad], a rotation about the world z axis (Eq. 4).
        e_pos_mm, e_rot_deg: (N,) true pose error to the goal.
        reproduction_mm: largest |e_pos_mm − curves.csv| over the regulation phase (None: no curve).
    """

    title: str
    t: np.ndarray
    T_world_segments: np.ndarray
    T_world_ee: np.ndarray
    T_goal: np.ndarray
    theta_rot: np.ndarray
    e_pos_mm: np.ndarray
    e_rot_deg: np.ndarray
    reproduction_mm: float | None = None

    def curves(self) -> list[Curve]:
        """The series shown beside the scene: both errors (log axes) and the PRA angle."""
        return [Curve("position error", "mm", self.e_pos_mm, log=True),
                Curve("orientation error", "deg", self.e_rot_deg, log=True),
                Curve("PRA angle θ_rot", "deg", np.degrees(self.theta_rot))]


class _TruthLog:
    """Per-cycle recorder of a System S plant's truth against the goal in force."""

    def __init__(self, plant: Any) -> None:
        self.plant = plant
        self.rows: list[tuple[Any, np.ndarray]] = []
        self.goal = np.eye(4)

    def record(self, *_: Any) -> None:
        """Record the current truth (the runner's ``on_cycle(k, err_pos_mm)`` hook)."""
        self.rows.append((self.plant.truth(), self.goal))

    def replay(self, title: str) -> SoftArmReplay:
        truths = [tr for tr, _ in self.rows]
        goals = np.array([g for _, g in self.rows])
        T_ee = np.array([tr.T_world_ee for tr in truths])
        err = np.array([lie.error_norms(lie.pose_error_unchecked(T, G)) for T, G in zip(T_ee, goals)])
        t = np.array([tr.t for tr in truths])
        return SoftArmReplay(title, t - t[0], np.array([tr.T_world_segments for tr in truths]), T_ee, goals,
                             np.array([tr.theta_rot for tr in truths]), err[:, 0], err[:, 1])


def load_table2_config(result_dir: str | Path) -> Any:
    """The :class:`~qpsoft.experiments.table2.Table2Config` a Table II result folder was run with.

    Raises:
        InputError: the folder has no readable ``table2.json`` or its config does not build.
    """
    from ..control.controller import SolverConfig
    from ..experiments.table2 import Table2Config

    path = Path(result_dir) / "table2.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        raw = dict(doc["config"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path} is not a Table II result (table2.json with a 'config'): {exc}") from None
    known = {f.name for f in fields(Table2Config)}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise InputError(f"{path}: config fields {unknown} are not Table2Config fields of this version")
    raw["solvers"] = SolverConfig(**raw.get("solvers", {}))
    raw["presets"] = tuple(raw.get("presets", ()))
    return Table2Config(**raw)


def read_curve(result_dir: str | Path, target: int, preset: str) -> np.ndarray | None:
    """The position error [mm] of one trial from the folder's ``curves.csv`` (None: not there)."""
    path = Path(result_dir) / "curves.csv"
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        vals = [float(r["e_pos_mm"]) for r in csv.DictReader(fh)
                if r["preset"] == preset and int(r["target"]) == target]
    return np.array(vals) if vals else None


def record_table2_trial(result_dir: str | Path, target: int, preset: str) -> SoftArmReplay:
    """Re-run trial ``target`` of ``preset`` of a Table II result folder, recording every cycle.

    Raises:
        InputError: not a Table II folder, or the target / preset is not one of its trials.
    """
    from ..control.runner import run_closed_loop
    from ..experiments.common import INITIAL_POSE, start_from
    from ..experiments.table2 import sample_targets, settle_initial_state

    cfg = load_table2_config(result_dir)
    if not 0 <= target < cfg.n_targets:
        raise InputError(f"target must be in [0, {cfg.n_targets - 1}] for this result, got {target}")
    if preset not in cfg.presets:
        raise InputError(f"preset '{preset}' is not in this result's presets {list(cfg.presets)}")
    T_goal = sample_targets(cfg).poses[target]
    plant, ctrl = start_from(settle_initial_state(cfg), cfg.plant, [cfg.seed, target], 0.0, preset, cfg.solvers)
    log = _TruthLog(plant)
    log.goal = T_goal
    log.record()
    run_closed_loop(ctrl, plant, T_goal, cfg.regulation_s, on_cycle=log.record)
    n_reg = len(log.rows)
    if cfg.return_s > 0:
        log.goal = lie.pose_from_user(INITIAL_POSE)
        run_closed_loop(ctrl, plant, log.goal, cfg.return_s, on_cycle=log.record)
    out = log.replay(f"Table II trial: target {target}, preset '{preset}', plant '{cfg.plant}', seed {cfg.seed}")
    ref = read_curve(result_dir, target, preset)
    if ref is not None:
        n = min(len(ref), n_reg)
        out.reproduction_mm = float(np.max(np.abs(out.e_pos_mm[:n] - ref[:n])))
    return out
