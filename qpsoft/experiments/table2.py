"""Table II of seed 000: 6-DoF pose regulation over workspace targets, four control configurations.

Protocol (Sec. V-A): targets sampled (seeded) from the plant's reachable workspace with plant-side
criteria only (the controller's model is asked whether it reaches each one, and that is counted:
``model_unreachable``); the controller is ``--algorithm qpsoft`` (ours) or ``paper``. Each trial starts
at the common initial pose ``[0, 450, 300, −90, 0, 0]`` (mm, deg), regulates for 30 s, then returns
to the initial pose for 20 s. The initial state is established once per run by regulating the
plant there with the full framework; every trial is reset to that state, so trials are independent
and can run in parallel, and the result is bit-identical whatever the number of workers. Each target
has its own noise seed, shared by the four presets (a paired comparison).

Outputs (:func:`table2_report`): ``trials.csv`` (every trial's metrics), ``curves.csv`` (every error
time series), ``table2.json`` and ``table2.md`` (our table beside the paper's), ``fig7b.png``
(across-target mean error curves, the paper's Fig. 7(b)).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from .. import lie
from ..control.controller import PRESETS, SolverConfig, get_preset
from ..control.runner import run_closed_loop
from ..errors import InputError
from .cli_args import ExperimentCommand, build_config, given, non_negative_int, positive_int, run_options
from .common import (
    INITIAL_POSE,
    PLANTS,
    InitialState,
    SoftArmProtocol,
    check_solvers,
    controller_arm,
    regulate,
    settle_at,
    start_from,
)
from .executor import add_executor_arguments, early_cluster, executor_options, map_trials
from .trial_cache import TrialCache
from .metrics import mean_std, threshold_time, trial_metrics
from .output import Plot, Report, Table

#: Table II of seed 000 (mean overshoot, steady state mean ± std, thresholds [s], failures of 30).
PAPER_TABLE2: dict[str, dict[str, Any]] = {
    "full": {"overshoot_mm": 8.06, "overshoot_deg": 0.39, "steady_mm": (0.59, 0.52), "steady_deg": (0.22, 0.29),
             "T_50mm_10deg": 5.0, "T_5mm_2deg": 12.0, "failures": 0},
    "no_pbks": {"overshoot_mm": 211.51, "overshoot_deg": 7.71, "steady_mm": (0.71, 0.36),
                "steady_deg": (0.19, 0.13), "T_50mm_10deg": 3.7, "T_5mm_2deg": 12.3, "failures": 0},
    "torsion_free": {"overshoot_mm": 44.08, "overshoot_deg": 6.50, "steady_mm": (24.55, 35.62),
                     "steady_deg": (4.99, 8.27), "T_50mm_10deg": 10.2, "T_5mm_2deg": float("inf"), "failures": 16},
    "incremental": {"overshoot_mm": 20.27, "overshoot_deg": 8.66, "steady_mm": (6.15, 5.26),
                    "steady_deg": (2.22, 2.16), "T_50mm_10deg": 16.7, "T_5mm_2deg": float("inf"), "failures": 13},
}


@dataclass(frozen=True)
class Table2Config(SoftArmProtocol):
    """Settings of one Table II run (defaults: the paper's protocol)."""

    n_targets: int = 30
    presets: tuple[str, ...] = tuple(PRESETS)
    regulation_s: float = 30.0
    return_s: float = 20.0
    theta_range_deg: float = 90.0  # targets' PRA angles within ± this of the stroke centre
    start_seed: int = 0  # which settle of the start state (0: the protocol's; k: another noise draw of it)
    min_distance_mm: float = 50.0  # targets at least this far from the initial pose

    QUICK: ClassVar[dict[str, Any]] = {"n_targets": 2, "regulation_s": 10.0, "return_s": 2.0}

    def __post_init__(self) -> None:
        super().__post_init__()
        for p in self.presets:
            get_preset(p)
        # written so that NaN fails too (every comparison with NaN is False)
        if isinstance(self.start_seed, bool) or not isinstance(self.start_seed, int) or self.start_seed < 0:
            raise InputError(f"start_seed must be an integer >= 0, got {self.start_seed!r}")
        if not (self.n_targets >= 1 and 5.0 <= self.regulation_s < math.inf and 0.0 <= self.return_s < math.inf):
            raise InputError(f"n_targets >= 1, regulation_s >= 5 s (the steady-state window) and return_s >= 0 s "
                             f"are required, got {self.n_targets}, {self.regulation_s}, {self.return_s}")


@dataclass(frozen=True)
class TargetSet:
    """Table II targets (world poses [m]) and, per target, whether the controller's model reaches it.

    ``model_reachable`` is counted, not used to select: the targets come from the plant alone."""

    poses: list[np.ndarray]
    model_reachable: list[bool]

    @property
    def model_unreachable(self) -> int:
        """Targets the controller's constraint-aware plan (:func:`plan_target`) calls unreachable."""
        return int(sum(not r for r in self.model_reachable))


def _plant_side_ok(cfg: Table2Config, T: np.ndarray, theta: float, pressures: np.ndarray,
                   T0: np.ndarray) -> bool:
    """The plant-side criteria: PRA within ±``theta_range_deg`` of the stroke centre, at least
    ``min_distance_mm`` from the start, every chamber pressure inside the published limits."""
    params = controller_arm().params
    if abs(theta - 0.5 * sum(params.pra.stroke)) > np.radians(cfg.theta_range_deg):
        return False
    if np.linalg.norm(T[:3, 3] - T0[:3, 3]) * 1e3 < cfg.min_distance_mm:
        return False
    return bool(np.all(pressures >= params.p_min) and np.all(pressures <= params.p_max))


def sample_targets(cfg: Table2Config) -> TargetSet:
    """Target poses (seeded) from the plant's reachable workspace with plant-side criteria only
    (:func:`_plant_side_ok`); the controller's model is asked afterwards whether it can reach each one
    (constraint-aware multi-start plan from the start configuration), and that is only counted."""
    from ..control.planning import plan_target
    from ..sim.workspace import sample_workspace

    T0 = lie.pose_from_user(INITIAL_POSE)
    arm = controller_arm()
    out: list[np.ndarray] = []
    batch = 0
    while len(out) < cfg.n_targets:
        ws = sample_workspace(4 * cfg.n_targets, seed=cfg.seed * 1000 + batch, modes=("uniform",))
        for T, th, p in zip(ws.T_world_ee, ws.theta_rot, ws.arm_pressures_Pa):
            if _plant_side_ok(cfg, T, float(th), p, T0):
                out.append(T)
            if len(out) == cfg.n_targets:
                break
        batch += 1
        if batch > 20:
            raise InputError("could not sample enough targets; relax theta_range_deg / min_distance_mm")
    q_start = plan_target(arm, T0, restarts=0).q
    return TargetSet(out, [plan_target(arm, T, q_start=q_start).reachable for T in out])


def settle_initial_state(cfg: Table2Config) -> InitialState:
    """Regulate the plant from the vented rest to the initial pose with the full framework (the
    motion-capture noise of the settle drawn from ``start_seed``; 0: the protocol's own draw)."""
    seed = [cfg.seed, 999_999] if cfg.start_seed == 0 else [cfg.seed, 999_999, cfg.start_seed]
    return settle_at(lie.pose_from_user(INITIAL_POSE), seed, cfg.settle_s, cfg.plant, cfg.solvers)


def run_trial(task: tuple[Table2Config, InitialState, int, np.ndarray, str]) -> dict[str, Any]:
    """One preset on one target: 30 s regulation + 20 s return. Returns metrics and the time series."""
    cfg, init, k, T_goal, preset = task
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, k], 0.0, preset, cfg.solvers,
                             algorithm=cfg.algorithm, paper_jacobian=cfg.paper_jacobian)
    t, ep, er, tr = regulate(ctrl, plant, T_goal, cfg.regulation_s)
    T0 = lie.pose_from_user(INITIAL_POSE)
    back = run_closed_loop(ctrl, plant, T0, cfg.return_s) if cfg.return_s > 0 else None
    m = trial_metrics(t, ep, er, cfg.regulation_s)
    flags = [f for f in tr.flags if f]
    return {
        "target": k, "preset": preset, "metrics": m.as_dict(), "t": t, "e_pos_mm": ep, "e_rot_deg": er,
        "target_pose": lie.pose_to_user(T_goal).tolist(), "initial_error": (float(ep[0]), float(er[0])),
        "return_final": lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T0)) if back else None,
        "cycles_flagged": len(flags), "median_cycle_ms": float(np.median(tr.cycle_time_s) * 1e3),
        # steps longer than the control period: wall time, so machine-dependent (kept out of the flags)
        "deadline_overruns": tr.overruns + (back.overruns if back is not None else 0),
        "flag_counts": _count_flags(flags),
        # the iterations' final residuals (never cut silently): the worst estimation cycle, the last IK
        "estimation_residual_max": [float(x) for x in np.max(tr.est_residual, axis=0)],
        "ik_residual_final": [float(x) for x in tr.ik_residual[-1]],
    }


