"""Independent truth for the coupling wrench δ: Pinocchio's closed delta chain (seed 001, Sec. II-B, IV-B.2).

The controller's models (:mod:`qpsoft.robots.aerial_dynamics`) move a handful of lumped bodies along
closed-form kinematics. This module plays the measured arm instead: every link of the real mechanism is
its own body of a Pinocchio tree built from a URDF, and the loops are closed by constraints.

Mechanism, per chain i (axis t_i tangential, e_i radial, γ_i = 0, 2π/3, 4π/3):

* servo joint about t_i at the shoulder r_B e_i (angle −q_i, as in Sec. II-A.2), the motor rotor on
  the same axis turning N times as fast (gear ratio N, rotor inertia J_r);
* proximal link: aluminium tube with a horn clamp at the shoulder;
* elbow block: revolute about t_i at the elbow; its bar along t_i carries two distal rods at ±s/2;
* two distal rods (hollow carbon tubes), each hinged on the elbow block about the bar normal h_i;
  rod "a" carries the wrist block (hinged about h_i), rod "b" closes the parallelogram on it (3D point);
* wrist block: revolute about t_i onto the platform; chain 1's is a tree joint, chains 2 and 3 close
  onto the platform as two coincident points on the wrist axis.

Six revolute joints per parallelogram, as the paper builds them. Passive joints carry viscous + Coulomb
friction τ_f = c_v v + c_c tanh(v / v_s).

Solution, with the base and servo motion prescribed (the servos impose q, q̇, q̈):

* loop closure c(x) = 0 fixes the passive coordinates; J_c v = 0 and J_c a + γ = 0 their rates and
  accelerations (J_c the constraint Jacobian, γ its drift, least squares for the redundant rows);
* the tree's inverse dynamics (RNEA) τ = M a + h, and the constraint forces λ from the passive rows
  J_{c,p}ᵀ λ = τ_p + τ_f;
* δ = −τ_base (the base rows: the wrench the arm exerts on the vehicle, about the F_B origin in F_B
  coordinates, Eq. 9 sign) and the servo load τ_D = −(τ_servo − J_{c,s}ᵀ λ) [N m].

Every constraint joins two bodies that both move with the base, so J_c has zero base columns and δ is
the arm's momentum balance alone: friction and internal forces change τ_D, never δ. The rotors'
angular momentum J_r N q̇ t_i is part of it (the controller's models leave the rotors out). Only the
EE position p = h(q) of Eq. (1) is shared with the controller's kinematics, as the closure's start.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from ..errors import InputError
from ..lie import as_rotation, exp_so3, rot_y, rot_z
from ..params import ModelReader, model_path, models_dir
from ..robots.aerial_dynamics import ArmDynamics, specific_force
from ..robots.delta import GAMMA, MODEL_FILE, Delta
from .delta_urdf import URDF_FILE, TruthGeometry, delta_urdf

CHAINS = range(3)


@dataclass(frozen=True)
class TruthResult:
    """One evaluation of the truth.

    Attributes:
        delta: wrench (6,) [N, N m] the arm exerts on the vehicle through the delta base, reduced to the
            F_B origin, in F_B (the frame and sign of ``ArmDynamics``' δ).
        tau_D: servo output torques (3,) [N m] the arm's links need (friction included, rotor excluded).
        rotor_torque: torque (3,) [N m] at each motor shaft to spin its rotor.
        residual: largest loop-closure error: position [m], velocity [m/s], acceleration [m/s²].
    """

    delta: np.ndarray
    tau_D: np.ndarray
    rotor_torque: np.ndarray
    residual: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ChainMotion:
    """State of the closed chain: tree coordinates ``x``, rates ``v``, accelerations ``a`` (Pinocchio's
    order), constraint Jacobian ``J`` (J_c), pseudoinverse ``pinv`` of its passive columns, ``residual``."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    J: np.ndarray
    pinv: np.ndarray
    residual: dict[str, float]


def _checked(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite array of shape {shape}, got {np.asarray(value).tolist()}")
    return arr


class DeltaTruth:
    """The closed delta chain as a Pinocchio model; see the module docstring for the equations.

    Args:
        geometry: kinematics, mass properties, rotor and friction of the arm (:class:`TruthGeometry`).
        gravity: standard gravity [m/s²], along −z of the world.
    """

    def __init__(self, geometry: TruthGeometry, gravity: float = 9.81) -> None:
        self._setup(geometry, pin.buildModelFromXML(delta_urdf(geometry), pin.JointModelFreeFlyer()), gravity)

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> DeltaTruth:
        """The arm with every link's own inertia (``truth`` section of the model file)."""
        return cls(TruthGeometry.from_yaml(path), _gravity(path))

    @classmethod
    def lumped(cls, path: str | os.PathLike[str] | None = None) -> DeltaTruth:
        """The same mechanism carrying the complete ``ArmDynamics`` bodies, no rotors, no friction.

        With ``delta.rod_spacing_m`` = 0 and point-like hinge blocks in the file, its δ is the complete
        model's exactly: the cross-check of both codes.
        """
        return cls(TruthGeometry.lumped(path), _gravity(path))

    @classmethod
    def from_urdf_file(cls, urdf: str | os.PathLike[str], geometry: TruthGeometry,
                       gravity: float = 9.81) -> DeltaTruth:
        """The model read back from a URDF file written by :func:`write_urdf` (same ``geometry``)."""
        truth = cls.__new__(cls)
        truth._setup(geometry, pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer()), gravity)
        return truth

    def __repr__(self) -> str:
        return (f"DeltaTruth(bodies={self.model.nbodies - 1}, nv={self.model.nv}, "
                f"moving mass={self.moving_mass():.4f} kg)")

    # ------------------------------------------------------------------ model bookkeeping
    def _setup(self, geometry: TruthGeometry, model: pin.Model, gravity: float) -> None:
        if not (math.isfinite(gravity) and gravity >= 0.0):
            raise InputError(f"gravity must be finite and >= 0 m/s², got {gravity}")
        self.geometry, self.model, self.gravity = geometry, model, float(gravity)
        model.gravity = pin.Motion(np.array([0.0, 0.0, -self.gravity]), np.zeros(3))
        self.data = model.createData()
        m = model
        self._v = {m.names[j]: m.joints[j].idx_v for j in range(2, m.njoints)}
        self._q = {m.names[j]: m.joints[j].idx_q for j in range(2, m.njoints)}
        self._servo = [self._v[f"servo{i + 1}"] for i in CHAINS]
        self._rotor = [self._v[f"rotor{i + 1}"] for i in CHAINS]
        active = set(range(6)) | set(self._servo) | set(self._rotor)
        self._passive = [k for k in range(m.nv) if k not in active]
        pairs = [(f"rod{i + 1}b_tip", f"wrist{i + 1}_pin_b") for i in CHAINS]
        pairs += [(f"wrist{i + 1}_axis_{s}", f"platform_axis{i + 1}_{s}") for i in (1, 2) for s in "pm"]
        self.closures = [(m.getFrameId(a), m.getFrameId(b)) for a, b in pairs]

    def moving_mass(self) -> float:
        """Mass [kg] of the bodies that move relative to the vehicle."""
        return float(sum(self.model.inertias[j].mass for j in range(2, self.model.njoints)))

    # ------------------------------------------------------------------ loop closure
    def configuration(self, R_B: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Tree coordinates [m, quaternion, rad] with the loops closed at servo angles q [rad]."""
        g = self.geometry
        x = pin.neutral(self.model)
        x[3:7] = pin.Quaternion(R_B).coeffs()
        p = g.delta.fk(q)
        for i in CHAINS:
            gam = GAMMA[i]
            e, t = rot_z(gam)[:, 0], rot_z(gam)[:, 1]
            R_prox = rot_z(gam) @ rot_y(-q[i])
            elbow = g.delta.r_B * e + g.delta.l_P * R_prox[:, 0]
            n = (p + g.delta.r_T * e - elbow) / g.delta.l_D  # Eq. (1): rod direction, elbow to wrist
            b_loc = R_prox.T @ (n - (n @ t) * t)
            alpha = math.atan2(-b_loc[2], b_loc[0])  # elbow block about t_i
            beta = math.atan2(n @ t, math.hypot(b_loc[0], b_loc[2]))  # rods about the bar normal h_i
            c = i + 1
            for name, angle in ((f"servo{c}", -q[i]), (f"rotor{c}", -g.gear_ratio * q[i]),
                                (f"elbow{c}", alpha), (f"rod{c}a", beta), (f"rod{c}b", beta), (f"wrist{c}", -beta)):
                x[self._q[name]] = angle
            if i == 0:
                x[self._q["platform"]] = q[0] - alpha
        return x

    def _closure(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stacked loop-closure error c(x) [m] and its Jacobian J_c (LOCAL_WORLD_ALIGNED points)."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, x)
        pin.computeJointJacobians(m, d, x)
        pin.updateFramePlacements(m, d)
        c, J = [], []
        for fa, fb in self.closures:
            c.append(d.oMf[fa].translation - d.oMf[fb].translation)
            J.append(pin.getFrameJacobian(m, d, fa, pin.LOCAL_WORLD_ALIGNED)[:3]
                     - pin.getFrameJacobian(m, d, fb, pin.LOCAL_WORLD_ALIGNED)[:3])
        return np.concatenate(c), np.vstack(J)

    def _drift(self, x: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Relative classical acceleration of the closure points [m/s²]: J_c a + γ."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, x, v, a)
        pin.updateFramePlacements(m, d)
        frames = {f for pair in self.closures for f in pair}
        acc = {f: pin.getFrameClassicalAcceleration(m, d, f, pin.LOCAL_WORLD_ALIGNED).linear for f in frames}
        return np.concatenate([acc[fa] - acc[fb] for fa, fb in self.closures])

    def motion(self, R_B: Any, v_B: Any, a_B: Any, omega: Any, domega: Any, q: Any, qd: Any,
               qdd: Any) -> ChainMotion:
        """Every joint's coordinate, rate and acceleration with the loops closed (arguments as
        :meth:`coupling_wrench`)."""
        R_B = as_rotation(R_B, "R_B")
        named = (("v_B", v_B), ("a_B", a_B), ("omega", omega), ("domega", domega), ("q", q), ("qd", qd), ("qdd", qdd))
        v_B, a_B, w, dw, q, qd, qdd = (_checked(k, val, (3,)) for k, val in named)
        x = self.configuration(R_B, q)
        c, J = self._closure(x)
        v, a = np.zeros(self.model.nv), np.zeros(self.model.nv)
        v_loc = R_B.T @ v_B
        v[:6] = np.r_[v_loc, w]
        a[:6] = np.r_[R_B.T @ a_B - np.cross(w, v_loc), dw]  # a free-flyer's acceleration: d/dt of its local twist
        n = self.geometry.gear_ratio
        v[self._servo], a[self._servo] = -qd, -qdd
        v[self._rotor], a[self._rotor] = -n * qd, -n * qdd
        p = self._passive
        # J_{c,p} is rank deficient (the loops are overconstrained); their redundant rows are consistent
        pinv = np.linalg.pinv(J[:, p], rcond=1e-10)
        v[p] = -pinv @ (J @ v)  # J_c v = 0
        drift = self._drift(x, v, a)  # J_c a + γ with the passive accelerations still zero
        a[p] = -pinv @ drift  # J_c a + γ = 0
        residual = {"position_m": float(np.max(np.abs(c))), "velocity_m_s": float(np.max(np.abs(J @ v))),
                    "acceleration_m_s2": float(np.max(np.abs(drift + J[:, p] @ a[p])))}
        return ChainMotion(x, v, a, J, pinv, residual)

    # ------------------------------------------------------------------ dynamics
    def generalized_forces(self, mo: ChainMotion) -> np.ndarray:
        """Joint forces that produce the motion: base wrench and servo and rotor torques of the tree,
        −τ_f at the passive joints (units of each joint: N, N m)."""
        tau = pin.rnea(self.model, self.data, mo.x, mo.v, mo.a)  # τ = M a + h of the open tree
        p = self._passive
        friction = self.geometry.friction.torque(mo.v[p])
        lam = mo.pinv.T @ (tau[p] + friction)  # J_{c,p}ᵀ λ = τ_p + τ_f
        return tau - mo.J.T @ lam

    def constraint_dynamics(self, mo: ChainMotion, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations from Pinocchio's ``constraintDynamics`` for joint forces ``tau`` in state
        ``mo`` (the forward problem, to check :meth:`generalized_forces` against)."""
        models = pin.StdVec_RigidConstraintModel()
        for fa, fb in self.closures:
            A, B = self.model.frames[fa], self.model.frames[fb]
            models.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, self.model, A.parentJoint,
                                                   A.placement, B.parentJoint, B.placement, pin.LOCAL_WORLD_ALIGNED))
        datas = pin.StdVec_RigidConstraintData([c.createData() for c in models])
        pin.initConstraintDynamics(self.model, self.data, models, datas)
        settings = pin.ProximalSettings(1e-14, 1e-8, 200)  # proximal iterations absorb the redundant rows
        tau = _checked("tau", tau, (self.model.nv,))
        return pin.constraintDynamics(self.model, self.data, mo.x, mo.v, tau, models, datas, settings)

    def coupling_wrench(self, R_B: Any, v_B: Any, a_B: Any, omega: Any, domega: Any, q: Any, qd: Any,
                        qdd: Any) -> TruthResult:
        """δ on the vehicle and the servo loads for a prescribed base and servo motion.

        Args:
            R_B: base attitude W_R_B; v_B, a_B: world velocity [m/s] and acceleration [m/s²] of the F_B origin
                (its position does not matter in uniform gravity).
            omega, domega: base body rate [rad/s] and its derivative [rad/s²], in F_B.
            q, qd, qdd: servo angles [rad], rates [rad/s] and accelerations [rad/s²].

        Raises:
            InputError: an argument has the wrong shape or a non-finite entry (named in the message).
        """
        mo = self.motion(R_B, v_B, a_B, omega, domega, q, qd, qdd)
        tau = self.generalized_forces(mo)
        return TruthResult(delta=-tau[:6], tau_D=-tau[self._servo], rotor_torque=-tau[self._rotor],
                           residual=mo.residual)

    def static_wrench(self, R_B: Any, q: Any) -> np.ndarray:
        """δ [N, N m] of the arm held still in hover (zero base and servo motion)."""
        z = np.zeros(3)
        return self.coupling_wrench(R_B, z, z, z, z, q, z, z).delta


