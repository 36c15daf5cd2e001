"""SO(3) and SE(3) for qpsoft: hat/vee, exp, Log, the pose error of Eq. (5)–(6), user 6-vectors, quaternions.

Two twins of each map: the plain functions take and return numpy arrays; the ``ca_`` functions take CasADi
``SX``/``MX`` expressions and are what the symbolic robot models are built from. Both are exact and finite
at the identity and near π, with finite derivatives at the identity (no ``acos`` of the trace).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .errors import InputError, NotARotationError

_SMALL = 1e-8  # below this squared sine, Log uses its Taylor series
_NEAR_PI_COS = -0.99  # below this cos θ, Log takes the axis from the symmetric part
_ROT_TOL = 1e-6
_MAX_TRANSLATION = 1e150  # [m] a checked transform's translation (its mm, Log and products stay finite)
_WRAP_ABOVE = 1e6  # [rad] exp_so3 reduces larger angles mod 2π (below, Rodrigues on w as given)


# ----------------------------------------------------------------------------- validation
def as_array(x: Any, name: str) -> np.ndarray:
    """``x`` as a float array; InputError naming ``name`` for non-numeric (text included) or ragged input."""
    try:
        arr = np.asarray(x)
        if arr.dtype.kind in "USVc":  # numpy would read "1.5" as a number and drop an imaginary part
            raise TypeError(f"{arr.dtype} values where real numbers belong")
        return arr.astype(float, copy=False)
    except (ValueError, TypeError) as exc:
        raise InputError(f"{name} must be numeric, got {type(x).__name__}: {exc}") from exc


def as_scalar(x: Any, name: str) -> float:
    """Validate a finite real number (a bool is not one); InputError naming ``name`` otherwise."""
    if type(x) is float and x - x == 0.0:  # a finite Python float passes as it is (no array round trip)
        return x
    arr = as_array(x, name)
    if isinstance(x, (bool, np.bool_)) or arr.shape not in ((), (1,)) or not np.isfinite(arr).all():
        raise InputError(f"{name} must be a single finite number, got {x!r}")
    return float(arr.reshape(()))


def as_vector(x: Any, n: int, name: str) -> np.ndarray:
    """Validate a vector: shape (n,) and finite; InputError naming ``name`` otherwise."""
    arr = as_array(x, name)
    if arr.shape != (n,):
        raise InputError(f"{name} must have shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf: {arr}")
    return arr


def as_rotation(R: Any, name: str = "R", tol: float = _ROT_TOL) -> np.ndarray:
    """Validate a rotation matrix: shape (3, 3), finite, RᵀR = I and det R = +1 within ``tol``."""
    arr = as_array(R, name)
    if arr.shape != (3, 3):
        raise InputError(f"{name} must have shape (3, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf")
    err = np.max(np.abs(arr.T @ arr - np.eye(3)))
    if err > tol or np.linalg.det(arr) < 0:
        raise NotARotationError(
            f"{name} is not a rotation matrix (max |RᵀR − I| = {err:.2e}, det = {np.linalg.det(arr):.4f})"
        )
    return arr


def as_transform(T: Any, name: str = "T") -> np.ndarray:
    """Validate a 4×4 homogeneous transform (rotation block checked, last row [0 0 0 1])."""
    arr = as_array(T, name)
    if arr.shape != (4, 4):
        raise InputError(f"{name} must have shape (4, 4), got {arr.shape}")
    if not (np.all(np.isfinite(arr)) and np.max(np.abs(arr[:3, 3])) <= _MAX_TRANSLATION):
        raise InputError(f"{name} contains NaN or inf, or a translation beyond {_MAX_TRANSLATION:g} m")
    if np.max(np.abs(arr[3] - [0.0, 0.0, 0.0, 1.0])) > 1e-9:
        raise InputError(f"{name} last row must be [0, 0, 0, 1], got {arr[3]}")
    as_rotation(arr[:3, :3], f"{name}[:3, :3]")
    return arr


# ----------------------------------------------------------------------------- numpy twins
def hat(w: Any) -> np.ndarray:
    """The skew matrix [w]× with [w]× v = w × v."""
    w = as_vector(w, 3, "w")
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def vee(W: Any) -> np.ndarray:
    """Inverse of :func:`hat` (uses the antisymmetric part of a finite 3×3 W)."""
    W = as_array(W, "W")
    if W.shape != (3, 3):
        raise InputError(f"W must have shape (3, 3), got {W.shape}")
    if not np.all(np.isfinite(W)):
        raise InputError("W contains NaN or inf")
    h, k = (W, 0.5) if np.max(np.abs(W)) < 8e307 else (0.5 * W, 1.0)  # halved first only near overflow
    return k * np.array([h[2, 1] - h[1, 2], h[0, 2] - h[2, 0], h[1, 0] - h[0, 1]])


def exp_so3(w: Any) -> np.ndarray:
    """Rodrigues' formula: the rotation by angle ‖w‖ [rad] about w/‖w‖ (angles above ``_WRAP_ABOVE``
    reduced mod 2π first, so that ‖w‖² and [w]×² neither overflow nor lose the angle)."""
    return exp_so3_unchecked(_wrapped_rotation_vector(as_vector(w, 3, "w")))


def exp_so3_unchecked(w: np.ndarray) -> np.ndarray:
    """:func:`exp_so3` of a finite (3,) float vector of moderate size, unvalidated (inner loops)."""
    th2, K = float(w @ w), np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])  # hat(w)
    if th2 < _SMALL:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
    else:
        th = np.sqrt(th2)
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
    return np.eye(3) + a * K + b * (K @ K)


def _wrapped_rotation_vector(w: np.ndarray) -> np.ndarray:
    """``w`` up to ``_WRAP_ABOVE``; beyond, its axis with the angle mod 2π (InputError: ‖w‖ overflows)."""
    m = float(np.max(np.abs(w)))
    if m <= _WRAP_ABOVE / 2.0 and float(w @ w) <= _WRAP_ABOVE**2:  # w @ w cannot overflow here
        return w
    u = w / m  # scaled first: ‖w‖ itself may overflow
    r = float(np.linalg.norm(u))
    th = m * r
    if not np.isfinite(th):
        raise InputError(f"w: the rotation angle |w| overflows (max |w_i| = {m:.3g} rad)")
    return (u / r) * float(np.mod(th, 2.0 * np.pi))


def _log_so3_unchecked(R: np.ndarray) -> np.ndarray:
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()  # plain floats, the same operations:
    a = np.array([0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)])  # sin θ · n
    c = 0.5 * ((r00 + r11 + r22) - 1.0)  # cos θ (the trace summed in np.trace's order)
    s2 = float(a @ a)
    if c < _NEAR_PI_COS:
        # near π the antisymmetric part vanishes; (R + Rᵀ)/2 − c I = (1 − c) n nᵀ gives the axis
        B = 0.5 * (R + R.T) - c * np.eye(3)
        k = int(np.argmax(np.diag(B)))
        n = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
        n /= np.linalg.norm(n)
        if n @ a < 0:
            n = -n
        th = np.arctan2(np.sqrt(s2), c)
        return th * n
    if s2 < _SMALL:
        return a * (1.0 + s2 / 6.0 + 3.0 * s2 * s2 / 40.0)  # asin(s)/s series
    return a * (np.arctan2(s := np.sqrt(s2), c) / s)


def log_so3(R: Any) -> np.ndarray:
    """The SO(3) logarithm Log(R) ∈ R³ (axis·angle, angle in [0, π])."""
    return _log_so3_unchecked(as_rotation(R))


def left_jacobian_so3(w: Any) -> np.ndarray:
    """V(w) = I + (1−cos θ)/θ² [w]× + (θ − sin θ)/θ³ [w]×² (translation part of exp_se3)."""
    w = as_vector(w, 3, "w")
    with np.errstate(over="ignore"):
        th2 = float(w @ w)
    if not np.isfinite(th2):
        raise InputError(f"w: |w|² overflows (max |w_i| = {float(np.max(np.abs(w))):.3g} rad)")
    K = hat(w)
    if th2 < _SMALL:
        b = 0.5 - th2 / 24.0
        c = 1.0 / 6.0 - th2 / 120.0
    else:
        th = np.sqrt(th2)
        b = (1.0 - np.cos(th)) / th2
        c = (th - np.sin(th)) / (th2 * th)
    return np.eye(3) + b * K + c * (K @ K)


def exp_se3(xi: Any) -> np.ndarray:
    """SE(3) exponential of a twist ξ = [v; w] (4×4)."""
    xi = as_vector(xi, 6, "xi")
    T = np.eye(4)
    T[:3, :3] = exp_so3(xi[3:])
    T[:3, 3] = left_jacobian_so3(xi[3:]) @ xi[:3]
    return T


def log_se3(T: Any) -> np.ndarray:
    """SE(3) logarithm: the twist [v; w] with exp_se3([v; w]) = T."""
    T = as_transform(T)
    w = _log_so3_unchecked(T[:3, :3])
    v = np.linalg.solve(left_jacobian_so3(w), T[:3, 3])
    return np.concatenate([v, w])


def inverse(T: Any) -> np.ndarray:
    """Inverse of a homogeneous transform (validated by :func:`as_transform`)."""
    T = as_transform(T)
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def pose_error(T_from: Any, T_to: Any) -> np.ndarray:
    """The decoupled local pose error of Eq. (5)–(6): ``[p; Log(R)]`` with [R p] = T_from⁻¹ T_to, in the
    ``T_from`` end-effector frame; p in metres, Log(R) in radians."""
    return pose_error_unchecked(as_transform(T_from, "T_from"), as_transform(T_to, "T_to"))


def pose_error_unchecked(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """:func:`pose_error` without input validation, for inner loops on trusted transforms."""
    Ra = A[:3, :3]
    R = Ra.T @ B[:3, :3]  # Eq. (5)
    p = Ra.T @ (B[:3, 3] - A[:3, 3])
    return np.concatenate([p, _log_so3_unchecked(R)])  # Eq. (6)


def rotation_error_unchecked(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The rotation part of :func:`pose_error_unchecked` alone, Log(R_Aᵀ R_B) (3,) [rad], the same bits."""
    return _log_so3_unchecked(A[:3, :3].T @ B[:3, :3])


