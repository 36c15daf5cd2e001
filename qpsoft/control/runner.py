"""Closed-loop runner: a controller against any plant of :mod:`qpsoft.interface`, for both systems.

Each control period (:func:`run_cycles`): read the latest measurement, run one controller cycle,
send the command, let the plant advance in ``substeps`` equal steps (under an optional external
force), then call the per-cycle hook, which may stop the run. The cycles are returned as a log.

:func:`run_closed_loop` is the System S regulation built on it, logging per cycle the time,
measured and true pose errors to the goal, commands, solver status and the step's flags (clipping,
fallback, infeasibility, lost or rejected measurement) and the cycles that overran the control
period into a :class:`Trace`. :class:`TrackingController`
turns a controller that follows a reference (System A) into the one-argument form the runner runs.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import lie
from ..errors import InputError
from ..interface import Controller, Plant
from .controller import SoftArmController
from .iterative import residual_norms

MIN_PERIOD_S = 1e-4  # [s] 10 kHz: faster than any loop of either system; below it a run never ends
MAX_CYCLES = 10_000_000  # ~11.6 days at 10 Hz, ~14 h at 200 Hz: beyond any experiment or soak


def _seconds(x: Any, name: str) -> float:
    """``x`` as a finite float [s]; InputError naming ``name`` for anything else (strings, booleans)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)) \
            or not np.isfinite(x):
        raise InputError(f"{name} must be a finite number of seconds, got {x!r}")
    return float(x)


def check_period(period_s: Any, name: str = "period_s") -> float:
    """``period_s`` [s] as a float, finite and at least :data:`MIN_PERIOD_S`; InputError naming ``name``."""
    p = _seconds(period_s, name)
    if p < MIN_PERIOD_S:
        raise InputError(f"{name} must be >= {MIN_PERIOD_S} s, got {period_s!r}")
    return p


