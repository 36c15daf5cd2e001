"""PBKS's real-time target (Alg. 1 step 5, Sec. IV-A.2) as one compiled CasADi function per arm.

:meth:`~qpsoft.control.pbks.PBKS._realtime_target` with analytic Jacobians runs here: the small
pseudoinverse steps from q_n toward the arm goal pose (Eq. 5–7) stop at the first iterate whose
phase Φ (Eq. 10) reaches or crosses φ_d, and the min-norm Newton correction onto Φ(q) = φ_d
follows, all in one ``casadi.Function`` of one packed vector, compiled once per (arm, iteration cap)
through :class:`~qpsoft.compiled.FastFunction`. The stops, their order and the iteration counts are
those of the Python loop (:func:`~qpsoft.control.iterative.iterate_small_steps` with the phase
``stop``): the phase of an iterate is read from the next pass's FK, so the crossing test of the
move made in pass k runs at the start of pass k + 1, before that pass's convergence test.

Packed input (:data:`N_IN`): q_init (21) | vec(T_target) (16) | step mask (21) | α | tol_pos [m] |
tol_rot [rad] | damping | φ_d [rad] | side (sign of φ_d − φ_n) | φ_n [rad] | unwrap (0/1) |
projection mask (20) | metric W's diagonal (21; ones: the minimum-norm steps and correction). Packed output (:data:`N_OUT`): q (21) | ξ (6) | iterations | status code
(:data:`STATUS`) | phase track [rad] | the corrected q_arm (20; meaningful when stopped) | vec(T_arm)
(16) of the corrected q_arm [m].
"""

from __future__ import annotations

import math
import weakref

import casadi as ca
import numpy as np

from ..compiled import FastFunction
from ..robots.hpn import NQ, NQ_ARM, HPNArm
from .compiled_steps import RUNNING, idle_branch, small_step

STOPPED = 4.0
STATUS = {1.0: "converged", 2.0: "stalled", 3.0: "max_iters", STOPPED: "stopped"}
PROJECTION_ITERS = 8  # Newton corrections onto Φ(q) = φ_d
CROSS_TOL = 1e-9  # [rad] |φ_d − Φ| below this counts as reached
PROJECTION_TOL = 1e-10  # [rad] Newton correction stops below this phase residual
N_STATE = NQ + 6 + 3  # q | ξ | iterations | status code | phase track
N_PARAM = 16 + NQ + 8 + NQ_ARM + NQ
W_AT = 24 + NQ + NQ_ARM  # where W's diagonal starts in the parameters
N_IN = NQ + N_PARAM
N_OUT = N_STATE + NQ_ARM + 16
OUT_Q, OUT_T = slice(N_STATE, N_STATE + NQ_ARM), slice(N_STATE + NQ_ARM, N_OUT)

_CACHE: "weakref.WeakKeyDictionary[HPNArm, dict[int, FastFunction]]" = weakref.WeakKeyDictionary()
_PHASES: weakref.WeakKeyDictionary[HPNArm, FastFunction] = weakref.WeakKeyDictionary()
PH_N, PH_G, PH_T = slice(0, 3), slice(3, 6), slice(6, 22)  # the phases function's output parts


def _wrap(a: ca.SX) -> ca.SX:
    """:func:`~qpsoft.lie.wrap_angle` symbolically: π − mod(π − a, 2π) with numpy's floor-mod."""
    two_pi = 2.0 * math.pi
    m = ca.fmod(math.pi - a, two_pi)
    m = ca.if_else(ca.logic_and(m != 0, m < 0), m + two_pi, m)
    return math.pi - m


def _tracked(raw: ca.SX, ref: ca.SX, unwrap: ca.SX) -> ca.SX:
    """Φ on the branch nearest ``ref`` when unwrapping (:func:`~qpsoft.lie.unwrap_to`), else raw."""
    return ca.if_else(unwrap > 0, ref + _wrap(raw - ref), raw)


