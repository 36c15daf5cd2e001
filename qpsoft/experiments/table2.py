"""Table II of seed 000: 6-DoF pose regulation over workspace targets, four control configurations.

Protocol (Sec. V-A): targets sampled (seeded) from the plant's reachable workspace; each trial starts
at the common initial pose ``[0, 450, 300, −90, 0, 0]`` (mm, deg), regulates for 30 s, then returns
to the initial pose for 20 s. The initial state is established once per run by regulating the
plant there with the full framework; every trial is reset to that state, so trials are independent
and can run in parallel, and the result is bit-identical whatever the number of workers. Each target
has its own noise seed, shared by the four presets (a paired comparison).

Outputs (``write_outputs``): ``trials.csv`` (every trial's metrics), ``curves.csv`` (every error
time series), ``table2.json`` and ``table2.md`` (our table beside the paper's), ``fig7b.png``
(across-target mean error curves, the paper's Fig. 7(b)).
"""

from __future__ import annotations

import csv
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .. import lie
from ..control.controller import PRESETS, SoftArmController, SolverConfig, get_preset
from ..control.runner import run_closed_loop
from ..errors import InputError
from ..robots.hpn import HPNArm
from .metrics import mean_std, threshold_time, trial_metrics
from .progress import progress_bar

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
INITIAL_POSE = (0.0, 450.0, 300.0, -90.0, 0.0, 0.0)


@dataclass(frozen=True)
class Table2Config:
    """Settings of one Table II run (defaults: the paper's protocol)."""

    n_targets: int = 30
    seed: int = 0
    presets: tuple[str, ...] = tuple(PRESETS)
    regulation_s: float = 30.0
    return_s: float = 20.0
    settle_s: float = 40.0
    plant: str = "default"
    solvers: SolverConfig = field(default_factory=SolverConfig)
    theta_range_deg: float = 90.0  # targets' PRA angles within ± this of the stroke centre
    min_distance_mm: float = 50.0  # targets at least this far from the initial pose

    def __post_init__(self) -> None:
        if self.n_targets < 1:
            raise InputError("n_targets must be >= 1")
        for p in self.presets:
            get_preset(p)
        if self.regulation_s < 5.0:
            raise InputError("regulation_s must be >= 5 s (the steady-state window)")


@dataclass(frozen=True)
class InitialState:
    arm_pressures: np.ndarray  # (16,) applied [Pa]
    pra_pressures: np.ndarray  # (2,)
    theta_rot: float  # [rad]
    arm_commands: np.ndarray
    pra_commands: np.ndarray
    error_mm: float
    error_deg: float


def sample_targets(cfg: Table2Config) -> list[np.ndarray]:
    """Target poses (seeded): reachable by the plant, at least ``min_distance_mm`` from the start,
    and reached by the controller model's bounded global IK from the start configuration.

    The last filter stands in for the paper's hand-guided target set (poses the arm was physically
    moved through): it drops plant poses that the controller's kinematic model places beyond its
    limits or on another IK branch than the one reachable from the start.
    """
    from ..control.planning import plan_target
    from ..sim.workspace import sample_workspace

    T0 = lie.pose_from_user(INITIAL_POSE)
    arm = _arm()
    q_start = plan_target(arm, T0, restarts=0).q
    lim = np.radians(cfg.theta_range_deg)
    out: list[np.ndarray] = []
    batch = 0
    while len(out) < cfg.n_targets:
        ws = sample_workspace(4 * cfg.n_targets, seed=cfg.seed * 1000 + batch, modes=("uniform",))
        for T, th in zip(ws.T_world_ee, ws.theta_rot):
            if abs(th - 0.5 * sum(arm.params.pra.stroke)) > lim:
                continue
            if np.linalg.norm(T[:3, 3] - T0[:3, 3]) * 1e3 < cfg.min_distance_mm:
                continue
            if not plan_target(arm, T, q_start=q_start, restarts=0, tol_mm=1.0, tol_deg=0.5).reachable:
                continue
            out.append(T)
            if len(out) == cfg.n_targets:
                break
        batch += 1
        if batch > 20:
            raise InputError("could not sample enough targets; relax theta_range_deg / min_distance_mm")
    return out


def _make_plant(kind: str, seed: Any) -> Any:
    from ..sim.hpn_plant import make_plant

    return make_plant(kind, seed=np.random.default_rng(seed))


def settle_initial_state(cfg: Table2Config) -> InitialState:
    """Regulate the plant from the vented rest to the initial pose with the full framework."""
    plant = _make_plant(cfg.plant, [cfg.seed, 999_999])
    ctrl = SoftArmController(_arm(), preset="full", solvers=cfg.solvers)
    ctrl.reset()
    T0 = lie.pose_from_user(INITIAL_POSE)
    run_closed_loop(ctrl, plant, T0, cfg.settle_s)
    tr = plant.truth()
    mm, deg = lie.error_norms(lie.pose_error_unchecked(tr.T_world_ee, T0))
    if mm > 5.0 or deg > 2.0:
        raise InputError(f"could not settle at the initial pose ({mm:.1f} mm, {deg:.2f} deg)")
    return InitialState(tr.arm_pressures_Pa.copy(), tr.pra_pressures_Pa.copy(), float(tr.theta_rot),
                        tr.arm_commands_Pa.copy(), tr.pra_commands_Pa.copy(), mm, deg)


