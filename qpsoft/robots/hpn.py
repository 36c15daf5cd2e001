"""System S kinematic model: the 4-segment HPN soft arm on the pneumatic rotary actuator (PRA).

Seed 000, Sec. III. Each segment is a prismatic–spherical–prismatic chain with an explicit passive
torsion coordinate (Eq. 2); the arm is their product (Eq. 3) and the PRA adds a base rotation
about z (Eq. 4). Configuration ordering (public API)::

    q = [θ_rot, q¹, q², q³, q⁴] ∈ R²¹,   qⁱ = [d1, θx, θy, θz, d2]   (m, rad)

FK and the task Jacobian J_c (Eq. 7) are CasADi SX expressions compiled once into
``casadi.Function`` objects that take one packed vector. J_c is the derivative of
``pose_error(T(q_n), T(q))`` at q = q_n, i.e. the body (LOCAL-frame) Jacobian; the paper's
column-by-column finite-difference version is kept as :meth:`HPNArm.jacobian_fd`.

Actuation (Sec. III-C): each segment has four airbag arrays at azimuths 0/90/180/270°. The
equivalent inputs ``Pⁱ = [Px, Py, Pz]`` are the differentials ``Px = p(90°) − p(270°)``,
``Py = p(180°) − p(0°)`` and the common mode ``Pz = mean(p)``. Pressurising a chamber lengthens
that side, so Px > 0 gives θx > 0 (tip toward −y) and Py > 0 gives θy > 0 (tip toward +x).
The sparse actuation Jacobian J_a (Eq. 8) maps ΔP to Δq.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from .. import lie
from ..errors import InputError
from ..compiled import FastFunction
from ..params import ModelReader, model_path

N_SEG = 4
Q_PER_SEG = 5
NQ = 1 + Q_PER_SEG * N_SEG  # 21
NQ_ARM = Q_PER_SEG * N_SEG  # 20
TORSION_IDX = np.array([1 + Q_PER_SEG * i + 3 for i in range(N_SEG)])  # 0-based 4, 9, 14, 19
TORSION_IDX_ARM = TORSION_IDX - 1
COORDINATE_NAMES = ["theta_rot"] + [f"seg{i + 1} {c}" for i in range(N_SEG) for c in ("d1", "θx", "θy", "θz", "d2")]
BAR = 1e5  # Pa
MPA = 1e6  # Pa


_SL_T = slice(0, 16)
_SL_J = slice(16, 142)
_SL_TARM = slice(142, 158)
_SL_PHI = slice(158, 159)
_SL_DPHI = slice(159, 179)


@dataclass(frozen=True)
class KinematicsEval:
    """FK, J_c, arm-relative pose and phase at one configuration (see :meth:`HPNArm.evaluate`)."""

    T: np.ndarray  # (4, 4) world pose [m]
    J: np.ndarray  # (6, 21) J_c, body frame
    T_arm: np.ndarray  # (4, 4) arm-relative pose
    phase: float  # [rad] Φ(q_arm), Eq. (10)
    phase_gradient: np.ndarray  # (20,) ∂Φ/∂q_arm


# ----------------------------------------------------------------------------- parameters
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


def load_hpn_params(path: str | Path | None = None) -> HPNParams:
    """Load ``models/hpn_arm.yaml`` (or ``path``) and its actuation-Jacobian file into SI dataclasses."""
    path = Path(path) if path is not None else model_path("hpn_arm.yaml")
    r = ModelReader(path)
    n = int(r.scalar("segments.count", lo=1))
    if n != N_SEG:
        raise InputError(f"{path}: segments.count = {n}; this model is built for {N_SEG} segments")
    s = (N_SEG,)
    ja_path = path.parent / r.text("actuation_jacobian_file")
    ja = ModelReader(ja_path)
    slopes = ActuationSlopes(
        dtheta_x_dPx=np.radians(ja.array("dtheta_x_dPx_deg_per_bar", s)) / BAR,
        dtheta_y_dPy=np.radians(ja.array("dtheta_y_dPy_deg_per_bar", s)) / BAR,
        dd1_dPz=ja.array("dd1_dPz_mm_per_bar", s) * 1e-3 / BAR,
        dd2_dPz=ja.array("dd2_dPz_mm_per_bar", s) * 1e-3 / BAR,
    )
    stroke = np.radians(r.array("pra.stroke_deg", (2,)))
    if not stroke[0] < stroke[1]:
        raise InputError(f"{path}: pra.stroke_deg must be increasing, got {np.degrees(stroke)}")
    pra = PRAParams(
        stroke=(float(stroke[0]), float(stroke[1])),
        k_tau=r.scalar("pra.torque_Nm", positive=True) / (r.scalar("pra.torque_pressure_MPa", positive=True) * MPA),
        p_min=r.scalar("pra.p_min_MPa", lo=0.0) * MPA,
        p_max=r.scalar("pra.p_max_MPa", positive=True) * MPA,
        bias=r.scalar("pra.bias_MPa", lo=0.0) * MPA,
    )
    if not pra.p_min <= pra.bias <= pra.p_max:
        raise InputError(f"{path}: pra.bias_MPa must lie inside [p_min_MPa, p_max_MPa]")
    p_min = r.scalar("chambers.p_min_bar", lo=0.0) * BAR
    p_max = r.scalar("chambers.p_max_bar", positive=True) * BAR
    if not p_min < p_max:
        raise InputError(f"{path}: chambers.p_min_bar must be below p_max_bar")
    return HPNParams(
        length=r.array("segments.length_cm", s, positive=True) * 1e-2,
        elongation=r.array("segments.elongation_ratio_pct", s, lo=0.0) * 1e-2,
        max_bending=np.radians(r.array("segments.max_bending_deg", s, positive=True, hi=180.0)),
        k_bend=np.degrees(r.array("segments.bending_stiffness_Nm_per_deg", s, positive=True)),
        k_torsion=np.degrees(r.array("segments.torsional_stiffness_Nm_per_deg", s, positive=True)),
        d1_fraction=r.scalar("segments.d1_fraction", lo=0.0, hi=1.0),
        chamber_azimuth=np.radians(r.array("chambers.azimuth_deg", s)),
        p_min=p_min,
        p_max=p_max,
        p_rate_max=r.scalar("chambers.p_rate_max_bar_per_s", positive=True) * BAR,
        p_stiffness_ref=r.scalar("chambers.stiffness_reference_bar", positive=True) * BAR,
        pra=pra,
        slopes=slopes,
        initial_user_pose=r.array("initial_pose.user_pose_mm_deg", (6,)),
        control_period=r.scalar("control.period_s", positive=True),
        source=str(path),
    )


@dataclass(frozen=True)
class ConfigLimits:
    """Configuration limits in q-space: ``lb ≤ q ≤ ub`` and ``G q ≤ h`` (from the pressure polytope)."""

    lb: np.ndarray
    ub: np.ndarray
    G: np.ndarray
    h: np.ndarray
    names: list[str] = field(default_factory=list)  # one per row of G, for reporting binding constraints

    def violation(self, q: np.ndarray) -> float:
        """Largest violation [SI units of the row] of any bound or inequality (0 if feasible)."""
        v = max(float(np.max(self.lb - q, initial=0.0)), float(np.max(q - self.ub, initial=0.0)))
        if self.G.size:
            v = max(v, float(np.max(self.G @ q - self.h, initial=0.0)))
        return v


# ----------------------------------------------------------------------------- symbolic model
def _segment_transform(qi: Any) -> Any:
    """Eq. (2): T = Tz(d1) Ry(θy) Rx(θx) Rz(θz) Tz(d2)."""
    d1, tx, ty, tz, d2 = qi[0], qi[1], qi[2], qi[3], qi[4]
    R = ca.mtimes([lie.ca_rot_y(ty), lie.ca_rot_x(tx), lie.ca_rot_z(tz)])
    return ca.mtimes([lie.ca_trans_z(d1), lie.ca_transform(R), lie.ca_trans_z(d2)])


def _arm_transform(q_arm: Any) -> Any:
    """Eq. (3): T_arm = Π T_{i-1}^i."""
    T = ca.SX.eye(4)
    for i in range(N_SEG):
        T = ca.mtimes(T, _segment_transform(q_arm[Q_PER_SEG * i: Q_PER_SEG * (i + 1)]))
    return T


def _body_jacobian(T: Any, q: Any) -> Any:
    """Eq. (7) at q = q_n: d/dq pose_error(T(q_n), T(q)) = [Rᵀ ∂p/∂q; vee(Rᵀ ∂R/∂q)] (LOCAL frame)."""
    R = T[:3, :3]
    p = T[:3, 3]
    Jp = ca.mtimes(R.T, ca.jacobian(p, q))
    cols = []
    for j in range(q.shape[0]):
        dR = ca.reshape(ca.jacobian(ca.vec(R), q[j]), 3, 3)
        cols.append(lie.ca_vee(ca.mtimes(R.T, dR)))
    return ca.vertcat(Jp, ca.horzcat(*cols))


class HPNArm:
    """The HPN arm + PRA kinematic model (controller side).

    Build with :meth:`from_yaml`. All CasADi functions are compiled once in the constructor.

    Args:
        params: the loaded parameters.
        torsion: ``False`` gives the torsion-free variant of the Table II ablation: the torsion
            coordinates are removed from the model (held at zero; their Jacobian columns are zero
            in every layer: estimation, IK and control).
    """

    def __init__(self, params: HPNParams, torsion: bool = True) -> None:
        self.params = params
        self.torsion = torsion
        self.n_q = NQ
        self.n_q_arm = NQ_ARM
        q = ca.SX.sym("q", NQ)
        if not torsion:
            q_used = ca.vertcat(*[0 if j in TORSION_IDX else q[j] for j in range(NQ)])
        else:
            q_used = q
        T_arm = _arm_transform(q_used[1:])
        T = ca.mtimes(lie.ca_transform(lie.ca_rot_z(q_used[0])), T_arm)  # Eq. (4)
        J = _body_jacobian(T, q)
        phi = ca.atan2(T_arm[0, 3], T_arm[1, 3])  # Eq. (10)
        dphi = ca.jacobian(phi, q)[1:].T
        tag = "hpn" if torsion else "hpn_notorsion"
        self._fk = ca.Function(f"{tag}_fk", [q], [T])  # symbolic/VM use (NLPs, batches)
        self._fk_arm = ca.Function(f"{tag}_fk_arm", [q], [T_arm])
        self._q_sym = q
        self._T_sym = T
        self._J_sym = J
        # one packed output: vec(T) 16 | vec(J) 126 | vec(T_arm) 16 | Φ 1 | ∂Φ/∂q_arm 20
        packed = ca.densify(ca.vertcat(ca.vec(T), ca.vec(J), ca.vec(T_arm), phi, dphi))
        self._all = FastFunction(ca.Function(f"{tag}_all", [q], [packed]))
        self._fk_fast = FastFunction(ca.Function(f"{tag}_fk_fast", [q], [ca.densify(ca.vec(T))]))
        self.backend = self._all.backend
        self._batch: dict[int, ca.Function] = {}
        self.torsion_mask = np.ones(NQ)
        self.torsion_mask[TORSION_IDX] = 0.0
        self.active_mask = np.ones(NQ) if torsion else self.torsion_mask.copy()
        self.q0 = self._vertical()
        self.J_a = self._actuation_jacobian()
        self._polytope_names: list[str] = []
        self._polytope = self._input_polytope()
        self._act_cache: tuple[Any, ...] | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_yaml(cls, path: str | Path | None = None, torsion: bool = True) -> "HPNArm":
        """Load the arm from a model file; ``None`` loads the packaged ``models/hpn_arm.yaml``."""
        return cls(load_hpn_params(path), torsion=torsion)

    def torsion_free(self) -> "HPNArm":
        """The torsion-free variant of this model (Table II ablation)."""
        return HPNArm(self.params, torsion=False)

    def with_slopes(self, slopes: ActuationSlopes) -> "HPNArm":
        """The same arm with another actuation Jacobian (e.g. freshly identified)."""
        return HPNArm(replace(self.params, slopes=slopes), torsion=self.torsion)

    def _vertical(self) -> np.ndarray:
        q = np.zeros(NQ)
        for i in range(N_SEG):
            q[1 + Q_PER_SEG * i] = self.params.d1_rest[i]
            q[1 + Q_PER_SEG * i + 4] = self.params.d2_rest[i]
        return q

    # ------------------------------------------------------------------ validation
    def check_q(self, q: Any, name: str = "q") -> np.ndarray:
        """Validate a configuration: shape (21,), finite."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (NQ,):
            raise InputError(f"{name} must have shape ({NQ},) ordered [θ_rot, q¹..q⁴], got {arr.shape}")
        # NaN/inf propagate into the sum; one scalar test is ~1 µs cheaper than np.all(np.isfinite(·))
        if not math.isfinite(arr.sum()):
            raise InputError(f"{name} contains NaN or inf: {arr}")
        return arr

    def full_q(self, q_arm: Any, theta_rot: float = 0.0) -> np.ndarray:
        """Pack ``[θ_rot, q_arm]`` after validating q_arm (20,)."""
        arr = np.asarray(q_arm, dtype=float)
        if arr.shape != (NQ_ARM,):
            raise InputError(f"q_arm must have shape ({NQ_ARM},), got {arr.shape}")
        if not np.all(np.isfinite(arr)) or not np.isfinite(theta_rot):
            raise InputError("q_arm / θ_rot contain NaN or inf")
        return np.concatenate([[theta_rot], arr])

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: Any) -> np.ndarray:
        """World end-effector pose T = R_z(θ_rot) T_arm (Eq. 4), (4, 4) [m]."""
        return self._fk_fast(self.check_q(q)).reshape(4, 4, order="F").copy()

    def fk_arm(self, q_arm: Any) -> np.ndarray:
        """Arm-relative pose T_arm in the arm-base frame S0 (Eq. 3), from q_arm (20,)."""
        out = self._all(self.full_q(q_arm))
        return out[_SL_TARM].reshape(4, 4, order="F").copy()

    def jacobian(self, q: Any) -> np.ndarray:
        """Analytic task Jacobian J_c (Eq. 7), (6, 21): body (LOCAL-frame) Jacobian, [m; rad] per unit q."""
        return self._all(self.check_q(q))[_SL_J].reshape(6, NQ, order="F").copy()

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """FK and J_c in one compiled call."""
        out = self._all(self.check_q(q))
        return out[_SL_T].reshape(4, 4, order="F").copy(), out[_SL_J].reshape(6, NQ, order="F").copy()

    def evaluate(self, q: Any) -> "KinematicsEval":
        """Everything one control step needs at q, from one compiled call."""
        out = self._all(self.check_q(q)).copy()
        return KinematicsEval(
            T=out[_SL_T].reshape(4, 4, order="F"),
            J=out[_SL_J].reshape(6, NQ, order="F"),
            T_arm=out[_SL_TARM].reshape(4, 4, order="F"),
            phase=float(out[_SL_PHI][0]),
            phase_gradient=out[_SL_DPHI] * self.active_mask[1:],
        )

    def jacobian_fd(self, q: Any, h: float = 1e-6) -> np.ndarray:
        """The paper's J_c: forward differences of Eq. (6), one FK per column (reference baseline)."""
        q = self.check_q(q)
        fk = self._fk_fast
        T0 = fk(q).reshape(4, 4, order="F").copy()
        J = np.empty((6, NQ))
        for j in range(NQ):
            dq = q.copy()
            dq[j] += h
            J[:, j] = lie.pose_error_unchecked(T0, fk(dq).reshape(4, 4, order="F")) / h
        return J * self.active_mask

    def jacobian_masked(self, q: Any) -> np.ndarray:
        """J̃_c = J_c diag(d) with the torsion columns zeroed (Eq. 9), for global IK."""
        return self.jacobian(q) * self.torsion_mask

    def fk_batch(self, Q: Any) -> np.ndarray:
        """FK of N configurations (N, 21) → (N, 4, 4), evaluated in one mapped call."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != NQ:
            raise InputError(f"Q must have shape (N, {NQ}), got {Q.shape}")
        if not np.all(np.isfinite(Q)):
            raise InputError("Q contains NaN or inf")
        n = Q.shape[0]
        mapped = self._batch.get(n)
        if mapped is None:  # the compiled FK mapped over n columns, built once per batch size
            mapped = self._batch[n] = self._fk_fast.function.map(n, "serial")
        out = np.asarray(mapped(Q.T))  # (16, N): vec(T) per column
        return out.T.reshape(n, 4, 4).transpose(0, 2, 1)

    # ------------------------------------------------------------------ phase (Eq. 10)
    def phase(self, q_arm: Any) -> float:
        """Arm phase Φ(q_arm) = atan2(T_x, T_y) of the arm-relative tip position, from +y toward +x [rad]."""
        return float(self._all(self.full_q(q_arm))[_SL_PHI][0])

    def phase_unwrapped(self, q_arm: Any, reference: float) -> float:
        """Φ(q_arm) on the branch nearest ``reference`` [rad]: continuous across the −y cut of atan2,
        which the paper's principal value is not (Sec. IV-A.2)."""
        return lie.unwrap_to(self.phase(q_arm), reference)

    def phase_gradient(self, q_arm: Any) -> tuple[float, np.ndarray]:
        """(Φ, ∂Φ/∂q_arm (20,)) in one call."""
        out = self._all(self.full_q(q_arm))
        return float(out[_SL_PHI][0]), out[_SL_DPHI] * self.active_mask[1:]

    # ------------------------------------------------------------------ actuation (Eq. 8)
    def _actuation_jacobian(self) -> np.ndarray:
        s = self.params.slopes
        J = np.zeros((NQ_ARM, 3 * N_SEG))
        for i in range(N_SEG):
            r, c = Q_PER_SEG * i, 3 * i
            J[r + 0, c + 2] = s.dd1_dPz[i]
            J[r + 1, c + 0] = s.dtheta_x_dPx[i]
            J[r + 2, c + 1] = s.dtheta_y_dPy[i]
            J[r + 4, c + 2] = s.dd2_dPz[i]
        return J

    def pressures_to_inputs(self, p: Any) -> np.ndarray:
        """Chamber pressures (16,) [Pa], segment-major, azimuths [0, 90, 180, 270]° → P (12,) = [Px, Py, Pz]×4."""
        p = np.asarray(p, dtype=float)
        if p.shape != (4 * N_SEG,):
            raise InputError(f"arm pressures must have shape ({4 * N_SEG},), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise InputError(f"arm pressures contain NaN or inf: {p}")
        c = p.reshape(N_SEG, 4)
        return np.stack([c[:, 1] - c[:, 3], c[:, 2] - c[:, 0], c.mean(axis=1)], axis=1).ravel()

    def inputs_to_pressures(self, P: Any, tol: float = 1.0, strict: bool = True) -> np.ndarray:
        """Equivalent inputs P (12,) → chamber pressures (16,) [Pa].

        Four chambers and three inputs leave one null mode λ·[1, −1, 1, −1]; λ is set to the middle
        of its feasible interval, which keeps every chamber as far from its limits as possible.
        Raises InputError if P lies outside the feasible polytope by more than ``tol`` Pa, unless
        ``strict`` is False: then each chamber is clipped to its range (what a valve does with an
        out-of-range command), and :meth:`pressures_to_inputs` of the result tells what was applied.
        """
        P = self.check_inputs(P).reshape(N_SEG, 3)
        lo, hi = self.params.p_min, self.params.p_max
        px, py, pz = P[:, 0:1], P[:, 1:2], P[:, 2:3]
        base = np.hstack([pz - py / 2, pz + px / 2, pz + py / 2, pz - px / 2])  # (4 seg, 4 chambers)
        sgn = np.array([1.0, -1.0, 1.0, -1.0])
        lam_lo = np.max(np.where(sgn > 0, lo - base, base - hi), axis=1)
        lam_hi = np.min(np.where(sgn > 0, hi - base, base - lo), axis=1)
        bad = np.flatnonzero(lam_lo > lam_hi + tol)
        if strict and bad.size:
            i = int(bad[0])
            raise InputError(
                f"segment {i + 1}: equivalent inputs [Px, Py, Pz] = {P[i] / BAR} bar "
                "lie outside the chamber-pressure polytope"
            )
        lam = 0.5 * (lam_lo + lam_hi)
        out = np.clip(base + sgn * lam[:, None], lo, hi).ravel()
        return out

    def check_inputs(self, P: Any) -> np.ndarray:
        P = np.asarray(P, dtype=float).ravel()
        if P.shape != (3 * N_SEG,):
            raise InputError(f"equivalent inputs must have {3 * N_SEG} entries [Px, Py, Pz]×4, got {P.shape}")
        if not np.all(np.isfinite(P)):
            raise InputError("equivalent inputs contain NaN or inf")
        return P

    def _input_polytope(self) -> tuple[np.ndarray, np.ndarray]:
        """Feasible equivalent inputs {P : G P ≤ h}: the projection of the chamber box onto P.

        Per segment, with Δ = p_max − p_min: |Px| ≤ Δ, |Py| ≤ Δ,
        |Px| + |Py| ≤ 4 (Pz − p_min) and |Px| + |Py| ≤ 4 (p_max − Pz).
        """
        lo, hi = self.params.p_min, self.params.p_max
        rows, rhs = [], []
        names: list[str] = []
        for i in range(N_SEG):
            names += [f"seg{i + 1}: {n}" for n in ("+Px at full differential", "+Py at full differential",
                                                   "+Px+Py needs common pressure", "+Px+Py at high common pressure",
                                                   "+Px-Py needs common pressure", "+Px-Py at high common pressure",
                                                   "-Px at full differential", "-Py at full differential",
                                                   "-Px+Py needs common pressure", "-Px+Py at high common pressure",
                                                   "-Px-Py needs common pressure", "-Px-Py at high common pressure")]

            def row(px: float, py: float, pz: float) -> np.ndarray:
                r = np.zeros(3 * N_SEG)
                r[3 * i: 3 * i + 3] = [px, py, pz]
                return r
            for sx in (1.0, -1.0):
                rows.append(row(sx, 0, 0)); rhs.append(hi - lo)
                rows.append(row(0, sx, 0)); rhs.append(hi - lo)
                for sy in (1.0, -1.0):
                    rows.append(row(sx, sy, -4.0)); rhs.append(-4.0 * lo)
                    rows.append(row(sx, sy, 4.0)); rhs.append(4.0 * hi)
        self._polytope_names = names
        return np.array(rows), np.array(rhs)

    def input_polytope(self) -> tuple[np.ndarray, np.ndarray]:
        """(G, h) with G P ≤ h the feasible equivalent inputs, SI (Pa)."""
        G, h = self._polytope
        return G.copy(), h.copy()

    def inputs_feasible(self, P: Any, tol: float = 1.0) -> bool:
        G, h = self._polytope
        return bool(np.all(G @ self.check_inputs(P) <= h + tol))

    def q_arm_from_inputs(self, P: Any) -> np.ndarray:
        """The controller's actuation model q_arm = q0_arm + J_a P (Eq. 8 integrated from vertical)."""
        return self.q0[1:] + self.J_a @ self.check_inputs(P)

    # ------------------------------------------------------------------ limits
    def configuration_limits(self, torsion_limit: float = np.pi / 2) -> ConfigLimits:
        """Configuration limits for bounded IK, from the pressure polytope mapped through J_a, the
        Table I bending limits and the PRA stroke.

        Per segment (s = J_a slopes): |θx|/s_x + |θy|/s_y ≤ 4 (d_k − d_k0)/s_k and ≤ 4 (Δ − (d_k − d_k0)/s_k)
        for k = 1, 2 (the polytope of :meth:`input_polytope` with p_min = 0 at the vertical rest),
        |θx|, |θy| ≤ min(Table I max bending, s Δ), and the octagon |θx| + |θy| ≤ √2 θ_max that bounds
        the bending magnitude.
        """
        p = self.params
        dP = p.p_max - p.p_min
        s = p.slopes
        lb = np.full(NQ, -np.inf)
        ub = np.full(NQ, np.inf)
        lb[0], ub[0] = p.pra.stroke
        rows, rhs, names = [], [], []
        for i in range(N_SEG):
            b = 1 + Q_PER_SEG * i
            th_max = min(p.max_bending[i], s.dtheta_x_dPx[i] * dP, s.dtheta_y_dPy[i] * dP)
            lb[b + 1], ub[b + 1] = -th_max, th_max
            lb[b + 2], ub[b + 2] = -th_max, th_max
            lb[b + 3], ub[b + 3] = -torsion_limit, torsion_limit
            for k, (d0, sd) in enumerate(((p.d1_rest[i], s.dd1_dPz[i]), (p.d2_rest[i], s.dd2_dPz[i]))):
                col = b + (0 if k == 0 else 4)
                lb[col], ub[col] = d0, d0 + sd * dP
                for sx in (1.0, -1.0):
                    for sy in (1.0, -1.0):
                        r = np.zeros(NQ)
                        r[b + 1] = sx / s.dtheta_x_dPx[i]
                        r[b + 2] = sy / s.dtheta_y_dPy[i]
                        r_lo = r.copy()
                        r_lo[col] = -4.0 / sd
                        rows.append(r_lo); rhs.append(-4.0 * d0 / sd)
                        names.append(f"seg{i + 1} d{k + 1}: bending needs common pressure")
                        r_hi = r.copy()
                        r_hi[col] = 4.0 / sd
                        rows.append(r_hi); rhs.append(4.0 * dP + 4.0 * d0 / sd)
                        names.append(f"seg{i + 1} d{k + 1}: bending at high common pressure")
            # d1 and d2 are both driven by Pz (Eq. 8): (d1 − d1₀)/s₁ = (d2 − d2₀)/s₂, as two rows
            tie = np.zeros(NQ)
            tie[b], tie[b + 4] = 1.0 / s.dd1_dPz[i], -1.0 / s.dd2_dPz[i]
            off = p.d1_rest[i] / s.dd1_dPz[i] - p.d2_rest[i] / s.dd2_dPz[i]
            rows.extend([tie, -tie]); rhs.extend([off, -off])
            names.extend([f"seg{i + 1}: d1/d2 tied by Pz (Eq. 8)"] * 2)
            for sx in (1.0, -1.0):
                for sy in (1.0, -1.0):
                    r = np.zeros(NQ)
                    r[b + 1], r[b + 2] = sx, sy
                    rows.append(r); rhs.append(np.sqrt(2.0) * p.max_bending[i])
                    names.append(f"seg{i + 1}: bending magnitude (Table I)")
        if not self.torsion:
            lb[TORSION_IDX] = 0.0
            ub[TORSION_IDX] = 0.0
        return ConfigLimits(lb, ub, np.array(rows), np.array(rhs), names)

    def actuation_limits(self, q_n: Any, P: Any, torsion_limit: float = np.pi / 2) -> ConfigLimits:
        """Limits of configurations reachable from the current state, for bounded IK.

        Unlike :meth:`configuration_limits` (absolute, assuming the model's q0 ↔ P = 0), these are
        relative to the estimated configuration ``q_n`` (21,) and the equivalent inputs ``P`` (12,)
        applied now: a configuration q is reachable when q_arm − q_n,arm = J_a ΔP (Eq. 8) with
        P + ΔP inside the chamber-pressure polytope. So when the real arm runs out of pressure
        headroom the IK knows it, whatever the model error in q_n. Rows: the polytope through J_a⁺,
        and d1/d2 tied by Pz relative to q_n (as two inequalities); bounds: the PRA stroke.
        """
        q_n = self.check_q(q_n, "q_n")
        P = self.check_inputs(P)
        G_P, h_P = self._polytope
        if self._act_cache is None:  # constant parts, built once
            Jp = np.linalg.pinv(self.J_a)  # (12, 20)
            G = np.zeros((G_P.shape[0], NQ))
            G[:, 1:] = G_P @ Jp
            s = self.params.slopes
            ties = np.zeros((2 * N_SEG, NQ))
            for i in range(N_SEG):
                b = 1 + Q_PER_SEG * i
                ties[2 * i, b], ties[2 * i, b + 4] = 1.0 / s.dd1_dPz[i], -1.0 / s.dd2_dPz[i]
                ties[2 * i + 1] = -ties[2 * i]
            names = list(self._polytope_names) + [f"seg{i + 1}: d1/d2 tied by Pz (Eq. 8)"
                                                  for i in range(N_SEG) for _ in range(2)]
            lb = np.full(NQ, -np.inf)
            ub = np.full(NQ, np.inf)
            lb[0], ub[0] = self.params.pra.stroke
            lb[TORSION_IDX], ub[TORSION_IDX] = -torsion_limit, torsion_limit
            if not self.torsion:
                lb[TORSION_IDX] = ub[TORSION_IDX] = 0.0
            self._act_cache = (np.vstack([G, ties]), G, G_P, ties, lb, ub, names)
        G_all, G, G_P, ties, lb, ub, names = self._act_cache
        h = np.concatenate([h_P - G_P @ P + G @ q_n, ties @ q_n])
        return ConfigLimits(lb.copy(), ub.copy(), G_all, h, names)

    def __repr__(self) -> str:
        return f"HPNArm(segments={N_SEG}, torsion={self.torsion}, source={self.params.source!r})"
