"""System A controller settings (seed 001, Sec. III) from ``models/delta_omav_control.yaml``."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import InputError, ModelFileError
from ...params import Bound, ModelReader, check_fields, model_path
from ...solvers import parse_method

CONTROL_FILE = "delta_omav_control.yaml"
ROBOT_FILE = "delta_omav.yaml"
COMPENSATION_MODES = ("none", "static", "measured", "reference")
ALLOCATION_KINDS = ("pinv", "qp")
ARM_MODELS = ("simplified", "complete")
SCHEMES = ("decoupled", "whole_body")

# Physical ranges of the settings, shared by the file loader and every override: wide enough for any
# aerial manipulator of this size, narrow enough that a unit slip (Hz for rad/s, mm for m) falls out.
AERIAL_CONTROL_BOUNDS: dict[str, Bound] = {
    "rate_hz": Bound.positive(5000.0),  # faster than any servo bus or state estimator
    "kp": Bound(0.0, 1e4),  # [1/s²]: ω_n ≤ 100 rad/s
    "kd": Bound(0.0, 1e3),  # [1/s]
    "ki": Bound(0.0, 1e5),  # [1/s³]
    "integral_limit": Bound(0.0, 1e3),  # [m/s², rad/s²]
    "nominal_point": Bound(-1.0, 1.0),  # [m] inside a 1 m arm's reach
    "kp_velocity": Bound(0.0, 1e3),  # [1/s]
    "projection_iterations": Bound(1.0, 200.0, integer=True),
    "accel_cutoff_hz": Bound.positive(2500.0),  # below Nyquist of the fastest rate, checked below too
}


@dataclass(frozen=True)
class AerialControlParams:
    """Controller settings (SI) from ``models/delta_omav_control.yaml``.

    Attributes:
        rate_hz: control rate [Hz].
        kp, kd, ki: (6,) PID gains of Eq. (11) for [position; attitude] [1/s², 1/s, 1/s³].
        integral_limit: (6,) largest |K_I ∫e| per axis [m/s², rad/s²] (anti-windup).
        nominal_point: EE point in F_D [m] the fixed arm holds and the base references are built around.
        kp_velocity: (3,) K_P^D of Eq. (7) [1/s].
        projection_iterations: bisection steps when an EE target leaves the workspace.
        accel_cutoff_hz: low-pass cutoff of the estimated accelerations [Hz].
        compensation: one of :data:`COMPENSATION_MODES`.
        arm_model: body set for δ (``simplified`` or ``complete``).
        allocation: the base allocation, ``pinv`` or ``qp:<solver>`` (any installed qpsolvers name).
        tilt_rate_limit: also keep each tilt within its rate limit of the last command in the QP.
        scheme: ``decoupled`` (the paper: arm by Eq. 6-8, base by Eq. 10-13, then the allocation) or
            ``whole_body`` (one QP over base, arm and unit forces, :mod:`.whole_body`).
    """

    rate_hz: float
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    integral_limit: np.ndarray
    nominal_point: np.ndarray
    kp_velocity: np.ndarray
    projection_iterations: int
    accel_cutoff_hz: float
    compensation: str = "measured"
    arm_model: str = "simplified"
    allocation: str = "qp:daqp"
    tilt_rate_limit: bool = False
    scheme: str = "decoupled"

    def __post_init__(self) -> None:
        if not isinstance(self.tilt_rate_limit, bool):
            raise InputError(f"tilt_rate_limit must be True or False, got {self.tilt_rate_limit!r}")
        check_fields(self, AERIAL_CONTROL_BOUNDS)
        for name, n in (("kp", 6), ("kd", 6), ("ki", 6), ("integral_limit", 6), ("nominal_point", 3),
                        ("kp_velocity", 3)):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,) or not np.all(np.isfinite(a)):
                raise InputError(f"{name} must be a finite ({n},) array, got {a}")
            if name != "nominal_point" and np.any(a < 0):
                raise InputError(f"{name} must be >= 0, got {a}")
            object.__setattr__(self, name, a)
        if self.compensation not in COMPENSATION_MODES:
            raise InputError(f"unknown compensation '{self.compensation}'; choose one of {COMPENSATION_MODES}")
        if self.scheme not in SCHEMES:
            raise InputError(f"unknown control scheme '{self.scheme}'; choose one of {SCHEMES}")
        if self.arm_model not in ARM_MODELS:
            raise InputError(f"unknown arm model '{self.arm_model}'; choose 'simplified' or 'complete'")
        if not self.rate_hz > 0:
            raise InputError(f"rate_hz must be > 0, got {self.rate_hz}")
        if not 0 < self.accel_cutoff_hz < 0.5 * self.rate_hz:
            raise InputError(f"accel_cutoff_hz must lie in (0, {0.5 * self.rate_hz}) Hz, got {self.accel_cutoff_hz}")
        # the one method spelling; the solver is checked as installed here, before any cycle runs
        method = parse_method(self.allocation, ALLOCATION_KINDS, "base allocation")
        object.__setattr__(self, "allocation", str(method))

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.rate_hz

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None, **overrides: Any) -> AerialControlParams:
        """Settings of a control file (default: the packaged one); keyword arguments override fields.

        Raises:
            ModelFileError: a key is missing or malformed, or (without overrides) a setting is invalid.
            InputError: an override is invalid.
            UnknownSolverError: the allocation names a QP solver that is not installed.
        """
        m = ModelReader(model_path(CONTROL_FILE) if path is None else path)
        kw = _read_fields(m)
        if overrides:
            kw.update(overrides)
            return cls(**kw)
        try:
            return cls(**kw)
        except InputError as exc:
            raise ModelFileError(m.path, "compensation/allocation/estimation", str(exc)) from exc


def _read_fields(m: ModelReader) -> dict[str, Any]:
    """The :class:`AerialControlParams` fields as written in the control file (validated by the class)."""
    lin, ang = (m.scalar(f"base.integral_limit_{k}", positive=True) for k in ("linear_m_s2", "angular_rad_s2"))

    def gains(kind: str, unit: str) -> np.ndarray:
        return np.concatenate([m.array(f"base.{kind}_position_{unit}", shape=(3,), lo=0.0),
                               m.array(f"base.{kind}_attitude_{unit}", shape=(3,), lo=0.0)])

    flag = m._node("allocation.tilt_rate_limit")
    if not isinstance(flag, bool):
        raise ModelFileError(m.path, "allocation.tilt_rate_limit", "expected true or false")
    return dict(
        rate_hz=m.scalar("rate_hz", positive=True),
        kp=gains("kp", "s2"), kd=gains("kd", "s"), ki=gains("ki", "s3"),
        integral_limit=np.array([lin] * 3 + [ang] * 3),
        nominal_point=m.array("arm.nominal_point_m", shape=(3,)),
        kp_velocity=m.array("arm.kp_velocity_mode_s", shape=(3,), lo=0.0),
        projection_iterations=m.integer("arm.projection_iterations", lo=1, hi=200),
        accel_cutoff_hz=m.scalar("estimation.accel_cutoff_hz", positive=True),
        compensation=m.text("compensation.mode"), arm_model=m.text("compensation.model"),
        allocation=m.text("allocation.method"), tilt_rate_limit=flag, scheme=m.text("scheme"),
    )
