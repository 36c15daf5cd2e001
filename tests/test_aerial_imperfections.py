"""The imperfect System A vehicle: Dryden gusts, estimate latency, thrust scatter, vibration, backlash."""

import numpy as np
import pytest
from scipy.signal import welch

from qpsoft.errors import InputError
from qpsoft.sim.aerial_plant import TILT, TILT_OUT, AerialPlant, SensorNoise
from qpsoft.sim.estimator import EstimatorLatency
from qpsoft.sim.imperfections import PARTS, Imperfections
from qpsoft.sim.turbulence import FT, DrydenParams, DrydenTurbulence

KT = 0.514444  # [m/s] per knot


@pytest.fixture(scope="module")
def imperfect() -> Imperfections:
    return Imperfections.from_yaml()


def _plant(imp: Imperfections, **kw) -> AerialPlant:
    return AerialPlant.from_yaml(noise=SensorNoise(), imperfections=imp, **kw)


def test_mil_spec_light_turbulence_numbers() -> None:
    """MIL-F-8785C low altitude at the 10 ft floor, W20 = 15 kt (light)."""
    p = DrydenParams.low_altitude(1.0, 15 * KT, 5.0)
    s_w = 0.1 * 15 * KT
    assert p.sigma[2] == pytest.approx(s_w)
    assert p.sigma[0] == pytest.approx(s_w / (0.177 + 0.000823 * 10) ** 0.4)
    assert p.scale[0] == pytest.approx(10 / (0.177 + 0.000823 * 10) ** 1.2 * FT)
    assert p.scale[2] == pytest.approx(5 * FT)
    assert p.sigma[0] / p.sigma[2] == pytest.approx(1.963, rel=1e-3)


def test_dryden_gusts_match_the_spectrum_and_intensity() -> None:
    p = DrydenParams.low_altitude(1.5, 15 * KT, 6.6)
    dt = 0.01
    turb = DrydenTurbulence(p, dt, np.random.default_rng(7))
    g = np.array([turb.step() for _ in range(2 ** 18)])
    np.testing.assert_allclose(g.std(axis=0), p.sigma, rtol=0.1)
    f, P = welch(g.T, fs=1 / dt, nperseg=2 ** 13)
    band = (f > 0.05) & (f < 10.0)
    for axis in range(3):
        theory = p.psd(axis, 2 * np.pi * f[band]) * 2 * np.pi  # per rad/s -> per Hz
        ratio = np.median(P[axis][band] / theory)
        assert 0.8 < ratio < 1.25, (axis, ratio)
    # the u spectrum falls as 1/ω² past its corner, the v and w ones too: not white noise
    hi, lo = P[0][(f > 2) & (f < 4)].mean(), P[0][(f > 0.05) & (f < 0.1)].mean()
    assert hi < 0.05 * lo


def test_turbulence_is_seeded() -> None:
    p = DrydenParams.low_altitude(1.5, 7.7, 6.6)
    a = DrydenTurbulence(p, 0.0025, np.random.default_rng(3))
    b = DrydenTurbulence(p, 0.0025, np.random.default_rng(3))
    c = DrydenTurbulence(p, 0.0025, np.random.default_rng(4))
    ga, gb, gc = ([t.step() for _ in range(50)] for t in (a, b, c))
    np.testing.assert_array_equal(ga, gb)
    assert not np.allclose(ga, gc)


def test_every_part_on_by_default_and_each_switchable(imperfect: Imperfections) -> None:
    assert imperfect.active() == PARTS
    assert Imperfections.none().active() == ()
    for part in PARTS:
        assert part not in imperfect.without(part).active()
        assert len(imperfect.without(part).active()) == len(PARTS) - 1
    with pytest.raises(InputError, match="unknown imperfection"):
        imperfect.without("gremlins")
    assert AerialPlant.from_yaml().imperfections.active() == PARTS


def test_thrust_scatter_is_seeded_per_vehicle(imperfect: Imperfections) -> None:
    a, b = imperfect.thrust_scale(), Imperfections.from_yaml().thrust_scale()
    np.testing.assert_array_equal(a, b)
    other = Imperfections(thrust_scatter=imperfect.thrust_scatter, vehicle_seed=imperfect.vehicle_seed + 1)
    assert not np.allclose(a, other.thrust_scale())
    assert 0.0 < np.std(a - 1.0) < 3 * imperfect.thrust_scatter
    assert np.all(np.abs(a - 1.0) <= 3 * imperfect.thrust_scatter + 1e-12)


