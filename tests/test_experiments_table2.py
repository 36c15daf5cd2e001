"""Table II machinery: metrics on synthetic series, and a short end-to-end run of the protocol."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib import image as plt_image
from matplotlib.colors import to_rgb

from qpsoft import lie
from qpsoft.control.controller import SolverConfig
from qpsoft.errors import InputError
from qpsoft.experiments.common import INITIAL_POSE, controller_arm
from qpsoft.experiments.metrics import mean_std, overshoot, steady_state, threshold_time, trial_metrics
from qpsoft.experiments.output import write_report
from qpsoft.experiments.table2 import (PAPER_TABLE2, Table2Config, markdown_table, run_table2, sample_targets,
                                      table2_report)


def test_overshoot_is_clipped_at_zero_and_measured_from_t0():
    assert overshoot(np.array([10.0, 8.0, 3.0])) == 0.0
    assert overshoot(np.array([10.0, 14.0, 3.0])) == pytest.approx(4.0)


def test_steady_state_averages_the_final_window():
    t = np.arange(0, 30.01, 0.1)
    e = np.where(t > 25.0, 2.0, 100.0)
    assert steady_state(t, e, 5.0) == pytest.approx(2.0)


def test_threshold_time_needs_both_curves_to_enter_and_stay():
    t = np.arange(0, 10.01, 1.0)
    p = np.array([60, 40, 40, 60, 40, 40, 40, 40, 40, 40, 40], float)  # re-enters at t = 4
    r = np.array([20, 5, 5, 5, 5, 5, 12, 5, 5, 5, 5], float)  # leaves again at t = 6
    assert threshold_time(t, p, r, 50.0, 10.0) == pytest.approx(7.0)
    assert threshold_time(t, p * 10, r, 50.0, 10.0) == float("inf")


def test_failure_criteria_at_30_s():
    t = np.arange(0, 30.01, 0.1)
    m = trial_metrics(t, np.full(t.size, 4.0), np.full(t.size, 1.5))
    assert not m.fail_5mm_2deg and m.fail_2mm_1deg
    m = trial_metrics(t, np.full(t.size, 6.0), np.full(t.size, 0.5))
    assert m.fail_5mm_2deg


def test_mean_std_is_the_sample_std():
    m, s = mean_std(np.array([1.0, 2.0, 3.0]))
    assert (m, s) == (pytest.approx(2.0), pytest.approx(1.0))


def test_bad_configs_are_rejected():
    with pytest.raises(InputError):
        Table2Config(n_targets=0)
    with pytest.raises(InputError):
        Table2Config(presets=("full", "nonsense"))
    with pytest.raises(InputError):
        Table2Config(plant="hardware")
    with pytest.raises(InputError):
        Table2Config(seed=-3)
    for bad in (-1, 1.5, True):
        with pytest.raises(InputError, match="start_seed"):
            Table2Config(start_seed=bad)


def test_another_start_seed_settles_the_same_pose_from_another_noise_draw():
    """The start state every trial shares is one settle; ``start_seed`` draws another settle of the
    same robot to the same pose (the protocol's own stays that of ``start_seed`` 0)."""
    from qpsoft.experiments.table2 import settle_initial_state

    a, b = (settle_initial_state(Table2Config(seed=3, settle_s=25.0, start_seed=k)) for k in (0, 1))
    assert a.error_mm < 5.0 and b.error_mm < 5.0  # both at the initial pose
    assert not np.array_equal(a.arm_pressures, b.arm_pressures)  # from different noise: another state


@pytest.fixture(scope="module")
def short_run():
    cfg = Table2Config(n_targets=2, seed=3, presets=("full", "incremental"), regulation_s=6.0, return_s=1.0,
                       settle_s=25.0)
    return run_table2(cfg, workers=1, progress=False)


def test_short_protocol_runs_and_reports_every_trial(short_run, tmp_path):
    res = short_run
    assert len(res.trials) == 4
    s = res.summary()
    for p in ("full", "incremental"):
        assert s[p]["n"] == 2
        assert np.isfinite(s[p]["overshoot_mm"]) and s[p]["steady_mm"][0] >= 0.0
    for tr in res.trials:
        assert tr["t"][0] == 0.0 and tr["t"].size == tr["e_pos_mm"].size == 61
        # regulation makes progress from the initial error on the default plant
        assert tr["e_pos_mm"][-1] < tr["e_pos_mm"][0]
    paths = write_report(table2_report(res), tmp_path)
    doc = json.loads(paths["table2.json"].read_text())
    assert set(doc["ours"]) == {"full", "incremental"} and doc["paper"]["full"]["failures"] == 0
    assert doc["config"]["algorithm"] == "qpsoft"
    assert doc["model_unreachable"] == sum(not r for r in doc["model_reachable"]) and len(doc["model_reachable"]) == 2
    for key in ("failures", "failures_2mm_1deg", "overshoot_mm", "steady_mm", "T_5mm_2deg"):
        assert key in doc["ours"]["full"]
    # the iterations' residuals are reported, not cut silently
    assert len(doc["ours"]["full"]["estimation_residual_max"]) == 2
    header = paths["trials.csv"].read_text().splitlines()[0].split(",")
    assert {"model_reachable", "estimation_residual_max_mm", "ik_residual_final_mm"} <= set(header)
    # the figure as drawn: 7 × 6 in at the report's 120 dpi, with both presets' curves on it
    img = plt_image.imread(paths["fig7b.png"])
    assert img.shape[:2] == (6 * 120, 7 * 120)
    for colour in ("C0", "C1"):  # matplotlib's first two line colours, one per preset
        rgb = np.array(to_rgb(colour))
        assert np.any(np.all(np.abs(img[..., :3] - rgb) < 0.02, axis=-1)), colour
    lines = paths["trials.csv"].read_text().splitlines()
    assert len(lines) == 1 + 4
    assert "8.06" in markdown_table(res)  # the paper's value sits beside ours


def test_results_do_not_depend_on_worker_count(short_run):
    cfg = short_run.config
    again = run_table2(Table2Config(**{**cfg.__dict__, "presets": ("full",)}), workers=2, progress=False)
    a = {tr["target"]: tr["e_pos_mm"] for tr in short_run.by_preset("full")}
    b = {tr["target"]: tr["e_pos_mm"] for tr in again.by_preset("full")}
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


# Table II of the paper as printed (position rows: overshoot, steady state mean ± std, T_50mm/10°,
# T_5mm/2°, failures; orientation rows below each), stated once and parsed here
PAPER_TEXT = """
Full framework      8.06   0.59 ± 0.52   5.0   12.0  0/30   0.39  0.22 ± 0.29
w/o PBKS          211.51   0.71 ± 0.36   3.7   12.3  0/30   7.71  0.19 ± 0.13
Torsion-free model 44.08  24.55 ± 35.62 10.2   > 30 16/30   6.50  4.99 ± 8.27
Incremental control 20.27  6.15 ± 5.26  16.7   > 30 13/30   8.66  2.22 ± 2.16
"""
PAPER_ROWS = {"Full framework": "full", "w/o PBKS": "no_pbks", "Torsion-free model": "torsion_free",
              "Incremental control": "incremental"}


def parse_paper_row(line: str) -> tuple[str, dict]:
    name = next(n for n in PAPER_ROWS if line.startswith(n))
    tok = line[len(name):].replace("> 30", "inf").replace("±", " ").split()
    ov_mm, s_mm, sd_mm, t1, t2, fails, ov_deg, s_deg, sd_deg = tok
    return PAPER_ROWS[name], {
        "overshoot_mm": float(ov_mm), "overshoot_deg": float(ov_deg), "steady_mm": (float(s_mm), float(sd_mm)),
        "steady_deg": (float(s_deg), float(sd_deg)), "T_50mm_10deg": float(t1), "T_5mm_2deg": float(t2),
        "failures": int(fails.split("/")[0])}


def test_paper_values_are_the_published_table():
    printed = dict(parse_paper_row(line) for line in PAPER_TEXT.strip().splitlines())
    assert printed == PAPER_TABLE2  # every entry of the transcription, not a few spot checks
    assert Table2Config().n_targets == 30  # the "/30" of the failure column is the protocol's size
    assert SolverConfig().ik.startswith("qp:")


# ----------------------------------------------------------------------------- targets from the plant
def test_targets_come_from_the_plant_and_model_unreachable_ones_are_counted_not_removed(monkeypatch):
    """A controller model that reaches nothing removes no target: every one is counted instead."""
    from qpsoft.control import planning

    cfg = Table2Config(n_targets=3, seed=4)
    real = planning.plan_target(controller_arm(), lie.pose_from_user(INITIAL_POSE), restarts=0)

    def nothing_reachable(arm, T_goal, **kw):
        return planning.TargetPlan(False, T_goal, real.T_nearest, real.q, 99.0, 9.0)

    monkeypatch.setattr(planning, "plan_target", nothing_reachable)
    targets = sample_targets(cfg)
    assert len(targets.poses) == 3 and targets.model_unreachable == 3
    T0 = lie.pose_from_user(INITIAL_POSE)
    for T in targets.poses:
        assert np.linalg.norm(T[:3, 3] - T0[:3, 3]) * 1e3 >= cfg.min_distance_mm
    monkeypatch.undo()
    again = sample_targets(cfg)  # the same plant poses, whatever the model says
    for a, b in zip(again.poses, targets.poses):
        np.testing.assert_array_equal(a, b)
    assert len(again.model_reachable) == 3


def test_the_paper_algorithm_takes_no_solver_options():
    assert Table2Config(algorithm="paper").algorithm == "paper"
    with pytest.raises(InputError, match="algorithm 'paper' fixes every solver"):
        Table2Config(algorithm="paper", solvers=SolverConfig(ik="pinv"))
    with pytest.raises(InputError, match="algorithm"):
        Table2Config(algorithm="fastest")
