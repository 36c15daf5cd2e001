"""Fig. 11 of seed 000 in simulation: three roll-critical tasks (Sec. V-C).

The paper shows them qualitatively on the robot; here each is a scripted goal sequence on the
default plant with the full framework, and what the paper only shows is measured:

* **Door handle** — at the grasp pose (the initial pose ``[0, 450, 300, −90, 0, 0]``, tool axis
  along the handle's axis) roll in place by ``turn_deg`` against the handle's return spring,
  applied to the end effector as a torque −k (ψ − ψ₀) about the tool axis
  (``set_external_wrench``, updated every cycle), hold, then pull back along the tool axis with the
  handle held turned. Reported: the roll reached, the spring torque held, the position deviation.
* **Lightbulb** — 600° of roll at a socket (the initial pose, socket axis = tool axis) in strokes of
  at most the tool-roll range the PRA stroke allows there, planned by :func:`plan_roll` with
  release-and-reset: during a stroke the bulb rolls with the tool against a thread friction torque;
  during a reset it is released (no load) and the tool rolls back. At a bent pose the tool roll is
  not the PRA angle, so the tool-roll interval passed to :func:`plan_roll` as its stroke is the
  interval over which the controller model's IK keeps the PRA ``pra_margin_deg`` inside its end
  stops. Reported: roll per stroke and in total, axis deviation (tilt [°], radial offset [mm]).
* **Water pouring** — with 0.5 kg at the end effector, translate 30 cm (settled start at one end,
  regulation to the other), then roll by ``pour_deg`` while holding the position above the cup.
  Reported: translation accuracy and the position deviation while pouring.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

import numpy as np

from .. import lie
from ..control.planning import RollPlan, plan_roll
from ..control.runner import run_closed_loop
from ..errors import InputError
from .cli_args import ExperimentCommand, build_config, run_options, word_list
from .common import INITIAL_POSE, SoftArmProtocol, controller_arm, parallel_map, settle_at, start_from
from .output import SOFT_ARM_MODELS, Plot, Report, Table
from .roll import RollTrace, pra_path, roll_and_tilt, rolled, track_roll

#: What Sec. V-C states (qualitative demonstrations).
PAPER_TASKS: dict[str, str] = {
    "door": "handle grasped, turned in place and pulled backward",
    "lightbulb": "three preset 200° strokes with release-and-reset, 600° in total; the bulb lit",
    "pouring": "500 mL container translated 30 cm, then rolled to pour while held above the cup",
}
TASKS = ("door", "lightbulb", "pouring")


@dataclass(frozen=True)
class DoorTask:
    """Door handle: turn by ``turn_deg`` [deg] against the return spring, pull back ``pull_mm`` [mm]."""

    turn_deg: float = 45.0
    door_spring_Nm_per_rad: float = 1.5  # assumed: a lever handle's return spring (~1.2 N·m at 45°)
    pull_mm: float = 30.0


@dataclass(frozen=True)
class LightbulbTask:
    """Lightbulb: ``bulb_total_deg`` [deg] of roll at ``socket_pose`` ([mm, deg] user pose; socket axis =
    tool axis) in strokes that keep the PRA ``pra_margin_deg`` inside its stops, against a thread torque
    [N·m]; resets at ``reset_rate_deg_s``."""

    socket_pose: tuple[float, ...] = INITIAL_POSE
    bulb_total_deg: float = 600.0
    pra_margin_deg: float = 20.0
    bulb_rate_deg_s: float = 2.0  # screwing in is slower than the other rolls
    thread_torque_Nm: float = 0.2  # assumed: E27 thread friction while screwing in
    reset_rate_deg_s: float = 3.0
    regrip_reset: bool = True  # a new grasp starts a new motion: the controller's PID memory is cleared

    def __post_init__(self) -> None:
        if self.bulb_total_deg <= 0 or min(self.bulb_rate_deg_s, self.reset_rate_deg_s) <= 0:
            raise InputError("bulb_total_deg and the bulb and reset rates must be positive")


@dataclass(frozen=True)
class PouringTask:
    """Water pouring: carry ``payload_kg`` [kg] ``translate_mm`` [mm] in ``translate_s`` [s], then roll
    by ``pour_deg`` [deg]."""

    payload_kg: float = 0.5
    translate_mm: float = 300.0
    translate_s: float = 20.0
    pour_deg: float = 90.0

    def __post_init__(self) -> None:
        if self.translate_s <= 0 or self.payload_kg < 0:
            raise InputError("translate_s must be positive and payload_kg non-negative")


@dataclass(frozen=True)
class TaskConfig(SoftArmProtocol):
    """Settings of the three tasks: the roll rate [deg/s], goal step [deg] and final hold [s] they
    share, and each task's own."""

    rate_deg_s: float = 3.0
    step_deg: float = 6.0
    hold_s: float = 5.0
    door: DoorTask = field(default_factory=DoorTask)
    lightbulb: LightbulbTask = field(default_factory=LightbulbTask)
    pouring: PouringTask = field(default_factory=PouringTask)

    QUICK: ClassVar[dict[str, Any]] = {"door": DoorTask(turn_deg=30.0), "lightbulb": LightbulbTask(bulb_total_deg=300.0),
                                       "pouring": PouringTask(pour_deg=45.0, translate_s=12.0), "hold_s": 2.0}
    # (the settle keeps the protocol's 40 s: on the default plant the door's grasp pose is 6.5 mm /
    # 2.7° away after 30 s, outside the 5 mm / 2° a start must meet)

    def __post_init__(self) -> None:
        super().__post_init__()
        if min(self.rate_deg_s, self.step_deg) <= 0:
            raise InputError("rate_deg_s and step_deg must be positive")


