"""Fig. 8 of seed 000: repeated 6-DoF regulation at one representative target.

Protocol (Sec. V-A, "Repeated comparison at a representative target"): the target differs from the
common initial pose ``[0, 450, 300, −90, 0, 0]`` (mm, deg) by 200 mm in position and 60° of roll
about the tool axis. (a) Each of the four presets regulates to it in ``n_trials`` trials that differ
only in the plant's noise seed; (b) the full framework does the same with 0, 200 and 500 g at the end
effector. Curves are the across-trial mean error with ±1 sample-std bands; the paper's numbers are
the no-PBKS overshoot (> 400 mm) and the full framework's mean position error at t = 20 s
(1.03 / 0.84 / 1.84 mm for the three payloads).

As in Table II the start state is established once per condition (the plant regulated to the initial
pose by the full framework, with the payload already attached); every trial is reset to it, so
trials are independent, run in a process pool and are bit-identical whatever the number of workers.
Trial ``i`` uses the noise seed ``[seed, 8, i]`` in every condition (a paired comparison).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from .. import lie
from ..control.controller import PRESETS, get_preset
from ..errors import InputError
from .cli_args import ExperimentCommand, build_config, float_list, given, positive_int, run_options
from .common import INITIAL_POSE, InitialState, SoftArmProtocol, parallel_map, regulate, settle_at, start_from
from .metrics import mean_std, overshoot
from .output import SOFT_ARM_MODELS, Plot, Report, Table

#: Representative target: this offset [mm] (world) and roll [deg] about the tool axis from the start.
FIG8_OFFSET_MM = (-200.0, 0.0, 0.0)
FIG8_ROLL_DEG = 60.0

#: Numbers the paper states for Fig. 8 (Sec. V-A).
PAPER_FIG8: dict[str, Any] = {
    "no_pbks_overshoot_mm": "> 400 (error grows from 200 to ~600 mm within 2 s)",
    "full_overshoot_mm": "< 1",
    "full_error_at_20s_mm": {"0.0": 1.03, "0.2": 0.84, "0.5": 1.84},
}


def fig8_target(offset_mm: Sequence[float] = FIG8_OFFSET_MM, roll_deg: float = FIG8_ROLL_DEG) -> np.ndarray:
    """The representative goal (4×4, world [m]): the initial pose moved by ``offset_mm`` [mm] and
    rolled by ``roll_deg`` [deg] about its own tool axis."""
    T0 = lie.pose_from_user(INITIAL_POSE)
    T = T0 @ lie.transform(lie.rot_z(np.radians(roll_deg)))
    T[:3, 3] = T0[:3, 3] + np.asarray(offset_mm, float) * 1e-3
    return T


# ----------------------------------------------------------------------------- the protocol
@dataclass(frozen=True)
class Fig8Config(SoftArmProtocol):
    """Settings of one Fig. 8 run (defaults: the paper's protocol; ``duration_s`` covers the 20 s
    evaluation time and the Table II 30 s regulation)."""

    n_trials: int = 10
    presets: tuple[str, ...] = tuple(PRESETS)
    payloads_kg: tuple[float, ...] = (0.0, 0.2, 0.5)
    duration_s: float = 30.0
    eval_s: float = 20.0

    QUICK: ClassVar[dict[str, Any]] = {"n_trials": 2, "duration_s": 22.0}

    def __post_init__(self) -> None:
        super().__post_init__()
        for p in self.presets:
            get_preset(p)
        if self.n_trials < 1 or not 0.0 < self.eval_s <= self.duration_s:
            raise InputError(f"n_trials >= 1 and 0 < eval_s <= duration_s are required, got {self.n_trials}, "
                             f"{self.eval_s}, {self.duration_s}")
        if any(not (0.0 <= m <= 1.0) for m in self.payloads_kg):
            raise InputError("payloads must lie in [0, 1] kg")


def _condition_key(preset: str, payload_kg: float) -> str:
    return preset if payload_kg == 0.0 else f"{preset}+{payload_kg * 1e3:.0f}g"


def run_trial(task: tuple[Fig8Config, InitialState, str, float, int]) -> dict[str, Any]:
    """One trial: ``preset`` with ``payload_kg`` [kg], noise seed index ``i``; error series from t = 0."""
    cfg, init, preset, payload, i = task
    T_goal = fig8_target()
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 8, i], payload, preset, cfg.solvers,
                             algorithm=cfg.algorithm, paper_jacobian=cfg.paper_jacobian)
    t, ep, er, _ = regulate(ctrl, plant, T_goal, cfg.duration_s)
    k = int(np.argmin(np.abs(t - cfg.eval_s)))
    return {"preset": preset, "payload_kg": payload, "trial": i, "t": t, "e_pos_mm": ep, "e_rot_deg": er,
            "overshoot_mm": overshoot(ep), "overshoot_deg": overshoot(er), "max_mm": float(np.max(ep)),
            "at_eval_mm": float(ep[k]), "at_eval_deg": float(er[k]), "final_mm": float(ep[-1]),
            "final_deg": float(er[-1])}


@dataclass
class Fig8Result:
    config: Fig8Config
    starts: dict[float, InitialState]
    trials: list[dict[str, Any]]

    def condition(self, preset: str, payload_kg: float) -> list[dict[str, Any]]:
        return sorted((tr for tr in self.trials if tr["preset"] == preset and tr["payload_kg"] == payload_kg),
                      key=lambda tr: tr["trial"])

    def conditions(self) -> list[tuple[str, float]]:
        seen: list[tuple[str, float]] = []
        for tr in self.trials:
            c = (tr["preset"], tr["payload_kg"])
            if c not in seen:
                seen.append(c)
        return seen

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per condition: mean ± std of overshoot, error at ``eval_s`` and at the end, and the peak
        of the mean position-error curve [mm, deg]."""
        out: dict[str, dict[str, Any]] = {}
        for preset, m in self.conditions():
            trs = self.condition(preset, m)
            mean_curve = np.mean([tr["e_pos_mm"] for tr in trs], axis=0)
            row: dict[str, Any] = {"preset": preset, "payload_kg": m, "n": len(trs),
                                   "initial_mm": float(trs[0]["e_pos_mm"][0]),
                                   "initial_deg": float(trs[0]["e_rot_deg"][0]),
                                   "mean_curve_peak_mm": float(np.max(mean_curve)),
                                   "mean_curve_peak_t_s": float(trs[0]["t"][int(np.argmax(mean_curve))])}
            for key in ("overshoot_mm", "overshoot_deg", "at_eval_mm", "at_eval_deg", "final_mm", "final_deg"):
                row[key] = mean_std(np.array([tr[key] for tr in trs]))
            out[_condition_key(preset, m)] = row
        return out


