"""The state estimate the System A controller reads (seed 001, Sec. V-A: motion capture fused with
the onboard IMU by MSF; estimation, control and servo feedback at 200 Hz).

What the controller gets is not the truth: each channel is the truth of ``latency`` seconds ago
(a whole number of plant steps), plus white noise, plus for the IMU a slowly drifting bias (a
random walk), plus the frame vibration the IMU picks up (:class:`FrameVibration`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class EstimatorLatency:
    """Age [s] of each channel when the controller reads it: pose and velocity (motion capture
    through MSF), IMU (gyro and accelerometer) and servo feedback (bus read)."""

    pose: float = 0.0
    imu: float = 0.0
    servo: float = 0.0

    def __post_init__(self) -> None:
        for name in ("pose", "imu", "servo"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise InputError(f"estimator latency '{name}' must lie in [0, 1) s, got {getattr(self, name)}")

    def steps(self, dt: float) -> tuple[int, int, int]:
        """Each latency in whole plant steps of ``dt`` [s] (rounded)."""
        return round(self.pose / dt), round(self.imu / dt), round(self.servo / dt)


@dataclass(frozen=True)
class BiasDrift:
    """Random-walk densities of the gyro [rad/s/√s] and accelerometer [m/s²/√s] biases."""

    gyro: float = 0.0
    accel: float = 0.0


class DelayLine:
    """The last ``depth`` + 1 plant snapshots, newest last: ``ago(k)`` is the one k steps old
    (the oldest kept while the history is shorter, i.e. right after a reset)."""

    def __init__(self, depth: int) -> None:
        self._buf: deque = deque(maxlen=depth + 1)

    def clear(self, snapshot: object) -> None:
        self._buf.clear()
        self._buf.append(snapshot)

    def push(self, snapshot: object) -> None:
        self._buf.append(snapshot)

    def ago(self, k: int) -> object:
        return self._buf[max(len(self._buf) - 1 - k, 0)]


@dataclass
class ImuBias:
    """Gyro and accelerometer biases [rad/s, m/s²] drifting as random walks from zero."""

    drift: BiasDrift
    gyro: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def reset(self) -> None:
        self.gyro, self.accel = np.zeros(3), np.zeros(3)

    def advance(self, dt: float, rng: np.random.Generator) -> None:
        """One step of dt [s]: each bias moves by density √dt N(0, 1)."""
        if self.drift.gyro > 0 or self.drift.accel > 0:
            n = rng.standard_normal(6) * np.sqrt(dt)
            self.gyro = self.gyro + self.drift.gyro * n[:3]
            self.accel = self.accel + self.drift.accel * n[3:]


class FrameVibration:
    """Rotor-imbalance vibration seen by the IMU: each rotor k adds a rotating vector of amplitude
    a_k (ω_k / ω_h)² (the imbalance force grows with the square of speed) at its own phase
    φ_k = ∫ ω_k dt, in a plane fixed to the frame; separate amplitudes for the accelerometer
    [m/s²] and the gyro [rad/s] at the hover speed ω_h [rad/s]."""

    def __init__(self, accel_amplitude: float, gyro_amplitude: float, hover_speed: float,
                 rng: np.random.Generator) -> None:
        self.accel_amplitude, self.gyro_amplitude = float(accel_amplitude), float(gyro_amplitude)
        self.hover_speed = float(hover_speed)
        # per rotor (12): an orthonormal pair spanning its vibration plane, and a start phase
        e1 = rng.standard_normal((12, 3))
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(e1, rng.standard_normal((12, 3)))
        e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
        self._e1, self._e2 = e1, e2
        self._phase0 = rng.uniform(0.0, 2.0 * np.pi, 12)
        self.phase = self._phase0.copy()

    def reset(self) -> None:
        self.phase = self._phase0.copy()

    def advance(self, rotor_speed: np.ndarray, dt: float) -> None:
        """Rotate every phase by ω_k dt; ``rotor_speed`` (12,) [rad/s]."""
        self.phase = np.mod(self.phase + rotor_speed * dt, 2.0 * np.pi)

    def readings(self, rotor_speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(accelerometer [m/s²], gyro [rad/s]) vibration in F_B at the current phases."""
        scale = (rotor_speed / self.hover_speed) ** 2
        dirs = np.cos(self.phase)[:, None] * self._e1 + np.sin(self.phase)[:, None] * self._e2
        v = scale @ dirs
        return self.accel_amplitude * v, self.gyro_amplitude * v