def _axis_offsets(T_ref: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """(radial offset [mm] of T's origin from T_ref's tool axis, tilt [deg] between the tool axes)."""
    a = T_ref[:3, 2]
    d = T[:3, 3] - T_ref[:3, 3]
    radial = float(np.linalg.norm(d - (d @ a) * a)) * 1e3
    return radial, roll_and_tilt(T_ref, T)[1]


def _trace_rows(name: str, phase: str, tr: RollTrace) -> list[list[Any]]:
    return [[name, phase, f"{tr.t[k]:.2f}", f"{tr.phi_ref_deg[k]:.3f}", f"{tr.roll_deg[k]:.3f}",
             f"{tr.e_pos_mm[k]:.4f}", f"{tr.e_tilt_deg[k]:.4f}", f"{tr.theta_rot_deg[k]:.3f}"] for k in range(tr.t.size)]


# ----------------------------------------------------------------------------- door
def run_door(cfg: TaskConfig) -> dict[str, Any]:
    """Turn the handle in place against its spring, hold, pull back along the tool axis."""
    T_grasp = lie.pose_from_user(INITIAL_POSE)
    init = settle_at(T_grasp, [cfg.seed, 999_999, 0], cfg.settle_s, cfg.plant, cfg.solvers)
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 11, 1], 0.0, "full", cfg.solvers,
                             algorithm=cfg.algorithm, paper_jacobian=cfg.paper_jacobian)
    psi0 = roll_and_tilt(T_grasp, plant.truth().T_world_ee)[0]
    state = {"psi": psi0}

    def spring(p: Any) -> None:
        psi = roll_and_tilt(T_grasp, p.truth().T_world_ee)[0]
        state["psi"] = psi
        p.set_external_wrench([0, 0, 0, 0, 0, -cfg.door.door_spring_Nm_per_rad * np.radians(psi - psi0)])

    spring(plant)
    turn = track_roll(ctrl, plant, T_grasp, 0.0, cfg.door.turn_deg, cfg.rate_deg_s, cfg.step_deg, cfg.hold_s,
                      on_cycle=spring)
    T_pull = rolled(T_grasp, cfg.door.turn_deg)
    T_pull[:3, 3] -= T_pull[:3, 2] * cfg.door.pull_mm * 1e-3
    pull_log: list[tuple[float, float, float]] = []
    tr = run_closed_loop(ctrl, plant, T_pull, 2 * cfg.hold_s + 5.0,
                         on_cycle=lambda k, ep: (spring(plant), pull_log.append((plant.t, ep, state["psi"]))))
    t_turn = cfg.door.turn_deg / cfg.rate_deg_s
    moving = turn.t <= turn.t[0] + t_turn
    return {"task": "door", "traces": {"turn": turn},
            "roll_reached_deg": float(turn.roll_deg[-1] - psi0), "turn_deg": cfg.door.turn_deg,
            "spring_torque_held_Nm": float(cfg.door.door_spring_Nm_per_rad * np.radians(turn.roll_deg[-1] - psi0)),
            "turn_mean_pos_mm": float(np.mean(turn.e_pos_mm[moving])), "turn_max_pos_mm": float(np.max(turn.e_pos_mm)),
            "turn_mean_tilt_deg": float(np.mean(turn.e_tilt_deg[moving])),
            "hold_pos_mm": float(turn.e_pos_mm[-1]), "hold_roll_err_deg": float(turn.e_roll_deg[-1]),
            "pull_final_mm": float(tr.err_pos_mm[-1]), "pull_final_deg": float(tr.err_rot_deg[-1]),
            "pull_roll_deg": float(pull_log[-1][2] - psi0)}


