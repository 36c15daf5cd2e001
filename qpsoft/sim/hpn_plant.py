"""System S plant: the simulated HPN arm on the PRA, with valves and motion capture (DESIGN §5).

The **default** plant is the truth the controllers face, deliberately not their model:

* **Arm** — each segment is m sub-elements (bending about y and x, passive torsion, extension),
  built as a Pinocchio chain ``RZ(θ_rot) · Πᵢ [PZ(h/2) · Π_k (RY RX RZ PZ(h or h/2))]``: the rotations
  sit at the sub-element midpoints, so a segment is a polygon inscribed in a curve instead of the
  controller's single spherical joint. The rest shape comes from the 16 chamber pressures through a
  mildly saturating map; the stiffness from Table I (series split over sub-elements, scaled with the
  mean chamber pressure, equal to Table I at 1.5 bar). Masses are assumed (``models/hpn_plant.yaml``).
  The arm is quasi-static: each motion-capture frame solves

      ∇U(q) = K(P) (q − q_rest(P)) + g(q) − Jᵀ f_ext = 0                       (DESIGN §5)

  by warm-started Newton (H = K + ∂g/∂q from Pinocchio). With the end locked, the end-effector pose
  is held by a constraint and the multiplier is the reaction wrench.
* **PRA** — a dynamic rotor (:mod:`.pra`) with air compliance, stick-slip friction and end stops,
  carrying the arm's inertia about the axis (from its current shape, Pinocchio CRBA; the arm rides
  on the rotor as a rigid body between frames, its torsion is quasi-static). The slewing bearing
  takes the radial loads, so only the gravity torque about the axis (zero when it is vertical)
  and the arm's reaction reach the rotor.
* **Valves** — 16 + 2 proportional valves (:mod:`.valves`), integrated with the PRA at 600 Hz.
* **Motion capture** — 60 Hz frames with noise, latency, dropouts (:mod:`.mocap`).

The **nominal** plant (:class:`NominalHPNPlant`) is exactly the controller's model, for tests.

Plant configuration ``q`` (Pinocchio, nq = 1 + n_seg (4m + 1)): ``q[0] = θ_rot``; per segment
``[ℓ_0, (θy_k, θx_k, θz_k, ℓ_{k+1}) for k < m]`` with piece lengths ℓ [m] (rest h/2, h, …, h, h/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .. import lie
from ..errors import InputError, ModelFileError, QpsoftError
from ..params import ModelReader, model_path
from ..robots.hpn import BAR, Q_PER_SEG, HPNArm, HPNParams, load_hpn_params
from ..interface import (
    N_ARM_CHAMBERS,
    N_PRA_CHAMBERS,
    Measurement,
    PlantTruth,
    check_duration,
    check_pressures,
    pressure_arrays,
)
from .mocap import MocapParams, MotionCapture
from .pra import PRA, PRAPlantParams
from .valves import ValveBank, ValveParams

_P, _RY, _RX, _RZ = 0, 1, 2, 3  # kinds of arm coordinates
_LOCK_TOL = 1e-10  # [m, rad] locked-end constraint tolerance
_FD_THETA = 1e-4  # [rad] step for the locked-end torque slope


class EquilibriumError(QpsoftError):
    """The arm's quasi-static equilibrium did not converge (the residual is reported)."""


# ----------------------------------------------------------------------------- parameters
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


# ----------------------------------------------------------------------------- rest shape and stiffness
def saturating(u: np.ndarray, a: float) -> np.ndarray:
    """σ(u) = tanh(a u)/tanh(a): odd, σ(1) = 1, slope a/tanh a at 0 falling to a(1 − tanh²a)/tanh a."""
    return np.tanh(a * u) / math.tanh(a)


