"""Acceleration estimation of System A (seed 001, Sec. III-B, "some opportune filtering"):
accelerometer, differentiated gyro and servo rates, each through a second-order low-pass."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...interface import AerialMeasurement


class LowPass:
    """Second-order Butterworth low-pass per channel (bilinear transform with pre-warping).

    Args:
        cutoff_hz: −3 dB frequency [Hz]; rate_hz: sample rate [Hz]; n: channels.
    """

    def __init__(self, cutoff_hz: float, rate_hz: float, n: int) -> None:
        if not 0 < cutoff_hz < 0.5 * rate_hz:
            raise InputError(f"cutoff {cutoff_hz} Hz must lie below the Nyquist frequency {0.5 * rate_hz} Hz")
        K = math.tan(math.pi * cutoff_hz / rate_hz)
        norm = 1.0 / (1.0 + math.sqrt(2.0) * K + K * K)
        self.b = np.array([K * K * norm, 2.0 * K * K * norm, K * K * norm])
        self.a = np.array([2.0 * (K * K - 1.0) * norm, (1.0 - math.sqrt(2.0) * K + K * K) * norm])
        self.n = n
        self._b, self._a = self.b.tolist(), self.a.tolist()
        self.reset(np.zeros(n))

    def reset(self, value: np.ndarray) -> None:
        """Start at steady state on ``value``."""
        v = np.asarray(value, float).tolist()
        self._x1, self._x2, self._y1, self._y2 = v, v, v, v

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.array(self.step_floats(np.asarray(x, float).tolist()))

    def step_floats(self, x: list[float]) -> list[float]:
        """One sample on plain floats (the state is kept as floats; the bits of the array recursion)."""
        (b0, b1, b2), (a0, a1) = self._b, self._a
        x1, x2, y1, y2 = self._x1, self._x2, self._y1, self._y2
        y = []
        for i in range(self.n):  # an index loop: no comprehension or zip object per sample
            y.append(b0 * x[i] + b1 * x1[i] + b2 * x2[i] - a0 * y1[i] - a1 * y2[i])
        self._x2, self._x1 = x1, list(x)
        self._y2, self._y1 = y1, y
        return y

    def phase_delay(self, f_hz: float, rate_hz: float) -> float:
        """Phase lag of the filter at ``f_hz`` expressed as a time delay [s] (for reports)."""
        z = np.exp(-1j * 2 * math.pi * f_hz / rate_hz)
        H = (self.b[0] + self.b[1] * z + self.b[2] * z * z) / (1.0 + self.a[0] * z + self.a[1] * z * z)
        return float(-np.angle(H) / (2 * math.pi * f_hz))


@dataclass(frozen=True)
class MotionEstimate:
    """Filtered motion the coupling wrench needs (SI, body quantities in F_B)."""

    specific_force: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class AccelerationEstimator:
    """Sec. III-B: accelerometer, and gyro and servo rates differentiated by backward differences,
    each low-pass filtered (the filter delay is what limits the compensation at higher frequencies)."""

    def __init__(self, cutoff_hz: float, rate_hz: float) -> None:
        self.dt = 1.0 / rate_hz
        # one filter over [s (3); ω̇ (3); q̈ (3)]: per channel the same recursion as three filters
        self._filter = LowPass(cutoff_hz, rate_hz, 9)
        self._prev: tuple[list[float], list[float]] | None = None  # last gyro and servo rates

    def reset(self, meas: AerialMeasurement) -> None:
        self._filter.reset(np.concatenate([meas.accel, np.zeros(6)]))
        self._prev = (meas.gyro.tolist(), meas.qd.tolist())

    def update(self, meas: AerialMeasurement, periods: int = 1) -> MotionEstimate:
        """The filtered motion after ``meas``, ``periods`` control periods after the last update
        (more than one when the frames between were rejected: the backward differences span them)."""
        x = self.update_packed(meas, periods)
        return MotionEstimate(x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18])

    def update_packed(self, meas: AerialMeasurement, periods: int = 1) -> np.ndarray:
        """:meth:`update`'s motion packed as the coupling wrench takes it, [s, ω, ω̇, q, q̇, q̈] (18,)
        (:func:`~qpsoft.robots.aerial_dynamics.pack_state`'s layout), in one array from floats."""
        if self._prev is None:
            self.reset(meas)
        w0, qd0 = self._prev  # type: ignore[misc]
        h = periods * self.dt  # [s]
        gyro, qd = meas.gyro.tolist(), meas.qd.tolist()
        (g0, g1, g2), (u0, u1, u2), (r0, r1, r2), (v0, v1, v2) = gyro, w0, qd, qd0
        x = meas.accel.tolist()
        x += [(g0 - u0) / h, (g1 - u1) / h, (g2 - u2) / h, (r0 - v0) / h, (r1 - v1) / h, (r2 - v2) / h]
        y = self._filter.step_floats(x)
        self._prev = (gyro, qd)
        return np.array(y[0:3] + gyro + y[3:6] + meas.q.tolist() + qd + y[6:9])
