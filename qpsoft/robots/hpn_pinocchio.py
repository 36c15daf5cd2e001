"""Pinocchio twin of the HPN arm + PRA chain, and its URDF export.

The same chain as :mod:`qpsoft.robots.hpn` (seed 000, Eq. 2–4), built as a Pinocchio model from the
same :class:`~qpsoft.robots.hpn.HPNParams`: one revolute z joint for the PRA (θ_rot), then per
segment the five joints of Eq. (2), ``T = Tz(d1) Ry(θy) Rx(θx) Rz(θz) Tz(d2)``::

    RZ(θ_rot) · [PZ(d1) RY(θy) RX(θx) RZ(θz) PZ(d2)] × 4  →  frame "end_effector"

Every joint placement is the identity: the prismatic coordinates are absolute lengths (the rest
lengths live in ``HPNArm.q0``, not in the geometry), so consecutive joints coincide at q = 0 and
the URDF has zero-length links between them.

Pinocchio orders a segment's coordinates in chain order ``[d1, θy, θx, θz, d2]`` while qpsoft uses
``[d1, θx, θy, θz, d2]``; :data:`PIN_FROM_QPSOFT` and :func:`to_pinocchio_q` /
:func:`from_pinocchio_q` convert. The twin is a kinematic cross-check, not part of the control
loop: its bodies carry small placeholder inertias (the plant has its own masses).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..lie import as_vector
from .hpn import N_SEG, NQ, Q_PER_SEG, HPNParams, load_hpn_params

EE_FRAME = "end_effector"
BASE_LINK = "base_link"
TORSION_LIMIT = np.pi / 2  # [rad] box limit written for the passive torsion joints
PLACEHOLDER_MASS = 1e-3  # [kg] per body; the twin is kinematic
PLACEHOLDER_INERTIA = 1e-8  # [kg·m²] principal moments of each placeholder body


def _segment_permutation() -> np.ndarray:
    perm = [0]
    for i in range(N_SEG):
        b = 1 + Q_PER_SEG * i
        perm += [b + 0, b + 2, b + 1, b + 3, b + 4]  # d1, θy, θx, θz, d2
    return np.array(perm)


PIN_FROM_QPSOFT = _segment_permutation()
"""Index map: ``q_pin = q[PIN_FROM_QPSOFT]`` (a product of swaps, so it is its own inverse)."""
QPSOFT_FROM_PIN = np.argsort(PIN_FROM_QPSOFT)
"""Index map: ``q = q_pin[QPSOFT_FROM_PIN]``; also ``J_c = J_pin[:, QPSOFT_FROM_PIN]``."""


def to_pinocchio_q(q: Any) -> np.ndarray:
    """qpsoft configuration ``[θ_rot, (d1, θx, θy, θz, d2)×4]`` → Pinocchio's ``[θ_rot, (d1, θy, θx, θz, d2)×4]``."""
    return as_vector(q, NQ, "q")[PIN_FROM_QPSOFT]


def from_pinocchio_q(q_pin: Any) -> np.ndarray:
    """Inverse of :func:`to_pinocchio_q`."""
    return as_vector(q_pin, NQ, "q_pin")[QPSOFT_FROM_PIN]


# ----------------------------------------------------------------------------- chain description
@dataclass(frozen=True)
class JointSpec:
    """One joint of the chain, in Pinocchio order."""

    name: str
    kind: str  # "revolute" | "prismatic"
    axis: str  # "x" | "y" | "z"
    lower: float  # [m] or [rad]
    upper: float

    @property
    def link(self) -> str:
        return f"{self.name}_link"


def chain_spec(params: HPNParams, torsion_limit: float = TORSION_LIMIT) -> list[JointSpec]:
    """The joints of the chain with their box limits, in Pinocchio (= URDF) order.

    The limits are the Table I geometric envelope (stroke, max bending, rest length to fully
    extended length), written so that the URDF is usable on its own; the controller's limits,
    including the pressure polytope, are :meth:`HPNArm.configuration_limits`.
    """
    lo, hi = params.pra.stroke
    joints = [JointSpec("theta_rot", "revolute", "z", lo, hi)]
    for i in range(N_SEG):
        s = f"seg{i + 1}"
        stretch = 1.0 + params.elongation[i]
        b = float(params.max_bending[i])
        joints += [
            JointSpec(f"{s}_d1", "prismatic", "z", float(params.d1_rest[i]), float(params.d1_rest[i] * stretch)),
            JointSpec(f"{s}_theta_y", "revolute", "y", -b, b),
            JointSpec(f"{s}_theta_x", "revolute", "x", -b, b),
            JointSpec(f"{s}_theta_z", "revolute", "z", -torsion_limit, torsion_limit),
            JointSpec(f"{s}_d2", "prismatic", "z", float(params.d2_rest[i]), float(params.d2_rest[i] * stretch)),
        ]
    return joints


_JOINT_MODELS = {
    ("revolute", "x"): pin.JointModelRX,
    ("revolute", "y"): pin.JointModelRY,
    ("revolute", "z"): pin.JointModelRZ,
    ("prismatic", "x"): pin.JointModelPX,
    ("prismatic", "y"): pin.JointModelPY,
    ("prismatic", "z"): pin.JointModelPZ,
}
_AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}


def _num(x: float) -> str:
    """A float as URDF text, exact to the last bit."""
    return f"{float(x):.17g}"


def _placeholder_inertia() -> pin.Inertia:
    return pin.Inertia(PLACEHOLDER_MASS, np.zeros(3), PLACEHOLDER_INERTIA * np.eye(3))