def test_thrust_scatter_changes_the_hover_wrench(imperfect: Imperfections) -> None:
    """The nominal hover allocation no longer balances the scattered rotors: the base accelerates."""
    only = imperfect.without(*(p for p in PARTS if p != "scatter"))
    ideal, scattered = _plant(Imperfections.none()), _plant(only)
    for pl in (ideal, scattered):
        pl.reset([0, 0, 1], np.eye(3), pl.arm.delta.ik([0, 0, 0.24]))
    a_ideal, a_sc = ideal.accelerations(), scattered.accelerations()
    assert np.linalg.norm(a_ideal["a_B"]) < 1e-6
    assert np.linalg.norm(a_sc["a_B"]) > 0.05


def test_estimate_latency_shifts_by_the_stated_delay(imperfect: Imperfections) -> None:
    only = Imperfections(latency=imperfect.latency)
    pl = _plant(only)
    pl.reset([0, 0, 1], np.eye(3), pl.arm.delta.ik([0, 0, 0.24]), v=[1.0, 0.0, 0.0])
    k_pose, k_imu, k_servo = only.latency.steps(pl.dt)
    assert k_pose == round(imperfect.latency.pose / pl.dt) > 0
    history = [pl.truth()]
    for _ in range(12):
        pl.advance(pl.dt)
        history.append(pl.truth())
    m = pl.measure()
    np.testing.assert_allclose(m.p, history[-1 - k_pose].p, atol=1e-12)
    np.testing.assert_allclose(m.v, history[-1 - k_pose].v, atol=1e-12)
    np.testing.assert_allclose(m.q, history[-1 - k_servo].q, atol=1e-12)
    np.testing.assert_allclose(m.gyro, history[-1 - k_imu].omega, atol=1e-12)
    # moving at 1 m/s, the pose estimate trails the truth by the latency
    assert history[-1].p[0] - m.p[0] == pytest.approx(imperfect.latency.pose, rel=0.05)


def test_latency_rejects_nonsense() -> None:
    with pytest.raises(InputError, match="latency"):
        EstimatorLatency(pose=-0.01)


def test_backlash_dead_band(imperfect: Imperfections) -> None:
    """A tilt command inside the dead band moves the servo horn but not the unit; beyond it the unit
    follows at half the band behind."""
    only = Imperfections(backlash=imperfect.backlash)
    pl = _plant(only)
    cmd = pl.reset([0, 0, 1], np.eye(3), pl.arm.delta.ik([0, 0, 0.24]))
    half = 0.5 * imperfect.backlash
    out0 = pl.x[TILT_OUT].copy()
    small = type(cmd)(cmd.q_ref, cmd.rotor_speed, cmd.tilt + 0.8 * half)
    pl.command(small)
    pl.advance(0.5)
    np.testing.assert_allclose(pl.x[TILT], cmd.tilt + 0.8 * half, atol=1e-6)
    np.testing.assert_allclose(pl.x[TILT_OUT], out0, atol=1e-12)
    big = type(cmd)(cmd.q_ref, cmd.rotor_speed, cmd.tilt + 0.05)
    pl.command(big)
    pl.advance(0.5)
    np.testing.assert_allclose(pl.x[TILT_OUT], cmd.tilt + 0.05 - half, atol=1e-6)


def test_vibration_reaches_the_imu_and_grows_with_rotor_speed(imperfect: Imperfections) -> None:
    only = Imperfections(vibration_accel=imperfect.vibration_accel, vibration_gyro=imperfect.vibration_gyro,
                         vehicle_seed=imperfect.vehicle_seed)
    pl = _plant(only)
    pl.reset([0, 0, 1], np.eye(3), pl.arm.delta.ik([0, 0, 0.24]))
    reads = []
    for _ in range(200):
        pl.advance(pl.dt)
        reads.append(pl.vibration.readings(np.concatenate(pl.rotor_speed.T))[0])
    rms = np.sqrt(np.mean(np.square(reads)))
    assert 0.3 * imperfect.vibration_accel < rms < 3 * imperfect.vibration_accel
    w = np.concatenate(pl.rotor_speed.T)
    a1, _ = pl.vibration.readings(w)
    a2, _ = pl.vibration.readings(2 * w)
    np.testing.assert_allclose(a2, 4 * a1)


def test_turbulence_pushes_the_base(imperfect: Imperfections) -> None:
    pl = _plant(Imperfections(turbulence=imperfect.turbulence))
    pl.reset([0, 0, 1], np.eye(3), pl.arm.delta.ik([0, 0, 0.24]), rng=np.random.default_rng(0))
    pl.advance(0.5)
    # the mean wind alone gives ½ ρ C_D A V² downwind
    p = imperfect.turbulence
    mean_drag = 0.5 * p.air_density * p.drag_area * p.mean_wind ** 2
    assert 0.3 * mean_drag < np.linalg.norm(pl.f_air) < 3 * mean_drag
    assert np.linalg.norm(pl.p - [0, 0, 1]) > 1e-3
