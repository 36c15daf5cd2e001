"""Fig. 10 of seed 000: blocked-output roll torque with the end effector locked.

Protocol (Sec. V-B.2): the arm is brought to a bent posture whose tool axis makes the deflection
angle β with the world z-axis; the end effector is then fixed to the ground (plant ``lock_end``)
and the roll torque it exerts on the fixture about the tool axis is read from the constraint's
reaction wrench. From t = 0 the controller follows the discretised references of a 60° roll command
at 6°/s and holds the last one; the torque is read at t = 15 s. By default the references are 6°
goal steps every second, each a new goal; ``step_deg = 0`` (``--step 0``) follows the command as the
time-indexed reference it also reads as, the goal moving every control cycle
(:meth:`~qpsoft.control.controller.SoftArmController.move_goal`, as Fig. 9's roll), so PBKS and the
PID states carry on through one motion.

* (a) β ∈ {0, 45, 90, 135}°: the full framework, and a PRA-only baseline: arm chambers vented
  after locking, PRA differential ramped over the same 10 s to its saturation (0.45 MPa → 7.5 N·m).
* (b) β = 90° on a slightly more distal posture: full framework vs the torsion-free model,
  ``n_trials`` trials each (noise seeds), mean ± std of the torque time series.

Against a locked end the rotor only creeps (it twists the arm), and the controller's PRA slip
release (``pra.slip_release_threshold_deg``, beyond the paper) reads each creep as breaking free
and drops the torque built up against stiction; ``slip_release=False`` runs the same protocol with
it off, to separate that controller feature from the arm's contribution.

Postures: per-segment bending β/4 about the arm's x-axis (tool tilting towards +y) at a common
extension fraction, projected onto the controller model's reachable set (:func:`plan_target`).
Each posture is reached from the Table II settled start with the preset under test (the full
framework for the baseline) and locked once the error has stayed below 2 mm / 1° (the paper's high-accuracy criterion) for 1 s;
β = 0 is the straight arm at its vented rest, locked where it stands.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any, ClassVar

import numpy as np

from .. import lie
from ..control.params import load_control_params
from ..control.planning import plan_target
from ..control.runner import run_cycles
from ..errors import EquilibriumError, InputError
from .cli_args import ExperimentCommand, build_config, float_list, given, positive_int, run_options, word_list
from .common import (
    INITIAL_POSE,
    InitialState,
    SoftArmProtocol,
    controller_arm,
    parallel_map,
    settle_at,
    start_from,
)
from .output import SOFT_ARM_MODELS, Plot, Report, Table, markdown_table
from .roll import track_roll

#: Fig. 10 numbers stated in Sec. V-B.2 (torques [N·m] at t = 15 s).
PAPER_FIG10: dict[str, Any] = {
    "beta_deg": [0, 45, 90, 135],
    "pra_only_at_0_Nm": 7.5,
    "full_min_Nm": 6.0,
    "full_at_45_Nm": 10.5,
    "ratio_full_to_pra_only": [1.01, 1.78, 2.13, 2.53],
    "torsion_free_at_90_Nm": "< ~3, fluctuating",
    "full_at_90_Nm_b": "~10",
}
MODES = ("full", "torsion_free", "pra_only")


def deflection_pose(beta_deg: float, extension: float = 0.3) -> np.ndarray:
    """A reachable pose (4×4 [m]) whose tool axis is ``beta_deg`` [deg] from the world z-axis.

    Built from equal bending β/4 per segment about x at the common ``extension`` fraction of the
    elongation range, then projected on the model's reachable set (nearest pose of bounded IK)."""
    if not 0.0 <= beta_deg <= 180.0 or not 0.0 <= extension <= 1.0:
        raise InputError("beta must lie in [0, 180] deg and extension in [0, 1]")
    arm = controller_arm()
    lim = arm.configuration_limits()
    q = arm.q0.copy()
    for i in range(len(arm.params.length)):
        b = 1 + 5 * i
        for col in (b, b + 4):
            q[col] = lim.lb[col] + extension * (lim.ub[col] - lim.lb[col])
        q[b + 1] = -np.radians(beta_deg) / len(arm.params.length)
    return plan_target(arm, arm.fk(q), q_start=q, restarts=0).T_nearest