def check_cycles(n_cycles: Any, name: str = "n_cycles") -> int:
    """``n_cycles`` as an int in [0, :data:`MAX_CYCLES`]; InputError naming ``name``."""
    if isinstance(n_cycles, (bool, np.bool_)) or not isinstance(n_cycles, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {n_cycles!r}")
    if not 0 <= n_cycles <= MAX_CYCLES:
        raise InputError(f"{name} must be in [0, {MAX_CYCLES}], got {n_cycles}")
    return int(n_cycles)


@dataclass(frozen=True)
class Cycle:
    """One control cycle as the runner saw it.

    Attributes:
        k: cycle index; t: [s] its start, k · period (the plant's own clock may drift from it).
        measurement: what the controller read; command: what it sent.
        compute_s: [s] wall time of the controller's ``step``.
    """

    k: int
    t: float
    measurement: Any
    command: Any
    compute_s: float


def run_cycles(plant: Plant[Any, Any], controller: Controller[Any, Any], n_cycles: int, period_s: float,
               substeps: int = 1, disturbance: Callable[[float], Any] | None = None,
               on_command: Callable[[Cycle], None] | None = None,
               on_cycle: Callable[[Cycle], bool | None] | None = None) -> list[Cycle]:
    """Run ``n_cycles`` control periods of ``period_s`` [s] and return their log.

    Args:
        plant: takes ``command(cmd)``, ``advance(duration_s)`` and ``measure()``.
        controller: ``step(measurement) → command``.
        substeps: the plant advances in this many equal steps per period.
        disturbance: external force [N] at the cycle start time, handed to every substep as
            ``plant.advance(h, f_ext=...)`` (held over the period); ``None`` for none.
        on_command: called after the command is sent, before the plant advances (the state the
            command was computed from).
        on_cycle: called after the plant advanced; a true return stops the run after this cycle.

    Raises:
        InputError: ``n_cycles`` not an integer in [0, :data:`MAX_CYCLES`], ``period_s`` not finite
            or below :data:`MIN_PERIOD_S`, ``substeps`` not an integer >= 1.
    """
    n_cycles, period_s = check_cycles(n_cycles), check_period(period_s)
    if isinstance(substeps, (bool, np.bool_)) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise InputError(f"substeps must be an integer >= 1, got {substeps!r}")
    h = period_s / substeps
    log: list[Cycle] = []
    for k in range(n_cycles):
        t = k * period_s
        m = plant.measure()
        tic = time.perf_counter()
        cmd = controller.step(m)
        cycle = Cycle(k, t, m, cmd, time.perf_counter() - tic)
        plant.command(cmd)
        log.append(cycle)
        if on_command is not None:
            on_command(cycle)
        if disturbance is None:
            for _ in range(substeps):
                plant.advance(h)
        else:
            f_ext = disturbance(t)
            for _ in range(substeps):
                plant.advance(h, f_ext=f_ext)  # type: ignore[call-arg]
        if on_cycle is not None and on_cycle(cycle):
            break
    return log


class TrackingController:
    """A controller ``step(measurement, reference) → (command, status)`` on a reference trajectory,
    as a :class:`~qpsoft.interface.Controller`: cycle k follows ``reference(k · period_s)``.

    Attributes:
        reference: the reference of the last cycle; status: the status the last cycle returned.
    """

    def __init__(self, controller: Any, reference: Callable[[float], Any], period_s: float) -> None:
        self.controller, self._reference, self.period_s = controller, reference, float(period_s)
        self.k = 0
        self.reference: Any = None
        self.status: Any = None

    def step(self, measurement: Any) -> Any:
        """One cycle of the wrapped controller on this cycle's reference; returns the command."""
        self.reference = self._reference(self.k * self.period_s)
        self.k += 1
        cmd, self.status = self.controller.step(measurement, self.reference)
        return cmd

    def __repr__(self) -> str:
        return f"TrackingController({self.controller!r}, cycle {self.k}, period {self.period_s} s)"


# ----------------------------------------------------------------------------- System S regulation
@dataclass
class Trace:
    """Per-cycle log of one closed-loop run (arrays have one row per control cycle)."""

    t: np.ndarray  # [s] plant time at the cycle
    err_pos_mm: np.ndarray  # true position error to the goal
    err_rot_deg: np.ndarray  # true orientation error to the goal
    meas_err_pos_mm: np.ndarray  # measured (what the controller saw); NaN on lost frames
    meas_err_rot_deg: np.ndarray
    theta_rot: np.ndarray  # [rad] true PRA angle
    theta_d: np.ndarray  # [rad] PRA reference
    arm_pressures: np.ndarray  # (N, 16) [Pa] commands
    pra_pressures: np.ndarray  # (N, 2) [Pa]
    flags: list[str] = field(default_factory=list)
    ik_status: list[str] = field(default_factory=list)
    cycle_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    deadline_overrun: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # step > period
    est_residual: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) estimation [mm, deg]
    ik_residual: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) global IK [mm, deg]

    @property
    def overruns(self) -> int:
        """Cycles whose step took longer than the control period."""
        return int(np.count_nonzero(self.deadline_overrun))

    def to_csv(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s", "err_pos_mm", "err_rot_deg", "meas_err_pos_mm", "meas_err_rot_deg",
                        "theta_rot_deg", "theta_d_deg", "cycle_time_ms", "deadline_overrun", "ik_status", "flags",
                        "est_residual_mm", "est_residual_deg", "ik_residual_mm", "ik_residual_deg"]
                       + [f"p_arm{i}_bar" for i in range(16)] + ["p_r_MPa", "p_l_MPa"])
            for k in range(self.t.size):
                w.writerow([f"{self.t[k]:.3f}", f"{self.err_pos_mm[k]:.5f}", f"{self.err_rot_deg[k]:.5f}",
                            f"{self.meas_err_pos_mm[k]:.5f}", f"{self.meas_err_rot_deg[k]:.5f}",
                            f"{np.degrees(self.theta_rot[k]):.4f}", f"{np.degrees(self.theta_d[k]):.4f}",
                            f"{self.cycle_time_s[k] * 1e3:.4f}", int(self.deadline_overrun[k]), self.ik_status[k],
                            self.flags[k]]
                           + [f"{x:.6f}" for x in (*self.est_residual[k], *self.ik_residual[k])]
                           + [f"{p / 1e5:.5f}" for p in self.arm_pressures[k]]
                           + [f"{p / 1e6:.5f}" for p in self.pra_pressures[k]])


