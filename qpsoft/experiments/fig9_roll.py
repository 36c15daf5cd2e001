"""Fig. 9 of seed 000: a time-indexed roll about the tool axis with the other five DoFs regulated.

Protocol (Sec. V-B.1): the end effector rolls 180° about its own (tool, z) axis while its position
and the two other orientation components are held at their initial values. The roll reference is
time-indexed (:func:`~qpsoft.experiments.roll.track_roll`): by default the goal moves on every
control cycle (``step_deg = 0``); ``--step`` > 0 gives discretised goals, each a new goal.

At the initial pose ``[0, 450, 300, −90, 0, 0]`` the controller's model reaches about ±165° of tool
roll before the PRA meets its ±135° end stops, so the 180° sweep runs from −90° to +90° about the
initial pose (the arm is first settled at −90°). :func:`check_roll_fits` verifies that along the
sweep: it solves the model's bounded IK for every intermediate goal and asks :func:`plan_roll`
whether the PRA travel fits one stroke; a roll that needs release-and-reset is refused here (the
lightbulb task in :mod:`.tasks` runs such plans).

Metrics during the motion (paper: 4.8 mm and 1.0°): position error to the held position, non-roll
orientation error = angle between the true and the commanded tool axis, and the roll tracking error.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from .. import lie
from ..control.controller import get_preset
from ..control.planning import RollPlan
from ..errors import InputError
from .cli_args import ExperimentCommand, build_config, given, positive_int, run_options
from .common import INITIAL_POSE, SoftArmProtocol, parallel_map, settle_at, start_from
from .metrics import mean_std
from .output import SOFT_ARM_MODELS, Plot, Report, Table, markdown_table
from .roll import check_roll_fits, roll_and_tilt, rolled, track_roll

PAPER_FIG9: dict[str, float] = {"roll_deg": 180.0, "mean_pos_mm": 4.8, "mean_nonroll_deg": 1.0}


@dataclass(frozen=True)
class RollConfig(SoftArmProtocol):
    """Settings of the Fig. 9 run: the sweep ``phi_from_deg → phi_to_deg`` about the initial pose at
    ``rate_deg_s``, after a settled start at ``phi_from_deg`` and followed by ``hold_s``."""

    phi_from_deg: float = -90.0
    phi_to_deg: float = 90.0
    rate_deg_s: float = 3.0
    step_deg: float = 0.0  # 0: the goal moves every cycle (the paper's time-indexed roll); > 0: discretised goals
    hold_s: float = 5.0
    n_trials: int = 3
    preset: str = "full"

    QUICK: ClassVar[dict[str, Any]] = {"phi_from_deg": -30.0, "phi_to_deg": 30.0, "rate_deg_s": 6.0, "n_trials": 1,
                                       "hold_s": 2.0, "settle_s": 30.0}

    def __post_init__(self) -> None:
        super().__post_init__()
        get_preset(self.preset)
        if self.n_trials < 1 or not 0 <= self.step_deg < 90 or self.rate_deg_s <= 0:
            raise InputError("n_trials >= 1, 0 <= step_deg < 90 (0: continuous) and rate_deg_s > 0 are required")


def run_roll_trial(task: tuple[RollConfig, Any, int]) -> dict[str, Any]:
    """One sweep with noise seed index ``i``; metrics over the motion (hold excluded)."""
    cfg, init, i = task
    T_base = lie.pose_from_user(INITIAL_POSE)
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 9, i], 0.0, cfg.preset, cfg.solvers,
                             algorithm=cfg.algorithm, paper_jacobian=cfg.paper_jacobian)
    roll0 = roll_and_tilt(T_base, plant.truth().T_world_ee)[0]
    tr = track_roll(ctrl, plant, T_base, cfg.phi_from_deg, cfg.phi_to_deg, cfg.rate_deg_s, cfg.step_deg, cfg.hold_s)
    t_motion = abs(cfg.phi_to_deg - cfg.phi_from_deg) / cfg.rate_deg_s
    moving = tr.t <= tr.t[0] + t_motion
    return {"trial": i, "trace": tr, "mean_pos_mm": float(np.mean(tr.e_pos_mm[moving])),
            "max_pos_mm": float(np.max(tr.e_pos_mm[moving])), "mean_tilt_deg": float(np.mean(tr.e_tilt_deg[moving])),
            "max_tilt_deg": float(np.max(tr.e_tilt_deg[moving])),
            "mean_abs_roll_err_deg": float(np.mean(np.abs(tr.e_roll_deg[moving]))),
            "roll_achieved_deg": float(tr.roll_deg[-1] - roll0),
            "final_pos_mm": float(tr.e_pos_mm[-1]), "final_roll_err_deg": float(tr.e_roll_deg[-1]),
            "theta_range_deg": (float(tr.theta_rot_deg.min()), float(tr.theta_rot_deg.max()))}


@dataclass
class RollResult:
    config: RollConfig
    plan: RollPlan
    start_error: tuple[float, float]
    trials: list[dict[str, Any]]

    def summary(self) -> dict[str, Any]:
        keys = ("mean_pos_mm", "max_pos_mm", "mean_tilt_deg", "max_tilt_deg", "mean_abs_roll_err_deg",
                "roll_achieved_deg", "final_pos_mm", "final_roll_err_deg")
        out: dict[str, Any] = {}
        for k in keys:
            out[k] = mean_std(np.array([tr[k] for tr in self.trials]))
        out["n"] = len(self.trials)
        out["pra_plan"] = self.plan.describe()
        return out


def run_fig9(cfg: RollConfig, workers: int | None = None, progress: bool = True) -> RollResult:
    """Check the sweep fits one PRA stroke, settle at its start, run ``n_trials`` sweeps."""
    T_base = lie.pose_from_user(INITIAL_POSE)
    plan = check_roll_fits(T_base, cfg.phi_from_deg, cfg.phi_to_deg)
    init = settle_at(rolled(T_base, cfg.phi_from_deg), [cfg.seed, 999_998], cfg.settle_s, cfg.plant, cfg.solvers)
    trials = parallel_map(run_roll_trial, [(cfg, init, i) for i in range(cfg.n_trials)], workers, progress,
                          "Fig. 9 trials")
    return RollResult(cfg, plan, (init.error_mm, init.error_deg), trials)


def plot_fig9(result: RollResult, plt: Any) -> Any:
    """Tool roll, position error and non-roll orientation error of every sweep."""
    fig, ax = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    for r in result.trials:
        tr = r["trace"]
        t = tr.t - tr.t[0]
        ax[0].plot(t, tr.roll_deg, lw=1, label=f"roll, trial {r['trial']}")
        ax[1].plot(t, tr.e_pos_mm, lw=1)
        ax[2].plot(t, tr.e_tilt_deg, lw=1)
    tr = result.trials[0]["trace"]
    ax[0].plot(tr.t - tr.t[0], tr.phi_ref_deg, "k--", lw=1, label="reference")
    ax[0].plot(tr.t - tr.t[0], tr.theta_rot_deg, "k:", lw=1, label="PRA angle θ_rot")
    ax[0].set_ylabel("tool roll [deg]")
    ax[0].legend(fontsize=7)
    ax[1].set_ylabel("position error [mm]")
    ax[1].axhline(PAPER_FIG9["mean_pos_mm"], color="r", lw=0.8, ls=":", label="paper mean")
    ax[2].set_ylabel("non-roll orient. error [deg]")
    ax[2].axhline(PAPER_FIG9["mean_nonroll_deg"], color="r", lw=0.8, ls=":", label="paper mean")
    ax[1].legend(fontsize=7)
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    return fig


def _trace_rows(result: RollResult) -> list[list[Any]]:
    return [[r["trial"], f"{tr.t[k]:.2f}", f"{tr.phi_ref_deg[k]:.3f}", f"{tr.roll_deg[k]:.3f}", f"{tr.e_pos_mm[k]:.4f}",
             f"{tr.e_tilt_deg[k]:.4f}", f"{tr.e_roll_deg[k]:.4f}", f"{tr.theta_rot_deg[k]:.3f}"]
            for r in result.trials for tr in (r["trace"],) for k in range(tr.t.size)]


def markdown_fig9(result: RollResult) -> str:
    """Our Fig. 9 numbers beside the paper's."""
    s = result.summary()
    m = lambda k: f"{s[k][0]:.2f} ± {s[k][1]:.2f}"
    rows = [("mean position error [mm]", m("mean_pos_mm"), PAPER_FIG9["mean_pos_mm"]),
            ("mean non-roll orientation error [°]", m("mean_tilt_deg"), PAPER_FIG9["mean_nonroll_deg"]),
            ("max position error [mm]", m("max_pos_mm"), ""), ("max non-roll orientation error [°]", m("max_tilt_deg"), ""),
            ("mean roll tracking error [°]", m("mean_abs_roll_err_deg"), ""),
            ("roll achieved [°]", m("roll_achieved_deg"), PAPER_FIG9["roll_deg"]), ("PRA plan", "; ".join(s["pra_plan"]), "")]
    cfg = result.config
    return "\n".join(["# Fig. 9: independent roll (ours beside the paper's)", "",
                      (f"Roll {cfg.phi_from_deg:+.0f}° → {cfg.phi_to_deg:+.0f}° about the initial pose at "
                       f"{cfg.rate_deg_s:g}°/s, {s['n']} trials (mean ± std across trials); "
                       + ("the goal moves on every control cycle." if cfg.step_deg == 0 else
                          f"goals advance in {cfg.step_deg:g}° steps.")), "",
                      *markdown_table(["Metric (during the motion)", "Ours", "Paper"], rows)]) + "\n"