def error_norms(e: Any) -> tuple[float, float]:
    """(position error [mm], orientation error [deg]) of a pose error 6-vector."""
    e = as_vector(e, 6, "pose error")
    mm, deg = float(_norm(e[:3]) * 1e3), float(np.degrees(_norm(e[3:])))
    if not (np.isfinite(mm) and np.isfinite(deg)):
        raise InputError(f"pose error {e} is too large for its norms in mm and deg to be represented")
    return mm, deg


def _norm(v: np.ndarray) -> float:
    """‖v‖, scaled by max |v_i| only where the plain sum of squares overflows (same bits otherwise)."""
    with np.errstate(over="ignore"):
        n = float(np.linalg.norm(v))
    if np.isinf(n):
        m = float(np.max(np.abs(v)))
        n = m * float(np.linalg.norm(v / m))
    return n


def rot_x(a: float) -> np.ndarray:
    """Rotation by ``a`` [rad] about x."""
    a = as_scalar(a, "a")
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation by ``a`` [rad] about y."""
    a = as_scalar(a, "a")
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation by ``a`` [rad] about z."""
    a = as_scalar(a, "a")
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def transform(R: Any = None, p: Any = None) -> np.ndarray:
    """Homogeneous transform from a rotation (default I) and a translation [m] (default 0)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = as_rotation(R)
    if p is not None:
        T[:3, 3] = as_vector(p, 3, "p")
    return T


def pose_from_user(x: Any) -> np.ndarray:
    """User pose ``[x, y, z, rx, ry, rz]`` (mm, deg, rotation vector) → 4×4 transform [m]."""
    x = as_vector(x, 6, "user pose [x, y, z, rx, ry, rz]")
    return transform(exp_so3(np.radians(x[3:])), x[:3] * 1e-3)


def pose_to_user(T: Any) -> np.ndarray:
    """4×4 transform → user pose ``[x, y, z, rx, ry, rz]`` (mm, deg, rotation vector)."""
    T = as_transform(T)
    return np.concatenate([T[:3, 3] * 1e3, np.degrees(_log_so3_unchecked(T[:3, :3]))])


def wrap_angle(a: float) -> float:
    """Wrap a finite angle [rad] to (−π, π]."""
    a = as_scalar(a, "a")
    return np.pi - (np.pi - a) % (2.0 * np.pi)  # float % is numpy's floor-mod (fmod, then the divisor's sign)


def unwrap_to(angle: float, reference: float) -> float:
    """The branch of ``angle`` (mod 2π) nearest ``reference`` [rad]: continuity across a branch cut."""
    return (ref := as_scalar(reference, "reference")) + wrap_angle(as_scalar(angle, "angle") - ref)


# ----------------------------------------------------------------------------- unit quaternions
# Quaternions are [w, x, y, z] (scalar first, Hamilton product). The two term builders use only
# +, − and ×, so the same formula builds numpy values and CasADi expressions.
def _quat_product_terms(a: Any, b: Any) -> tuple[Any, Any, Any, Any]:
    """Terms of a ⊗ b; each sum is ordered with b's scalar term last, so a pure quaternion b
    (b[0] = 0) gives the kinematics q̇ = ½ q ⊗ (0, ω) term by term."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[2] * b[3] - a[3] * b[2] + a[1] * b[0],
            a[0] * b[2] + a[3] * b[1] - a[1] * b[3] + a[2] * b[0],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def _quat_rotation_terms(q: Any) -> tuple[tuple[Any, Any, Any], ...]:
    """Rows of the rotation matrix of a unit quaternion [w, x, y, z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def quat_multiply(a: Any, b: Any) -> np.ndarray:
    """Hamilton product a ⊗ b of quaternions [w, x, y, z]; R(a ⊗ b) = R(a) R(b)."""
    return np.array(_quat_product_terms(as_vector(a, 4, "a"), as_vector(b, 4, "b")))


def quat_to_rot(q: Any) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion [w, x, y, z]. The norm is not checked, and NaN
    propagates (a simulator's diverged state still reads back)."""
    arr = as_array(q, "q")
    if arr.shape != (4,):
        raise InputError(f"q must have shape (4,) ordered [w, x, y, z], got {arr.shape}")
    return np.array(_quat_rotation_terms(arr))


