"""System S model data: the configuration layout and the parameters of the HPN arm and the PRA.

Seed 000, Table I and Sec. III. The configuration ordering (public API)::

    q = [θ_rot, q¹, q², q³, q⁴] ∈ R²¹,   qⁱ = [d1, θx, θy, θz, d2]   (m, rad)

:func:`load_hpn_params` reads ``models/hpn_arm.yaml`` and the actuation-Jacobian file it names into
SI dataclasses: :class:`HPNParams` (geometry, stiffness, chamber limits), :class:`PRAParams`
(the rotary actuator) and :class:`ActuationSlopes` (the nonzero entries of J_a, Eq. 8).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ModelFileError
from ..params import ModelReader, model_path

N_SEG = 4
Q_PER_SEG = 5
NQ = 1 + Q_PER_SEG * N_SEG  # 21
NQ_ARM = Q_PER_SEG * N_SEG  # 20
TORSION_IDX = np.array([1 + Q_PER_SEG * i + 3 for i in range(N_SEG)])  # 0-based 4, 9, 14, 19
TORSION_IDX_ARM = TORSION_IDX - 1
COORDINATE_NAMES = ["theta_rot"] + [f"seg{i + 1} {c}" for i in range(N_SEG)
                                    for c in ("d1", "θx", "θy", "θz", "d2")]
BAR = 1e5  # Pa
MPA = 1e6  # Pa


@dataclass(frozen=True)
class PRAParams:
    """Pneumatic rotary actuator (Festo DRVS-32-270-P) as the controller sees it (SI)."""

    stroke: tuple[float, float]  # [rad] end stops of θ_rot
    k_tau: float  # [N·m/Pa] torque per differential pressure
    p_min: float  # [Pa] chamber pressure range
    p_max: float
    bias: float  # [Pa] bias pressure p_b of Eq. (14)


@dataclass(frozen=True)
class ActuationSlopes:
    """Nonzero entries of J_a (Eq. 8) per segment, SI."""

    dtheta_x_dPx: np.ndarray  # [rad/Pa] (4,)
    dtheta_y_dPy: np.ndarray  # [rad/Pa]
    dd1_dPz: np.ndarray  # [m/Pa]
    dd2_dPz: np.ndarray  # [m/Pa]


@dataclass(frozen=True)
class HPNParams:
    """Geometry, limits and stiffness of the HPN arm (Table I) in SI units."""

    length: np.ndarray  # [m] undeformed segment lengths (4,)
    elongation: np.ndarray  # [-] elongation ratio at full common pressure (4,)
    max_bending: np.ndarray  # [rad] (4,)
    k_bend: np.ndarray  # [N·m/rad] bending stiffness at the reference pressure (4,)
    k_torsion: np.ndarray  # [N·m/rad] torsional stiffness at the reference pressure (4,)
    d1_fraction: float  # [-] fraction of the segment length before the spherical joint
    chamber_azimuth: np.ndarray  # [rad] (4,)
    p_min: float  # [Pa] chamber pressure range
    p_max: float
    p_rate_max: float  # [Pa/s]
    p_stiffness_ref: float  # [Pa]
    pra: PRAParams
    slopes: ActuationSlopes
    initial_user_pose: np.ndarray  # [mm, deg] (6,)
    control_period: float  # [s]
    source: str = ""  # file it was loaded from

    @property
    def d1_rest(self) -> np.ndarray:
        return self.length * self.d1_fraction

    @property
    def d2_rest(self) -> np.ndarray:
        return self.length * (1.0 - self.d1_fraction)


def _slopes(ja: ModelReader, s: tuple[int]) -> ActuationSlopes:
    """J_a entries (Eq. 8). A slope ≤ 0 turns the controller's pressure map around; the ranges
    bracket the Fig. 5 slopes (~20 deg/bar, ~10 mm/bar) so radians or metres per bar are caught."""
    angle, stretch = {"lo": 0.5, "hi": 200.0, "positive": True}, {"lo": 0.05, "hi": 200.0, "positive": True}
    return ActuationSlopes(
        dtheta_x_dPx=np.radians(ja.array("dtheta_x_dPx_deg_per_bar", s, **angle)) / BAR,
        dtheta_y_dPy=np.radians(ja.array("dtheta_y_dPy_deg_per_bar", s, **angle)) / BAR,
        dd1_dPz=ja.array("dd1_dPz_mm_per_bar", s, **stretch) * 1e-3 / BAR,
        dd2_dPz=ja.array("dd2_dPz_mm_per_bar", s, **stretch) * 1e-3 / BAR,
    )


def _pra(r: ModelReader) -> PRAParams:
    """The rotary actuator; pressures in MPa up to 2 MPa (a bar or Pa value falls outside)."""
    stroke = np.radians(r.array("pra.stroke_deg", (2,), lo=-360.0, hi=360.0))
    if not stroke[0] < stroke[1]:
        raise ModelFileError(r.path, "pra.stroke_deg", f"must be increasing, got {np.degrees(stroke).tolist()}")
    pra = PRAParams(
        stroke=(float(stroke[0]), float(stroke[1])),
        k_tau=(r.scalar("pra.torque_Nm", positive=True, hi=1000.0)
               / (r.scalar("pra.torque_pressure_MPa", positive=True, hi=2.0) * MPA)),
        p_min=r.scalar("pra.p_min_MPa", lo=0.0, hi=2.0) * MPA,
        p_max=r.scalar("pra.p_max_MPa", positive=True, hi=2.0) * MPA,
        bias=r.scalar("pra.bias_MPa", lo=0.0, hi=2.0) * MPA,
    )
    if not pra.p_min < pra.p_max:
        raise ModelFileError(r.path, "pra.p_min_MPa", "must be below pra.p_max_MPa")
    if not pra.p_min <= pra.bias <= pra.p_max:
        raise ModelFileError(r.path, "pra.bias_MPa", "must lie inside [pra.p_min_MPa, pra.p_max_MPa]")
    return pra


def _chamber_range(r: ModelReader) -> tuple[float, float]:
    """[p_min, p_max] in Pa from bar (≤ 10 bar: soft airbags; a Pa or kPa value falls outside)."""
    p_min = r.scalar("chambers.p_min_bar", lo=0.0, hi=10.0) * BAR
    p_max = r.scalar("chambers.p_max_bar", positive=True, hi=10.0) * BAR
    if not p_min < p_max:
        raise ModelFileError(r.path, "chambers.p_min_bar", "must be below chambers.p_max_bar")
    return p_min, p_max


def load_hpn_params(path: str | Path | None = None) -> HPNParams:
    """Load ``models/hpn_arm.yaml`` (or ``path``) and its actuation-Jacobian file into SI dataclasses.

    Every value is checked against the physical range of its key; a value outside it, a cross-field
    inconsistency or a segment count other than 4 raises :class:`ModelFileError` with file and key.
    """
    path = Path(path) if path is not None else model_path("hpn_arm.yaml")
    r = ModelReader(path)
    n = r.integer("segments.count", lo=1)
    if n != N_SEG:
        raise ModelFileError(path, "segments.count", f"is {n}; this model is built for {N_SEG} segments")
    s = (N_SEG,)
    slopes = _slopes(ModelReader(path.parent / r.text("actuation_jacobian_file")), s)
    p_min, p_max = _chamber_range(r)
    p_stiffness_ref = r.scalar("chambers.stiffness_reference_bar", positive=True, hi=10.0) * BAR
    if not p_min <= p_stiffness_ref <= p_max:
        raise ModelFileError(path, "chambers.stiffness_reference_bar", "must lie inside [p_min_bar, p_max_bar]")
    return HPNParams(
        length=r.array("segments.length_cm", s, lo=1.0, hi=100.0) * 1e-2,
        elongation=r.array("segments.elongation_ratio_pct", s, lo=0.0, hi=300.0) * 1e-2,
        max_bending=np.radians(r.array("segments.max_bending_deg", s, lo=1.0, hi=180.0)),
        # N·m/deg: ≤ 5 (bending) and ≤ 50 (torsion) for a hand-sized soft segment; N·m/rad falls above
        k_bend=np.degrees(r.array("segments.bending_stiffness_Nm_per_deg", s, positive=True, hi=5.0)),
        k_torsion=np.degrees(r.array("segments.torsional_stiffness_Nm_per_deg", s, positive=True, hi=50.0)),
        d1_fraction=r.scalar("segments.d1_fraction", lo=0.0, hi=1.0),
        chamber_azimuth=np.radians(r.array("chambers.azimuth_deg", s, lo=-360.0, hi=360.0)),
        p_min=p_min,
        p_max=p_max,
        p_rate_max=r.scalar("chambers.p_rate_max_bar_per_s", positive=True, hi=1000.0) * BAR,
        p_stiffness_ref=p_stiffness_ref,
        pra=_pra(r),
        slopes=slopes,
        initial_user_pose=r.array("initial_pose.user_pose_mm_deg", (6,), lo=-2000.0, hi=2000.0),
        control_period=r.scalar("control.period_s", lo=1e-4, hi=10.0),
        source=str(path),
    )
