"""Measurement gating of System A: which state estimates the controller may use (seed 001, Sec. V-A:
estimation, control and servo feedback at 200 Hz).

The design is the System S gate's (:mod:`qpsoft.control.stages.gate`), whose stamp check it reuses
(:func:`~qpsoft.control.stages.gate.time_problem`); its attitude check is that of
:func:`~qpsoft.control.stages.gate.rigid_transform_problem` in plain floats
(:func:`~qpsoft.control.stages.gate.rotation_problem`).
A frame is *rejected* for a named reason, else *accepted*. Checks, in order:

1. every field a number of the right shape (``non_numeric``: text, booleans, ragged or missing
   fields; ``wrong_shape``);
2. a finite time stamp (``time_not_finite``) and finite fields (``non_finite``: a lost estimate);
3. the base attitude a proper rotation: RᵀR = I (``not_a_rotation``), det R = +1 (``reflection``);
4. physical servo readings: angles inside the servo range plus a margin (``servo_outside_range``),
   rates within the servo's speed bound (``servo_rate``);
5. the time stamp later than every one received (``stale_frame`` when equal, ``time_backwards``
   when earlier) and at most ``jump_horizon`` after the newest (``time_jump``: a stamp from the future);
6. the jump gate, the largest motion physically possible in the elapsed time Δt since the last
   accepted frame (capped at ``jump_horizon``), each plus a noise allowance: the base position
   within ½ a_max Δt² of its prediction p + v Δt (``jump_position``), its velocity within a_max Δt
   (``jump_velocity``), its attitude turned by at most |ω| Δt + ½ α_max Δt² (``jump_attitude``), its
   body rates within α_max Δt (``jump_rate``), each servo angle within its speed bound × Δt
   (``jump_servo``). a_max and α_max are what the rotors can give the vehicle at full thrust, so a
   real motion of any speed passes while a jump of the estimate does not.

Unlike System S's dropouts, a lost (non-finite) estimate counts as a reject: a flying base cannot
hold a command open loop for long, so a lasting loss must reach the safe state.

Lock-out rule (System S's): after ``reject_limit`` consecutive rejects the gate is in the *safe
state*. It leaves it after ``recover_frames`` consecutive frames that pass checks 1–4, each later
than (by at most the horizon) and within the jump bound of the one before; the last of them is
accepted and becomes the new reference. An isolated outlier is therefore never accepted, and a real
motion faster than the bounds costs a bounded hold.

The common frame (one after an accepted frame, outside the safe state) is decided by one compiled
test of checks 2–4 and 6 (:mod:`.gate_kernel`) that only accepts, each bound met with a margin; every
other frame goes through the float checks below, so every verdict is theirs.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import InputError
from ...interface import AerialMeasurement
from ...params import ModelReader, model_path
from ..stages.gate import rotation_problem, time_problem
from .gate_kernel import gate_kernel
from .params import CONTROL_FILE

if TYPE_CHECKING:
    from ...compiled import FastFunction

_F64 = np.dtype(np.float64)  # the native float64 descriptor (most float arrays carry this very object)

#: (field, shape) of an :class:`~qpsoft.interface.AerialMeasurement` besides ``t``.
FIELDS = (("p", (3,)), ("R", (3, 3)), ("v", (3,)), ("gyro", (3,)), ("accel", (3,)), ("q", (3,)), ("qd", (3,)))


@dataclass(frozen=True)
class AerialGateSettings:
    """Limits of the System A gate (SI), the ``measurement_gate`` section of ``delta_omav_control.yaml``."""

    rotation_tol: float  # max |RᵀR − I| [-]
    servo_margin: float  # [rad] allowed beyond each end of the servo range
    max_servo_rate: float  # [rad/s] servo speed bound (readings and the jump gate)
    max_base_acceleration: float  # [m/s²] base origin in F_W
    max_base_angular_acceleration: float  # [rad/s²] base attitude
    noise_pos: float  # [m] allowed on top of the position bound (estimate noise)
    noise_vel: float  # [m/s] on top of the velocity bound
    noise_rot: float  # [rad] on top of the attitude bound
    noise_gyro: float  # [rad/s] on top of the body-rate bound
    noise_servo: float  # [rad] on top of the servo bound (encoder noise)
    jump_horizon: float  # [s] elapsed time the bounds grow with, at most; the largest forward stamp step
    reject_limit: int  # consecutive rejects that enter the safe state
    recover_frames: int  # consecutive consistent frames that leave it


def load_aerial_gate_settings(path: str | os.PathLike[str] | None = None) -> AerialGateSettings:
    """The gate settings of ``path`` (``None``: the packaged ``models/delta_omav_control.yaml``)."""
    r = ModelReader(model_path(CONTROL_FILE) if path is None else path)
    k = "measurement_gate."
    return AerialGateSettings(
        rotation_tol=r.scalar(k + "rotation_tol", positive=True, hi=0.1),
        servo_margin=math.radians(r.scalar(k + "servo_range_margin_deg", lo=0.0, hi=45.0)),
        max_servo_rate=r.scalar(k + "max_servo_rate_rad_s", positive=True, hi=1e3),
        max_base_acceleration=r.scalar(k + "max_base_acceleration_m_s2", positive=True, hi=1e3),
        max_base_angular_acceleration=r.scalar(k + "max_base_angular_acceleration_rad_s2", positive=True, hi=1e5),
        noise_pos=r.scalar(k + "position_noise_allowance_mm", lo=0.0, hi=100.0) * 1e-3,
        noise_vel=r.scalar(k + "velocity_noise_allowance_m_s", lo=0.0, hi=10.0),
        noise_rot=math.radians(r.scalar(k + "attitude_noise_allowance_deg", lo=0.0, hi=30.0)),
        noise_gyro=r.scalar(k + "rate_noise_allowance_rad_s", lo=0.0, hi=10.0),
        noise_servo=math.radians(r.scalar(k + "servo_noise_allowance_deg", lo=0.0, hi=30.0)),
        jump_horizon=r.scalar(k + "jump_horizon_s", positive=True, hi=10.0),
        reject_limit=r.integer(k + "reject_limit", lo=1, hi=1000),
        recover_frames=r.integer(k + "recover_frames", lo=1, hi=1000),
    )


@dataclass(frozen=True)
class Frame:
    """A frame that passed checks 1–4: the estimate with float fields."""

    meas: AerialMeasurement

    @property
    def t(self) -> float:
        return self.meas.t

    @cached_property
    def T(self) -> np.ndarray:
        """The base pose [R p; 0 1] (4×4 [m])."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.meas.R, self.meas.p
        return T


