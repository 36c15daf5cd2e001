"""The bounded (``qp:daqp``) small-step iteration with everything but DAQP in one compiled call.

Each iteration of :func:`~qpsoft.control.iterative.solve_small_steps` with a bounded step solves

    min ½‖W(J̃ Δq − α ξ)‖² + ½ μ ‖Δq‖²   s.t. lb ≤ q + Δq ≤ ub, G (q + Δq) ≤ h, fixed coordinates at 0

(Eq. 5–7, 9). One compiled ``casadi.Function`` of one packed vector (built once per arm and row
count, through :class:`~qpsoft.compiled.FastFunction`) does what lies between two DAQP calls: it
judges the last step as the QP layer does (an exit flag below 1, a non-finite step or a violation
above ``FEAS_TOL`` fails it), caps it, applies it, and at the new iterate evaluates FK, J_c, ξ, the
convergence test and the next QP's matrices and bounds, row for row those of the generic path
(bounds first, then G Δq ≤ h − G q), so DAQP meets the same problem. The Python loop only calls
DAQP on views of the output. Stops, their order and the iteration counts are those of the generic
loop :func:`~qpsoft.control.iterative.iterate_small_steps`; the iterates agree with it to rounding.

Packed input: q (21) | ξ (6) | DAQP's x (21) | DAQP's flag | judge the step (0/1) | vec(T_target)
(16) | mask (21) | α | tol_pos [m] | tol_rot [rad] | W_rot [m/rad] | μ | lb (21) | ub (21) | h (m) |
vec(G) (m·21, column-major); infinite bounds enter as ±1e30. Output: status code | q (21) | ξ (6) |
H (21·21) | c (21) | upper bounds (21 + m) | lower bounds (21 + m) | vec(J_c) (6·21) at the new iterate.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import daqp
import numpy as np

from .. import lie
from ..compiled import FastFunction
from ..robots.hpn import NQ, ConfigLimits, HPNArm
from ..solvers.qp import FEAS_TOL  # the QP layer's default (relative to max(1, max |Δq|))
from .compiled_steps import STALL_STEP

INF = 1e30  # DAQP's stand-in for an absent bound
RUNNING, CONVERGED, STALLED, QP_FAILED = 0.0, 1.0, 2.0, 4.0
STATUS = {CONVERGED: "converged", STALLED: "stalled", QP_FAILED: "qp_failed"}
N_HEAD = NQ + 6 + NQ + 2  # q | ξ | x | flag | judge
N_FIXED = 16 + NQ + 5 + 2 * NQ  # vec(T_target) | mask | α, tol_pos, tol_rot, W_rot, μ | lb | ub

_CACHE: "weakref.WeakKeyDictionary[HPNArm, dict[int, FastFunction]]" = weakref.WeakKeyDictionary()


def layout(m: int) -> dict[str, slice]:
    """Where each part of the packed input (``in_*``) and output (``out_*``) lies, for m polytope rows."""
    b = NQ + m
    o = {"code": slice(0, 1), "q": slice(1, 1 + NQ), "e": slice(1 + NQ, 7 + NQ)}
    o["H"] = slice(o["e"].stop, o["e"].stop + NQ * NQ)
    o["c"] = slice(o["H"].stop, o["H"].stop + NQ)
    o["bu"] = slice(o["c"].stop, o["c"].stop + b)
    o["bl"] = slice(o["bu"].stop, o["bu"].stop + b)
    o["J"] = slice(o["bl"].stop, o["bl"].stop + 6 * NQ)
    i = {"q": slice(0, NQ), "e": slice(NQ, NQ + 6), "x": slice(NQ + 6, 2 * NQ + 6), "flag": 2 * NQ + 6,
         "judge": 2 * NQ + 7, "fixed": slice(N_HEAD, N_HEAD + N_FIXED),
         "h": slice(N_HEAD + N_FIXED, N_HEAD + N_FIXED + m),
         "G": slice(N_HEAD + N_FIXED + m, N_HEAD + N_FIXED + m + m * NQ)}
    return {**{f"in_{k}": v for k, v in i.items()}, **{f"out_{k}": v for k, v in o.items()},
            "n_in": N_HEAD + N_FIXED + m + m * NQ, "n_out": o["J"].stop}


def _qp_bounds(q: ca.SX, free: ca.SX, lb: ca.SX, ub: ca.SX, h: ca.SX, G: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The step's bounds at q: lb − q and ub − q on free coordinates (0 on fixed ones), widened to
    keep Δq = 0 feasible, and h − G q floored at 0 (as ``DaqpStep.solve``)."""
    lo = ca.fmin(ca.if_else(free > 0, lb - q, 0.0), 0.0)
    hi = ca.fmax(ca.if_else(free > 0, ub - q, 0.0), 0.0)
    return lo, hi, ca.fmax(h - ca.mtimes(G, q), 0.0)


