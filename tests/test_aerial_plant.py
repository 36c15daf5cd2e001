"""The simulated aerial manipulator: open-loop hover, momentum conservation, actuators, sensing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.errors import InputError
from qpsoft.lie import exp_so3, log_so3, rot_y
from qpsoft.interface import AerialCommand, AerialTruth, Plant
from qpsoft.sim.aerial_plant import MAX_ADVANCE_S, AerialPlant, SensorNoise
from qpsoft.sim.imperfections import Imperfections


@pytest.fixture(scope="module")
def plant() -> AerialPlant:
    """The ideal vehicle (the imperfections have their own tests): physics checks need still air."""
    return AerialPlant.from_yaml(noise=SensorNoise(), imperfections=Imperfections.none())


@pytest.fixture(scope="module")
def q0(plant: AerialPlant) -> np.ndarray:
    return plant.arm.delta.ik([0.02, -0.01, 0.24])


def _run(plant: AerialPlant, cmd: AerialCommand, n: int, **kw) -> None:
    plant.command(cmd)
    plant.advance(n * plant.dt, **kw)


def test_rate_and_model(plant: AerialPlant) -> None:
    assert plant.dt == pytest.approx(1 / 400)
    assert plant.arm.model == "complete"
    assert plant.base_mass == pytest.approx(4.1 + 0.44)  # vehicle and delta base (Sec. IV-B.2 totals)
    assert isinstance(plant, Plant)


@pytest.mark.parametrize("attitude", [np.zeros(3), np.array([0.0, 0.6, 0.0]), np.array([1.2, -0.4, 0.3])])
def test_hovers_open_loop_with_weight_allocation(plant: AerialPlant, q0: np.ndarray, attitude: np.ndarray) -> None:
    R0 = exp_so3(attitude)
    cmd = plant.reset([0.0, 0.0, 2.0], R0, q0)
    _run(plant, cmd, 400)  # 1 s
    assert np.linalg.norm(plant.p - [0.0, 0.0, 2.0]) < 1e-6
    assert np.linalg.norm(log_so3(R0.T @ plant.R)) < 1e-6
    assert np.linalg.norm(plant.q - q0) < 1e-9
    # hovering tilted needs tilted rotors: the omnidirectional base holds any attitude
    if np.linalg.norm(attitude) > 0:
        assert np.max(np.abs(plant.tilt)) > 0.1


def test_momentum_conserved_free_floating(plant: AerialPlant, q0: np.ndarray) -> None:
    rng = np.random.default_rng(0)
    plant.set_gravity(0.0)
    try:
        plant.reset([0.1, -0.2, 0.3], exp_so3(rng.normal(size=3)), q0, v=rng.normal(size=3),
                    omega=rng.normal(size=3), hover=False)
        off = AerialCommand(q0, np.zeros(6), np.zeros(6))
        P0, L0 = plant.momentum()
        w0 = plant.omega
        _run(plant, off, 200)  # arm held still, rotors off
        P1, L1 = plant.momentum()
        assert np.linalg.norm(P1 - P0) < 1e-10 * max(1.0, np.linalg.norm(P0))
        assert np.linalg.norm(L1 - L0) < 1e-8 * max(1.0, np.linalg.norm(L0))
        assert np.linalg.norm(plant.omega - w0) > 1e-3  # the body rate precesses; the momentum does not
        assert np.linalg.norm(plant.q - q0) < 2e-3  # held by the servos against the centrifugal load
        # the arm swinging is internal: momentum still holds while the base reacts
        move = AerialCommand(q0 + [0.4, -0.3, 0.2], np.zeros(6), np.zeros(6))
        w_before = plant.omega
        _run(plant, move, 200)
        P2, L2 = plant.momentum()
        assert np.linalg.norm(P2 - P0) < 1e-6 * max(1.0, np.linalg.norm(P0))
        assert np.linalg.norm(L2 - L0) < 1e-6 * max(1.0, np.linalg.norm(L0))
        assert np.linalg.norm(plant.q - q0) > 0.3
        assert np.linalg.norm(plant.omega - w_before) > 1e-3
    finally:
        plant.set_gravity(9.81)


def test_external_force_changes_momentum_by_its_impulse(plant: AerialPlant, q0: np.ndarray) -> None:
    plant.set_gravity(0.0)
    try:
        plant.reset([0.0, 0.0, 1.0], np.eye(3), q0, hover=False)
        off = AerialCommand(q0, np.zeros(6), np.zeros(6))
        P0, _ = plant.momentum()
        _run(plant, off, 20, f_ext=np.array([10.0, 0.0, 0.0]))  # 10 N along world x for 50 ms
        P1, _ = plant.momentum()
        np.testing.assert_allclose(P1 - P0, [0.5, 0.0, 0.0], atol=1e-9)
        assert plant.p[0] > 0.0
    finally:
        plant.set_gravity(9.81)
    # at hover the same push moves the machine along x (plus what the pitching base's thrust adds)
    cmd = plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    _run(plant, cmd, 20, f_ext=np.array([10.0, 0.0, 0.0]))
    assert plant.momentum()[0][0] == pytest.approx(0.5, rel=0.02)


def test_servo_tracks_within_torque_speed_limits(plant: AerialPlant, q0: np.ndarray) -> None:
    cmd = plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    target = q0 + np.array([0.8, 0.0, 0.0])
    step_cmd = AerialCommand(target, cmd.rotor_speed, cmd.tilt)
    peak = 0.0
    plant.command(step_cmd)
    for _ in range(400):
        plant.advance(plant.dt)
        peak = max(peak, abs(plant.qd[0]))
    sv = plant.servo
    assert peak <= sv.no_load_speed * 1.02  # the torque–speed envelope caps the speed
    assert peak > 0.8 * sv.no_load_speed  # a 0.8 rad step saturates the servo
    assert abs(plant.q[0] - target[0]) < 5e-3


def test_rotor_lag_and_speed_limit(plant: AerialPlant, q0: np.ndarray) -> None:
    cmd = plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    w0 = plant.rotor_speed.copy()
    up = AerialCommand(q0, cmd.rotor_speed + 100.0, cmd.tilt)
    tau_u, tau_l = plant.omav.params.motor_tau
    n = round(tau_u / plant.dt)
    _run(plant, up, n)
    rise = (plant.rotor_speed - w0) / 100.0
    np.testing.assert_allclose(rise[:, 0], 1 - math.exp(-n * plant.dt / tau_u), atol=1e-4)
    np.testing.assert_allclose(rise[:, 1], 1 - math.exp(-n * plant.dt / tau_l), atol=1e-4)
    plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    _run(plant, AerialCommand(q0, np.full(6, 5000.0), cmd.tilt), 200)
    assert np.all(plant.rotor_speed <= plant.omav.params.rotor_speed_max + 1e-9)
    assert np.all(plant.rotor_speed > 0.99 * plant.omav.params.rotor_speed_max)


def test_tilt_servo_rate_limit(plant: AerialPlant, q0: np.ndarray) -> None:
    cmd = plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    t0 = plant.tilt.copy()
    _run(plant, AerialCommand(q0, cmd.rotor_speed, t0 + 1.0), 10)
    assert np.all(plant.tilt - t0 <= plant.omav.params.tilt_rate_max * 10 * plant.dt + 1e-9)
    assert np.all(plant.tilt - t0 > 0.9 * plant.omav.params.tilt_rate_max * 10 * plant.dt)


def test_measurement_and_imu(plant: AerialPlant, q0: np.ndarray) -> None:
    R0 = rot_y(0.5)
    plant.reset([0.0, 0.0, 1.0], R0, q0)
    m = plant.measure()  # noise-free plant: the truth
    np.testing.assert_allclose(m.p, plant.p)
    np.testing.assert_allclose(m.R, plant.R, atol=1e-12)
    np.testing.assert_allclose(m.q, q0)
    # at hover the accelerometer reads gravity's reaction in the body frame
    np.testing.assert_allclose(m.accel, R0.T @ [0.0, 0.0, 9.81], atol=1e-9)
    noisy = AerialPlant.from_yaml(imperfections=Imperfections.none())  # default noise from the model file
    assert noisy.noise.position > 0
    noisy.reset([0.0, 0.0, 1.0], R0, q0)
    ps = np.array([noisy.measure().p for _ in range(200)])  # the plant's own generator
    assert 0.5 * noisy.noise.position < ps.std(axis=0).mean() < 2 * noisy.noise.position


def test_plant_owns_its_seeded_generator(q0: np.ndarray) -> None:
    noisy = AerialPlant.from_yaml()
    noisy.reset([0.0, 0.0, 1.0], np.eye(3), q0, rng=np.random.default_rng(7))
    first = noisy.measure()
    assert not np.array_equal(noisy.measure().p, first.p)  # the next draw, not the same one
    noisy.reset([0.0, 0.0, 1.0], np.eye(3), q0, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(noisy.measure().p, first.p)  # same seed, same noise
    noisy.reset([0.0, 0.0, 1.0], np.eye(3), q0, rng=np.random.default_rng(8))
    assert not np.array_equal(noisy.measure().p, first.p)


def test_truth_is_the_state(plant: AerialPlant, q0: np.ndarray) -> None:
    cmd = plant.reset([0.1, 0.0, 1.0], rot_y(0.2), q0)
    _run(plant, cmd, 4)
    tr = plant.truth()
    assert isinstance(tr, AerialTruth)
    assert tr.t == pytest.approx(4 * plant.dt)
    np.testing.assert_array_equal(tr.p, plant.p)
    np.testing.assert_array_equal(tr.R, plant.R)
    np.testing.assert_array_equal(tr.p_E, plant.ee_position())
    np.testing.assert_array_equal(tr.rotor_speed, plant.rotor_speed)
    for name, part in (("p", slice(0, 3)), ("v", slice(7, 10)), ("omega", slice(10, 13)), ("q", slice(13, 16)),
                       ("qd", slice(16, 19)), ("tilt", slice(34, 40))):
        got = getattr(plant, name)
        np.testing.assert_array_equal(got, plant.x[part])
        got += 1.0  # a copy: changing it leaves the state alone
        assert not np.array_equal(got, plant.x[part])


def test_simplified_model_predicts_plant_wrench_on_fast_motion(plant: AerialPlant, q0: np.ndarray) -> None:
    """The plant's arm reaction is the complete model; the simplified one stays close to it."""
    from qpsoft.robots.aerial_dynamics import ArmDynamics
    from qpsoft.sim.aerial_plant import pack_arm_state

    simp = ArmDynamics.from_yaml("simplified")
    cmd = plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    err, mag = [], []
    for k in range(200):
        qr = q0 + 0.3 * np.sin(2 * np.pi * 2.0 * k * plant.dt) * np.array([1.0, -0.5, 0.3])
        c = AerialCommand(qr, cmd.rotor_speed, cmd.tilt)
        x = pack_arm_state(plant, c)
        dc = np.asarray(plant.arm.wrench_fun(x)).ravel()[:6]
        ds = np.asarray(simp.wrench_fun(x)).ravel()[:6]
        err.append(dc - ds)
        mag.append(dc)
        plant.command(c)
        plant.advance(plant.dt)
    err, mag = np.array(err), np.array(mag)
    assert np.sqrt(np.mean(err**2)) < 0.2 * np.sqrt(np.mean(mag**2))