def run_fig8(cfg: Fig8Config, workers: int | None = None, progress: bool = True) -> Fig8Result:
    """Settle one start state per payload, then run every (preset × trial) and (payload × trial)."""
    T0 = lie.pose_from_user(INITIAL_POSE)
    payloads = sorted(set(cfg.payloads_kg) | {0.0})
    starts = {m: settle_at(T0, [cfg.seed, 999_999, round(m * 1e3)], cfg.settle_s, cfg.plant, cfg.solvers, m)
              for m in payloads}
    conds = [(p, 0.0) for p in cfg.presets] + [("full", m) for m in cfg.payloads_kg if m != 0.0]
    if 0.0 in cfg.payloads_kg and "full" not in cfg.presets:
        conds.append(("full", 0.0))
    tasks = [(cfg, starts[m], p, m, i) for p, m in conds for i in range(cfg.n_trials)]
    return Fig8Result(cfg, starts, parallel_map(run_trial, tasks, workers, progress, "Fig. 8 trials"))


# ----------------------------------------------------------------------------- outputs
def markdown_summary(result: Fig8Result) -> str:
    """Our Fig. 8 numbers beside the paper's."""
    s = result.summary()
    ev = result.config.eval_s
    paper20 = PAPER_FIG8["full_error_at_20s_mm"]
    lines = [(f"| Condition | Overshoot [mm] | Peak of mean curve [mm] (t) | e_p at {ev:g} s [mm] | e_R at {ev:g} s [°] "
             f"| e_p final [mm] | Paper |"), "|---|---|---|---|---|---|---|"]
    for key, r in s.items():
        paper = ""
        if r["preset"] == "no_pbks":
            paper = f"overshoot {PAPER_FIG8['no_pbks_overshoot_mm']}"
        elif r["preset"] == "full":
            ref = paper20.get(f"{r['payload_kg']:.1f}", float("nan"))
            paper = f"e_p(20 s) = {ref:.2f} mm"
            if r["payload_kg"] == 0.0:
                paper += f", overshoot {PAPER_FIG8['full_overshoot_mm']}"
        lines.append(f"| {key} | {r['overshoot_mm'][0]:.2f} ± {r['overshoot_mm'][1]:.2f} "
                     f"| {r['mean_curve_peak_mm']:.1f} ({r['mean_curve_peak_t_s']:.1f} s) "
                     f"| {r['at_eval_mm'][0]:.2f} ± {r['at_eval_mm'][1]:.2f} "
                     f"| {r['at_eval_deg'][0]:.2f} ± {r['at_eval_deg'][1]:.2f} "
                     f"| {r['final_mm'][0]:.2f} ± {r['final_mm'][1]:.2f} | {paper} |")
    return "\n".join(lines)