def _gravity(path: str | os.PathLike[str] | None) -> float:
    m = ModelReader(model_path(MODEL_FILE) if path is None else path)
    return m.scalar("environment.gravity_m_s2", positive=True, hi=30.0)


def write_urdf(folder: str | os.PathLike[str] | None = None,
               path: str | os.PathLike[str] | None = None) -> Path:
    """Write the truth's URDF (from the model file ``path``) into ``folder`` (default: ``models/``)."""
    out = Path(models_dir() if folder is None else folder) / URDF_FILE
    out.write_text(delta_urdf(TruthGeometry.from_yaml(path)), encoding="utf-8")
    return out



# ---------------------------------------------------------------------------- model validation figures
AXES = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")


def sine_sweep(delta: Delta, duration_s: float = 8.0, rate_hz: float = 100.0, f0_hz: float = 0.5,
               f1_hz: float = 2.5) -> list[dict[str, np.ndarray]]:
    """Motions (keyword arguments of :meth:`DeltaTruth.coupling_wrench`) of a Table I style excitation.

    The EE point sweeps ±4 cm (x, y) and ±3 cm (z) about the workspace centre with the phase
    φ(t) = 2π (f0 t + (f1 − f0) t² / 2T), scaled by 1, 0.75, 1.25 per axis, while the base rocks
    ±0.4 rad at 2 rad/s about a fixed axis and accelerates up to 3 m/s².
    """
    if not (duration_s > 0 and rate_hz > 0 and 0 < f0_hz <= f1_hz):
        raise InputError(f"need duration_s, rate_hz > 0 and 0 < f0_hz <= f1_hz, got {duration_s}, {rate_hz}, "
                         f"{f0_hz}, {f1_hz}")
    centre, amp = np.array([0.0, 0.0, 0.235]), np.array([0.04, 0.04, 0.03])
    ratio = np.array([1.0, 0.75, 1.25])
    axis = np.array([1.0, 0.5, 0.2]) / np.linalg.norm([1.0, 0.5, 0.2])
    out = []
    for t in np.arange(0.0, duration_s, 1.0 / rate_hz):
        ph = 2 * np.pi * (f0_hz * t + 0.5 * (f1_hz - f0_hz) * t * t / duration_s) * ratio
        dph = 2 * np.pi * (f0_hz + (f1_hz - f0_hz) * t / duration_s) * ratio
        ddph = 2 * np.pi * (f1_hz - f0_hz) / duration_s * ratio
        p, pd = centre + amp * np.sin(ph), amp * np.cos(ph) * dph
        pdd = -amp * np.sin(ph) * dph * dph + amp * np.cos(ph) * ddph
        q, qd, qdd = delta.joint_motion(p, pd, pdd)
        out.append({"R_B": exp_so3(0.4 * np.sin(2.0 * t) * axis), "omega": 0.8 * np.cos(2.0 * t) * axis,
                    "domega": -1.6 * np.sin(2.0 * t) * axis,
                    "v_B": np.array([-np.cos(3.0 * t) * 2.0 / 3.0, 0.6 * np.sin(2.5 * t), -0.75 * np.cos(4.0 * t)]),
                    "a_B": np.array([2.0 * np.sin(3.0 * t), 1.5 * np.cos(2.5 * t), 3.0 * np.sin(4.0 * t)]),
                    "q": q, "qd": qd, "qdd": qdd})
    return out