# ----------------------------------------------------------------------------- lightbulb
def tool_roll_stroke(T_socket: np.ndarray, margin_deg: float, limit_deg: float = 175.0,
                     step_deg: float = 5.0) -> tuple[float, float]:
    """The tool-roll interval [deg] about ``T_socket`` over which the model's IK keeps the PRA at
    least ``margin_deg`` inside its end stops (searched outwards in ``step_deg`` steps)."""
    lo_s, hi_s = np.degrees(controller_arm().params.pra.stroke)
    out = []
    for sign in (1.0, -1.0):
        try:
            th = np.degrees(pra_path(T_socket, 0.0, sign * limit_deg, step_deg))
        except InputError:  # the roll leaves the workspace: search the reachable part
            th = None
            for lim in np.arange(limit_deg - step_deg, 0.0, -step_deg):
                try:
                    th = np.degrees(pra_path(T_socket, 0.0, sign * lim, step_deg))
                    break
                except InputError:
                    continue
            if th is None:
                raise
        phis = sign * step_deg * np.arange(th.size)
        ok = (th >= lo_s + margin_deg) & (th <= hi_s - margin_deg)
        n_ok = int(np.argmin(ok)) if not ok.all() else th.size
        out.append(float(phis[max(0, n_ok - 1)]))
    return out[1], out[0]


def plan_bulb(cfg: TaskConfig, T_socket: np.ndarray, roll_now_deg: float = 0.0) -> tuple[RollPlan, tuple[float, float]]:
    """The release-and-reset plan (angles are tool roll about the socket axis, [rad] in the plan)."""
    lo, hi = tool_roll_stroke(T_socket, cfg.lightbulb.pra_margin_deg)
    plan = plan_roll(np.radians(cfg.lightbulb.bulb_total_deg), np.radians(roll_now_deg), (np.radians(lo), np.radians(hi)))
    return plan, (lo, hi)


