"""Tilt-rotor base: allocation matrix, pseudoinverse and QP allocation (control.base_allocation), hover,
omnidirectionality."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.control.base_allocation import allocate_base_qp
from qpsoft.errors import InputError, UnknownSolverError
from qpsoft.robots.aerial_dynamics import ArmDynamics, static_wrench
from qpsoft.robots.omav import Omav
from qpsoft.solvers import available_qp_solvers

G = 9.81
SOLVERS = [s for s in ("daqp", "proxqp", "osqp") if s in available_qp_solvers()]


@pytest.fixture(scope="module")
def omav() -> Omav:
    return Omav.from_yaml()


def _feasible_wrenches(omav: Omav, n: int, rng: np.random.Generator) -> np.ndarray:
    """Wrenches made by random unit forces well inside the thrust limit (so feasible by construction)."""
    out = []
    for _ in range(n):
        T = rng.uniform(0.0, 0.6 * omav.params.unit_thrust_max, 6)
        a = rng.uniform(-math.pi, math.pi, 6)
        out.append(omav.A @ np.column_stack([T * np.sin(a), T * np.cos(a)]).ravel())
    return np.array(out)


def test_geometry(omav: Omav) -> None:
    yaw = np.degrees(np.arctan2(omav.positions[:, 1], omav.positions[:, 0])) % 360
    np.testing.assert_allclose(yaw, [30, 90, 150, 210, 270, 330])
    np.testing.assert_allclose(np.linalg.norm(omav.positions, axis=1), 0.3)
    assert np.linalg.matrix_rank(omav.A) == 6
    assert omav.params.unit_thrust_max == pytest.approx(2 * 7.2e-6 * 1700**2)


def test_pinv_allocation_is_exact_and_round_trips(omav: Omav) -> None:
    rng = np.random.default_rng(0)
    n_exact = 0
    for w in _feasible_wrenches(omav, 20, rng):
        a = omav.allocate_pinv(w)
        if a.saturated:  # min-norm forces of a feasible wrench may still exceed a unit: scaled, same direction
            np.testing.assert_allclose(np.cross(a.wrench[:3], w[:3]), 0.0, atol=1e-9)
            assert np.linalg.norm(a.wrench) < np.linalg.norm(w)
            continue
        n_exact += 1
        np.testing.assert_allclose(a.wrench, w, atol=1e-9)
        # unit forces → tilt and rotor speeds → forward model → the same wrench
        np.testing.assert_allclose(omav.wrench(a.tilt, a.rotor_speed), w, atol=1e-9)
    assert n_exact >= 18  # the exact branch is what this test is about: it must run on most samples


@pytest.mark.parametrize("solver", SOLVERS)
def test_qp_allocation_reproduces_feasible_wrench(omav: Omav, solver: str) -> None:
    rng = np.random.default_rng(1)
    for w in _feasible_wrenches(omav, 10, rng):
        a = allocate_base_qp(omav, w, method=f"qp:{solver}")
        assert a.status == "exact" and a.method == f"qp:{solver}"
        np.testing.assert_allclose(a.wrench, w, atol=1e-5)
        np.testing.assert_allclose(omav.wrench(a.tilt, a.rotor_speed), w, atol=1e-5)
        assert np.all(a.rotor_speed <= omav.params.rotor_speed_max * (1 + 1e-9))


def test_hover_speeds_match_thrust_constant(omav: Omav) -> None:
    arm = ArmDynamics.from_yaml("complete")
    m = omav.params.mass + arm.inertia.delta_base_kg + arm.moving_mass()
    a = omav.allocate_pinv([0, 0, m * G, 0, 0, 0])
    np.testing.assert_allclose(a.tilt, 0.0, atol=1e-12)
    np.testing.assert_allclose(a.rotor_speed, math.sqrt(m * G / (12 * omav.params.k_f)), rtol=1e-12)
    # 12 rotors × k_f ω² carry the weight
    assert 12 * omav.params.k_f * a.rotor_speed[0] ** 2 == pytest.approx(m * G)
    # with the arm's weight moment the units differ, but the wrench is still exact
    q = arm.delta.ik([0.05, 0.05, 0.25])
    d = static_wrench(arm, np.eye(3), q, G)
    w = np.r_[0.0, 0.0, (omav.params.mass + arm.inertia.delta_base_kg) * G, 0, 0, 0] - d
    b = allocate_base_qp(omav, w)
    assert b.status == "exact"
    np.testing.assert_allclose(b.wrench, w, atol=1e-6)


def test_infeasible_wrench_reported_with_best_effort(omav: Omav) -> None:
    w = np.array([0.0, 0.0, 400.0, 0.0, 0.0, 0.0])  # more than 6 units can lift
    a = allocate_base_qp(omav, w)
    assert a.saturated and a.residual > 100
    # the best effort pushes every unit to its (polygon) limit, straight up
    Tmax = omav.params.unit_thrust_max
    np.testing.assert_allclose(a.wrench[2], 6 * Tmax * math.cos(math.pi / omav.params.polygon_sides), rtol=1e-5)
    assert np.all(a.rotor_speed <= omav.params.rotor_speed_max * (1 + 1e-9))
    p = omav.allocate_pinv(w)
    assert p.saturated
    # the scaled pseudoinverse shrunk into the thrust polygon is feasible for the QP, so no better
    shrunk = omav.A @ (p.forces.ravel() * math.cos(math.pi / omav.params.polygon_sides))
    assert a.residual <= np.linalg.norm(shrunk - w) + 1e-6


def test_tilt_rate_limit(omav: Omav) -> None:
    hover = omav.allocate_pinv([0, 0, 50.0, 0, 0, 0])
    dt = 0.005
    w = np.array([20.0, 0.0, 50.0, 0.0, 0.0, 0.0])  # needs far more tilt than 6 rad/s × 5 ms
    a = allocate_base_qp(omav, w, tilt_prev=hover.tilt, dt=dt)
    assert a.saturated
    span = omav.params.tilt_rate_max * dt
    assert np.all(np.abs(a.tilt - hover.tilt) <= span + 1e-6)
    # with time to tilt the same wrench is exact
    b = allocate_base_qp(omav, w, tilt_prev=hover.tilt, dt=0.2)
    assert b.status == "exact"
    np.testing.assert_allclose(b.wrench, w, atol=1e-5)


def test_omnidirectional_with_arm_extended(omav: Omav) -> None:
    arm = ArmDynamics.from_yaml("complete")
    d = arm.delta
    # the arm stretched as far from the base as its workspace allows
    pts = d.sample_workspace(300, np.random.default_rng(2))
    far = pts[np.argmax(np.linalg.norm(pts, axis=1))]
    q = d.ik(far)
    m_arm, m_db = arm.moving_mass(), arm.inertia.delta_base_kg
    m_tot = omav.params.mass + m_db + m_arm
    com = (m_db * arm.mount.p_D + m_arm * arm.center_of_mass(q)) / m_tot  # airframe CoG at the F_B origin
    assert np.linalg.norm(com) > 0.02
    worst, _ = omav.hover_utilisation(m_tot, com)
    print(f"\nhover in any orientation, arm extended: worst unit thrust {100 * worst:.1f} % of its limit")
    assert worst < 1.0


def test_bad_input(omav: Omav) -> None:
    with pytest.raises(InputError):
        omav.allocate_pinv([0, 0, 1.0])
    with pytest.raises(InputError):
        allocate_base_qp(omav, [0, 0, np.inf, 0, 0, 0])
    with pytest.raises(UnknownSolverError):
        allocate_base_qp(omav, [0, 0, 50, 0, 0, 0], method="qp:no_such_solver")
    with pytest.raises(InputError):
        allocate_base_qp(omav, [0, 0, 50, 0, 0, 0], tilt_prev=np.zeros(6))
