"""Closed-loop runner: a controller against any plant that implements the plant interface.

Each control period: read the latest measurement, run one controller cycle, send the commands,
let the plant advance. Logged per cycle: time, measured and true pose errors to the goal, commands,
solver status and the step's flags (clipping, fallback, infeasibility, lost measurement).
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
from .controller import SoftArmController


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

    def to_csv(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s", "err_pos_mm", "err_rot_deg", "meas_err_pos_mm", "meas_err_rot_deg",
                        "theta_rot_deg", "theta_d_deg", "cycle_time_ms", "ik_status", "flags"]
                       + [f"p_arm{i}_bar" for i in range(16)] + ["p_r_MPa", "p_l_MPa"])
            for k in range(self.t.size):
                w.writerow([f"{self.t[k]:.3f}", f"{self.err_pos_mm[k]:.5f}", f"{self.err_rot_deg[k]:.5f}",
                            f"{self.meas_err_pos_mm[k]:.5f}", f"{self.meas_err_rot_deg[k]:.5f}",
                            f"{np.degrees(self.theta_rot[k]):.4f}", f"{np.degrees(self.theta_d[k]):.4f}",
                            f"{self.cycle_time_s[k] * 1e3:.4f}", self.ik_status[k], self.flags[k]]
                           + [f"{p / 1e5:.5f}" for p in self.arm_pressures[k]]
                           + [f"{p / 1e6:.5f}" for p in self.pra_pressures[k]])


def run_closed_loop(controller: SoftArmController, plant: Any, T_goal: np.ndarray, duration_s: float,
                    period_s: float | None = None,
                    on_cycle: Callable[[int, float], None] | None = None) -> Trace:
    """Regulate ``plant`` to ``T_goal`` (4×4, world [m]) for ``duration_s`` [s].

    The controller keeps its integrator and command state from earlier calls (so a return phase can
    follow a regulation phase); call ``controller.reset(...)`` before a fresh trial.
    """
    period = controller.params.period if period_s is None else float(period_s)
    if not (np.isfinite(duration_s) and duration_s > 0 and period > 0):
        raise InputError("duration and period must be positive")
    controller.set_goal(T_goal)
    n = int(round(duration_s / period))
    cols: dict[str, list[Any]] = {k: [] for k in ("t", "ep", "er", "mp", "mr", "th", "thd", "pa", "pp", "fl", "ik", "ct")}
    for k in range(n):
        m = plant.measure()
        tic = time.perf_counter()
        cmd = controller.step(m)
        dt = time.perf_counter() - tic
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(period)
        tr = plant.truth()
        ep, er = lie.error_norms(lie.pose_error_unchecked(tr.T_world_ee, T_goal))
        if cmd.status.measurement_lost:
            mp = mr = float("nan")
        else:
            mp, mr = lie.error_norms(lie.pose_error_unchecked(np.asarray(m.T_world_ee), T_goal))
        for key, val in (("t", tr.t), ("ep", ep), ("er", er), ("mp", mp), ("mr", mr), ("th", tr.theta_rot),
                         ("thd", controller.last.get("theta_d", np.nan)), ("pa", cmd.arm_pressures),
                         ("pp", cmd.pra_pressures), ("fl", cmd.status.flags()), ("ik", cmd.status.ik_status),
                         ("ct", dt)):
            cols[key].append(val)
        if on_cycle is not None:
            on_cycle(k, ep)
    return Trace(np.array(cols["t"]), np.array(cols["ep"]), np.array(cols["er"]), np.array(cols["mp"]),
                 np.array(cols["mr"]), np.array(cols["th"]), np.array(cols["thd"]), np.array(cols["pa"]),
                 np.array(cols["pp"]), cols["fl"], cols["ik"], np.array(cols["ct"]))
