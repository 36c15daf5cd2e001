"""Controller settings for System S, loaded from ``models/hpn_control.yaml`` (tagged, SI inside)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import ModelReader, model_path

MPA = 1e6


@dataclass(frozen=True)
class IterativeSettings:
    """Small-step pseudoinverse iteration (Sec. IV-A/B): Δq = α J⁺ ξ until ‖ξ‖ is below the thresholds."""

    step_size: float  # α [-]
    tol_pos: float  # [m]
    tol_rot: float  # [rad]
    max_iters: int
    damping: float  # Tikhonov λ² of J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹


@dataclass(frozen=True)
class PBKSSettings:
    k_min: float  # Alg. 1
    eps_phi: float  # [rad]
    eps_theta: float  # [rad]
    step_size: float  # α of the real-time phase projection
    max_iters: int
    rho_min: float  # [m]


@dataclass(frozen=True)
class ControlParams:
    """Everything the four presets share: period, iteration settings, PBKS, gains (SI)."""

    period: float  # [s]
    estimation: IterativeSettings
    ik: IterativeSettings
    rotation_weight: float  # [m/rad] orientation weight in bounded IK
    ik_regularization: float
    pbks: PBKSSettings
    arm_kp: np.ndarray  # (6,) Eq. (11)
    arm_ki: np.ndarray
    arm_kd: np.ndarray
    arm_max_step_pos: float  # [m] per cycle
    arm_max_step_rot: float  # [rad] per cycle
    pra_kp: float  # [Pa/rad] Eq. (13)
    pra_ki: float
    pra_kd: float
    pra_friction_ff: float  # [N·m] friction feed-forward (0: off), beyond the paper
    pra_friction_band: float  # [rad] error over which the feed-forward fades in (tanh)
    pra_handoff: float  # [rad] PRA goal increments below this are handed to the arm (0: off)
    pra_slip_threshold: float  # [rad] per-cycle motion that counts as breaking free (0: off)
    pra_slip_lookahead: float  # [cycles] release only if the reference is this few cycles away
    source: str = ""


def _iterative(r: ModelReader, key: str) -> IterativeSettings:
    return IterativeSettings(
        step_size=r.scalar(f"{key}.step_size", positive=True, hi=1.0),
        tol_pos=r.scalar(f"{key}.tol_pos_mm", positive=True) * 1e-3,
        tol_rot=np.radians(r.scalar(f"{key}.tol_rot_deg", positive=True)),
        max_iters=int(r.scalar(f"{key}.max_iters", lo=1)),
        damping=r.scalar(f"{key}.damping", lo=0.0),
    )


def load_control_params(path: str | Path | None = None) -> ControlParams:
    """Load the controller settings (``None``: the packaged ``models/hpn_control.yaml``)."""
    path = Path(path) if path is not None else model_path("hpn_control.yaml")
    r = ModelReader(path)
    return ControlParams(
        period=r.scalar("period_s", positive=True),
        estimation=_iterative(r, "estimation"),
        ik=_iterative(r, "global_ik"),
        rotation_weight=r.scalar("global_ik.rotation_weight_m_per_rad", positive=True),
        ik_regularization=r.scalar("global_ik.regularization", lo=0.0),
        pbks=PBKSSettings(
            k_min=r.scalar("pbks.k_min", positive=True, hi=1.0),
            eps_phi=np.radians(r.scalar("pbks.eps_phi_deg", positive=True)),
            eps_theta=np.radians(r.scalar("pbks.eps_theta_deg", positive=True)),
            step_size=r.scalar("pbks.step_size", positive=True, hi=1.0),
            max_iters=int(r.scalar("pbks.max_iters", lo=1)),
            rho_min=r.scalar("pbks.rho_min_mm", lo=0.0) * 1e-3,
        ),
        arm_kp=r.array("arm.kp", (6,), lo=0.0),
        arm_ki=r.array("arm.ki", (6,), lo=0.0),
        arm_kd=r.array("arm.kd", (6,), lo=0.0),
        arm_max_step_pos=r.scalar("arm.max_step_mm", positive=True) * 1e-3,
        arm_max_step_rot=np.radians(r.scalar("arm.max_step_deg", positive=True)),
        pra_kp=r.scalar("pra.kp", lo=0.0) * MPA,
        pra_ki=r.scalar("pra.ki", lo=0.0) * MPA,
        pra_kd=r.scalar("pra.kd", lo=0.0) * MPA,
        pra_friction_ff=r.scalar("pra.friction_feedforward_Nm", lo=0.0),
        pra_friction_band=np.radians(r.scalar("pra.friction_band_deg", positive=True)),
        pra_handoff=np.radians(r.scalar("pra.handoff_deg", lo=0.0)),
        pra_slip_threshold=np.radians(r.scalar("pra.slip_release_threshold_deg", lo=0.0)),
        pra_slip_lookahead=r.scalar("pra.slip_release_lookahead_cycles", positive=True),
        source=str(path),
    )