def rot_to_quat(R: Any) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of a rotation matrix (Shepperd's method: the largest of w, x, y, z
    is taken from the diagonal, the others from sums and differences, so no branch divides by ~0)."""
    R = as_rotation(R)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    return q / np.linalg.norm(q)


# ----------------------------------------------------------------------------- CasADi twins
def ca_hat(w: Any) -> Any:
    """Symbolic :func:`hat`."""
    z = ca.SX(0) if isinstance(w, ca.SX) else 0
    return ca.vertcat(
        ca.horzcat(z, -w[2], w[1]), ca.horzcat(w[2], z, -w[0]), ca.horzcat(-w[1], w[0], z)
    )


def ca_vee(W: Any) -> Any:
    """Symbolic :func:`vee`."""
    return 0.5 * ca.vertcat(W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1])


def ca_exp_so3(w: Any) -> Any:
    """Symbolic Rodrigues' formula, smooth at w = 0 (series branch with a safe argument)."""
    th2 = ca.dot(w, w)
    small = th2 < _SMALL
    th2s = ca.if_else(small, 1.0, th2)
    ths = ca.sqrt(th2s)
    a = ca.if_else(small, 1.0 - th2 / 6.0 + th2**2 / 120.0, ca.sin(ths) / ths)
    b = ca.if_else(small, 0.5 - th2 / 24.0 + th2**2 / 720.0, (1.0 - ca.cos(ths)) / th2s)
    K = ca_hat(w)
    return ca.DM.eye(3) + a * K + b * ca.mtimes(K, K)


