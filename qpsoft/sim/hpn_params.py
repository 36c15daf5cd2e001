"""System S plant parameters (SI): the plant-only arm constants and the sections of
``models/hpn_plant.yaml`` (arm, PRA, valves, motion capture), and overrides by name."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ModelFileError
from ..params import ModelReader, model_path
from ..robots.hpn import BAR, HPNParams, load_hpn_params
from .mocap import MocapParams
from .pra import PRAPlantParams
from .valves import ValveParams


@dataclass(frozen=True)
class ArmPlantParams:
    """Plant-only arm parameters (SI); geometry and Table I come from :class:`HPNParams`.

    Attributes:
        sub_elements: m, sub-elements per segment (≥ 4).
        segment_mass: [kg] (n_seg,).
        segment_radius: [m] (n_seg,), for sub-element inertia.
        end_effector_mass: [kg]; end_effector_com: [m] along the tool axis.
        payload_com: [m] along the tool axis.
        axial_stiffness: [N/m] (n_seg,) at the reference pressure.
        stiffness_pressure_gain: c in k(p̄) = k_ref (1 + c (p̄ − p_ref)/p_ref).
        bending_saturation, extension_saturation: a in σ(u) = tanh(a u)/tanh(a).
        gravity: [m/s²] magnitude (0 disables gravity).
        gravity_direction: (3,) unit vector in the world frame.
        residual_tol: [N·m or N] Newton stops below this ‖∇U‖∞.
        newton_max_iterations: iteration cap.
    """

    sub_elements: int
    segment_mass: np.ndarray
    segment_radius: np.ndarray
    end_effector_mass: float
    end_effector_com: float
    payload_com: float
    axial_stiffness: np.ndarray
    stiffness_pressure_gain: float
    bending_saturation: float
    extension_saturation: float
    gravity: float
    gravity_direction: np.ndarray
    residual_tol: float
    newton_max_iterations: int


@dataclass(frozen=True)
class HPNPlantParams:
    """Everything the default and nominal plants need (SI)."""

    hpn: HPNParams
    arm: ArmPlantParams
    pra: PRAPlantParams
    valves: ValveParams
    mocap: MocapParams
    nominal_pra_stiffness: float  # [N·m/rad] static PRA map of the nominal plant
    arm_file: str = ""


def load_plant_params(path: str | Path | None = None) -> HPNPlantParams:
    """Load ``models/hpn_plant.yaml`` (or ``path``) and the arm file it names, in SI."""
    path = Path(path) if path is not None else model_path("hpn_plant.yaml")
    r = ModelReader(path)
    arm_path = path.parent / r.text("arm_file")
    hpn = load_hpn_params(arm_path)
    n = len(hpn.length)
    s = (n,)
    m = int(r.scalar("arm.sub_elements", lo=4))
    direction = r.array("arm.gravity_direction", (3,))
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        raise ModelFileError(path, "arm.gravity_direction", "must be a nonzero vector")
    gain = r.scalar("arm.stiffness_pressure_gain", lo=0.0, hi=0.99)
    arm = ArmPlantParams(
        sub_elements=m,
        segment_mass=r.array("arm.segment_mass_kg", s, positive=True),
        segment_radius=r.array("arm.segment_radius_mm", s, positive=True) * 1e-3,
        end_effector_mass=r.scalar("arm.end_effector_mass_kg", lo=0.0),
        end_effector_com=r.scalar("arm.end_effector_com_mm") * 1e-3,
        payload_com=r.scalar("arm.payload_com_mm") * 1e-3,
        axial_stiffness=r.array("arm.axial_stiffness_N_per_mm", s, positive=True) * 1e3,
        stiffness_pressure_gain=gain,
        bending_saturation=r.scalar("arm.bending_saturation", positive=True),
        extension_saturation=r.scalar("arm.extension_saturation", positive=True),
        gravity=r.scalar("arm.gravity_m_per_s2", lo=0.0),
        gravity_direction=direction / norm,
        residual_tol=r.scalar("arm.residual_tol_Nm", positive=True),
        newton_max_iterations=int(r.scalar("arm.newton_max_iterations", lo=1)),
    )
    breakaway = r.scalar("pra.breakaway_friction_Nm", lo=0.0)
    coulomb = r.scalar("pra.coulomb_friction_Nm", lo=0.0)
    if coulomb > breakaway:
        raise ModelFileError(path, "pra.breakaway_friction_Nm", "must be >= pra.coulomb_friction_Nm")
    pra = PRAPlantParams(
        displacement=hpn.pra.k_tau,  # vane: torque per pressure difference = displacement per radian
        stroke=hpn.pra.stroke,
        p_max=hpn.pra.p_max,
        rotor_inertia=r.scalar("pra.rotor_inertia_kg_m2", positive=True),
        dead_volume=r.scalar("pra.dead_volume_cm3", positive=True) * 1e-6,
        polytropic_index=r.scalar("pra.polytropic_index", lo=1.0, hi=1.4),
        fill_time_constant=r.scalar("pra.fill_time_constant_s", lo=0.0),
        coulomb_friction=coulomb,
        breakaway_friction=breakaway,
        viscous_friction=r.scalar("pra.viscous_friction_Nm_s_per_rad", lo=0.0),
        stick_velocity=r.scalar("pra.stick_velocity_rad_per_s", positive=True),
        p_atm=r.scalar("pra.atmospheric_pressure_kPa", positive=True) * 1e3,
    )
    valves = ValveParams(
        valve_time_constant=r.scalar("valves.time_constant_s", lo=0.0),
        arm_rate_limit=r.scalar("valves.arm_rate_limit_bar_per_s", positive=True) * BAR,
        pra_rate_limit=r.scalar("valves.pra_rate_limit_bar_per_s", positive=True) * BAR,
        integration_rate=r.scalar("valves.integration_rate_Hz", lo=600.0),
    )
    mocap = MocapParams(
        frame_rate=r.scalar("mocap.frame_rate_Hz", positive=True),
        position_noise_rms=r.scalar("mocap.position_noise_rms_mm", lo=0.0) * 1e-3,
        orientation_noise_rms=math.radians(r.scalar("mocap.orientation_noise_rms_deg", lo=0.0)),
        rotor_orientation_noise_rms=math.radians(r.scalar("mocap.rotor_orientation_noise_rms_deg", lo=0.0)),
        latency=r.scalar("mocap.latency_s", lo=0.0),
        dropout_probability=r.scalar("mocap.dropout_probability", lo=0.0, hi=1.0),
    )
    ratio = valves.integration_rate / mocap.frame_rate
    if abs(ratio - round(ratio)) > 1e-9:
        raise ModelFileError(path, "valves.integration_rate_Hz", "must be a multiple of mocap.frame_rate_Hz")
    return HPNPlantParams(
        hpn=hpn, arm=arm, pra=pra, valves=valves, mocap=mocap,
        nominal_pra_stiffness=r.scalar("nominal.pra_stiffness_Nm_per_rad", positive=True),
        arm_file=str(arm_path),
    )


def with_overrides(params: HPNPlantParams, **overrides: Any) -> HPNPlantParams:
    """Replace fields of the parameter sections by name (each name lives in exactly one section).

    Besides any field of :class:`ArmPlantParams`, :class:`PRAPlantParams`, :class:`ValveParams`,
    :class:`MocapParams` and ``nominal_pra_stiffness``, two switches are accepted:
    ``gravity=False`` (no gravity) and ``noise=False`` (noise-free motion capture).
    """
    sections = {"arm": params.arm, "pra": params.pra, "valves": params.valves, "mocap": params.mocap}
    changes: dict[str, dict[str, Any]] = {k: {} for k in sections}
    top: dict[str, Any] = {}
    for name, value in overrides.items():
        if name == "gravity" and isinstance(value, bool):
            changes["arm"]["gravity"] = params.arm.gravity if value else 0.0
            continue
        if name == "noise" and isinstance(value, bool):
            if not value:
                changes["mocap"].update(position_noise_rms=0.0, orientation_noise_rms=0.0,
                                        rotor_orientation_noise_rms=0.0)
            continue
        if name == "nominal_pra_stiffness":
            top[name] = float(value)
            continue
        owner = [k for k, sec in sections.items() if name in {f.name for f in fields(sec)}]
        if not owner:
            valid = sorted({f.name for sec in sections.values() for f in fields(sec)}
                           | {"gravity", "noise", "nominal_pra_stiffness"})
            raise InputError(f"unknown plant parameter '{name}'; valid names: {', '.join(valid)}")
        changes[owner[0]][name] = value
    new = {k: replace(sec, **changes[k]) if changes[k] else sec for k, sec in sections.items()}
    if new["arm"].sub_elements < 4:
        raise InputError("sub_elements must be >= 4")
    return replace(params, **new, **top)
