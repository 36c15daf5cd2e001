"""System S plant parameters (SI): the plant-only arm constants and the sections of
``models/hpn_plant.yaml`` (arm, PRA, valves, motion capture), and overrides by name.

:data:`PLANT_BOUNDS` holds the physical range of every field in SI. The loader checks each file
value against it after the unit conversion (a unit slip lands outside: :class:`ModelFileError` with
file and key) and :func:`with_overrides` checks each override against the same table
(:class:`InputError` naming the field); the cross-field checks are shared the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ModelFileError
from ..params import Bound, ModelReader, checked_field, model_path
from ..robots.hpn import BAR, HPNParams, load_hpn_params
from .chambers import ChamberPlantParams
from .honeycomb import HoneycombParams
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
        axial_stiffness: [N/m] (n_seg,) of the honeycomb (not raised by the pressure).
        stiffness_pressure_gain: c in the bending/torsional k(p̄) = k_ref (1 + c (p̄ − p_ref)/p_ref).
        bending_saturation, extension_saturation: hardening a of the cells (:func:`.honeycomb.hardening`).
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
    chambers: ChamberPlantParams
    honeycomb: HoneycombParams
    pra: PRAPlantParams
    valves: ValveParams
    mocap: MocapParams
    nominal_pra_stiffness: float  # [N·m/rad] static PRA map of the nominal plant
    arm_file: str = ""


PLANT_BOUNDS: dict[str, Bound] = {
    # arm [SI]
    "sub_elements": Bound(4, 64, integer=True),
    "segment_mass": Bound.positive(10.0),  # kg
    "segment_radius": Bound(1e-3, 0.5),  # m
    "end_effector_mass": Bound(0.0, 10.0),  # kg
    "end_effector_com": Bound(-1.0, 1.0),  # m
    "payload_com": Bound(-1.0, 1.0),  # m
    "axial_stiffness": Bound(100.0, 1e6),  # N/m
    "stiffness_pressure_gain": Bound(0.0, 0.99),  # keeps k(p̄) > 0 over the pressure range
    "bending_saturation": Bound.positive(10.0),
    "extension_saturation": Bound.positive(10.0),
    "gravity": Bound(0.0, 30.0),  # m/s²
    "gravity_direction": Bound(-1.0, 1.0),  # unit vector
    "residual_tol": Bound.positive(1e-2),  # N·m or N
    "newton_max_iterations": Bound(1, 10000, integer=True),
    # arm chambers [SI]
    "airbag_size": Bound(5e-3, 0.2),  # m
    "lever_arm": Bound(5e-3, 0.2),  # m
    "airbag_volume_fraction": Bound(0.05, 1.0),
    "airbag_compliance": Bound(0.0, 2.0),  # relative swell at p_max
    "tube_volume": Bound(0.0, 1e-3),  # m³
    "sonic_conductance": Bound(1e-11, 1e-6),  # m³/(s·Pa): 0.001 … 100 l/(s·bar)
    "critical_ratio": Bound(0.0, 0.53),  # ISO 6358 b; 0.528 is an ideal nozzle
    "fill_polytropic_index": Bound(1.0, 1.4),  # isothermal … adiabatic
    "temperature": Bound(200.0, 400.0),  # K
    # honeycomb [SI]
    "helix_angle": Bound(-0.2, 0.2),  # rad: within ±11°
    "bend_twist_coupling": Bound(-1.0, 1.0),  # rad/rad²
    "robot_seed": Bound(0, 2**32 - 1, integer=True),
    "azimuth_scatter": Bound(0.0, 0.2),  # rad
    "area_scatter": Bound(0.0, 0.3),
    "stiffness_scatter": Bound(0.0, 0.3),
    "helix_scatter": Bound(0.0, 0.1),  # rad
    "play_bending": Bound(0.0, 0.1),  # rad
    "play_elongation": Bound(0.0, 0.01),  # m
    "creep_ratio": Bound(0.0, 0.5),
    "creep_time_constant": Bound(0.0, 1e4),  # s
    # PRA [SI]
    "displacement": Bound.positive(1e-3),  # m³/rad
    "stroke": Bound(-2.0 * math.pi, 2.0 * math.pi),  # rad
    "p_max": Bound.positive(2e6),  # Pa
    "rotor_inertia": Bound.positive(1.0),  # kg·m²
    "dead_volume": Bound(1e-8, 1e-3),  # m³: 0.01 cm³ … 1 l
    "polytropic_index": Bound(1.0, 1.4),  # isothermal … adiabatic
    "fill_time_constant": Bound(0.0, 10.0),  # s
    "coulomb_friction": Bound(0.0, 100.0),  # N·m
    "breakaway_friction": Bound(0.0, 100.0),  # N·m
    "viscous_friction": Bound(0.0, 100.0),  # N·m·s/rad
    "stick_velocity": Bound.positive(1.0),  # rad/s
    "p_atm": Bound(5e4, 2e5),  # Pa, sea level to high altitude
    # valves [SI]; an override may also set a rate limit to inf (none)
    "valve_time_constant": Bound(0.0, 10.0),  # s
    "arm_rate_limit": Bound.positive(1e8),  # Pa/s: ≤ 1000 bar/s
    "pra_rate_limit": Bound.positive(1e8),  # Pa/s
    "integration_rate": Bound(600.0, 1e5),  # Hz: ≥ 600 resolves the PRA's pneumatic-spring mode
    # motion capture [SI]
    "frame_rate": Bound.positive(1000.0),  # Hz
    "position_noise_rms": Bound(0.0, 0.1),  # m
    "orientation_noise_rms": Bound(0.0, 0.5),  # rad
    "rotor_orientation_noise_rms": Bound(0.0, 0.5),  # rad
    "latency": Bound(0.0, 1.0),  # s
    "dropout_probability": Bound(0.0, 1.0),
    # nominal plant [SI]
    "nominal_pra_stiffness": Bound.positive(1e4),  # N·m/rad
}


_UNLIMITED = ("arm_rate_limit", "pra_rate_limit")


def _mm(x: Any) -> Any:
    return x * 1e-3


def _bar(x: Any) -> Any:
    return x * BAR


def _cross_field_problem(p: HPNPlantParams) -> tuple[str, str, str] | None:
    """(field, file key, problem) of the first inconsistency between fields; ``None`` if consistent."""
    if abs(float(np.linalg.norm(p.arm.gravity_direction)) - 1.0) > 1e-9:
        return "gravity_direction", "arm.gravity_direction", "must be a unit vector"
    if p.pra.coulomb_friction > p.pra.breakaway_friction:
        return "breakaway_friction", "pra.breakaway_friction_Nm", "must be >= pra.coulomb_friction_Nm"
    if not p.pra.stroke[0] < p.pra.stroke[1]:
        return "stroke", "pra.stroke_deg", "must be increasing"
    ratio = p.valves.integration_rate / p.mocap.frame_rate
    if abs(ratio - round(ratio)) > 1e-9:
        return "integration_rate", "valves.integration_rate_Hz", "must be a multiple of mocap.frame_rate_Hz"
    return None


def _arm_section(r: ModelReader, n: int) -> ArmPlantParams:
    s = (n,)
    b = PLANT_BOUNDS
    direction = r.array("arm.gravity_direction", (3,), lo=-1e3, hi=1e3)
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        raise ModelFileError(r.path, "arm.gravity_direction", "must be a nonzero vector")
    return ArmPlantParams(
        sub_elements=int(r.si("arm.sub_elements", b["sub_elements"])),
        segment_mass=r.si("arm.segment_mass_kg", b["segment_mass"], np.asarray, s),
        segment_radius=r.si("arm.segment_radius_mm", b["segment_radius"], _mm, s),
        end_effector_mass=r.si("arm.end_effector_mass_kg", b["end_effector_mass"]),
        end_effector_com=r.si("arm.end_effector_com_mm", b["end_effector_com"], _mm),
        payload_com=r.si("arm.payload_com_mm", b["payload_com"], _mm),
        axial_stiffness=r.si("arm.axial_stiffness_N_per_mm", b["axial_stiffness"], lambda x: x * 1e3, s),
        stiffness_pressure_gain=r.si("arm.stiffness_pressure_gain", b["stiffness_pressure_gain"]),
        bending_saturation=r.si("arm.bending_saturation", b["bending_saturation"]),
        extension_saturation=r.si("arm.extension_saturation", b["extension_saturation"]),
        gravity=r.si("arm.gravity_m_per_s2", b["gravity"]),
        gravity_direction=direction / norm,
        residual_tol=r.si("arm.residual_tol_Nm", b["residual_tol"]),
        newton_max_iterations=int(r.si("arm.newton_max_iterations", b["newton_max_iterations"])),
    )


def _chamber_section(r: ModelReader, arm_file: ModelReader, n: int) -> ChamberPlantParams:
    b = PLANT_BOUNDS
    return ChamberPlantParams(
        airbag_size=arm_file.si("segments.airbag_size_mm", b["airbag_size"], _mm, (n,)),
        lever_arm=r.si("chambers.lever_arm_mm", b["lever_arm"], _mm, (n,)),
        airbag_volume_fraction=r.si("chambers.airbag_volume_fraction", b["airbag_volume_fraction"]),
        airbag_compliance=r.si("chambers.airbag_compliance", b["airbag_compliance"]),
        tube_volume=r.si("chambers.tube_volume_cm3", b["tube_volume"], lambda x: x * 1e-6),
        sonic_conductance=r.si("chambers.sonic_conductance_l_per_s_bar", b["sonic_conductance"],
                               lambda x: x * 1e-3 / BAR),
        critical_ratio=r.si("chambers.critical_ratio", b["critical_ratio"]),
        fill_polytropic_index=r.si("chambers.polytropic_index", b["fill_polytropic_index"]),
        temperature=r.si("chambers.temperature_K", b["temperature"]),
    )


def _honeycomb_section(r: ModelReader) -> HoneycombParams:
    b = PLANT_BOUNDS
    return HoneycombParams(
        helix_angle=r.si("honeycomb.helix_angle_deg", b["helix_angle"], math.radians),
        bend_twist_coupling=r.si("honeycomb.bend_twist_coupling_rad_per_rad2", b["bend_twist_coupling"]),
        robot_seed=int(r.si("honeycomb.robot_seed", b["robot_seed"])),
        azimuth_scatter=r.si("honeycomb.azimuth_scatter_deg", b["azimuth_scatter"], math.radians),
        area_scatter=r.si("honeycomb.area_scatter", b["area_scatter"]),
        stiffness_scatter=r.si("honeycomb.stiffness_scatter", b["stiffness_scatter"]),
        helix_scatter=r.si("honeycomb.helix_scatter_deg", b["helix_scatter"], math.radians),
        play_bending=r.si("honeycomb.play_bending_deg", b["play_bending"], math.radians),
        play_elongation=r.si("honeycomb.play_elongation_mm", b["play_elongation"], _mm),
        creep_ratio=r.si("honeycomb.creep_ratio", b["creep_ratio"]),
        creep_time_constant=r.si("honeycomb.creep_time_constant_s", b["creep_time_constant"]),
    )


def _pra_section(r: ModelReader, hpn: HPNParams) -> PRAPlantParams:
    b = PLANT_BOUNDS
    return PRAPlantParams(
        displacement=hpn.pra.k_tau,  # vane: torque per pressure difference = displacement per radian
        stroke=hpn.pra.stroke,
        p_max=hpn.pra.p_max,
        rotor_inertia=r.si("pra.rotor_inertia_kg_m2", b["rotor_inertia"]),
        dead_volume=r.si("pra.dead_volume_cm3", b["dead_volume"], lambda x: x * 1e-6),
        polytropic_index=r.si("pra.polytropic_index", b["polytropic_index"]),
        fill_time_constant=r.si("pra.fill_time_constant_s", b["fill_time_constant"]),
        coulomb_friction=r.si("pra.coulomb_friction_Nm", b["coulomb_friction"]),
        breakaway_friction=r.si("pra.breakaway_friction_Nm", b["breakaway_friction"]),
        viscous_friction=r.si("pra.viscous_friction_Nm_s_per_rad", b["viscous_friction"]),
        stick_velocity=r.si("pra.stick_velocity_rad_per_s", b["stick_velocity"]),
        p_atm=r.si("pra.atmospheric_pressure_kPa", b["p_atm"], lambda x: x * 1e3),
    )


def _mocap_section(r: ModelReader) -> MocapParams:
    b = PLANT_BOUNDS
    return MocapParams(
        frame_rate=r.si("mocap.frame_rate_Hz", b["frame_rate"]),
        position_noise_rms=r.si("mocap.position_noise_rms_mm", b["position_noise_rms"], _mm),
        orientation_noise_rms=r.si("mocap.orientation_noise_rms_deg", b["orientation_noise_rms"], math.radians),
        rotor_orientation_noise_rms=r.si("mocap.rotor_orientation_noise_rms_deg",
                                         b["rotor_orientation_noise_rms"], math.radians),
        latency=r.si("mocap.latency_s", b["latency"]),
        dropout_probability=r.si("mocap.dropout_probability", b["dropout_probability"]),
    )


def load_plant_params(path: str | Path | None = None) -> HPNPlantParams:
    """Load ``models/hpn_plant.yaml`` (or ``path``) and the arm file it names, in SI.

    Each value is checked against :data:`PLANT_BOUNDS` after conversion, then the cross-field
    checks run; either failure is a :class:`ModelFileError` naming the file and the dotted key.
    The result is kept per process and returned again (the same frozen object) while neither file
    has changed (size and modification time): every trial of an experiment builds a plant.
    """
    path = Path(path) if path is not None else model_path("hpn_plant.yaml")
    key = str(path.resolve())
    hit = _LOADED.get(key)
    if hit is not None and hit[0] is not None and _file_stamps(hit[1]) == hit[0]:
        return hit[2]
    params = _load_plant_params(path)
    files = (path, Path(params.arm_file))
    _LOADED[key] = (_file_stamps(files), files, params)
    return params


#: load_plant_params' results by resolved path: (file stamps, the two files, parameters)
_LOADED: dict[str, tuple[tuple[tuple[int, int], ...], tuple[Path, Path], HPNPlantParams]] = {}


def _file_stamps(files: tuple[Path, ...]) -> tuple[tuple[int, int], ...] | None:
    """(size, mtime [ns]) of each file; None when one cannot be read (the cache is then bypassed)."""
    try:
        return tuple((st.st_size, st.st_mtime_ns) for st in (f.stat() for f in files))
    except OSError:
        return None


def _load_plant_params(path: Path) -> HPNPlantParams:
    """:func:`load_plant_params` from the files."""
    r = ModelReader(path)
    arm_path = path.parent / r.text("arm_file")
    hpn = load_hpn_params(arm_path)
    b = PLANT_BOUNDS
    valves = ValveParams(
        valve_time_constant=r.si("valves.time_constant_s", b["valve_time_constant"]),
        arm_rate_limit=r.si("valves.arm_rate_limit_bar_per_s", b["arm_rate_limit"], _bar),
        pra_rate_limit=r.si("valves.pra_rate_limit_bar_per_s", b["pra_rate_limit"], _bar),
        integration_rate=r.si("valves.integration_rate_Hz", b["integration_rate"]),
    )
    n = len(hpn.length)
    params = HPNPlantParams(
        hpn=hpn, arm=_arm_section(r, n), chambers=_chamber_section(r, ModelReader(arm_path), n),
        honeycomb=_honeycomb_section(r), pra=_pra_section(r, hpn), valves=valves,
        mocap=_mocap_section(r),
        nominal_pra_stiffness=r.si("nominal.pra_stiffness_Nm_per_rad", b["nominal_pra_stiffness"]),
        arm_file=str(arm_path),
    )
    problem = _cross_field_problem(params)
    if problem:
        raise ModelFileError(path, problem[1], problem[2])
    return params


def _checked_override(name: str, value: Any, current: Any) -> Any:
    """``value`` for the field ``name`` after the checks the loader applies (same bounds, same shape)."""
    bound = PLANT_BOUNDS[name]
    if name in _UNLIMITED and isinstance(value, float) and value == math.inf:
        return value  # no rate limit (ValveParams)
    checked_field(name, value, bound)
    shape = np.shape(current)
    if np.shape(value) != shape:
        raise InputError(f"parameter '{name}' must have shape {shape}, got {np.shape(value)}")
    return value


def with_overrides(params: HPNPlantParams, **overrides: Any) -> HPNPlantParams:
    """Replace fields of the parameter sections by name (each name lives in exactly one section).

    Besides any field of :class:`ArmPlantParams`, :class:`ChamberPlantParams`, :class:`HoneycombParams`,
    :class:`PRAPlantParams`, :class:`ValveParams`,
    :class:`MocapParams` and ``nominal_pra_stiffness``, two switches are accepted:
    ``gravity=False`` (no gravity) and ``noise=False`` (noise-free motion capture). Every value goes
    through the loader's checks (:data:`PLANT_BOUNDS` and the cross-field checks): InputError
    naming the field.
    """
    sections = {"arm": params.arm, "chambers": params.chambers, "honeycomb": params.honeycomb, "pra": params.pra,
                "valves": params.valves, "mocap": params.mocap}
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
            top[name] = float(_checked_override(name, value, params.nominal_pra_stiffness))
            continue
        owner = [k for k, sec in sections.items() if name in {f.name for f in fields(sec)}]
        if not owner:
            valid = sorted({f.name for sec in sections.values() for f in fields(sec)}
                           | {"gravity", "noise", "nominal_pra_stiffness"})
            raise InputError(f"unknown plant parameter '{name}'; valid names: {', '.join(valid)}")
        changes[owner[0]][name] = _checked_override(name, value, getattr(sections[owner[0]], name))
    new = {k: replace(sec, **changes[k]) if changes[k] else sec for k, sec in sections.items()}
    out = replace(params, **new, **top)
    problem = _cross_field_problem(out)
    if problem:
        raise InputError(f"parameter '{problem[0]}': {problem[2]} (file key {problem[1]})")
    return out