def tool_axis_torque(truth: Any, axis: np.ndarray) -> float:
    """Roll torque [N·m] the locked end effector exerts on its fixture about the unit ``axis`` (world)."""
    return float(np.asarray(truth.reaction_wrench)[3:] @ axis)


@dataclass(frozen=True)
class BlockedConfig(SoftArmProtocol):
    """Settings of one Fig. 10 run (defaults: the paper's protocol). ``settle_s`` [s] bounds the
    regulation to a posture before the lock; ``start_settle_s`` [s] settles the common start."""

    betas_deg: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0)
    extension_a: float = 0.3  # posture sweep (a): closer to the base
    extension_b: float = 0.5  # comparison (b): slightly more distal
    roll_deg: float = 60.0
    rate_deg_s: float = 6.0
    step_deg: float = 6.0  # the roll reference's goal steps [deg] (0: the goal moves every cycle)
    slip_release: bool = True  # False: the controller's PRA slip release off (a sensitivity run)
    t_read_s: float = 15.0  # when the torque is read [s after the lock]
    n_trials: int = 5
    start_settle_s: float = 40.0

    QUICK: ClassVar[dict[str, Any]] = {"betas_deg": (0.0, 90.0), "n_trials": 2}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_trials < 1 or not self.rate_deg_s > 0 or self.t_read_s < self.roll_deg / self.rate_deg_s:
            raise InputError(f"n_trials >= 1, rate_deg_s > 0 and a t_read_s that covers the roll command are required, "
                             f"got {self.n_trials}, {self.rate_deg_s}, {self.t_read_s}")


def establish_and_lock(plant: Any, ctrl: Any, T_goal: np.ndarray, settle_s: float, tol_mm: float = 2.0,
                       tol_deg: float = 1.0, hold_s: float = 1.0) -> tuple[float, float]:
    """Regulate to ``T_goal`` (one goal: PBKS synchronises the move once) until the true error stays
    below the tolerances for ``hold_s`` (at most ``settle_s`` [s]), then lock the end. Returns the
    true (mm, deg) error at the lock."""
    period = ctrl.params.period
    inside = 0

    def settled(_: Any) -> bool:
        nonlocal inside
        mm, deg = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))
        inside = inside + 1 if (mm < tol_mm and deg < tol_deg) else 0
        return inside * period >= hold_s

    ctrl.set_goal(T_goal)
    run_cycles(plant, ctrl, round(settle_s / period), period, on_cycle=settled)
    plant.lock_end()
    return lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))


def run_blocked_trial(task: tuple[BlockedConfig, InitialState, float, float, str, int]) -> dict[str, Any]:
    """One blocked-output test: posture β [deg] at ``extension``, ``mode`` in MODES, seed index ``i``."""
    cfg, init, beta, extension, mode, i = task
    preset = "full" if mode == "pra_only" else mode
    params = None if cfg.slip_release else replace(load_control_params(), pra_slip_threshold=0.0)
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 10, round(beta), round(extension * 100), i],
                             0.0, preset, cfg.solvers, params, cfg.algorithm)
    if beta == 0.0:
        # the straight arm: the vented rest, locked where it stands (a vertical tool axis is the
        # singularity of the arm phase, and regulating onto it from a bent start is not reliable)
        plant.reset()
        ctrl.reset()
        T_b = plant.truth().T_world_ee.copy()
        plant.lock_end()
        lock_err = (0.0, 0.0)
    else:
        T_b = deflection_pose(beta, extension)
        lock_err = establish_and_lock(plant, ctrl, T_b, cfg.settle_s)
    axis = plant.truth().T_world_ee[:3, 2].copy()
    t_lock = plant.t
    log: dict[str, list[float]] = {"t": [], "tau": [], "theta": [], "tau_pra": []}

    def record(p: Any) -> None:
        tr = p.truth()
        log["t"].append(tr.t - t_lock)
        log["tau"].append(tool_axis_torque(tr, axis))
        log["theta"].append(float(np.degrees(tr.theta_rot)))
        log["tau_pra"].append(float(tr.pra_torque_Nm))

    n = round(cfg.t_read_s / ctrl.params.period)
    try:
        _blocked_motion(cfg, plant, ctrl, mode, T_b, n, record)
        lost = None
    except EquilibriumError as exc:  # the locked arm gave way (no quasi-static equilibrium): a lost trial
        lost = str(exc)
    t = np.array(log["t"])
    tau = np.array(log["tau"])
    if lost is not None or not t.size:
        nan = float("nan")
        return {"beta_deg": beta, "extension": extension, "mode": mode, "trial": i, "t": t, "tau": tau,
                "theta_deg": np.array(log["theta"]), "tau_pra": np.array(log["tau_pra"]), "tau_at_read": nan,
                "tau_pra_at_read": nan, "tau_late_std": nan, "lock_error": lock_err, "equilibrium_lost": lost}
    k = int(np.argmin(np.abs(t - cfg.t_read_s)))
    late = t >= cfg.t_read_s - 5.0
    return {"beta_deg": beta, "extension": extension, "mode": mode, "trial": i, "t": t, "tau": tau,
            "theta_deg": np.array(log["theta"]), "tau_pra": np.array(log["tau_pra"]),
            "tau_at_read": float(tau[k]), "tau_pra_at_read": float(log["tau_pra"][k]),
            "tau_late_std": float(np.std(tau[late])), "lock_error": lock_err, "equilibrium_lost": None}


