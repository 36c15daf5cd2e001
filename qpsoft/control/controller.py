"""The System S controller (Fig. 6): estimate → global IK → PBKS → arm step + PRA step, every period.

:class:`SoftArmController` talks to a robot only through measurements (``t``, ``T_world_ee``,
``theta_rot``, ``valid``) and returns pressure commands, so the simulator and a real robot are
interchangeable. Every step returns a :class:`StepStatus` that reports clipping, fallbacks,
infeasibility and lost measurements; nothing is cut silently.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import lie
from ..errors import InputError
from ..robots.hpn import ConfigLimits, HPNArm
from .allocation import ArmAllocator, IncrementalPID, allocate_pra
from .iterative import IterResult, JacobianSource, PoseNLP, damped_pinv_step, parse_method, small_step_solve
from .params import ControlParams, load_control_params
from .pbks import PBKS


@dataclass(frozen=True)
class Preset:
    """One of the Table II control configurations (DESIGN §4)."""

    name: str
    global_ik: bool  # look-ahead global IK (IV-A.1)
    pbks: bool  # progress-based synchronisation (Alg. 1)
    torsion: bool  # torsion-aware model (False: torsion removed everywhere)
    description: str = ""


PRESETS: dict[str, Preset] = {
    "full": Preset("full", True, True, True, "torsion-aware estimation, global IK, PBKS, task-space arm + PRA PID"),
    "no_pbks": Preset("no_pbks", True, False, True, "as full, but q_d = q_g and θ_d = θ_g (no synchronisation)"),
    "torsion_free": Preset("torsion_free", True, True, False, "as full, with the torsion coordinates removed"),
    "incremental": Preset("incremental", False, False, True,
                          "torsion-aware incremental control on the 6-D goal error through J_c incl. θ_rot"),
}


def get_preset(name: str) -> Preset:
    if name not in PRESETS:
        raise InputError(f"unknown preset '{name}'; choose one of {', '.join(PRESETS)}")
    return PRESETS[name]


@dataclass(frozen=True)
class SolverConfig:
    """How each optimisation step is computed. The default is the bounded QP form of each step
    (configuration and pressure limits hold at every iterate); :meth:`paper_faithful` is Sec. IV as
    published.

    Attributes:
        ik: global IK method, ``"pinv"`` (paper), ``"qp:<solver>"`` or ``"nlp:<solver>"``.
        allocation: arm pressure allocation, ``"pinv"`` (paper) or ``"qp:<solver>"``.
        jacobian: ``"analytic"`` (compiled CasADi) or ``"fd"`` (the paper's finite differences).
        estimation_warm_start: start estimation from the previous estimate instead of the vertical q0
            (the paper's cold start is the default: a warm start drifts along the arm's redundancy).
        step_size: overrides α of estimation and global IK (the paper's small step, e.g. 0.1).
        pbks_mode: ``"realtime"`` (paper's reading) or ``"exact"``.
        unwrap_phase: continuous phase across the −y cut (False: the paper's principal values).
        ik_limits: bounded IK limits, ``"actuation"`` (the pressure headroom left from the applied
            pressures, through J_a, around the estimate) or ``"model"`` (absolute limits of the
            model: pressure polytope from q0, Table I bending, PRA stroke).
        ik_warm_start: start global IK from the previous cycle's q_g (torsion from q_n) instead of
            reinitialising it from q_n as the paper does; near convergence it then needs ~1 step.
    """

    ik: str = "qp:daqp"
    allocation: str = "qp:daqp"
    jacobian: str = "analytic"
    estimation_warm_start: bool = False
    step_size: float | None = None
    pbks_mode: str = "realtime"
    unwrap_phase: bool = True
    ik_limits: str = "actuation"
    ik_warm_start: bool = False

    @classmethod
    def paper_faithful(cls) -> "SolverConfig":
        """Finite-difference Jacobians and small-step pseudoinverse iterations from q0, as in Sec. IV."""
        return cls(ik="pinv", allocation="pinv", jacobian="fd", estimation_warm_start=False, step_size=0.1,
                   unwrap_phase=False)


@dataclass
class StepStatus:
    """What happened in one control cycle."""

    t: float
    measurement_lost: bool = False
    estimation_iters: int = 0
    estimation_converged: bool = True
    ik_status: str = ""
    ik_iters: int = 0
    ik_converged: bool = True
    ik_binding: list[str] = field(default_factory=list)
    pbks_status: str = ""
    k_arm: float = 1.0
    k_rot: float = 1.0
    arm_clipped: bool = False
    arm_scale: float = 1.0
    pra_clipped: bool = False
    theta_d_clipped: bool = False
    task_step_limited: bool = False
    fallbacks: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)  # [s] per stage

    @property
    def nominal(self) -> bool:
        """True when nothing was lost, clipped, limited or fell back."""
        return not (self.measurement_lost or self.arm_clipped or self.pra_clipped or self.theta_d_clipped
                    or self.fallbacks or not self.ik_converged or not self.estimation_converged)

    def flags(self) -> str:
        out = []
        for name in ("measurement_lost", "arm_clipped", "pra_clipped", "theta_d_clipped", "task_step_limited"):
            if getattr(self, name):
                out.append(name)
        if not self.estimation_converged:
            out.append("estimation_not_converged")
        if not self.ik_converged:
            out.append(f"ik_{self.ik_status}")
        out.extend(self.fallbacks)
        return ";".join(out)


@dataclass
class Command:
    arm_pressures: np.ndarray  # (16,) [Pa]
    pra_pressures: np.ndarray  # (2,) [p_r, p_l] [Pa]
    status: StepStatus


def _ik_score(res: IterResult) -> float:
    """Weighted residual for comparing IK results: mm + deg."""
    mm, deg = lie.error_norms(res.residual)
    return mm + deg


class SoftArmController:
    """The System S pose controller.

    Args:
        arm: controller model (default: the packaged HPN model). The torsion-free preset derives its
            own torsion-free variant from it.
        params: shared settings/gains (default: ``models/hpn_control.yaml``).
        preset: ``"full"``, ``"no_pbks"``, ``"torsion_free"`` or ``"incremental"``.
        solvers: how the optimisation steps are computed (:class:`SolverConfig`).
    """

    def __init__(self, arm: HPNArm | None = None, params: ControlParams | None = None, preset: str = "full",
                 solvers: SolverConfig | None = None) -> None:
        self.preset = get_preset(preset)
        base = arm if arm is not None else HPNArm.from_yaml()
        self.arm = base.torsion_free() if (base.torsion and not self.preset.torsion) else base
        self.params = params if params is not None else load_control_params()
        self.solvers = solvers if solvers is not None else SolverConfig()
        cfg = self.solvers
        self._ik_kind, self._ik_solver = parse_method(cfg.ik)
        if cfg.allocation != "pinv":
            kind, _ = parse_method(cfg.allocation)
            if kind != "qp":
                raise InputError(f"allocation must be 'pinv' or 'qp:<solver>', got '{cfg.allocation}'")
        p = self.params
        self.est_settings = p.estimation if cfg.step_size is None else replace(p.estimation, step_size=cfg.step_size)
        self.ik_settings = p.ik if cfg.step_size is None else replace(p.ik, step_size=cfg.step_size)
        self.jac = JacobianSource(self.arm, cfg.jacobian)
        if cfg.ik_limits not in ("actuation", "model"):
            raise InputError(f"ik_limits must be 'actuation' or 'model', got '{cfg.ik_limits}'")
        # the NLP is built on the constraint matrix; 'actuation' limits share it and change only h
        self.model_limits = self.arm.configuration_limits()
        self.limits = (self.arm.actuation_limits(self.arm.q0, np.zeros(12)) if cfg.ik_limits == "actuation"
                       else self.model_limits)
        self._free_est = self.arm.active_mask.copy()
        self._free_est[0] = 0.0
        self._free_ik = self.arm.torsion_mask.copy()
        self._free_ik_hold = self._free_ik.copy()
        self._free_ik_hold[0] = 0.0
        self._ik_nlp, self._ik_nlp_hold = (
            (PoseNLP(self.arm, free, self.limits, self._ik_solver, p.rotation_weight, p.ik_regularization)
             for free in (self._free_ik, self._free_ik_hold)) if self._ik_kind == "nlp" else (None, None))
        self.pbks = PBKS(self.arm, p.pbks, cfg.pbks_mode, cfg.unwrap_phase, cfg.jacobian,
                         self._ik_solver if (cfg.pbks_mode == "exact" and self._ik_kind == "nlp") else None)
        self.allocator = ArmAllocator(self.arm, p.period, cfg.allocation, rotation_weight=p.rotation_weight)
        self.arm_pid = IncrementalPID(p.arm_kp, p.arm_ki, p.arm_kd)
        self.pra_pid = IncrementalPID(p.pra_kp, p.pra_ki, p.pra_kd)
        pra = self.arm.params.pra
        self.P = np.zeros(12)
        self.p_pra = np.array([pra.bias, pra.bias])  # incremental PID state of Eq. (14)
        self.p_pra_cmd = self.p_pra.copy()  # what was sent (state + friction feed-forward)
        self.T_goal: np.ndarray | None = None
        self.q_est: np.ndarray | None = None
        self.theta_ref: float | None = None
        self._goal_fresh = False
        self._arm_saturated = False
        self._theta_prev: float | None = None
        self._q_g_prev: np.ndarray | None = None
        self._handoff_active = False
        self.last: dict[str, Any] = {}

    # ------------------------------------------------------------------ set-up
    def reset(self, arm_pressures: np.ndarray | None = None, pra_pressures: np.ndarray | None = None) -> None:
        """Start from the currently applied pressures (default: arm vented, PRA at its bias)."""
        pra = self.arm.params.pra
        if arm_pressures is None:
            arm_pressures = np.zeros(16)
        self.P = self.arm.pressures_to_inputs(self._check_range(arm_pressures, 16, self.arm.params.p_min,
                                                                self.arm.params.p_max, "arm pressures"))
        self.p_pra = self._check_range(pra_pressures if pra_pressures is not None else [pra.bias, pra.bias], 2,
                                       pra.p_min, pra.p_max, "PRA pressures").copy()
        self.p_pra_cmd = self.p_pra.copy()
        self.arm_pid.reset()
        self.pra_pid.reset()
        self.q_est = None
        self.theta_ref = None
        self._goal_fresh = True
        self._arm_saturated = False
        self._theta_prev = None
        self._handoff_active = False

    @staticmethod
    def _check_range(x: Any, n: int, lo: float, hi: float, name: str) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise InputError(f"{name} must be finite with shape ({n},), got {a.shape}")
        if np.any(a < lo - 1e-6) or np.any(a > hi + 1e-6):
            raise InputError(f"{name} outside [{lo:.0f}, {hi:.0f}] Pa: {a}")
        return np.clip(a, lo, hi)

    def set_goal(self, T_goal: Any) -> None:
        """A new goal pose (4×4, world frame [m]); restarts PBKS synchronisation."""
        self.T_goal = lie.as_transform(T_goal, "T_goal").copy()
        self._goal_fresh = True
        self._q_g_prev = None
        self._handoff_active = False
        self.theta_ref = None

    # ------------------------------------------------------------------ helpers
    def _hold(self, status: StepStatus) -> Command:
        return Command(self.arm.inputs_to_pressures(self.P), self.p_pra_cmd.copy(), status)

    @staticmethod
    def measurement_ok(m: Any) -> bool:
        T = np.asarray(getattr(m, "T_world_ee", np.full((4, 4), np.nan)), dtype=float)
        th = float(getattr(m, "theta_rot", np.nan))
        if not getattr(m, "valid", True) or T.shape != (4, 4) or not np.all(np.isfinite(T)) or not np.isfinite(th):
            return False
        R = T[:3, :3]
        return bool(np.max(np.abs(R.T @ R - np.eye(3))) < 1e-3)

    def estimate(self, T_arm: np.ndarray) -> IterResult:
        """IV-B.1: torsion-aware reconstruction of q_n_arm from the measured arm-relative pose."""
        warm = self.solvers.estimation_warm_start and self.q_est is not None
        q_init = np.concatenate([[0.0], self.q_est]) if warm else self.arm.q0.copy()
        res = small_step_solve(self.jac, q_init, T_arm, self._free_est, self.est_settings)
        if warm and not res.converged:  # a warm start that failed falls back to the paper's cold start
            res = small_step_solve(self.jac, self.arm.q0.copy(), T_arm, self._free_est, self.est_settings)
        return res

    def ik_limits(self, q_n: np.ndarray) -> ConfigLimits:
        """The bounded IK's limits this cycle (see :attr:`SolverConfig.ik_limits`)."""
        if self.solvers.ik_limits == "actuation":
            return self.arm.actuation_limits(q_n, self.P)
        return self.model_limits

    def global_ik(self, q_n: np.ndarray, T_goal: np.ndarray, hold_rot: bool = False) -> IterResult:
        """IV-A.1: goal configuration q_g in the actuated subspace (Eq. 9), reinitialised from q_n.

        ``hold_rot`` keeps θ_rot at its measured value (the PRA hand-off)."""
        if self._ik_nlp is not None:
            nlp = self._ik_nlp_hold if hold_rot else self._ik_nlp
            return nlp.solve(q_n, T_goal, self.ik_settings, self.ik_limits(q_n))
        free = self._free_ik_hold if hold_rot else self._free_ik
        q_init = q_n
        if self.solvers.ik_warm_start and self._q_g_prev is not None:
            q_init = np.where(free > 0, self._q_g_prev, q_n)  # torsion (and a held θ_rot) from q_n
        if self._ik_kind == "pinv":
            return small_step_solve(self.jac, q_init, T_goal, free, self.ik_settings)
        method = f"qp:{self._ik_solver}"
        res = small_step_solve(self.jac, q_init, T_goal, free, self.ik_settings, method, self.ik_limits(q_n),
                               self.params.rotation_weight, self.params.ik_regularization)
        if not res.converged and self.solvers.ik_limits == "actuation":
            # the estimate q_n is one of many configurations with the measured pose, so its pressure
            # headroom can be too strict: the model's absolute limits are the second opinion
            alt = small_step_solve(self.jac, q_n, T_goal, free, self.ik_settings, method, self.model_limits,
                                   self.params.rotation_weight, self.params.ik_regularization)
            if _ik_score(alt) < _ik_score(res):
                alt.status = f"{alt.status} (model limits)"
                return alt
        return res

    def _limit_task_step(self, v: np.ndarray) -> tuple[np.ndarray, bool]:
        p = self.params
        np_, nr = float(np.linalg.norm(v[:3])), float(np.linalg.norm(v[3:]))
        s = min(1.0, p.arm_max_step_pos / np_ if np_ > 0 else 1.0, p.arm_max_step_rot / nr if nr > 0 else 1.0)
        return v * s, s < 1.0

    # ------------------------------------------------------------------ the cycle
    def step(self, m: Any) -> Command:
        """One control cycle from a measurement (``t``, ``T_world_ee``, ``theta_rot``, ``valid``)."""
        if self.T_goal is None:
            raise InputError("set_goal() must be called before step()")
        t_meas = float(getattr(m, "t", np.nan))
        status = StepStatus(t=t_meas)
        if not self.measurement_ok(m):
            status.measurement_lost = True
            status.fallbacks.append("hold_last_command")
            return self._hold(status)
        tic = time.perf_counter()
        T_n = np.asarray(m.T_world_ee, dtype=float)
        theta_n = float(m.theta_rot)
        T_n_arm = lie.transform(lie.rot_z(theta_n).T) @ T_n  # S0 frame after PRA rotation (Fig. 4b)
        est = self.estimate(T_n_arm)
        self.q_est = est.q[1:].copy()
        status.estimation_iters, status.estimation_converged = est.iterations, est.converged
        if not est.converged:
            status.fallbacks.append("estimation_best_effort")
        q_n = np.concatenate([[theta_n], self.q_est])
        status.timings["estimation"] = time.perf_counter() - tic
        stroke = self.arm.params.pra.stroke

        if self.preset.global_ik:
            tic = time.perf_counter()
            ik = None
            if self._handoff_active and not self._arm_saturated:
                # the arm took over the last PRA increment: keep the PRA held while the arm can
                held = self.global_ik(q_n, self.T_goal, hold_rot=True)
                if held.converged:
                    ik = held
                    status.fallbacks.append("pra_handoff")
            if ik is None:
                self._handoff_active = False
                ik = self.global_ik(q_n, self.T_goal)
                if 0.0 < abs(ik.q[0] - theta_n) < self.params.pra_handoff and not self._arm_saturated:
                    # a PRA increment this small would stick-slip: hold the PRA, the arm takes the rest
                    # (unless the arm's pressures already saturate: then only the PRA can help)
                    held = self.global_ik(q_n, self.T_goal, hold_rot=True)
                    if held.converged or lie.error_norms(held.residual) <= lie.error_norms(ik.residual):
                        ik = held
                        self._handoff_active = held.converged
                        status.fallbacks.append("pra_handoff")
            status.ik_status, status.ik_iters, status.ik_converged = ik.status, ik.iterations, ik.converged
            self._q_g_prev = ik.q.copy() if ik.converged else None
            status.ik_binding = ik.binding
            q_g = ik.q
            theta_g = float(np.clip(q_g[0], *stroke))
            status.theta_d_clipped = theta_g != q_g[0]
            status.timings["global_ik"] = time.perf_counter() - tic
            tic = time.perf_counter()
            if self.preset.pbks:
                if self._goal_fresh:
                    self.pbks.reset(self.q_est, theta_n)
                sync = self.pbks.step(q_g[1:], theta_g, self.q_est, theta_n)
                q_d_arm, theta_d = sync.q_d_arm, sync.theta_d
                status.pbks_status, status.k_arm, status.k_rot = sync.status, sync.k_arm, sync.k_rot
            else:
                q_d_arm, theta_d = q_g[1:], theta_g
            self._goal_fresh = False
            status.timings["pbks"] = time.perf_counter() - tic
            tic = time.perf_counter()
            e = lie.pose_error_unchecked(T_n_arm, self.arm.fk_arm(q_d_arm))  # e_k of Eq. (11)
            v, status.task_step_limited = self._limit_task_step(self.arm_pid(e))
            J_arm = self.jac(q_n)[1][:, 1:]
            dq_arm = damped_pinv_step(J_arm, v, self.est_settings.damping)  # Eq. (11)
            v_arm = v
        else:
            tic = time.perf_counter()
            if self.theta_ref is None or self._goal_fresh:
                self.theta_ref = theta_n
            self._goal_fresh = False
            e = lie.pose_error_unchecked(T_n, self.T_goal)  # 6-D error to the goal, world pose
            v, status.task_step_limited = self._limit_task_step(self.arm_pid(e))
            J = self.jac(q_n)[1]
            dq = damped_pinv_step(J, v, self.est_settings.damping)  # through J_c incl. the θ_rot column
            dq_arm = dq[1:]
            J_arm = J[:, 1:]
            v_arm = v - J[:, 0] * dq[0]  # the arm's share of the task step
            ref = self.theta_ref + float(dq[0])
            self.theta_ref = float(np.clip(ref, *stroke))
            status.theta_d_clipped = self.theta_ref != ref
            theta_d = self.theta_ref
        alloc = self.allocator.allocate(self.P, dq_arm, J_arm, v_arm)  # Eq. (12)
        self.P = alloc.P
        status.arm_clipped, status.arm_scale = alloc.clipped, alloc.scale
        self._arm_saturated = alloc.clipped
        if alloc.fallback:
            status.fallbacks.append("allocation_qp_failed_pinv_used")
        status.timings["arm"] = time.perf_counter() - tic
        tic = time.perf_counter()
        theta_d = float(np.clip(theta_d, *stroke))
        e_rot = theta_d - theta_n
        pra_params = self.arm.params.pra
        moved = theta_n - self._theta_prev if self._theta_prev is not None else 0.0
        self._theta_prev = theta_n
        push = self.p_pra[0] - self.p_pra[1]
        if (self.params.pra_slip_threshold > 0.0 and abs(moved) > self.params.pra_slip_threshold
                and moved * e_rot > 0.0 and push * e_rot > 0.0 and abs(e_rot) < self.params.pra_slip_lookahead * abs(moved)):
            # the rotor broke free toward the reference and, at this pace, passes it within a few cycles:
            # drop the torque built up against stiction, which would carry it past (stick-slip
            # hunting). A rotor winding up a held load keeps a large error and is left alone.
            mean = 0.5 * (self.p_pra[0] + self.p_pra[1])
            self.p_pra = np.array([mean, mean])
            status.fallbacks.append("pra_slip_release")
        dP_rot = float(self.pra_pid(e_rot))  # Eq. (13)
        pra_cmd = allocate_pra(self.p_pra[0], self.p_pra[1], dP_rot, pra_params)  # Eq. (14)
        self.p_pra = np.array([pra_cmd.p_r, pra_cmd.p_l])
        # friction feed-forward on top of the PID state (not integrated): breaks stiction for small e
        ff = self.params.pra_friction_ff / pra_params.k_tau * float(np.tanh(e_rot / self.params.pra_friction_band))
        sent = allocate_pra(pra_cmd.p_r, pra_cmd.p_l, ff, pra_params)
        self.p_pra_cmd = np.array([sent.p_r, sent.p_l])
        status.pra_clipped = pra_cmd.clipped or sent.clipped
        status.timings["pra"] = time.perf_counter() - tic
        self.last = {"theta_d": theta_d, "e_arm": e, "q_n": q_n}
        return self._hold(status)