def _time_stamp(x: Any) -> float:
    """A real scalar time stamp [s] (NaN allowed here), or InputError (text, booleans, arrays)."""
    arr = _real_array(x, "t")
    if arr.shape != ():
        raise InputError(f"measurement t must be a single number, got shape {arr.shape}")
    return float(arr)


def _real_array(x: Any, name: str) -> np.ndarray:
    """``x`` as a float array, or InputError when it is not real numbers (text, booleans, None,
    complex, ragged nesting)."""
    try:
        arr = np.asarray(x)
    except ValueError as exc:  # ragged
        raise InputError(f"measurement {name} is not an array of numbers: {exc}") from exc
    if arr.dtype.kind not in "iuf":
        raise InputError(f"measurement {name} is not numeric (dtype {arr.dtype}): {x!r}")
    return arr.astype(float, copy=False)


def _well_formed(m: Any) -> bool:
    """Checks 1–2 in one test for the common frame: an :class:`AerialMeasurement` whose stamp is a
    float and whose fields are float arrays of their shapes, every number finite. The finite test
    is one sum of every number (NaN and ±∞ propagate into it); a sum that overflows on finite but
    huge fields only sends the frame through the full checks, which judge it."""
    if type(m) is not AerialMeasurement or type(m.t) not in (float, np.float64) or not math.isfinite(m.t):
        return False
    R = m.R
    if type(R) is not np.ndarray or (R.dtype is not _F64 and R.dtype != _F64) or R.shape != (3, 3):
        return False
    total = sum(map(sum, R.tolist()))
    for a in (m.p, m.v, m.gyro, m.accel, m.q, m.qd):
        if type(a) is not np.ndarray or (a.dtype is not _F64 and a.dtype != _F64) or a.shape != (3,):
            return False
        total += sum(a.tolist())
    return math.isfinite(total)


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """|Log(R_aᵀ R_b)| [rad] of two rotations: atan2(‖sin θ n‖, cos θ) of R = R_aᵀ R_b, the angle the
    SO(3) logarithm returns (:func:`qpsoft.lie.log_so3`), for the jump gate's bound."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.dot(Ra.T, Rb).tolist()
    x, y, z = r21 - r12, r02 - r20, r10 - r01
    return math.atan2(0.5 * math.sqrt(x * x + y * y + z * z), 0.5 * (r00 + r11 + r22 - 1.0))


def parse_measurement(m: Any) -> tuple[str, str, AerialMeasurement | None]:
    """Checks 1–2: ``("", "", estimate)`` with float fields, or ``(reason, detail, None)``."""
    if _well_formed(m):  # the full checks would rebuild it with the same float fields
        return "", "", m if type(m.t) is float else replace(m, t=float(m.t))
    try:
        t = _time_stamp(m.t)
        fields = {name: _real_array(getattr(m, name), name) for name, _ in FIELDS}
    except AttributeError as exc:
        return "non_numeric", f"measurement field missing: {exc}", None
    except (InputError, TypeError, ValueError) as exc:
        return "non_numeric", str(exc), None
    for name, shape in FIELDS:
        if fields[name].shape != shape:
            return "wrong_shape", f"measurement {name} must have shape {shape}, got {fields[name].shape}", None
    if not math.isfinite(t):
        return "time_not_finite", f"time stamp {t} is not finite", None
    bad = [name for name, _ in FIELDS if not np.all(np.isfinite(fields[name]))]
    if bad:
        return "non_finite", f"non-finite estimate ({', '.join(bad)})", None
    return "", "", AerialMeasurement(t=t, **fields)


def check_measurement_shapes(meas: Any) -> None:
    """Raise :class:`~qpsoft.errors.InputError` naming the first field that is not numeric or of the
    wrong shape (check 1)."""
    reason, detail, _ = parse_measurement(meas)
    if reason in ("non_numeric", "wrong_shape"):
        raise InputError(detail)


def finite_measurement(meas: Any) -> bool:
    """Every field of the measurement is numeric, well shaped and finite (a lost estimate is not)."""
    return parse_measurement(meas)[2] is not None


def servo_reading_problem(meas: AerialMeasurement, q_min: float, q_max: float, margin: float,
                          rate_max: float) -> str | None:
    """Why the servo readings cannot be real (angle past the range [q_min, q_max] [rad] plus
    ``margin`` [rad], rate past ``rate_max`` [rad/s]), or ``None`` when they can."""
    q, qd = np.asarray(meas.q, float), np.asarray(meas.qd, float)
    qs, qds = q.tolist(), qd.tolist()  # plain floats: the common, passing case without numpy
    if min(qs) < q_min - margin or max(qs) > q_max + margin:
        return f"servo angles {np.round(q, 3).tolist()} rad outside the range [{q_min:.3f}, {q_max:.3f}] rad"
    if max(abs(qds[0]), abs(qds[1]), abs(qds[2])) > rate_max:
        return f"servo rates {np.round(qd, 2).tolist()} rad/s beyond {rate_max:g} rad/s"
    return None


def order_problem(t: float, newest: float | None, horizon: float) -> str:
    """Why the finite stamp ``t`` [s] cannot follow ``newest`` (check 5; "" when it can)."""
    reason = time_problem(t, newest)
    if not reason and newest is not None and t - newest > horizon:
        return "time_jump"
    return reason


def _norm3(x: float, y: float, z: float) -> float:
    """‖(x, y, z)‖ = √(x² + y² + z²) [in the unit of its arguments]."""
    return math.sqrt(x * x + y * y + z * z)


def jump_problem(a: Frame, b: Frame, s: AerialGateSettings) -> str:
    """Why ``b`` cannot follow ``a`` physically (check 6; "" when it can)."""
    dt = min(b.t - a.t, s.jump_horizon)
    A, B = a.meas, b.meas
    a_max, al_max = s.max_base_acceleration, s.max_base_angular_acceleration
    (pa0, pa1, pa2), (va0, va1, va2) = A.p.tolist(), A.v.tolist()
    (pb0, pb1, pb2), (vb0, vb1, vb2) = B.p.tolist(), B.v.tolist()
    if _norm3(pb0 - pa0 - va0 * dt, pb1 - pa1 - va1 * dt, pb2 - pa2 - va2 * dt) > s.noise_pos + 0.5 * a_max * dt * dt:
        return "jump_position"
    if _norm3(vb0 - va0, vb1 - va1, vb2 - va2) > s.noise_vel + a_max * dt:
        return "jump_velocity"
    (wa0, wa1, wa2), (wb0, wb1, wb2) = A.gyro.tolist(), B.gyro.tolist()
    turn = rotation_angle(A.R, B.R)  # |Log(R_aᵀ R_b)| [rad]
    if turn > s.noise_rot + _norm3(wa0, wa1, wa2) * dt + 0.5 * al_max * dt * dt:
        return "jump_attitude"
    if _norm3(wb0 - wa0, wb1 - wa1, wb2 - wa2) > s.noise_gyro + al_max * dt:
        return "jump_rate"
    (qa0, qa1, qa2), (qb0, qb1, qb2) = A.q.tolist(), B.q.tolist()
    if max(abs(qb0 - qa0), abs(qb1 - qa1), abs(qb2 - qa2)) > s.noise_servo + s.max_servo_rate * dt:
        return "jump_servo"
    return ""


@dataclass
class AerialVerdict:
    """What the gate decided for one frame.

    ``reason``: "" (accepted), the rejection reason, or ``recovering`` (a consistent frame held in the
    safe state); ``detail``: a readable why; ``safe_state``: the gate is in the safe state after this
    frame; ``recovered``: this frame ends the safe state (the controller re-initialises from it)."""

    reason: str
    detail: str = ""
    frame: Frame | None = None
    safe_state: bool = False
    recovered: bool = False


class AerialGate:
    """The per-frame decision and the lock-out rule of the module docstring.

    Args:
        settings: the gate's limits.
        servo_range: (q_min, q_max) of the delta servos [rad].
    """

    def __init__(self, settings: AerialGateSettings, servo_range: tuple[float, float]) -> None:
        self.settings = settings
        self.servo_range = (float(servo_range[0]), float(servo_range[1]))
        self._kernel: FastFunction | None = None  # the compiled common case (prepare_compiled, or its first use)
        self.reset()

    def __repr__(self) -> str:
        return f"AerialGate(rejects={self.rejects}, safe_state={self.safe_state})"

    def prepare_compiled(self) -> None:
        """Build (or load from the cache) the compiled test of the common case now, so that no cycle
        pays for it."""
        if self._kernel is None:
            self._kernel = gate_kernel(self.settings, *self.servo_range)

    def reset(self) -> None:
        """Forget every frame (a fresh trial: the plant clock may restart)."""
        self.last: Frame | None = None  # last accepted frame
        self.newest: float | None = None  # newest time stamp received that passed check 5 [s]
        self.rejects = 0  # consecutive rejects
        self.safe_state = False
        self.chain: list[Frame] = []  # consecutive consistent frames in the safe state

    def screen(self, m: Any) -> tuple[str, str, Frame | None]:
        """Checks 1–4, which need no history: ``("", "", frame)`` or ``(reason, detail, None)``."""
        reason, detail, meas = parse_measurement(m)
        if meas is None:
            return reason, detail, None
        reason = rotation_problem(meas.R, self.settings.rotation_tol)
        if reason:
            return reason, f"measured attitude is not a rotation ({reason})", None
        s = self.settings
        problem = servo_reading_problem(meas, *self.servo_range, s.servo_margin, s.max_servo_rate)
        if problem is not None:
            return ("servo_rate" if problem.startswith("servo rates") else "servo_outside_range"), problem, None
        return "", "", Frame(meas)

    def check(self, m: Any) -> AerialVerdict:
        """Decide on the measurement ``m`` (an :class:`~qpsoft.interface.AerialMeasurement`)."""
        if self.last is not None and not self.safe_state:
            frame = self._accept_fast(m, self.last)
            if frame is not None:  # what the checks below decide for it, in one compiled test
                self.newest = frame.t
                self.last, self.rejects = frame, 0
                return AerialVerdict("", "", frame)
        reason, detail, frame = self.screen(m)
        if frame is None:
            self._note_time(m)
            return self._reject(reason, detail)
        if self.safe_state:
            return self._recover(frame)
        reason = order_problem(frame.t, self.newest, self.settings.jump_horizon)
        if reason:
            return self._reject(reason, f"time stamp {frame.t:.6f} s after {self.newest:.6f} s ({reason})")
        self.newest = frame.t
        if self.last is not None:
            reason = jump_problem(self.last, frame, self.settings)
            if reason:
                return self._reject(reason, f"{reason.replace('_', ' ')} beyond the physical bound since "
                                            f"{self.last.t:.6f} s")
        self.last, self.rejects = frame, 0
        return AerialVerdict("", "", frame)

    def _accept_fast(self, m: Any, last: Frame) -> Frame | None:
        """``m`` as an accepted frame where :mod:`.gate_kernel`'s test passes (a float-stamped
        :class:`AerialMeasurement` of float64 fields of their shapes, later than the newest stamp by
        at most the horizon, inside every bound of checks 2–4 and 6 with its margin), else None: the
        float checks then decide."""
        if type(m) is not AerialMeasurement or type(m.t) is not float or self.newest is None:
            return None
        t, newest, horizon = m.t, self.newest, self.settings.jump_horizon
        if not (t > newest and t - newest <= horizon):  # check 5 (order_problem is "")
            return None
        R, p, v, w, q, a, qd = m.R, m.p, m.v, m.gyro, m.q, m.accel, m.qd
        nd = np.ndarray  # float64 arrays carrying numpy's own descriptor (the others: the float checks)
        if not (type(R) is nd and type(p) is nd and type(v) is nd and type(w) is nd and type(q) is nd
                and type(a) is nd and type(qd) is nd):
            return None
        if not (R.dtype is _F64 and p.dtype is _F64 and v.dtype is _F64 and w.dtype is _F64 and q.dtype is _F64
                and a.dtype is _F64 and qd.dtype is _F64):
            return None
        if not (R.shape == (3, 3) and p.shape == v.shape == w.shape == q.shape == a.shape == qd.shape == (3,)):
            return None
        kernel = self._kernel
        if kernel is None:
            kernel = self._kernel = gate_kernel(self.settings, *self.servo_range)
        A = last.meas
        np.concatenate((R.reshape(9), p, v, w, q, a, qd, A.R.reshape(9), A.p, A.v, A.gyro, A.q), out=kernel.input[:48])
        kernel.input[48] = min(t - last.t, horizon)  # jump_problem's Δt
        return Frame(m) if kernel.evaluate()[0] == 1.0 else None

    def _reject(self, reason: str, detail: str) -> AerialVerdict:
        """Count a reject; the safe state starts at the limit, and a reject breaks its chain."""
        self.rejects += 1
        self.safe_state = self.safe_state or self.rejects >= self.settings.reject_limit
        if self.safe_state:
            self.chain.clear()
        return AerialVerdict(reason, detail, safe_state=self.safe_state)

    def _note_time(self, m: Any) -> None:
        """Remember the finite stamp of a frame that failed checks 1–4 if it may follow the newest."""
        try:
            t = _time_stamp(m.t)
        except (AttributeError, InputError):
            return
        if math.isfinite(t) and not order_problem(t, self.newest, self.settings.jump_horizon):
            self.newest = t

    def _recover(self, frame: Frame) -> AerialVerdict:
        """Safe state: extend or restart the chain of consistent frames; leave after enough."""
        prev = self.chain[-1] if self.chain else None
        if prev is not None and (order_problem(frame.t, prev.t, self.settings.jump_horizon)
                                 or jump_problem(prev, frame, self.settings)):
            self.chain.clear()
        self.chain.append(frame)
        if len(self.chain) < self.settings.recover_frames:
            return AerialVerdict("recovering", f"consistent frame {len(self.chain)} of "
                                               f"{self.settings.recover_frames} in the safe state", safe_state=True)
        self.chain.clear()
        self.safe_state = False
        self.last, self.rejects, self.newest = frame, 0, frame.t
        return AerialVerdict("", "", frame, recovered=True)