def run_lightbulb(cfg: TaskConfig) -> dict[str, Any]:
    """Screw the bulb in: strokes (thread torque on) and resets (released) from :func:`plan_bulb`."""
    T_socket = lie.pose_from_user(cfg.lightbulb.socket_pose)
    plan, interval = plan_bulb(cfg, T_socket)
    init = settle_at(T_socket, [cfg.seed, 999_999, 0], cfg.settle_s, cfg.plant, cfg.solvers)
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 11, 2], 0.0, "full", cfg.solvers,
                             algorithm=cfg.algorithm, paper_jacobian=cfg.paper_jacobian)
    offsets: list[tuple[float, float]] = []
    strokes: list[dict[str, Any]] = []
    traces: dict[str, RollTrace] = {}
    bulb = 0.0
    for j, mv in enumerate(plan.moves):
        a, b = np.degrees(mv.theta_from), np.degrees(mv.theta_to)
        if cfg.lightbulb.regrip_reset:  # a new grasp starts a new motion: clear the controller's PID memory
            tr_now = plant.truth()
            ctrl.reset(tr_now.arm_commands_Pa, tr_now.pra_commands_Pa)
        if mv.kind == "stroke":
            torque = -np.sign(b - a) * cfg.lightbulb.thread_torque_Nm
            plant.set_external_wrench([0, 0, 0, 0, 0, torque])
            offsets.clear()
            r0 = roll_and_tilt(T_socket, plant.truth().T_world_ee)[0]
            tr = track_roll(ctrl, plant, T_socket, a, b, cfg.lightbulb.bulb_rate_deg_s, cfg.step_deg, cfg.hold_s,
                            on_cycle=lambda p: offsets.append(_axis_offsets(T_socket, p.truth().T_world_ee)))
            gained = float(tr.roll_deg[-1] - r0)
            bulb += gained
            rad, tilt = np.array(offsets).T
            strokes.append({"from_deg": a, "to_deg": b, "roll_gained_deg": gained, "mean_radial_mm": float(rad.mean()),
                            "max_radial_mm": float(rad.max()), "mean_tilt_deg": float(tilt.mean()),
                            "max_tilt_deg": float(tilt.max())})
        else:
            plant.set_external_wrench(None)
            tr = track_roll(ctrl, plant, T_socket, a, b, cfg.lightbulb.reset_rate_deg_s, cfg.step_deg, cfg.hold_s)
        traces[f"{j}_{mv.kind}"] = tr
    plant.set_external_wrench(None)
    return {"task": "lightbulb", "traces": traces, "plan": plan.describe(), "tool_roll_interval_deg": interval,
            "n_strokes": len(plan.strokes), "strokes": strokes, "bulb_roll_deg": bulb,
            "bulb_roll_target_deg": cfg.lightbulb.bulb_total_deg,
            "mean_radial_mm": float(np.mean([s["mean_radial_mm"] for s in strokes])),
            "max_radial_mm": float(np.max([s["max_radial_mm"] for s in strokes])),
            "mean_tilt_deg": float(np.mean([s["mean_tilt_deg"] for s in strokes])),
            "max_tilt_deg": float(np.max([s["max_tilt_deg"] for s in strokes]))}


# ----------------------------------------------------------------------------- pouring
def pouring_poses(cfg: TaskConfig) -> tuple[np.ndarray, np.ndarray]:
    """Start and cup poses: the initial pose shifted ±``translate_mm``/2 along world x."""
    T0 = lie.pose_from_user(INITIAL_POSE)
    A, B = T0.copy(), T0.copy()
    A[0, 3] += 0.5 * cfg.pouring.translate_mm * 1e-3
    B[0, 3] -= 0.5 * cfg.pouring.translate_mm * 1e-3
    return A, B


def run_pouring(cfg: TaskConfig) -> dict[str, Any]:
    """Carry the payload 30 cm, then roll by ``pour_deg`` holding the position."""
    A, B = pouring_poses(cfg)
    init = settle_at(A, [cfg.seed, 999_997, round(cfg.pouring.payload_kg * 1e3)], cfg.settle_s, cfg.plant, cfg.solvers,
                     cfg.pouring.payload_kg)
    plant, ctrl = start_from(init, cfg.plant, [cfg.seed, 11, 3], cfg.pouring.payload_kg, "full", cfg.solvers,
                             algorithm=cfg.algorithm, paper_jacobian=cfg.paper_jacobian)
    e0 = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, B))[0]
    move = run_closed_loop(ctrl, plant, B, cfg.pouring.translate_s)
    pour = track_roll(ctrl, plant, B, 0.0, cfg.pouring.pour_deg, cfg.rate_deg_s, cfg.step_deg, cfg.hold_s)
    moving = pour.t <= pour.t[0] + cfg.pouring.pour_deg / cfg.rate_deg_s
    return {"task": "pouring", "traces": {"pour": pour}, "move_t": move.t, "move_err_mm": move.err_pos_mm,
            "translation_mm": float(np.linalg.norm(A[:3, 3] - B[:3, 3]) * 1e3), "move_initial_mm": e0,
            "move_overshoot_mm": float(max(0.0, move.err_pos_mm.max() - e0)),
            "move_final_mm": float(move.err_pos_mm[-1]), "move_final_deg": float(move.err_rot_deg[-1]),
            "pour_mean_pos_mm": float(np.mean(pour.e_pos_mm[moving])), "pour_max_pos_mm": float(np.max(pour.e_pos_mm)),
            "pour_mean_tilt_deg": float(np.mean(pour.e_tilt_deg[moving])),
            "pour_roll_reached_deg": float(pour.roll_deg[-1]), "pour_final_pos_mm": float(pour.e_pos_mm[-1])}


