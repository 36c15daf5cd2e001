"""System S experiments beyond Table II (Fig. 8–11): geometry, plans, and short closed-loop runs.

The closed-loop tests are smoke versions of the protocols (one trial, seconds of simulated time)
that assert behaviour: errors finite and shrinking, the roll reached, the blocked torque rising
with the command and matching the PRA's rating minus friction, roll plans inside the stroke.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.errors import InputError
from qpsoft.experiments import fig8, fig9_roll, roll
from qpsoft.experiments import fig10_blocked_torque as bt
from qpsoft.experiments import fig11_tasks as tasks
from qpsoft.experiments.common import INITIAL_POSE, InitialState, parallel_map, settle_at
from qpsoft.experiments.common import controller_arm as _arm
from qpsoft.sim.hpn_plant import load_plant_params

T0 = lie.pose_from_user(INITIAL_POSE)


@pytest.fixture(scope="module")
def start() -> InitialState:
    """The settled initial pose every smoke run starts from (as in Table II)."""
    return settle_at(T0, [0, 999_999], settle_s=40.0)  # the Table II start of seed 0


# ----------------------------------------------------------------------------- geometry and plans
def test_fig8_target_is_200_mm_and_60_deg_of_roll_from_the_start():
    T = fig8.fig8_target()
    _, deg = lie.error_norms(lie.pose_error(T0, T))
    assert np.linalg.norm(T[:3, 3] - T0[:3, 3]) * 1e3 == pytest.approx(200.0)
    assert deg == pytest.approx(60.0, abs=1e-6)
    assert roll.roll_and_tilt(T0, T) == pytest.approx((60.0, 0.0), abs=1e-6)


@pytest.mark.parametrize("phi", [-170.0, -45.0, 0.0, 30.0, 179.0])
def test_roll_and_tilt_split_a_roll_from_a_tilt(phi: float):
    assert roll.roll_and_tilt(T0, roll.rolled(T0, phi)) == pytest.approx((phi, 0.0), abs=1e-9)
    tilted = T0 @ lie.transform(lie.rot_x(np.radians(7.0)) @ lie.rot_z(np.radians(phi)))
    r, tilt = roll.roll_and_tilt(T0, tilted)
    assert tilt == pytest.approx(7.0, abs=1e-9)
    assert abs(r - phi) < 1.0  # a small swing barely changes the twist


@pytest.mark.parametrize("beta", [0.0, 45.0, 90.0, 135.0])
def test_deflection_poses_have_the_requested_tool_axis_angle(beta: float):
    T = bt.deflection_pose(beta)
    assert np.degrees(np.arccos(np.clip(T[2, 2], -1, 1))) == pytest.approx(beta, abs=0.5)
    assert T[1, 3] >= -1e-6  # the tool tilts towards +y, away from the -y phase cut


def test_the_180_deg_sweep_fits_one_pra_stroke_and_a_longer_one_is_refused():
    plan = roll.check_roll_fits(T0, -90.0, 90.0)
    lo, hi = _arm().params.pra.stroke
    assert len(plan.strokes) == 1
    move = plan.moves[0]
    assert lo <= move.theta_from <= hi and lo <= move.theta_to <= hi
    # one stroke carries the whole PRA roll the sweep needs, in the sweep's direction
    assert move.kind == "stroke" and move.tool_roll == pytest.approx(plan.total_roll)
    assert move.theta_to - move.theta_from == pytest.approx(plan.total_roll, abs=1e-12)
    assert 0.0 < plan.total_roll < hi - lo
    # 358° of tool roll at this pose needs the PRA past its stops (the arm gives ~80° beyond the 270° stroke)
    with pytest.raises(InputError, match="theta_rot"):
        roll.check_roll_fits(T0, -179.0, 179.0)


def test_lightbulb_plan_is_at_least_three_strokes_inside_the_pra_stroke():
    cfg = tasks.TaskConfig()
    plan, (lo, hi) = tasks.plan_bulb(cfg, T0)
    strokes = plan.strokes
    assert len(strokes) >= 3
    assert sum(np.degrees(s.tool_roll) for s in strokes) == pytest.approx(cfg.lightbulb.bulb_total_deg)
    kinds = [m.kind for m in plan.moves]
    assert all(a != b for a, b in itertools.pairwise(kinds))  # strokes and resets alternate
    pra_lo, pra_hi = np.degrees(_arm().params.pra.stroke)
    for s in strokes:  # every stroke's PRA path (model IK) stays the margin inside the end stops
        assert lo <= np.degrees(s.theta_from) <= hi and lo <= np.degrees(s.theta_to) <= hi
        th = np.degrees(roll.pra_path(T0, np.degrees(s.theta_from), np.degrees(s.theta_to), 10.0))
        assert th.min() >= pra_lo + cfg.lightbulb.pra_margin_deg - 6.0 and th.max() <= pra_hi - cfg.lightbulb.pra_margin_deg + 6.0


def test_bad_configurations_are_rejected():
    with pytest.raises(InputError):
        fig8.Fig8Config(n_trials=0)
    with pytest.raises(InputError):
        fig8.Fig8Config(payloads_kg=(2.0,))
    with pytest.raises(InputError):
        fig9_roll.RollConfig(step_deg=120.0)
    with pytest.raises(InputError):
        bt.BlockedConfig(t_read_s=5.0)  # shorter than the 10 s roll command
    with pytest.raises(InputError):
        bt.deflection_pose(200.0)
    with pytest.raises(InputError):
        tasks.run_tasks(tasks.TaskConfig(), ("juggling",), workers=1, progress=False)


# ----------------------------------------------------------------------------- closed loop (smoke)
def test_fig8_trials_are_identical_whatever_the_number_of_workers(start):
    cfg = fig8.Fig8Config(n_trials=2, presets=("full",), payloads_kg=(0.0,), duration_s=2.0, eval_s=2.0)
    tasks_ = [(cfg, start, "full", 0.0, i) for i in range(2)]
    serial = parallel_map(fig8.run_trial, tasks_, workers=1, progress=False)
    pooled = parallel_map(fig8.run_trial, tasks_, workers=2, progress=False)
    for a, b in zip(serial, pooled):
        assert np.array_equal(a["e_pos_mm"], b["e_pos_mm"]) and np.array_equal(a["e_rot_deg"], b["e_rot_deg"])
    assert not np.array_equal(serial[0]["e_pos_mm"], serial[1]["e_pos_mm"])  # different noise seeds


def test_fig8_full_framework_closes_the_200_mm_gap(start):
    cfg = fig8.Fig8Config(n_trials=1, presets=("full",), payloads_kg=(0.0,), duration_s=10.0, eval_s=10.0)
    r = fig8.run_trial((cfg, start, "full", 0.0, 0))
    assert np.all(np.isfinite(r["e_pos_mm"])) and np.all(np.isfinite(r["e_rot_deg"]))
    assert r["e_pos_mm"][0] == pytest.approx(200.0, abs=5.0) and r["e_rot_deg"][0] == pytest.approx(60.0, abs=2.0)
    assert r["final_mm"] < 10.0 and r["final_deg"] < 2.0


def test_roll_sweep_reaches_the_roll_and_holds_the_other_dofs(start):
    cfg = fig9_roll.RollConfig(phi_from_deg=0.0, phi_to_deg=24.0, rate_deg_s=6.0, hold_s=8.0, n_trials=1)
    r = fig9_roll.run_roll_trial((cfg, start, 0))
    tr = r["trace"]
    assert np.all(np.isfinite(tr.e_pos_mm)) and np.all(np.isfinite(tr.e_tilt_deg))
    assert r["roll_achieved_deg"] == pytest.approx(24.0, abs=2.0)
    assert r["mean_pos_mm"] < 60.0 and r["mean_tilt_deg"] < 10.0  # transients while the PRA breaks free
    assert tr.e_pos_mm[-1] < 5.0 and abs(tr.e_roll_deg[-1]) < 2.0
    # the time-indexed goal moves on every cycle by rate · period (step_deg = 0)
    assert np.all(np.diff(tr.phi_ref_deg) >= 0)
    assert np.max(np.diff(tr.phi_ref_deg)) <= cfg.rate_deg_s * 0.1 + 1e-9


def test_pra_only_blocked_torque_is_the_rating_minus_friction_at_beta_0(start):
    cfg = bt.BlockedConfig(roll_deg=30.0, rate_deg_s=6.0, t_read_s=8.0, settle_s=40.0)
    r = bt.run_blocked_trial((cfg, start, 0.0, cfg.extension_a, "pra_only", 0))
    pra = load_plant_params().pra
    rating = pra.displacement * (_arm().params.pra.p_max - 0.0)
    assert r["tau_pra_at_read"] == pytest.approx(rating, rel=1e-3)  # the PRA is at saturation
    assert rating - pra.breakaway_friction - 0.05 <= r["tau_at_read"] <= rating + 0.05
    k = np.searchsorted(r["t"], 2.0)
    assert 0.0 < r["tau"][k] < r["tau_at_read"]  # rises with the PRA command


def test_blocked_torque_of_the_full_framework_rises_with_the_roll_command(start):
    cfg = bt.BlockedConfig(roll_deg=30.0, rate_deg_s=6.0, t_read_s=8.0, settle_s=40.0)
    r = bt.run_blocked_trial((cfg, start, 90.0, cfg.extension_a, "full", 0))
    mm, deg = r["lock_error"]
    assert mm < 5.0 and deg < 2.0  # the posture was established before locking (the 5 mm / 2° criterion)
    t, tau = r["t"], r["tau"]
    assert np.all(np.isfinite(tau))
    assert abs(tau[0]) < 0.5  # nothing commanded yet
    early, late = tau[np.searchsorted(t, 2.0)], r["tau_at_read"]
    assert late > early > 0.0 and late > 2.0


def test_door_handle_turns_in_place_against_its_spring():
    cfg = tasks.TaskConfig(door=tasks.DoorTask(turn_deg=18.0, pull_mm=10.0), rate_deg_s=6.0, hold_s=8.0, settle_s=40.0)
    d = tasks.run_door(cfg)
    assert d["roll_reached_deg"] == pytest.approx(18.0, abs=2.0)
    assert d["spring_torque_held_Nm"] == pytest.approx(cfg.door.door_spring_Nm_per_rad * np.radians(18.0), rel=0.15)
    assert d["hold_pos_mm"] < 5.0 and np.isfinite(d["turn_mean_pos_mm"])
    assert d["pull_final_mm"] < 5.0 and d["pull_roll_deg"] == pytest.approx(18.0, abs=3.0)


def test_pouring_carries_the_payload_and_rolls_holding_position():
    cfg = tasks.TaskConfig(pouring=tasks.PouringTask(translate_mm=100.0, translate_s=10.0, pour_deg=18.0), rate_deg_s=6.0,
                           hold_s=8.0, settle_s=40.0)
    p = tasks.run_pouring(cfg)
    assert p["move_initial_mm"] == pytest.approx(100.0, abs=5.0)
    assert p["move_final_mm"] < p["move_initial_mm"] / 10
    assert p["pour_roll_reached_deg"] == pytest.approx(18.0, abs=2.0)
    assert p["pour_final_pos_mm"] < 5.0 and np.isfinite(p["pour_mean_pos_mm"])


def test_straight_locked_arm_transmits_the_pra_torque_once_slip_release_is_off(start):
    """At β = 0 only the PRA can roll the tool: with the controller's slip release off its PID winds
    up against the lock until the transmitted torque is the PRA's rating less friction."""
    cfg = bt.BlockedConfig(roll_deg=30.0, rate_deg_s=6.0, t_read_s=10.0, settle_s=40.0, slip_release=False)
    r = bt.run_blocked_trial((cfg, start, 0.0, cfg.extension_a, "full", 0))
    pra = load_plant_params().pra
    rating = pra.displacement * _arm().params.pra.p_max
    assert r["lock_error"] == (0.0, 0.0)
    # measured 7.02 N m at the read (rating 7.5 less 0.40 breakaway less the locked arm's twist load)
    assert rating - pra.breakaway_friction - 0.1 <= r["tau_at_read"] <= rating + 0.05
    assert np.all(np.diff(r["tau"][: np.searchsorted(r["t"], 5.0)]) > -0.3)  # winds up, no release drops


def test_a_lost_blocked_trial_is_reported_and_left_out_of_the_means() -> None:
    cfg = bt.BlockedConfig(betas_deg=(90.0,), n_trials=2)
    t = np.linspace(0.0, cfg.t_read_s, 5)

    def trial(i: int, lost: str | None) -> dict:
        tau = np.full(5, 2.0 + i)
        return {"beta_deg": 90.0, "extension": cfg.extension_b, "mode": "torsion_free", "trial": i, "t": t[:3] if lost else t,
                "tau": tau[:3] if lost else tau, "theta_deg": t, "tau_pra": tau, "tau_at_read": float("nan") if lost else tau[-1],
                "tau_pra_at_read": 0.0, "tau_late_std": 0.1, "lock_error": (0.5, 0.1), "equilibrium_lost": lost}

    res = bt.BlockedResult(cfg, [trial(0, None), trial(1, "arm equilibrium not found")])
    b = res.summary()["b"]["torsion_free"]
    assert b["n"] == 1 and b["mean_Nm"] == 2.0 and len(res.lost()) == 1
    assert "1 trial(s) lost before the read time" in bt.markdown_fig10(res)
