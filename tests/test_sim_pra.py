"""The PRA: rated torque, stiction, end stops, back-drivable air spring, blocked-output torque."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.sim.hpn_plant import load_plant_params, make_plant
from qpsoft.sim.pra import PRA, pneumatic_stiffness

MPA = 1e6


@pytest.fixture(scope="module")
def params():
    return load_plant_params()


def run_pra(pra: PRA, seconds: float, p_r: float, p_l: float, tau_load: float = 0.0, inertia: float = 0.01) -> None:
    dt = 1.0 / 600.0
    for _ in range(round(seconds / dt)):
        pra.step(dt, p_r, p_l, inertia, tau_load)


RATED_NM, RATED_MPA = 7.5, 0.45  # the paper: 7.5 N·m at 0.45 MPa differential


def test_rated_torque_at_045_mpa(params) -> None:
    """τ_p = D (p_r − p_l) is linear in the differential and odd in it: the paper's single rating
    fixes every other pressure pair, and the plant reports the same torque as the PRA model."""
    for p_r, p_l in ((0.45, 0.0), (0.0, 0.45), (0.3, 0.1), (0.2, 0.2), (0.45, 0.15)):
        pra = PRA(params.pra, 0.0, p_r * MPA, p_l * MPA)
        assert pra.torque == pytest.approx(RATED_NM * (p_r - p_l) / RATED_MPA, rel=1e-12, abs=1e-12)
    plant = make_plant()
    plant.reset(pra_pressures_Pa=[0.3 * MPA, 0.1 * MPA])
    assert plant.truth().pra_torque_Nm == pytest.approx(RATED_NM * 0.2 / RATED_MPA, rel=1e-12)


@pytest.mark.parametrize("torque", [0.1, 0.3, -0.39])
def test_no_motion_below_breakaway(params, torque) -> None:
    assert abs(torque) < params.pra.breakaway_friction
    dp = torque / params.pra.displacement
    pra = PRA(params.pra, 0.1, 0.2 * MPA, 0.2 * MPA)
    run_pra(pra, 1.0, 0.2 * MPA + dp / 2, 0.2 * MPA - dp / 2)
    assert pra.theta == 0.1 and pra.omega == 0.0


def test_moves_above_breakaway_and_sticks_again(params) -> None:
    pra = PRA(params.pra, 0.0, 0.2 * MPA, 0.2 * MPA)
    run_pra(pra, 0.3, 0.2 * MPA, 0.2 * MPA, tau_load=params.pra.breakaway_friction * 1.5)
    assert pra.theta > 0.01
    # back below the Coulomb level it decelerates and stays stuck
    run_pra(pra, 0.5, 0.2 * MPA, 0.2 * MPA, tau_load=0.5 * params.pra.coulomb_friction)
    theta = pra.theta
    run_pra(pra, 0.5, 0.2 * MPA, 0.2 * MPA, tau_load=0.5 * params.pra.coulomb_friction)
    assert pra.theta == theta and pra.omega == 0.0


def test_small_increments_stick_slip(params) -> None:
    """Ramping the differential slowly, the rotor stays put, then slips: motion in bursts."""
    pra = PRA(params.pra, 0.0, 0.2 * MPA, 0.2 * MPA)
    dt = 1.0 / 600.0
    thetas = []
    for k in range(1800):
        tau_ext = 0.6 * math.sin(2 * math.pi * 0.5 * k * dt)  # a slow swing across breakaway
        pra.step(dt, 0.2 * MPA, 0.2 * MPA, 0.01, tau_ext)
        thetas.append(pra.theta)
    moving = np.abs(np.diff(thetas)) > 0
    assert 0.1 < moving.mean() < 0.9  # neither always stuck nor always sliding
    assert np.count_nonzero(np.diff(moving.astype(int)) == 1) >= 2  # several breakaways


@pytest.mark.parametrize("sign", [1, -1])
def test_end_stops_hold(params, sign) -> None:
    plant = make_plant(noise=False)
    p = [0.45 * MPA, 0.0] if sign > 0 else [0.0, 0.45 * MPA]
    plant.command(np.zeros(16), p)
    plant.advance(3.0)
    tr = plant.truth()
    stop = params.pra.stroke[1] if sign > 0 else params.pra.stroke[0]
    assert tr.theta_rot == pytest.approx(stop, abs=1e-12)
    assert tr.at_end_stop
    plant.advance(1.0)
    assert plant.truth().theta_rot == pytest.approx(stop, abs=1e-12)
    assert abs(plant.measure().theta_rot - stop) < math.radians(1.0)


def test_air_spring_stiffens_with_bias_and_axis_is_back_drivable(params) -> None:
    k_low = pneumatic_stiffness(params.pra, 0.0, 0.1 * MPA, 0.1 * MPA)
    k_high = pneumatic_stiffness(params.pra, 0.0, 0.4 * MPA, 0.4 * MPA)
    assert k_high > k_low > 0
    deflections = []
    for bias in (0.1 * MPA, 0.4 * MPA):
        pra = PRA(params.pra, 0.0, bias, bias)
        run_pra(pra, 0.05, bias, bias, tau_load=1.5)  # a short external torque pulse
        deflections.append(pra.theta)
    assert deflections[0] > deflections[1] > 0  # yields under torque; less at high bias


def test_inertia_about_axis_follows_arm_shape() -> None:
    plant = make_plant(noise=False)
    straight = plant.pra_inertia
    p = np.zeros(16)
    p[[1, 5, 9, 13]] = 3e5
    plant.reset(arm_pressures_Pa=p)
    assert plant.pra_inertia > 5 * straight


def test_blocked_output_torque_vertical_unpressurised(params) -> None:
    """Locked end, arm vented and vertical (β = 0), PRA at saturation: the paper measured 7.5 N·m."""
    plant = make_plant(noise=False)
    plant.lock_end()
    plant.command(np.zeros(16), [0.45 * MPA, 0.0])
    plant.advance(2.0)
    tr = plant.truth()
    reaction = tr.reaction_wrench[5]
    rated = RATED_NM
    assert rated - params.pra.breakaway_friction - 0.05 <= reaction <= rated + 1e-6
    assert tr.omega_rot == 0.0
    assert tr.theta_rot > 0.1  # the arm twisted to carry the torque
    assert np.allclose(tr.T_world_ee, plant.T_lock, atol=1e-9)  # the end did not move
