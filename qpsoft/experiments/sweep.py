"""Sensitivity sweeps: Table II trial sets over plant and controller parameters, presets and targets.

A sweep runs one study of :mod:`.sweep_studies` over its cells (a grid of the axes' levels or a
seeded Latin hypercube over their ranges). Each cell is a Table II-style trial set: the plant built
with the cell's overrides is settled at the common initial pose with the full framework, then each
of the study's two presets regulates to each target from that state (Sec. V-A; same targets, same
noise seed per target in every cell: a paired comparison). Settling and trials run on one executor
(:func:`.executor.map_chained`: in process, on a local Dask cluster or a running one; a cell's trials
start as soon as it has settled) and each is stored in the trial cache under
the hash of its full configuration, so an interrupted sweep continues where it stopped and the
result is bit-identical whatever ran it.

Outputs (:func:`.sweep_report.sweep_report`): ``trials.csv``, ``cells.csv``, ``cell_<i>.json`` per
cell, ``heatmap_<a>_<b>.png`` per pair of axes, ``sweep.json`` (``complete: true``) and ``sweep.md``.
While a sweep runs, and after one is interrupted, ``sweep.json`` holds ``complete: false`` and no
``sweep.md`` exists: a partial result is never taken for a complete one. A cell whose plant cannot
hold the initial pose (no arm equilibrium, or the pose missed) is recorded as unsettled: it has no
trials, no effect, and the summary lists it.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .. import lie
from ..control.controller import SoftArmController
from ..control.params import ControlParams, load_control_params
from ..control.runner import run_closed_loop
from ..errors import EquilibriumError, InputError
from .cli_args import ExperimentCommand, build_config, given, positive_int, run_options
from .common import INITIAL_POSE, InitialState, SoftArmProtocol, controller_arm, regulate
from .executor import map_chained, map_trials
from .metrics import trial_metrics
from .output import jsonable
from .sweep_studies import Study, get_study, grid_design, latin_hypercube
from .table2 import Table2Config, sample_targets
from .trial_cache import TrialCache

SWEEP_FILE = "sweep.json"
#: A cell's per-preset summary (across-target means) and the trial metric each is the mean of; the
#: failure fraction is that of the high-accuracy failures (5 mm / 2°).
METRIC_OF = {"overshoot_mm": "overshoot_mm", "overshoot_deg": "overshoot_deg", "steady_mm": "steady_mm",
             "steady_deg": "steady_deg", "failures": "fail_5mm_2deg"}
SUMMARY_KEYS = tuple(METRIC_OF)
SUMMARY_FILE = "sweep.md"


@dataclass(frozen=True)
class SweepConfig(SoftArmProtocol):
    """Settings of one sweep (defaults: the paper's Table II protocol in every cell).

    ``design`` is ``grid`` (every combination of the axes' levels) or ``lhs`` (``samples`` cells of a
    Latin hypercube seeded with ``seed``); ``bins`` is the heat maps' resolution of a hypercube.
    """

    study: str = "progress_mismatch"
    design: str = "grid"
    samples: int = 16
    bins: int = 3
    n_targets: int = 30
    regulation_s: float = 30.0
    return_s: float = 20.0

    QUICK: ClassVar[dict[str, Any]] = {"n_targets": 1, "regulation_s": 5.0, "return_s": 0.0}  # the settle keeps the protocol's 40 s: the start must be the same pose

    def __post_init__(self) -> None:
        super().__post_init__()
        get_study(self.study)
        if self.design not in ("grid", "lhs"):
            raise InputError(f"design must be 'grid' or 'lhs', got '{self.design}'")
        if not (self.samples >= 2 and self.bins >= 1):
            raise InputError(f"samples >= 2 and bins >= 1 are required, got {self.samples}, {self.bins}")
        self.protocol()  # the Table II checks of the trial settings

    def protocol(self) -> Table2Config:
        """The Table II protocol every cell runs (targets, durations, the study's two presets)."""
        return Table2Config(seed=self.seed, plant=self.plant, solvers=self.solvers, settle_s=self.settle_s,
                            n_targets=self.n_targets, presets=self.spec().presets,
                            regulation_s=self.regulation_s, return_s=self.return_s)

    def spec(self) -> Study:
        return get_study(self.study)


@dataclass(frozen=True)
class Cell:
    """One cell: ``(key, value)`` pairs, ``plant.<name>`` and ``control.<name>`` (SI)."""

    index: int
    settings: tuple[tuple[str, float], ...]

    def plant_overrides(self) -> dict[str, float]:
        return {k.partition(".")[2]: v for k, v in self.settings if k.startswith("plant.")}

    def control_params(self) -> ControlParams | None:
        """The controller settings with the cell's ``control.*`` values (None: none changed)."""
        changes = {k.partition(".")[2]: v for k, v in self.settings if k.startswith("control.")}
        if not changes:
            return None
        base = load_control_params()
        valid = {f.name for f in fields(base)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise InputError(f"unknown controller parameter(s) {unknown}; valid names: {', '.join(sorted(valid))}")
        return replace(base, **changes)


def sweep_cells(cfg: SweepConfig) -> list[Cell]:
    """The cells of the sweep's design, in order."""
    axes = cfg.spec().axes
    values = grid_design(axes) if cfg.design == "grid" else latin_hypercube(axes, cfg.samples, cfg.seed)
    return [Cell(i, tuple((a.key, float(v)) for a, v in zip(axes, row))) for i, row in enumerate(values)]


def cell_plant(cell: Cell, kind: str, seed: Any) -> Any:
    """A plant of ``kind`` with the cell's overrides, its generator seeded with ``seed``."""
    from ..sim.hpn_plant import make_plant

    return make_plant(kind, seed=np.random.default_rng(seed), **cell.plant_overrides())


@dataclass(frozen=True)
class SettleTask:
    protocol: Table2Config
    cell: Cell


@dataclass(frozen=True)
class TrialTask:
    protocol: Table2Config
    cell: Cell
    init: InitialState
    target: int
    T_goal: np.ndarray
    preset: str


@dataclass(frozen=True)
class Unsettled:
    """A cell whose plant cannot hold the initial pose (outside the plant's physical range)."""

    reason: str


def settle_cell(task: SettleTask, tol_mm: float = 5.0, tol_deg: float = 2.0) -> InitialState | Unsettled:
    """The cell's plant regulated from the vented rest to the initial pose with the full framework;
    :class:`Unsettled` when the pose is missed by more than ``tol_mm`` / ``tol_deg`` or the arm has
    no equilibrium (the cell then has no trials)."""
    cfg, cell = task.protocol, task.cell
    T0 = lie.pose_from_user(INITIAL_POSE)
    p = cell_plant(cell, cfg.plant, [cfg.seed, 999_999])
    ctrl = SoftArmController(controller_arm(), params=cell.control_params(), preset="full", solvers=cfg.solvers)
    ctrl.reset()
    try:
        run_closed_loop(ctrl, p, T0, cfg.settle_s)
    except EquilibriumError as exc:
        return Unsettled(f"no arm equilibrium: {exc}")
    tr = p.truth()
    mm, deg = lie.error_norms(lie.pose_error_unchecked(tr.T_world_ee, T0))
    if mm > tol_mm or deg > tol_deg:
        return Unsettled(f"the initial pose missed by {mm:.1f} mm, {deg:.2f} deg after {cfg.settle_s:g} s")
    return InitialState.of(p, mm, deg)


def run_cell_trial(task: TrialTask) -> dict[str, Any]:
    """One preset on one target of one cell: regulation, then the return. The record holds only what
    the data determine (no wall times), so it is bit-identical whatever ran it."""
    cfg, init = task.protocol, task.init
    plant = cell_plant(task.cell, cfg.plant, [cfg.seed, task.target])
    init.reset(plant)
    ctrl = SoftArmController(controller_arm(), params=task.cell.control_params(), preset=task.preset,
                             solvers=cfg.solvers)
    ctrl.reset(init.arm_commands, init.pra_commands)
    t, ep, er, tr = regulate(ctrl, plant, task.T_goal, cfg.regulation_s)
    if cfg.return_s > 0:
        run_closed_loop(ctrl, plant, lie.pose_from_user(INITIAL_POSE), cfg.return_s)
    flags = [part for f in tr.flags if f for part in f.split(";")]
    return {"cell": task.cell.index, "target": task.target, "preset": task.preset,
            "metrics": trial_metrics(t, ep, er, cfg.regulation_s).as_dict(),
            "initial_error": (float(ep[0]), float(er[0])),
            "flag_counts": {f: flags.count(f) for f in sorted(set(flags))}}


@dataclass
class SweepResult:
    """The cells, their settled states and every trial record (cell, target, preset order)."""

    config: SweepConfig
    cells: list[Cell]
    initial: list[InitialState | Unsettled]
    trials: list[dict[str, Any]]

    def cell_trials(self, cell: int, preset: str) -> list[dict[str, Any]]:
        return [tr for tr in self.trials if tr["cell"] == cell and tr["preset"] == preset]

    def unsettled(self, cell: int) -> str | None:
        """Why the cell has no trials (None: it has)."""
        init = self.initial[cell]
        return init.reason if isinstance(init, Unsettled) else None

    def cell_summary(self, cell: int) -> dict[str, Any]:
        """Per preset: mean overshoot [mm, deg], mean steady state, failure fraction; and the effect
        (NaN for an unsettled cell)."""
        spec = self.config.spec()
        if self.unsettled(cell):
            return {"unsettled": self.unsettled(cell), "effect": float("nan"),
                    **{p: {k: float("nan") for k in SUMMARY_KEYS} for p in spec.presets}}
        out: dict[str, Any] = {}
        for p in spec.presets:
            M = [tr["metrics"] for tr in self.cell_trials(cell, p)]
            out[p] = {k: float(np.mean([m[METRIC_OF[k]] for m in M])) for k in SUMMARY_KEYS} | {"n": len(M)}
        out["effect"] = out[spec.ablated][spec.metric] - out["full"][spec.metric]
        return out

    def effects(self) -> np.ndarray:
        """The mechanism's effect in each cell (the study's metric, ablated − full; NaN: unsettled)."""
        return np.array([self.cell_summary(c.index)["effect"] for c in self.cells])


def sweep_targets(protocol: Table2Config) -> list[np.ndarray]:
    """The Table II targets of the protocol (plant-side sampling), shared by every cell."""
    return sample_targets(protocol).poses


def run_sweep(cfg: SweepConfig, workers: int | None = None, progress: bool = True, scheduler: str | None = None,
              cache: TrialCache | None = None) -> SweepResult:
    """Settle every cell and run its trials (``workers`` local processes, or the Dask cluster at
    ``scheduler``; results stored in ``cache`` as they arrive)."""
    protocol = cfg.protocol()
    cells = sweep_cells(cfg)
    targets: list[np.ndarray] = []

    def cell_trials(i: int, init: InitialState | Unsettled) -> list[TrialTask]:
        """The trials of cell ``i`` once it has settled (none when it cannot hold the pose)."""
        if not isinstance(init, InitialState):
            return []
        if not targets:
            # the targets once, in this process (every cell shares them), stored with the trials; sampled
            # when the first cell has settled, so the workers settle cells meanwhile
            targets.extend(map_trials(sweep_targets, [protocol], workers=1, progress=False, cache=cache)[0])
        return [TrialTask(protocol, cells[i], init, k, T, p) for k, T in enumerate(targets) for p in protocol.presets]

    # one executor for both stages: a cell's trials start as soon as it has settled
    inits, per_cell = map_chained(settle_cell, [SettleTask(protocol, c) for c in cells], run_cell_trial, cell_trials,
                                  workers=workers, progress=progress, desc=f"sweep {cfg.study}", scheduler=scheduler,
                                  cache=cache, per_task=cfg.n_targets * len(protocol.presets))
    return SweepResult(cfg, cells, inits, [tr for trials in per_cell for tr in trials])


# ----------------------------------------------------------------------------- completeness marker
def mark_incomplete(out: Path, cfg: SweepConfig, reason: str) -> None:
    """``sweep.json`` with ``complete: false`` and no summary: what a folder holds while a sweep
    runs and after it stopped early."""
    (out / SUMMARY_FILE).unlink(missing_ok=True)
    doc = {"complete": False, "reason": reason, "config": jsonable(asdict(cfg))}
    tmp = out / f".{SWEEP_FILE}.tmp"
    tmp.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    tmp.replace(out / SWEEP_FILE)


def load_sweep(out: str | Path) -> dict[str, Any]:
    """A finished sweep's ``sweep.json``.

    Raises:
        InputError: there is none, or it is marked incomplete (the sweep is running or stopped early).
    """
    path = Path(out) / SWEEP_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"no readable sweep result at '{path}': {exc}") from None
    if doc.get("complete") is not True:
        raise InputError(f"the sweep in '{path.parent}' is incomplete ({doc.get('reason', 'no reason given')}); "
                         "run it again with the same settings to continue")
    return doc


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    from .common import PLANTS
    from .executor import add_executor_arguments
    from .sweep_studies import STUDIES

    p.add_argument("--study", default=None, choices=list(STUDIES), help="the study (default progress_mismatch)")
    p.add_argument("--design", default=None, choices=("grid", "lhs"), help="grid of the levels or Latin hypercube")
    p.add_argument("--samples", type=positive_int, default=None, help="cells of a Latin hypercube (default 16)")
    p.add_argument("--targets", type=positive_int, default=None, help="targets per cell (paper: 30)")
    p.add_argument("--plant", default=None, choices=list(PLANTS), help="plant (default: the physical simulator)")
    p.add_argument("--regulation-s", type=float, default=None, help="regulation time per target [s] (paper: 30)")
    p.add_argument("--return-s", type=float, default=None, help="return time to the initial pose [s] (paper: 20)")
    add_executor_arguments(p, cache_in_out=True)


def _configure(args: Any) -> SweepConfig:
    return build_config(SweepConfig, args, **given(args, study="study", design="design", samples="samples",
                                                   n_targets="targets", plant="plant", regulation_s="regulation_s",
                                                   return_s="return_s"))


def _run(cfg: SweepConfig, args: Any) -> SweepResult:
    from .executor import executor_options

    out = Path(args.out)
    n = len(sweep_cells(cfg))
    print(f"sweep {cfg.study}: {n} cells ({cfg.design}) × {cfg.n_targets} targets × 2 presets on the "
          f"'{cfg.plant}' plant (seed {cfg.seed})")
    mark_incomplete(out, cfg, "running")
    try:
        return run_sweep(cfg, **run_options(args), **executor_options(args))
    except BaseException as exc:
        mark_incomplete(out, cfg, f"stopped early: {type(exc).__name__}: {exc}")
        raise


def _report(result: SweepResult) -> Any:
    from .sweep_report import sweep_report

    return sweep_report(result)


COMMAND = ExperimentCommand("sweep", __doc__, _configure, _run, _report, SUMMARY_FILE, _arguments)
