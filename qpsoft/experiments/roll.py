"""Rolls about the tool axis with the other five DoFs regulated (seed 000, Sec. V-B), shared by
Fig. 9 (:mod:`.fig9_roll`), Fig. 10 (:mod:`.fig10_blocked_torque`) and the Fig. 11 tasks.

The roll reference is time-indexed (:func:`track_roll`): either continuous, the goal
``T_base · Rz(φ(t))`` moving on every control cycle (``step_deg = 0``; the controller's
:meth:`~qpsoft.control.controller.SoftArmController.move_goal`, so PBKS and the PID states carry on;
the hold after it is a fixed goal), or discretised, intermediate goals that advance by ``step_deg``
every ``step_deg / rate`` seconds, each a new goal. Small steps matter: ``pose_error``'s Log takes the short way round, so a goal more
than 180° away would be approached in the wrong direction.

:func:`check_roll_fits` solves the model's bounded IK for every intermediate goal and asks
:func:`plan_roll` whether the PRA travel fits one stroke; a roll that needs release-and-reset is
refused there (the lightbulb task of :mod:`.fig11_tasks` runs such plans).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import lie
from ..control.controller import SoftArmController
from ..control.planning import RollPlan, plan_roll, plan_target
from ..control.runner import run_closed_loop, run_cycles
from ..errors import InputError
from .common import controller_arm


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
    at ``rate_deg_s`` [deg/s] in goal steps of at most ``step_deg`` (0: a goal that moves on every
    cycle), then hold the last goal ``hold_s`` [s].

    Args:
        ctrl: the controller (its state carries over from earlier calls).
        on_cycle: called with the plant after every control cycle (e.g. to update an external load).
        roll_offset_deg: the unwrapped roll the plant has now (default: the reference ``phi_from_deg``
            plus the measured twist difference, so the log is continuous across calls).

    Returns:
        The per-cycle :class:`RollTrace` (goal i+1 is set once goal i's time is over).
    """
    if not (np.isfinite(rate_deg_s) and rate_deg_s > 0 and np.isfinite(step_deg) and step_deg >= 0):
        raise InputError("rate must be positive and step non-negative (0: continuous)")
    if not (abs(step_deg) < 90.0):
        raise InputError("roll goal steps must be below 90 deg (pose_error takes the short way)")
    period = ctrl.params.period
    span = phi_to_deg - phi_from_deg
    continuous = step_deg == 0.0
    step_deg = step_deg if not continuous else max(abs(span), 1.0)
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

    if continuous:
        _run_moving_goal(ctrl, plant, T_base, phi_from_deg, span, rate_deg_s, round(hold_s / period), log, flags)
        return RollTrace(np.array(cols["t"]), np.array(cols["ref"]), np.array(cols["roll"]), np.array(cols["ep"]),
                         np.array(cols["et"]), np.array(cols["th"]), flags)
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


def _run_moving_goal(ctrl: SoftArmController, plant: Any, T_base: np.ndarray, phi_from_deg: float, span: float,
                     rate_deg_s: float, n_hold: int, log: Callable[[float, np.ndarray], Callable[[int, float], None]],
                     flags: list[str]) -> None:
    """The continuous reference: cycle k's goal is ``T_base · Rz(φ_from + rate · (k + 1) · T)`` (capped
    at the end of the span), then ``n_hold`` cycles at the last goal, set once more as a fixed goal
    (:meth:`~qpsoft.control.controller.SoftArmController.set_goal`): a reference that has stopped is
    regulated as a fixed goal (PRA hand-off back, the moving-goal aids off), not tracked as a moving one,
    where a rotor that slid past the stopping goal hunts in stick-slip; ``log(φ, T_goal)`` per cycle."""
    period = ctrl.params.period
    n_move = max(1, round(abs(span) / rate_deg_s / period))

    class MovingGoal:
        """The controller on the time-indexed goal (one :meth:`move_goal` per cycle)."""

        def __init__(self) -> None:
            self.k, self.phi, self.T_goal = 0, phi_from_deg, T_base

        def step(self, m: Any) -> Any:
            self.phi = phi_from_deg + span * min(self.k + 1, n_move) / n_move
            self.T_goal = rolled(T_base, self.phi)
            if self.k == 0 or self.k == n_move:
                ctrl.set_goal(self.T_goal)  # the start, and the hold: a fixed goal, regulated as one
            elif self.k < n_move:
                ctrl.move_goal(self.T_goal)
            self.k += 1
            return ctrl.step(m)

    moving = MovingGoal()

    def after(c: Any) -> None:  # after the plant advanced, as run_closed_loop logs
        flags.append(c.command.status.flags())
        tr = plant.truth()
        ep = 1e3 * float(np.linalg.norm(tr.T_world_ee[:3, 3] - moving.T_goal[:3, 3]))
        log(moving.phi, moving.T_goal)(c.k, ep)

    run_cycles(plant, moving, n_move + n_hold, period, on_cycle=after)


def pra_path(T_base: np.ndarray, phi_from_deg: float, phi_to_deg: float, step_deg: float = 5.0) -> np.ndarray:
    """PRA angles [rad] the controller model's bounded IK needs along the roll (chained warm starts).

    Raises:
        InputError: an intermediate goal is unreachable (the roll leaves the workspace at this pose).
    """
    arm = controller_arm()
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
    stroke = controller_arm().params.pra.stroke
    # the PRA does not travel monotonically in general: its largest excursion from the start decides
    travel = float(th[np.argmax(np.abs(th - th[0]))] - th[0])
    plan = plan_roll(travel, float(np.clip(th[0], *stroke)), stroke, margin=0.0)
    if len(plan.strokes) > 1:
        raise InputError(f"the roll needs {len(plan.strokes)} PRA strokes (release-and-reset): {plan.describe()}")
    return plan
