"""The judgement of the arm allocation QP (Eq. 12, ``qp:daqp``) as one compiled call.

:meth:`~qpsoft.control.allocation.ArmAllocator._daqp` hands DAQP the scaled step x of
min ‖W J_c,arm (J_a S x − Δq_act)‖² + ε ‖x‖² s.t. G (P + S x) ≤ h, |x| ≤ b. What follows DAQP is
elementwise arithmetic and maxima on small vectors: the judgement the QP layer makes (x finite, its
largest violation at most ``FEAS_TOL`` · max(1, ‖x‖∞)), whether a bound or polytope row is active
at x (the step was cut), and the new inputs P + S x. One SX function of one packed vector does it,
compiled once per size through :class:`~qpsoft.compiled.FastFunction`; the products G x stay with
numpy (their summation order is BLAS's), so every value and flag is that of the numpy form.

Packed input: x (n) | G x (m) | h (m, ≥ 0, before the ``BIG`` clip) | b (n) | P (n) [Pa] | S (n) [Pa].
Output: ok (0/1) | active (0/1) | P + S x (n) [Pa].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..compiled import FastFunction
from ..solvers.daqp_form import BIG
from ..solvers.qp import FEAS_TOL

_CACHE: dict[tuple[int, int], FastFunction] = {}


def layout(n: int, m: int) -> dict[str, slice]:
    """Where each part of the packed input lies, for n variables and m polytope rows."""
    edges = np.cumsum([0, n, m, m, n, n, n])
    names = ("x", "Gx", "h", "bound", "P", "S")
    return {k: slice(int(a), int(b)) for k, a, b in zip(names, edges[:-1], edges[1:])}


def build_judge_function(n: int, m: int) -> ca.Function:
    """The judgement after DAQP (see the module doc) as one SX function of the packed input."""
    L = layout(n, m)
    z = ca.SX.sym("z", L["S"].stop)
    x, Gx, h, bound, P, S = (z[L[k]] for k in ("x", "Gx", "h", "bound", "P", "S"))
    ax = ca.fabs(x)
    finite = ca.mmin(ca.if_else(ax < np.inf, 1.0, 0.0)) > 0  # false for NaN as for ±inf
    # DaqpForm.violation on the clipped h and the bounds ∓b (max(−b − x, x − b) is |x| − b exactly)
    viol = ca.fmax(ca.fmax(0.0, ca.mmax(Gx - ca.fmin(h, BIG))), ca.mmax(ax - bound))
    ok = ca.logic_and(finite, ca.logic_not(viol > FEAS_TOL * ca.fmax(1.0, ca.mmax(ax))))
    active_box = ca.mmax(ca.if_else(ax > bound - 1e-7, 1.0, 0.0)) > 0
    active_poly = ca.mmax(ca.if_else(Gx >= h - 1e-6 * ca.fmax(1.0, h), 1.0, 0.0)) > 0  # h ≥ 0: |h| is h
    out = ca.vertcat(ca.if_else(ok, 1.0, 0.0), ca.if_else(ca.logic_or(active_box, active_poly), 1.0, 0.0), P + x * S)
    return ca.Function(f"allocation_judge_{n}_{m}", [z], [ca.densify(out)])


def judge_function(n: int, m: int, bound: np.ndarray, scale: np.ndarray) -> FastFunction:
    """:func:`build_judge_function` compiled (once per size), with buffers of its own and the step
    bound b and column scale S written into its input."""
    f = _CACHE.get((n, m))
    if f is None:
        f = _CACHE[(n, m)] = FastFunction(build_judge_function(n, m))
    own = f.own_buffers()
    L = layout(n, m)
    own.input[L["bound"]], own.input[L["S"]] = bound, scale
    return own


_PID_CACHE: dict[int, FastFunction] = {}


def build_pid_function(n: int) -> ca.Function:
    """The incremental PID of Eq. (11) on n axes as one SX function of (e | e₁ | e₂ | K_p | K_i | K_d)
    (6n,): u = K_p (e − e₁) + K_i e + K_d ((e − 2 e₁) + e₂), elementwise, each operation in the order
    :class:`~qpsoft.control.allocation.IncrementalPID` takes it, so u is the numpy form's bit for bit
    (elementwise IEEE operations; the generated C is compiled without ``-ffast-math``)."""
    from .allocation import pid_increment  # the one expression of Eq. (11) (allocation imports this module)

    z = ca.SX.sym("z", 6 * n)
    e, e1, e2, kp, ki, kd = (z[k * n:(k + 1) * n] for k in range(6))
    u = pid_increment(kp, ki, kd, e, e1, e2)
    return ca.Function(f"incremental_pid_{n}", [z], [ca.densify(u)])


def pid_function(kp: np.ndarray, ki: np.ndarray, kd: np.ndarray) -> FastFunction:
    """:func:`build_pid_function` compiled (once per size), with buffers of its own and the gains
    (n,) each written into its input."""
    n = kp.size
    f = _PID_CACHE.get(n)
    if f is None:
        f = _PID_CACHE[n] = FastFunction(build_pid_function(n))
    own = f.own_buffers()
    own.input[3 * n:] = np.concatenate([kp, ki, kd])
    return own