def _iteration(arm: HPNArm, max_joint_step: float) -> ca.Function:
    """One pass on the running branch: the crossing test of the last move, then one small step."""
    x = ca.SX.sym("x", N_STATE)
    p = ca.SX.sym("p", N_PARAM)
    last = ca.SX.sym("last")
    q, e_prev, it, ref = x[:NQ], x[NQ:NQ + 6], x[NQ + 6], x[NQ + 8]
    T_target = ca.reshape(p[:16], 4, 4)
    mask = p[16:16 + NQ]
    phi_d, side, unwrap = p[20 + NQ], p[21 + NQ], p[23 + NQ]
    kin = ca.Function("kin", [arm._q_sym], [arm._T_sym, arm._J_sym])
    T, J = kin(q)
    moved = it > 0  # the crossing test belongs to the move that led to this iterate
    phi = _tracked(ca.atan2(T[0, 3], T[1, 3]), ref, unwrap)  # Eq. (10), θ_rot = 0: T is T_arm
    crossed = ca.logic_or(ca.logic_or(side == 0, ca.sign(phi_d - phi) != side), ca.fabs(phi_d - phi) < CROSS_TOL)
    stop = ca.logic_and(moved, crossed)
    ref_next = ca.if_else(ca.logic_and(moved, unwrap > 0), phi, ref)
    e, converged, dq, stalled = small_step(T, J, T_target, mask, p[16 + NQ:20 + NQ], max_joint_step, p[W_AT:])
    code = ca.if_else(stop, STOPPED, ca.if_else(converged, 1.0, ca.if_else(
        last, 3.0, ca.if_else(stalled, 2.0, RUNNING))))
    moves = code == RUNNING
    q_next = ca.if_else(moves, q + dq, q)
    it_next = ca.if_else(moves, it + 1, it)
    e_next = ca.if_else(stop, e_prev, e)  # a stopped solve reports the error before its last move
    return ca.Function("pbks_step", [x, p, last], [ca.vertcat(q_next, e_next, it_next, code, ref_next)])


def _projection(arm: HPNArm) -> ca.Function:
    """One min-norm Newton correction onto Φ(q) = φ_d in the metric W (Δq = W g r / gᵀ W g):
    (q_arm, track, done, p) → the same, advanced."""
    q_arm = ca.SX.sym("q_arm", NQ_ARM)
    ref = ca.SX.sym("ref")
    done = ca.SX.sym("done")
    p = ca.SX.sym("p", N_PARAM)
    phi_d, unwrap, gmask, w_arm = p[20 + NQ], p[23 + NQ], p[24 + NQ:W_AT], p[W_AT + 1:]
    T_arm = arm._fk_arm(ca.vertcat(0, q_arm))
    raw = ca.atan2(T_arm[0, 3], T_arm[1, 3])  # Eq. (10)
    g = ca.jacobian(raw, q_arm).T * gmask  # ∂Φ/∂q_arm, torsion coordinates zeroed
    phi = _tracked(raw, ref, unwrap)
    r = phi_d - phi
    gw = g * w_arm  # W = I: g exactly
    gg = ca.dot(g, gw)
    stop = ca.logic_or(done > 0, ca.logic_or(ca.fabs(r) < PROJECTION_TOL, gg < 1e-12))
    q_next = ca.if_else(stop, q_arm, q_arm + gw * (r / gg))
    return ca.Function("pbks_project", [q_arm, ref, done, p],
                       [q_next, ca.if_else(stop, ref, phi), ca.if_else(stop, 1.0, 0.0)])


def build_realtime_function(arm: HPNArm, max_iters: int, max_joint_step: float) -> ca.Function:
    """The whole real-time target (steps, crossing stop, phase correction) as one MX function."""
    idle = idle_branch("pbks_idle", N_STATE, N_PARAM)
    step = ca.Function.if_else("pbks_small_step", _iteration(arm, max_joint_step), idle)
    project = _projection(arm)
    z = ca.MX.sym("z", N_IN)
    p = z[NQ:]
    x = ca.vertcat(z[:NQ], ca.MX.zeros(6), 0.0, RUNNING, p[22 + NQ])
    for k in range(max_iters + 1):
        # the (max_iters + 1)-th pass only tests the last move's crossing and labels the cap
        x = step(x[NQ + 7] == RUNNING, x, p, 1.0 if k == max_iters else 0.0)
    q_arm, ref, done = x[1:NQ], x[NQ + 8], ca.if_else(x[NQ + 7] == STOPPED, 0.0, 1.0)
    for _ in range(PROJECTION_ITERS):
        q_arm, ref, done = project(q_arm, ref, done, p)
    T_arm = arm._fk_arm(ca.vertcat(0.0, q_arm))  # the corrected target's pose, for Eq. (11)'s e_k
    return ca.Function(f"{arm._fk.name()}_pbks{max_iters}", [z], [ca.vertcat(x, q_arm, ca.vec(T_arm))])


