"""The simulated HPN arm's statics (DESIGN §5): the arm discretized into m sub-elements per segment as
a Pinocchio chain, its rest shape and stiffness from the chamber pressures (:mod:`.honeycomb`: the
chamber forces balanced on this unit's own stiffness), and the quasi-static
equilibrium ∇U(q) = K(P) (q − q_rest(P)) + g(q) − Jᵀ f_ext = 0 solved by warm-started simplified Newton
(with the end effector optionally locked, the multiplier being the reaction wrench).

Plant configuration ``q`` (Pinocchio, nq = 1 + n_seg (4m + 1)): ``q[0] = θ_rot``; per segment
``[ℓ_0, (θy_k, θx_k, θz_k, ℓ_{k+1}) for k < m]`` with piece lengths ℓ [m] (rest h/2, h, …, h, h/2).
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.linalg import get_lapack_funcs

from .. import lie
from ..errors import EquilibriumError, InputError
from ..robots.hpn import HPNParams
from .arm_gravity import ArmGravity
from .chambers import ChamberPlantParams
from .end_loads import follower_wrench_stiffness
from .honeycomb import FabricatedUnit, HoneycombParams, fabricate, rest_model, segment_rest
from .hpn_params import ArmPlantParams

_P, _RY, _RX, _RZ = 0, 1, 2, 3  # kinds of arm coordinates
_LOCK_TOL = 1e-10  # [m, rad] locked-end constraint tolerance
_CHORD_CONTRACTION = 0.5  # a reused Newton matrix is kept while each step at least halves the residual
_CHORD_STIFFNESS_CHANGE = 0.01  # … and while no stiffness has changed by more than 1 % since it was built
_NO_CONSTRAINT = np.zeros(0)
_NO_JACOBIAN = np.zeros((6, 0))
_ZERO6 = np.zeros(6)
#: per process, the first ArmStatics built from each parameter set (pickled): later ones with the same
#: parameters take its fabricated unit, chain and index arrays (read only) instead of rebuilding them
_PROTOTYPES: dict[bytes, tuple[ArmStatics, pin.Model]] = {}
#: what :meth:`ArmStatics._index` derives from the parameters alone (shared, never written)
_INDEXED = ("kind", "seg", "base_len", "k_bend", "k_axial", "k_ref", "_spread", "_axial", "_scale_index", "rest_model")
_LOG_NEAR_PI_COS = lie._NEAR_PI_COS  # below this cos θ the lock error takes lie's general code
_getrf, _getrs = get_lapack_funcs(("getrf", "getrs"), (np.zeros((2, 2)),))
_max = np.maximum.reduce  # ‖·‖∞ of |v| without the Python wrapper of ndarray.max
_all = np.logical_and.reduce  # ndarray.all without its Python wrapper


# ----------------------------------------------------------------------------- chord test
def _close(k: np.ndarray, k_ref: np.ndarray, k_tol: np.ndarray) -> bool:
    """Every stiffness within :data:`_CHORD_STIFFNESS_CHANGE` of the one a Newton matrix was built with
    (``k_tol`` = that fraction of ``k_ref``)."""
    return k.shape == k_ref.shape and bool(_all(np.abs(k - k_ref) <= k_tol))


# ----------------------------------------------------------------------------- equilibrium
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

    def __init__(self, hpn: HPNParams, arm: ArmPlantParams, chambers: ChamberPlantParams,
                 honeycomb: HoneycombParams) -> None:
        self.hpn, self.arm, self.chambers, self.honeycomb = hpn, arm, chambers, honeycomb
        self.n_seg = len(hpn.length)
        self.m = arm.sub_elements
        key = pickle.dumps((hpn, arm, chambers, honeycomb))
        proto = _PROTOTYPES.get(key)
        if proto is None:
            self.unit: FabricatedUnit = fabricate(hpn.chamber_azimuth, chambers.airbag_size, chambers, honeycomb)
            self.model, self.tool, self.segment_ends = self._build()
            pristine = self.model.copy()  # as built: no payload, default gravity
        else:  # the same unit and chain as an earlier instance: its read-only parts, a model of our own
            self.unit, self.tool, self.segment_ends = proto[0].unit, proto[0].tool, proto[0].segment_ends
            self.model = proto[1].copy()
        self.data = self.model.createData()
        self.nq = self.model.nq
        self._unit_rotor_rate = np.zeros(self.model.nv)  # q̇ = e₀: the PRA turning at 1 rad/s
        self._unit_rotor_rate[0] = 1.0
        self._gravity = ArmGravity(self.model, self.tool)  # g(q) and the free-end residual, compiled
        self._q = self._gravity.q  # the configuration buffer of the iterations: the function's input
        self._tool_inertia = self.model.inertias[self.tool].copy()
        self.payload = 0.0
        self._factor: tuple[np.ndarray, np.ndarray] | None = None  # LU of the last Newton matrix
        self._factor_kind: tuple[bool, bool] | None = None  # (locked, with Jacobian) it was built for
        self._factor_k = np.zeros(0)  # and the stiffness it was built with
        self._factor_k_tol = np.zeros(0)  # … times _CHORD_STIFFNESS_CHANGE
        self.set_gravity(arm.gravity, arm.gravity_direction)
        if proto is None:
            self._index()
            _PROTOTYPES[key] = (self, pristine)
        else:
            for name in _INDEXED:
                setattr(self, name, getattr(proto[0], name))
            self._scale_buf = np.ones(self.n_seg + 1)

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
        self.k_bend = self.hpn.k_bend * self.unit.stiffness[:, 0]  # this unit's Table I values, scattered
        k_torsion = self.hpn.k_torsion * self.unit.stiffness[:, 1]
        self.k_axial = self.arm.axial_stiffness * self.unit.stiffness[:, 2]
        # series split: m bending/torsion springs per segment, axial springs ∝ 1/piece length
        k_ref = np.where(self.kind == _RZ, m * k_torsion[self.seg], m * self.k_bend[self.seg])
        k_ref[is_p] = self.k_axial[self.seg[is_p]] * self.hpn.length[self.seg[is_p]] / self.base_len[is_p]
        self.k_ref = k_ref
        # q_rest[1:] = base_len + spread · rest.ravel(), rest (n_seg, 4) = [θx, θy, ε, θz] per segment
        spread = np.zeros((len(self.kind), 4 * self.n_seg))
        rows = np.arange(len(self.kind))
        column = {_RX: 0, _RY: 1, _P: 2, _RZ: 3}
        for kind, col in column.items():
            on = self.kind == kind
            spread[rows[on], 4 * self.seg[on] + col] = self.base_len[on] if kind == _P else 1.0 / m
        self._spread = spread
        self._axial = self.kind == _P
        self._scale_buf = np.ones(self.n_seg + 1)  # per-segment stiffness scales, then 1.0 for the axial rows
        self._scale_index = np.where(self._axial, self.n_seg, self.seg)
        hpn, arm = self.hpn, self.arm
        self.rest_model = rest_model(self.unit, self.k_bend, self.k_axial, hpn.length, hpn.p_max,
                                     hpn.p_stiffness_ref, arm.stiffness_pressure_gain, arm.bending_saturation,
                                     arm.extension_saturation, self.honeycomb.bend_twist_coupling)

    def set_gravity(self, magnitude: float, direction: np.ndarray) -> None:
        """Gravity [m/s²] along the unit ``direction`` (world)."""
        direction = np.asarray(direction, dtype=float)
        self.model.gravity = pin.Motion(magnitude * direction / np.linalg.norm(direction), np.zeros(3))
        self.has_gravity = magnitude > 0.0
        # gravity along the PRA axis (world z, the first joint's, placed at the identity): turning the
        # rotor leaves g(q) unchanged bit for bit, since Rz(θ)ᵀ maps (0, 0, g_z) onto itself exactly
        # (its z row is [0, 0, 1]) and everything after the first joint sees the same spatial
        # acceleration; g(q) is then keyed on the arm coordinates alone
        g_lin = self.model.gravity.linear
        self._gravity_on_axis = bool(g_lin[0] == 0.0 and g_lin[1] == 0.0)
        self._gravity.set_model_parameters(self.model)
        self._update_load_key()

    def set_payload(self, mass_kg: float) -> None:
        """A point mass [kg] at ``payload_com`` along the tool axis."""
        mass = float(mass_kg)
        if not np.isfinite(mass) or mass < 0.0:
            raise InputError(f"payload mass must be finite and >= 0 kg, got {mass_kg}")
        point = pin.Inertia(mass, np.array([0.0, 0.0, self.arm.payload_com]), np.zeros((3, 3)))
        self.model.inertias[self.tool] = self._tool_inertia + point
        self._gravity.set_model_parameters(self.model)
        self.payload = mass
        self._update_load_key()

    def _update_load_key(self) -> None:
        """:attr:`load_key`: the payload and gravity as exact bits (float.hex keeps −0.0 apart), part of
        what an equilibrium depends on; set where they change (:meth:`set_gravity`, :meth:`set_payload`)."""
        self.load_key = (float(self.payload).hex(), self.has_gravity, self.model.gravity.linear.tobytes())
        self._g_end: list[tuple[tuple[str, bytes], np.ndarray]] = []  # g(q) at the ends of the last solves

    # ------------------------------------------------------------------ rest shape
    def segment_rest_state(self, p_arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Static rest state (n_seg, 4) [θx, θy, ε, θz] and stiffness scale (n_seg,) of this unit at the
        chamber pressures p_arm (16,) [Pa] (:func:`.honeycomb.segment_rest`)."""
        return segment_rest(np.asarray(p_arm, dtype=float), self.rest_model)

    def expand(self, rest: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rest coordinates q_rest[1:] and diagonal stiffness K (n,) of per-segment rest states
        (n_seg, 4) and bending/torsion stiffness scales (n_seg,): each segment's bending and twist
        split evenly over its m sub-elements, its extension over the piece lengths."""
        # the pressure pre-tension stiffens bending and torsion only: the axial rows take the factor 1.0
        # (the last entry of the buffer), k_ref · 1.0 = k_ref exactly
        buf = self._scale_buf
        buf[:-1] = scale
        return self.base_len + self._spread @ rest.ravel(), self.k_ref * buf[self._scale_index]

    def rest_and_stiffness(self, p_arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Static rest coordinates q_rest[1:] and diagonal stiffness K (n,) at the chamber pressures
        p_arm (16,) [Pa] (no hysteresis or creep: those live in the plant's state)."""
        return self.expand(*self.segment_rest_state(p_arm))

    def full_q(self, theta: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([[theta], x])

    # ------------------------------------------------------------------ equilibrium
    def solve(self, theta: float, x_rest: np.ndarray, k: np.ndarray, x0: np.ndarray | None = None,
              wrench_local: np.ndarray | None = None, T_lock: np.ndarray | None = None,
              lam0: np.ndarray | None = None) -> Equilibrium:
        """Newton on K(x − x_rest) + g(q) − J_xᵀ (w + λ) = 0 (+ pose constraint when ``T_lock`` is set).

        Simplified Newton: the factorized Newton matrix of an earlier solve is reused while its steps
        contract the residual by at least :data:`_CHORD_CONTRACTION` (between frames the arm moves
        little, so the matrix barely changes); otherwise it is rebuilt and factorized at the current
        iterate and the step taken with backtracking. The stopping test is the same either way.

        Args:
            theta: [rad] PRA angle (held fixed); x_rest, k: rest shape and stiffness;
            x0: warm start (default x_rest); wrench_local: (6,) [f; τ] applied at the end effector in
            its own frame; T_lock: (4, 4) locked end-effector pose; lam0: multiplier warm start.

        Raises:
            EquilibriumError: no convergence to ``residual_tol`` within the iteration cap.
        """
        locked = T_lock is not None
        need_J = locked or wrench_local is not None
        x = (x_rest if x0 is None else x0).copy()
        lam = np.zeros(6) if lam0 is None or not locked else lam0.copy()  # stays zero unless locked
        w = np.zeros(6) if wrench_local is None else wrench_local
        q = self._q
        q[0] = theta
        self._gravity.x_rest[:] = x_rest  # the residual's inputs of this solve
        self._gravity.k[:] = k
        if locked:
            self._gravity.set_lock(T_lock)
        tol, max_it = self.arm.residual_tol, self.arm.newton_max_iterations
        kind = (locked, need_J)
        reuse = (self._factor is not None and self._factor_kind == kind
                 and _close(k, self._factor_k, self._factor_k_tol))
        evaluate, step = self._evaluate, self._step
        # g(q) at the start is the one the last solve ended with when q is bitwise the same (the warm
        # start that solve's solution; θ counts only when gravity is off the PRA axis, see
        # set_gravity): the compiled g(q) would return the same bits
        start = ("" if self._gravity_on_axis else float(theta).hex(), x.tobytes())
        g_known = next((g_ for key_, g_ in self._g_end if key_ == start), None)
        F, c, g, J, res_f, res_c = evaluate(x, lam, x_rest, k, w, need_J, T_lock, g_known)
        it = 0
        while res_f > tol or res_c > _LOCK_TOL:
            if it >= max_it:
                raise EquilibriumError(
                    f"arm equilibrium did not converge in {it} Newton steps: residual {res_f:.3e} "
                    f"(tolerance {tol:.1e}), constraint {res_c:.3e}"
                )
            merit = res_f + res_c
            trial = None
            if reuse:
                dx, dlam = step(F, c, locked)
                x_new, lam_new = x + dx, lam + dlam if locked else lam
                trial = evaluate(x_new, lam_new, x_rest, k, w, need_J, T_lock)
                if trial[4] + trial[5] > _CHORD_CONTRACTION * merit:
                    trial = None  # the reused matrix no longer contracts: rebuild it here
            if trial is None:
                q[1:] = x
                self._factorize(q, k, w + lam if need_J else None, J, kind)
                reuse = True
                dx, dlam = step(F, c, locked)
                alpha = 1.0
                for _ in range(12):  # backtracking on the residual
                    x_new, lam_new = x + alpha * dx, lam + alpha * dlam if locked else lam
                    trial = evaluate(x_new, lam_new, x_rest, k, w, need_J, T_lock)
                    if trial[4] + trial[5] < merit or alpha < 1e-3:
                        break
                    alpha *= 0.5
            x, lam = x_new, lam_new  # the iterate the trial was evaluated at
            F, c, g, J, res_f, res_c = trial
            it += 1
        tau = -float(g[0])
        if need_J:
            tau += float(J[:, 0] @ (w + lam))
        self._g_end = [((start[0], x.tobytes()), g.copy()), *self._g_end[:1]]  # the last two solves' ends
        return Equilibrium(x, res_f, it, lam, tau)

    def _evaluate(self, x: np.ndarray, lam: np.ndarray, x_rest: np.ndarray, k: np.ndarray, w: np.ndarray,
                  need_J: bool, T_lock: np.ndarray | None, g_known: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
        """(∇U (n,), pose constraint c (6,) or (0,), g(q) (nq,), J LOCAL (6, nq), ‖∇U‖∞, ‖c‖∞) at
        q = [θ, x] (θ in ``self._q[0]``), with ``g_known`` for g(q) of a free end if given, else from
        one compiled call (:mod:`.arm_gravity`; ``x_rest``, ``k`` and the lock written there by
        :meth:`solve`)."""
        q = self._q
        q[1:] = x
        if need_J:
            ag = self._gravity
            ag.load[:] = w + lam
            g, F, J, T, c, cos_angle, res_f, res_c = ag.loaded()
            if T_lock is None:
                return F, _NO_CONSTRAINT, g, J, res_f, 0.0
            if cos_angle < _LOG_NEAR_PI_COS:  # near a half turn: the general code of the SO(3) Log
                c = lie.pose_error_unchecked(T_lock, T)
                res_c = float(_max(np.abs(c)))
            return F, c, g, J, res_f, res_c
        if g_known is not None:
            g = g_known
            F = k * (x - x_rest) + g[1:]
            res_f = float(_max(np.abs(F)))
        else:
            g, F, res_f = self._gravity()
        return F, _NO_CONSTRAINT, g, _NO_JACOBIAN, res_f, 0.0

    def _factorize(self, q: np.ndarray, k: np.ndarray, follower: np.ndarray | None, J: np.ndarray,
                   kind: tuple[bool, bool]) -> None:
        """LU factors of the Newton matrix at q: H (free) or the KKT matrix [[H, −J_xᵀ], [J_x, 0]]
        (locked end), kept for the following steps and solves."""
        H = self._hessian(q, k, follower)
        if kind[0]:
            n = H.shape[0]
            Jx = J[:, 1:]
            A = np.zeros((n + 6, n + 6))
            A[:n, :n] = H
            A[:n, n:] = -Jx.T
            A[n:, :n] = Jx
        else:
            A = H
        self._store_factor(A, k, kind)

    def _store_factor(self, A: np.ndarray, k: np.ndarray, kind: tuple[bool, bool]) -> None:
        """LU-factorize the Newton matrix ``A`` built with stiffness ``k`` and keep it for later steps."""
        lu, piv, info = _getrf(A)
        if info != 0:
            raise EquilibriumError(f"singular Newton matrix of the arm equilibrium (LAPACK getrf info {info})")
        self._factor, self._factor_kind, self._factor_k = (lu, piv), kind, k.copy()
        self._factor_k_tol = _CHORD_STIFFNESS_CHANGE * self._factor_k

    def locked_torque_slope(self, theta: float, eq: Equilibrium, k: np.ndarray, wrench_local: np.ndarray | None,
                            T_lock: np.ndarray) -> float:
        """dτ/dθ [N·m/rad]: the slope of the locked arm's torque on the rotor at its equilibrium ``eq``
        (the torsion spring the PRA works against between frames).

        The implicit function theorem on the equations of :meth:`solve`, G(q, λ) = g(q) − J(q)ᵀ(w + λ)
        (τ = −G₀): at the solution, [[H, −J_xᵀ], [J_x, 0]] [∂x/∂θ; ∂λ/∂θ] = −[∂G_x/∂θ; J_θ] with
        H = K + ∂G_x/∂x, and dτ/dθ = −(∂G₀/∂θ + ∂G₀/∂x · ∂x/∂θ) + J_θᵀ ∂λ/∂θ. The KKT matrix factorized
        here, at the solution, is kept as the Newton matrix of the following solves.
        """
        model, data, q = self.model, self.data, self._q
        q[0] = theta
        q[1:] = eq.x
        load = eq.lam if wrench_local is None else wrench_local + eq.lam
        pin.computeJointJacobians(model, data, q)
        J = pin.getJointJacobian(model, data, self.tool, pin.ReferenceFrame.LOCAL)
        Jw = pin.getJointJacobian(model, data, self.tool, pin.ReferenceFrame.WORLD)
        dG = -follower_wrench_stiffness(Jw, data.oMi[self.tool].homogeneous, load)  # ∂G/∂q
        if self.has_gravity:
            dG += pin.computeGeneralizedGravityDerivatives(model, data, q)
        n = self.nq - 1
        A = np.zeros((n + 6, n + 6))
        A[:n, :n] = dG[1:, 1:]
        A[:n, :n].flat[::n + 1] += k
        A[:n, n:] = -J[:, 1:].T
        A[n:, :n] = J[:, 1:]
        self._store_factor(A, k, (True, True))
        lu, piv = self._factor
        s, _ = _getrs(lu, piv, -np.concatenate([dG[1:, 0], J[:, 0]]), overwrite_b=1)
        return float(-(dG[0, 0] + dG[0, 1:] @ s[:n]) + J[:, 0] @ s[n:])

    def _step(self, F: np.ndarray, c: np.ndarray, locked: bool) -> tuple[np.ndarray, np.ndarray]:
        """(Δx, Δλ) of the factorized Newton system with right-hand side −[F; c]."""
        lu, piv = self._factor
        rhs = -np.concatenate([F, c]) if locked else -F
        step, _ = _getrs(lu, piv, rhs, overwrite_b=1)  # rhs is a fresh array
        if locked:
            n = F.shape[0]
            return step[:n], step[n:]
        return step, _ZERO6

    def _hessian(self, q: np.ndarray, k: np.ndarray, follower: np.ndarray | None) -> np.ndarray:
        """∂(∇U)/∂x at q: K + ∂g/∂x, minus the stiffness of the follower wrench [f; τ] (LOCAL) if any.

        With a follower wrench, its Jacobian and tool pose are read before the gravity derivatives
        overwrite ``self.data``.
        """
        D = None
        if follower is not None:
            pin.computeJointJacobians(self.model, self.data, q)
            Jw = pin.getJointJacobian(self.model, self.data, self.tool, pin.ReferenceFrame.WORLD)
            D = follower_wrench_stiffness(Jw, self.data.oMi[self.tool].homogeneous, follower)[1:, 1:]
        H = np.diag(k)
        if self.has_gravity:
            H += pin.computeGeneralizedGravityDerivatives(self.model, self.data, q)[1:, 1:]
        if D is not None:
            H -= D
        return H

    # ------------------------------------------------------------------ kinematics
    def poses(self, theta: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T_world_ee (4, 4), T_world_segments (n_seg + 1, 4, 4)) at q = [θ, x]."""
        pin.forwardKinematics(self.model, self.data, self.full_q(theta, x))
        oMi = self.data.oMi
        segs = np.stack([oMi[1].homogeneous] + [oMi[j].homogeneous for j in self.segment_ends])
        return oMi[self.tool].homogeneous.copy(), segs

    def tool_pose(self, theta: float, x: np.ndarray) -> np.ndarray:
        """T_world_ee (4, 4) at q = [θ, x], the first of :meth:`poses` without the segment frames."""
        pin.forwardKinematics(self.model, self.data, self.full_q(theta, x))
        return self.data.oMi[self.tool].homogeneous.copy()

    def axis_inertia(self, theta: float, x: np.ndarray) -> float:
        """Arm inertia about the PRA axis at its current shape, M₀₀ [kg·m²] (:meth:`inertia_and_pose`)."""
        return self.inertia_and_pose(theta, x)[0]

    def inertia_and_pose(self, theta: float, x: np.ndarray) -> tuple[float, np.ndarray]:
        """(M₀₀ [kg·m²], T_world_ee (4, 4)) at q = [θ, x] from one compiled call (:mod:`.arm_gravity`).

        M₀₀ = q̇ᵀ M q̇ at the unit rotor rate q̇ = e₀ (twice the kinetic energy, Σᵢ vᵢᵀ Iᵢ vᵢ over the
        bodies): the CRBA's M₀₀ from the bodies' velocities, with the tool pose of the same pass.
        """
        q = self._q
        q[0] = theta
        q[1:] = x
        return self._gravity.axis_inertia_and_pose()
