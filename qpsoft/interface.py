"""What a controller and a plant exchange, for both systems, simulated or real.

A controller reads a measurement and returns a command; a plant takes commands, lets time pass
and produces measurements. This module holds those data types and the two protocols, so that
:mod:`qpsoft.control` and :mod:`qpsoft.sim` (and a hardware driver) share them without importing
each other. ``truth()`` exists for metrics and tests only: a real robot returns what it knows (or
raises).

* System S (soft arm HPN on the PRA): :class:`PressureCommand` → :class:`Measurement`
  (motion capture), ground truth :class:`PlantTruth`.
* System A (delta arm on the tilt-rotor base): :class:`AerialCommand` → :class:`AerialMeasurement`
  (state estimate), ground truth :class:`AerialTruth`.

Both plants have the same methods: ``command(cmd)``, ``advance(duration_s)``, ``measure()`` and
``truth()``, and each draws its noise from its own seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from .errors import InputError
from .lie import as_array

N_ARM_CHAMBERS = 16
N_PRA_CHAMBERS = 2
RANGE_TOL_PA = 1.0  # commands this close outside the range are rounding, clipped silently

M_co = TypeVar("M_co", covariant=True)
C_co = TypeVar("C_co", covariant=True)
C_contra = TypeVar("C_contra", contravariant=True)
M_contra = TypeVar("M_contra", contravariant=True)


# ----------------------------------------------------------------------------- System S
@dataclass(frozen=True)
class Measurement:
    """One motion-capture frame as the System S controller receives it.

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
class PressureCommand:
    """Valve commands of System S: the controller's output and the plant's input.

    Attributes:
        arm_pressures: (16,) arm chamber pressures [Pa].
        pra_pressures: (2,) PRA chamber pressures [p_r, p_l] [Pa].
    """

    arm_pressures: np.ndarray
    pra_pressures: np.ndarray


@dataclass(frozen=True)
class PlantTruth:
    """Ground truth of the System S plant at its current time (metrics and tests, never the controller).

    Attributes:
        t: [s] plant time; T_world_ee: (4, 4) true end-effector pose [m].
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


# ----------------------------------------------------------------------------- System A
@dataclass(frozen=True)
class AerialCommand:
    """Actuator commands of System A.

    Attributes:
        q_ref: (3,) delta servo positions [rad].
        rotor_speed: (6,) rotor speeds for both rotors of each arm, or (6, 2) (upper, lower) [rad/s].
        tilt: (6,) tilt angles [rad].
    """

    q_ref: np.ndarray
    rotor_speed: np.ndarray
    tilt: np.ndarray


@dataclass(frozen=True)
class AerialMeasurement:
    """State estimate with noise: base pose and twist, IMU, servo encoders (SI, F_B for body quantities).

    Attributes:
        t: [s] time stamp; p: (3,) base position in F_W [m]; R: (3, 3) base attitude (F_B → F_W).
        v: (3,) base velocity in F_W [m/s]; gyro: (3,) body rates in F_B [rad/s].
        accel: (3,) specific force at the F_B origin [m/s²].
        q: (3,) servo angles [rad]; qd: (3,) servo rates [rad/s].
    """

    t: float
    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    q: np.ndarray
    qd: np.ndarray


@dataclass(frozen=True)
class AerialTruth:
    """Ground truth of the System A plant (metrics and tests, never the controller).

    Attributes:
        t: [s] plant time.
        p: (3,) base position in F_W [m]; R: (3, 3) base attitude; v: (3,) base velocity in F_W [m/s].
        omega: (3,) body rates in F_B [rad/s].
        q: (3,) servo angles [rad]; qd: (3,) servo rates [rad/s].
        tilt: (6,) tilt angles [rad]; rotor_speed: (6, 2) upper and lower rotor speeds [rad/s].
        p_E: (3,) end-effector point in F_W [m] (Eq. 3).
    """

    t: float
    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tilt: np.ndarray
    rotor_speed: np.ndarray
    p_E: np.ndarray


# ----------------------------------------------------------------------------- protocols
@runtime_checkable
class Plant(Protocol[C_contra, M_co]):
    """A robot, simulated or real: it takes commands, lets time pass and is measured.

    Attributes:
        t: [s] plant time.
    """

    t: float

    def command(self, cmd: C_contra) -> None:
        """Set the actuator commands; raises :class:`~qpsoft.errors.InputError` (and applies
        nothing) on a wrong shape, a non-finite entry or a value out of range."""

    def advance(self, duration_s: float) -> None:
        """Let ``duration_s`` [s] of time pass under the current commands."""

    def measure(self) -> M_co:
        """The latest measurement available at the current time."""

    def truth(self) -> Any:
        """Ground truth for metrics (a real robot raises or returns what it knows)."""


@runtime_checkable
class Controller(Protocol[M_contra, C_co]):
    """One control cycle: a measurement in, a command out (the controller keeps its own state)."""

    def step(self, measurement: M_contra) -> C_co:
        """Run one cycle on ``measurement`` and return the command to send."""


@runtime_checkable
class SoftArmPlant(Protocol):
    """The System S plant: a soft arm on a rotary base, driven by chamber pressures and observed by
    motion capture. ``command`` also takes the two pressure vectors directly."""

    t: float

    def command(self, arm_pressures_Pa: Any, pra_pressures_Pa: Any = None) -> None:
        """Set the valve commands: a :class:`PressureCommand`, or arm (16,) and PRA [p_r, p_l] (2,) [Pa]."""

    def advance(self, duration_s: float) -> None:
        """Let ``duration_s`` [s] of time pass under the current commands."""

    def measure(self) -> Measurement:
        """The latest motion-capture frame available at the current time."""

    def truth(self) -> PlantTruth:
        """Ground truth for metrics."""


# ----------------------------------------------------------------------------- validation
def pressure_arrays(command: Any, pra_pressures_Pa: Any = None) -> tuple[Any, Any]:
    """(arm, PRA) pressures [Pa] from a command that carries both (``arm_pressures``,
    ``pra_pressures``, e.g. a :class:`PressureCommand`) or from the two vectors themselves."""
    if pra_pressures_Pa is not None:
        return command, pra_pressures_Pa
    try:
        return command.arm_pressures, command.pra_pressures
    except AttributeError as exc:
        raise InputError(f"a System S command needs arm and PRA pressures; got {type(command).__name__} "
                         "without 'arm_pressures' / 'pra_pressures' and no PRA pressures") from exc


def check_pressures(p: Any, n: int, lo: float, hi: float, name: str) -> np.ndarray:
    """Validate a pressure vector [Pa]: shape (n,), finite, inside [lo, hi] (± 1 Pa, then clipped)."""
    if type(p) is np.ndarray and p.dtype == np.float64 and p.shape == (n,):  # the common case: one min, one max
        low, high = p.min(), p.max()  # NaN fails both tests below, ±inf one of them
        if low >= lo - RANGE_TOL_PA and high <= hi + RANGE_TOL_PA:
            return np.clip(p, lo, hi) if (low < lo or high > hi) else p.copy()
    arr = as_array(p, f"{name} [Pa]")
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