def _blocked_motion(cfg: BlockedConfig, plant: Any, ctrl: Any, mode: str, T_b: np.ndarray, n: int,
                    record: Any) -> None:
    """After the lock: the PRA-only open-loop pressure ramp, or the controller's roll command."""
    if mode == "pra_only":
        pra = controller_arm().params.pra
        ramp_s = cfg.roll_deg / cfg.rate_deg_s
        for k in range(n):
            dp = pra.p_max * min(1.0, (k + 1) * ctrl.params.period / ramp_s)
            p_r = min(pra.p_max, pra.bias + dp / 2)
            p_l = max(pra.p_min, pra.bias - dp / 2)
            plant.command(np.zeros(16), np.array([p_r, p_l]))
            plant.advance(ctrl.params.period)
            record(plant)
    else:
        t_roll = cfg.roll_deg / cfg.rate_deg_s
        track_roll(ctrl, plant, T_b, 0.0, cfg.roll_deg, cfg.rate_deg_s, cfg.step_deg,
                   hold_s=max(0.0, cfg.t_read_s - t_roll), on_cycle=record)


@dataclass
class BlockedResult:
    config: BlockedConfig
    trials: list[dict[str, Any]]

    def select(self, mode: str, beta: float, extension: float, lost: bool = False) -> list[dict[str, Any]]:
        """The trials of one condition that ran to the read time (``lost``: those that did not)."""
        return [tr for tr in self.trials if tr["mode"] == mode and tr["beta_deg"] == beta
                and tr["extension"] == extension and (tr.get("equilibrium_lost") is not None) == lost]

    def lost(self) -> list[dict[str, Any]]:
        """Trials in which the locked arm had no quasi-static equilibrium before the read time."""
        return [tr for tr in self.trials if tr.get("equilibrium_lost") is not None]

    def summary(self) -> dict[str, Any]:
        """(a) torque at t_read per β for the full framework and the PRA-only baseline and their
        ratio; (b) mean ± std over trials for full and torsion-free at β = 90°."""
        cfg = self.config
        a = []
        for b in cfg.betas_deg:
            full = self.select("full", b, cfg.extension_a)
            base = self.select("pra_only", b, cfg.extension_a)
            tf, tb = (full[0]["tau_at_read"] if full else float("nan")), (base[0]["tau_at_read"] if base else float("nan"))
            a.append({"beta_deg": b, "full_Nm": tf, "pra_only_Nm": tb, "ratio": tf / tb if tb else float("nan"),
                      "full_lock_error": full[0]["lock_error"] if full else None,
                      "pra_only_pneumatic_Nm": base[0]["tau_pra_at_read"] if base else float("nan")})
        b_out = {}
        for mode in ("full", "torsion_free"):
            trs = self.select(mode, 90.0, cfg.extension_b)
            if trs:
                x = np.array([tr["tau_at_read"] for tr in trs])
                b_out[mode] = {"mean_Nm": float(x.mean()), "std_Nm": float(x.std(ddof=1)) if x.size > 1 else 0.0,
                               "n": int(x.size), "mean_late_fluctuation_Nm": float(np.mean([tr["tau_late_std"] for tr in trs])),
                               "lock_errors": [tr["lock_error"] for tr in trs]}
        return {"a": a, "b": b_out}