def plot_fig8(result: Fig8Result, plt: Any) -> Any:
    """(a) the presets, (b) the payloads: mean position / orientation error with +1 std bands."""
    fig, ax = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    cfg = result.config
    groups = [[(p, 0.0) for p in cfg.presets], [("full", m) for m in sorted(set(cfg.payloads_kg))]]
    for col, conds in enumerate(groups):
        for preset, m in conds:
            trs = result.condition(preset, m)
            if not trs:
                continue
            t = trs[0]["t"]
            label = preset if col == 0 else f"{m * 1e3:.0f} g"
            for row, key in enumerate(("e_pos_mm", "e_rot_deg")):
                Y = np.array([tr[key] for tr in trs])
                mu, sd = Y.mean(axis=0), Y.std(axis=0, ddof=1) if len(trs) > 1 else np.zeros(t.size)
                line, = ax[row, col].plot(t, mu, label=label)
                ax[row, col].fill_between(t, mu, mu + sd, color=line.get_color(), alpha=0.25, lw=0)
        ax[0, col].set_yscale("log")
        ax[1, col].set_yscale("log")
        ax[0, col].legend(fontsize=8)
        ax[1, col].set_xlabel("time [s]")
        for a in ax[:, col]:
            a.grid(True, which="both", alpha=0.3)
            a.axvline(cfg.eval_s, color="k", lw=0.6, ls=":")
    ax[0, 0].set_ylabel("position error [mm]")
    ax[1, 0].set_ylabel("orientation error [deg]")
    ax[0, 0].set_title(f"(a) presets, {cfg.n_trials} trials each (mean, +1 std)")
    ax[0, 1].set_title("(b) full framework with payloads")
    return fig


def _curve_rows(result: Fig8Result) -> list[list[Any]]:
    rows = []
    for preset, m in result.conditions():
        trs = result.condition(preset, m)
        P = np.array([tr["e_pos_mm"] for tr in trs])
        R = np.array([tr["e_rot_deg"] for tr in trs])
        dd = 1 if len(trs) > 1 else 0
        rows += [[preset, m, f"{t:.2f}", f"{P[:, k].mean():.4f}", f"{P[:, k].std(ddof=dd):.4f}",
                  f"{R[:, k].mean():.4f}", f"{R[:, k].std(ddof=dd):.4f}"] for k, t in enumerate(trs[0]["t"])]
    return rows


def fig8_report(result: Fig8Result) -> Report:
    """trials.csv, curves.csv (mean and std per condition), fig8.json, fig8.md and fig8.png."""
    keys = ["overshoot_mm", "overshoot_deg", "max_mm", "at_eval_mm", "at_eval_deg", "final_mm", "final_deg"]
    trials = Table(["preset", "payload_kg", "trial"] + keys,
                   [[tr["preset"], tr["payload_kg"], tr["trial"]] + [f"{tr[k]:.4f}" for k in keys] for tr in result.trials])
    curves = Table(["preset", "payload_kg", "t_s", "mean_e_pos_mm", "std_e_pos_mm", "mean_e_rot_deg", "std_e_rot_deg"],
                   _curve_rows(result))
    doc = {"config": asdict(result.config), "target_pose": lie.pose_to_user(fig8_target()).tolist(),
           "starts": {f"{m:g}": {"error_mm": s.error_mm, "error_deg": s.error_deg} for m, s in result.starts.items()},
           "ours": result.summary(), "paper": PAPER_FIG8}
    return Report(tables={"trials.csv": trials, "curves.csv": curves}, documents={"fig8.json": doc},
                  markdown={"fig8.md": "# Fig. 8 (ours beside the paper's)\n\n" + markdown_summary(result) + "\n"},
                  figures={"fig8.png": Plot(lambda plt: plot_fig8(result, plt))}, provenance=SOFT_ARM_MODELS)


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    p.add_argument("--trials", type=positive_int, default=None, help="trials per condition (noise seeds; paper: 10)")
    p.add_argument("--presets", nargs="+", default=None, choices=list(PRESETS), help="presets of panel (a) (default: all)")
    p.add_argument("--payloads", type=float_list, default=None, help="comma-separated payloads [kg] for panel (b)")
    p.add_argument("--duration", type=float, default=None, help="regulation time per trial [s] (default 30)")


def _configure(args: Any) -> Fig8Config:
    presets = {"presets": tuple(args.presets)} if args.presets else {}
    return build_config(Fig8Config, args, **presets, **given(args, n_trials="trials", payloads_kg="payloads",
                                                             duration_s="duration"))


COMMAND = ExperimentCommand(
    "fig8", __doc__, _configure, lambda cfg, a: run_fig8(cfg, **run_options(a)),
    fig8_report, "fig8.md", _arguments, algorithm=True)
