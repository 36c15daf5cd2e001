"""Fig. 9 of seed 000: a time-indexed roll about the tool axis with the other five DoFs regulated.

Protocol (Sec. V-B.1): the end effector rolls 180° about its own (tool, z) axis while its position
and the two other orientation components are held at their initial values. The roll reference is
time-indexed: a sequence of intermediate goals ``T_base · Rz(φ_k)`` that advance by ``step_deg``
every ``step_deg / rate`` seconds. Small steps matter: ``pose_error``'s Log takes the short way
round, so a goal more than 180° away would be approached in the wrong direction.

At the initial pose ``[0, 450, 300, −90, 0, 0]`` the controller's model reaches about ±165° of tool
roll before the PRA meets its ±135° end stops, so the 180° sweep runs from −90° to +90° about the
initial pose (the arm is first settled at −90°). :func:`check_roll_fits` verifies that along the
sweep: it solves the model's bounded IK for every intermediate goal and asks :func:`plan_roll`
whether the PRA travel fits one stroke; a roll that needs release-and-reset is refused here (the
lightbulb task in :mod:`.tasks` runs such plans).

Metrics during the motion (paper: 4.8 mm and 1.0°): position error to the held position, non-roll
orientation error = angle between the true and the commanded tool axis, and the roll tracking error.

:func:`track_roll` (the roll tracker with a per-cycle hook) is shared with the tasks.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import lie
from ..control.controller import SoftArmController, SolverConfig, get_preset
from ..control.planning import RollPlan, plan_roll, plan_target
from ..control.runner import run_closed_loop
from ..errors import InputError
from .fig8 import parallel_map, pyplot, settle_at, start_from, write_json
from .table2 import INITIAL_POSE, _arm

PAPER_FIG9: dict[str, float] = {"roll_deg": 180.0, "mean_pos_mm": 4.8, "mean_nonroll_deg": 1.0}


# ----------------------------------------------------------------------------- geometry of a roll
def rolled(T_base: np.ndarray, roll_deg: float) -> np.ndarray:
    """``T_base · Rz(roll)``: the pose rolled by ``roll_deg`` [deg] about its own tool axis."""
    return T_base @ lie.transform(lie.rot_z(np.radians(roll_deg)))


def roll_and_tilt(T_base: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """Swing-twist split of ``T_baseᵀ T`` about the tool axis: (twist = roll [deg] in (−180, 180],
    swing = angle between the two tool axes [deg])."""
    R = T_base[:3, :3].T @ T[:3, :3]
    tilt = float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))
    # twist about z of a rotation R: 2·atan2(q_z, q_w) = atan2(R10 − R01, R00 + R11)
    roll = float(np.degrees(np.arctan2(R[1, 0] - R[0, 1], R[0, 0] + R[1, 1])))
    return roll, tilt


@dataclass
class RollTrace:
    """Per-cycle log of a roll motion (one row per control cycle; angles [deg], lengths [mm]).

    ``roll_deg`` is the true tool roll relative to ``T_base``, unwrapped over time; ``e_pos_mm`` the
    true position error to the commanded position; ``e_tilt_deg`` the non-roll orientation error
    (angle between true and commanded tool axes); ``e_roll_deg`` = roll − reference.
    """

    t: np.ndarray
    phi_ref_deg: np.ndarray
    roll_deg: np.ndarray
    e_pos_mm: np.ndarray
    e_tilt_deg: np.ndarray
    theta_rot_deg: np.ndarray
    flags: list[str] = field(default_factory=list)

    @property
    def e_roll_deg(self) -> np.ndarray:
        return self.roll_deg - self.phi_ref_deg

    def extend(self, other: RollTrace) -> RollTrace:
        return RollTrace(*(np.concatenate([getattr(self, k), getattr(other, k)]) for k in
                           ("t", "phi_ref_deg", "roll_deg", "e_pos_mm", "e_tilt_deg", "theta_rot_deg")),
                         flags=self.flags + other.flags)


def _unwrap_near(angle_deg: float, reference_deg: float) -> float:
    return reference_deg + (angle_deg - reference_deg + 180.0) % 360.0 - 180.0


def track_roll(ctrl: SoftArmController, plant: Any, T_base: np.ndarray, phi_from_deg: float, phi_to_deg: float,
               rate_deg_s: float, step_deg: float = 6.0, hold_s: float = 0.0,
               on_cycle: Callable[[Any], None] | None = None, roll_offset_deg: float | None = None) -> RollTrace:
    """Regulate ``plant`` along the roll ``T_base · Rz(φ)``, φ from ``phi_from_deg`` to ``phi_to_deg``
    at ``rate_deg_s`` [deg/s] in goal steps of at most ``step_deg``, then hold the last goal ``hold_s`` [s].

    Args:
        ctrl: the controller (its state carries over from earlier calls).
        on_cycle: called with the plant after every control cycle (e.g. to update an external load).
        roll_offset_deg: the unwrapped roll the plant has now (default: the reference ``phi_from_deg``
            plus the measured twist difference, so the log is continuous across calls).

    Returns:
        The per-cycle :class:`RollTrace` (goal i+1 is set once goal i's time is over).
    """
    if not (np.isfinite(rate_deg_s) and rate_deg_s > 0 and np.isfinite(step_deg) and step_deg > 0):
        raise InputError("rate and step must be positive")
    if not (abs(step_deg) < 90.0):
        raise InputError("roll goal steps must be below 90 deg (pose_error takes the short way)")
    period = ctrl.params.period
    span = phi_to_deg - phi_from_deg
    n_steps = max(1, int(np.ceil(abs(span) / step_deg - 1e-9)))
    cycles_per_step = max(1, round(abs(span) / n_steps / rate_deg_s / period)) if span else 1
    if span == 0.0:
        n_steps = 0
    roll_now = roll_and_tilt(T_base, plant.truth().T_world_ee)[0]
    unwrapped = [_unwrap_near(roll_now, phi_from_deg) if roll_offset_deg is None else roll_offset_deg]
    cols: dict[str, list[float]] = {k: [] for k in ("t", "ref", "roll", "ep", "et", "th")}
    flags: list[str] = []

    def log(phi_ref: float, T_goal: np.ndarray) -> Callable[[int, float], None]:
        def cycle(_k: int, ep: float) -> None:
            tr = plant.truth()
            tilt = roll_and_tilt(T_goal, tr.T_world_ee)[1]
            r_base = _unwrap_near(roll_and_tilt(T_base, tr.T_world_ee)[0], unwrapped[0])
            unwrapped[0] = r_base
            cols["t"].append(tr.t)
            cols["ref"].append(phi_ref)
            cols["roll"].append(r_base)
            cols["ep"].append(ep)
            cols["et"].append(tilt)
            cols["th"].append(float(np.degrees(tr.theta_rot)))
            if on_cycle is not None:
                on_cycle(plant)
        return cycle

    goals = [phi_from_deg + span * (i + 1) / n_steps for i in range(n_steps)]
    segments = [(phi, cycles_per_step) for phi in goals]
    n_hold = round(hold_s / period)
    if n_hold:
        segments.append((phi_to_deg, n_hold))
    for phi, n in segments:
        T_goal = rolled(T_base, phi)
        tr = run_closed_loop(ctrl, plant, T_goal, n * period, on_cycle=log(phi, T_goal))
        flags.extend(tr.flags)
    return RollTrace(np.array(cols["t"]), np.array(cols["ref"]), np.array(cols["roll"]), np.array(cols["ep"]),
                     np.array(cols["et"]), np.array(cols["th"]), flags)


def pra_path(T_base: np.ndarray, phi_from_deg: float, phi_to_deg: float, step_deg: float = 5.0) -> np.ndarray:
    """PRA angles [rad] the controller model's bounded IK needs along the roll (chained warm starts).

    Raises:
        InputError: an intermediate goal is unreachable (the roll leaves the workspace at this pose).
    """
    arm = _arm()
    q_start = plan_target(arm, T_base, restarts=0).q  # the branch the initial pose is on
    q = plan_target(arm, rolled(T_base, phi_from_deg), q_start=q_start, restarts=0).q
    n = max(1, int(np.ceil(abs(phi_to_deg - phi_from_deg) / step_deg)))
    out = [q[0]]
    for i in range(1, n + 1):
        phi = phi_from_deg + (phi_to_deg - phi_from_deg) * i / n
        p = plan_target(arm, rolled(T_base, phi), q_start=q, restarts=0, tol_mm=1.0, tol_deg=0.5)
        if not p.reachable:
            raise InputError(f"roll goal {phi:.1f} deg is unreachable at this pose: {p.summary()}")
        q = p.q
        out.append(q[0])
    return np.array(out)


def check_roll_fits(T_base: np.ndarray, phi_from_deg: float, phi_to_deg: float) -> RollPlan:
    """The roll's PRA travel as a :func:`plan_roll` plan; refused unless it is a single stroke.

    Raises:
        InputError: the PRA travel needs release-and-reset (more than one stroke).
    """
    th = pra_path(T_base, phi_from_deg, phi_to_deg)
    stroke = _arm().params.pra.stroke
    # the PRA does not travel monotonically in general: its largest excursion from the start decides
    travel = float(th[np.argmax(np.abs(th - th[0]))] - th[0])
    plan = plan_roll(travel, float(np.clip(th[0], *stroke)), stroke, margin=0.0)
    if len(plan.strokes) > 1:
        raise InputError(f"the roll needs {len(plan.strokes)} PRA strokes (release-and-reset): {plan.describe()}")
    return plan


# ----------------------------------------------------------------------------- Fig. 9
@dataclass(frozen=True)
class RollConfig:
    """Settings of the Fig. 9 run: the sweep ``phi_from_deg → phi_to_deg`` about the initial pose at
    ``rate_deg_s``, after a settled start at ``phi_from_deg`` and followed by ``hold_s``."""

    phi_from_deg: float = -90.0
    phi_to_deg: float = 90.0
    rate_deg_s: float = 3.0
    step_deg: float = 6.0  # PRA increments per goal above the controller's 4° hand-off threshold
    hold_s: float = 5.0
    n_trials: int = 3
    seed: int = 0
    preset: str = "full"
    settle_s: float = 40.0
    plant: str = "default"
    solvers: SolverConfig = field(default_factory=SolverConfig)

    def __post_init__(self) -> None:
        get_preset(self.preset)
        if self.n_trials < 1 or not 0 < self.step_deg < 90 or self.rate_deg_s <= 0:
            raise InputError("n_trials >= 1, 0 < step_deg < 90 and rate_deg_s > 0 are required")


def run_roll_trial(task: tuple[RollConfig, Any, int]) -> dict[str, Any]:
    """One sweep with noise seed index ``i``; metrics over the motion (hold excluded)."""
    cfg, init, i = task
    T_base = lie.pose_from_user(INITIAL_POSE)
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 9, i], 0.0, cfg.preset, cfg.solvers)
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
            x = np.array([tr[k] for tr in self.trials])
            out[k] = (float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0)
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


def write_fig9(result: RollResult, out_dir: str | Path) -> dict[str, Path]:
    """Write trace.csv (every trial), fig9.json, fig9.md and fig9.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {k: out / v for k, v in (("trace", "trace.csv"), ("json", "fig9.json"), ("md", "fig9.md"),
                                       ("fig", "fig9.png"))}
    with open(paths["trace"], "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", "t_s", "phi_ref_deg", "roll_deg", "e_pos_mm", "e_tilt_deg", "e_roll_deg", "theta_rot_deg"])
        for r in result.trials:
            tr = r["trace"]
            for k in range(tr.t.size):
                w.writerow([r["trial"], f"{tr.t[k]:.2f}", f"{tr.phi_ref_deg[k]:.3f}", f"{tr.roll_deg[k]:.3f}",
                            f"{tr.e_pos_mm[k]:.4f}", f"{tr.e_tilt_deg[k]:.4f}", f"{tr.e_roll_deg[k]:.4f}",
                            f"{tr.theta_rot_deg[k]:.3f}"])
    s = result.summary()
    doc = {"config": asdict(result.config), "start_error": result.start_error, "ours": s, "paper": PAPER_FIG9,
           "trials": [{k: v for k, v in r.items() if k != "trace"} for r in result.trials]}
    write_json(paths["json"], doc)
    m = lambda k: f"{s[k][0]:.2f} ± {s[k][1]:.2f}"
    paths["md"].write_text(
        "# Fig. 9: independent roll (ours beside the paper's)\n\n"
        f"Roll {result.config.phi_from_deg:+.0f}° → {result.config.phi_to_deg:+.0f}° about the initial pose at "
        f"{result.config.rate_deg_s:g}°/s, {s['n']} trials (mean ± std across trials).\n\n"
        "| Metric (during the motion) | Ours | Paper |\n|---|---|---|\n"
        f"| mean position error [mm] | {m('mean_pos_mm')} | {PAPER_FIG9['mean_pos_mm']} |\n"
        f"| mean non-roll orientation error [°] | {m('mean_tilt_deg')} | {PAPER_FIG9['mean_nonroll_deg']} |\n"
        f"| max position error [mm] | {m('max_pos_mm')} | |\n"
        f"| max non-roll orientation error [°] | {m('max_tilt_deg')} | |\n"
        f"| mean roll tracking error [°] | {m('mean_abs_roll_err_deg')} | |\n"
        f"| roll achieved [°] | {m('roll_achieved_deg')} | {PAPER_FIG9['roll_deg']} |\n"
        f"| PRA plan | {'; '.join(s['pra_plan'])} | |\n", encoding="utf-8")
    plt = pyplot()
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
    fig.tight_layout()
    fig.savefig(paths["fig"], dpi=120)
    plt.close(fig)
    return paths
