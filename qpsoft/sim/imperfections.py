"""What makes the simulated System A vehicle as imperfect as a flying one, read from the
``imperfections`` section of ``models/delta_omav.yaml`` (every value tagged there) and fixed before
any run:

* ``turbulence``: mean wind plus MIL-F-8785C Dryden gusts, as drag on the base (:mod:`.turbulence`);
* ``latency``: each estimate channel is the truth of a few plant steps ago (:mod:`.estimator`);
* ``drift``: the IMU biases wander as random walks;
* ``scatter``: each rotor's thrust coefficient differs from the nominal one the controller uses,
  drawn once per vehicle from its own seed;
* ``vibration``: rotor-imbalance vibration at each rotor's speed reaches the IMU;
* ``backlash``: each tilt unit's output turns only after its servo horn crosses a dead band.

Each part can be switched off (:meth:`Imperfections.without`), all at once with :meth:`Imperfections.none`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..params import ModelReader, model_path
from .estimator import BiasDrift, EstimatorLatency
from .turbulence import DrydenParams

MODEL_FILE = "delta_omav.yaml"
PARTS = ("turbulence", "latency", "drift", "scatter", "vibration", "backlash")


@dataclass(frozen=True)
class Imperfections:
    """The vehicle's imperfections (SI); a part that is off is ``None`` or zero.

    Attributes:
        turbulence: Dryden gusts and drag, or None for still air.
        latency: age of each estimate channel [s].
        drift: IMU bias random-walk densities.
        thrust_scatter: relative standard deviation of the rotors' thrust coefficients.
        vibration_accel, vibration_gyro: per-rotor vibration amplitude at hover speed [m/s², rad/s].
        backlash: total dead band of each tilt unit [rad].
        vehicle_seed: seed of the per-vehicle draws (thrust scatter, vibration directions and phases).
    """

    turbulence: DrydenParams | None = None
    latency: EstimatorLatency = EstimatorLatency()
    drift: BiasDrift = BiasDrift()
    thrust_scatter: float = 0.0
    vibration_accel: float = 0.0
    vibration_gyro: float = 0.0
    backlash: float = 0.0
    vehicle_seed: int = 0

    def __post_init__(self) -> None:
        if not 0.0 <= self.thrust_scatter < 0.2:
            raise InputError(f"thrust_scatter must lie in [0, 0.2), got {self.thrust_scatter}")
        if not 0.0 <= self.backlash < 0.2:
            raise InputError(f"tilt backlash must lie in [0, 0.2) rad, got {self.backlash}")
        if self.vibration_accel < 0 or self.vibration_gyro < 0:
            raise InputError("vibration amplitudes must be >= 0")

    @classmethod
    def none(cls) -> Imperfections:
        """A perfect vehicle: still air, the estimate is the current truth plus white noise only."""
        return cls()

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> Imperfections:
        """Every part on, as the model file states it."""
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        k = "imperfections."
        turb = DrydenParams.low_altitude(
            m.scalar(k + "turbulence_altitude_m", lo=0.0, hi=300.0), m.scalar(k + "turbulence_w20_m_s", lo=0.0, hi=30.0),
            m.scalar(k + "mean_wind_m_s", positive=True, hi=30.0), np.radians(m.scalar(k + "wind_heading_deg", lo=-360.0, hi=360.0)),
            m.scalar(k + "drag_area_m2", lo=0.0, hi=2.0), m.scalar(k + "air_density_kg_m3", positive=True, hi=2.0))
        latency = EstimatorLatency(*(m.scalar(k + f"latency_{c}_s", lo=0.0, hi=0.5) for c in ("pose", "imu", "servo")))
        drift = BiasDrift(m.scalar(k + "gyro_bias_walk_rad_s_rt_s", lo=0.0, hi=0.1),
                          m.scalar(k + "accel_bias_walk_m_s2_rt_s", lo=0.0, hi=1.0))
        return cls(turb, latency, drift, m.scalar(k + "thrust_scatter", lo=0.0, hi=0.19),
                   m.scalar(k + "vibration_accel_m_s2", lo=0.0, hi=20.0), m.scalar(k + "vibration_gyro_rad_s", lo=0.0, hi=2.0),
                   np.radians(m.scalar(k + "tilt_backlash_deg", lo=0.0, hi=10.0)),
                   m.integer(k + "vehicle_seed", lo=0.0, hi=2.0 ** 31))

    def without(self, *parts: str) -> Imperfections:
        """The same vehicle with the named parts (of :data:`PARTS`) switched off."""
        unknown = set(parts) - set(PARTS)
        if unknown:
            raise InputError(f"unknown imperfection(s) {sorted(unknown)}; choose from {PARTS}")
        off = {"turbulence": {"turbulence": None}, "latency": {"latency": EstimatorLatency()},
               "drift": {"drift": BiasDrift()}, "scatter": {"thrust_scatter": 0.0},
               "vibration": {"vibration_accel": 0.0, "vibration_gyro": 0.0}, "backlash": {"backlash": 0.0}}
        kw: dict = {}
        for p in parts:
            kw.update(off[p])
        return replace(self, **kw)

    def active(self) -> tuple[str, ...]:
        """The parts that are on."""
        on = {"turbulence": self.turbulence is not None, "latency": any(v > 0 for v in
              (self.latency.pose, self.latency.imu, self.latency.servo)),
              "drift": self.drift.gyro > 0 or self.drift.accel > 0, "scatter": self.thrust_scatter > 0,
              "vibration": self.vibration_accel > 0 or self.vibration_gyro > 0, "backlash": self.backlash > 0}
        return tuple(p for p in PARTS if on[p])

    def thrust_scale(self) -> np.ndarray:
        """(12,) factors on the nominal thrust coefficient, upper rotors then lower, drawn from the
        vehicle seed (the same vehicle every time); clipped at ±3 σ."""
        e = np.random.default_rng([self.vehicle_seed, 1]).standard_normal(12)
        return 1.0 + self.thrust_scatter * np.clip(e, -3.0, 3.0)

    def vibration_rng(self) -> np.random.Generator:
        """The generator of this vehicle's vibration directions and phases."""
        return np.random.default_rng([self.vehicle_seed, 2])