def test_bad_commands(plant: AerialPlant, q0: np.ndarray) -> None:
    cmd = plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    with pytest.raises(InputError):
        plant.command(AerialCommand(q0[:2], cmd.rotor_speed, cmd.tilt))
    with pytest.raises(InputError):
        plant.command(AerialCommand(q0, cmd.rotor_speed, np.full(6, np.nan)))
    with pytest.raises(InputError, match="multiple"):
        plant.advance(0.7 * plant.dt)
    with pytest.raises(InputError, match="f_ext"):
        plant.advance(plant.dt, f_ext=[1.0, np.nan, 0.0])
    with pytest.raises(InputError):
        plant.advance(-plant.dt)
    with pytest.raises(InputError):
        plant.reset([0.0, 0.0, 1.0], np.ones((3, 3)), q0)
    with pytest.raises(InputError):
        AerialPlant(plant.arm, plant.omav, plant.servo, 0.44, dt=0.0)


def test_compiled_step_equals_interpreted(q0: np.ndarray) -> None:
    """With every imperfection on (scatter and backlash live inside the step function)."""
    plant = AerialPlant.from_yaml(noise=SensorNoise())
    interp = AerialPlant.from_yaml(noise=SensorNoise(), compiled=False)
    assert not interp.compiled and plant.compiled
    cmd = plant.reset([0.0, 0.0, 1.0], rot_y(0.3), q0, omega=np.array([0.2, -0.1, 0.3]))
    interp.reset([0.0, 0.0, 1.0], rot_y(0.3), q0, omega=np.array([0.2, -0.1, 0.3]))
    c = AerialCommand(q0 + 0.2, cmd.rotor_speed * 1.01, cmd.tilt + 0.05)
    for p in (plant, interp):
        p.command(c)
        p.advance(20 * p.dt, f_ext=np.array([1.0, 2.0, 0.0]))
    np.testing.assert_allclose(plant.x, interp.x, atol=1e-10)


@pytest.mark.parametrize("d", [1e6, MAX_ADVANCE_S + 1.0])
def test_absurd_durations_are_rejected_before_any_step(plant: AerialPlant, q0: np.ndarray, d: float) -> None:
    plant.reset([0.0, 0.0, 1.0], np.eye(3), q0)
    x0 = plant.x.copy()
    with pytest.raises(InputError, match="exceeds"):
        plant.advance(d)
    assert plant.t == 0.0
    np.testing.assert_array_equal(plant.x, x0)


def test_interrupted_advance_leaves_time_and_state_together(plant: AerialPlant, q0: np.ndarray,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    plant.command(plant.reset([0.0, 0.0, 1.0], np.eye(3), q0))
    real, states = plant.step_fun, []

    def step_then_fail(z):
        if len(states) == 5:
            raise KeyboardInterrupt
        states.append(np.asarray(real(z)).ravel())
        return states[-1]

    monkeypatch.setattr(plant, "step_fun", step_then_fail)
    with pytest.raises(KeyboardInterrupt):
        plant.advance(100.0)
    assert plant.t == pytest.approx(5 * plant.dt)  # the clock stopped where the state stopped
    np.testing.assert_array_equal(plant.x, states[-1])
