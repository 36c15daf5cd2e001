"""The plain-float kernel of the delta kinematics (seed 001, Sec. II-A.2), shared by its modules.

The chain azimuths γ_i, the closed-form solution of the loop closure Γ = 0 (Eq. 1) written once for
plain floats and for CasADi SX, and the small checks and 3×3 algebra the kernel runs on (no numpy
per call: one FK + Jacobian of :class:`~qpsoft.robots.delta.Delta` is a few microseconds).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InputError, SingularConfigurationError

MODEL_FILE = "delta_omav.yaml"
GAMMA = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
COS_GAMMA = tuple(math.cos(g) for g in GAMMA)
SIN_GAMMA = tuple(math.sin(g) for g in GAMMA)


class ScalarOps:
    """The few scalar functions the FK kernel needs, for floats or CasADi SX."""

    def __init__(self, sqrt: Any, flip: Any) -> None:
        self.sqrt, self.flip = sqrt, flip


def _float_flip(value: float, negative_if: float) -> float:
    return -value if negative_if < 0.0 else value


FLOAT_OPS = ScalarOps(math.sqrt, _float_flip)


def casadi_ops() -> ScalarOps:
    """The kernel's scalar functions on CasADi SX (CasADi is imported only here, when asked for)."""
    import casadi as ca

    return ScalarOps(ca.sqrt, lambda value, negative_if: ca.if_else(negative_if < 0, -value, value))


def sphere_intersection(c: tuple, r: float, ops: ScalarOps) -> tuple:
    """Point at distance r from the three centres c (closed form of Eq. 1), root with the larger z."""
    c1, c2, c3 = c
    d21 = (c2[0] - c1[0], c2[1] - c1[1], c2[2] - c1[2])
    d31 = (c3[0] - c1[0], c3[1] - c1[1], c3[2] - c1[2])
    d = ops.sqrt(d21[0] * d21[0] + d21[1] * d21[1] + d21[2] * d21[2])
    ex = (d21[0] / d, d21[1] / d, d21[2] / d)
    ii = ex[0] * d31[0] + ex[1] * d31[1] + ex[2] * d31[2]
    w = (d31[0] - ii * ex[0], d31[1] - ii * ex[1], d31[2] - ii * ex[2])
    j = ops.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    ey = (w[0] / j, w[1] / j, w[2] / j)
    ez = (ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2], ex[0] * ey[1] - ex[1] * ey[0])
    x = 0.5 * d
    y = (ii * ii + j * j - 2.0 * ii * x) / (2.0 * j)
    z = ops.flip(ops.sqrt(r * r - x * x - y * y), ez[2])  # sqrt of a negative: the loop cannot close
    return (c1[0] + x * ex[0] + y * ey[0] + z * ez[0], c1[1] + x * ex[1] + y * ey[1] + z * ez[1],
            c1[2] + x * ex[2] + y * ey[2] + z * ez[2])


def sphere_intersection_floats(c: tuple, r: float) -> tuple[float, float, float]:
    """:func:`sphere_intersection` on plain floats, written out (the same operations in the same
    order, so the same bits; ZeroDivisionError or ValueError where the loop cannot close)."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = c
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2  # c2 − c1
    e0, e1, e2 = c0 - a0, c1 - a1, c2 - a2  # c3 − c1
    d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    x0, x1, x2 = d0 / d, d1 / d, d2 / d
    ii = x0 * e0 + x1 * e1 + x2 * e2
    w0, w1, w2 = e0 - ii * x0, e1 - ii * x1, e2 - ii * x2
    j = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    y0, y1, y2 = w0 / j, w1 / j, w2 / j
    z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
    x = 0.5 * d
    y = (ii * ii + j * j - 2.0 * ii * x) / (2.0 * j)
    z = math.sqrt(r * r - x * x - y * y)
    if z2 < 0.0:
        z = -z
    return a0 + x * x0 + y * y0 + z * z0, a1 + x * x1 + y * y1 + z * z1, a2 + x * x2 + y * y2 + z * z2


def vec3(x: Any, name: str) -> tuple[float, float, float]:
    """Validate a 3-vector (shape (3,), finite) and return it as three floats."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (3,):  # the inner loops' case
        a, b, c = x.tolist()
        if math.isfinite(a) and math.isfinite(b) and math.isfinite(c):
            return a, b, c
    arr = np.asarray(x, dtype=float)
    if arr.shape != (3,):
        raise InputError(f"{name} must have shape (3,), got {arr.shape}")
    a, b, c = float(arr[0]), float(arr[1]), float(arr[2])
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise InputError(f"{name} contains NaN or inf: {arr}")
    return a, b, c


def inv3(m: list[list[float]], scale: float) -> tuple[list[list[float]], float]:
    """Inverse and determinant of a 3×3 matrix by cofactors (plain floats).

    Raises when |det| / scale³ falls below 1e-6 (``scale``: the size of one row).
    """
    (a, b, c), (d, e, f), (g, h, i) = m
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    if abs(det) < 1e-6 * scale ** 3:
        raise SingularConfigurationError("delta: A = dΓ/dp is singular (parallel singularity)")
    r = 1.0 / det
    return [
        [A * r, (c * h - b * i) * r, (b * f - c * e) * r],
        [B * r, (a * i - c * g) * r, (c * d - a * f) * r],
        [C * r, (b * g - a * h) * r, (a * e - b * d) * r],
    ], det

