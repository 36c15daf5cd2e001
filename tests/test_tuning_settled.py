"""The settled-phase tuning of the arm loop (gains and dead-band): its candidates, its score and its
guards; the search itself runs in experiments/tune_system_s.py --settled (minutes, not a test)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.params import load_control_params
from qpsoft.errors import InputError
from qpsoft.experiments import tuning_settled as ts
from qpsoft.experiments.tuning import apply_gains, current_gains


def test_a_band_candidate_sets_both_bands_in_the_noise_ratio() -> None:
    g = ts.gains_of({"arm_kp": 0.1, "arm_deadband": 0.5})
    assert g == {"arm_kp": 0.1, "arm_deadband_pos": 0.5, "arm_deadband_rot": pytest.approx(0.065)}
    p = apply_gains(load_control_params(), g)
    assert p.arm_deadband_pos == pytest.approx(0.5e-3) and p.arm_deadband_rot == pytest.approx(np.radians(0.065))
    np.testing.assert_allclose(p.arm_kp, 0.1)
    assert current_gains(p)["arm_deadband_pos"] == pytest.approx(0.5)  # back in file units


def test_the_score_ranks_a_missed_tracking_bar_last_then_failures_then_the_hunt() -> None:
    calm = [{"fail": False, "fail_2mm_1deg": False, "hunt": 0.01, "steady_mm": 0.5}] * 3
    hunting = [{**calm[0], "hunt": 0.2}] * 3
    failing = [{**calm[0], "fail_2mm_1deg": True}] + calm[1:]
    ok9, ok8 = (4.0, 0.5), 7.0
    assert ts.settled_score(calm, ok9, ok8) == (0, 0, pytest.approx(0.01), pytest.approx(0.5))
    assert ts.settled_score(calm, ok9, ok8) < ts.settled_score(hunting, ok9, ok8) < ts.settled_score(failing, ok9, ok8)
    assert ts.settled_score(failing, ok9, ok8) < ts.settled_score(calm, (5.0, 0.5), ok8)  # Fig. 9 over 4.8 mm
    assert ts.settled_score(calm, ok9, 8.5)[0] == 1  # Fig. 8 over 8 mm


def test_the_settled_tuning_is_never_run_on_an_evaluation_seed_and_checks_its_grid() -> None:
    for seed in (0, 1):
        with pytest.raises(InputError, match="evaluation seed"):
            ts.tune_settled(seed=seed)
    with pytest.raises(InputError, match="grid"):
        ts.tune_settled(grid={"pra_kp": (0.1,)})
    with pytest.raises(InputError, match="grid"):
        ts.tune_settled(grid={"arm_deadband": (-0.5,)})
    with pytest.raises(InputError, match="regulation_s"):
        ts.tune_settled(regulation_s=8.0)


def test_the_bands_are_bounded_in_si_units() -> None:
    with pytest.raises(InputError):
        replace(load_control_params(), arm_deadband_pos=0.5)  # 500 mm: a unit slip
