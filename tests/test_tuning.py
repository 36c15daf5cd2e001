"""The tuning protocol: coordinate search, the gains' file round trip, and seed separation."""

import numpy as np
import pytest

from qpsoft.control.params import load_control_params
from qpsoft.errors import InputError
from qpsoft.experiments import tuning


def test_coordinate_search_finds_the_grid_minimum_of_a_separable_cost():
    target = {"a": 0.3, "b": 2.0}
    cost = lambda c: (0, abs(c["a"] - target["a"]) + abs(c["b"] - target["b"]), 0.0)  # noqa: E731
    best, s, hist = tuning.coordinate_search(cost, {"a": 0.0, "b": 0.0}, {"a": (0.1, 0.3, 0.5), "b": (1.0, 2.0)})
    assert best == target and s[1] == 0.0
    assert len(hist) == len({tuple(sorted(c.items())) for c, _ in hist})  # each candidate evaluated once


def test_failures_dominate_the_score():
    good = [{"fail": False, "t_inside_s": 20.0, "steady_mm": 1.0}]
    bad = [{"fail": True, "t_inside_s": 1.0, "steady_mm": 0.1}]
    assert tuning.score(good) < tuning.score(bad)


def test_gains_round_trip_through_the_model_file(tmp_path):
    from qpsoft.params import model_path

    f = tmp_path / "hpn_control.yaml"
    f.write_text(model_path("hpn_control.yaml").read_text())
    chosen = {"pra_kp": 0.1, "pra_ki": 0.02, "pra_kd": 0.0, "arm_kp": 0.3, "arm_ki": 0.5}
    tuning.write_gains(chosen, seed=123, path=f)
    p = load_control_params(f)
    current = tuning.current_gains(p)
    assert {k: current[k] for k in chosen} == pytest.approx(chosen)
    assert {k: v for k, v in current.items() if k not in chosen} == pytest.approx(
        {k: v for k, v in tuning.current_gains(load_control_params()).items() if k not in chosen})
    assert np.all(p.arm_ki == 0.5)
    assert "tuning seed 123" in f.read_text()
    # everything else is untouched
    base = load_control_params()
    assert p.period == base.period and p.pra_handoff == base.pra_handoff


def test_apply_gains_converts_units_and_rejects_unknown_names():
    p = tuning.apply_gains(load_control_params(), {"pra_kp": 0.05})
    assert p.pra_kp == pytest.approx(0.05e6)
    with pytest.raises(InputError, match="unknown gain"):
        tuning.apply_gains(load_control_params(), {"kp": 1.0})


def test_tuning_refuses_an_evaluation_seed():
    with pytest.raises(InputError, match="evaluation seed"):
        tuning.tune(n_targets=1, seed=tuning.EVALUATION_SEEDS[0])


def test_gate_bounds_follow_the_true_motion_of_a_short_run(tmp_path):
    """Peak rates from a real closed-loop run are positive and finite; the bounds scale with the
    margin; the written file loads and carries them."""
    from qpsoft.control.stages.gate import load_gate_settings
    from qpsoft.experiments import gate_bounds
    from qpsoft.params import model_path

    res = gate_bounds.derive_gate_bounds(n_targets=1, presets=("full",), algorithms=("qpsoft",), duration_s=2.0,
                                         margin=2.0, workers=1, progress=False)
    for k, v in res["peak"].items():
        assert 0.0 < v < 1e4, k
        assert res["bounds"][k] == pytest.approx(2.0 * v)
    f = tmp_path / "hpn_control.yaml"
    f.write_text(model_path("hpn_control.yaml").read_text())
    gate_bounds.write_gate_bounds(res, f)
    g = load_gate_settings(f)
    assert g.max_ee_speed == pytest.approx(float(f"{res['bounds']['ee_speed']:.3g}"))
    assert "tuning-seed-100" in f.read_text()
    with pytest.raises(InputError, match="evaluation seed"):
        gate_bounds.derive_gate_bounds(n_targets=1, seed=0)


def test_the_paper_search_tunes_the_pseudoinverse_metric_and_checks_its_start():
    assert "pinv_length_scale" in tuning.PAPER_GRID and "pinv_length_scale" not in tuning.DEFAULT_GRID
    assert tuning.current_gains(load_control_params(), "paper")["pinv_length_scale"] == pytest.approx(
        load_control_params().paper_pinv_length_scale)
    with pytest.raises(InputError, match="not tunable"):
        tuning.tune(1, ("full",), ("paper",), 5.0, gains="paper", start={"pra_rate_ff": 0.3})


def test_the_roll_tuning_scores_fig8_for_every_preset_pbks_synchronises():
    from qpsoft.control.presets import get_preset

    assert tuning.ROLL_FIG8_PRESETS[0] == "full"  # the first is the one reported as the Fig. 8 overshoot
    assert "torsion_free" in tuning.ROLL_FIG8_PRESETS
    assert all(get_preset(p).sync.variant == "pbks" for p in tuning.ROLL_FIG8_PRESETS)
    assert set(tuning.ROLL_GRID["pbks_progress_margin"]) >= {0.0, 0.01}