_RUNNERS = {"door": run_door, "lightbulb": run_lightbulb, "pouring": run_pouring}


def _run_one(task: tuple[TaskConfig, str]) -> dict[str, Any]:
    cfg, name = task
    return _RUNNERS[name](cfg)


def run_tasks(cfg: TaskConfig, tasks: tuple[str, ...] = TASKS, workers: int | None = None,
              progress: bool = True) -> list[dict[str, Any]]:
    """Run the named tasks (each in its own process when ``workers`` > 1)."""
    for t in tasks:
        if t not in _RUNNERS:
            raise InputError(f"unknown task '{t}'; choose from {', '.join(TASKS)}")
    return parallel_map(_run_one, [(cfg, t) for t in tasks], workers, progress, "Fig. 11 tasks")


def _door_lines(cfg: TaskConfig, d: dict[str, Any]) -> list[str]:
    return ["## Door handle", "", f"Paper: {PAPER_TASKS['door']}.", "",
              (f"- turned {d['roll_reached_deg']:.1f}° of {d['turn_deg']:g}° against a "
              f"{cfg.door.door_spring_Nm_per_rad:g} N·m/rad spring (holding {d['spring_torque_held_Nm']:.2f} N·m)"),
              (f"- position deviation while turning: mean {d['turn_mean_pos_mm']:.2f} mm, max {d['turn_max_pos_mm']:.2f} mm; "
              f"non-roll orientation {d['turn_mean_tilt_deg']:.2f}° mean"),
              f"- after the hold: {d['hold_pos_mm']:.2f} mm, roll error {d['hold_roll_err_deg']:.2f}°",
              (f"- pulled back {cfg.door.pull_mm:g} mm: final error {d['pull_final_mm']:.2f} mm / {d['pull_final_deg']:.2f}°, "
              f"handle still at {d['pull_roll_deg']:.1f}°"), ""]


def _lightbulb_lines(cfg: TaskConfig, b: dict[str, Any]) -> list[str]:
    lines = ["## Lightbulb", "", f"Paper: {PAPER_TASKS['lightbulb']}.", "",
              (f"- tool-roll interval at the socket (PRA ≥ {cfg.lightbulb.pra_margin_deg:g}° inside its stops): "
              f"[{b['tool_roll_interval_deg'][0]:.0f}°, {b['tool_roll_interval_deg'][1]:.0f}°]"),
              f"- plan ({b['n_strokes']} strokes): " + "; ".join(b["plan"]),
              f"- bulb roll {b['bulb_roll_deg']:.1f}° of {b['bulb_roll_target_deg']:g}°",
              (f"- coaxiality during strokes: radial offset mean {b['mean_radial_mm']:.2f} mm (max {b['max_radial_mm']:.2f}), "
              f"axis tilt mean {b['mean_tilt_deg']:.2f}° (max {b['max_tilt_deg']:.2f}°)"), "",
              "| stroke | from → to [°] | roll gained [°] | radial mean / max [mm] | tilt mean / max [°] |",
              "|---|---|---|---|---|"]
    for j, s in enumerate(b["strokes"]):
        lines.append(f"| {j + 1} | {s['from_deg']:.0f} → {s['to_deg']:.0f} | {s['roll_gained_deg']:.1f} | "
                     f"{s['mean_radial_mm']:.2f} / {s['max_radial_mm']:.2f} | {s['mean_tilt_deg']:.2f} / {s['max_tilt_deg']:.2f} |")
    lines.append("")
    return lines


