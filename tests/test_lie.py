"""qpsoft.lie: SO(3)/SE(3) maps, the pose error of Eq. (5)–(6), user poses, and their CasADi twins."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpsoft import lie
from qpsoft.errors import InputError, NotARotationError

# CasADi's first evaluation of a function can take longer than hypothesis' default deadline
no_deadline = settings(deadline=None)

# ----------------------------------------------------------------------------- strategies
finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_axes(draw: st.DrawFn) -> np.ndarray:
    v = np.array([draw(finite), draw(finite), draw(finite)])
    n = np.linalg.norm(v)
    if n < 1e-3:
        v, n = np.array([0.0, 0.0, 1.0]), 1.0
    return v / n


def rotvecs(lo: float = 0.0, hi: float = np.pi) -> st.SearchStrategy[np.ndarray]:
    """Rotation vectors with angle in [lo, hi) [rad]."""
    angle = st.floats(lo, hi, exclude_max=True, allow_nan=False)
    return st.builds(lambda n, a: n * a, unit_axes(), angle)


vec3 = st.builds(lambda a, b, c: np.array([a, b, c]), finite, finite, finite)


def rotations() -> st.SearchStrategy[np.ndarray]:
    return rotvecs().map(lie.exp_so3)


def transforms() -> st.SearchStrategy[np.ndarray]:
    return st.builds(lambda w, p: lie.transform(lie.exp_so3(w), p), rotvecs(), vec3)


def is_rotation(R: np.ndarray, tol: float = 1e-12) -> bool:
    return bool(np.allclose(R.T @ R, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol)


# ----------------------------------------------------------------------------- CasADi helpers
_w = ca.SX.sym("w", 3)
_R = ca.SX.sym("R", 3, 3)
_A = ca.SX.sym("A", 4, 4)
_B = ca.SX.sym("B", 4, 4)
CA_HAT = ca.Function("hat", [_w], [lie.ca_hat(_w)])
CA_EXP = ca.Function("exp", [_w], [lie.ca_exp_so3(_w)])
CA_LOG = ca.Function("log", [_R], [lie.ca_log_so3(_R)])
CA_POSE_ERROR = ca.Function("pe", [_A, _B], [lie.ca_pose_error(_A, _B)])
CA_LOG_EXP_JAC = ca.Function("dlogexp", [_w], [ca.jacobian(lie.ca_log_so3(lie.ca_exp_so3(_w)), _w)])
CA_LOG_JAC_R = ca.Function("dlog", [_R], [ca.jacobian(lie.ca_log_so3(_R), ca.vec(_R))])


def np_of(x: ca.DM) -> np.ndarray:
    return np.asarray(x, dtype=float)


# ----------------------------------------------------------------------------- hat / vee
@no_deadline
@given(vec3, vec3)
def test_hat_is_cross_product_and_vee_inverts_it(w: np.ndarray, v: np.ndarray) -> None:
    W = lie.hat(w)
    np.testing.assert_allclose(W @ v, np.cross(w, v), atol=1e-15)
    np.testing.assert_allclose(W, -W.T)
    np.testing.assert_array_equal(lie.vee(W), w)


# ----------------------------------------------------------------------------- exp / Log SO(3)
@no_deadline
@given(rotvecs())
def test_log_of_exp_round_trip(w: np.ndarray) -> None:
    R = lie.exp_so3(w)
    assert is_rotation(R)
    np.testing.assert_allclose(lie.log_so3(R), w, atol=1e-9)


@no_deadline
@given(rotations())
def test_exp_of_log_round_trip(R: np.ndarray) -> None:
    w = lie.log_so3(R)
    assert np.linalg.norm(w) <= np.pi + 1e-12
    np.testing.assert_allclose(lie.exp_so3(w), R, atol=1e-12)


@no_deadline
@given(rotvecs(np.pi - 1e-9, np.pi))
def test_log_near_pi(w: np.ndarray) -> None:
    # an angle just below π still has a unique Log: it must come back with its sign
    np.testing.assert_allclose(lie.log_so3(lie.exp_so3(w)), w, atol=1e-7)


@no_deadline
@given(unit_axes())
def test_log_exactly_pi(n: np.ndarray) -> None:
    R = lie.exp_so3(np.pi * n)
    w = lie.log_so3(R)
    assert np.all(np.isfinite(w))
    assert np.linalg.norm(w) == pytest.approx(np.pi, abs=1e-7)
    assert abs(abs(w @ n) - np.pi) < 1e-6  # ±π n: both are valid logarithms at π
    np.testing.assert_allclose(lie.exp_so3(w), R, atol=1e-12)


@no_deadline
@given(rotvecs(0.0, 1e-6))
def test_log_at_and_near_identity(w: np.ndarray) -> None:
    np.testing.assert_allclose(lie.log_so3(lie.exp_so3(w)), w, atol=1e-15)


def test_identity_maps() -> None:
    np.testing.assert_array_equal(lie.exp_so3(np.zeros(3)), np.eye(3))
    np.testing.assert_array_equal(lie.log_so3(np.eye(3)), np.zeros(3))
    np.testing.assert_array_equal(lie.exp_se3(np.zeros(6)), np.eye(4))
    np.testing.assert_array_equal(lie.log_se3(np.eye(4)), np.zeros(6))


def test_as_vector_checks_shape_and_finiteness() -> None:
    np.testing.assert_array_equal(lie.as_vector([1, 2, 3], 3, "w"), [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match=r"w must have shape \(3,\)"):
        lie.as_vector(np.zeros(4), 3, "w")
    with pytest.raises(InputError, match="w contains NaN or inf"):
        lie.as_vector([0.0, np.inf, 0.0], 3, "w")


@pytest.mark.parametrize("axis,fn", [(0, lie.rot_x), (1, lie.rot_y), (2, lie.rot_z)])
def test_elementary_rotations_are_exp_of_axes(axis: int, fn) -> None:
    e = np.zeros(3)
    e[axis] = 0.7
    np.testing.assert_allclose(fn(0.7), lie.exp_so3(e), atol=1e-15)


# ----------------------------------------------------------------------------- SE(3)
@no_deadline
@given(rotvecs(0.0, 3.0), vec3)
def test_se3_log_of_exp_round_trip(w: np.ndarray, v: np.ndarray) -> None:
    xi = np.concatenate([v, w])
    np.testing.assert_allclose(lie.log_se3(lie.exp_se3(xi)), xi, atol=1e-9)


@no_deadline
@given(transforms())
def test_se3_exp_of_log_and_inverse(T: np.ndarray) -> None:
    np.testing.assert_allclose(lie.exp_se3(lie.log_se3(T)), T, atol=1e-9)
    np.testing.assert_allclose(lie.inverse(T) @ T, np.eye(4), atol=1e-12)


# ----------------------------------------------------------------------------- pose error (Eq. 5–6)
@no_deadline
@given(transforms())
def test_pose_error_of_a_pose_with_itself_is_zero(T: np.ndarray) -> None:
    np.testing.assert_allclose(lie.pose_error(T, T), np.zeros(6), atol=1e-12)


@no_deadline
@given(transforms(), rotvecs(0.0, 3.0), vec3)
def test_pose_error_reads_the_relative_motion_in_the_from_frame(T: np.ndarray, w: np.ndarray,
                                                               p: np.ndarray) -> None:
    # T_to = T_from · [exp(w) p]  ⇒  e = [p; w]  (Eq. 5: T_from⁻¹ T_to in the T_from frame)
    T_to = T @ lie.transform(lie.exp_so3(w), p)
    np.testing.assert_allclose(lie.pose_error(T, T_to), np.concatenate([p, w]), atol=1e-9)


@no_deadline
@given(rotations(), rotations())
def test_pose_error_swapped_for_pure_rotations(Ra: np.ndarray, Rb: np.ndarray) -> None:
    A, B = lie.transform(Ra), lie.transform(Rb)
    np.testing.assert_allclose(lie.pose_error(B, A), -lie.pose_error(A, B), atol=1e-8)


@no_deadline
@given(transforms(), transforms())
def test_pose_error_swapped_is_adjoint_consistent(A: np.ndarray, B: np.ndarray) -> None:
    # with [R p] = A⁻¹B: B⁻¹A = [Rᵀ, −Rᵀp] and Rᵀ Log(R) = Log(R), so e(B, A) = −diag(Rᵀ, Rᵀ) e(A, B)
    e_ab = lie.pose_error(A, B)
    R = (lie.inverse(A) @ B)[:3, :3]
    if np.linalg.norm(e_ab[3:]) > np.pi - 1e-6:
        return  # at π the sign of Log is a free choice
    expected = -np.concatenate([R.T @ e_ab[:3], R.T @ e_ab[3:]])
    np.testing.assert_allclose(lie.pose_error(B, A), expected, atol=1e-8)


def test_error_norms_units() -> None:
    e = np.array([0.003, 0.004, 0.0, 0.0, 0.0, np.radians(2.0)])
    pos_mm, ang_deg = lie.error_norms(e)
    assert pos_mm == pytest.approx(5.0)
    assert ang_deg == pytest.approx(2.0)


# ----------------------------------------------------------------------------- user poses
@no_deadline
@given(st.builds(lambda p, w: np.concatenate([1e3 * p, np.degrees(w)]), vec3, rotvecs(0.0, 3.1)))
def test_user_pose_round_trip(x: np.ndarray) -> None:
    T = lie.pose_from_user(x)
    assert is_rotation(T[:3, :3])
    np.testing.assert_allclose(lie.pose_to_user(T), x, atol=1e-8)


def test_paper_initial_pose() -> None:
    T = lie.pose_from_user([0, 450, 300, -90, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [0.0, 0.45, 0.3])
    np.testing.assert_allclose(T[:3, :3], lie.rot_x(-np.pi / 2), atol=1e-15)


# ----------------------------------------------------------------------------- CasADi twins
@no_deadline
@given(vec3)
def test_ca_hat_equals_numpy(w: np.ndarray) -> None:
    np.testing.assert_array_equal(np_of(CA_HAT(w)), lie.hat(w))
    np.testing.assert_allclose(np_of(lie.ca_vee(ca.DM(lie.hat(w)))).ravel(), w)


@no_deadline
@given(st.one_of(rotvecs(), rotvecs(0.0, 1e-5), rotvecs(np.pi - 1e-6, np.pi)))
def test_ca_exp_and_log_equal_numpy(w: np.ndarray) -> None:
    R = lie.exp_so3(w)
    np.testing.assert_allclose(np_of(CA_EXP(w)), R, atol=1e-15)
    np.testing.assert_allclose(np_of(CA_LOG(R)).ravel(), lie.log_so3(R), atol=1e-12)


@no_deadline
@given(unit_axes())
def test_ca_log_at_exactly_pi_is_a_logarithm(n: np.ndarray) -> None:
    R = lie.exp_so3(np.pi * n)
    w = np_of(CA_LOG(R)).ravel()
    np.testing.assert_allclose(lie.exp_so3(w), R, atol=1e-12)


@no_deadline
@given(transforms(), transforms())
def test_ca_pose_error_equals_numpy(A: np.ndarray, B: np.ndarray) -> None:
    np.testing.assert_allclose(np_of(CA_POSE_ERROR(A, B)).ravel(), lie.pose_error(A, B), atol=1e-10)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-4, 1.0, np.pi - 1e-3, np.pi - 1e-6])
def test_ca_log_derivative_is_finite_at_identity_and_near_pi(angle: float) -> None:
    w = angle * np.array([0.48, -0.6, 0.64])
    # Log∘exp is the identity map for angles below π, so its Jacobian is I
    J = np_of(CA_LOG_EXP_JAC(w))
    assert np.all(np.isfinite(J))
    np.testing.assert_allclose(J, np.eye(3), atol=1e-5)
    assert np.all(np.isfinite(np_of(CA_LOG_JAC_R(lie.exp_so3(w)))))


def test_ca_log_derivative_at_identity_is_vee() -> None:
    # d Log(R)/dR at R = I is the linear map R ↦ vee(R) (half the antisymmetric part)
    J = np_of(CA_LOG_JAC_R(np.eye(3)))
    dR = np.arange(9.0).reshape(3, 3)
    np.testing.assert_allclose(J @ dR.ravel(order="F"), lie.vee(dR), atol=1e-15)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("w", [np.zeros(2), np.zeros((3, 1)), [np.nan, 0, 0], [np.inf, 0, 0]])
def test_vectors_with_wrong_shape_or_non_finite_raise(w) -> None:
    with pytest.raises(InputError):
        lie.exp_so3(w)
    with pytest.raises(InputError):
        lie.hat(w)


def test_rotation_validation() -> None:
    with pytest.raises(InputError, match="shape"):
        lie.log_so3(np.eye(4))
    bad = np.eye(3)
    bad[0, 0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        lie.log_so3(bad)
    with pytest.raises(NotARotationError, match="not a rotation"):
        lie.log_so3(np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(NotARotationError, match="det"):
        lie.log_so3(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(NotARotationError):
        lie.as_rotation(np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]]))
    assert issubclass(NotARotationError, InputError)


def test_transform_validation() -> None:
    with pytest.raises(InputError, match="shape"):
        lie.pose_error(np.eye(3), np.eye(4))
    T = np.eye(4)
    T[3, 0] = 1.0
    with pytest.raises(InputError, match="last row"):
        lie.pose_error(np.eye(4), T)
    T = np.eye(4)
    T[0, 3] = np.inf
    with pytest.raises(InputError, match="NaN or inf"):
        lie.pose_error(T, np.eye(4))
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, 1.0])
    with pytest.raises(NotARotationError):
        lie.pose_error(np.eye(4), T)


@pytest.mark.parametrize("x", [np.zeros(5), np.zeros(7), [0, 0, 0, np.nan, 0, 0]])
def test_user_pose_bad_input(x) -> None:
    with pytest.raises(InputError):
        lie.pose_from_user(x)


@settings(max_examples=20, deadline=None)
@given(rotations())
def test_user_pose_rejects_non_rotation_transforms(R: np.ndarray) -> None:
    T = np.eye(4)
    T[:3, :3] = R * 1.01
    with pytest.raises(NotARotationError):
        lie.pose_to_user(T)
    with pytest.raises(NotARotationError, match="R is not"):
        lie.transform(R * 1.01)


# ----------------------------------------------------------------------------- unit quaternions
@st.composite
def unit_quaternions(draw: st.DrawFn) -> np.ndarray:
    q = np.array([draw(finite) for _ in range(4)])
    n = np.linalg.norm(q)
    if n < 1e-3:
        q, n = np.array([1.0, 0.0, 0.0, 0.0]), 1.0
    return q / n


_qa, _qb = ca.SX.sym("qa", 4), ca.SX.sym("qb", 4)
CA_QUAT_MUL = ca.Function("qmul", [_qa, _qb], [lie.ca_quat_multiply(_qa, _qb)])
CA_QUAT_ROT = ca.Function("qrot", [_qa], [lie.ca_quat_to_rot(_qa)])


@given(unit_quaternions())
def test_quaternion_rotation_is_a_rotation(q: np.ndarray) -> None:
    assert is_rotation(lie.quat_to_rot(q), tol=1e-12)


@given(rotations())
def test_rotation_to_quaternion_has_unit_norm_and_round_trips(R: np.ndarray) -> None:
    q = lie.rot_to_quat(R)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(lie.quat_to_rot(q), R, atol=1e-12)


@given(unit_quaternions())
def test_quaternion_to_rotation_to_quaternion_up_to_sign(q: np.ndarray) -> None:
    back = lie.rot_to_quat(lie.quat_to_rot(q))
    sign = 1.0 if back @ q >= 0 else -1.0  # q and −q are the same rotation
    np.testing.assert_allclose(sign * back, q, atol=1e-12)


@given(unit_quaternions(), unit_quaternions())
def test_quaternion_product_is_the_matrix_product(a: np.ndarray, b: np.ndarray) -> None:
    ab = lie.quat_multiply(a, b)
    assert np.linalg.norm(ab) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(lie.quat_to_rot(ab), lie.quat_to_rot(a) @ lie.quat_to_rot(b), atol=1e-12)


@given(rotvecs())
def test_quaternion_of_an_axis_angle_is_exp(w: np.ndarray) -> None:
    th = np.linalg.norm(w)
    q = np.r_[np.cos(th / 2), np.sin(th / 2) * (w / th if th > 0 else np.zeros(3))]
    np.testing.assert_allclose(lie.quat_to_rot(q), lie.exp_so3(w), atol=1e-12)


@no_deadline
@given(unit_quaternions(), unit_quaternions())
def test_ca_quaternion_twins_equal_numpy(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_array_equal(np_of(CA_QUAT_MUL(a, b)).ravel(), lie.quat_multiply(a, b))
    np.testing.assert_array_equal(np_of(CA_QUAT_ROT(a)), lie.quat_to_rot(a))


def test_quaternion_validation() -> None:
    with pytest.raises(InputError, match="shape"):
        lie.quat_to_rot(np.zeros(3))
    with pytest.raises(InputError):
        lie.quat_multiply([1.0, 0.0, 0.0, np.nan], [1.0, 0.0, 0.0, 0.0])
    with pytest.raises(NotARotationError):
        lie.rot_to_quat(np.diag([1.0, -1.0, 1.0]))
    assert np.all(np.isnan(lie.quat_to_rot(np.full(4, np.nan))))  # a diverged state still reads back


# ----------------------------------------------------------------------------- bad input, typed
@pytest.mark.parametrize("w", [[1e200, 0.0, 0.0], [1e300, -1e300, 1e300], [1e7, 2e7, -3e7]])
def test_exp_so3_wraps_very_large_rotation_vectors(w):
    w = np.array(w)
    R = lie.exp_so3(w)
    assert np.all(np.isfinite(R))
    lie.as_rotation(R, tol=1e-9)
    axis = w / np.max(np.abs(w))
    axis /= np.linalg.norm(axis)
    np.testing.assert_allclose(R @ axis, axis, atol=1e-12)  # the axis stays put


def test_exp_so3_wrap_matches_the_reduced_angle_and_leaves_ordinary_angles_alone():
    th = 2.0 * np.pi * 1e6 + 0.75  # a whole number of turns plus 0.75 rad
    R = lie.exp_so3([0.0, 0.0, th])
    np.testing.assert_allclose(R, lie.rot_z(np.mod(th, 2.0 * np.pi)), atol=1e-9)
    w = np.array([0.3, -2.0, 5.0])  # below the wrap threshold: Rodrigues on w itself, bit for bit
    th2 = float(w @ w)
    K = lie.hat(w)
    expected = np.eye(3) + np.sin(np.sqrt(th2)) / np.sqrt(th2) * K + (1.0 - np.cos(np.sqrt(th2))) / th2 * (K @ K)
    assert np.array_equal(lie.exp_so3(w), expected)


def test_an_unrepresentable_angle_is_an_input_error():
    with pytest.raises(InputError, match="overflows"):
        lie.exp_so3([1.7e308, 1.7e308, 1.7e308])
    with pytest.raises(InputError, match="overflows"):
        lie.left_jacobian_so3([1e300, 0.0, 0.0])


RAGGED = [[1.0, 2.0], [3.0]]


@pytest.mark.parametrize("fn, bad, name", [
    (lie.hat, "abc", "w"), (lie.hat, RAGGED, "w"), (lie.vee, RAGGED, "W"), (lie.vee, np.full((3, 3), np.nan), "W"),
    (lie.vee, np.eye(4), "W"), (lie.exp_so3, [None, 1, 2], "w"), (lie.log_so3, RAGGED, "R"),
    (lie.inverse, RAGGED, "T"), (lie.inverse, np.ones((4, 4)), "T"), (lie.inverse, np.eye(3), "T"),
    (lie.transform, np.ones((3, 3)), "R"), (lie.transform, "R", "R"), (lie.wrap_angle, "x", "a"),
    (lie.wrap_angle, np.nan, "a"), (lie.wrap_angle, [1.0, 2.0], "a"), (lie.wrap_angle, True, "a"),
    (lie.rot_x, np.inf, "a"), (lie.rot_y, "1", "a"), (lie.rot_z, [1.0, 2.0], "a"),
    (lie.quat_to_rot, RAGGED, "q"), (lambda a: lie.quat_multiply(a, [1.0, 0.0, 0.0, 0.0]), RAGGED, "a"), (lie.rot_to_quat, "R", "R"),
    (lie.pose_from_user, {"x": 1}, "user pose"), (lie.pose_to_user, RAGGED, "T"), (lie.error_norms, "e", "pose error"),
])
def test_bad_input_is_a_typed_error_naming_the_argument(fn, bad, name):
    with pytest.raises(InputError) as exc:
        fn(bad)
    assert str(exc.value).startswith(name)


def test_inverse_rejects_a_non_rotation_block_and_inverts_a_transform():
    T = lie.transform(lie.exp_so3([0.1, -0.2, 0.3]), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(lie.inverse(T) @ T, np.eye(4), atol=1e-15)
    S = T.copy()
    S[:3, :3] *= 2.0
    with pytest.raises(NotARotationError, match=r"T\[:3, :3\]"):
        lie.inverse(S)


def test_unwrap_to_names_its_arguments():
    with pytest.raises(InputError, match="angle"):
        lie.unwrap_to(np.nan, 0.0)
    with pytest.raises(InputError, match="reference"):
        lie.unwrap_to(0.0, "zero")
    assert lie.unwrap_to(0.1, 2.0 * np.pi) == pytest.approx(2.0 * np.pi + 0.1)