_ARM: HPNArm | None = None


def _arm() -> HPNArm:
    global _ARM
    if _ARM is None:
        _ARM = HPNArm.from_yaml()
    return _ARM


def run_trial(task: tuple[Table2Config, InitialState, int, np.ndarray, str]) -> dict[str, Any]:
    """One preset on one target: 30 s regulation + 20 s return. Returns metrics and the time series."""
    cfg, init, k, T_goal, preset = task
    plant = _make_plant(cfg.plant, [cfg.seed, k])
    plant.reset(init.arm_pressures, init.pra_pressures, init.theta_rot)
    ctrl = SoftArmController(_arm(), preset=preset, solvers=cfg.solvers)
    ctrl.reset(init.arm_commands, init.pra_commands)
    e0 = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))
    tr = run_closed_loop(ctrl, plant, T_goal, cfg.regulation_s)
    T0 = lie.pose_from_user(INITIAL_POSE)
    back = run_closed_loop(ctrl, plant, T0, cfg.return_s) if cfg.return_s > 0 else None
    t = np.concatenate([[0.0], tr.t - tr.t[0] + ctrl.params.period])
    ep = np.concatenate([[e0[0]], tr.err_pos_mm])
    er = np.concatenate([[e0[1]], tr.err_rot_deg])
    m = trial_metrics(t, ep, er, cfg.regulation_s)
    flags = [f for f in tr.flags if f]
    return {
        "target": k, "preset": preset, "metrics": m.as_dict(), "t": t, "e_pos_mm": ep, "e_rot_deg": er,
        "target_pose": lie.pose_to_user(T_goal).tolist(), "initial_error": e0,
        "return_final": lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T0)) if back else None,
        "cycles_flagged": len(flags), "median_cycle_ms": float(np.median(tr.cycle_time_s) * 1e3),
        "flag_counts": _count_flags(flags),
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
            }
        return out


def run_table2(cfg: Table2Config, workers: int | None = None, progress: bool = True) -> Table2Result:
    """Run the whole protocol; ``workers`` processes (default: all cores, 1 = in process)."""
    targets = sample_targets(cfg)
    init = settle_initial_state(cfg)
    tasks = [(cfg, init, k, T, p) for k, T in enumerate(targets) for p in cfg.presets]
    workers = workers or os.cpu_count() or 1
    bar = progress_bar(len(tasks), progress, "Table II trials", "trial")
    trials: list[dict[str, Any]] = []
    if workers <= 1:
        for task in tasks:
            trials.append(run_trial(task))
            bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for res in pool.map(run_trial, tasks, chunksize=1):
                trials.append(res)
                bar.update(1)
    bar.close()
    return Table2Result(cfg, init, trials)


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


def plot_fig7b(result: Table2Result, path: str | Path) -> None:
    """Across-target mean position and orientation error per preset (Fig. 7(b))."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def write_outputs(result: Table2Result, out_dir: str | Path) -> dict[str, Path]:
    """Write trials.csv, curves.csv, table2.json, table2.md and fig7b.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {k: out / v for k, v in (("trials", "trials.csv"), ("curves", "curves.csv"), ("json", "table2.json"),
                                       ("md", "table2.md"), ("fig", "fig7b.png"))}
    keys = list(result.trials[0]["metrics"].keys())
    with open(paths["trials"], "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["preset", "target", "x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg",
                    "initial_error_mm", "initial_error_deg"] + keys + ["cycles_flagged", "median_cycle_ms"])
        for tr in sorted(result.trials, key=lambda r: (r["preset"], r["target"])):
            w.writerow([tr["preset"], tr["target"]] + [f"{v:.2f}" for v in tr["target_pose"]]
                       + [f"{tr['initial_error'][0]:.2f}", f"{tr['initial_error'][1]:.2f}"]
                       + [tr["metrics"][k] for k in keys] + [tr["cycles_flagged"], f"{tr['median_cycle_ms']:.3f}"])
    with open(paths["curves"], "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["preset", "target", "t_s", "e_pos_mm", "e_rot_deg"])
        for tr in sorted(result.trials, key=lambda r: (r["preset"], r["target"])):
            for t, a, b in zip(tr["t"], tr["e_pos_mm"], tr["e_rot_deg"]):
                w.writerow([tr["preset"], tr["target"], f"{t:.2f}", f"{a:.4f}", f"{b:.4f}"])
    cfg = asdict(replace(result.config))
    doc = {"config": cfg, "initial_state": {"error_mm": result.initial.error_mm, "error_deg": result.initial.error_deg},
           "ours": result.summary(), "paper": PAPER_TABLE2}
    paths["json"].write_text(json.dumps(_jsonable(doc), indent=2), encoding="utf-8")
    paths["md"].write_text("# Table II (ours / paper)\n\n" + markdown_table(result) + "\n", encoding="utf-8")
    plot_fig7b(result, paths["fig"])
    return paths