def run_fig10(cfg: BlockedConfig, workers: int | None = None, progress: bool = True,
              parts: tuple[str, ...] = ("a", "b")) -> BlockedResult:
    """Settle the common start once, then every (a) and (b) test in the process pool."""
    init = settle_at(lie.pose_from_user(INITIAL_POSE), [cfg.seed, 999_999, 0], cfg.start_settle_s, cfg.plant,
                     cfg.solvers)
    tasks: list[Any] = []
    if "a" in parts:
        tasks += [(cfg, init, b, cfg.extension_a, m, 0) for b in cfg.betas_deg for m in ("full", "pra_only")]
    if "b" in parts:
        tasks += [(cfg, init, 90.0, cfg.extension_b, m, i) for m in ("full", "torsion_free") for i in range(cfg.n_trials)]
    return BlockedResult(cfg, parallel_map(run_blocked_trial, tasks, workers, progress, "Fig. 10 tests"))


def markdown_fig10(result: BlockedResult) -> str:
    """Our Fig. 10 numbers beside the paper's."""
    s, cfg = result.summary(), result.config
    ratios = dict(zip(PAPER_FIG10["beta_deg"], PAPER_FIG10["ratio_full_to_pra_only"]))
    rows_a = []
    for row in s["a"]:
        pr, le = ratios.get(int(row["beta_deg"])), row["full_lock_error"]
        rows_a.append([f"{row['beta_deg']:g}", f"{row['full_Nm']:.2f}", f"{row['pra_only_Nm']:.2f}",
                       f"{row['ratio']:.2f} / {pr if pr is not None else '–'}",
                       "" if le is None else f"{le[0]:.2f}, {le[1]:.2f}"])
    rows_b = [[mode, f"{r['mean_Nm']:.2f} ± {r['std_Nm']:.2f} (n = {r['n']})", f"{r['mean_late_fluctuation_Nm']:.3f}",
               paper] for mode, paper in (("full", PAPER_FIG10["full_at_90_Nm_b"]),
                                          ("torsion_free", PAPER_FIG10["torsion_free_at_90_Nm"]))
              for r in (s["b"].get(mode),) if r]
    lines = ["# Fig. 10: blocked-output roll torque (ours beside the paper's)", "",
             (f"Torque about the tool axis at t = {cfg.t_read_s:g} s after a {cfg.roll_deg:g}° roll command at "
              f"{cfg.rate_deg_s:g}°/s; controller PRA slip release {'on' if cfg.slip_release else 'off'}."), "",
             "## (a) posture sweep", "",
             *markdown_table(["β [°]", "full [N·m]", "PRA-only [N·m]", "ratio (ours / paper)", "lock error [mm, °]"], rows_a),
             "", (f"Paper: PRA-only {PAPER_FIG10['pra_only_at_0_Nm']} N·m at β = 0 decreasing with β; full > "
                  f"{PAPER_FIG10['full_min_Nm']} N·m at every β, {PAPER_FIG10['full_at_45_Nm']} N·m at 45°."), "",
             "## (b) β = 90°, full vs torsion-free", "",
             *markdown_table(["preset", "torque mean ± std [N·m]", "fluctuation (std over the last 5 s) [N·m]", "paper"],
                             rows_b)]
    lost = result.lost()
    if lost:
        lines += ["", f"{len(lost)} trial(s) lost before the read time and left out above: the locked arm had no "
                  "quasi-static equilibrium (it gives way under the twist; the plant cannot follow a snap-through): "
                  + "; ".join(f"{tr['mode']} β = {tr['beta_deg']:g}° extension {tr['extension']:g} trial "
                              f"{tr['trial']} at t = {tr['t'][-1] if tr['t'].size else 0.0:.1f} s" for tr in lost) + "."]
    return "\n".join(lines) + "\n"