def segment_rest_state(P: np.ndarray, hpn: HPNParams, arm: ArmPlantParams) -> tuple[np.ndarray, ...]:
    """Per-segment rest bending, elongation and stiffness scale from the equivalent inputs.

    Args:
        P: (n_seg, 3) equivalent inputs [Px, Py, Pz] [Pa].

    Returns:
        (θx, θy) [rad] total rest bending, ε [-] rest elongation ratio, s [-] stiffness scale; (n_seg,) each.
        The bending vector keeps the direction of (Px, Py) and saturates in its magnitude, so full
        differential pressure gives the Table I max bending and full common pressure the Table I
        elongation.
    """
    span = hpn.p_max - hpn.p_min
    ux, uy = P[:, 0] / span, P[:, 1] / span
    mag = np.hypot(ux, uy)
    safe = np.where(mag > 1e-12, mag, 1.0)
    gain = np.where(mag > 1e-12, hpn.max_bending * saturating(mag, arm.bending_saturation) / safe,
                    hpn.max_bending * arm.bending_saturation / math.tanh(arm.bending_saturation))
    theta_x, theta_y = gain * ux, gain * uy
    uz = np.clip((P[:, 2] - hpn.p_min) / span, 0.0, 1.0)
    elong = hpn.elongation * saturating(uz, arm.extension_saturation)
    scale = 1.0 + arm.stiffness_pressure_gain * (P[:, 2] - hpn.p_stiffness_ref) / hpn.p_stiffness_ref
    return theta_x, theta_y, elong, scale


def follower_wrench_stiffness(J_world: np.ndarray, T_tool: np.ndarray, wrench_local: np.ndarray) -> np.ndarray:
    """∂(J_localᵀ w)/∂q for a wrench w fixed in the end-effector frame, on a chain of 1-DoF joints.

    With the spatial Jacobian columns ξ_i = (v_i, ω_i) and the wrench in world coordinates about
    the origin λ = (f, m), the term is D_ij = −λᵀ [ξ_j, ξ_i] for j > i and 0 otherwise
    ([·,·] the Lie bracket of twists): joint j > i moves the wrench but not joint i's axis.
    Non-symmetric, as a follower load's stiffness is.

    Args:
        J_world: (6, n) spatial Jacobian (Pinocchio WORLD) of the end-effector joint.
        T_tool: (4, 4) end-effector pose; wrench_local: (6,) [f; τ] in the end-effector frame.
    """
    R, p = T_tool[:3, :3], T_tool[:3, 3]
    f = R @ wrench_local[:3]
    m = R @ wrench_local[3:] + np.cross(p, f)
    V, W = J_world[:3], J_world[3:]
    A = V.T @ np.cross(f, W.T).T  # A_ij = v_i · (f × ω_j)
    M = A - A.T + W.T @ np.cross(m, W.T).T  # λᵀ [ξ_j, ξ_i]
    return -np.triu(M, 1)


@dataclass
class Equilibrium:
    """One solved arm equilibrium.

    Attributes:
        x: arm coordinates q[1:]; residual: ‖∇U‖∞ [N·m or N]; iterations: Newton steps;
        lam: (6,) constraint wrench on the end effector, LOCAL frame [f; τ] (zeros when free);
        tau_load: [N·m] torque the arm exerts on the PRA rotor about its axis.
    """

    x: np.ndarray
    residual: float
    iterations: int
    lam: np.ndarray = field(default_factory=lambda: np.zeros(6))
    tau_load: float = 0.0