def build_bounded_function(arm: HPNArm, m: int, max_joint_step: float) -> ca.Function:
    """The step between two DAQP calls as one SX function of the packed input (see the module doc)."""
    L = layout(m)
    z = ca.SX.sym("z", L["n_in"])
    q, e_prev, x, flag, judge = z[L["in_q"]], z[L["in_e"]], z[L["in_x"]], z[L["in_flag"]], z[L["in_judge"]]
    p = z[L["in_fixed"]]
    T_target, mask = ca.reshape(p[:16], 4, 4), p[16:16 + NQ]
    alpha, tol_pos, tol_rot, w_rot, reg = (p[16 + NQ + k] for k in range(5))
    lb, ub = p[21 + NQ:21 + 2 * NQ], p[21 + 2 * NQ:21 + 3 * NQ]
    h, G = z[L["in_h"]], ca.reshape(z[L["in_G"]], m, NQ)
    # judge the last step at q as the QP layer does, cap it and apply it
    lo, hi, h_q = _qp_bounds(q, mask, lb, ub, h, G)
    finite = ca.logic_and(x == x, ca.fabs(x) < np.inf)
    finite_all = ca.mmin(ca.if_else(finite, 1.0, 0.0)) > 0
    viol = ca.fmax(ca.fmax(ca.mmax(ca.vertcat(ca.mtimes(G, x) - h_q, 0.0)), ca.mmax(ca.vertcat(lo - x, 0.0))),
                   ca.mmax(ca.vertcat(x - hi, 0.0)))
    failed = ca.logic_or(ca.logic_or(flag < 1, ca.logic_not(finite_all)),
                         viol > FEAS_TOL * ca.fmax(1.0, ca.mmax(ca.fabs(x))))
    big = ca.mmax(ca.fabs(x))
    dq = ca.if_else(big > max_joint_step, x * (max_joint_step / big), x)
    stalled = ca.mmax(ca.fabs(dq)) < STALL_STEP
    judged = ca.if_else(failed, QP_FAILED, ca.if_else(stalled, STALLED, RUNNING))
    stop = ca.if_else(judge > 0, judged, RUNNING)
    q_new = ca.if_else(ca.logic_and(judge > 0, stop == RUNNING), q + dq, q)
    # the new iterate: FK, J_c, ξ (Eq. 5-6), convergence and the next step's QP
    kin = ca.Function("kin", [arm._q_sym], [arm._T_sym, arm._J_sym])
    T, J = kin(q_new)
    e = lie.ca_pose_error(T, T_target)
    converged = ca.logic_and(ca.norm_2(e[:3]) < tol_pos, ca.norm_2(e[3:]) < tol_rot)
    code = ca.if_else(stop != RUNNING, stop, ca.if_else(converged, CONVERGED, RUNNING))
    W = ca.vertcat(1.0, 1.0, 1.0, w_rot, w_rot, w_rot)
    WM = (J * ca.repmat(mask.T, 6, 1)) * ca.repmat(W, 1, NQ)
    H = ca.mtimes(WM.T, WM) + reg * ca.SX.eye(NQ)
    c = -ca.mtimes(WM.T, W * (alpha * e))
    lo_n, hi_n, h_n = _qp_bounds(q_new, mask, lb, ub, h, G)
    out = ca.vertcat(code, q_new, ca.if_else(stop != RUNNING, e_prev, e), ca.vec(H), c,
                     ca.vertcat(hi_n, h_n), ca.vertcat(lo_n, -INF * ca.DM.ones(m)), ca.vec(J))
    return ca.Function(f"{arm._fk.name()}_bounded{m}", [z], [ca.densify(out)])


def bounded_function(arm: HPNArm, m: int, max_joint_step: float) -> FastFunction:
    """:func:`build_bounded_function` compiled, built once per (arm, row count) and cached."""
    per_arm = _CACHE.setdefault(arm, {})
    f = per_arm.get(m)
    if f is None:
        f = per_arm[m] = FastFunction(build_bounded_function(arm, m, max_joint_step))
    return f


@dataclass
class CompiledOutcome:
    """Raw outcome of the compiled bounded iteration (wrapped into an ``IterResult`` by the caller)."""

    q: np.ndarray
    residual: np.ndarray
    iterations: int
    status: str


