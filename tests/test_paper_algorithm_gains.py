"""The paper algorithm runs with its own PID gains (``paper.arm`` / ``paper.pra`` of the control model
file), the qpsoft algorithm with its own; the tuning protocol writes and reads them back apart."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft.control.controller import SoftArmController
from qpsoft.control.params import GainSet, load_control_params
from qpsoft.errors import InputError
from qpsoft.experiments import tuning
from qpsoft.params import model_path
from qpsoft.robots.hpn import HPNArm


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def _distinct_paper_gains():
    base = load_control_params()
    paper = GainSet(np.full(6, 0.07), np.full(6, 0.11), np.full(6, 0.03), 0.031e6, 0.017e6, 0.042e6)
    return base, replace(base, paper_gains=paper)


@pytest.mark.parametrize("preset", ["full", "no_pbks", "torsion_free", "incremental"])
def test_the_paper_algorithm_picks_its_own_gains_in_every_preset(arm: HPNArm, preset: str) -> None:
    base, params = _distinct_paper_gains()
    ctrl = SoftArmController(arm, params=params, preset=preset, algorithm="paper", jacobian="analytic")
    arm_pid, pra_pid = ctrl.stages.arm.pid, ctrl.stages.pra.pid
    np.testing.assert_array_equal(arm_pid.kp, params.paper_gains.arm_kp)
    np.testing.assert_array_equal(arm_pid.ki, params.paper_gains.arm_ki)
    np.testing.assert_array_equal(arm_pid.kd, params.paper_gains.arm_kd)
    assert (pra_pid.kp, pra_pid.ki, pra_pid.kd) == (0.031e6, 0.017e6, 0.042e6)
    ours = SoftArmController(arm, params=params, preset=preset)  # qpsoft: the gains of arm / pra
    np.testing.assert_array_equal(ours.stages.arm.pid.ki, base.arm_ki)
    assert ours.stages.pra.pid.kp == base.pra_kp


def test_the_model_file_gives_the_paper_algorithm_a_gain_section() -> None:
    p = load_control_params()
    assert p.paper_gains is not None
    assert p.gains("paper") is p.paper_gains
    assert p.for_algorithm("qpsoft") is p
    np.testing.assert_array_equal(p.for_algorithm("paper").arm_ki, p.paper_gains.arm_ki)
    np.testing.assert_array_equal(p.gains("qpsoft").arm_ki, p.arm_ki)


def test_a_gain_set_is_checked_like_the_file() -> None:
    with pytest.raises(InputError, match="shape"):
        GainSet(np.zeros(5), np.zeros(6), np.zeros(6), 0.0, 0.0, 0.0)
    with pytest.raises(InputError, match="pra_kp"):
        GainSet(np.zeros(6), np.zeros(6), np.zeros(6), -1.0, 0.0, 0.0)


def test_paper_gains_round_trip_and_leave_the_qpsoft_gains_untouched(tmp_path) -> None:
    f = tmp_path / "hpn_control.yaml"
    f.write_text(model_path("hpn_control.yaml").read_text())
    chosen = {"arm_kp": 0.1, "arm_ki": 0.05, "arm_kd": 0.05, "pra_kp": 0.05, "pra_ki": 0.005, "pra_kd": 0.0}
    tuning.write_gains(chosen, seed=123, path=f, how="--algorithm paper", algorithm="paper")
    p, base = load_control_params(f), load_control_params()
    assert {k: tuning.current_gains(p, "paper")[k] for k in chosen} == pytest.approx(chosen)
    assert tuning.current_gains(p) == pytest.approx(tuning.current_gains(base))  # qpsoft's as before
    np.testing.assert_array_equal(p.arm_kd, base.arm_kd)
    np.testing.assert_array_equal(p.paper_gains.arm_kd, np.full(6, 0.05))
    assert p.paper_gains.pra_kp == pytest.approx(0.05e6)
    assert p.paper_estimation == base.paper_estimation  # the paper section's other entries kept
    text = f.read_text()
    assert "tune_system_s.py --algorithm paper on tuning seed 123" in text
    # only the six paper entries changed, each on its own line
    changed = [a for a, b in zip(text.splitlines(), model_path("hpn_control.yaml").read_text().splitlines()) if a != b]
    assert len(changed) == 6 and all("tuning seed 123" in line for line in changed)


def test_apply_gains_of_the_paper_algorithm_sets_only_its_section() -> None:
    base = load_control_params()
    p = tuning.apply_gains(base, {"arm_ki": 0.05, "pra_kd": 0.0}, "paper")
    np.testing.assert_array_equal(p.paper_gains.arm_ki, np.full(6, 0.05))
    assert p.paper_gains.pra_kd == 0.0
    np.testing.assert_array_equal(p.arm_ki, base.arm_ki)
    assert p.pra_kd == base.pra_kd
    with pytest.raises(InputError, match="unknown gain"):
        tuning.apply_gains(base, {"pra_rate_ff": 0.3}, "paper")  # a qpsoft aid, not the paper's