class ArmStatics:
    """The discretized arm as a Pinocchio model and its quasi-static equilibrium solver."""

    def __init__(self, hpn: HPNParams, arm: ArmPlantParams) -> None:
        self.hpn, self.arm = hpn, arm
        self.n_seg = len(hpn.length)
        self.m = arm.sub_elements
        self.model, self.tool, self.segment_ends = self._build()
        self.data = self.model.createData()
        self.nq = self.model.nq
        self._tool_inertia = self.model.inertias[self.tool].copy()
        self.payload = 0.0
        self.set_gravity(arm.gravity, arm.gravity_direction)
        self._index()

    # ------------------------------------------------------------------ construction
    def _build(self) -> tuple[pin.Model, int, list[int]]:
        hpn, arm, m = self.hpn, self.arm, self.m
        model = pin.Model()
        eye = pin.SE3.Identity()
        parent = model.addJoint(0, pin.JointModelRZ(), eye, "pra")
        ends = []
        for i in range(self.n_seg):
            h = hpn.length[i] / m
            ms = arm.segment_mass[i] / m
            R = arm.segment_radius[i]
            slab = np.diag([ms * (3 * R**2 + h**2) / 12.0, ms * (3 * R**2 + h**2) / 12.0, ms * R**2 / 2.0])
            parent = model.addJoint(parent, pin.JointModelPZ(), eye, f"seg{i + 1}_p0")
            for k in range(m):
                jy = model.addJoint(parent, pin.JointModelRY(), eye, f"seg{i + 1}_ry{k}")
                jx = model.addJoint(jy, pin.JointModelRX(), eye, f"seg{i + 1}_rx{k}")
                jz = model.addJoint(jx, pin.JointModelRZ(), eye, f"seg{i + 1}_rz{k}")
                model.appendBodyToJoint(jz, pin.Inertia(ms, np.zeros(3), slab), eye)  # midpoint lump
                parent = model.addJoint(jz, pin.JointModelPZ(), eye, f"seg{i + 1}_p{k + 1}")
            ends.append(parent)
        ee = pin.Inertia(arm.end_effector_mass, np.array([0.0, 0.0, arm.end_effector_com]), np.zeros((3, 3)))
        model.appendBodyToJoint(parent, ee, eye)
        return model, parent, ends

    def _index(self) -> None:
        m, n_seg = self.m, self.n_seg
        kinds, segs, base_len = [], [], []
        for i in range(n_seg):
            h = self.hpn.length[i] / m
            kinds.append(_P); segs.append(i); base_len.append(h / 2)
            for k in range(m):
                kinds += [_RY, _RX, _RZ, _P]
                segs += [i] * 4
                base_len += [0.0, 0.0, 0.0, h if k < m - 1 else h / 2]
        self.kind = np.array(kinds)
        self.seg = np.array(segs)
        self.base_len = np.array(base_len)
        is_p = self.kind == _P
        # series split: m bending/torsion springs per segment, axial springs ∝ 1/piece length
        k_ref = np.where(self.kind == _RZ, m * self.hpn.k_torsion[self.seg], m * self.hpn.k_bend[self.seg])
        k_ref[is_p] = self.arm.axial_stiffness[self.seg[is_p]] * self.hpn.length[self.seg[is_p]] / self.base_len[is_p]
        self.k_ref = k_ref

    def set_gravity(self, magnitude: float, direction: np.ndarray) -> None:
        """Gravity [m/s²] along the unit ``direction`` (world)."""
        direction = np.asarray(direction, dtype=float)
        self.model.gravity = pin.Motion(magnitude * direction / np.linalg.norm(direction), np.zeros(3))
        self.has_gravity = magnitude > 0.0

    def set_payload(self, mass_kg: float) -> None:
        """A point mass [kg] at ``payload_com`` along the tool axis."""
        mass = float(mass_kg)
        if not np.isfinite(mass) or mass < 0.0:
            raise InputError(f"payload mass must be finite and >= 0 kg, got {mass_kg}")
        point = pin.Inertia(mass, np.array([0.0, 0.0, self.arm.payload_com]), np.zeros((3, 3)))
        self.model.inertias[self.tool] = self._tool_inertia + point
        self.payload = mass

    # ------------------------------------------------------------------ rest shape
    def rest_and_stiffness(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rest coordinates q_rest[1:] and diagonal stiffness K (n,) from the equivalent inputs (12,)."""
        tx, ty, elong, scale = segment_rest_state(P.reshape(self.n_seg, 3), self.hpn, self.arm)
        s = self.seg
        x_rest = np.where(self.kind == _P, self.base_len * (1.0 + elong[s]), 0.0)
        x_rest += np.where(self.kind == _RY, ty[s] / self.m, 0.0) + np.where(self.kind == _RX, tx[s] / self.m, 0.0)
        return x_rest, self.k_ref * scale[s]

    def full_q(self, theta: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([[theta], x])

    # ------------------------------------------------------------------ equilibrium
    def solve(self, theta: float, x_rest: np.ndarray, k: np.ndarray, x0: np.ndarray | None = None,
              wrench_local: np.ndarray | None = None, T_lock: np.ndarray | None = None,
              lam0: np.ndarray | None = None) -> Equilibrium:
        """Newton on K(x − x_rest) + g(q) − J_xᵀ (w + λ) = 0 (+ pose constraint when ``T_lock`` is set).

        Args:
            theta: [rad] PRA angle (held fixed); x_rest, k: rest shape and stiffness;
            x0: warm start (default x_rest); wrench_local: (6,) [f; τ] applied at the end effector in
            its own frame; T_lock: (4, 4) locked end-effector pose; lam0: multiplier warm start.

        Raises:
            EquilibriumError: no convergence to ``residual_tol`` within the iteration cap.
        """
        model, data, tool = self.model, self.data, self.tool
        n = self.nq - 1
        locked = T_lock is not None
        need_J = locked or wrench_local is not None
        x = (x_rest if x0 is None else x0).copy()
        lam = np.zeros(6) if lam0 is None or not locked else lam0.copy()
        w = np.zeros(6) if wrench_local is None else wrench_local
        q = np.empty(self.nq)
        q[0] = theta
        tol = self.arm.residual_tol

        def evaluate(x_: np.ndarray, lam_: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
            q[1:] = x_
            g = pin.computeGeneralizedGravity(model, data, q) if self.has_gravity else np.zeros(self.nq)
            F = k * (x_ - x_rest) + g[1:]
            c = np.zeros(0)
            J = np.zeros((6, self.nq))
            if need_J:
                pin.computeJointJacobians(model, data, q)  # also refreshes data.oMi
                J = pin.getJointJacobian(model, data, tool, pin.ReferenceFrame.LOCAL)
                F -= J[:, 1:].T @ (w + lam_)
                if locked:
                    c = lie.pose_error_unchecked(T_lock, data.oMi[tool].homogeneous)
            return F, c, g, J

        F, c, g, J = evaluate(x, lam)
        it = 0
        while True:
            res_f = float(np.max(np.abs(F)))
            res_c = float(np.max(np.abs(c))) if locked else 0.0
            if res_f <= tol and res_c <= _LOCK_TOL:
                break
            if it >= self.arm.newton_max_iterations:
                raise EquilibriumError(
                    f"arm equilibrium did not converge in {it} Newton steps: residual {res_f:.3e} "
                    f"(tolerance {tol:.1e}), constraint {res_c:.3e}"
                )
            H = np.diag(k)
            q[1:] = x
            if self.has_gravity:
                H += pin.computeGeneralizedGravityDerivatives(model, data, q)[1:, 1:]
            if need_J:
                pin.computeJointJacobians(model, data, q)
                Jw = pin.getJointJacobian(model, data, tool, pin.ReferenceFrame.WORLD)
                H -= follower_wrench_stiffness(Jw, data.oMi[tool].homogeneous, w + lam)[1:, 1:]
            if locked:
                Jx = J[:, 1:]
                KKT = np.block([[H, -Jx.T], [Jx, np.zeros((6, 6))]])
                step = np.linalg.solve(KKT, -np.concatenate([F, c]))
                dx, dlam = step[:n], step[n:]
            else:
                dx, dlam = np.linalg.solve(H, -F), np.zeros(6)
            merit = res_f + res_c
            alpha = 1.0
            for _ in range(12):  # backtracking on the residual
                F_new, c_new, g_new, J_new = evaluate(x + alpha * dx, lam + alpha * dlam)
                new = float(np.max(np.abs(F_new))) + (float(np.max(np.abs(c_new))) if locked else 0.0)
                if new < merit or alpha < 1e-3:
                    break
                alpha *= 0.5
            x, lam = x + alpha * dx, lam + alpha * dlam
            F, c, g, J = F_new, c_new, g_new, J_new
            it += 1
        tau = -float(g[0])
        if need_J:
            tau += float(J[:, 0] @ (w + lam))
        return Equilibrium(x=x, residual=res_f, iterations=it, lam=lam, tau_load=tau)

    # ------------------------------------------------------------------ kinematics
    def poses(self, theta: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T_world_ee (4, 4), T_world_segments (n_seg + 1, 4, 4)) at q = [θ, x]."""
        pin.forwardKinematics(self.model, self.data, self.full_q(theta, x))
        oMi = self.data.oMi
        segs = np.stack([oMi[1].homogeneous] + [oMi[j].homogeneous for j in self.segment_ends])
        return oMi[self.tool].homogeneous.copy(), segs

    def axis_inertia(self, theta: float, x: np.ndarray) -> float:
        """Arm inertia about the PRA axis at its current shape, M₀₀ from the CRBA [kg·m²]."""
        return float(pin.crba(self.model, self.data, self.full_q(theta, x))[0, 0])


# ----------------------------------------------------------------------------- the default plant
class HPNPlant:
    """The default System S plant: quasi-static arm, dynamic PRA, valves, motion capture.

    Args:
        params: plant parameters (:func:`load_plant_params`, :func:`with_overrides`).
        rng: the generator every random number comes from (noise, dropouts).
        arm: the kinematic model (supplies the chamber → equivalent-input map).

    Time advances on the integration grid (1/600 s by default): :attr:`t` is the requested time and
    the state is integrated to the last grid step at or before it. Each motion-capture frame (60 Hz)
    re-solves the arm equilibrium with the valve pressures and PRA angle of that instant.
    """

    def __init__(self, params: HPNPlantParams, rng: np.random.Generator, arm: HPNArm | None = None) -> None:
        self.params = params
        self.rng = rng
        self.model_arm = arm if arm is not None else HPNArm(params.hpn)
        self.statics = ArmStatics(params.hpn, params.arm)
        hpn, v = params.hpn, params.valves
        self.dt = 1.0 / v.integration_rate
        self.steps_per_frame = round(v.integration_rate / params.mocap.frame_rate)
        lo = np.r_[np.full(N_ARM_CHAMBERS, hpn.p_min), np.full(N_PRA_CHAMBERS, hpn.pra.p_min)]
        hi = np.r_[np.full(N_ARM_CHAMBERS, hpn.p_max), np.full(N_PRA_CHAMBERS, hpn.pra.p_max)]
        rate = np.r_[np.full(N_ARM_CHAMBERS, v.arm_rate_limit), np.full(N_PRA_CHAMBERS, v.pra_rate_limit)]
        self.valves = ValveBank(lo, hi, rate, v.valve_time_constant, lo)
        self.pra = PRA(params.pra)
        self.mocap = MotionCapture(params.mocap, rng)
        self.wrench_local: np.ndarray | None = None
        self.T_lock: np.ndarray | None = None
        self.newton_log: list[int] = []
        self.reset()

    # ------------------------------------------------------------------ setup
    def reset(self, arm_pressures_Pa: Any = None, pra_pressures_Pa: Any = None, theta_rot: float = 0.0) -> None:
        """Start at rest at t = 0 with settled pressures (default: arm vented, PRA at the bias).

        Releases a locked end and removes an external wrench; the payload stays.
        """
        hpn = self.params.hpn
        p_arm = np.zeros(N_ARM_CHAMBERS) if arm_pressures_Pa is None else arm_pressures_Pa
        p_pra = np.full(N_PRA_CHAMBERS, hpn.pra.bias) if pra_pressures_Pa is None else pra_pressures_Pa
        p_arm = check_pressures(p_arm, N_ARM_CHAMBERS, hpn.p_min, hpn.p_max, "arm pressures")
        p_pra = check_pressures(p_pra, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        theta = float(theta_rot)
        lo, hi = hpn.pra.stroke
        if not np.isfinite(theta) or not lo <= theta <= hi:
            raise InputError(f"theta_rot = {theta_rot} rad outside the stroke [{lo:.4f}, {hi:.4f}] rad")
        self.valves.reset(np.r_[p_arm, p_pra])
        self.pra.reset(theta, p_pra[0], p_pra[1])
        self.t = 0.0
        self._k = 0
        self.T_lock = None
        self.wrench_local = None
        self.newton_log = []
        self._eq: Equilibrium | None = None
        self._solve_arm()
        self.mocap.reset()
        self._capture(available_now=True)

    def set_payload(self, mass_kg: float) -> None:
        """Point mass [kg] at the end effector (0 / 0.2 / 0.5 kg in Fig. 8); re-solves the arm."""
        self.statics.set_payload(mass_kg)
        self._solve_arm()

    def set_external_wrench(self, wrench_local: Any = None) -> None:
        """A wrench [f; τ] (6,) [N, N·m] applied at the end effector in its own frame (None: off)."""
        if wrench_local is None:
            self.wrench_local = None
        else:
            w = np.asarray(wrench_local, dtype=float)
            if w.shape != (6,) or not np.all(np.isfinite(w)):
                raise InputError(f"wrench must be a finite (6,) vector [f; τ], got {w}")
            self.wrench_local = w.copy()
        self._solve_arm()

    def lock_end(self, locked: bool = True) -> None:
        """Fix the end effector to the ground at its current pose (or release it).

        While locked, :meth:`truth` reports the reaction wrench (Lagrange multiplier) and the PRA
        works against the arm's torsional stiffness (blocked-output torque tests, Fig. 10).
        """
        if locked:
            self.T_lock = self.statics.poses(self.pra.theta, self._eq.x)[0]
        else:
            self.T_lock = None
        self._solve_arm()

    # ------------------------------------------------------------------ interface
    def command(self, arm_pressures_Pa: Any, pra_pressures_Pa: Any = None) -> None:
        """Valve commands (16,) and [p_r, p_l] (2,) [Pa], or one command carrying both (a
        :class:`~qpsoft.interface.PressureCommand`); typed InputError and no effect when invalid."""
        arm_pressures_Pa, pra_pressures_Pa = pressure_arrays(arm_pressures_Pa, pra_pressures_Pa)
        hpn = self.params.hpn
        p_arm = check_pressures(arm_pressures_Pa, N_ARM_CHAMBERS, hpn.p_min, hpn.p_max, "arm pressures")
        p_pra = check_pressures(pra_pressures_Pa, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        self.valves.set_command(np.r_[p_arm, p_pra])

    def advance(self, duration_s: float) -> None:
        """Integrate ``duration_s`` [s]: valves + PRA every step, arm equilibrium + mocap every frame."""
        d = check_duration(duration_s)
        self.t += d
        k_end = math.floor(self.t / self.dt + 1e-9)
        dt, pra, valves = self.dt, self.pra, self.valves
        while self._k < k_end:
            p = valves.step(dt)
            tau = self._tau0 + self._k_load * (pra.theta - self._theta0)
            pra.step(dt, float(p[16]), float(p[17]), self._inertia, tau)
            self._k += 1
            if self._k % self.steps_per_frame == 0:
                self._solve_arm()
                self._capture()

    def measure(self) -> Measurement:
        """The newest motion-capture frame delivered by now."""
        return self.mocap.latest(self.t)

    def truth(self) -> PlantTruth:
        eq = self._eq
        T, segs = self.statics.poses(self.pra.theta, eq.x)
        if self.T_lock is not None:
            R = T[:3, :3]
            reaction = -np.r_[R @ eq.lam[:3], R @ eq.lam[3:]]
        else:
            reaction = np.full(6, np.nan)
        out = self.valves.output
        return PlantTruth(
            t=self.t, T_world_ee=T, theta_rot=self.pra.theta, omega_rot=self.pra.omega,
            arm_pressures_Pa=out[:16].copy(), pra_pressures_Pa=np.array([self.pra.p_r, self.pra.p_l]),
            arm_commands_Pa=self.valves.command[:16].copy(), pra_commands_Pa=self.valves.command[16:].copy(),
            q=self.statics.full_q(self.pra.theta, eq.x), equilibrium_residual=eq.residual,
            newton_iterations=eq.iterations, reaction_wrench=reaction, pra_torque_Nm=self.pra.torque,
            at_end_stop=self.pra.at_stop, T_world_segments=segs,
        )

    @property
    def pra_inertia(self) -> float:
        """Inertia the PRA drives [kg·m²]: rotor + arm about the axis at its current shape
        (a third of the arm's when the end is locked)."""
        return self._inertia

    # ------------------------------------------------------------------ internals
    def _solve_arm(self) -> None:
        st = self.statics
        P = self.model_arm.pressures_to_inputs(self.valves.output[:16])
        x_rest, k = st.rest_and_stiffness(P)
        theta = self.pra.theta
        x0 = None if self._eq is None else self._eq.x
        lam0 = None if self._eq is None else self._eq.lam
        eq = st.solve(theta, x_rest, k, x0, self.wrench_local, self.T_lock, lam0)
        self.newton_log.append(eq.iterations)
        inertia = st.axis_inertia(theta, eq.x)
        self._k_load = 0.0
        if self.T_lock is not None:
            # the locked arm is a torsion spring on the rotor: linearize its torque between frames;
            # a rod driven at one end and fixed at the other moves a third of its inertia
            eq2 = st.solve(theta + _FD_THETA, x_rest, k, eq.x, self.wrench_local, self.T_lock, eq.lam)
            self._k_load = (eq2.tau_load - eq.tau_load) / _FD_THETA
            inertia /= 3.0
        self._eq = eq
        self._tau0, self._theta0 = eq.tau_load, theta
        self._inertia = self.params.pra.rotor_inertia + inertia

    def _capture(self, available_now: bool = False) -> None:
        T, _ = self.statics.poses(self.pra.theta, self._eq.x)
        self.mocap.capture(self._k * self.dt, T, self.pra.theta, available_now)

    def __repr__(self) -> str:
        return (f"HPNPlant(t={self.t:.3f} s, sub_elements={self.statics.m}, nq={self.statics.nq}, "
                f"payload={self.statics.payload:g} kg, locked={self.T_lock is not None})")


# ----------------------------------------------------------------------------- the nominal plant
class NominalHPNPlant:
    """The controller's own model as a plant (tests): no gravity, no noise, instant valves.

    ``q_arm = q0_arm + J_a P`` (Eq. 8 from vertical, torsion zero), pose = ``HPNArm.fk`` (Eq. 4). The
    PRA is a frictionless static spring: θ = θ_ref + k_τ (Δp − Δp_ref)/k_nom, clipped at the stroke,
    with k_nom = ``nominal_pra_stiffness`` (the full ±0.45 MPa differential reaches the stroke
    ends) and (θ_ref, Δp_ref) set by :meth:`reset`.
    """

    def __init__(self, params: HPNPlantParams, arm: HPNArm | None = None) -> None:
        self.params = params
        self.arm = arm if arm is not None else HPNArm.from_yaml(params.arm_file or None)
        self.reset()

    def reset(self, arm_pressures_Pa: Any = None, pra_pressures_Pa: Any = None, theta_rot: float = 0.0) -> None:
        hpn = self.params.hpn
        p_arm = np.zeros(N_ARM_CHAMBERS) if arm_pressures_Pa is None else arm_pressures_Pa
        p_pra = np.full(N_PRA_CHAMBERS, hpn.pra.bias) if pra_pressures_Pa is None else pra_pressures_Pa
        lo, hi = hpn.pra.stroke
        theta = float(theta_rot)
        if not np.isfinite(theta) or not lo <= theta <= hi:
            raise InputError(f"theta_rot = {theta_rot} rad outside the stroke [{lo:.4f}, {hi:.4f}] rad")
        self.t = 0.0
        self._theta_ref = theta
        p_pra = check_pressures(p_pra, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        self._dp_ref = float(p_pra[0] - p_pra[1])
        self.command(p_arm, p_pra)

    def command(self, arm_pressures_Pa: Any, pra_pressures_Pa: Any = None) -> None:
        """As :meth:`HPNPlant.command`; the arm and the PRA take their new shape at once."""
        arm_pressures_Pa, pra_pressures_Pa = pressure_arrays(arm_pressures_Pa, pra_pressures_Pa)
        hpn = self.params.hpn
        p_arm = check_pressures(arm_pressures_Pa, N_ARM_CHAMBERS, hpn.p_min, hpn.p_max, "arm pressures")
        p_pra = check_pressures(pra_pressures_Pa, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        self._p_arm, self._p_pra = p_arm, p_pra
        q_arm = self.arm.q_arm_from_inputs(self.arm.pressures_to_inputs(p_arm))
        dp = float(p_pra[0] - p_pra[1])
        lo, hi = hpn.pra.stroke
        theta = self._theta_ref + hpn.pra.k_tau * (dp - self._dp_ref) / self.params.nominal_pra_stiffness
        self._q = self.arm.full_q(q_arm, min(max(theta, lo), hi))

    def advance(self, duration_s: float) -> None:
        self.t += check_duration(duration_s)

    def measure(self) -> Measurement:
        return Measurement(t=self.t, T_world_ee=self.arm.fk(self._q), theta_rot=float(self._q[0]), valid=True)

    def truth(self) -> PlantTruth:
        T = self.arm.fk(self._q)
        acc = lie.transform(lie.rot_z(self._q[0]))
        segs = [acc]
        for i in range(len(self.params.hpn.length)):  # segment frames: partial products of Eq. (3)
            d1, tx, ty, tz, d2 = self._q[1 + Q_PER_SEG * i: 1 + Q_PER_SEG * (i + 1)]
            Ti = lie.transform(p=[0, 0, d1]) @ lie.transform(lie.rot_y(ty) @ lie.rot_x(tx) @ lie.rot_z(tz)) \
                @ lie.transform(p=[0, 0, d2])
            acc = acc @ Ti
            segs.append(acc)
        lo, hi = self.params.hpn.pra.stroke
        return PlantTruth(
            t=self.t, T_world_ee=T, theta_rot=float(self._q[0]), omega_rot=0.0,
            arm_pressures_Pa=self._p_arm.copy(), pra_pressures_Pa=self._p_pra.copy(),
            arm_commands_Pa=self._p_arm.copy(), pra_commands_Pa=self._p_pra.copy(), q=self._q.copy(),
            equilibrium_residual=0.0, newton_iterations=0, reaction_wrench=np.full(6, np.nan),
            pra_torque_Nm=self.params.hpn.pra.k_tau * float(self._p_pra[0] - self._p_pra[1]),
            at_end_stop=bool(self._q[0] <= lo or self._q[0] >= hi), T_world_segments=np.stack(segs),
        )

    def __repr__(self) -> str:
        return f"NominalHPNPlant(t={self.t:.3f} s)"


# ----------------------------------------------------------------------------- factory
def make_plant(kind: str = "default", seed: int | np.random.Generator = 0, path: str | Path | None = None,
               **overrides: Any) -> HPNPlant | NominalHPNPlant:
    """Build a System S plant.

    Args:
        kind: ``"default"`` (the physical simulator) or ``"nominal"`` (the controller's model).
        seed: seed (or generator) of every random number of the plant.
        path: plant model file (default ``models/hpn_plant.yaml``).
        **overrides: parameter fields by name, see :func:`with_overrides`; ``payload_kg`` sets a payload.
    """
    payload = overrides.pop("payload_kg", None)
    params = with_overrides(load_plant_params(path), **overrides)
    if kind == "nominal":
        if payload:
            raise InputError("the nominal plant has no gravity, so no payload")
        return NominalHPNPlant(params)
    if kind != "default":
        raise InputError(f"unknown plant kind '{kind}'; choose 'default' or 'nominal'")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    plant = HPNPlant(params, rng)
    if payload:
        plant.set_payload(payload)
    return plant
