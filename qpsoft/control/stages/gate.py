"""Measurement gating: which motion-capture frames the System S controller may use.

A frame is *lost* (a dropout: ``valid`` false, NaN or inf pose or angle) or *rejected* for a named
reason, else *accepted*. Checks, in order:

1. fields numeric (``non_numeric``); pose 4×4 (``wrong_shape``);
2. a proper rigid transform: last row [0 0 0 1] (``bad_last_row``), RᵀR = I (``not_a_rotation``),
   det R = +1 (``reflection``);
3. θ_rot inside the PRA stroke plus a margin (``theta_outside_stroke``);
4. the time stamp finite (``time_not_finite``) and later than every frame received so far
   (``stale_frame`` when equal, ``time_backwards`` when earlier);
5. the jump gate: the change since the last accepted frame within the largest motion possible in
   the elapsed time (``jump_position``, ``jump_orientation``, ``jump_theta``). Position and
   orientation are compared in the arm frame S0 (relative to the PRA rotor), where only the valves
   move the end effector; the rotor's own motion is bounded by the PRA rate. The elapsed time the
   bound grows with is capped at ``jump_horizon``, so a frame long after the last accepted one is
   still compared against a bounded motion.

Lock-out rule: after ``reject_limit`` consecutive rejects (lost frames neither count nor break the
run) the gate is in the *safe state*: the controller holds the last command (PRA and arm pressures
held). It leaves it after ``recover_frames`` consecutive frames that pass checks 1–3, each later
than and within the jump bound of the one before; the last of them is accepted, becomes the new
reference, and the controller re-initialises estimation and PBKS from it. An isolated outlier can
therefore never be accepted, and a real motion faster than the bound costs a bounded hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ... import lie
from ...params import ModelReader, model_path

LOST = "lost"
_EYE4 = np.eye(4)
_EYE4.flags.writeable = False


@dataclass(frozen=True)
class GateSettings:
    """Limits of the measurement gate (SI), the ``measurement_gate`` section of ``hpn_control.yaml``."""

    rotation_tol: float  # max |RᵀR − I| and |last row − [0 0 0 1]| [-]
    stroke_margin: float  # [rad] allowed beyond each end of the PRA stroke
    max_ee_speed: float  # [m/s] end effector relative to the PRA rotor (arm frame S0)
    max_angular_rate: float  # [rad/s] end-effector orientation relative to the PRA rotor
    max_pra_rate: float  # [rad/s] θ_rot
    noise_pos: float  # [m] allowed on top of the motion bound (mocap noise)
    noise_rot: float  # [rad] the same for orientation and θ_rot
    jump_horizon: float  # [s] elapsed time the jump bound grows with, at most
    reject_limit: int  # consecutive rejects that enter the safe state
    recover_frames: int  # consecutive consistent frames that leave it


def load_gate_settings(path: str | Path | None = None) -> GateSettings:
    """The gate settings of ``path`` (``None``: the packaged ``models/hpn_control.yaml``)."""
    r = ModelReader(Path(path) if path is not None else model_path("hpn_control.yaml"))
    k = "measurement_gate."
    return GateSettings(
        rotation_tol=r.scalar(k + "rotation_tol", positive=True, hi=0.1),
        stroke_margin=math.radians(r.scalar(k + "stroke_margin_deg", lo=0.0, hi=45.0)),
        max_ee_speed=r.scalar(k + "max_ee_speed_m_per_s", positive=True, hi=100.0),
        max_angular_rate=math.radians(r.scalar(k + "max_angular_rate_deg_per_s", positive=True, hi=1e5)),
        max_pra_rate=math.radians(r.scalar(k + "max_pra_rate_deg_per_s", positive=True, hi=1e5)),
        noise_pos=r.scalar(k + "noise_allowance_mm", lo=0.0, hi=100.0) * 1e-3,
        noise_rot=math.radians(r.scalar(k + "noise_allowance_deg", lo=0.0, hi=30.0)),
        jump_horizon=r.scalar(k + "jump_horizon_s", positive=True, hi=10.0),
        reject_limit=r.integer(k + "reject_limit", lo=1, hi=1000),
        recover_frames=r.integer(k + "recover_frames", lo=1, hi=1000),
    )


class Frame(NamedTuple):
    """A frame that passed the static checks: time [s], world pose, arm-frame pose (4×4 [m]), θ_rot [rad]
    (immutable; a named tuple, which a cycle forms faster than a frozen dataclass)."""

    t: float
    T_world_ee: np.ndarray
    T_arm: np.ndarray
    theta_rot: float


def _number(x: Any) -> float:
    """A real scalar, or ValueError (strings, booleans and arrays are not numbers here)."""
    if type(x) is float or type(x) is np.float64:  # the usual case, without the generic checks
        return float(x)
    if isinstance(x, (str, bytes, bool, np.bool_)) or np.ndim(x) != 0:
        raise ValueError(f"not a number: {x!r}")
    return float(x)


def _pose(x: Any) -> np.ndarray:
    """A float copy of the pose ``x`` (ValueError when it is not numeric)."""
    if type(x) is np.ndarray and x.dtype == np.float64:  # the usual case, without the generic checks
        return x.copy()
    arr = np.asarray(x)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"pose is not numeric (dtype {arr.dtype})")
    return arr.astype(float)


def parse_frame(m: Any, tol: float) -> tuple[str, Frame | None]:
    """Checks 1–2 and dropouts: ``("", frame)``, ``(LOST, None)`` or ``(reason, None)``."""
    try:
        valid = getattr(m, "valid", True)  # a frame without the field counts as valid
        if isinstance(valid, np.ndarray):
            raise ValueError("valid is an array")
        T, theta, t = _pose(m.T_world_ee), _number(m.theta_rot), m.t
    except (AttributeError, TypeError, ValueError):
        return "non_numeric", None
    if not valid:
        return LOST, None
    if T.shape != (4, 4):
        return "wrong_shape", None
    rows = T.tolist()
    # a finite sum of the entries (plain floats) says every entry is finite; else each is tested
    finite = math.isfinite(sum(rows[0]) + sum(rows[1]) + sum(rows[2]) + sum(rows[3])) or bool(np.isfinite(T).all())
    if not (finite and math.isfinite(theta)):
        return LOST, None
    try:
        t = _number(t)
    except (TypeError, ValueError):
        return "non_numeric", None
    reason = _rows_rigid_transform_problem(rows, tol)
    if reason:
        return reason, None
    T_arm = arm_frame_rotation(theta) @ T  # S0 frame after the PRA rotation (Fig. 4b)
    return "", Frame(t, T, T_arm, theta)


def arm_frame_rotation(theta: float) -> np.ndarray:
    """The 4×4 transform R_z(θ_rot)ᵀ that takes a world pose into S0 (Fig. 4b); the entries of
    ``lie.transform(lie.rot_z(θ).T)`` without its checks."""
    c, s = np.cos(theta), np.sin(theta)
    A = _EYE4.copy()  # a copy of a constant identity: cheaper than forming np.eye(4) each frame
    A[0, 0], A[0, 1], A[1, 0], A[1, 1] = c, s, -s, c
    return A


def rotation_problem(R: np.ndarray, tol: float) -> str:
    """Why a finite float (3, 3) ``R`` is not a rotation within ``tol``: ``not_a_rotation``
    (max |RᵀR − I| > ``tol``), ``reflection`` (det R < 0, the triple product, whose sign is that of
    the LU determinant for any R within tol ≤ 0.1 of orthonormal) or "", in plain floats."""
    return _rows_rotation_problem(R.tolist(), tol)


def _rows_rotation_problem(rows: list[list[float]], tol: float) -> str:
    """:func:`rotation_problem` on the rows of R (their first three entries) as plain floats."""
    (a, b, c), (d, e, f), (g, h, i) = rows[0][:3], rows[1][:3], rows[2][:3]
    dev = max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0), abs(c * c + f * f + i * i - 1.0),
              abs(a * b + d * e + g * h), abs(a * c + d * f + g * i), abs(b * c + e * f + h * i))
    if not dev <= tol:
        return "not_a_rotation"
    if a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) < 0.0:  # the triple product
        return "reflection"
    return ""


def rigid_transform_problem(T: np.ndarray, tol: float) -> str:
    """Why a finite 4×4 ``T`` is not a rigid transform within ``tol`` ("" when it is)."""
    return _rows_rigid_transform_problem(T.tolist(), tol)


def _rows_rigid_transform_problem(rows: list[list[float]], tol: float) -> str:
    """:func:`rigid_transform_problem` on the rows of T as plain floats."""
    x, y, z, w = rows[3]
    if max(abs(x), abs(y), abs(z), abs(w - 1.0)) > tol:  # |T[3] − [0, 0, 0, 1]|, its max
        return "bad_last_row"
    return _rows_rotation_problem(rows, tol)


def jump_problem(a: Frame, b: Frame, s: GateSettings) -> str:
    """Why ``b`` cannot follow ``a`` physically ("" when it can): the motion in the elapsed time
    (capped at the horizon) plus the noise allowance bounds each change."""
    dt = min(b.t - a.t, s.jump_horizon)
    d = b.T_arm[:3, 3] - a.T_arm[:3, 3]
    if math.sqrt(d.dot(d)) > s.noise_pos + s.max_ee_speed * dt:  # ‖d‖ as np.linalg.norm forms it
        return "jump_position"
    w = lie.rotation_error_unchecked(a.T_arm, b.T_arm)
    rot = math.sqrt(w.dot(w))
    if rot > s.noise_rot + s.max_angular_rate * dt:
        return "jump_orientation"
    if abs(b.theta_rot - a.theta_rot) > s.noise_rot + s.max_pra_rate * dt:
        return "jump_theta"
    return ""


def time_problem(t: float, newest: float | None) -> str:
    """Why the finite time stamp ``t`` [s] cannot follow the newest one received ("" when it can)."""
    if newest is None or t > newest:
        return ""
    return "stale_frame" if t == newest else "time_backwards"


@dataclass
class Verdict:
    """What the gate decided for one frame.

    ``reason``: "" (accepted), :data:`LOST` or the rejection reason; ``safe_state``: the gate is in
    the safe state after this frame; ``recovered``: this frame ends the safe state (the controller
    re-initialises from it)."""

    reason: str
    frame: Frame | None = None
    safe_state: bool = False
    recovered: bool = False


class MeasurementGate:
    """The per-frame decision and the lock-out rule of the module docstring.

    Args:
        settings: the gate's limits.
        stroke: (lo, hi) PRA stroke [rad].
    """

    def __init__(self, settings: GateSettings, stroke: tuple[float, float]) -> None:
        self.settings = settings
        self.stroke = (float(stroke[0]), float(stroke[1]))
        self.reset()

    def __repr__(self) -> str:
        return f"MeasurementGate(rejects={self.rejects}, safe_state={self.safe_state})"

    def reset(self) -> None:
        """Forget every frame (a fresh trial: the plant clock may restart)."""
        self.last: Frame | None = None  # last accepted frame
        self.newest: float | None = None  # newest time stamp received [s]
        self.rejects = 0  # consecutive rejects
        self.safe_state = False
        self.chain: list[Frame] = []  # consecutive consistent frames in the safe state

    def screen(self, m: Any) -> tuple[str, Frame | None]:
        """Checks 1–3 and a finite time stamp, which need no history: ``("", frame)`` or
        ``(reason, None)`` (:data:`LOST` for a dropout)."""
        reason, frame = parse_frame(m, self.settings.rotation_tol)
        if frame is None:
            return reason, None
        lo, hi = self.stroke
        margin = self.settings.stroke_margin
        if not lo - margin <= frame.theta_rot <= hi + margin:
            return "theta_outside_stroke", None
        if not math.isfinite(frame.t):
            return "time_not_finite", None
        return "", frame

    def check(self, m: Any) -> Verdict:
        """Decide on the measurement ``m`` (``t``, ``T_world_ee``, ``theta_rot``, ``valid``)."""
        reason, frame = self.screen(m)
        if frame is None:
            self._note_time(m)
            return Verdict(LOST, safe_state=self.safe_state) if reason == LOST else self._reject(reason)
        if self.safe_state:
            return self._recover(frame)
        reason = time_problem(frame.t, self.newest)
        self._note_stamp(frame.t)  # the frame's t is m.t as _note_time reads it
        if not reason and self.last is not None:
            reason = jump_problem(self.last, frame, self.settings)
        if reason:
            return self._reject(reason)
        self.last, self.rejects = frame, 0
        return Verdict("", frame)

    def _reject(self, reason: str) -> Verdict:
        """Count a reject; the safe state starts at the limit, and a reject breaks its chain."""
        self.rejects += 1
        self.safe_state = self.safe_state or self.rejects >= self.settings.reject_limit
        if self.safe_state:
            self.chain.clear()
        return Verdict(reason, safe_state=self.safe_state)

    def _note_time(self, m: Any) -> None:
        """Remember the newest finite time stamp received."""
        try:
            t = _number(m.t)
        except (AttributeError, TypeError, ValueError):
            return
        self._note_stamp(t)

    def _note_stamp(self, t: float) -> None:
        """Remember the time stamp ``t`` [s] when it is finite and the newest so far."""
        if math.isfinite(t) and (self.newest is None or t > self.newest):
            self.newest = t

    def _recover(self, frame: Frame) -> Verdict:
        """Safe state: extend or restart the chain of consistent frames; leave after enough."""
        prev = self.chain[-1] if self.chain else None
        if prev is not None and (frame.t <= prev.t or jump_problem(prev, frame, self.settings)):
            self.chain.clear()
        self.chain.append(frame)
        if len(self.chain) < self.settings.recover_frames:
            return Verdict("recovering", safe_state=True)
        self.chain.clear()
        self.safe_state = False
        self.last, self.rejects, self.newest = frame, 0, frame.t
        return Verdict("", frame, recovered=True)
