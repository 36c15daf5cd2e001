"""The plant interface: what a controller may see of a soft-arm robot, simulated or real.

A controller commands chamber pressures, lets time pass and reads motion-capture measurements;
nothing else. :meth:`SoftArmPlant.truth` exists for metrics and tests only — a real robot would
return what it knows (or raise).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import InputError

N_ARM_CHAMBERS = 16
N_PRA_CHAMBERS = 2
RANGE_TOL_PA = 1.0  # commands this close outside the range are rounding, clipped silently


@dataclass(frozen=True)
class Measurement:
    """One motion-capture frame as the controller receives it.

    Attributes:
        t: [s] capture time stamp of the frame (earlier than the plant time by the latency).
        T_world_ee: (4, 4) measured end-effector pose [m]; all-NaN on a dropout frame.
        theta_rot: [rad] PRA angle from the rotor rigid body's orientation; NaN on a dropout.
        valid: False on a dropout frame.
    """

    t: float
    T_world_ee: np.ndarray
    theta_rot: float
    valid: bool


@dataclass(frozen=True)
class PlantTruth:
    """Ground truth of the plant at its current time (metrics and tests, never the controller).

    Attributes:
        t: [s] plant time.
        T_world_ee: (4, 4) true end-effector pose [m].
        theta_rot: [rad] true PRA angle.
        omega_rot: [rad/s] PRA angular velocity.
        arm_pressures_Pa: (16,) chamber pressures acting on the arm (valve outputs) [Pa].
        pra_pressures_Pa: (2,) PRA chamber pressures [p_r, p_l] [Pa].
        arm_commands_Pa: (16,) last accepted arm command [Pa].
        pra_commands_Pa: (2,) last accepted PRA command [Pa].
        q: plant configuration (the simulator's own coordinates; see the plant's docs).
        equilibrium_residual: ‖∇U‖∞ of the last arm equilibrium [N·m or N].
        newton_iterations: Newton iterations of the last arm equilibrium.
        reaction_wrench: (6,) [f; τ] the end effector exerts on its fixture in locked-end mode,
            world axes, about the end-effector point [N, N·m]; NaN when the end is free.
        pra_torque_Nm: pneumatic torque k_τ (p_r − p_l) [N·m].
        at_end_stop: the PRA rests on an end stop.
        T_world_segments: (n_seg + 1, 4, 4) arm base and segment end poses [m].
    """

    t: float
    T_world_ee: np.ndarray
    theta_rot: float
    omega_rot: float
    arm_pressures_Pa: np.ndarray
    pra_pressures_Pa: np.ndarray
    arm_commands_Pa: np.ndarray
    pra_commands_Pa: np.ndarray
    q: np.ndarray
    equilibrium_residual: float
    newton_iterations: int
    reaction_wrench: np.ndarray
    pra_torque_Nm: float
    at_end_stop: bool
    T_world_segments: np.ndarray


@runtime_checkable
class SoftArmPlant(Protocol):
    """A soft arm on a rotary base, driven by chamber pressures and observed by motion capture."""

    t: float

    def command(self, arm_pressures_Pa: np.ndarray, pra_pressures_Pa: np.ndarray) -> None:
        """Set the valve commands: arm (16,) and PRA [p_r, p_l] (2,) [Pa]. Raises InputError
        (and applies nothing) on a wrong shape, a non-finite entry or a value out of range."""

    def advance(self, duration_s: float) -> None:
        """Let ``duration_s`` [s] of time pass under the current commands."""

    def measure(self) -> Measurement:
        """The latest motion-capture frame available at the current time."""

    def truth(self) -> PlantTruth:
        """Ground truth for metrics."""


def check_pressures(p: Any, n: int, lo: float, hi: float, name: str) -> np.ndarray:
    """Validate a pressure vector [Pa]: shape (n,), finite, inside [lo, hi] (± 1 Pa, then clipped)."""
    arr = np.asarray(p, dtype=float)
    if arr.shape != (n,):
        raise InputError(f"{name} must have shape ({n},) [Pa], got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf: {arr}")
    bad = (arr < lo - RANGE_TOL_PA) | (arr > hi + RANGE_TOL_PA)
    if np.any(bad):
        idx = np.flatnonzero(bad)
        raise InputError(
            f"{name}[{', '.join(map(str, idx))}] = {arr[idx]} Pa outside the valve range [{lo:g}, {hi:g}] Pa"
        )
    return np.clip(arr, lo, hi)


def check_duration(duration_s: Any) -> float:
    """Validate a time step [s]: finite and ≥ 0."""
    try:
        d = float(duration_s)
    except (TypeError, ValueError) as exc:
        raise InputError(f"duration must be a number of seconds, got {duration_s!r}") from exc
    if not np.isfinite(d) or d < 0.0:
        raise InputError(f"duration must be finite and >= 0 s, got {d}")
    return d