def _pouring_lines(cfg: TaskConfig, p: dict[str, Any]) -> list[str]:
    return ["## Water pouring", "", f"Paper: {PAPER_TASKS['pouring']}.", "",
              (f"- {cfg.pouring.payload_kg:g} kg carried {p['translation_mm']:.0f} mm: overshoot {p['move_overshoot_mm']:.1f} mm, "
              f"error after {cfg.pouring.translate_s:g} s {p['move_final_mm']:.2f} mm / {p['move_final_deg']:.2f}°"),
              (f"- rolled {p['pour_roll_reached_deg']:.1f}° of {cfg.pouring.pour_deg:g}°: position deviation mean "
              f"{p['pour_mean_pos_mm']:.2f} mm, max {p['pour_max_pos_mm']:.2f} mm; non-roll orientation "
              f"{p['pour_mean_tilt_deg']:.2f}° mean; final {p['pour_final_pos_mm']:.2f} mm"), ""]


_SECTIONS = {"door": _door_lines, "lightbulb": _lightbulb_lines, "pouring": _pouring_lines}


def markdown_tasks(cfg: TaskConfig, results: list[dict[str, Any]]) -> str:
    """What each task measured beside what the paper shows, in the order of :data:`TASKS`."""
    by = {r["task"]: r for r in results}
    lines = ["# Fig. 11 tasks in simulation (the paper shows them qualitatively)", ""]
    for name in TASKS:
        if name in by:
            lines += _SECTIONS[name](cfg, by[name])
    return "\n".join(lines)


def plot_tasks(results: list[dict[str, Any]], plt: Any) -> Any:
    """Tool roll and position error of every phase of every task."""
    fig, ax = plt.subplots(2, len(results), figsize=(4.5 * len(results), 6), squeeze=False)
    for c, r in enumerate(results):
        t0 = min(tr.t[0] for tr in r["traces"].values())
        for phase, tr in r["traces"].items():
            ax[0, c].plot(tr.t - t0, tr.roll_deg, lw=1, label=phase)
            ax[0, c].plot(tr.t - t0, tr.phi_ref_deg, "k--", lw=0.6)
            ax[1, c].plot(tr.t - t0, tr.e_pos_mm, lw=1)
        ax[0, c].set_title(r["task"])
        ax[0, c].set_ylabel("tool roll [deg]")
        ax[1, c].set_ylabel("position error [mm]")
        ax[1, c].set_xlabel("time [s]")
        if len(r["traces"]) <= 8:
            ax[0, c].legend(fontsize=6)
        for a in ax[:, c]:
            a.grid(True, alpha=0.3)
    return fig


def tasks_report(cfg: TaskConfig, results: list[dict[str, Any]]) -> Report:
    """traces.csv, tasks.json, tasks.md and fig11_tasks.png."""
    rows = [row for r in results for phase, tr in r["traces"].items() for row in _trace_rows(r["task"], phase, tr)]
    traces = Table(["task", "phase", "t_s", "phi_ref_deg", "roll_deg", "e_pos_mm", "e_tilt_deg", "theta_rot_deg"], rows)
    scalars = [{k: v for k, v in r.items() if k not in ("traces", "move_t", "move_err_mm")} for r in results]
    return Report(tables={"traces.csv": traces},
                  documents={"tasks.json": {"config": asdict(cfg), "ours": scalars, "paper": PAPER_TASKS}},
                  markdown={"tasks.md": markdown_tasks(cfg, results)},
                  figures={"fig11_tasks.png": Plot(lambda plt: plot_tasks(results, plt))}, provenance=SOFT_ARM_MODELS)


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    p.add_argument("--tasks", type=word_list, default=TASKS, help="comma-separated: door, lightbulb, pouring")


def _configure(args: Any) -> TaskConfig:
    unknown = [t for t in args.tasks if t not in TASKS]
    if unknown or not args.tasks:
        raise InputError(f"unknown task(s) {', '.join(unknown) or '(none given)'}; choose from {', '.join(TASKS)}")
    return build_config(TaskConfig, args)


COMMAND = ExperimentCommand(
    "fig11_tasks", __doc__, _configure,
    lambda cfg, a: (cfg, run_tasks(cfg, tuple(a.tasks), **run_options(a))),
    lambda res: tasks_report(*res), "tasks.md", _arguments, algorithm=True)
