"""The delta's FK, constraint matrices and Jacobian as one compiled function (seed 001, Eq. 1–2), the
fast path of :meth:`~qpsoft.robots.delta.Delta.fk_jacobian` and
:meth:`~qpsoft.robots.delta.Delta.fk_jacobian_dot`.

For servo angles q [rad], one call of :func:`fk_kernel` returns the elbows c_i and tangents
t_i = ∂c_i/∂q_i, the FK point p (the closed form of Eq. 1), A⁻¹ and J = −A⁻¹B (Eq. 2): the float
kernel's operations (:meth:`~qpsoft.robots.delta.Delta._elbow`, ``_elbow_tangent``,
:func:`~.delta_geometry.sphere_intersection_floats`, ``_AB``, :func:`~.delta_geometry.inv3`) in
their order, as CasADi SX compiled to C (IEEE order kept, libm's sqrt, sin, cos), so the same bits
(:func:`build_fk_function` says how CasADi's simplifications are kept from regrouping them).
The sign of the FK's root is applied as a product with ±1 (what the float kernel's negation gives,
zeros included). Where the loop cannot close or A is singular the flag ``OK`` is 0 and the caller
runs the float kernel, which raises its errors.

Output layout: ``P`` (3), ``J`` (9, row-major), ``AI`` (A⁻¹, 9, row-major), ``ELBOWS`` (9: c_i by
rows), ``TANGENTS`` (9: t_i by rows), ``OK``.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any

from .delta_geometry import COS_GAMMA, SIN_GAMMA

if TYPE_CHECKING:
    from ..compiled import FastFunction

P, J, AI, ELBOWS, TANGENTS, OK = slice(0, 3), slice(3, 12), slice(12, 21), slice(21, 30), slice(30, 39), 39
N_IN, N_OUT = 10, 40


def fk_point(c: list[tuple], r: float) -> tuple[tuple[Any, Any, Any], Any]:
    """(:func:`~.delta_geometry.sphere_intersection_floats` on SX, the loop closes: no zero divisor
    and a non-negative square-root argument)."""
    import casadi as ca

    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = c
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    e0, e1, e2 = c0 - a0, c1 - a1, c2 - a2
    d = ca.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    x0, x1, x2 = d0 / d, d1 / d, d2 / d
    ii = x0 * e0 + x1 * e1 + x2 * e2
    w0, w1, w2 = e0 - ii * x0, e1 - ii * x1, e2 - ii * x2
    j = ca.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    y0, y1, y2 = w0 / j, w1 / j, w2 / j
    z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    x = 0.5 * d
    # j·j as the floats form it: CasADi would fold sqrt(s)·sqrt(s) into s (j ≥ 0, so fmax(j, 0) is j)
    y = (ii * ii + ca.fmax(j, 0.0) * j - 2.0 * ii * x) / (2.0 * j)
    arg = r * r - x * x - y * y
    z = ca.if_else(z2 < 0.0, -1.0, 1.0) * ca.sqrt(arg)  # −z where z2 < 0: a product with ±1 is exact
    closes = ca.logic_and(ca.logic_and(d != 0.0, j != 0.0), arg >= 0.0)
    return (a0 + x * x0 + y * y0 + z * z0, a1 + x * x1 + y * y1 + z * z1, a2 + x * x2 + y * y2 + z * z2), closes


def _inverse3(m: list[list[Any]], scale: float, one: Any) -> tuple[list[list[Any]], Any]:
    """(:func:`~.delta_geometry.inv3` on SX, |det| at least its singularity threshold); ``one``: an
    input holding 1.0 (CasADi turns x·(1/det) into x/det, which rounds differently; x·(one/det) it keeps)."""
    import casadi as ca

    (a, b, c), (d, e, f), (g, h, i) = m
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    r = one / det
    return [[A * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [B * r, (a * i - c * g) * r, (c * d - a * f) * r],
            [C * r, (b * g - a * h) * r, (a * e - b * d) * r]], ca.fabs(det) >= 1e-6 * scale ** 3


def build_fk_function(rad: float, lP: float, lD: float) -> Any:
    """The SX function [q (3,) [rad]; cos γ_i (3); sin γ_i (3); 1.0] ↦ the output layout of the
    module docstring (``rad`` = r_B − r_T, ``lP``, ``lD`` [m]). The chain azimuths and the one enter
    as inputs so that CasADi's simplifications cannot regroup the floats' operations: it folds a
    product of constants, (c₁ x) c₂ → (c₁ c₂) x (the tangents −l_P sin q_i cos γ_i), and turns
    x·(1/y) into x/y (A⁻¹), both of which round differently."""
    import casadi as ca

    u = ca.SX.sym("u", N_IN)
    q, cg, sg, one = u[0:3], u[3:6], u[6:9], u[9]  # cos γ_i, sin γ_i, 1.0 as inputs (see below)
    elbows, tangents = [], []
    for i in range(3):
        rr = rad + lP * ca.cos(q[i])
        elbows.append((rr * cg[i], rr * sg[i], lP * ca.sin(q[i])))
        s = -lP * ca.sin(q[i])
        tangents.append((s * cg[i], s * sg[i], lP * ca.cos(q[i])))
    p, closes = fk_point(elbows, lD)
    A, B = [], []
    for c, t in zip(elbows, tangents):
        dv = (p[0] - c[0], p[1] - c[1], p[2] - c[2])
        A.append([2.0 * dv[0], 2.0 * dv[1], 2.0 * dv[2]])  # ∂Γ_i/∂p
        B.append(-2.0 * (dv[0] * t[0] + dv[1] * t[1] + dv[2] * t[2]))  # ∂Γ_i/∂q_i
    Ai, regular = _inverse3(A, 2.0 * lD, one)
    Jac = [-Ai[r][c] * B[c] for r in range(3) for c in range(3)]  # J = −A⁻¹B (Eq. 2)
    out = [*p, *Jac, *(x for row in Ai for x in row), *(x for c in elbows for x in c),
           *(x for t in tangents for x in t), ca.logic_and(closes, regular)]
    return ca.Function("delta_fk_jacobian", [u], [ca.densify(ca.vertcat(*out))])


@lru_cache(maxsize=8)
def fk_kernel(rad: float, lP: float, lD: float) -> FastFunction:
    """The compiled :func:`build_fk_function`, once per process and geometry, its azimuth inputs set
    (call :func:`fk_eval`; one buffer: copy its output before the next call)."""
    from ..compiled import FastFunction

    f = FastFunction(build_fk_function(rad, lP, lD))
    f.input[3:6], f.input[6:9], f.input[9] = COS_GAMMA, SIN_GAMMA, 1.0
    return f


def fk_eval(kernel: FastFunction, q: tuple[float, float, float]) -> Any:
    """The kernel's output buffer at servo angles q [rad] (the azimuths as set by :func:`fk_kernel`)."""
    kernel.input[0:3] = q
    return kernel.evaluate()