class CompiledBoundedSteps:
    """The bounded small-step loop on one arm and row count: one compiled call and one DAQP call
    per iteration, every buffer allocated once. The packed input is the compiled function's own
    input buffer (a copy of the cached function with buffers of its own), written in place through
    views made once, and DAQP reads H, c and the bounds as views of its output buffer."""

    def __init__(self, arm: HPNArm, m: int, max_joint_step: float) -> None:
        self.f = bounded_function(arm, m, max_joint_step).own_buffers()
        self.L = L = layout(m)
        self.m = m
        self.z = z = self.f.input
        out = self.f.output
        self._q, self._e, self._x = z[L["in_q"]], z[L["in_e"]], z[L["in_x"]]
        self._flag, self._judge = L["in_flag"], L["in_judge"]
        fixed = z[L["in_fixed"]]
        self._target, self._mask = fixed[:16], fixed[16:16 + NQ]
        self._scalars = fixed[16 + NQ:21 + NQ]
        self._lb, self._ub = fixed[21 + NQ:21 + 2 * NQ], fixed[21 + 2 * NQ:]
        self._h = z[L["in_h"]]
        self._out_q, self._out_e = out[L["out_q"]], out[L["out_e"]]
        self._H, self._c = out[L["out_H"]].reshape(NQ, NQ), out[L["out_c"]]
        self._bu, self._bl = out[L["out_bu"]], out[L["out_bl"]]
        self.sense = np.zeros(NQ + m, dtype=np.int32)
        self.J_init = np.zeros(6 * NQ)  # vec(J_c) at the last solve's q_init
        self.q_init_bytes = b""  # that q_init's bytes (b"": none)
        self.G = np.zeros((m, NQ))  # unit polytope rows of the current limits
        self._norms = np.ones(m)
        self._G_source: np.ndarray | None = None  # the limits' G they were scaled from
        self._bounds_source: tuple[np.ndarray | None, np.ndarray | None] = (None, None)  # lb, ub clipped last

    def set_problem(self, T_target: np.ndarray, free: np.ndarray, settings: tuple[float, float, float],
                    rotation_weight: float, regularization: float, limits: ConfigLimits) -> None:
        """The solve's fixed part: target pose (4×4 [m]), mask (21,), (α, tol_pos [m], tol_rot [rad]),
        W_rot [m/rad], μ and the limits, their polytope rows scaled to unit norm
        (:func:`~qpsoft.control.limits.normalized_rows`; the scaled matrix is kept while the limits
        bring the same G)."""
        self._target[:] = T_target.ravel(order="F")
        self._mask[:] = free
        self._scalars[:] = (*settings, rotation_weight, regularization)
        shared = limits.lb is self._bounds_source[0] and limits.ub is self._bounds_source[1]
        if not (shared and not limits.lb.flags.writeable and not limits.ub.flags.writeable):
            # new bounds (read-only ones, as actuation limits share, are clipped once)
            for bound, buf in ((limits.lb, self._lb), (limits.ub, self._ub)):  # clipped to ±INF as np.clip does
                np.maximum(bound, -INF, out=buf)
                np.minimum(buf, INF, out=buf)
            self._bounds_source = (limits.lb, limits.ub)
        if limits.G is not self._G_source:
            norms = np.linalg.norm(limits.G, axis=1) if self.m else np.ones(0)
            norms[norms == 0] = 1.0
            self.G = np.ascontiguousarray(limits.G / norms[:, None]) if self.m else np.zeros((0, NQ))
            self._norms, self._G_source = norms, limits.G
            self.z[self.L["in_G"]] = self.G.ravel(order="F")
        if self.m:
            np.minimum(limits.h / self._norms, INF, out=self._h)
        else:
            self._h[:] = np.minimum(limits.h, INF)

    def solve(self, q_init: np.ndarray, max_iters: int) -> CompiledOutcome:
        """Iterate from ``q_init`` (21,) for at most ``max_iters`` steps."""
        z, evaluate, solve = self.z, self.f.evaluate, daqp.solve
        q, e, x, i_flag, i_judge = self._q, self._e, self._x, self._flag, self._judge
        out_q, out_e, H, c, bu, bl, G, sense = (self._out_q, self._out_e, self._H, self._c, self._bu, self._bl,
                                                self.G, self.sense)
        q[:] = q_init
        z[i_judge] = 0.0
        out = evaluate()
        # J_c at q_init, kept for the arm step of this cycle (JacobianSource.jacobian)
        self.J_init[:] = out[self.L["out_J"]]
        at = out_q.tobytes()
        self.q_init_bytes = at if at == q[:].tobytes() else b""  # the iterate is q_init, bit for bit
        k = 0
        while True:
            code = out[0]
            if code == CONVERGED:
                return self._outcome(k, "converged")
            if k == max_iters:
                return self._outcome(k, "max_iters")
            q[:] = out_q
            e[:] = out_e
            x[:], _, z[i_flag], _ = solve(H, c, G, bu, bl, sense)
            z[i_judge] = 1.0
            out = evaluate()
            code = out[0]
            if code != RUNNING and code != CONVERGED:
                return self._outcome(k + 1, STATUS[float(code)])
            k += 1

    def _outcome(self, iterations: int, status: str) -> CompiledOutcome:
        return CompiledOutcome(self._out_q.copy(), self._out_e.copy(), iterations, status)
