"""Delta kinematics: round trips, Jacobians against finite differences, singularities, workspace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.errors import InputError, SingularConfigurationError, UnreachableError
from qpsoft.robots import delta as delta_module
from qpsoft.robots import delta_floating, delta_geometry, delta_workspace
from qpsoft.robots.delta import ChainUnreachableError, Delta, DeltaMount


@pytest.fixture(scope="module")
def delta() -> Delta:
    return Delta.from_yaml()


@pytest.fixture(scope="module")
def points(delta: Delta) -> np.ndarray:
    return delta.sample_workspace(200, np.random.default_rng(0))


def test_parameters_from_model_file(delta: Delta) -> None:
    assert (delta.r_B, delta.r_T, delta.l_P, delta.l_D) == (0.075, 0.028, 0.156, 0.243)
    assert delta.q_min == pytest.approx(-math.pi / 3) and delta.q_max == pytest.approx(2 * math.pi / 3)


def test_elbow_convention(delta: Delta) -> None:
    q = np.array([0.1, 0.7, -0.3])
    c = delta.elbows(q)
    for i, g in enumerate((0.0, 2 * math.pi / 3, 4 * math.pi / 3)):
        local = [delta.r_B - delta.r_T + delta.l_P * math.cos(q[i]), 0.0, delta.l_P * math.sin(q[i])]
        Rz = np.array([[math.cos(g), -math.sin(g), 0], [math.sin(g), math.cos(g), 0], [0, 0, 1]])
        np.testing.assert_allclose(c[i], Rz @ local, atol=1e-15)


def test_fk_closes_every_loop_and_takes_far_root(delta: Delta, points: np.ndarray) -> None:
    rng = np.random.default_rng(1)
    n_closed = 0
    for _ in range(50):
        q = rng.uniform(delta.q_min, delta.q_max, 3)
        try:
            p = delta.fk(q)
        except UnreachableError:
            continue
        n_closed += 1
        assert np.max(np.abs(delta.loop_closure(p, q))) < 1e-12
        # the other root is the mirror of p through the elbows' plane: it must be nearer the base
        c = delta.elbows(q)
        n = np.cross(c[1] - c[0], c[2] - c[0])
        n /= np.linalg.norm(n)
        mirror = p - 2 * ((p - c[0]) @ n) * n
        assert p[2] >= mirror[2]
    assert n_closed >= 40  # most servo triples close the loops: the checks above ran
    assert np.all(points[:, 2] > 0)  # the workspace hangs away from the base


def test_ik_fk_round_trips(delta: Delta, points: np.ndarray) -> None:
    for p in points:
        q = delta.ik(p)
        np.testing.assert_allclose(delta.fk(q), p, atol=1e-10)
        np.testing.assert_allclose(delta.ik(delta.fk(q)), q, atol=1e-10)


def test_jacobian_matches_finite_differences(delta: Delta, points: np.ndarray) -> None:
    h = 1e-6
    for p in points[:50]:
        q = delta.ik(p)
        J = delta.jacobian(q)
        Jn = np.column_stack([(delta.fk(q + h * e) - delta.fk(q - h * e)) / (2 * h) for e in np.eye(3)])
        assert np.max(np.abs(J - Jn)) < 1e-7
        A, B = delta.constraint_matrices(q)
        np.testing.assert_allclose(J, -np.linalg.solve(A, B), atol=1e-12)  # Eq. (2)


def test_jacobian_dot_and_acceleration(delta: Delta, points: np.ndarray) -> None:
    rng = np.random.default_rng(2)
    h = 1e-6
    for p in points[:20]:
        q, qd, qdd = delta.ik(p), rng.normal(size=3), rng.normal(size=3)
        Jd = delta.jacobian_dot(q, qd)
        Jdn = (delta.jacobian(q + h * qd) - delta.jacobian(q - h * qd)) / (2 * h)
        assert np.max(np.abs(Jd - Jdn)) < 1e-7
        # p̈ along q(t) = q + qd t + qdd t²/2
        hh = 1e-4
        pt = [delta.fk(q + qd * t + 0.5 * qdd * t * t) for t in (-hh, 0.0, hh)]
        acc_n = (pt[2] - 2 * pt[1] + pt[0]) / hh**2
        np.testing.assert_allclose(delta.ee_acceleration(q, qd, qdd), acc_n, atol=1e-5)


def test_outside_points_raise_typed_error_naming_chain(delta: Delta) -> None:
    with pytest.raises(ChainUnreachableError) as info:
        delta.ik([0.0, 0.0, 0.6])  # farther than l_P + l_D
    assert isinstance(info.value, UnreachableError) and info.value.chain in (1, 2, 3)
    assert "chain" in str(info.value)
    with pytest.raises(ChainUnreachableError) as info:
        delta.ik([0.30, 0.0, 0.15])  # reachable for chain 1 only far outside its range / reach
    assert info.value.chain in (1, 2, 3)
    # joint range: a point that needs q_1 beyond q_max
    q = np.array([2.15, 0.5, 0.5])
    p = delta.fk(q)
    with pytest.raises(ChainUnreachableError, match="servo range") as info:
        delta.ik(p)
    assert info.value.chain == 1
    assert not delta.in_workspace(p)


def test_bad_input_is_rejected(delta: Delta) -> None:
    with pytest.raises(InputError):
        delta.fk([0.1, np.nan, 0.2])
    with pytest.raises(InputError):
        delta.ik([0.1, 0.2])
    with pytest.raises(InputError):
        Delta(r_B=0.075, r_T=0.1, l_P=0.156, l_D=0.243)
    with pytest.raises(InputError):
        Delta(r_B=0.075, r_T=0.028, l_P=-0.1, l_D=0.243)


def test_serial_singularity_is_flagged(delta: Delta) -> None:
    # chain 1 stretched: distal link continues the proximal link in the chain plane (d · t = 0)
    q1 = 1.9
    c1 = delta.elbows([q1, 0, 0])[0]
    u = np.array([math.cos(q1), 0.0, math.sin(q1)])
    p = c1 + delta.l_D * u
    q2, q3 = delta._ik_chain(1, tuple(p)), delta._ik_chain(2, tuple(p))
    q = np.array([q1, q2, q3])
    np.testing.assert_allclose(delta.fk(q), p, atol=1e-9)
    rep = delta.singularity(q)
    assert rep.serial_singular and rep.singular and rep.within_buffer
    assert abs(rep.serial_margin[0]) < 1e-6 and rep.cond_B > 1e6
    assert np.max(np.abs(delta.jacobian(q)[:, 0])) < 1e-6  # actuator 1 no longer moves the EE
    # a regular point is not flagged and its conditioning is reported
    ok = delta.singularity(delta.ik([0.0, 0.0, 0.22]))
    assert not ok.singular and not ok.within_buffer
    assert 1.0 <= ok.cond_A < 10 and ok.cond_B == pytest.approx(1.0)


def test_parallel_singularity_raises(delta: Delta) -> None:
    flat = Delta(r_B=0.1, r_T=0.0, l_P=0.1, l_D=0.2)  # elbows at z = 0 on a 0.2 m circle: p in their plane
    with pytest.raises(SingularConfigurationError):
        flat.jacobian([0.0, 0.0, 0.0])
    assert flat.singularity([0.0, 0.0, 0.0]).parallel_singular


def test_strict_ik_enforces_buffer(delta: Delta) -> None:
    q1 = 1.9
    c1 = delta.elbows([q1, 0, 0])[0]
    p = c1 + delta.l_D * np.array([math.cos(q1 - 0.05), 0.0, math.sin(q1 - 0.05) + 0.0])
    p = c1 + delta.l_D * (p - c1) / np.linalg.norm(p - c1)
    delta.ik(p)  # reachable ...
    with pytest.raises(ChainUnreachableError, match="buffer"):
        delta.ik(p, strict=True)  # ... but inside the buffer angle


def test_sampled_points_respect_all_limits(delta: Delta, points: np.ndarray) -> None:
    for p in points[:50]:
        m = delta.margins(delta.ik(p))
        assert m.minimum() >= 0.0 and not m.violated()


def test_design_cube_fits(delta: Delta) -> None:
    rng = delta.cube_centre_range(0.2)
    print(f"\n0.2 m cube fits for centre z in [{rng[0]:.3f}, {rng[1]:.3f}] m on the delta axis")
    assert rng is not None
    zc = 0.5 * (rng[0] + rng[1])
    assert delta.cube_fits([0.0, 0.0, zc], 0.2, n=7)
    assert not delta.cube_fits([0.0, 0.0, zc], 0.3)


def test_floating_base_kinematics(delta: Delta) -> None:
    mount = DeltaMount.from_yaml()
    np.testing.assert_allclose(mount.R_D, np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    rng = np.random.default_rng(3)
    from qpsoft.lie import exp_so3

    for _ in range(10):
        R_B, p_B = exp_so3(rng.normal(size=3)), rng.normal(size=3)
        q = delta.ik(delta.sample_workspace(1, rng)[0])
        pE = mount.ee_position(delta, p_B, R_B, q)
        assert (R_B.T @ (pE - p_B))[2] < mount.p_D[2]  # the EE hangs below the base
        np.testing.assert_allclose(mount.joint_targets(delta, p_B, R_B, pE), q, atol=1e-10)  # Eq. (6)
        # Eq. (4) against finite differences of Eq. (3)
        JE = mount.ee_jacobian(delta, R_B, q)
        dx, h = rng.normal(size=9), 1e-6
        plus = mount.ee_position(delta, p_B + h * dx[:3], R_B @ exp_so3(h * dx[3:6]), q + h * dx[6:])
        minus = mount.ee_position(delta, p_B - h * dx[:3], R_B @ exp_so3(-h * dx[3:6]), q - h * dx[6:])
        np.testing.assert_allclose(JE @ dx, (plus - minus) / (2 * h), atol=1e-8)


def test_joint_motion_realises_ee_motion(delta: Delta, points: np.ndarray) -> None:
    rng = np.random.default_rng(4)
    for p in points[:10]:
        pd, pdd = rng.normal(size=3), rng.normal(size=3)
        q, qd, qdd = delta.joint_motion(p, pd, pdd)
        np.testing.assert_allclose(delta.fk(q), p, atol=1e-10)
        np.testing.assert_allclose(delta.jacobian(q) @ qd, pd, atol=1e-10)
        np.testing.assert_allclose(delta.ee_acceleration(q, qd, qdd), pdd, atol=1e-9)


def test_delta_still_exports_the_names_of_its_parts() -> None:
    """Kernel, workspace and floating base live in their own modules; every public name stays
    importable from ``qpsoft.robots.delta`` and is the same object there."""
    for part in (delta_geometry, delta_workspace, delta_floating):
        shared = [name for name in delta_module.__all__ if hasattr(part, name)]
        assert shared and all(getattr(delta_module, name) is getattr(part, name) for name in shared)
    assert all(hasattr(delta_module, name) for name in delta_module.__all__)


def test_workspace_functions_answer_as_the_delta_methods(delta: Delta, points: np.ndarray) -> None:
    assert all(delta_workspace.in_workspace(delta, p) == delta.in_workspace(p) for p in points[:20])
    np.testing.assert_array_equal(delta_workspace.sample_workspace(delta, 5, np.random.default_rng(3)),
                                  delta.sample_workspace(5, np.random.default_rng(3)))
    assert delta_workspace.cube_fits(delta, [0.0, 0.0, 0.25], 0.05) == delta.cube_fits([0.0, 0.0, 0.25], 0.05)