def realtime_function(arm: HPNArm, max_iters: int, max_joint_step: float) -> FastFunction:
    """:func:`build_realtime_function` compiled, built once per (arm, ``max_iters``) and cached."""
    per_arm = _CACHE.setdefault(arm, {})
    f = per_arm.get(max_iters)
    if f is None:
        f = per_arm[max_iters] = FastFunction(build_realtime_function(arm, max_iters, max_joint_step))
    return f


def build_phases_function(arm: HPNArm) -> ca.Function:
    """Alg. 1 step 1's evaluations of one cycle as one SX function: (q_n^arm | q_g^arm) (40,) →
    Φ(q_n), x_n, y_n | Φ(q_g), x_g, y_g | vec(T_arm(q_g)) (22,), with (x, y) the arm-frame tip
    position and Φ = atan2(x, y) (Eq. 10): the expressions of the arm's packed kinematics, so the
    values are those of :meth:`~qpsoft.robots.hpn.HPNArm.evaluate`."""
    z = ca.SX.sym("z", 2 * NQ_ARM)
    parts = []
    for q_arm in (z[:NQ_ARM], z[NQ_ARM:]):
        T_arm = arm._fk_arm(ca.vertcat(0.0, q_arm))
        parts.append(ca.vertcat(ca.atan2(T_arm[0, 3], T_arm[1, 3]), T_arm[0, 3], T_arm[1, 3]))
    return ca.Function(f"{arm._fk.name()}_pbks_phases", [z], [ca.densify(ca.vertcat(*parts, ca.vec(T_arm)))])


def phases_function(arm: HPNArm) -> FastFunction:
    """:func:`build_phases_function` compiled, built once per arm and cached."""
    f = _PHASES.get(arm)
    if f is None:
        f = _PHASES[arm] = FastFunction(build_phases_function(arm))
    return f


def pack_input(out: np.ndarray, q_init: np.ndarray, T_target: np.ndarray, mask: np.ndarray,
               settings: tuple[float, float, float, float], phi_d: float, side: float, phi_n: float,
               unwrap: bool, gmask: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
    """Write the packed input into ``out`` (:data:`N_IN`,) and return it; ``settings`` is
    (α, tol_pos [m], tol_rot [rad], damping); ``weight``: W's diagonal (21,) (``None``: ones)."""
    out[:NQ] = q_init
    out[NQ:NQ + 16] = T_target.ravel(order="F")
    out[NQ + 16:2 * NQ + 16] = mask
    out[2 * NQ + 16:2 * NQ + 20] = settings
    out[2 * NQ + 20:2 * NQ + 24] = (phi_d, side, phi_n, 1.0 if unwrap else 0.0)
    out[2 * NQ + 24:NQ + W_AT] = gmask
    out[NQ + W_AT:] = 1.0 if weight is None else weight
    return out


def pack_cycle(out: np.ndarray, q_n_arm: np.ndarray, T_target: np.ndarray, phi_d: float, side: float,
               phi_n: float, unwrap: bool) -> np.ndarray:
    """Write the parts of the packed input that change from cycle to cycle into ``out`` (filled
    once by :func:`pack_input`, with θ_rot = 0): q_init's arm coordinates q_n^arm (20,), vec(T_target)
    and (φ_d, side, φ_n, unwrap); returns ``out``."""
    out[1:NQ] = q_n_arm
    out[NQ:NQ + 16] = T_target.ravel(order="F")
    out[2 * NQ + 20:2 * NQ + 24] = (phi_d, side, phi_n, 1.0 if unwrap else 0.0)
    return out