def plot_fig10(result: BlockedResult, plt: Any) -> Any:
    """(a) torque against time per posture, (b) mean ± std of full and torsion-free at β = 90°."""
    cfg = result.config
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for j, b in enumerate(cfg.betas_deg):
        for mode, ls in (("full", "-"), ("pra_only", ":")):
            for tr in result.select(mode, b, cfg.extension_a):
                ax[0].plot(tr["t"], tr["tau"], ls=ls, color=f"C{j}", label=f"{mode}, β = {b:g}°")
    ax[0].axvline(cfg.t_read_s, color="k", lw=0.6)
    ax[0].set_title("(a) posture sweep")
    for mode in ("full", "torsion_free"):
        trs = result.select(mode, 90.0, cfg.extension_b)
        if not trs:
            continue
        Y = np.array([tr["tau"] for tr in trs])
        mu, sd = Y.mean(axis=0), Y.std(axis=0, ddof=1) if len(trs) > 1 else np.zeros(Y.shape[1])
        line, = ax[1].plot(trs[0]["t"], mu, label=f"{mode} (n = {len(trs)})")
        ax[1].fill_between(trs[0]["t"], mu - sd, mu + sd, color=line.get_color(), alpha=0.25, lw=0)
    ax[1].set_title("(b) β = 90°, mean ± std")
    for a in ax:
        a.set_xlabel("time since lock [s]")
        a.set_ylabel("roll torque about tool axis [N·m]")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    return fig


def fig10_report(result: BlockedResult) -> Report:
    """torque.csv (every time series), fig10.json, fig10.md and fig10.png."""
    rows = [[tr["mode"], tr["beta_deg"], tr["extension"], tr["trial"], f"{tr['t'][k]:.2f}", f"{tr['tau'][k]:.4f}",
             f"{tr['tau_pra'][k]:.4f}", f"{tr['theta_deg'][k]:.3f}"] for tr in result.trials for k in range(tr["t"].size)]
    series = ("t", "tau", "theta_deg", "tau_pra")
    doc = {"config": asdict(result.config), "ours": result.summary(), "paper": PAPER_FIG10,
           "trials": [{k: v for k, v in tr.items() if k not in series} for tr in result.trials]}
    torque = Table(["mode", "beta_deg", "extension", "trial", "t_s", "tau_axis_Nm", "tau_pra_Nm", "theta_rot_deg"], rows)
    return Report(tables={"torque.csv": torque}, documents={"fig10.json": doc},
                  markdown={"fig10.md": markdown_fig10(result)},
                  figures={"fig10.png": Plot(lambda plt: plot_fig10(result, plt))}, provenance=SOFT_ARM_MODELS)


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    p.add_argument("--betas", type=float_list, default=None, help="deflection angles [deg] of panel (a) (default 0,45,90,135)")
    p.add_argument("--trials", type=positive_int, default=None, help="trials per preset in panel (b) (default 5)")
    p.add_argument("--parts", type=word_list, default=("a", "b"), help="panels to run: a, b or a,b")
    p.add_argument("--step", type=float, default=None,
                   help="roll goal step [deg] (default 6: a new goal every second; 0: the goal moves every cycle)")
    p.add_argument("--no-slip-release", action="store_true",
                   help="sensitivity run with the controller's PRA slip release off")


def _configure(args: Any) -> BlockedConfig:
    if not set(args.parts) <= {"a", "b"} or not args.parts:
        raise InputError(f"--parts takes a, b or a,b, got {','.join(args.parts)}")
    return build_config(BlockedConfig, args, slip_release=not args.no_slip_release,
                        **given(args, betas_deg="betas", n_trials="trials", step_deg="step"))


COMMAND = ExperimentCommand(
    "fig10_blocked_torque", __doc__, _configure,
    lambda cfg, a: run_fig10(cfg, parts=tuple(a.parts), **run_options(a)),
    fig10_report, "fig10.md", _arguments, algorithm=True)