def _count_flags(flags: Iterable[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for f in flags:
        for part in f.split(";"):
            out[part] = out.get(part, 0) + 1
    return out


@dataclass
class Table2Result:
    config: Table2Config
    initial: InitialState
    trials: list[dict[str, Any]]
    targets: TargetSet

    def by_preset(self, preset: str) -> list[dict[str, Any]]:
        return sorted((tr for tr in self.trials if tr["preset"] == preset), key=lambda tr: tr["target"])

    def summary(self) -> dict[str, dict[str, Any]]:
        """Table II rows: across-target means, mean ± std, threshold times, failure counts."""
        out: dict[str, dict[str, Any]] = {}
        for p in self.config.presets:
            trs = self.by_preset(p)
            M = [tr["metrics"] for tr in trs]
            t = trs[0]["t"]
            mp = np.mean([tr["e_pos_mm"] for tr in trs], axis=0)
            mr = np.mean([tr["e_rot_deg"] for tr in trs], axis=0)
            out[p] = {
                "overshoot_mm": float(np.mean([m["overshoot_mm"] for m in M])),
                "overshoot_deg": float(np.mean([m["overshoot_deg"] for m in M])),
                "steady_mm": mean_std(np.array([m["steady_mm"] for m in M])),
                "steady_deg": mean_std(np.array([m["steady_deg"] for m in M])),
                "T_50mm_10deg": threshold_time(t, mp, mr, 50.0, 10.0),
                "T_5mm_2deg": threshold_time(t, mp, mr, 5.0, 2.0),
                "failures": int(sum(m["fail_5mm_2deg"] for m in M)),
                "failures_2mm_1deg": int(sum(m["fail_2mm_1deg"] for m in M)),
                "n": len(M),
                "median_cycle_ms": float(np.median([tr["median_cycle_ms"] for tr in trs])),
                "deadline_overruns": int(sum(tr["deadline_overruns"] for tr in trs)),
                # the worst final residual of any cycle's estimation [mm, deg] (the iterations report it)
                "estimation_residual_max": [float(x) for x in np.max([tr["estimation_residual_max"] for tr in trs],
                                                                     axis=0)],
            }
        return out


def run_table2(cfg: Table2Config, workers: int | None = None, progress: bool = True, scheduler: str | None = None,
               cache: TrialCache | None = None) -> Table2Result:
    """Run the whole protocol; ``workers`` processes of a local Dask cluster (default: all cores,
    1 = in process) or a running cluster at ``scheduler``; trials found in ``cache`` are not re-run.
    The result does not depend on the executor or the worker count."""
    # a local cluster comes up (and its workers build the controllers' models) while this process
    # samples the targets and settles the initial state
    with early_cluster(workers, cfg.n_targets * len(cfg.presets), scheduler, cache,
                       setup="qpsoft.experiments.common:warm_up") as cluster:
        targets = sample_targets(cfg)
        init = settle_initial_state(cfg)
        tasks = [(cfg, init, k, T, p) for k, T in enumerate(targets.poses) for p in cfg.presets]
        trials = map_trials(run_trial, tasks, workers, progress, "Table II trials", scheduler=scheduler, cache=cache,
                            cluster=cluster)
    for tr in trials:
        tr["model_reachable"] = targets.model_reachable[tr["target"]]
    return Table2Result(cfg, init, trials, targets)


# ----------------------------------------------------------------------------- outputs
def _fmt_t(x: float) -> str:
    return "> 30" if not np.isfinite(x) else f"{x:.1f}"


def markdown_table(result: Table2Result) -> str:
    """Our Table II beside the paper's."""
    s = result.summary()
    n = result.config.n_targets
    lines = [
        f"| Method | Metric | Overshoot (ours / paper) | Steady state (ours / paper) | T 50mm/10° [s] | T 5mm/2° [s] | Failures /{n} (paper /30) |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in result.config.presets:
        o, pp = s[p], PAPER_TABLE2.get(p)
        for unit, key in (("Pos. (mm)", "mm"), ("Ori. (°)", "deg")):
            ov = f"{o[f'overshoot_{key}']:.2f} / {pp[f'overshoot_{key}']:.2f}" if pp else f"{o[f'overshoot_{key}']:.2f}"
            m, sd = o[f"steady_{key}"]
            st = f"{m:.2f} ± {sd:.2f}" + (f" / {pp[f'steady_{key}'][0]:.2f} ± {pp[f'steady_{key}'][1]:.2f}" if pp else "")
            if key == "mm":
                t1 = f"{_fmt_t(o['T_50mm_10deg'])} / {_fmt_t(pp['T_50mm_10deg'])}" if pp else _fmt_t(o["T_50mm_10deg"])
                t2 = f"{_fmt_t(o['T_5mm_2deg'])} / {_fmt_t(pp['T_5mm_2deg'])}" if pp else _fmt_t(o["T_5mm_2deg"])
                fl = f"{o['failures']} / {pp['failures']}" if pp else str(o["failures"])
            else:
                t1 = t2 = fl = ""
            lines.append(f"| {p if key == 'mm' else ''} | {unit} | {ov} | {st} | {t1} | {t2} | {fl} |")
    return "\n".join(lines)


def _markdown_doc(result: Table2Result) -> str:
    """table2.md: which algorithm, how many targets the controller's model deems unreachable, the table."""
    n, bad = result.config.n_targets, result.targets.model_unreachable
    return (f"# Table II (ours / paper)\n\nAlgorithm: `{result.config.algorithm}`; plant `{result.config.plant}`, "
            f"seed {result.config.seed}"
            + (f", start state {result.config.start_seed}" if result.config.start_seed else "")
            + f". Targets from the plant's workspace; {bad} of {n} are unreachable for the "
            "controller's model (constraint-aware plan), counted, not removed.\n\n" + markdown_table(result) + "\n")


def plot_fig7b(result: Table2Result, plt: Any) -> Any:
    """Across-target mean position and orientation error per preset (Fig. 7(b))."""
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for p in result.config.presets:
        trs = result.by_preset(p)
        t = trs[0]["t"]
        ax[0].plot(t, np.mean([tr["e_pos_mm"] for tr in trs], axis=0), label=p)
        ax[1].plot(t, np.mean([tr["e_rot_deg"] for tr in trs], axis=0), label=p)
    ax[0].set_ylabel("mean position error [mm]")
    ax[1].set_ylabel("mean orientation error [deg]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.set_yscale("log")
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend()
    ax[0].set_title(f"Table II protocol, {result.config.n_targets} targets, plant '{result.config.plant}'")
    return fig


def _trial_rows(result: Table2Result) -> list[list[Any]]:
    keys = list(result.trials[0]["metrics"].keys())
    return [[tr["preset"], tr["target"]] + [f"{v:.2f}" for v in tr["target_pose"]]
            + [f"{tr['initial_error'][0]:.2f}", f"{tr['initial_error'][1]:.2f}"]
            + [tr["metrics"][k] for k in keys]
            + [tr["cycles_flagged"], f"{tr['median_cycle_ms']:.3f}", tr["deadline_overruns"],
               int(tr["model_reachable"])]
            + [f"{x:.5f}" for x in (*tr["estimation_residual_max"], *tr["ik_residual_final"])]
            for tr in sorted(result.trials, key=lambda r: (r["preset"], r["target"]))]


def _curve_rows(result: Table2Result) -> list[list[Any]]:
    return [[tr["preset"], tr["target"], f"{t:.2f}", f"{a:.4f}", f"{b:.4f}"]
            for tr in sorted(result.trials, key=lambda r: (r["preset"], r["target"]))
            for t, a, b in zip(tr["t"], tr["e_pos_mm"], tr["e_rot_deg"])]


def table2_report(result: Table2Result) -> Report:
    """trials.csv, curves.csv, table2.json, table2.md and fig7b.png."""
    keys = list(result.trials[0]["metrics"].keys())
    trials = Table(["preset", "target", "x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg", "initial_error_mm",
                    "initial_error_deg"] + keys + ["cycles_flagged", "median_cycle_ms", "deadline_overruns",
                                                   "model_reachable", "estimation_residual_max_mm",
                                                   "estimation_residual_max_deg", "ik_residual_final_mm",
                                                   "ik_residual_final_deg"],
                   _trial_rows(result))
    doc = {"config": asdict(result.config),
           "initial_state": {"error_mm": result.initial.error_mm, "error_deg": result.initial.error_deg},
           "model_unreachable": result.targets.model_unreachable,
           "model_reachable": result.targets.model_reachable,
           "ours": result.summary(), "paper": PAPER_TABLE2}
    return Report(tables={"trials.csv": trials,
                          "curves.csv": Table(["preset", "target", "t_s", "e_pos_mm", "e_rot_deg"], _curve_rows(result))},
                  documents={"table2.json": doc},
                  markdown={"table2.md": _markdown_doc(result)},
                  figures={"fig7b.png": Plot(lambda plt: plot_fig7b(result, plt))})


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    p.add_argument("--targets", type=positive_int, default=None, help="number of targets (paper: 30)")
    p.add_argument("--presets", nargs="+", default=None, choices=list(PRESETS), help="presets (default: all four)")
    p.add_argument("--plant", default=None, choices=list(PLANTS), help="plant (default: the physical simulator)")
    p.add_argument("--ik", default=None, help="global IK: pinv | qp:<solver> | nlp:<solver> (default qp:daqp)")
    p.add_argument("--allocation", default=None, help="arm allocation: pinv | qp:<solver> (default qp:daqp)")
    p.add_argument("--regulation-s", type=float, default=None, help="regulation time per target [s] (paper: 30)")
    p.add_argument("--return-s", type=float, default=None, help="return time to the initial pose [s] (paper: 20)")
    p.add_argument("--start-seed", type=non_negative_int, default=None,
                   help="another settle of the start state (its noise drawn from this seed; default 0, the protocol's): "
                        "how much the counts depend on the one settled start every trial shares")
    add_executor_arguments(p)


def _configure(args: Any) -> Table2Config:
    solvers = SolverConfig(**given(args, ik="ik", allocation="allocation"))
    cfg = build_config(Table2Config, args, solvers=solvers, **given(args, n_targets="targets", plant="plant",
                       regulation_s="regulation_s", return_s="return_s", start_seed="start_seed"),
                       **({"presets": tuple(args.presets)} if args.presets else {}))
    if cfg.algorithm == "qpsoft":
        check_solvers(cfg.solvers)
    return cfg


def _run(cfg: Table2Config, args: Any) -> Table2Result:
    solvers = "Sec. IV solvers" if cfg.algorithm == "paper" else f"IK {cfg.solvers.ik}, allocation {cfg.solvers.allocation}"
    print(f"Table II: {cfg.n_targets} targets × {len(cfg.presets)} presets on the '{cfg.plant}' plant "
          f"(seed {cfg.seed}, algorithm {cfg.algorithm}, {solvers})")
    return run_table2(cfg, **run_options(args), **executor_options(args))


COMMAND = ExperimentCommand("table2", __doc__, _configure, _run, table2_report, "table2.md", _arguments,
                            algorithm=True)