def ca_log_so3(R: Any) -> Any:
    """Symbolic SO(3) logarithm, exact and finite with finite derivatives at the identity and near π.

    The identity branch uses the series of asin(s)/s in s² (no square root of zero); the general
    branch atan2(s, c)/s; near π the axis comes from the symmetric part, column of the largest
    diagonal entry, with its sign aligned to the antisymmetric part.
    """
    a = ca_vee(R)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s2 = ca.dot(a, a)
    small = s2 < _SMALL
    s2s = ca.if_else(small, 1.0, s2)
    ss = ca.sqrt(s2s)
    th = ca.atan2(ss, c)
    gain = ca.if_else(small, 1.0 + s2 / 6.0 + 3.0 * s2**2 / 40.0, th / ss)
    general = gain * a
    # near-π branch
    B = 0.5 * (R + R.T) - c * ca.DM.eye(3)
    d0, d1, d2 = B[0, 0], B[1, 1], B[2, 2]
    col = ca.if_else(ca.logic_and(d0 >= d1, d0 >= d2), B[:, 0], ca.if_else(d1 >= d2, B[:, 1], B[:, 2]))
    nn = ca.sqrt(ca.fmax(ca.dot(col, col), 1e-300))
    n = col / nn
    sgn = ca.if_else(ca.dot(n, a) < 0, -1.0, 1.0)
    th_pi = ca.atan2(ca.sqrt(s2), c)
    near_pi = sgn * th_pi * n
    return ca.if_else(c < _NEAR_PI_COS, near_pi, general)


