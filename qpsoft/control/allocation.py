"""Pressure allocation: arm (Eq. 12, pseudoinverse or bounded QP) and PRA (Eq. 14, antagonistic).

Both keep every command inside its range and say when they had to cut a step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compiled import FastFunction
from ..errors import InputError, NoSolutionFound
from ..robots.hpn import HPNArm, PRAParams
from ..solvers import QPProblem, parse_method, solve_qp
from ..solvers.daqp_form import BIG, DaqpForm
from . import compiled_allocation
from .limits import PressurePolytope, RateLimit, build_qp
from .tasks import LeastSquaresTask, Regularization, task_weights

STEP_MISS_TOL = 0.05  # a pseudoinverse step landing this far (relative, weighted) off v counts as cut


@dataclass
class AllocationResult:
    """One arm allocation.

    Attributes:
        P: new equivalent inputs (12,) [Pa].
        scale: the fraction of the actuated task step achieved, ‖W J_c,arm J_a ΔP‖ / ‖W J_c,arm Δq_act‖
            capped at 1, Δq_act the configuration step with its torsion components zeroed (they
            produce no pressure, Eq. 12); the same measure in the pseudoinverse and QP forms.
        clipped: the step was cut (rate limit, pressure polytope, valve clipping) or, in the
            pseudoinverse form, lands more than ``STEP_MISS_TOL`` off the actuated task step.
        method: ``"pinv"`` or ``"qp:<solver>"``.
        fallback: the QP failed and the scaled pseudoinverse step was used.
    """

    P: np.ndarray
    scale: float
    clipped: bool
    method: str
    fallback: bool = False


class ArmAllocator:
    """ΔP = J_a⁺ Δq (Eq. 12), kept inside the chamber-pressure polytope (and the rate limit).

    ``method="pinv"``: the paper's pseudoinverse step; chamber pressures outside their range are
    clipped, as valves do, and the inputs actually applied are read back. With ``rate_limit`` the
    step is first scaled to the valves' per-cycle slew.
    ``method="qp:<solver>"``: the bounded form, min ‖W J_c,arm (J_a ΔP − Δq_act)‖² + ε ‖ΔP‖²
    s.t. G (P + ΔP) ≤ h and |ΔP| ≤ rate·dt, with Δq_act the torsion-aware Δq = J_c⁺ v with its
    torsion components zeroed: as in Eq. (12) (J_a's zero torsion rows) the torsion components
    produce no pressure, so a roll residual stays with the torsion coordinates and the PRA
    (Sec. IV-B.2) instead of bending the arm; the actuated part is fitted by its effect on the pose,
    so where some inputs saturate the others take over their share of it.
    """

    def __init__(self, arm: HPNArm, period: float, method: str = "pinv", regularization: float = 1e-6,
                 rotation_weight: float = 0.1, rate_limit: bool = True) -> None:
        self.arm = arm
        parsed = parse_method(method, ("pinv", "qp"))
        self.method = str(parsed)
        self.solver = parsed.solver
        self.rate_limit = rate_limit
        self.J_a_pinv = np.linalg.pinv(arm.J_a)
        self.G, self.h = arm.input_polytope()
        self.h = self.h - 1e-6  # a hair inside, so rounding never leaves the polytope
        # per-cycle rate limit on the equivalent inputs (a chamber moves by at most |dPx|/2 + |dPz|)
        self.max_step = arm.params.p_rate_max * period
        self.reg = regularization
        self.rotation_weight = rotation_weight
        self.actuated = arm.torsion_mask[1:].copy()  # arm coordinates pressure can move
        # columns scaled to O(1): the QP's variable is ΔP / (rate·dt), Pa are large numbers
        self.column_scale = np.full(arm.J_a.shape[1], self.max_step)
        self._form: tuple[DaqpForm, np.ndarray, np.ndarray] | None = None  # DAQP form, step bound, identity
        self._judge: FastFunction | None = None  # the QP's judgement after DAQP, compiled (with the form)
        self._judge_at: dict[str, slice] = {}
        self._input_map = arm.J_a * self.column_scale  # J_a on the scaled step, formed once
        self._weights = task_weights(rotation_weight)
        self._weights_col = self._weights[:, None]  # W as a column, for W J_c,arm
        self._buffers: dict[str, np.ndarray] = {}  # views of the judgement's input (with the form)

    def allocate(self, P: np.ndarray, dq_arm: np.ndarray, J_arm: np.ndarray) -> AllocationResult:
        """New inputs from the current ones P (12,) [Pa], the configuration step Δq_arm (20,) of
        Eq. (11) and the arm Jacobian J_c,arm (6, 20) it was computed with."""
        if self.solver:
            res = self._qp(P, J_arm, dq_arm)
            if res is not None:
                return res
        return self._pinv(P, dq_arm, self._actuated_task(J_arm, dq_arm), bool(self.solver))

    def _actuated_target(self, J_arm: np.ndarray, dq_arm: np.ndarray) -> np.ndarray:
        """The task step the actuated part of Δq makes, J_c,arm Δq_act (6,)."""
        return J_arm @ (dq_arm * self.actuated)

    def _actuated_task(self, J_arm: np.ndarray, dq_arm: np.ndarray) -> LeastSquaresTask:
        """J_c,arm Δq_act as a task in the scaled ΔP."""
        # pose_task with its weights W = diag(1, 1, 1, w, w, w) formed once
        return LeastSquaresTask(J_arm, self._actuated_target(J_arm, dq_arm), self._weights, self._input_map)

    def _pinv(self, P: np.ndarray, dq_arm: np.ndarray, task: LeastSquaresTask, fallback: bool) -> AllocationResult:
        # Eq. (12). No metric needed: each J_a column drives one segment's d1 and d2 together (P_z) or one
        # bending angle (P_x, P_y), so the least-squares ΔP is the same with the lengths in any one unit
        dP = self.J_a_pinv @ dq_arm
        big = float(np.max(np.abs(dP)))
        rate_scale = min(1.0, self.max_step / big) if (big > 0 and self.rate_limit) else 1.0
        # P_{k-1} of Eq. (12) is the applied input: each chamber clipped to its range as a valve does,
        # read back, so the increments never accumulate beyond the valves (no windup). At a polytope
        # vertex with no bending authority (all four chambers at p_min or p_max) a step that pushes
        # P_z further out is clipped whole, its bending with it (scale 0): Eq. (11)-(12) cannot
        # redistribute the step to the segments that still have range.
        wanted = P + dP * rate_scale
        applied = self.arm.pressures_to_inputs(self.arm.inputs_to_pressures(wanted, strict=False))
        cut = rate_scale < 1.0 or bool(np.max(np.abs(applied - wanted)) > 1.0)
        x = (applied - P) / self.column_scale
        return AllocationResult(applied, task.achieved_fraction(x), cut or task.miss(x) > STEP_MISS_TOL,
                                "pinv", fallback)

    def _qp(self, P: np.ndarray, J_arm: np.ndarray, dq_arm: np.ndarray) -> AllocationResult | None:
        """The bounded step (None when the solver fails); DAQP takes the task's arrays directly."""
        if self.solver == "daqp":
            return self._daqp_step(P, J_arm, self._actuated_target(J_arm, dq_arm))
        task = self._actuated_task(J_arm, dq_arm)
        S = self.column_scale
        qp = build_qp(S.size, [task, self._regularization(task)],
                      [PressurePolytope(self.G, self.h, P, S), RateLimit(self.max_step, S)])
        try:
            x = solve_qp(qp, self.solver).x
        except NoSolutionFound:
            return None
        # a bound or polytope row active at the solution means the step was cut
        active_box = bool(np.any(np.abs(x) > qp.ub - 1e-7))
        active_poly = bool(np.any(qp.G @ x >= qp.h - 1e-6 * np.maximum(1.0, np.abs(qp.h))))
        return AllocationResult(P + x * S, task.achieved_fraction(x), active_box or active_poly, self.method)

    def _daqp(self, P: np.ndarray, task: LeastSquaresTask) -> AllocationResult | None:
        """:meth:`_qp` with DAQP (:meth:`_daqp_step` on the task's Jacobian and target)."""
        return self._daqp_step(P, task.matrix, task.target)

    def _daqp_step(self, P: np.ndarray, J_arm: np.ndarray, target: np.ndarray) -> AllocationResult | None:
        """:meth:`_qp` of the actuated task (J_c,arm (6, 20), ``target`` = J_c,arm Δq_act (6,)) with DAQP
        on a :class:`DaqpForm` whose constant rows (the rate-limit bounds, then the polytope) are formed
        once: the same QP bit for bit, its arrays formed as ``LeastSquaresTask`` forms them, judged as
        the QP layer judges it."""
        form, _, eye = self._daqp_form()
        buf = self._buffers
        WM = (self._weights_col * J_arm) @ self._input_map  # (W J_c,arm) (J_a S), weighted_matrix()
        wt = self._weights * target  # W J_c,arm Δq_act, weighted_target()
        H_task = WM.T @ WM
        # + Regularization: ε times the mean of H's diagonal (its trace over n, the same sum and bits)
        np.multiply(eye, self.reg * max(float(H_task.trace()) / H_task.shape[0], 1e-12), out=buf["eps"])
        np.add(H_task, buf["eps"], out=form.H)
        np.add(-WM.T @ wt, 0.0, out=form.f)
        h = buf["h"]  # the judge's h, written in place: max(h − G P, 0)
        np.maximum(np.subtract(self.h, self.G @ P, out=h), 0.0, out=h)
        np.minimum(h, BIG, out=form.h)  # DaqpForm.set_h: h ≥ 0 here, so only the upper clip acts
        x, flag, _ = form.solve_raw()
        if flag < 1:
            return None
        # DaqpForm.solve's judgement (finite, violation ≤ FEAS_TOL · max(1, ‖x‖∞)), the activity tests
        # and P + S x in one compiled call on G x (the form's rows are G; the product stays numpy's)
        buf["x"][:], buf["P"][:] = x, P
        np.matmul(form.G, x, out=buf["Gx"])
        out = self._judge.evaluate()
        if out[0] == 0.0:  # not finite, or a violation beyond the QP layer's tolerance
            return None
        # LeastSquaresTask.achieved_fraction on the matrices formed above (norms as sqrt(x·x), same bits)
        Wx = WM @ x
        achieved = min(math.sqrt(Wx.dot(Wx)) / max(math.sqrt(wt.dot(wt)), 1e-30), 1.0)
        return AllocationResult(out[2:].copy(), achieved, bool(out[1] != 0.0), self.method)

    def _daqp_form(self) -> tuple[DaqpForm, np.ndarray, np.ndarray]:
        """The DAQP form of the scaled step (PressurePolytope rows, RateLimit bounds), its step bound and
        the identity of its size, built on first use, with the compiled judgement and the views of
        its input that :meth:`_daqp` writes (x, G x, h, P) and a scratch for ε I."""
        if self._form is None:
            G = self.G * self.column_scale
            bound = self.max_step / self.column_scale
            n = bound.size
            template = QPProblem(np.eye(n), np.zeros(n), G=G, h=np.zeros(G.shape[0]), lb=-bound, ub=bound)
            self._form = (DaqpForm(template), bound, np.eye(n))
            self._judge = compiled_allocation.judge_function(n, G.shape[0], bound, self.column_scale)
            self._judge_at = compiled_allocation.layout(n, G.shape[0])
            self._buffers = {k: self._judge.input[self._judge_at[k]] for k in ("x", "Gx", "h", "P")}
            self._buffers["eps"] = np.zeros((n, n))
        return self._form

    def _regularization(self, task: LeastSquaresTask) -> Regularization:
        """ε relative to the task's mean curvature, so it means the same whatever the input scale."""
        H, _ = task.objective(self.column_scale.size)
        return Regularization(self.reg * max(float(np.mean(np.diag(H))), 1e-12))


@dataclass
class PRACommand:
    p_r: float  # [Pa]
    p_l: float  # [Pa]
    clipped: bool


def allocate_pra(p_r: float, p_l: float, dP_rot: float, pra: PRAParams) -> PRACommand:
    """Eq. (14): p_r += ΔP/2, p_l −= ΔP/2, the differential limited so both stay in range.

    The mean stays at its current value (the bias p_b from the start), so the chamber pair keeps
    the compliance the bias sets.
    """
    mean = 0.5 * (p_r + p_l)
    half_span = min(mean - pra.p_min, pra.p_max - mean)
    diff = (p_r - p_l) + dP_rot
    clipped = abs(diff) > 2.0 * half_span
    diff = float(min(max(float(diff), -2.0 * half_span), 2.0 * half_span))  # np.clip of one float, the same value
    return PRACommand(mean + 0.5 * diff, mean - 0.5 * diff, clipped)


class IncrementalPID:
    """Incremental (velocity-form) PID, Eq. (11)/(13): u_k = Kp Δe_k + Ki e_k + Kd δ²e_k.

    The gains are read-only copies (a new gain is set by assigning the attribute). With vector gains
    and errors of one length the step runs as one compiled call
    (:func:`~.compiled_allocation.pid_function`), elementwise the same operations, so the same u."""

    def __init__(self, kp: np.ndarray | float, ki: np.ndarray | float, kd: np.ndarray | float) -> None:
        self.kp, self.ki, self.kd = _gain(kp), _gain(ki), _gain(kd)
        self.e1: np.ndarray | None = None
        self.e2: np.ndarray | None = None
        self._compiled: FastFunction | None = None  # the vector form, built on first use
        self._compiled_gains: tuple[np.ndarray, ...] = ()  # the gain arrays its input holds

    def reset(self) -> None:
        self.e1 = self.e2 = None

    def __call__(self, e: np.ndarray | float) -> np.ndarray:
        e = np.asarray(e, dtype=float)
        e1 = e if self.e1 is None else self.e1
        e2 = e1 if self.e2 is None else self.e2
        f = self._vector_form(e, e1, e2)
        if f is None:
            u = pid_increment(self.kp, self.ki, self.kd, e, e1, e2)
        else:
            n, buf = e.size, f.input
            buf[:n], buf[n:2 * n], buf[2 * n:3 * n] = e, e1, e2
            u = f.evaluate().copy()
        self.e2, self.e1 = e1, e
        return u

    def _vector_form(self, e: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> FastFunction | None:
        """The compiled step when the gains and errors are all vectors (n,), n ≥ 2, else None."""
        shape = e.shape
        if not (len(shape) == 1 and shape[0] > 1 and e1.shape == e2.shape == shape
                and self.kp.shape == self.ki.shape == self.kd.shape == shape):
            return None
        held = self._compiled_gains
        if not held or held[0] is not self.kp or held[1] is not self.ki or held[2] is not self.kd:
            self._compiled = compiled_allocation.pid_function(self.kp, self.ki, self.kd)
            self._compiled_gains = (self.kp, self.ki, self.kd)
        return self._compiled

    def scalar(self, e: float) -> float:
        """:meth:`__call__` of one error e [rad] with scalar gains (Eq. 13), in plain floats: the same
        IEEE operations in the same order as the 0-d arrays, so the same value, without their overhead."""
        if self.kp.ndim or self.ki.ndim or self.kd.ndim:
            raise InputError(f"IncrementalPID.scalar needs scalar gains, got shapes "
                             f"{self.kp.shape}, {self.ki.shape}, {self.kd.shape}")
        e = float(e)
        e1 = e if self.e1 is None else float(self.e1)
        e2 = e1 if self.e2 is None else float(self.e2)
        u = pid_increment(float(self.kp), float(self.ki), float(self.kd), e, e1, e2)
        self.e2, self.e1 = e1, e
        return u


def pid_increment(kp: Any, ki: Any, kd: Any, e: Any, e1: Any, e2: Any) -> Any:
    """Eq. (11)/(13): u_k = K_p (e − e₁) + K_i e + K_d ((e − 2 e₁) + e₂), on floats, arrays or CasADi
    symbols alike (the compiled vector form is built from this expression, so each takes the same
    operations in the same order)."""
    return kp * (e - e1) + ki * e + kd * (e - 2.0 * e1 + e2)


def _gain(k: np.ndarray | float) -> np.ndarray:
    """A PID gain as a read-only float copy (scalar or per axis)."""
    g = np.array(k, dtype=float)
    g.flags.writeable = False
    return g
