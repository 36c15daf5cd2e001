"""Motion capture: noise statistics, latency, dropouts, PRA angle from the rotor body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.lie import log_so3, rot_z, transform
from qpsoft.sim.hpn_plant import make_plant
from qpsoft.sim.mocap import MocapParams, MotionCapture, heading


def frames(params: MocapParams, n: int, seed: int = 0, theta: float = 0.4):
    cap = MotionCapture(params, np.random.default_rng(seed))
    T = transform(rot_z(0.3), [0.1, 0.4, 0.3])
    out = []
    for k in range(n):
        cap.capture(k / params.frame_rate, T, theta, available_now=True)
        out.append(cap.latest(k / params.frame_rate))
    return T, out


def test_noise_statistics_match_configuration() -> None:
    params = make_plant().params.mocap
    T, ms = frames(params, 4000)
    dp = np.array([m.T_world_ee[:3, 3] - T[:3, 3] for m in ms])
    rms_pos = math.sqrt(np.mean(np.sum(dp**2, axis=1)))
    assert rms_pos == pytest.approx(params.position_noise_rms, rel=0.10)
    assert params.position_noise_rms == pytest.approx(0.2e-3)  # Sec. V: ~0.2 mm
    assert np.std(dp, axis=0) == pytest.approx(np.full(3, params.position_noise_rms / math.sqrt(3)), rel=0.10)
    dr = np.array([log_so3(T[:3, :3].T @ m.T_world_ee[:3, :3]) for m in ms])
    assert math.sqrt(np.mean(np.sum(dr**2, axis=1))) == pytest.approx(params.orientation_noise_rms, rel=0.10)
    dth = np.array([m.theta_rot - 0.4 for m in ms])
    # the heading of a body-frame noisy rotation carries ~ one axis of its noise
    assert np.std(dth) == pytest.approx(params.rotor_orientation_noise_rms / math.sqrt(3), rel=0.10)
    assert abs(np.mean(dp)) < 3e-5 and abs(np.mean(dth)) < 1e-4  # unbiased


def test_pra_angle_is_the_rotor_heading() -> None:
    for theta in (-2.3, -0.5, 0.0, 1.0, 2.3):
        assert heading(rot_z(theta)) == pytest.approx(theta, abs=1e-12)


def test_frames_at_60_hz_delivered_after_latency() -> None:
    plant = make_plant(latency=0.05, noise=False)
    plant.command(np.zeros(16), [0.3e6, 0.15e6])
    plant.advance(1.0)
    m = plant.measure()
    assert m.t == pytest.approx(math.floor((1.0 - 0.05) * 60 + 1e-9) / 60, abs=1e-9)
    assert m.valid
    stamps = []
    for _ in range(30):
        plant.advance(1.0 / 600.0)
        stamps.append(plant.measure().t)
    steps = np.diff(sorted(set(stamps)))
    assert steps.size == 3  # 0.05 s at 60 Hz: 3 new frames after the one at 0.95 s, so the check is not vacuous
    assert steps == pytest.approx(np.full(steps.size, 1 / 60), abs=1e-9)


def test_dropouts_are_nan_frames_at_the_configured_rate() -> None:
    params = MocapParams(60.0, 0.2e-3, 1e-3, 1e-3, 0.0, 0.2)
    _, ms = frames(params, 3000, seed=4)
    lost = [m for m in ms if not m.valid]
    assert len(lost) / len(ms) == pytest.approx(0.2, rel=0.10)
    assert all(np.all(np.isnan(m.T_world_ee)) and math.isnan(m.theta_rot) for m in lost)


def test_same_seed_same_measurements() -> None:
    a, b, c = make_plant(seed=7), make_plant(seed=7), make_plant(seed=8)
    for p in (a, b, c):
        p.command(np.full(16, 1e5), [0.3e6, 0.1e6])
        p.advance(0.5)
    assert np.array_equal(a.measure().T_world_ee, b.measure().T_world_ee)
    assert not np.array_equal(a.measure().T_world_ee, c.measure().T_world_ee)


def test_rotor_heading_is_the_heading_of_the_rotated_noise() -> None:
    from qpsoft.lie import exp_so3
    from qpsoft.sim.mocap import rotor_heading

    rng = np.random.default_rng(2)
    for _ in range(50):
        theta = rng.uniform(-math.pi, math.pi)
        N = exp_so3(rng.normal(0.0, 0.3, 3))
        assert rotor_heading(theta, N) == pytest.approx(heading(rot_z(theta) @ N), abs=1e-12)


@pytest.mark.parametrize("params", [MocapParams(60.0, 0.2e-3, 1.7e-3, 2.6e-3, 0.005, 0.0),
                                    MocapParams(60.0, 0.2e-3, 1.7e-3, 2.6e-3, 0.0, 0.3),
                                    MocapParams(60.0, 0.0, 1.7e-3, 0.0, 0.0, 0.1),
                                    MocapParams(60.0, 0.0, 0.0, 0.0, 0.0, 0.0)])
def test_frames_composed_when_served_equal_the_noisy_pose_of_the_same_draws(params: MocapParams) -> None:
    from qpsoft.sim.mocap import noisy_pose, noisy_rotation, rotor_heading

    cap, ref = MotionCapture(params, np.random.default_rng(5)), np.random.default_rng(5)
    rng = np.random.default_rng(1)
    for k in range(300):
        T = transform(rot_z(rng.uniform(-3, 3)), rng.normal(size=3))
        theta = float(rng.uniform(-2, 2))
        cap.capture(k / 60, T, theta, available_now=True)
        lost = params.dropout_probability > 0.0 and ref.random() < params.dropout_probability
        if not lost:
            T_ref = noisy_pose(T, ref, params.position_noise_rms, params.orientation_noise_rms)
            theta_ref = rotor_heading(theta, noisy_rotation(ref, params.rotor_orientation_noise_rms))
        if k % 3 == 0:  # frames that are never served still draw their numbers
            m = cap.latest(k / 60)
            assert m.valid is not lost
            if not lost:
                assert m.T_world_ee.tobytes() == T_ref.tobytes() and m.theta_rot == theta_ref
    assert cap.rng.bit_generator.state == ref.bit_generator.state