def wrench_errors(truth: DeltaTruth, arms: dict[str, ArmDynamics], motions: list[dict[str, np.ndarray]],
                  gravity: float = 9.81) -> dict[str, np.ndarray]:
    """RMS per axis [N, N m] of the truth's δ (``"truth"``) and of each model's error against it."""
    d_true = np.array([truth.coupling_wrench(**m).delta for m in motions])
    out = {"truth": np.sqrt(np.mean(d_true ** 2, axis=0))}
    for name, arm in arms.items():
        d = np.array([arm.wrench(specific_force(m["R_B"], m["a_B"], gravity), m["omega"], m["domega"], m["q"],
                                 m["qd"], m["qdd"])[0] for m in motions])
        out[name] = np.sqrt(np.mean((d - d_true) ** 2, axis=0))
    return out


def lumped_model_file(folder: str | os.PathLike[str], path: str | os.PathLike[str] | None = None) -> Path:
    """A copy of the model file whose bodies the truth and ``ArmDynamics`` share exactly: rods on one line
    (spacing 0), hinge blocks as points on their hinge (radius 1 µm, no CoM offset)."""
    data = yaml.safe_load(Path(model_path(MODEL_FILE) if path is None else path).read_text(encoding="utf-8"))
    data["delta"]["rod_spacing_m"]["value"] = 0.0
    data["masses"]["hinge_com_offset_m"]["value"] = 0.0
    data["masses"]["hinge_radius_m"]["value"] = 1e-6
    out = Path(folder) / "delta_omav_lumped.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return out


