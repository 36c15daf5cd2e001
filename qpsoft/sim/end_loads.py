"""End-effector terms of the simulated arm's equilibrium (:mod:`.arm_statics`): the stiffness of a
follower wrench fixed in the end-effector frame, evaluated in the Newton iterations (the locked end's
pose constraint is compiled with the gravity terms, :mod:`.arm_gravity`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["follower_wrench_stiffness"]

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


@lru_cache(maxsize=8)
def _strict_upper(n: int) -> np.ndarray:
    """Mask of the entries above the diagonal of an (n, n) matrix (``np.triu(·, 1)``)."""
    return np.triu(np.ones((n, n), dtype=bool), 1)
