"""Kinematics of the 3-DoF Clavel delta arm (seed 001, Sec. II-A.2 and IV-B.3).

Convention (all lengths in m, angles in rad, in the delta-base frame F_D, z pointing away from the
base): chain i sits at azimuth γ_i = 0, 2π/3, 4π/3 about z. The platform radius is folded into the
base radius, so each chain ends at the end-effector point ``p`` itself and its elbow is

    c_i(q_i) = R_z(γ_i) · [r_B − r_T + l_P cos q_i, 0, l_P sin q_i]

(the physical elbow is ``c_i + r_T e_i`` with e_i = R_z(γ_i) x̂, the physical wrist ``p + r_T e_i``).
q_i = 0 is the horizontal proximal link; positive q_i swings the elbow away from the base.

The kernel runs on plain floats (no numpy per call): one FK + Jacobian is a few microseconds.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ChainUnreachableError, InputError, SingularConfigurationError, UnreachableError
from ..lie import rot_x
from ..params import ModelReader, model_path

MODEL_FILE = "delta_omav.yaml"
GAMMA = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
_COS_G = tuple(math.cos(g) for g in GAMMA)
_SIN_G = tuple(math.sin(g) for g in GAMMA)


class _Ops:
    """The few scalar functions the FK kernel needs, for floats or CasADi SX."""

    def __init__(self, sqrt: Any, flip: Any) -> None:
        self.sqrt, self.flip = sqrt, flip


def _float_flip(value: float, negative_if: float) -> float:
    return -value if negative_if < 0.0 else value


_FLOAT_OPS = _Ops(math.sqrt, _float_flip)


def _casadi_ops() -> _Ops:
    import casadi as ca

    return _Ops(ca.sqrt, lambda value, negative_if: ca.if_else(negative_if < 0, -value, value))


def _sphere_intersection(c: tuple, r: float, ops: _Ops) -> tuple:
    """Point at distance r from the three centres c (closed form of Eq. 1), root with the larger z."""
    c1, c2, c3 = c
    d21 = (c2[0] - c1[0], c2[1] - c1[1], c2[2] - c1[2])
    d31 = (c3[0] - c1[0], c3[1] - c1[1], c3[2] - c1[2])
    d = ops.sqrt(d21[0] * d21[0] + d21[1] * d21[1] + d21[2] * d21[2])
    ex = (d21[0] / d, d21[1] / d, d21[2] / d)
    ii = ex[0] * d31[0] + ex[1] * d31[1] + ex[2] * d31[2]
    w = (d31[0] - ii * ex[0], d31[1] - ii * ex[1], d31[2] - ii * ex[2])
    j = ops.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    ey = (w[0] / j, w[1] / j, w[2] / j)
    ez = (ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2], ex[0] * ey[1] - ex[1] * ey[0])
    x = 0.5 * d
    y = (ii * ii + j * j - 2.0 * ii * x) / (2.0 * j)
    z = ops.flip(ops.sqrt(r * r - x * x - y * y), ez[2])  # sqrt of a negative: the loop cannot close
    return (c1[0] + x * ex[0] + y * ey[0] + z * ez[0], c1[1] + x * ex[1] + y * ey[1] + z * ez[1],
            c1[2] + x * ex[2] + y * ey[2] + z * ez[2])


@dataclass(frozen=True)
class SingularityReport:
    """Conditioning of the two constraint matrices of Eq. (2) at one configuration.

    Attributes:
        cond_A: 2-norm condition number of A = ∂Γ/∂p (parallel / uncontrollable-motion singularity).
        cond_B: condition number of the diagonal B = ∂Γ/∂q (serial singularity of a chain).
        serial_margin: per chain, the signed angle [rad] of the distal link from the serial
            singularity (0 when the distal link lines up with the proximal link plane, > 0 elbow-out).
        parallel_singular: A is (numerically) singular.
        serial_singular: some chain is at the serial singularity (|serial_margin| below tolerance).
        within_buffer: some chain is closer to the serial singularity than the buffer angle.
    """

    cond_A: float
    cond_B: float
    serial_margin: np.ndarray
    parallel_singular: bool
    serial_singular: bool
    within_buffer: bool

    @property
    def singular(self) -> bool:
        return self.parallel_singular or self.serial_singular


@dataclass(frozen=True)
class WorkspaceMargins:
    """Signed margins [rad] of one configuration to each workspace limit (all ≥ 0 inside)."""

    joint_lower: np.ndarray
    joint_upper: np.ndarray
    buffer: np.ndarray
    swing: np.ndarray
    fold: np.ndarray

    def minimum(self) -> float:
        return float(min(a.min() for a in (self.joint_lower, self.joint_upper, self.buffer, self.swing, self.fold)))

    def violated(self, tol: float = 0.0) -> list[tuple[int, str]]:
        """(1-based chain, limit name) for every limit violated by more than ``tol``."""
        out = []
        for name in ("joint_lower", "joint_upper", "buffer", "swing", "fold"):
            for i, m in enumerate(getattr(self, name)):
                if m < -tol:
                    out.append((i + 1, name))
        return out


def _vec3(x: Any, name: str) -> tuple[float, float, float]:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (3,):
        raise InputError(f"{name} must have shape (3,), got {arr.shape}")
    a, b, c = float(arr[0]), float(arr[1]), float(arr[2])
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise InputError(f"{name} contains NaN or inf: {arr}")
    return a, b, c


def _inv3(m: list[list[float]], scale: float) -> tuple[list[list[float]], float]:
    """Inverse and determinant of a 3×3 matrix by cofactors (plain floats).

    Raises when |det| / scale³ falls below 1e-6 (``scale``: the size of one row).
    """
    (a, b, c), (d, e, f), (g, h, i) = m
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    if abs(det) < 1e-6 * scale ** 3:
        raise SingularConfigurationError("delta: A = dΓ/dp is singular (parallel singularity)")
    r = 1.0 / det
    return [
        [A * r, (c * h - b * i) * r, (b * f - c * e) * r],
        [B * r, (a * i - c * g) * r, (c * d - a * f) * r],
        [C * r, (b * g - a * h) * r, (a * e - b * d) * r],
    ], det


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

    def __repr__(self) -> str:
        return (f"Delta(r_B={self.r_B}, r_T={self.r_T}, l_P={self.l_P}, l_D={self.l_D}, "
                f"q_range=[{self.q_min:.4f}, {self.q_max:.4f}] rad)")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> Delta:
        """The delta of a model file (default: the packaged ``delta_omav.yaml``)."""
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        return cls(
            r_B=m.scalar("delta.r_B_m", positive=True), r_T=m.scalar("delta.r_T_m", lo=0.0),
            l_P=m.scalar("delta.l_P_m", positive=True), l_D=m.scalar("delta.l_D_m", positive=True),
            q_min=m.scalar("delta.q_min_rad"), q_max=m.scalar("delta.q_max_rad"),
            buffer_angle=math.radians(m.scalar("delta.buffer_angle_deg", lo=0.0, hi=90.0)),
            swing_max=math.radians(m.scalar("delta.distal_swing_max_deg", lo=0.0, hi=90.0)),
            elbow_angle_max=math.radians(m.scalar("delta.elbow_angle_max_deg", lo=0.0, hi=180.0)),
        )

    # ------------------------------------------------------------------ geometry of one chain
    def _elbow(self, i: int, qi: float) -> tuple[float, float, float]:
        rr = self._R + self.l_P * math.cos(qi)
        return rr * _COS_G[i], rr * _SIN_G[i], self.l_P * math.sin(qi)

    def _elbow_tangent(self, i: int, qi: float) -> tuple[float, float, float]:
        """∂c_i/∂q_i [m/rad]."""
        s = -self.l_P * math.sin(qi)
        return s * _COS_G[i], s * _SIN_G[i], self.l_P * math.cos(qi)

    def elbows(self, q: Any) -> np.ndarray:
        """Elbow points c_i (rows, offset coordinates) [m]."""
        q = _vec3(q, "q")
        return np.array([self._elbow(i, q[i]) for i in range(3)])

    def loop_closure(self, p: Any, q: Any) -> np.ndarray:
        """Γ_i = ‖p − c_i(q)‖² − l_D² [m²] (Eq. 1); zero on every consistent (p, q)."""
        p, q = _vec3(p, "p"), _vec3(q, "q")
        out = np.empty(3)
        for i in range(3):
            c = self._elbow(i, q[i])
            out[i] = (p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 + (p[2] - c[2]) ** 2 - self.l_D ** 2
        return out

    # ------------------------------------------------------------------ forward kinematics
    def _fk(self, q: tuple[float, float, float]) -> tuple[float, float, float]:
        try:
            return _sphere_intersection(tuple(self._elbow(i, q[i]) for i in range(3)), self.l_D, _FLOAT_OPS)
        except ZeroDivisionError:
            raise SingularConfigurationError(f"delta FK: elbows are coincident or collinear at q = {list(q)}") from None
        except ValueError:
            raise UnreachableError(f"delta FK: the distal links cannot close the loop at q = {list(q)}") from None

    def symbolic_fk(self, q: Any) -> Any:
        """The same FK on a CasADi SX 3-vector (for the dynamics models built from it)."""
        import casadi as ca

        elbows = []
        for i in range(3):
            rr = self._R + self.l_P * ca.cos(q[i])
            elbows.append((rr * _COS_G[i], rr * _SIN_G[i], self.l_P * ca.sin(q[i])))
        return ca.vertcat(*_sphere_intersection(tuple(elbows), self.l_D, _casadi_ops()))

    def fk(self, q: Any) -> np.ndarray:
        """End-effector point p = h_E^D(q) in F_D [m] (closed-form solution of Eq. 1)."""
        return np.array(self._fk(_vec3(q, "q")))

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
        Ai, _ = _inv3(A, 2.0 * self.l_D)
        return [[-Ai[r][c] * B[c] for c in range(3)] for r in range(3)]  # J = −A⁻¹B (Eq. 2)

    def constraint_matrices(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """A = ∂Γ/∂p and B = ∂Γ/∂q of Eq. (2) at q (B is diagonal)."""
        q = _vec3(q, "q")
        A, B = self._AB(self._fk(q), q)
        return np.array(A), np.diag(B)

    def jacobian(self, q: Any) -> np.ndarray:
        """J_D^D(q) = −A⁻¹B [m/rad] (Eq. 2): ṗ = J q̇ in F_D.

        Raises:
            SingularConfigurationError: A is singular (parallel singularity).
        """
        q = _vec3(q, "q")
        return np.array(self._jac(self._fk(q), q))

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(p, J) in one call, sharing the FK."""
        q = _vec3(q, "q")
        p = self._fk(q)
        return np.array(p), np.array(self._jac(p, q))

    def jacobian_dot(self, q: Any, qd: Any) -> np.ndarray:
        """J̇ [m/rad/s] along q̇, from differentiating A J = −B: J̇ = −A⁻¹(Ȧ J + Ḃ)."""
        q, qd = _vec3(q, "q"), _vec3(qd, "qd")
        p = self._fk(q)
        A, Bd = self._AB(p, q)
        Ai, _ = _inv3(A, 2.0 * self.l_D)
        J = np.array([[-Ai[r][c] * Bd[c] for c in range(3)] for r in range(3)])
        pd = J @ np.asarray(qd)
        Adot = np.zeros((3, 3))
        Bdot = np.zeros((3, 3))
        for i in range(3):
            c = np.array(self._elbow(i, q[i]))
            t = np.array(self._elbow_tangent(i, q[i]))
            tt = np.array([-(c[0] - self._R * _COS_G[i]), -(c[1] - self._R * _SIN_G[i]), -c[2]])  # ∂²c/∂q²
            dv, dvd = np.asarray(p) - c, pd - t * qd[i]
            Adot[i] = 2.0 * dvd
            Bdot[i, i] = -2.0 * (dvd @ t + dv @ tt * qd[i])
        return -np.array(Ai) @ (Adot @ J + Bdot)

    def ee_acceleration(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """p̈ = J q̈ + J̇ q̇ [m/s²] in F_D."""
        qdd_ = np.array(_vec3(qdd, "qdd"))
        return self.jacobian(q) @ qdd_ + self.jacobian_dot(q, qd) @ np.array(_vec3(qd, "qd"))

    def joint_motion(self, p: Any, pd: Any, pdd: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) realising an EE point p [m], velocity ṗ and acceleration p̈ in F_D:
        q̇ = J⁻¹ ṗ, q̈ = J⁻¹ (p̈ − J̇ q̇)."""
        pd_, pdd_ = np.array(_vec3(pd, "pd")), np.array(_vec3(pdd, "pdd"))
        q = self.ik(p)
        J = self.jacobian(q)
        qd = np.linalg.solve(J, pd_)
        qdd = np.linalg.solve(J, pdd_ - self.jacobian_dot(q, qd) @ qd)
        return q, qd, qdd

    # ------------------------------------------------------------------ inverse kinematics
    def _ik_chain(self, i: int, p: tuple[float, float, float]) -> float:
        # rotate p into the chain plane; E cos q + F sin q = G, solved with t = tan(q/2)
        x = _COS_G[i] * p[0] + _SIN_G[i] * p[1] - self._R
        y = -_SIN_G[i] * p[0] + _COS_G[i] * p[1]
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
                i + 1, p, f"needs q_{i + 1} = {best:.4f} rad outside the servo range [{self.q_min:.4f}, {self.q_max:.4f}]")
        return best

    def ik(self, p: Any, strict: bool = False) -> np.ndarray:
        """Servo angles q [rad] placing the end-effector point at p [m] (per chain, elbow-out root).

        Args:
            p: end-effector point in F_D [m].
            strict: also enforce the buffer, swing and folding limits of the workspace.

        Raises:
            ChainUnreachableError: (an :class:`UnreachableError`) naming the first chain that cannot reach.
        """
        pt = _vec3(p, "p")
        q = np.array([self._ik_chain(i, pt) for i in range(3)])
        if strict:
            bad = self.margins(q).violated()
            if bad:
                chain, limit = bad[0]
                raise ChainUnreachableError(chain, pt, f"violates the {limit} workspace limit")
        return q

    # ------------------------------------------------------------------ singularities and workspace
    def _distal_angles(self, p, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per chain: serial margin, out-of-plane swing and elbow angle [rad]."""
        serial, swing, elbow = np.empty(3), np.empty(3), np.empty(3)
        for i in range(3):
            c = self._elbow(i, q[i])
            dv = np.array([p[0] - c[0], p[1] - c[1], p[2] - c[2]]) / self.l_D
            u = np.array([math.cos(q[i]) * _COS_G[i], math.cos(q[i]) * _SIN_G[i], math.sin(q[i])])
            t = np.array(self._elbow_tangent(i, q[i])) / self.l_P
            a = np.array([-_SIN_G[i], _COS_G[i], 0.0])
            serial[i] = math.asin(max(-1.0, min(1.0, float(dv @ t))))
            swing[i] = math.asin(max(-1.0, min(1.0, float(dv @ a))))
            elbow[i] = math.acos(max(-1.0, min(1.0, float(dv @ u))))
        return serial, swing, elbow

    def singularity(self, q: Any, tol: float = 1e-6) -> SingularityReport:
        """Conditioning of A and B at q and the flags of Sec. II-A.2 (tolerance on normalized measures)."""
        q = _vec3(q, "q")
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
        q = _vec3(q, "q")
        qa = np.array(q)
        serial, swing, elbow = self._distal_angles(self._fk(q), q)
        return WorkspaceMargins(joint_lower=qa - self.q_min, joint_upper=self.q_max - qa,
                                buffer=serial - self.buffer_angle, swing=self.swing_max - np.abs(swing),
                                fold=self.elbow_angle_max - elbow)

    def in_workspace(self, p: Any) -> bool:
        """Whether p [m] is reachable with every workspace limit respected."""
        try:
            q = self.ik(p)
        except UnreachableError:
            return False
        return self.margins(q).minimum() >= 0.0

    def sample_workspace(self, n: int, rng: np.random.Generator, max_tries: int = 100) -> np.ndarray:
        """n points (rows, [m]) drawn uniformly in joint space and kept inside the workspace."""
        if n < 0:
            raise InputError(f"n must be >= 0, got {n}")
        out: list[np.ndarray] = []
        for _ in range(max_tries * max(n, 1)):
            if len(out) == n:
                break
            q = rng.uniform(self.q_min, self.q_max, size=3)
            try:
                if self.margins(q).minimum() >= 0.0:
                    out.append(self.fk(q))
            except (UnreachableError, SingularConfigurationError):
                continue
        if len(out) < n:
            raise UnreachableError(f"workspace sampling found only {len(out)} of {n} points")
        return np.array(out).reshape(n, 3)

    def cube_fits(self, centre: Any, side: float, n: int = 5) -> bool:
        """Whether the axis-aligned cube of edge ``side`` [m] at ``centre`` lies in the workspace.

        Checked on an n×n×n grid of the cube (corners, edges, faces and interior).
        """
        c = np.array(_vec3(centre, "centre"))
        if not side > 0:
            raise InputError(f"side must be > 0, got {side}")
        ticks = np.linspace(-0.5 * side, 0.5 * side, n)
        return all(self.in_workspace(c + [a, b, d]) for a in ticks for b in ticks for d in ticks)

    def cube_centre_range(self, side: float, z_lo: float = 0.05, z_hi: float = 0.5, step: float = 0.002,
                          n: int = 5) -> tuple[float, float] | None:
        """Range [m] of centre heights z (on the delta axis) where a cube of edge ``side`` fits."""
        zs = [z for z in np.arange(z_lo, z_hi + 1e-12, step) if self.cube_fits([0.0, 0.0, z], side, n)]
        return (float(min(zs)), float(max(zs))) if zs else None


# ---------------------------------------------------------------------------- floating base (Eq. 3–4)
@dataclass(frozen=True)
class DeltaMount:
    """Placement of F_D in the base frame F_B: translation B_p_D [m] and rotation B_R_D."""

    p_D: np.ndarray
    R_D: np.ndarray

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> DeltaMount:
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        return cls(p_D=m.array("delta.mount_offset_m", shape=(3,)),
                   R_D=rot_x(math.radians(m.scalar("delta.mount_rotation_x_deg"))))

    def ee_position(self, delta: Delta, p_B: Any, R_B: Any, q: Any) -> np.ndarray:
        """W_p_E = W_p_B + W_R_B (B_p_D + B_R_D D_p_E(q)) [m] (Eq. 3)."""
        R_B = np.asarray(R_B, dtype=float)
        return np.asarray(p_B, dtype=float) + R_B @ (self.p_D + self.R_D @ delta.fk(q))

    def ee_jacobian(self, delta: Delta, R_B: Any, q: Any) -> np.ndarray:
        """J_E (3×9) with W_v_E = J_E [W_v_B; B_ω_B; q̇_D] (Eq. 4)."""
        R_B = np.asarray(R_B, dtype=float)
        p, J = delta.fk_jacobian(q)
        r = self.p_D + self.R_D @ p
        J_RB = -R_B @ np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return np.hstack([np.eye(3), J_RB, R_B @ self.R_D @ J])

    def joint_targets(self, delta: Delta, p_B: Any, R_B: Any, p_E: Any, strict: bool = False) -> np.ndarray:
        """q_D* = h_E⁻¹(W_p_B, W_R_B, W_p_E^d) [rad] (Eq. 6)."""
        R_B = np.asarray(R_B, dtype=float)
        p_D_E = self.R_D.T @ (R_B.T @ (np.asarray(p_E, dtype=float) - np.asarray(p_B, dtype=float)) - self.p_D)
        return delta.ik(p_D_E, strict=strict)
