"""The System A gate's common case as one compiled test (the fast path of
:meth:`~qpsoft.control.aerial.gate.AerialGate.check`).

For a frame that follows an accepted one outside the safe state, checks 2–4 and 6 of
:mod:`.gate` (finite fields, a proper rotation, physical servo readings, the jump bounds since the
last accepted frame) are evaluated in one call of a compiled CasADi function of the two frames'
numbers and Δt. It answers only *accept*, and only with a margin: every quantity must lie inside its
bound by at least ``MARGIN`` · (1 + |bound|), far beyond the few ulps by which its own evaluation
(C, where the float checks use numpy's product for R_aᵀ R_b) may differ from theirs. Wherever the
margin is not met the float checks run and decide, so the verdicts are theirs: a frame the fast
path accepts is one they accept.

Input layout (``N_IN``): the frame's R (row-major), p, v, ω, q, a, q̇; the last accepted frame's R,
p, v, ω, q; Δt = min(t − t_last, horizon) [s].
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ...compiled import FastFunction
    from .gate import AerialGateSettings

MARGIN = 1e-9
N_IN = 49
_HUGE = 1.7976931348623157e308  # the largest finite double: |x| ≤ it is false for ±∞ and NaN


def _inside(value: Any, bound: float | Any) -> Any:
    """value ≤ bound with the margin (SX)."""
    return value <= bound - MARGIN * (1.0 + bound)


def _norm3(x: Any, y: Any, z: Any) -> Any:
    import casadi as ca

    return ca.sqrt(x * x + y * y + z * z)


def _rotation_ok(R: list[Any], tol: float) -> Any:
    """:func:`~qpsoft.control.stages.gate.rotation_problem` is "" (with the margin)."""
    import casadi as ca

    a, b, c, d, e, f, g, h, i = R
    dev = ca.fmax(ca.fmax(ca.fmax(ca.fabs(a * a + d * d + g * g - 1.0), ca.fabs(b * b + e * e + h * h - 1.0)),
                          ca.fmax(ca.fabs(c * c + f * f + i * i - 1.0), ca.fabs(a * b + d * e + g * h))),
                  ca.fmax(ca.fabs(a * c + d * f + g * i), ca.fabs(b * c + e * f + h * i)))
    triple = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return ca.logic_and(_inside(dev, tol), triple >= 0.5)  # a rotation within tol ≤ 0.1 has det ≈ 1


def _turn(Ra: list[Any], Rb: list[Any]) -> Any:
    """:func:`~qpsoft.control.aerial.gate.rotation_angle` |Log(R_aᵀ R_b)| [rad]."""
    import casadi as ca

    r = [[sum(Ra[3 * k + m] * Rb[3 * k + n] for k in range(3)) for n in range(3)] for m in range(3)]
    x, y, z = r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]
    return ca.atan2(0.5 * _norm3(x, y, z), 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0))


def build_gate_function(s: AerialGateSettings, q_min: float, q_max: float) -> Any:
    """The SX function of the ``N_IN`` inputs ↦ 1 where the fast path may accept, else 0."""
    import casadi as ca

    u = ca.SX.sym("u", N_IN)
    v = [u[k] for k in range(N_IN)]
    R, p, vel, w, q, _, qd = v[0:9], v[9:12], v[12:15], v[15:18], v[18:21], v[21:24], v[24:27]
    Ra, pa, va, wa, qa, dt = v[27:36], v[36:39], v[39:42], v[42:45], v[45:48], v[48]
    tests = [ca.fabs(x) <= _HUGE for x in v[0:27]]  # check 2
    tests.append(_rotation_ok(R, s.rotation_tol))  # check 3
    lo, hi = q_min - s.servo_margin, q_max + s.servo_margin  # check 4
    for k in range(3):
        tests += [q[k] >= lo + MARGIN * (1.0 + abs(lo)), _inside(q[k], hi), _inside(ca.fabs(qd[k]), s.max_servo_rate)]
    a_max, al_max = s.max_base_acceleration, s.max_base_angular_acceleration  # check 6
    tests.append(_inside(_norm3(*(p[k] - pa[k] - va[k] * dt for k in range(3))),
                         s.noise_pos + 0.5 * a_max * dt * dt))
    tests.append(_inside(_norm3(*(vel[k] - va[k] for k in range(3))), s.noise_vel + a_max * dt))
    tests.append(_inside(_turn(Ra, R), s.noise_rot + _norm3(*wa) * dt + 0.5 * al_max * dt * dt))
    tests.append(_inside(_norm3(*(w[k] - wa[k] for k in range(3))), s.noise_gyro + al_max * dt))
    for k in range(3):
        tests.append(_inside(ca.fabs(q[k] - qa[k]), s.noise_servo + s.max_servo_rate * dt))
    ok = tests[0]
    for t in tests[1:]:
        ok = ca.logic_and(ok, t)
    return ca.Function("aerial_gate_accept", [u], [ca.densify(ok)])


@lru_cache(maxsize=8)
def gate_kernel(s: AerialGateSettings, q_min: float, q_max: float) -> FastFunction:
    """The compiled :func:`build_gate_function`, once per process and settings (one input buffer:
    each gate writes it whole before evaluating)."""
    from ...compiled import FastFunction

    return FastFunction(build_gate_function(s, q_min, q_max))
