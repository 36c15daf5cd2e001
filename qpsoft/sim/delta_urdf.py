"""Mass properties of every delta link and the URDF of the closed-chain truth (seed 001, Sec. IV-B.2).

The URDF describes the open tree of :mod:`qpsoft.sim.delta_truth` (the loops are closed there by
constraints). Its link frames: proximal at the shoulder, x along the link, y the servo axis t_i; elbow
and wrist blocks at the bar centre, y along the bar (t_i); rods at their elbow hinge, x along the rod,
z the parallelogram hinge axis; platform at the wrist point of chain 1, axes of F_D.

Inertias about each CoM [kg m²], thin-walled formulas (radii r_o, r_i, length l, mass m):

* tube about its axis: m (r_o² + r_i²) / 2; across it: m (3 (r_o² + r_i²) + l²) / 12;
* disc of radius r about its axis: m r² / 2; across it: m r² / 4;
* box a × b × c: m / 12 · diag(b² + c², a² + c², a² + b²).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelFileError
from ..lie import rot_z
from ..params import ModelReader, model_path
from ..robots.aerial_dynamics import ArmInertia, Body
from ..robots.delta import GAMMA, MODEL_FILE, Delta, DeltaMount

URDF_FILE = "delta_omav_truth.urdf"


@dataclass(frozen=True)
class JointFriction:
    """Friction at every passive joint: viscous c_v [N m s/rad], Coulomb c_c [N m], smoothing v_s [rad/s]."""

    viscous: float = 0.0
    coulomb: float = 0.0
    smoothing: float = 0.05

    def __post_init__(self) -> None:
        if not (self.viscous >= 0.0 and self.coulomb >= 0.0 and self.smoothing > 0.0):
            raise InputError(f"JointFriction: need viscous, coulomb >= 0 and smoothing > 0, got {self}")

    def torque(self, v: np.ndarray) -> np.ndarray:
        """τ_f = c_v v + c_c tanh(v / v_s) [N m], along the joint rates v [rad/s] (it opposes them)."""
        return self.viscous * v + self.coulomb * np.tanh(v / self.smoothing)


def tube(mass: float, r_o: float, r_i: float, length: float, name: str) -> Body:
    """Thin-walled tube along x from the frame origin, CoM at its middle."""
    radial = r_o * r_o + r_i * r_i
    across = mass * (3.0 * radial + length * length) / 12.0
    inertia = np.diag([0.5 * mass * radial, across, across])
    return Body(name, mass, np.array([0.5 * length, 0.0, 0.0]), inertia)


def _tube_radii(m: ModelReader, outer_key: str, inner_key: str) -> tuple[float, float]:
    """(outer, inner) radius [m] of a tube, ≤ 0.1 m, the inner one below the outer one."""
    r_o, r_i = m.scalar(outer_key, positive=True, hi=0.1), m.scalar(inner_key, lo=0.0, hi=0.1)
    if not r_i < r_o:
        raise ModelFileError(m.path, inner_key, f"must be below {outer_key} = {r_o} m, got {r_i} m")
    return r_o, r_i


def block(mass: float, size: np.ndarray, com: np.ndarray, name: str) -> Body:
    """Box of edges ``size`` (x, y, z) [m] with its CoM at ``com``."""
    a, b, c = (float(s) ** 2 for s in size)
    return Body(name, mass, np.asarray(com, dtype=float), mass / 12.0 * np.diag([b + c, a + c, a + b]))


@dataclass(frozen=True)
class TruthGeometry:
    """Kinematics and mass properties of the truth arm.

    Attributes:
        delta, mount: the arm's kinematics and its placement in F_B.
        proximal, elbow, rod, wrist, platform: bodies in the link frames of the module docstring
            (``rod`` is one of the two rods of a chain; ``wrist`` relative to the bar centre).
        rod_spacing: distance [m] of the two rods of a parallelogram.
        closure_half_length: half distance [m] of the two points closing a wrist hinge on the platform.
        rotor_inertia: motor rotor inertia J_r [kg m²] about its axis (not reflected).
        gear_ratio: servo reduction N (the rotor turns N q̇).
        friction: friction of the passive joints.
    """

    delta: Delta
    mount: DeltaMount
    proximal: Body
    elbow: Body
    rod: Body
    wrist: Body
    platform: Body
    rod_spacing: float
    closure_half_length: float
    rotor_inertia: float
    gear_ratio: float
    friction: JointFriction

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> TruthGeometry:
        """Every link with its own inertia (``masses``, ``truth`` and ``servo`` sections of a model file)."""
        file = model_path(MODEL_FILE) if path is None else path
        m, delta = ModelReader(file), Delta.from_yaml(file)
        lp, ld = delta.l_P, delta.l_D
        # link masses ≤ 2 kg, radii and sizes ≤ 0.1 m: a value in grams or millimetres falls outside
        kg, radius = {"lo": 0.0, "hi": 2.0}, {"lo": 0.0, "hi": 0.1}
        mp = m.scalar("masses.proximal_kg", positive=True, hi=2.0)
        fh = m.scalar("truth.proximal_hub_fraction", lo=0.0, hi=1.0)
        rh = m.scalar("truth.proximal_hub_radius_m", positive=True, hi=0.1)
        hub = Body("hub", fh * mp, np.zeros(3), fh * mp * rh * rh * np.diag([0.25, 0.5, 0.25]))  # disc about y
        pipe = tube((1.0 - fh) * mp, *_tube_radii(m, "truth.proximal_outer_radius_m", "truth.proximal_inner_radius_m"),
                    lp, "tube")
        rod = tube(0.5 * m.scalar("masses.distal_kg", **kg),  # two rods per chain share the distal mass
                   *_tube_radii(m, "truth.rod_outer_radius_m", "truth.rod_inner_radius_m"), ld, "rod")
        size = m.array("truth.hinge_block_size_m", shape=(3,), positive=True, hi=0.1)
        off = np.array([m.scalar("masses.hinge_com_offset_m", **radius), 0.0, 0.0])  # off the hinge axis t_i
        n = m.scalar("servo.gear_ratio", lo=1.0, hi=1e4)
        J_reflected = m.scalar("servo.rotor_inertia_kgm2", lo=0.0, hi=1.0)  # J_r N², the servo model's number
        friction = JointFriction(m.scalar("truth.passive_viscous_Nms_per_rad", lo=0.0, hi=1.0),
                                 m.scalar("truth.passive_coulomb_Nm", lo=0.0, hi=1.0),
                                 m.scalar("truth.friction_smoothing_rad_s", positive=True, hi=10.0))
        return cls(delta, DeltaMount.from_yaml(file), hub.merged(pipe, np.zeros(3), name="proximal"),
                   block(m.scalar("masses.elbow_kg", **kg), size, off, "elbow"), rod,
                   block(m.scalar("masses.wrist_kg", **kg), size, off, "wrist"),
                   ArmInertia.from_yaml(delta, file).platform, m.scalar("delta.rod_spacing_m", lo=0.0, hi=0.5),
                   m.scalar("truth.closure_half_length_m", positive=True, hi=0.1), J_reflected / (n * n), n, friction)

    @classmethod
    def lumped(cls, path: str | os.PathLike[str] | None = None) -> TruthGeometry:
        """The complete ``ArmDynamics`` bodies on the same mechanism: no rotors, no friction.

        Each rod carries half of the complete model's distal body, on the rod's axis.
        """
        real = cls.from_yaml(path)
        arm = ArmInertia.from_yaml(real.delta, model_path(MODEL_FILE) if path is None else path)
        d = arm.distal
        rod = Body("rod", 0.5 * d.mass, np.array([0.5 * real.delta.l_D, 0.0, 0.0]), 0.5 * d.inertia)
        return cls(real.delta, real.mount, arm.proximal, arm.elbow, rod, arm.wrist, arm.platform,
                   real.rod_spacing, real.closure_half_length, 0.0, real.gear_ratio, JointFriction())


# ---------------------------------------------------------------------------- URDF text
def _vec(v: np.ndarray) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def _link(name: str, body: Body | None = None) -> str:
    if body is None:
        return f'  <link name="{name}"/>'
    I = body.inertia
    return (f'  <link name="{name}"><inertial><origin xyz="{_vec(body.com)}" rpy="0 0 0"/>'
            f'<mass value="{body.mass:.17g}"/><inertia ixx="{I[0, 0]:.17g}" ixy="{I[0, 1]:.17g}" '
            f'ixz="{I[0, 2]:.17g}" iyy="{I[1, 1]:.17g}" iyz="{I[1, 2]:.17g}" izz="{I[2, 2]:.17g}"/>'
            '</inertial></link>')


def _joint(name: str, parent: str, child: str, xyz: np.ndarray, rpy: np.ndarray | None = None,
           axis: str | None = None) -> str:
    kind = "fixed" if axis is None else "revolute"
    rpy = np.zeros(3) if rpy is None else rpy
    # revolute with wide limits rather than continuous: Pinocchio keeps one coordinate per joint
    extra = "" if axis is None else (f'<axis xyz="{axis}"/>'
                                     '<limit lower="-1e3" upper="1e3" effort="0" velocity="0"/>')
    return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>{extra}</joint>')


def _shifted(body: Body, at: np.ndarray) -> Body:
    return Body(body.name, body.mass, body.com + at, body.inertia)


def _chain(g: TruthGeometry, i: int) -> list[str]:
    """Links and joints of chain i (0-based): rotor, servo, proximal, elbow block, two rods, wrist block."""
    c, gam, s, ld = i + 1, GAMMA[i], g.rod_spacing, g.delta.l_D
    e = rot_z(gam)[:, 0]
    shoulder, yaw = g.delta.r_B * e, np.array([0.0, 0.0, gam])
    rotor = Body("rotor", 0.0, np.zeros(3), np.diag([0.0, g.rotor_inertia, 0.0]))  # its mass is in the base
    y = lambda k: np.array([0.0, k, 0.0])  # noqa: E731  (a point on the bar, along t_i)
    x_rod = np.array([ld, 0.0, 0.0])
    x_elbow = np.array([g.delta.l_P, 0.0, 0.0])
    out = [_link(f"rotor{c}_link", rotor),
           _joint(f"rotor{c}", "delta_base", f"rotor{c}_link", shoulder, yaw, "0 1 0"),
           _link(f"proximal{c}", g.proximal),
           _joint(f"servo{c}", "delta_base", f"proximal{c}", shoulder, yaw, "0 1 0"),
           _link(f"elbow_block{c}", g.elbow),
           _joint(f"elbow{c}", f"proximal{c}", f"elbow_block{c}", x_elbow, axis="0 1 0")]
    for side, k in (("a", 0.5 * s), ("b", -0.5 * s)):
        out += [_link(f"rod{c}{side}_link", g.rod),
                _joint(f"rod{c}{side}", f"elbow_block{c}", f"rod{c}{side}_link", y(k), axis="0 0 1")]
    out += [_link(f"wrist_block{c}", _shifted(g.wrist, y(-0.5 * s))),
            _joint(f"wrist{c}", f"rod{c}a_link", f"wrist_block{c}", x_rod, axis="0 0 1"),
            _link(f"rod{c}b_tip"), _joint(f"rod{c}b_tip_joint", f"rod{c}b_link", f"rod{c}b_tip", x_rod),
            _link(f"wrist{c}_pin_b"),
            _joint(f"wrist{c}_pin_b_joint", f"wrist_block{c}", f"wrist{c}_pin_b", y(-s))]
    if i > 0:  # the wrist hinge closes on the platform at two points of its axis
        h = g.closure_half_length
        t = rot_z(gam)[:, 1]
        on_platform = g.delta.r_T * (e - np.array([1.0, 0.0, 0.0]))
        for sign, tag in ((1.0, "p"), (-1.0, "m")):
            out += [_link(f"wrist{c}_axis_{tag}"),
                    _joint(f"wrist{c}_axis_{tag}_joint", f"wrist_block{c}", f"wrist{c}_axis_{tag}",
                           y(-0.5 * s + sign * h)),
                    _link(f"platform_axis{c}_{tag}"),
                    _joint(f"platform_axis{c}_{tag}_joint", "platform_link", f"platform_axis{c}_{tag}",
                           on_platform + sign * h * t)]
    return out


def delta_urdf(g: TruthGeometry) -> str:
    """URDF text of the open tree: vehicle frame F_B (root) → delta base F_D → three chains → platform."""
    rpy = pin.rpy.matrixToRpy(g.mount.R_D)
    parts = ['<?xml version="1.0"?>', '<robot name="delta_omav_truth">', _link("vehicle"),
             _link("delta_base"), _joint("mount", "vehicle", "delta_base", g.mount.p_D, rpy)]
    for i in range(3):
        parts += _chain(g, i)
    s = g.rod_spacing
    parts += [_link("platform_link", _shifted(g.platform, np.array([-g.delta.r_T, 0.0, 0.0]))),
              _joint("platform", "wrist_block1", "platform_link", np.array([0.0, -0.5 * s, 0.0]),
                     axis="0 1 0"),
              "</robot>"]
    return "\n".join(parts) + "\n"