def ca_inverse(T: Any) -> Any:
    R = T[:3, :3]
    p = T[:3, 3]
    top = ca.horzcat(R.T, -ca.mtimes(R.T, p))
    return ca.vertcat(top, ca.horzcat(0, 0, 0, 1))


def ca_pose_error(T_from: Any, T_to: Any) -> Any:
    """Symbolic Eq. (5)–(6): ``[p; Log(R)]`` with [R p] = T_from⁻¹ T_to."""
    Ra = T_from[:3, :3]
    R = ca.mtimes(Ra.T, T_to[:3, :3])
    p = ca.mtimes(Ra.T, T_to[:3, 3] - T_from[:3, 3])
    return ca.vertcat(p, ca_log_so3(R))


def ca_rot_x(a: Any) -> Any:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def ca_rot_y(a: Any) -> Any:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def ca_rot_z(a: Any) -> Any:
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def ca_transform(R: Any = None, p: Any = None) -> Any:
    R = ca.SX.eye(3) if R is None else R
    p = ca.SX.zeros(3, 1) if p is None else p
    return ca.vertcat(ca.horzcat(R, p), ca.horzcat(0, 0, 0, 1))


def ca_trans_z(d: Any) -> Any:
    return ca_transform(None, ca.vertcat(0, 0, d))


def ca_quat_multiply(a: Any, b: Any) -> Any:
    """Symbolic :func:`quat_multiply` (a column of 4)."""
    return ca.vertcat(*_quat_product_terms(a, b))


def ca_quat_to_rot(q: Any) -> Any:
    """Symbolic :func:`quat_to_rot`."""
    return ca.vertcat(*(ca.horzcat(*row) for row in _quat_rotation_terms(q)))
