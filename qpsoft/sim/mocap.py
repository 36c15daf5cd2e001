"""Motion capture (seed 000 Sec. V: OptiTrack Prime 13 at 60 Hz, ~0.2 mm static noise).

Two rigid bodies are tracked: the end effector and the PRA rotor. Each frame adds isotropic
Gaussian position noise and a rotation-vector orientation noise (right-multiplied, in the body
frame); the PRA angle is read from the rotor body's noisy orientation (its heading about z), as
the paper derives it. Frames are captured on the 60 Hz grid and delivered ``latency`` later; a
frame may drop out (NaN). All noise comes from the plant's seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..lie import exp_so3_unchecked
from ..interface import Measurement


@dataclass(frozen=True)
class MocapParams:
    """Motion-capture parameters (SI).

    Attributes:
        frame_rate: [Hz].
        position_noise_rms: [m] RMS of the 3-D position error (per-axis σ = rms/√3).
        orientation_noise_rms: [rad] RMS of the 3-D rotation-vector error of the end-effector body.
        rotor_orientation_noise_rms: [rad] the same for the rotor body.
        latency: [s] delivery delay of a frame.
        dropout_probability: [-] chance that a frame is lost.
    """

    frame_rate: float
    position_noise_rms: float
    orientation_noise_rms: float
    rotor_orientation_noise_rms: float
    latency: float
    dropout_probability: float


def noisy_pose(T: np.ndarray, rng: np.random.Generator, pos_rms: float, rot_rms: float) -> np.ndarray:
    """T with isotropic position noise (σ = pos_rms/√3 per axis) and body-frame rotation noise."""
    out = np.array(T, dtype=float)
    if pos_rms > 0.0:
        out[:3, 3] += rng.normal(0.0, pos_rms / math.sqrt(3.0), 3)
    if rot_rms > 0.0:
        out[:3, :3] = T[:3, :3] @ noisy_rotation(rng, rot_rms)
    return out


def noisy_rotation(rng: np.random.Generator, rot_rms: float) -> np.ndarray:
    """A random rotation exp(ω), ω ~ N(0, (rot_rms²/3) I) [rad]; identity when rot_rms = 0."""
    if rot_rms <= 0.0:
        return np.eye(3)
    return exp_so3_unchecked(rng.normal(0.0, rot_rms / math.sqrt(3.0), 3))


def heading(R: np.ndarray) -> float:
    """Rotation about world z of a body frame [rad], atan2(R₁₀, R₀₀) ∈ (−π, π]."""
    return math.atan2(R[1, 0], R[0, 0])


def rotor_heading(theta: float, noise: np.ndarray) -> float:
    """:func:`heading` of the rotor body R = Rz(θ) · N with orientation noise N (3, 3): only the
    first column of R is needed, (cos θ N₀₀ − sin θ N₁₀, sin θ N₀₀ + cos θ N₁₀)."""
    c, s = math.cos(theta), math.sin(theta)
    n00, n10 = float(noise[0, 0]), float(noise[1, 0])
    return math.atan2(s * n00 + c * n10, c * n00 - s * n10)


def dropout_measurement(t: float) -> Measurement:
    """A lost frame: NaN pose and angle."""
    return Measurement(t=t, T_world_ee=np.full((4, 4), np.nan), theta_rot=math.nan, valid=False)


class MotionCapture:
    """Samples frames from the true poses and serves the latest one delivered by the current time.

    A frame's random numbers are drawn when it is captured (so the generator's stream is the same
    whoever reads which frame), but its noisy pose is composed only when it is served: the controller
    reads one frame in six at 10 Hz, and the others would be composed for nothing. The composition is
    the one of :func:`noisy_pose` and :func:`rotor_heading`, operation for operation.
    """

    def __init__(self, params: MocapParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self._frames: deque[tuple[float, _Frame]] = deque()
        self._latest: _Frame | None = None
        p = params
        # per-axis σ of the position, end-effector and rotor noise (zero: none is drawn)
        self._sigma = tuple(s / math.sqrt(3.0) if s > 0.0 else 0.0
                            for s in (p.position_noise_rms, p.orientation_noise_rms, p.rotor_orientation_noise_rms))
        self._n_draws = 3 * sum(s > 0.0 for s in self._sigma)

    def reset(self) -> None:
        self._frames.clear()
        self._latest = None

    def capture(self, t: float, T_world_ee: np.ndarray, theta_rot: float, available_now: bool = False) -> None:
        """Record a frame captured at ``t`` [s] from the true pose (4, 4), kept as given (not to be
        modified afterwards) and the PRA angle [rad]."""
        p = self.params
        if p.dropout_probability > 0.0 and self.rng.random() < p.dropout_probability:
            frame = _Frame(t, None, 0.0, None, self._sigma)
        else:
            # one call for the three normal draws of noisy_pose and noisy_rotation, in their order
            z = self.rng.standard_normal(self._n_draws) if self._n_draws else None
            frame = _Frame(t, T_world_ee, theta_rot, z, self._sigma)
        self._frames.append((t if available_now else t + p.latency, frame))

    def latest(self, now: float) -> Measurement:
        """The newest frame delivered by ``now`` [s]."""
        frames = self._frames
        while frames and frames[0][0] <= now + 1e-12:
            self._latest = frames.popleft()[1]
        if self._latest is None:
            return dropout_measurement(now)
        return self._latest.measurement()


class _Frame:
    """A captured frame: the true pose and angle and the frame's standard normal draws ``z``,
    composed into a :class:`Measurement` on first read (``T`` None: a dropout)."""

    __slots__ = ("T", "_meas", "sigma", "t", "theta", "z")

    def __init__(self, t: float, T: np.ndarray | None, theta: float, z: np.ndarray | None,
                 sigma: tuple[float, float, float]) -> None:
        self.t, self.T, self.theta, self.z, self.sigma = t, T, theta, z, sigma
        self._meas: Measurement | None = None

    def measurement(self) -> Measurement:
        if self._meas is None:
            self._meas = dropout_measurement(self.t) if self.T is None else self._compose()
        return self._meas

    def _compose(self) -> Measurement:
        """:func:`noisy_pose` and :func:`noisy_rotation` on the stored draws: ``rng.normal(0, σ, 3)``
        is ``0.0 + σ z`` of the generator's standard normals, bit for bit."""
        T, z, (s_pos, s_rot, s_rotor) = self.T, self.z, self.sigma
        out = np.array(T, dtype=float)
        i = 0
        if s_pos > 0.0:
            out[:3, 3] += 0.0 + s_pos * z[i:i + 3]
            i += 3
        if s_rot > 0.0:
            out[:3, :3] = T[:3, :3] @ exp_so3_unchecked(0.0 + s_rot * z[i:i + 3])
            i += 3
        noise = exp_so3_unchecked(0.0 + s_rotor * z[i:i + 3]) if s_rotor > 0.0 else np.eye(3)
        return Measurement(t=self.t, T_world_ee=out, theta_rot=rotor_heading(self.theta, noise), valid=True)
