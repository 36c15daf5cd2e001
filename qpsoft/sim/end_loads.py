"""End-effector terms of the simulated arm's equilibrium (:mod:`.arm_statics`): the stiffness of a
follower wrench fixed in the end-effector frame, and the locked end's pose constraint (Eq. 5–6),
both evaluated in the Newton iterations.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .. import lie

__all__ = ["follower_wrench_stiffness", "lock_error"]

_LOG_SERIES_BELOW, _LOG_NEAR_PI_COS = lie._SMALL, lie._NEAR_PI_COS  # the branches of lie's SO(3) Log


def follower_wrench_stiffness(J_world: np.ndarray, T_tool: np.ndarray, wrench_local: np.ndarray) -> np.ndarray:
    """∂(J_localᵀ w)/∂q for a wrench w fixed in the end-effector frame, on a chain of 1-DoF joints.

    With the spatial Jacobian columns ξ_i = (v_i, ω_i) and the wrench in world coordinates about
    the origin λ = (f, m), the term is D_ij = −λᵀ [ξ_j, ξ_i] for j > i and 0 otherwise
    ([·,·] the Lie bracket of twists): joint j > i moves the wrench but not joint i's axis.
    Non-symmetric, as a follower load's stiffness is.

    Args:
        J_world: (6, n) spatial Jacobian (Pinocchio WORLD) of the end-effector joint.
        T_tool: (4, 4) end-effector pose; wrench_local: (6,) [f; τ] in the end-effector frame.
    """
    R, p = T_tool[:3, :3], T_tool[:3, 3]
    f = R @ wrench_local[:3]
    m = R @ wrench_local[3:] + _cross(p, f)
    V, W = J_world[:3], J_world[3:]
    Wt = W.T
    A = V.T @ _cross(f, Wt).T  # A_ij = v_i · (f × ω_j)
    M = A - A.T + Wt @ _cross(m, Wt).T  # λᵀ [ξ_j, ξ_i]
    return -np.where(_strict_upper(M.shape[0]), M, 0.0)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for a (3,) vector and (…, 3) rows, the same products and differences as ``np.cross``
    without its axis handling (this runs in every Newton step of the follower-load Hessian)."""
    out = np.empty(b.shape)
    a0, a1, a2 = a[0], a[1], a[2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def lock_error(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """:func:`qpsoft.lie.pose_error_unchecked` (Eq. 5–6) bit for bit, with fewer NumPy calls: the
    locked-end constraint is evaluated at every Newton iterate. The 3 × 3 product stays NumPy's (its
    BLAS kernel fuses multiply-adds); the trace, the matrix–vector product and the antisymmetric
    part are taken on Python floats in NumPy's order (the same IEEE roundings)."""
    Ra = A[:3, :3]
    R = Ra.T @ B[:3, :3]  # Eq. (5)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    c = 0.5 * ((r00 + r11) + r22 - 1.0)  # cos θ (ndarray.trace adds left to right)
    if c < _LOG_NEAR_PI_COS:  # the axis from the symmetric part: the general code
        return lie.pose_error_unchecked(A, B)
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = Ra.tolist()
    d0, d1, d2 = (B[:3, 3] - A[:3, 3]).tolist()
    out = np.empty(6)
    out[:3] = (a00 * d0 + a10 * d1 + a20 * d2, a01 * d0 + a11 * d1 + a21 * d2, a02 * d0 + a12 * d1 + a22 * d2)
    a = 0.5 * np.array([r21 - r12, r02 - r20, r10 - r01])  # sin θ · n
    s2 = float(a @ a)
    if s2 < _LOG_SERIES_BELOW:
        out[3:] = a * (1.0 + s2 / 6.0 + 3.0 * s2 * s2 / 40.0)  # asin(s)/s series, Eq. (6)
    else:
        s = np.sqrt(s2)
        out[3:] = a * (np.arctan2(s, c) / s)
    return out


@lru_cache(maxsize=8)
def _strict_upper(n: int) -> np.ndarray:
    """Mask of the entries above the diagonal of an (n, n) matrix (``np.triu(·, 1)``)."""
    return np.triu(np.ones((n, n), dtype=bool), 1)