def lumped_agreement(n: int = 50, seed: int = 0,
                     path: str | os.PathLike[str] | None = None) -> dict[str, np.ndarray]:
    """Largest |truth − complete model| of δ (6,) and τ_D (3,) over n random states, both carrying the
    lumped bodies of :func:`lumped_model_file` (the cross-check of the two codes)."""
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        file = lumped_model_file(tmp, path)
        truth, arm = DeltaTruth.lumped(file), ArmDynamics.from_yaml("complete", file)
    worst = {"delta": np.zeros(6), "tau_D": np.zeros(3)}
    for p in arm.delta.sample_workspace(n, rng):
        R_B, a_B = exp_so3(rng.normal(size=3)), 3 * rng.normal(size=3)
        w, dw = 2 * rng.normal(size=3), 10 * rng.normal(size=3)
        q, qd, qdd = arm.delta.ik(p), 3 * rng.normal(size=3), 50 * rng.normal(size=3)
        res = truth.coupling_wrench(R_B, rng.normal(size=3), a_B, w, dw, q, qd, qdd)
        d, tau = arm.wrench(specific_force(R_B, a_B, truth.gravity), w, dw, q, qd, qdd)
        worst["delta"] = np.maximum(worst["delta"], np.abs(res.delta - d))
        worst["tau_D"] = np.maximum(worst["tau_D"], np.abs(res.tau_D - tau))
    return worst


def main(argv: list[str] | None = None) -> int:
    """Print the agreement figures: lumped truth vs complete model, and both models' error on a sine sweep."""
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=8.0, help="sine sweep length [s]")
    args = ap.parse_args(argv)
    row = lambda label, v: print(f"{label:<34}" + " ".join(f"{x:10.3e}" for x in v))  # noqa: E731
    print(" " * 34 + " ".join(f"{a:>10}" for a in AXES) + "   [N, N m]")
    worst = lumped_agreement(seed=args.seed)
    row("(a) max |truth - complete|, lumped", worst["delta"])
    row("(a) same for tau_D [N m]", worst["tau_D"])
    truth = DeltaTruth.from_yaml()
    arms = {m: ArmDynamics.from_yaml(m) for m in ("complete", "simplified")}
    rms = wrench_errors(truth, arms, sine_sweep(truth.geometry.delta, args.duration), truth.gravity)
    row("(b) RMS truth", rms["truth"])
    for name in arms:
        row(f"(b) RMS error {name}", rms[name])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
