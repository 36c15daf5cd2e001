"""What one System A control step reports: every clip, projection, hold, rejection and substitution,
the safe state, and the step's wall time against the control period."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class AerialStepStatus:
    """What one control step did, and everything it had to clip, project or substitute.

    Attributes:
        t: measurement time [s] (NaN when the frame has no usable stamp).
        measurement_ok: the measurement passed the gate (:mod:`.gate`); if not, ``held`` is True and
            the last command (or, in the safe state, the hover command) was sent again.
        measurement_rejected: why the gate rejected the frame ("" when it did not; ``recovering``
            for a consistent frame held while the safe state lasts).
        safe_state: the gate is in its safe state: the hover command at the last accepted attitude
            with the arm at its nominal point is sent until the gate re-acquires the estimate.
        recovered: this frame ended the safe state (estimator and servo references re-initialised).
        arm_mode: ``fixed``, ``position`` or ``velocity``.
        arm_reachable: the EE target lay inside the workspace; if not, the arm was sent to the
            nearest point on the way to it and ``arm_projection_m`` says how far that was from the target.
        servo_clipped: a velocity-mode reference was clipped to the servo range.
        compensation: the mode actually used for δ (``reference`` falls back to ``measured`` when the
            planned EE motion is unreachable; ``fallback`` then says why).
        allocation: :class:`~qpsoft.robots.omav.Allocation` status (``exact`` or ``saturated``).
        allocation_residual: ‖wrench realised − wrench requested‖ [N, N m].
        qdd_star: (6,) virtual acceleration of Eq. (11) (world linear, body angular).
        pid: (6,) its feedback part (K_D ė + K_P e + K_I ∫e).
        delta: (6,) coupling wrench fed forward [N, N m] (F_B, about its origin).
        u_B: (6,) requested base wrench of Eq. (10) [N, N m] in F_B.
        q_ref: (3,) servo position reference sent [rad]; qd_ref: velocity command [rad/s] (velocity mode).
        messages: human-readable notes of every substitution this step.
        cycle_time_s: wall time of the whole step [s]; deadline_overrun: it exceeded the control
            period (machine-dependent, so not among :meth:`flags`).
    """

    t: float
    measurement_ok: bool = True
    held: bool = False
    measurement_rejected: str = ""
    safe_state: bool = False
    recovered: bool = False
    arm_mode: str = "position"
    arm_reachable: bool = True
    arm_projection_m: float = 0.0
    servo_clipped: bool = False
    compensation: str = "none"
    fallback: str | None = None
    allocation: str = "exact"
    allocation_residual: float = 0.0
    qdd_star: np.ndarray = field(default_factory=lambda: np.zeros(6))
    pid: np.ndarray = field(default_factory=lambda: np.zeros(6))
    delta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    u_B: np.ndarray = field(default_factory=lambda: np.zeros(6))
    q_ref: np.ndarray = field(default_factory=lambda: np.zeros(3))
    qd_ref: np.ndarray | None = None
    messages: list[str] = field(default_factory=list)
    cycle_time_s: float = 0.0
    deadline_overrun: bool = False

    @property
    def saturated(self) -> bool:
        """The rotors could not realise the requested wrench."""
        return self.allocation != "exact"

    @property
    def ok(self) -> bool:
        """Nothing was clipped, projected, held or substituted."""
        return (self.measurement_ok and self.arm_reachable and not self.servo_clipped and not self.saturated
                and self.fallback is None)

    def flags(self) -> str:
        """The step's flags, ``;``-separated (empty when nothing was rejected, held, clipped, projected
        or substituted). A deadline overrun is not among them: it depends on the machine, the flags
        only on the data (see :attr:`deadline_overrun`)."""
        out = [f"measurement_rejected:{self.measurement_rejected}"] if self.measurement_rejected else []
        out += [k for k in ("safe_state", "recovered", "held", "servo_clipped", "saturated") if getattr(self, k)]
        if not self.arm_reachable:
            out.append("arm_unreachable")
        if self.fallback is not None:
            out.append("fallback")
        return ";".join(out)
