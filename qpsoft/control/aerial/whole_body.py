"""The whole-body QP of System A (DESIGN §7, beyond the paper's decoupled scheme): one QP per
cycle over the base's acceleration, the arm's servo accelerations and the tilt units' forces,

    min  ½‖W_E (a_E(z) − a_E*)‖² + ½‖W_B (ν̇_B − q̈*_B)‖² + ½‖W_q (q̈_D − q̈_q)‖² + ½ε‖f‖²
    s.t. A f = M_B ν̇_B + h_B − δ(z)                  (Eq. 10, δ of Eq. 9 linear in the accelerations)
         thrust polygon of every unit, (tilt-rate sectors), servo speed / range / acceleration,
         delta workspace box,

with z = [a_B, ω̇_B, q̈_D, f]. The end-effector task a_E(z) = a_B − R_B [r]× ω̇_B + R_B R_D J_D q̈_D + drift
(the second derivative of Eq. 3) is shared between base and arm by the weights; the base task is the
PID virtual acceleration of Eq. (11) and the posture task pulls the arm back to its nominal point. The
base PID's integral term estimates the acceleration the model misses (the arm's weight when δ = 0, a
steady wind); the EE rides on the base, so its task carries the same term.
The servos are position controlled: the QP's q̈_D is integrated into their position reference.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ...compiled import FastFunction
from ...errors import InputError, NoSolutionFound
from ...params import ModelReader, model_path
from ...robots.aerial_dynamics import ArmDynamics
from ...robots.delta import Delta, DeltaMount
from ...robots.omav import Allocation, Omav
from ...solvers import QPProblem, WarmOSQP, solve_qp
from ..limits import ThrustPolygon, build_qp
from ..tasks import LeastSquaresTask
from .base_control import BaseInertia, _cross
from ...solvers.daqp_form import DaqpForm
from .params import CONTROL_FILE, ROBOT_FILE
from .reference import AerialReference
from .wb_form import CycleTerms, WholeBodyForms
from .wb_limits import (ARM, BASE, FORCES, N_Z, BaseDynamicsEquality, EmbeddedRows, FixedRowsTask,
                        ServoAccelerationBounds, WorkspaceBox, embed, tilt_sector_rows)


def _add3(a: list[float], b: list[float]) -> list[float]:
    """a + b of two float 3-lists (numpy's element-wise sum)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return [a0 + b0, a1 + b1, a2 + b2]


ACC_INDEX = [0, 1, 2, 6, 7, 8, 15, 16, 17]  # s, ω̇, q̈ in the arm model's [s, ω, ω̇, q, q̇, q̈]


@dataclass(frozen=True)
class WholeBodyParams:
    """Gains and weights of the whole-body QP (SI), from the ``whole_body`` section of the control file.

    Attributes:
        ee_kp, ee_kd: (3,) EE task gains [1/s², 1/s].
        posture_kp, posture_kd: posture task gains [1/s², 1/s].
        weight_ee, weight_base_linear, weight_base_angular, weight_posture: W of each task residual
            (EE and base linear in m/s², base angular and posture in rad/s²).
        horizon: braking horizon of the servo-range and workspace rows [s].
        servo_accel_max: servo acceleration bound [rad/s²]; workspace_half_width: box half size [m].
    """

    ee_kp: np.ndarray
    ee_kd: np.ndarray
    posture_kp: float
    posture_kd: float
    weight_ee: float
    weight_base_linear: float
    weight_base_angular: float
    weight_posture: float
    horizon: float
    servo_accel_max: float
    workspace_half_width: float

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None, **overrides: Any) -> WholeBodyParams:
        m = ModelReader(model_path(CONTROL_FILE) if path is None else path)
        k = "whole_body."
        kw: dict[str, Any] = dict(
            ee_kp=m.array(k + "ee_kp_s2", (3,), lo=0.0, hi=1e4), ee_kd=m.array(k + "ee_kd_s", (3,), lo=0.0, hi=1e3),
            posture_kp=m.scalar(k + "posture_kp_s2", lo=0.0, hi=1e4), posture_kd=m.scalar(k + "posture_kd_s", lo=0.0, hi=1e3),
            weight_ee=m.scalar(k + "weight_ee", lo=0.0, hi=1e3),
            weight_base_linear=m.scalar(k + "weight_base_linear", lo=0.0, hi=1e3),
            weight_base_angular=m.scalar(k + "weight_base_angular", lo=0.0, hi=1e3),
            weight_posture=m.scalar(k + "weight_posture", lo=0.0, hi=1e3),
            horizon=m.scalar(k + "horizon_s", positive=True, hi=2.0),
            servo_accel_max=m.scalar(k + "servo_accel_max_rad_s2", positive=True, hi=1e5),
            workspace_half_width=m.scalar(k + "workspace_half_width_m", positive=True, hi=0.5))
        kw.update(overrides)
        return cls(**kw)


