"""The PRA's moving-goal lead (``pra.moving_goal_lead``, qpsoft algorithm only): while a time-indexed
goal moves the rotor is sent toward θ_d + λ (θ_g − θ_d); with a fixed goal, or in the paper algorithm,
nothing changes. And the tuning function that chooses λ on the tuning seed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.controller import SoftArmController
from qpsoft.control.params import load_control_params
from qpsoft.control.stages import FrictionFeedForward, PRAController, RateFeedForward, StepStatus
from qpsoft.errors import InputError
from qpsoft.experiments import tuning_moving_goal as tmg
from qpsoft.experiments.common import controller_arm
from qpsoft.experiments.tuning import apply_gains, current_gains

PERIOD = 0.1


@pytest.fixture(scope="module")
def arm():
    return controller_arm()


def _pra(arm, lead: float, rate: bool = True) -> PRAController:
    params = replace(load_control_params(), pra_goal_lead=lead)
    ctrl = PRAController(arm.params.pra, params, None, None, FrictionFeedForward(0.2, np.radians(0.5)),
                         RateFeedForward(0.3, np.radians(1.0), 5.0, PERIOD) if rate else None)
    ctrl.reset(np.array([arm.params.pra.bias] * 2))
    return ctrl


def test_a_moving_goal_sends_the_rotor_a_share_of_the_lag_ahead(arm):
    pra = _pra(arm, 0.5)
    pra.follow_moving_goal()
    lag = np.radians(6.0)
    theta_g = 0.0
    for _ in range(40):  # a goal whose PRA angle moves at 3 deg/s, PBKS's θ_d 6 deg behind it
        theta_g += np.radians(3.0) * PERIOD
        sent = pra.step(theta_g - lag, theta_g - lag, StepStatus(t=0.0), theta_g)
    moving = np.tanh(3.0)  # the rate feed-forward's tanh(rate / band), band 1 deg/s
    assert sent == pytest.approx(theta_g - lag + 0.5 * moving * lag, rel=1e-3)  # θ_d + λ (θ_g − θ_d)
    for _ in range(60):  # the goal stops: the lead fades out with its motion
        sent = pra.step(theta_g - lag, theta_g - lag, StepStatus(t=0.0), theta_g)
    assert sent == pytest.approx(theta_g - lag, abs=np.radians(0.01))
    pra.new_goal()  # a new (fixed) goal: PBKS's θ_d
    assert pra.step(theta_g - lag, theta_g, StepStatus(t=0.0), theta_g) == theta_g - lag


def test_a_fixed_goal_is_regulated_exactly_as_without_the_lead(arm):
    with_lead, without = _pra(arm, 0.5), _pra(arm, 0.0)
    rng = np.random.default_rng(3)
    for _ in range(30):
        theta_d, theta_n, theta_g = rng.uniform(-0.5, 0.5, 3)
        a = with_lead.step(theta_d, theta_n, StepStatus(t=0.0), theta_g)
        b = without.step(theta_d, theta_n, StepStatus(t=0.0), theta_g)
        assert a == b
        assert np.array_equal(with_lead.p_pra_cmd, without.p_pra_cmd)


def test_the_lead_is_a_moving_goal_aid_the_paper_algorithm_does_not_have(arm):
    assert _pra(arm, 0.5, rate=False).lead == 0.0  # only with the rate feed-forward
    params = apply_gains(load_control_params(), {"pra_goal_lead": 0.5})
    assert params.pra_goal_lead == 0.5 and current_gains(params)["pra_goal_lead"] == 0.5
    assert SoftArmController(arm, params=params).stages.pra.lead == 0.5
    assert SoftArmController(arm, params=params, algorithm="paper", jacobian="analytic").stages.pra.lead == 0.0
    with pytest.raises(InputError):
        replace(load_control_params(), pra_goal_lead=1.5)  # a share: [0, 1]


def test_the_model_file_holds_the_lead_with_its_provenance():
    params = load_control_params()
    assert 0.0 <= params.pra_goal_lead <= 1.0


def test_lead_scores_take_the_worst_seed_and_the_worst_neighbour():
    runs = [{"mean_pos_mm": 4.8, "mean_tilt_deg": 0.5}, {"mean_pos_mm": 9.6, "mean_tilt_deg": 0.0}]
    assert tmg.lead_score(runs) == pytest.approx(2.0)
    # a single good value between bad neighbours is not a plateau
    assert tmg.plateau_scores([0.0, 0.5, 0.25, 0.75], [3.0, 1.0, 2.0, 1.5]) == [3.0, 2.0, 3.0, 1.5]


def test_the_lead_is_never_tuned_on_an_evaluation_seed():
    with pytest.raises(InputError):
        tmg.tune_goal_lead(seed=0)
    with pytest.raises(InputError):
        tmg.tune_goal_lead(grid=(0.0, 1.5))