# ----------------------------------------------------------------------------- builders
def build_model(params: HPNParams | None = None) -> pin.Model:
    """The Pinocchio model of the chain, built joint by joint (``None``: the packaged model file)."""
    params = load_hpn_params() if params is None else params
    model = pin.Model()
    model.name = "hpn_arm"
    parent = 0
    for j in chain_spec(params):
        parent = model.addJoint(
            parent, _JOINT_MODELS[(j.kind, j.axis)](), pin.SE3.Identity(), j.name,
            np.zeros(1), np.zeros(1), np.array([j.lower]), np.array([j.upper]),
        )
        model.appendBodyToJoint(parent, _placeholder_inertia(), pin.SE3.Identity())
    last_joint_frame = model.addJointFrame(parent)
    model.addFrame(pin.Frame(EE_FRAME, parent, last_joint_frame, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model


def urdf_string(params: HPNParams | None = None) -> str:
    """URDF text of the chain: one link per joint child, zero-length links, a fixed end-effector link."""
    params = load_hpn_params() if params is None else params
    robot = ET.Element("robot", name="hpn_arm")
    ET.SubElement(robot, "link", name=BASE_LINK)
    parent = BASE_LINK
    for j in chain_spec(params):
        link = ET.SubElement(robot, "link", name=j.link)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=_num(PLACEHOLDER_MASS))
        i = _num(PLACEHOLDER_INERTIA)
        ET.SubElement(inertial, "inertia", ixx=i, ixy="0", ixz="0", iyy=i, iyz="0", izz=i)
        joint = ET.SubElement(robot, "joint", name=j.name, type=j.kind)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=j.link)
        ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(joint, "axis", xyz=_AXES[j.axis])
        # kinematic twin: effort and velocity limits are not modelled
        ET.SubElement(joint, "limit", lower=_num(j.lower), upper=_num(j.upper), effort="0", velocity="0")
        parent = j.link
    ET.SubElement(robot, "link", name=EE_FRAME)
    ee = ET.SubElement(robot, "joint", name=f"{EE_FRAME}_joint", type="fixed")
    ET.SubElement(ee, "parent", link=parent)
    ET.SubElement(ee, "child", link=EE_FRAME)
    ET.SubElement(ee, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.indent(robot)
    header = "<?xml version=\"1.0\"?>\n<!-- HPN arm + PRA (seed 000, Eq. 2-4), generated from the model file -->\n"
    return header + ET.tostring(robot, encoding="unicode") + "\n"


def export_urdf(params: HPNParams | None, path: str | os.PathLike[str]) -> Path:
    """Write the chain as a URDF file; returns the path written."""
    path = Path(path)
    path.write_text(urdf_string(params), encoding="utf-8")
    return path


def load_urdf_model(path: str | os.PathLike[str]) -> pin.Model:
    """Build the Pinocchio model from a URDF written by :func:`export_urdf`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"URDF file not found: {path}")
    model = pin.buildModelFromUrdf(str(path))
    if not model.existFrame(EE_FRAME):
        raise InputError(f"{path}: no '{EE_FRAME}' link")
    if model.nq != NQ:
        raise InputError(f"{path}: {model.nq} joint coordinates, expected {NQ}")
    return model


# ----------------------------------------------------------------------------- evaluation
class HPNPinocchio:
    """FK and the LOCAL end-effector frame Jacobian of a Pinocchio model, in qpsoft's q ordering.

    Args:
        model: from :func:`build_model` or :func:`load_urdf_model`.
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()
        self.frame_id = model.getFrameId(EE_FRAME)

    @classmethod
    def from_params(cls, params: HPNParams | None = None) -> "HPNPinocchio":
        """The twin built joint by joint from parameters (``None``: the packaged model file)."""
        return cls(build_model(params))

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str]) -> "HPNPinocchio":
        """The twin built from a URDF file."""
        return cls(load_urdf_model(path))

    def fk(self, q: Any) -> np.ndarray:
        """World end-effector pose (4, 4) [m] at q (21,), qpsoft ordering."""
        pin.framesForwardKinematics(self.model, self.data, to_pinocchio_q(q))
        return self.data.oMf[self.frame_id].homogeneous.copy()

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(T (4, 4), J (6, 21)): pose and LOCAL frame Jacobian, rows [v; ω], columns in qpsoft order.

        Pinocchio's LOCAL Jacobian maps q̇ to the frame's twist expressed in the frame itself,
        ``[Rᵀ ṗ; vee(Rᵀ Ṙ)]``, which is the body Jacobian J_c of Eq. (7).
        """
        pin.computeJointJacobians(self.model, self.data, to_pinocchio_q(q))  # also the joint placements
        T = pin.updateFramePlacement(self.model, self.data, self.frame_id).homogeneous.copy()
        J = pin.getFrameJacobian(self.model, self.data, self.frame_id, pin.ReferenceFrame.LOCAL)
        return T, J[:, QPSOFT_FROM_PIN]

    def jacobian(self, q: Any) -> np.ndarray:
        """LOCAL frame Jacobian (6, 21) in qpsoft column order (see :meth:`fk_jacobian`)."""
        return self.fk_jacobian(q)[1]

    def __repr__(self) -> str:
        return f"HPNPinocchio(model={self.model.name!r}, nq={self.model.nq}, frame={EE_FRAME!r})"


def main(argv: list[str] | None = None) -> int:
    """Write the URDF of a model file: ``python -m qpsoft.robots.hpn_pinocchio OUT.urdf [--model YAML]``."""
    import argparse

    parser = argparse.ArgumentParser(description="Export the HPN arm + PRA chain as a URDF file.")
    parser.add_argument("out", type=Path, help="URDF file to write")
    parser.add_argument("--model", type=Path, default=None, help="arm model file (default: the packaged one)")
    args = parser.parse_args(argv)
    print(export_urdf(load_hpn_params(args.model), args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