def fig9_report(result: RollResult) -> Report:
    """trace.csv (every trial), fig9.json, fig9.md and fig9.png."""
    doc = {"config": asdict(result.config), "start_error": result.start_error, "ours": result.summary(),
           "paper": PAPER_FIG9, "trials": [{k: v for k, v in r.items() if k != "trace"} for r in result.trials]}
    trace = Table(["trial", "t_s", "phi_ref_deg", "roll_deg", "e_pos_mm", "e_tilt_deg", "e_roll_deg", "theta_rot_deg"],
                  _trace_rows(result))
    return Report(tables={"trace.csv": trace}, documents={"fig9.json": doc}, markdown={"fig9.md": markdown_fig9(result)},
                  figures={"fig9.png": Plot(lambda plt: plot_fig9(result, plt))}, provenance=SOFT_ARM_MODELS)


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    p.add_argument("--trials", type=positive_int, default=None, help="sweeps (noise seeds; default 3)")
    p.add_argument("--from-deg", type=float, default=None, help="roll at the start of the sweep [deg] (default -90)")
    p.add_argument("--to-deg", type=float, default=None, help="roll at the end of the sweep [deg] (default 90)")
    p.add_argument("--rate", type=float, default=None, help="roll rate [deg/s] (default 3)")
    p.add_argument("--step", type=float, default=None, help="roll goal step [deg] (default 0: the goal moves every cycle)")
    p.add_argument("--preset", default=None, help="controller preset (default full)")


def _configure(args: Any) -> RollConfig:
    return build_config(RollConfig, args, **given(args, n_trials="trials", phi_from_deg="from_deg",
                                                  phi_to_deg="to_deg", rate_deg_s="rate", step_deg="step",
                                                  preset="preset"))


COMMAND = ExperimentCommand(
    "fig9_roll", __doc__, _configure, lambda cfg, a: run_fig9(cfg, **run_options(a)),
    fig9_report, "fig9.md", _arguments, algorithm=True)
