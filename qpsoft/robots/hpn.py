"""System S kinematic model: the 4-segment HPN soft arm on the pneumatic rotary actuator (PRA).

Seed 000, Sec. III. Each segment is a prismatic–spherical–prismatic chain with an explicit passive
torsion coordinate (Eq. 2); the arm is their product (Eq. 3) and the PRA adds a base rotation
about z (Eq. 4). Configuration ordering (public API)::

    q = [θ_rot, q¹, q², q³, q⁴] ∈ R²¹,   qⁱ = [d1, θx, θy, θz, d2]   (m, rad)

FK and the task Jacobian J_c (Eq. 7) are CasADi SX expressions compiled once into
``casadi.Function`` objects that take one packed vector. J_c is the derivative of
``pose_error(T(q_n), T(q))`` at q = q_n, i.e. the body (LOCAL-frame) Jacobian; the paper's
column-by-column finite-difference version is kept as :meth:`HPNArm.jacobian_fd`.

The parameters and the configuration layout live in :mod:`~qpsoft.robots.hpn_params`; the
actuation (chamber pressures ↔ equivalent inputs, J_a of Eq. 8, the input polytope and the limits
it implies) in :mod:`~qpsoft.robots.hpn_actuation`. :class:`HPNArm` puts them together, and every
public name of those modules is importable from here as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from .. import lie
from ..compiled import FastFunction
from ..errors import InputError
from . import hpn_actuation as actuation
from .hpn_actuation import ConfigLimits, ReachableLimits
from .hpn_params import (
    BAR,
    COORDINATE_NAMES,
    MPA,
    N_SEG,
    NQ,
    NQ_ARM,
    Q_PER_SEG,
    TORSION_IDX,
    TORSION_IDX_ARM,
    ActuationSlopes,
    HPNParams,
    PRAParams,
    load_hpn_params,
)

__all__ = [
    "BAR", "COORDINATE_NAMES", "MPA", "N_SEG", "NQ", "NQ_ARM", "Q_PER_SEG", "TORSION_IDX", "TORSION_IDX_ARM",
    "ActuationSlopes", "ConfigLimits", "HPNArm", "HPNParams", "KinematicsEval", "PRAParams",
    "load_hpn_params",
]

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
    """Eq. (7) at q = q_n: d/dq pose_error(T(q_n), T(q)) = [Rᵀ ∂p/∂q; vee(Rᵀ ∂R/∂q)], LOCAL frame."""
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
        self._pressures: FastFunction | None = None  # inputs_to_pressures compiled (built on first use)
        self.torsion_mask = np.ones(NQ)
        self.torsion_mask[TORSION_IDX] = 0.0
        self.active_mask = np.ones(NQ) if torsion else self.torsion_mask.copy()
        self.q0 = self._vertical()
        self.J_a = actuation.actuation_jacobian(params.slopes)
        G_P, h_P, self._polytope_names = actuation.input_polytope(params.p_min, params.p_max)
        self._polytope = (G_P, h_P)
        self._reachable: ReachableLimits | None = None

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
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name} must be numbers, got {type(q).__name__}: {exc}") from exc
        if arr.shape != (NQ,):
            raise InputError(f"{name} must have shape ({NQ},) ordered [θ_rot, q¹..q⁴], got {arr.shape}")
        # NaN/inf propagate into q·q, and so does a coordinate beyond ~1e154 (its square overflows; the
        # pose would not be representable): one scalar test, ~1 µs cheaper than np.all(np.isfinite(·))
        if not math.isfinite(arr @ arr):
            raise InputError(f"{name} contains NaN, inf or a value too large for a pose: {arr}")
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

    # ------------------------------------------------------------------ actuation (Eq. 8), see hpn_actuation
    def pressures_to_inputs(self, p: Any) -> np.ndarray:
        """Chamber pressures (16,) [Pa] → equivalent inputs P (12,) [Pa]
        (:func:`.hpn_actuation.pressures_to_inputs`)."""
        return actuation.pressures_to_inputs(p)

    def inputs_to_pressures(self, P: Any, tol: float = 1.0, strict: bool = True) -> np.ndarray:
        """Equivalent inputs P (12,) → chamber pressures (16,) [Pa] in this arm's chamber range;
        ``tol`` [Pa] and ``strict`` as in :func:`.hpn_actuation.inputs_to_pressures`."""
        if type(P) is np.ndarray and P.shape == (3 * N_SEG,) and P.dtype == np.float64:
            f = self._pressures
            if f is None:  # compiled on first use: the same values in one call instead of a dozen numpy ones
                f = self._pressures = FastFunction(actuation.build_pressures_function(self.params.p_min,
                                                                                      self.params.p_max))
            z = f.input
            z[:-1], z[-1] = P, tol
            out = f.evaluate()
            if out[-1] > 0.0 and not (strict and out[-2] > 0.0):  # finite, and inside the polytope or not strict
                return out[:4 * N_SEG].copy()
        return actuation.inputs_to_pressures(P, self.params.p_min, self.params.p_max, tol, strict)

    def check_inputs(self, P: Any) -> np.ndarray:
        """Validate equivalent inputs P (12,) [Pa] (:func:`.hpn_actuation.check_inputs`)."""
        return actuation.check_inputs(P)

    def input_polytope(self) -> tuple[np.ndarray, np.ndarray]:
        """(G, h) with G P ≤ h the feasible equivalent inputs, SI (Pa)."""
        G, h = self._polytope
        return G.copy(), h.copy()

    def inputs_feasible(self, P: Any, tol: float = 1.0) -> bool:
        """Whether P (12,) lies in the input polytope, within ``tol`` [Pa] on every row."""
        G, h = self._polytope
        return bool(np.all(G @ actuation.check_inputs(P) <= h + tol))

    def q_arm_from_inputs(self, P: Any) -> np.ndarray:
        """The controller's actuation model q_arm = q0_arm + J_a P (Eq. 8 integrated from vertical)."""
        return self.q0[1:] + self.J_a @ actuation.check_inputs(P)

    # ------------------------------------------------------------------ limits
    def configuration_limits(self, torsion_limit: float = np.pi / 2) -> ConfigLimits:
        """Absolute configuration limits for bounded IK (:func:`.hpn_actuation.configuration_limits`);
        ``torsion_limit`` [rad] bounds the torsion coordinates."""
        return actuation.configuration_limits(self.params, self.torsion, torsion_limit)

    def actuation_limits(self, q_n: Any, P: Any, torsion_limit: float = np.pi / 2) -> ConfigLimits:
        """Limits of configurations reachable from the current state, for bounded IK.

        Unlike :meth:`configuration_limits` (absolute, assuming the model's q0 ↔ P = 0), these are
        relative to the estimated configuration ``q_n`` (21,) and the equivalent inputs ``P`` (12,)
        applied now (:func:`.hpn_actuation.reachable_limits`). So when the real arm runs out of pressure
        headroom the IK knows it, whatever the model error in q_n. The constant parts are built on
        the first call, with that call's ``torsion_limit`` [rad].
        """
        q_n = self.check_q(q_n, "q_n")
        P = actuation.check_inputs(P)
        if self._reachable is None:
            self._reachable = actuation.reachable_limits(self.params, self.torsion, self.J_a, self._polytope,
                                                         self._polytope_names, torsion_limit)
        return self._reachable.at(q_n, P)

    def __repr__(self) -> str:
        return f"HPNArm(segments={N_SEG}, torsion={self.torsion}, source={self.params.source!r})"