@dataclass
class WholeBodyResult:
    """One cycle's solution: base accelerations [m/s², rad/s²], servo accelerations [rad/s²], unit
    forces [N], the body wrench they give [N, N m], δ at the solution, the allocation and what was
    substituted."""

    nu_dot: np.ndarray
    qdd: np.ndarray
    forces: np.ndarray
    wrench: np.ndarray
    delta: np.ndarray
    allocation: Allocation
    notes: list[str] = field(default_factory=list)


def coupling_affine_function(arm: ArmDynamics) -> ca.Function:
    """x (18) ↦ [δ(x) (6); vec ∂δ/∂[s, ω̇, q̈] (54, column-major)]; δ is affine in those accelerations
    (Eq. 9), so δ at an x with them zero and this Jacobian give δ at any of them exactly."""
    x = ca.SX.sym("x", 18)
    d = arm.symbolic(x)[0]
    out = ca.vertcat(d, ca.vec(ca.densify(ca.jacobian(d, x)[:, ACC_INDEX])))
    return ca.Function("coupling_affine", [x], [ca.densify(out)])


class WholeBodyQP:
    """The whole-body QP and the servo reference it integrates.

    Args:
        params: gains and weights; delta, mount, omav, arm, base: the controller's models.
        q_nominal: servo angles of the nominal point [rad]; dt: control period [s].
        speed_max: servo speed limit [rad/s]; method: ``qp:daqp`` (active set, direct) or
            ``qp:osqp`` (a persistent workspace warm-started from the last solution).
        compensate: include δ (linearised in z) in the dynamics; False: δ = 0 (uncompensated).
        gravity: [m/s²].
    """

    def __init__(self, params: WholeBodyParams, delta: Delta, mount: DeltaMount, omav: Omav, arm: ArmDynamics,
                 base: BaseInertia, q_nominal: np.ndarray, dt: float, speed_max: float, method: str = "qp:daqp",
                 compensate: bool = True, gravity: float = 9.81, compiled: bool = True) -> None:
        solver = method.split(":", 1)[-1]
        if solver not in ("daqp", "osqp"):
            raise InputError(f"whole-body QP solver must be daqp or osqp, got '{method}'")
        self.params, self.delta, self.mount, self.omav, self.arm, self.base = params, delta, mount, omav, arm, base
        delta.prepare_compiled()  # the compiled FK + Jacobian, built here rather than in a cycle
        self.q_nominal, self.dt, self.speed_max, self.solver = np.asarray(q_nominal, float), float(dt), float(speed_max), solver
        self.compensate, self.gravity = bool(compensate), float(gravity)
        self._coupling = FastFunction(coupling_affine_function(arm), compile=compiled)
        poly = ThrustPolygon(omav.polygon_normals, omav.polygon_offsets).constraint(12)
        self._polygon = EmbeddedRows(embed(poly.G, FORCES), poly.h)
        eps = np.sqrt(omav.params.regularization)
        self._reg = FixedRowsTask.of(embed(eps * np.eye(12), FORCES), np.ones(12))
        # the base and posture tasks' rows and weights (their targets change each cycle)
        self._base_task = FixedRowsTask.of(embed(np.eye(6), BASE), np.r_[np.full(3, params.weight_base_linear),
                                                                         np.full(3, params.weight_base_angular)])
        self._posture_task = FixedRowsTask.of(embed(np.eye(3), ARM), np.full(3, params.weight_posture))
        self._zero3 = np.zeros(3)
        self._ee_rows0 = np.hstack([np.eye(3), np.zeros((3, N_Z - 3))])  # the EE task's constant blocks
        # Eq. (10) rows: −M_B's columns and A in the force columns, formed once
        self._neg_M_lin, self._neg_M_ang = -base.M[:, 0:3], -base.M[:, 3:6]
        self._E_forces = np.zeros((6, N_Z))
        self._E_forces[:, FORCES] = omav.A
        self._warm: WarmOSQP | None = None
        self._forms: dict[tuple[Any, ...], DaqpForm] = {}  # DAQP's arrays per row layout, formed once
        self._direct = WholeBodyForms(self)  # the same, written term by term (the cycle's path)
        self._ws_centre = delta.fk(self.q_nominal)  # the workspace box about the nominal point (F_D)
        self.reset(self.q_nominal)

    @property
    def _ee_weights(self) -> np.ndarray:
        """diag W_E of the EE task (3,), from the current parameters."""
        return np.full(3, self.params.weight_ee)

    @classmethod
    def from_yaml(cls, control_path: str | os.PathLike[str] | None, robot_path: str | os.PathLike[str] | None,
                  **kwargs: Any) -> WholeBodyQP:
        m = ModelReader(model_path(ROBOT_FILE) if robot_path is None else robot_path)
        kwargs.setdefault("speed_max", m.scalar("servo.no_load_speed_rad_s", positive=True))
        return cls(WholeBodyParams.from_yaml(control_path), **kwargs)

    def reset(self, q: Any) -> None:
        """Start the integrated servo reference at ``q`` [rad], at rest; forget the warm start."""
        self.q_cmd, self.qd_cmd = np.asarray(q, float).copy(), np.zeros(3)
        self._z = None

    # ------------------------------------------------------------------ one cycle
    def problem(self, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray, q: np.ndarray,
                qd: np.ndarray, ref: AerialReference, qdd_star: np.ndarray, arm_locked: bool,
                f_virtual: np.ndarray | None, a_integral: np.ndarray,
                tilt_sector: tuple[np.ndarray, float] | None = None, workspace: bool = True) -> tuple[QPProblem, np.ndarray, np.ndarray]:
        """The QP of one cycle from the measured base state (p, R, v [F_W], ω [F_B]) and servo state
        (q, q̇), the base PID's integral term ``a_integral`` [m/s²] (F_W) and the virtual force
        ``f_virtual`` [N] (F_W; None for none), with the affine δ model (δ₀, D) returned beside it."""
        t = self._terms(p, R, v, omega, q, qd, ref, arm_locked, f_virtual, a_integral, tilt_sector, workspace)
        ee = LeastSquaresTask(t.ee_rows, t.a_E, self._ee_weights)
        tasks = [ee, self._base_task.at(qdd_star), self._posture_task.at(t.posture_target), self._reg]
        limits: list[Any] = [self._polygon, t.dynamics, t.servo]
        if t.sector is not None:
            limits.append(t.sector)
        if t.workspace is not None:
            limits.append(t.workspace)
        return build_qp(N_Z, tasks, limits), t.d0, t.D

    def _terms(self, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray, q: np.ndarray,
               qd: np.ndarray, ref: AerialReference, arm_locked: bool, f_virtual: np.ndarray | None,
               a_integral: np.ndarray, tilt_sector: tuple[np.ndarray, float] | None,
               workspace: bool) -> CycleTerms:
        """What changes from cycle to cycle in the QP (:class:`CycleTerms`), for :meth:`problem`
        and the direct DAQP form alike."""
        wp, mount = self.params, self.mount
        p_D, J, J_dot = self.delta.fk_jacobian_dot(q, qd)
        dot = np.dot  # the BLAS calls of `@` without the ufunc dispatch (the same bits)
        # the element-wise sums and products on floats, in numpy's order (the same bits), unpacked: no
        # comprehension or zip objects per cycle
        r = _add3(mount.p_D.tolist(), dot(mount.R_D, p_D).tolist())  # EE point in F_B (Eq. 3)
        rdot, w = dot(mount.R_D, dot(J, qd)).tolist(), omega.tolist()
        p_E = _add3(p.tolist(), dot(R, r).tolist())
        v_E = _add3(v.tolist(), dot(R, _add3(_cross(w, r), rdot)).tolist())
        (x0, x1, x2), (y0, y1, y2), (z0, z1, z2) = (_cross(w, _cross(w, r)), _cross(w, rdot),
                                                    dot(mount.R_D, dot(J_dot, qd)).tolist())
        drift = dot(R, [x0 + 2.0 * y0 + z0, x1 + 2.0 * y1 + z1, x2 + 2.0 * y2 + z2]).tolist()
        ae, kp, pr, kd, vr, ai = (ref.a_E.tolist(), wp.ee_kp.tolist(), ref.p_E.tolist(), wp.ee_kd.tolist(),
                                  ref.v_E.tolist(), np.asarray(a_integral, float).tolist())
        a_E = np.array([ae[0] + kp[0] * (pr[0] - p_E[0]) + kd[0] * (vr[0] - v_E[0]) + ai[0] - drift[0],
                        ae[1] + kp[1] * (pr[1] - p_E[1]) + kd[1] * (vr[1] - v_E[1]) + ai[1] - drift[1],
                        ae[2] + kp[2] * (pr[2] - p_E[2]) + kd[2] * (vr[2] - v_E[2]) + ai[2] - drift[2]])
        r0, r1, r2 = r
        r_hat = np.array([[0.0, -r2, r1], [r2, 0.0, -r0], [-r1, r0, 0.0]])  # lie.hat(r), r checked by the FK
        ee_rows = self._ee_rows0.copy()  # [I, −R [r]×, R R_D J, 0]: the blocks written into a copy of [I, 0, 0, 0]
        ee_rows[:, 3:6], ee_rows[:, 6:9] = dot(-R, r_hat), dot(dot(R, mount.R_D), J)
        kp_n, kd_n = wp.posture_kp, wp.posture_kd
        (n0, n1, n2), (c0, c1, c2), (u0, u1, u2) = self.q_nominal.tolist(), self.q_cmd.tolist(), self.qd_cmd.tolist()
        posture = np.array([kp_n * (n0 - c0) - kd_n * u0, kp_n * (n1 - c1) - kd_n * u1, kp_n * (n2 - c2) - kd_n * u2])
        d0, D = self._delta_model(R, omega, q, qd)
        sector = EmbeddedRows(*tilt_sector_rows(*tilt_sector)) if tilt_sector is not None else None
        box = None
        if workspace:
            box = WorkspaceBox(*self.delta.fk_jacobian(self.q_cmd), self.qd_cmd, self._ws_centre,
                               wp.workspace_half_width, wp.horizon)
        return CycleTerms(ee_rows, a_E, posture, d0, D, self._dynamics(R, omega, d0, D, f_virtual),
                          self._servo_bounds(arm_locked), sector, box)

    def _delta_model(self, R: np.ndarray, omega: np.ndarray, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """δ₀ (at s = R_Bᵀ g, no accelerations) and D = ∂δ/∂[a_B, ω̇_B, q̈_D] (6×9, a_B in F_W)."""
        if not self.compensate:
            return np.zeros(6), np.zeros((6, 9))
        g = np.dot(R.T, [0.0, 0.0, self.gravity])
        x = np.concatenate([g, omega, self._zero3, q, qd, self._zero3])
        out = self._coupling(x)
        D = np.ascontiguousarray(out[6:].reshape(9, 6).T)  # ∂δ/∂[s, ω̇, q̈], stored column-major
        D[:, 0:3] = np.dot(D[:, 0:3], R.T)  # s = R_Bᵀ (a_B + g e_z)
        return out[:6].copy(), D

    def _dynamics(self, R: np.ndarray, omega: np.ndarray, d0: np.ndarray, D: np.ndarray,
                  f_virtual: np.ndarray | None) -> BaseDynamicsEquality:
        h = self.base.inverse_dynamics(R, omega, self._zero3, self._zero3, self.gravity)
        E = self._E_forces.copy()  # zeros with the allocation matrix in the force columns
        E[:, 0:3] = np.dot(self._neg_M_lin, R.T) + D[:, 0:3]
        E[:, 3:6] = self._neg_M_ang + D[:, 3:6]
        E[:, ARM] = D[:, 6:9]
        e = h - d0
        if f_virtual is not None:  # None: no virtual force (nothing to subtract)
            e[:3] -= np.dot(R.T, f_virtual)
        return BaseDynamicsEquality(E, e)

    def _servo_bounds(self, arm_locked: bool) -> ServoAccelerationBounds | EmbeddedRows:
        if arm_locked:  # the arm held: q̈ = 0 as two rows (keeps the workspace structure of the QP fixed)
            return EmbeddedRows(embed(np.vstack([np.eye(3), -np.eye(3)]), ARM), np.zeros(6))
        wp = self.params
        return ServoAccelerationBounds(self.q_cmd, self.qd_cmd, self.delta.q_min, self.delta.q_max, self.speed_max,
                                       wp.servo_accel_max, wp.horizon, self.dt)

    def solve(self, problem: QPProblem) -> np.ndarray:
        """z of ``problem``: DAQP directly, or the persistent OSQP workspace warm-started from the last z."""
        if self.solver == "daqp":
            layout = (0 if problem.G is None else problem.h.size, 0 if problem.A is None else problem.b.size,
                      problem.lb is not None or problem.ub is not None)
            form = self._forms.get(layout)
            if form is None:
                form = self._forms[layout] = DaqpForm(problem)
            else:
                form.load(problem)
            x = form.solve()
            if x is None:
                raise NoSolutionFound(problem, None, "daqp: no solution within the feasibility tolerance", "daqp")
            return x
        if self._warm is None:
            self._warm = WarmOSQP(problem)
        return self._warm.solve(problem).x

    def step(self, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray, q: np.ndarray, qd: np.ndarray,
             ref: AerialReference, qdd_star: np.ndarray, arm_locked: bool, f_virtual: np.ndarray | None,
             a_integral: np.ndarray, tilt_sector: tuple[np.ndarray, float] | None = None,
             tilt_prev: np.ndarray | None = None) -> WholeBodyResult:
        """Solve one cycle and advance the servo reference by the QP's q̈ (held at the nominal angles
        when ``arm_locked``). A QP without a solution is solved again without the workspace rows
        (said in the result's notes); NoSolutionFound if that fails too.

        With DAQP the cycle's terms are written into a :class:`DaqpForm` of its row layout formed
        once (:mod:`.wb_form`): the numbers :meth:`problem` stacks, solved and judged as :meth:`solve` does."""
        notes: list[str] = []
        args = (p, R, v, omega, q, qd, ref, qdd_star, arm_locked, f_virtual, a_integral, tilt_sector)
        z = None
        if self.solver == "daqp":
            t = self._terms(p, R, v, omega, q, qd, ref, arm_locked, f_virtual, a_integral, tilt_sector, True)
            d0, D = t.d0, t.D
            z = self._direct.solve(t, qdd_star, lambda: self.problem(*args)[0])
        else:
            prob, d0, D = self.problem(*args)
            try:
                z = self.solve(prob)
            except NoSolutionFound:
                z = None
        if z is None:
            prob, d0, D = self.problem(*args, workspace=False)
            z = solve_qp(prob, "daqp").x
            notes.append("whole-body QP infeasible with the workspace rows: solved without them")
        self._z = z
        f, qdd = z[FORCES], z[ARM]
        self._integrate(qdd, arm_locked)
        wrench = np.dot(self.omav.A, f)
        alloc = self.omav.allocation_from_forces(f, wrench, "exact", f"whole_body:{self.solver}", tilt_prev)
        return WholeBodyResult(z[BASE], qdd, f, wrench, d0 + np.dot(D, z[0:9]), alloc, notes)

    def _integrate(self, qdd: np.ndarray, arm_locked: bool) -> None:
        """q̇_ref += q̈ dt, q_ref += q̇_ref dt, inside the servo speed and range."""
        if arm_locked:
            self.q_cmd, self.qd_cmd = self.q_nominal.copy(), np.zeros(3)
            return
        dt, v, lo, hi = self.dt, self.speed_max, self.delta.q_min, self.delta.q_max
        q_out, qd_out = [], []
        for q, qd, a in zip(self.q_cmd.tolist(), self.qd_cmd.tolist(), qdd.tolist()):  # floats: numpy.clip's bits
            qd_new = min(max(qd + a * dt, -v), v)
            q_new = q + 0.5 * (qd + qd_new) * dt
            clipped = min(max(q_new, lo), hi)
            q_out.append(clipped)
            qd_out.append(qd_new if clipped == q_new else 0.0)
        self.q_cmd, self.qd_cmd = np.array(q_out), np.array(qd_out)