def run_closed_loop(controller: SoftArmController, plant: Any, T_goal: np.ndarray, duration_s: float,
                    period_s: float | None = None,
                    on_cycle: Callable[[int, float], None] | None = None) -> Trace:
    """Regulate ``plant`` to ``T_goal`` (4×4, world [m]) for ``duration_s`` [s].

    The controller keeps its integrator and command state from earlier calls (so a return phase can
    follow a regulation phase); call ``controller.reset(...)`` before a fresh trial. ``on_cycle(k,
    err_pos_mm)`` is called after each cycle with the true position error.

    Raises:
        InputError: ``duration_s`` not finite and positive, ``period_s`` not finite or below
            :data:`MIN_PERIOD_S`, or more than :data:`MAX_CYCLES` cycles.
    """
    period = check_period(controller.params.period if period_s is None else period_s)
    if not _seconds(duration_s, "duration_s") > 0:
        raise InputError(f"duration_s must be > 0 s, got {duration_s!r}")
    n_cycles = round(duration_s / period)
    if n_cycles > MAX_CYCLES:
        raise InputError(f"duration_s {duration_s} s at period {period} s is {n_cycles} cycles, over {MAX_CYCLES}")
    controller.set_goal(T_goal)
    cols: dict[str, list[Any]] = {k: [] for k in ("t", "ep", "er", "mp", "mr", "th", "thd", "pa", "pp", "fl", "ik", "ct",
                                                  "ov", "res", "ikr")}

    def record(c: Cycle) -> None:
        m, cmd = c.measurement, c.command
        tr = plant.truth()
        # lie.error_norms's values without its per-call checks (a float 6-vector from pose_error)
        ep, er = residual_norms(lie.pose_error_unchecked(tr.T_world_ee, T_goal))
        if cmd.status.measurement_lost or cmd.status.measurement_rejected:
            mp = mr = float("nan")
        else:
            mp, mr = residual_norms(lie.pose_error_unchecked(np.asarray(m.T_world_ee), T_goal))
        for key, val in (("t", tr.t), ("ep", ep), ("er", er), ("mp", mp), ("mr", mr), ("th", tr.theta_rot),
                         ("thd", controller.last.get("theta_d", np.nan)), ("pa", cmd.arm_pressures),
                         ("pp", cmd.pra_pressures), ("fl", cmd.status.flags()), ("ik", cmd.status.ik_status),
                         ("ct", c.compute_s), ("ov", cmd.status.deadline_overrun),
                         ("res", (cmd.status.estimation_residual_mm, cmd.status.estimation_residual_deg)),
                         ("ikr", (cmd.status.ik_residual_mm, cmd.status.ik_residual_deg))):
            cols[key].append(val)
        if on_cycle is not None:
            on_cycle(c.k, ep)

    run_cycles(plant, controller, int(n_cycles), period, on_cycle=record)
    return Trace(np.array(cols["t"]), np.array(cols["ep"]), np.array(cols["er"]), np.array(cols["mp"]),
                 np.array(cols["mr"]), np.array(cols["th"]), np.array(cols["thd"]), np.array(cols["pa"]),
                 np.array(cols["pp"]), cols["fl"], cols["ik"], np.array(cols["ct"]),
                 np.array(cols["ov"], dtype=bool), np.array(cols["res"]).reshape(-1, 2),
                 np.array(cols["ikr"]).reshape(-1, 2))
