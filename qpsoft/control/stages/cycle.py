"""What one control cycle carries from stage to stage, and what it reports.

:class:`Cycle` holds the measured state of cycle k (filled by the state estimator) and the goal;
:class:`StepStatus` is the cycle's report (every clip, fallback and lost measurement);
:class:`Command` is what the controller returns to the plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...interface import PressureCommand


@dataclass
class StepStatus:
    """What happened in one control cycle."""

    t: float
    measurement_lost: bool = False  # a dropout: the frame was invalid or NaN
    measurement_rejected: str = ""  # why the gate rejected the frame ("" when it did not)
    safe_state: bool = False  # the gate is in its safe state (pressures held until it recovers)
    estimation_iters: int = 0
    estimation_converged: bool = True
    estimation_residual_mm: float = 0.0  # final estimation residual ‖ξ_pos‖ [mm]
    estimation_residual_deg: float = 0.0  # and ‖ξ_rot‖ [deg]
    ik_status: str = ""
    ik_iters: int = 0
    ik_converged: bool = True
    ik_residual_mm: float = 0.0  # final global IK residual [mm] (toward the nearest pose if unreachable)
    ik_residual_deg: float = 0.0  # [deg]
    goal_unreachable: bool = False  # goal planning found no reachable configuration: nearest pose used
    ik_binding: list[str] = field(default_factory=list)
    pbks_status: str = ""
    k_arm: float = 1.0
    k_rot: float = 1.0
    arm_clipped: bool = False
    arm_scale: float = 1.0
    pra_clipped: bool = False
    theta_d_clipped: bool = False
    task_step_limited: bool = False
    fallbacks: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)  # [s] per stage
    cycle_time_s: float = 0.0  # [s] wall time of the whole step
    deadline_overrun: bool = False  # the step took longer than the control period

    @property
    def nominal(self) -> bool:
        """True when nothing was lost, rejected, clipped, limited or fell back."""
        return not (self.measurement_lost or self.measurement_rejected or self.safe_state or self.arm_clipped
                    or self.pra_clipped or self.theta_d_clipped or self.goal_unreachable or self.fallbacks
                    or not self.ik_converged or not self.estimation_converged)

    def flags(self) -> str:
        """The cycle's flags, ``;``-separated (empty when nominal).

        A deadline overrun is not among them: it depends on the machine, the flags only on the data
        (see :attr:`deadline_overrun`)."""
        out = []
        for name in ("measurement_lost", "arm_clipped", "pra_clipped", "theta_d_clipped", "task_step_limited",
                     "goal_unreachable"):
            if getattr(self, name):
                out.append(name)
        if self.measurement_rejected:
            out.append(f"measurement_rejected:{self.measurement_rejected}")
        if self.safe_state:
            out.append("safe_state")
        if not self.estimation_converged:
            out.append("estimation_not_converged")
        if not self.ik_converged:
            out.append(f"ik_{self.ik_status}")
        out.extend(self.fallbacks)
        return ";".join(out)


@dataclass(frozen=True)
class Command(PressureCommand):
    """Pressure commands of one cycle (arm (16,), PRA [p_r, p_l] [Pa]) and the cycle's status."""

    status: StepStatus


@dataclass
class Cycle:
    """The measured state of one cycle, as the estimator leaves it for the later stages."""

    status: StepStatus
    T_goal: np.ndarray  # (4, 4) world goal pose [m]
    goal_fresh: bool  # first cycle toward this goal
    T_n: np.ndarray  # (4, 4) measured world end-effector pose [m]
    theta_n: float  # measured PRA angle θ_n^rot [rad]
    T_n_arm: np.ndarray  # (4, 4) measured pose in the arm frame S0 after the PRA rotation (Fig. 4b)
    q_est: np.ndarray  # (20,) estimated arm coordinates q_n^arm
    q_n: np.ndarray  # (21,) [θ_n^rot, q_n^arm]


@dataclass
class ArmReference:
    """What the arm task step regulates: e_k of Eq. (11) and which Jacobian columns carry it.

    ``through_rotor``: the step goes through J_c including the θ_rot column (incremental control),
    and the synchronizer turns the θ_rot share of the step into θ_d."""

    e: np.ndarray  # (6,) task-space error [m, rad]
    through_rotor: bool = False
