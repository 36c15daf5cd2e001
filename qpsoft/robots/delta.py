"""Kinematics of the 3-DoF Clavel delta arm (seed 001, Sec. II-A.2 and IV-B.3).

Convention (all lengths in m, angles in rad, in the delta-base frame F_D, z pointing away from the
base): chain i sits at azimuth γ_i = 0, 2π/3, 4π/3 about z. The platform radius is folded into the
base radius, so each chain ends at the end-effector point ``p`` itself and its elbow is

    c_i(q_i) = R_z(γ_i) · [r_B − r_T + l_P cos q_i, 0, l_P sin q_i]

(the physical elbow is ``c_i + r_T e_i`` with e_i = R_z(γ_i) x̂, the physical wrist ``p + r_T e_i``).
q_i = 0 is the horizontal proximal link; positive q_i swings the elbow away from the base.

The kernel runs on plain floats (no numpy per call): one FK + Jacobian is a few microseconds. It
lives in :mod:`~qpsoft.robots.delta_geometry`, the workspace questions (membership, sampling, cube
fit) in :mod:`~qpsoft.robots.delta_workspace` and the floating base (Eq. 3–4, 6) in
:mod:`~qpsoft.robots.delta_floating`; their public names are importable from here as well.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from ..errors import ChainUnreachableError, InputError, ModelFileError, SingularConfigurationError, UnreachableError
from ..params import ModelReader, model_path
from . import delta_fk_compiled as fkc
from . import delta_workspace as workspace
from .delta_floating import DeltaMount
from .delta_geometry import (
    COS_GAMMA,
    GAMMA,
    MODEL_FILE,
    SIN_GAMMA,
    casadi_ops,
    inv3,
    sphere_intersection,
    sphere_intersection_floats,
    vec3,
)
from .delta_ik_compiled import CHAINS_OK, LIMITS_OK
from .delta_workspace import SingularityReport, WorkspaceMargins

__all__ = ["GAMMA", "MODEL_FILE", "ChainUnreachableError", "Delta", "DeltaMount", "SingularityReport",
           "WorkspaceMargins"]


class Delta:
    """The delta arm of Sec. II-A.2 with the workspace limits of Sec. IV-B.3.

    Args:
        r_B: base radius [m] (F_D origin to each shoulder axis).
        r_T: platform radius [m] (end-effector point to each wrist).
        l_P: proximal link length [m].
        l_D: distal link length [m].
        q_min, q_max: servo range [rad].
        buffer_angle: minimum angle [rad] kept between a distal link and the serial singularity.
        swing_max: maximum out-of-plane swing [rad] of a distal parallelogram.
        elbow_angle_max: maximum angle [rad] between proximal and distal link (folding limit).
    """

    def __init__(self, r_B: float, r_T: float, l_P: float, l_D: float, q_min: float = -math.pi / 3,
                 q_max: float = 2 * math.pi / 3, buffer_angle: float = math.radians(10.0),
                 swing_max: float = math.radians(45.0), elbow_angle_max: float = math.radians(150.0)) -> None:
        vals = {"r_B": r_B, "r_T": r_T, "l_P": l_P, "l_D": l_D, "q_min": q_min, "q_max": q_max,
                "buffer_angle": buffer_angle, "swing_max": swing_max, "elbow_angle_max": elbow_angle_max}
        for k, v in vals.items():
            if not math.isfinite(float(v)):
                raise InputError(f"Delta: {k} must be finite, got {v}")
        for k in ("r_B", "l_P", "l_D"):
            if vals[k] <= 0:
                raise InputError(f"Delta: {k} must be > 0, got {vals[k]}")
        if r_T < 0 or r_T >= r_B:
            raise InputError(f"Delta: need 0 <= r_T < r_B, got r_T={r_T}, r_B={r_B}")
        if not q_min < q_max:
            raise InputError(f"Delta: need q_min < q_max, got [{q_min}, {q_max}]")
        self.r_B, self.r_T, self.l_P, self.l_D = float(r_B), float(r_T), float(l_P), float(l_D)
        self.q_min, self.q_max = float(q_min), float(q_max)
        self.buffer_angle, self.swing_max = float(buffer_angle), float(swing_max)
        self.elbow_angle_max = float(elbow_angle_max)
        self._R = self.r_B - self.r_T

    @property
    def _ik_kernel(self) -> Any:
        """The compiled IK with its workspace test for this geometry (a
        :class:`~qpsoft.compiled.FastFunction` of :mod:`.delta_ik_compiled`, built once per process
        and geometry; CasADi is imported at the first call)."""
        from .delta_ik_compiled import ik_kernel

        return ik_kernel((self._R, self.l_P, self.l_D, self.q_min, self.q_max, self.buffer_angle, self.swing_max,
                          self.elbow_angle_max))

    def __repr__(self) -> str:
        return (f"Delta(r_B={self.r_B}, r_T={self.r_T}, l_P={self.l_P}, l_D={self.l_D}, "
                f"q_range=[{self.q_min:.4f}, {self.q_max:.4f}] rad)")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> Delta:
        """The delta of a model file (default: the packaged ``delta_omav.yaml``).

        Lengths up to 2 m (a value in mm falls outside), servo limits within ±2π rad (one in degrees
        falls outside); r_T < r_B and q_min < q_max: ModelFileError naming the file and the key.
        """
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        r_B, r_T = m.scalar("delta.r_B_m", positive=True, hi=2.0), m.scalar("delta.r_T_m", lo=0.0, hi=2.0)
        if not r_T < r_B:
            raise ModelFileError(m.path, "delta.r_T_m", f"must be below delta.r_B_m = {r_B} m, got {r_T} m")
        q_min = m.scalar("delta.q_min_rad", lo=-2.0 * math.pi, hi=2.0 * math.pi)
        q_max = m.scalar("delta.q_max_rad", lo=-2.0 * math.pi, hi=2.0 * math.pi)
        if not q_min < q_max:
            raise ModelFileError(m.path, "delta.q_min_rad", f"must be below delta.q_max_rad = {q_max} rad")
        return cls(
            r_B=r_B, r_T=r_T,
            l_P=m.scalar("delta.l_P_m", positive=True, hi=2.0), l_D=m.scalar("delta.l_D_m", positive=True, hi=2.0),
            q_min=q_min, q_max=q_max,
            buffer_angle=math.radians(m.scalar("delta.buffer_angle_deg", lo=0.0, hi=90.0)),
            swing_max=math.radians(m.scalar("delta.distal_swing_max_deg", lo=0.0, hi=90.0)),
            elbow_angle_max=math.radians(m.scalar("delta.elbow_angle_max_deg", lo=0.0, hi=180.0)),
        )

    # ------------------------------------------------------------------ geometry of one chain
    def _elbow(self, i: int, qi: float) -> tuple[float, float, float]:
        rr = self._R + self.l_P * math.cos(qi)
        return rr * COS_GAMMA[i], rr * SIN_GAMMA[i], self.l_P * math.sin(qi)

    def _elbow_tangent(self, i: int, qi: float) -> tuple[float, float, float]:
        """∂c_i/∂q_i [m/rad]."""
        s = -self.l_P * math.sin(qi)
        return s * COS_GAMMA[i], s * SIN_GAMMA[i], self.l_P * math.cos(qi)

    def elbows(self, q: Any) -> np.ndarray:
        """Elbow points c_i (rows, offset coordinates) [m]."""
        q = vec3(q, "q")
        return np.array([self._elbow(i, q[i]) for i in range(3)])

    def loop_closure(self, p: Any, q: Any) -> np.ndarray:
        """Γ_i = ‖p − c_i(q)‖² − l_D² [m²] (Eq. 1); zero on every consistent (p, q)."""
        p, q = vec3(p, "p"), vec3(q, "q")
        out = np.empty(3)
        for i in range(3):
            c = self._elbow(i, q[i])
            out[i] = (p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 + (p[2] - c[2]) ** 2 - self.l_D ** 2
        return out

    # ------------------------------------------------------------------ forward kinematics
    def _fk(self, q: tuple[float, float, float]) -> tuple[float, float, float]:
        return self._fk_of(tuple(self._elbow(i, q[i]) for i in range(3)), q)

    def _fk_of(self, elbows: tuple, q: tuple[float, float, float]) -> tuple[float, float, float]:
        """The FK point [m] of the elbows c_i(q_i) (rows) of the servo angles q [rad]."""
        try:
            return sphere_intersection_floats(elbows, self.l_D)
        except ZeroDivisionError:
            raise SingularConfigurationError(
                f"delta FK: elbows are coincident or collinear at q = {list(q)}") from None
        except ValueError:
            raise UnreachableError(
                f"delta FK: the distal links cannot close the loop at q = {list(q)}") from None

    def symbolic_fk(self, q: Any) -> Any:
        """The same FK on a CasADi SX 3-vector (for the dynamics models built from it)."""
        import casadi as ca

        elbows = []
        for i in range(3):
            rr = self._R + self.l_P * ca.cos(q[i])
            elbows.append((rr * COS_GAMMA[i], rr * SIN_GAMMA[i], self.l_P * ca.sin(q[i])))
        return ca.vertcat(*sphere_intersection(tuple(elbows), self.l_D, casadi_ops()))

    def fk(self, q: Any) -> np.ndarray:
        """End-effector point p = h_E^D(q) in F_D [m] (closed-form solution of Eq. 1)."""
        return np.array(self._fk(vec3(q, "q")))

    # ------------------------------------------------------------------ differential kinematics
    def _AB(self, p: tuple[float, float, float], q: tuple[float, float, float]):
        A, B = [], []
        for i in range(3):
            c, t = self._elbow(i, q[i]), self._elbow_tangent(i, q[i])
            dv = (p[0] - c[0], p[1] - c[1], p[2] - c[2])
            A.append([2.0 * dv[0], 2.0 * dv[1], 2.0 * dv[2]])  # ∂Γ_i/∂p
            B.append(-2.0 * (dv[0] * t[0] + dv[1] * t[1] + dv[2] * t[2]))  # ∂Γ_i/∂q_i (B is diagonal)
        return A, B

    def _jac(self, p, q) -> list[list[float]]:
        A, B = self._AB(p, q)
        Ai, _ = inv3(A, 2.0 * self.l_D)
        return [[-Ai[r][c] * B[c] for c in range(3)] for r in range(3)]  # J = −A⁻¹B (Eq. 2)

    def constraint_matrices(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """A = ∂Γ/∂p and B = ∂Γ/∂q of Eq. (2) at q (B is diagonal)."""
        q = vec3(q, "q")
        A, B = self._AB(self._fk(q), q)
        return np.array(A), np.diag(B)

    def jacobian(self, q: Any) -> np.ndarray:
        """J_D^D(q) = −A⁻¹B [m/rad] (Eq. 2): ṗ = J q̇ in F_D.

        Raises:
            SingularConfigurationError: A is singular (parallel singularity).
        """
        q = vec3(q, "q")
        return np.array(self._jac(self._fk(q), q))

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(p, J) in one call, sharing the FK (compiled, :mod:`.delta_fk_compiled`; the float kernel
        where the loop cannot close or A is singular, which raises)."""
        q = vec3(q, "q")
        out = fkc.fk_eval(self._fk_kernel, q)
        if out[fkc.OK]:
            return out[fkc.P].copy(), out[fkc.J].reshape(3, 3).copy()  # off the kernel's buffer
        p = self._fk(q)
        return np.array(p), np.array(self._jac(p, q))

    def jacobian_dot(self, q: Any, qd: Any) -> np.ndarray:
        """J̇ [m/rad/s] along q̇, from differentiating A J = −B: J̇ = −A⁻¹(Ȧ J + Ḃ), with per chain
        Ȧ_i = 2 (ṗ − t_i q̇_i)ᵀ and Ḃ_ii = −2 ((ṗ − t_i q̇_i)·t_i + (p − c_i)·∂²c_i/∂q_i² q̇_i)."""
        return self.fk_jacobian_dot(q, qd)[2]

    def fk_jacobian_dot(self, q: Any, qd: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p [m], J [m/rad], J̇ [m/rad/s]) in one call sharing the FK, A, B and A⁻¹: the values of
        :meth:`fk_jacobian` and :meth:`jacobian_dot`."""
        q, qd = vec3(q, "q"), vec3(qd, "qd")
        out = fkc.fk_eval(self._fk_kernel, q).tolist()
        if out[fkc.OK]:  # the float kernel's numbers, compiled (:mod:`.delta_fk_compiled`)
            p, J, a, c, t = out[fkc.P], np.array(out[fkc.J]).reshape(3, 3), out[fkc.AI], out[fkc.ELBOWS], \
                out[fkc.TANGENTS]
            Ai, elbows, tangents = [a[0:3], a[3:6], a[6:9]], [c[0:3], c[3:6], c[6:9]], [t[0:3], t[3:6], t[6:9]]
        else:  # the float kernel, which raises where the loop cannot close or A is singular
            p, J, Ai, elbows, tangents = self._float_terms(q)
        return np.array(p), J, self._jacobian_dot(p, qd, Ai, J, elbows, tangents)

    def _float_terms(self, q: tuple) -> tuple[tuple, np.ndarray, list, list, list]:
        """The float kernel's FK p, J, A⁻¹ and each chain's elbow and elbow tangent at q (the terms
        :meth:`_jacobian_dot` takes); raises where the loop cannot close or A is singular."""
        p = self._fk(q)
        A, Bd = self._AB(p, q)
        Ai, _ = inv3(A, 2.0 * self.l_D)
        J = np.array([[-Ai[r][c] * Bd[c] for c in range(3)] for r in range(3)])
        elbows = [self._elbow(i, q[i]) for i in range(3)]
        tangents = [self._elbow_tangent(i, q[i]) for i in range(3)]
        return p, J, Ai, elbows, tangents

    def prepare_compiled(self) -> None:
        """Build (or load from the cache) the compiled IK and FK + Jacobian of this geometry now, so
        that no later call pays for it (a control loop's first cycles)."""
        _ = self._ik_kernel, self._fk_kernel

    @property
    def _fk_kernel(self) -> Any:
        """The compiled FK, A⁻¹ and J of this geometry (a :class:`~qpsoft.compiled.FastFunction` of
        :mod:`.delta_fk_compiled`, built once per process and geometry)."""
        return fkc.fk_kernel(self._R, self.l_P, self.l_D)

    def _jacobian_dot(self, p: Any, qd: tuple, Ai: list[list[float]], J: np.ndarray, elbows: list,
                      tangents: list) -> np.ndarray:
        """:meth:`jacobian_dot` from the FK point, A⁻¹ and J of validated q, q̇ and the elbows c_i and
        tangents t_i at q."""
        pd = np.dot(J, np.asarray(qd)).tolist()  # np.dot: `@`'s BLAS call, the same bits
        dv, dvd, tan, curv = [], [], [], []  # per chain: p − c, ṗ − t q̇, t = ∂c/∂q, ∂²c/∂q²
        for i in range(3):
            c, t = elbows[i], tangents[i]
            dv.append([p[0] - c[0], p[1] - c[1], p[2] - c[2]])
            dvd.append([pd[0] - t[0] * qd[i], pd[1] - t[1] * qd[i], pd[2] - t[2] * qd[i]])
            tan.append(t)
            curv.append([-(c[0] - self._R * COS_GAMMA[i]), -(c[1] - self._R * SIN_GAMMA[i]), -c[2]])
        DV, DVD, T, TT = np.array(dv), np.array(dvd), np.array(tan), np.array(curv)
        Adot = 2.0 * DVD
        Bdot = np.diag([-2.0 * (np.dot(DVD[0], T[0]) + np.dot(DV[0], TT[0]) * qd[0]),
                        -2.0 * (np.dot(DVD[1], T[1]) + np.dot(DV[1], TT[1]) * qd[1]),
                        -2.0 * (np.dot(DVD[2], T[2]) + np.dot(DV[2], TT[2]) * qd[2])])
        return np.dot(-np.array(Ai), np.dot(Adot, J) + Bdot)

    def ee_acceleration(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """p̈ = J q̈ + J̇ q̇ [m/s²] in F_D."""
        qdd_ = np.array(vec3(qdd, "qdd"))
        return self.jacobian(q) @ qdd_ + self.jacobian_dot(q, qd) @ np.array(vec3(qd, "qd"))

    def joint_motion(self, p: Any, pd: Any, pdd: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) realising an EE point p [m], velocity ṗ and acceleration p̈ in F_D:
        q̇ = J⁻¹ ṗ, q̈ = J⁻¹ (p̈ − J̇ q̇)."""
        pd_, pdd_ = np.array(vec3(pd, "pd")), np.array(vec3(pdd, "pdd"))
        q = self.ik(p)
        J = self.jacobian(q)
        qd = np.linalg.solve(J, pd_)
        qdd = np.linalg.solve(J, pdd_ - self.jacobian_dot(q, qd) @ qd)
        return q, qd, qdd

    # ------------------------------------------------------------------ inverse kinematics
    def _ik_chain(self, i: int, p: tuple[float, float, float]) -> float:
        # rotate p into the chain plane; E cos q + F sin q = G, solved with t = tan(q/2)
        x = COS_GAMMA[i] * p[0] + SIN_GAMMA[i] * p[1] - self._R
        y = -SIN_GAMMA[i] * p[0] + COS_GAMMA[i] * p[1]
        z = p[2]
        E, F = 2.0 * x * self.l_P, 2.0 * z * self.l_P
        G = x * x + y * y + z * z + self.l_P ** 2 - self.l_D ** 2
        disc = E * E + F * F - G * G
        if disc < 0.0:
            reach = math.sqrt(x * x + z * z)
            raise ChainUnreachableError(
                i + 1, p, f"out of reach of the proximal + distal links (in-plane distance {reach:.4f} m, "
                f"out-of-plane offset {y:.4f} m)")
        # (G + E) t² − 2F t + (G − E) = 0, stable form of both roots as angles
        s = math.sqrt(disc)
        qq = F + math.copysign(s, F) if F != 0.0 else s
        roots = (2.0 * math.atan2(qq, G + E), 2.0 * math.atan2(G - E, qq))
        best = None
        for r in roots:
            r = math.remainder(r, 2.0 * math.pi)
            # elbow-out: the distal link points along +∂c/∂q, i.e. dΓ/dq < 0 (B_ii < 0)
            if -x * math.sin(r) + z * math.cos(r) > 0.0:
                best = r
        if best is None:
            raise ChainUnreachableError(i + 1, p, "only the elbow-in (inverted) solution exists")
        if best < self.q_min - 1e-12 or best > self.q_max + 1e-12:
            raise ChainUnreachableError(
                i + 1, p, f"needs q_{i + 1} = {best:.4f} rad outside the servo range "
                f"[{self.q_min:.4f}, {self.q_max:.4f}]")
        return best

    def ik(self, p: Any, strict: bool = False) -> np.ndarray:
        """Servo angles q [rad] placing the end-effector point at p [m] (per chain, elbow-out root).

        Args:
            p: end-effector point in F_D [m].
            strict: also enforce the buffer, swing and folding limits of the workspace.

        Raises:
            ChainUnreachableError: (an :class:`UnreachableError`) naming the first chain that cannot reach.
        """
        pt = vec3(p, "p")
        kernel = self._ik_kernel
        out = kernel(pt).tolist()  # the compiled roots and tests (delta_ik_compiled)
        if out[LIMITS_OK] if strict else out[CHAINS_OK]:  # the float kernel's angles, picked per chain
            return np.array((out[1] if out[2] else out[0], out[4] if out[5] else out[3],
                             out[7] if out[8] else out[6]))
        qt = (self._ik_chain(0, pt), self._ik_chain(1, pt), self._ik_chain(2, pt))
        if strict and not self._within_limits(qt):
            bad = self._margins(qt).violated()
            if bad:
                chain, limit = bad[0]
                raise ChainUnreachableError(chain, pt, f"violates the {limit} workspace limit")
        return np.array(qt)

    # ------------------------------------------------------------------ singularities and workspace
    def _chain_angles(self, p, q, i: int) -> tuple[float, float, float]:
        """Chain i's serial margin, out-of-plane swing and elbow angle [rad], from the unit distal
        direction d = (p − c_i)/l_D against the proximal tangent, the chain-plane normal and the
        proximal direction (plain floats: three 3-vector products)."""
        c = self._elbow(i, q[i])
        d0, d1, d2 = (p[0] - c[0]) / self.l_D, (p[1] - c[1]) / self.l_D, (p[2] - c[2]) / self.l_D
        cq, sq, cg, sg = math.cos(q[i]), math.sin(q[i]), COS_GAMMA[i], SIN_GAMMA[i]
        t = self._elbow_tangent(i, q[i])
        t0, t1, t2 = t[0] / self.l_P, t[1] / self.l_P, t[2] / self.l_P
        return (math.asin(max(-1.0, min(1.0, d0 * t0 + d1 * t1 + d2 * t2))),
                math.asin(max(-1.0, min(1.0, -d0 * sg + d1 * cg))),
                math.acos(max(-1.0, min(1.0, d0 * (cq * cg) + d1 * (cq * sg) + d2 * sq))))

    def _distal_angles(self, p, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per chain (rows of :meth:`_chain_angles`): serial margins, swings and elbow angles [rad]."""
        serial, swing, elbow = zip(*(self._chain_angles(p, q, i) for i in range(3)))
        return np.array(serial), np.array(swing), np.array(elbow)

    def singularity(self, q: Any, tol: float = 1e-6) -> SingularityReport:
        """Conditioning of A and B at q and the flags of Sec. II-A.2 (tolerance on normalized measures)."""
        q = vec3(q, "q")
        p = self._fk(q)
        A, B = self._AB(p, q)
        sA = np.linalg.svd(np.array(A) / (2.0 * self.l_D), compute_uv=False)
        Bn = np.abs(np.array(B)) / (2.0 * self.l_D * self.l_P)
        serial, _, _ = self._distal_angles(p, q)
        cond_A = float(sA[0] / sA[-1]) if sA[-1] > 0 else math.inf
        cond_B = float(Bn.max() / Bn.min()) if Bn.min() > 0 else math.inf
        return SingularityReport(cond_A=cond_A, cond_B=cond_B, serial_margin=serial,
                                 parallel_singular=bool(sA[-1] < tol), serial_singular=bool(Bn.min() < tol),
                                 within_buffer=bool(serial.min() < self.buffer_angle))

    def margins(self, q: Any) -> WorkspaceMargins:
        """Signed margins of q to the servo range, buffer angle, swing and folding limits."""
        return self._margins(vec3(q, "q"))

    def _within_limits(self, q: tuple[float, float, float]) -> bool:
        """Every margin of :meth:`_margins` ≥ 0, from the floats of :meth:`_fk` and
        :meth:`_chain_angles` (each cos q_i, sin q_i formed once) without forming the margins
        (False also where a margin is NaN: :meth:`_margins` then decides)."""
        lP, lD, rad = self.l_P, self.l_D, self._R
        trig = [(math.cos(qi), math.sin(qi)) for qi in q]
        elbows = tuple(((rad + lP * cq) * COS_GAMMA[i], (rad + lP * cq) * SIN_GAMMA[i], lP * sq)
                       for i, (cq, sq) in enumerate(trig))  # :meth:`_elbow`
        p0, p1, p2 = self._fk_of(elbows, q)
        for i in range(3):
            qi, (cq, sq), (c0, c1, c2) = q[i], trig[i], elbows[i]
            if not (qi - self.q_min >= 0.0 and self.q_max - qi >= 0.0):
                return False
            cg, sg, st = COS_GAMMA[i], SIN_GAMMA[i], -lP * sq  # st: :meth:`_elbow_tangent`
            d0, d1, d2 = (p0 - c0) / lD, (p1 - c1) / lD, (p2 - c2) / lD
            t0, t1, t2 = st * cg / lP, st * sg / lP, lP * cq / lP
            if not (math.asin(max(-1.0, min(1.0, d0 * t0 + d1 * t1 + d2 * t2))) - self.buffer_angle >= 0.0
                    and self.swing_max - abs(math.asin(max(-1.0, min(1.0, -d0 * sg + d1 * cg)))) >= 0.0
                    and self.elbow_angle_max
                    - math.acos(max(-1.0, min(1.0, d0 * (cq * cg) + d1 * (cq * sg) + d2 * sq))) >= 0.0):
                return False
        return True

    def _margins(self, q: tuple[float, float, float]) -> WorkspaceMargins:
        """:meth:`margins` of a validated q."""
        qa = np.array(q)
        serial, swing, elbow = self._distal_angles(self._fk(q), q)
        return WorkspaceMargins(joint_lower=qa - self.q_min, joint_upper=self.q_max - qa,
                                buffer=serial - self.buffer_angle, swing=self.swing_max - np.abs(swing),
                                fold=self.elbow_angle_max - elbow)

    def in_workspace(self, p: Any) -> bool:
        """Whether p [m] is reachable with every workspace limit respected."""
        return workspace.in_workspace(self, p)

    def sample_workspace(self, n: int, rng: np.random.Generator, max_tries: int = 100) -> np.ndarray:
        """n points (rows, [m]) drawn uniformly in joint space and kept inside the workspace."""
        return workspace.sample_workspace(self, n, rng, max_tries)

    def cube_fits(self, centre: Any, side: float, n: int = 5) -> bool:
        """Whether the axis-aligned cube of edge ``side`` [m] at ``centre`` [m] lies in the workspace
        (checked on an n×n×n grid)."""
        return workspace.cube_fits(self, centre, side, n)

    def cube_centre_range(self, side: float, z_lo: float = 0.05, z_hi: float = 0.5, step: float = 0.002,
                          n: int = 5) -> tuple[float, float] | None:
        """Range [m] of centre heights z (on the delta axis) where a cube of edge ``side`` [m] fits."""
        return workspace.cube_centre_range(self, side, z_lo, z_hi, step, n)
