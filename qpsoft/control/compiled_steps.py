"""The small-step pseudoinverse iteration (Sec. IV, Eq. 5–7) as one compiled CasADi function per arm.

:func:`~qpsoft.control.iterative.solve_small_steps` with the ``pinv`` method and analytic Jacobians
runs here: the whole iteration — FK, J_c, ξ, the damped pseudoinverse step, the step cap and the
stop tests — is one ``casadi.Function`` of one packed vector, compiled to C once per (arm, iteration
cap) through :func:`~qpsoft.compiled.compile_function` (the CasADi virtual machine where no C
compiler is found). The loop is unrolled ``max_iters + 1`` times over a ``Function.if_else`` switch:
once an iteration has stopped, the remaining ones run the idle branch, which only copies the state,
so a solve that converges in k iterations costs k model evaluations, as in the Python loop.

Packed input (:data:`N_IN` values): q_init (21) | vec(T_target) (16, column-major) | free mask (21)
| α | tol_pos [m] | tol_rot [rad] | damping λ² | metric W's diagonal (21; ones: the minimum-norm
step). Packed output (:data:`N_OUT` values): q (21) | ξ (6) |
iterations | status code (:data:`STATUS`).
"""

from __future__ import annotations

import weakref

import casadi as ca
import numpy as np

from .. import lie
from ..compiled import FastFunction
from ..robots.hpn import NQ, HPNArm

STATUS = {1.0: "converged", 2.0: "stalled", 3.0: "max_iters"}
RUNNING = 0.0
N_STATE = NQ + 6 + 2  # q | ξ | iterations | status code
N_PARAM = 16 + NQ + 4 + NQ  # vec(T_target) | mask | α | tol_pos | tol_rot | damping | W's diagonal
N_IN = NQ + N_PARAM
N_OUT = N_STATE
STALL_STEP = 1e-12  # [rad or m] a step below this in every coordinate ends the iteration

_CACHE: "weakref.WeakKeyDictionary[HPNArm, dict[int, FastFunction]]" = weakref.WeakKeyDictionary()


def small_step(T: ca.SX, J: ca.SX, T_target: ca.SX, mask: ca.SX, settings: ca.SX,
               max_joint_step: float, weight: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """One damped small step of Eq. (9) at the pose T with J_c: (ξ, converged, Δq, stalled).

    ``settings`` = [α, tol_pos, tol_rot, damping]; ``weight``: the metric W's diagonal (21,), ones for
    the minimum-norm step (:func:`~qpsoft.control.iterative.pinv_metric`). Δq is capped at
    ``max_joint_step`` in every coordinate, and a step below :data:`STALL_STEP` everywhere counts as
    stalled."""
    alpha, tol_pos, tol_rot, damping = settings[0], settings[1], settings[2], settings[3]
    e = lie.ca_pose_error(T, T_target)  # Eq. (5)–(6)
    converged = ca.logic_and(ca.norm_2(e[:3]) < tol_pos, ca.norm_2(e[3:]) < tol_rot)
    Jm = J * ca.repmat(mask.T, 6, 1)
    JW = Jm * ca.repmat(weight.T, 6, 1)  # W = I: the entries of Jm exactly
    JJt = ca.mtimes(JW, Jm.T) + damping * ca.SX.eye(6)
    dq = alpha * ca.mtimes(JW.T, ca.solve(JJt, e))  # Δq = α W Jᵀ (J W Jᵀ + λ² I)⁻¹ ξ
    big = ca.mmax(ca.fabs(dq))
    dq = ca.if_else(big > max_joint_step, dq * (max_joint_step / big), dq)
    return e, converged, dq, ca.mmax(ca.fabs(dq)) < STALL_STEP


def _iteration(arm: HPNArm, max_joint_step: float) -> ca.Function:
    """One iteration on the running branch: (state, params, last) → state (SX, inlined FK + J_c)."""
    x = ca.SX.sym("x", N_STATE)
    p = ca.SX.sym("p", N_PARAM)
    last = ca.SX.sym("last")
    q, it = x[:NQ], x[NQ + 6]
    T_target = ca.reshape(p[:16], 4, 4)
    mask = p[16:16 + NQ]
    kin = ca.Function("kin", [arm._q_sym], [arm._T_sym, arm._J_sym])
    T, J = kin(q)
    e, converged, dq, stalled = small_step(T, J, T_target, mask, p[16 + NQ:20 + NQ], max_joint_step, p[20 + NQ:])
    code = ca.if_else(converged, 1.0, ca.if_else(last, 3.0, ca.if_else(stalled, 2.0, RUNNING)))
    moves = code == RUNNING
    q_next = ca.if_else(moves, q + dq, q)
    it_next = ca.if_else(ca.logic_or(converged, last), it, it + 1)
    return ca.Function("step", [x, p, last], [ca.vertcat(q_next, e, it_next, code)])


def idle_branch(name: str, n_state: int = N_STATE, n_param: int = N_PARAM) -> ca.Function:
    """The branch of an iteration after the solve has stopped, (state, parameters, last) → the state
    unchanged: the ``if_else`` partner of an iteration function with the same signature."""
    x = ca.SX.sym("x", n_state)
    p = ca.SX.sym("p", n_param)
    last = ca.SX.sym("last")
    return ca.Function(name, [x, p, last], [x])


def build_small_step_function(arm: HPNArm, max_iters: int, max_joint_step: float) -> ca.Function:
    """The whole small-step solve of ``max_iters`` iterations as one MX function of the packed input."""
    step = ca.Function.if_else("small_step", _iteration(arm, max_joint_step), idle_branch("idle"))
    z = ca.MX.sym("z", N_IN)
    p = z[NQ:]
    x = ca.vertcat(z[:NQ], ca.MX.zeros(6), 0.0, RUNNING)
    for k in range(max_iters + 1):
        # the (max_iters + 1)-th pass only evaluates ξ at the last iterate and labels the cap
        x = step(x[N_STATE - 1] == RUNNING, x, p, 1.0 if k == max_iters else 0.0)
    return ca.Function(f"{arm._fk.name()}_pinv{max_iters}", [z], [x])


def small_step_function(arm: HPNArm, max_iters: int, max_joint_step: float) -> FastFunction:
    """:func:`build_small_step_function` compiled, built once per (arm, ``max_iters``) and cached."""
    per_arm = _CACHE.setdefault(arm, {})
    f = per_arm.get(max_iters)
    if f is None:
        f = per_arm[max_iters] = FastFunction(build_small_step_function(arm, max_iters, max_joint_step))
    return f


def pack_input(out: np.ndarray, q_init: np.ndarray, T_target: np.ndarray, mask: np.ndarray, alpha: float,
               tol_pos: float, tol_rot: float, damping: float, weight: np.ndarray | None = None) -> np.ndarray:
    """Write the packed input into ``out`` (:data:`N_IN`,) and return it; ``weight``: W's diagonal
    (21,) (``None``: ones, the minimum-norm step)."""
    out[:NQ] = q_init
    out[NQ:NQ + 16] = T_target.ravel(order="F")
    out[NQ + 16:2 * NQ + 16] = mask
    out[2 * NQ + 16:2 * NQ + 20] = (alpha, tol_pos, tol_rot, damping)
    out[2 * NQ + 20:] = 1.0 if weight is None else weight
    return out

