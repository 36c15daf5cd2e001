"""The delta's inverse kinematics with the workspace test as one compiled function (seed 001,
Sec. II-A.2 and IV-B.3), the fast path of :meth:`~qpsoft.robots.delta.Delta.ik`.

One call of :func:`ik_kernel` evaluates, for an EE point p [m] in F_D, both elbow roots of every
chain (the tangent half-angle solution of :meth:`~qpsoft.robots.delta.Delta._ik_chain`), which of
them is elbow-out, whether the chosen angles lie in the servo range, and the buffer, swing and
folding tests of :meth:`~qpsoft.robots.delta.Delta._within_limits` at the chosen angles. Every
operation is the float kernel's, in its order, as CasADi SX compiled to C (IEEE order kept, libm's
sqrt, atan2, sin, cos, asin, acos; ``remainder`` is exact in both), so the roots carry the same bits.
The buffer, swing and folding angles may differ from the float kernel's by a few ulps (CasADi folds
products of constants, (c₁ x) c₂ → (c₁ c₂) x), so the compiled test asks each of those margins to be
at least ``MARGIN`` (1e-9 rad, far beyond that): an angle it passes, the float kernel passes too, and
one closer to its limit goes to the float kernel.

The caller picks each chain's root from the two returned (a Python conditional, so the angle itself
never passes through an ``if_else`` sum); wherever a flag is not set (a chain out of reach, only the
elbow-in root, outside the servo range, a workspace limit violated, a NaN anywhere, a loop that
cannot close) the caller runs the float kernel, which decides and raises the same errors.

Output layout (``OUT``): per chain i, [root 1, root 2, root 2 is elbow-out] at 3 i … 3 i + 2; then
``CHAINS_OK`` (every chain has an elbow-out root in the servo range) and ``LIMITS_OK`` (also every
workspace margin ≥ 0, the angle margins ≥ ``MARGIN``).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import TYPE_CHECKING, Any

from .delta_fk_compiled import fk_point
from .delta_geometry import COS_GAMMA, SIN_GAMMA

if TYPE_CHECKING:
    from ..compiled import FastFunction

CHAINS_OK, LIMITS_OK = 9, 10
N_OUT = 11
MARGIN = 1e-9  # [rad] the angle margins the compiled workspace test asks for (module docstring)

#: (r_B − r_T, l_P, l_D, q_min, q_max, buffer angle, swing max, elbow angle max) [m, rad]
Geometry = tuple[float, float, float, float, float, float, float, float]


def _chain_roots(i: int, p: Any, g: Geometry) -> tuple[Any, Any, Any, Any]:
    """(root 1, root 2, root 2 elbow-out, chain reachable with an elbow-out root in range) of chain
    i: :meth:`Delta._ik_chain` on SX (its expressions in its order)."""
    import casadi as ca

    rad, lP, lD, q_min, q_max = g[:5]
    x = COS_GAMMA[i] * p[0] + SIN_GAMMA[i] * p[1] - rad
    y = -SIN_GAMMA[i] * p[0] + COS_GAMMA[i] * p[1]
    z = p[2]
    E, F = 2.0 * x * lP, 2.0 * z * lP
    G = x * x + y * y + z * z + lP ** 2 - lD ** 2
    disc = E * E + F * F - G * G
    s = ca.sqrt(disc)
    qq = ca.if_else(F != 0.0, F + ca.copysign(s, F), s)
    two_pi = 2.0 * math.pi
    r1 = ca.remainder(2.0 * ca.atan2(qq, G + E), two_pi)
    r2 = ca.remainder(2.0 * ca.atan2(G - E, qq), two_pi)
    out1 = -x * ca.sin(r1) + z * ca.cos(r1) > 0.0  # elbow-out: dΓ/dq < 0
    out2 = -x * ca.sin(r2) + z * ca.cos(r2) > 0.0
    best = ca.if_else(out2, r2, r1)  # only judged here; the caller takes the root itself
    ok = ca.logic_and(ca.logic_and(disc >= 0.0, ca.logic_or(out1, out2)),
                      ca.logic_and(best >= q_min - 1e-12, best <= q_max + 1e-12))
    return r1, r2, out2, ok


def _clamp(v: Any) -> Any:
    """max(−1, min(1, v)) as the float kernel writes it."""
    import casadi as ca

    return ca.fmax(-1.0, ca.fmin(1.0, v))


def _within_limits(q: list[Any], g: Geometry) -> Any:
    """:meth:`Delta._within_limits` of the angles q (SX): every margin ≥ 0 and the loop closes."""
    import casadi as ca

    rad, lP, lD, q_min, q_max, buffer, swing, fold = g
    trig = [(ca.cos(qi), ca.sin(qi)) for qi in q]
    elbows = [((rad + lP * cq) * COS_GAMMA[i], (rad + lP * cq) * SIN_GAMMA[i], lP * sq)
              for i, (cq, sq) in enumerate(trig)]
    (p0, p1, p2), ok = fk_point(elbows, lD)
    for i in range(3):
        qi, (cq, sq), (c0, c1, c2) = q[i], trig[i], elbows[i]
        cg, sg, st = COS_GAMMA[i], SIN_GAMMA[i], -lP * sq
        d0, d1, d2 = (p0 - c0) / lD, (p1 - c1) / lD, (p2 - c2) / lD
        t0, t1, t2 = st * cg / lP, st * sg / lP, lP * cq / lP
        tests = (qi - q_min >= 0.0, q_max - qi >= 0.0,  # the roots' bits: exact
                 ca.asin(_clamp(d0 * t0 + d1 * t1 + d2 * t2)) - buffer >= MARGIN,
                 swing - ca.fabs(ca.asin(_clamp(-d0 * sg + d1 * cg))) >= MARGIN,
                 fold - ca.acos(_clamp(d0 * (cq * cg) + d1 * (cq * sg) + d2 * sq)) >= MARGIN)
        for test in tests:
            ok = ca.logic_and(ok, test)
    return ok


def build_ik_function(g: Geometry) -> Any:
    """The SX function p (3,) [m] ↦ the ``OUT`` layout of the module docstring."""
    import casadi as ca

    p = ca.SX.sym("p", 3)
    outs, best, chains_ok = [], [], None
    for i in range(3):
        r1, r2, out2, ok = _chain_roots(i, p, g)
        outs += [r1, r2, out2]
        best.append(ca.if_else(out2, r2, r1))
        chains_ok = ok if chains_ok is None else ca.logic_and(chains_ok, ok)
    limits_ok = ca.logic_and(chains_ok, _within_limits(best, g))
    return ca.Function("delta_ik_strict", [p], [ca.densify(ca.vertcat(*outs, chains_ok, limits_ok))])


@lru_cache(maxsize=8)
def ik_kernel(g: Geometry) -> FastFunction:
    """The compiled :func:`build_ik_function` of geometry ``g``, built once per process (one buffer:
    copy its output before the next call)."""
    from ..compiled import FastFunction

    return FastFunction(build_ik_function(g))
