"""The rotor-bounded arm progress of PBKS (beyond Alg. 1 of seed 000, qpsoft algorithm only): the
arm's phase reference φ_d advances at most the rotor's measured share of the move plus a margin;
Alg. 1's k_min progress returns only after a stall timeout (no deadlock); off (margin 0) it is Alg. 1
as published, and the ``paper`` algorithm never has it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController
from qpsoft.control.params import load_control_params
from qpsoft.control.pbks import PBKS
from qpsoft.errors import InputError
from qpsoft.experiments.tuning import apply_gains, current_gains
from qpsoft.robots.hpn import HPNArm

THETA_G = np.radians(90.0)  # the goal's PRA angle [rad]; the move starts at θ = 0


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def bent(arm: HPNArm, alpha: float) -> np.ndarray:
    """An arm configuration bent toward the phase α [rad] (every segment alike)."""
    return arm.q_arm_from_inputs(np.tile([1.2e5 * np.cos(alpha), 1.2e5 * np.sin(alpha), 1.5e5], 4))


def shares(arm: HPNArm, margin: float, rotor_deg: list[float], timeout: int = 20) -> list[float]:
    """φ_d's share (φ_d − φ_0) / (φ_g − φ_0) of the arm's move after each cycle, the arm held at its
    start and the rotor measured at ``rotor_deg`` [deg] each cycle (the move: θ 0 → 90°)."""
    s = replace(load_control_params().pbks, progress_margin=margin, stall_timeout=timeout)
    pbks = PBKS(arm, s)
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    pbks.reset(q_n, 0.0)
    phi_0 = pbks.state.phi_n
    phi_g = lie.unwrap_to(arm.phase(q_g), phi_0)
    out = []
    for th in rotor_deg:
        r = pbks.step(q_g, THETA_G, q_n, np.radians(th))
        out.append((r.phi_d - phi_0) / (phi_g - phi_0))
    return out


def test_off_it_is_alg1_with_k_min_progress(arm: HPNArm) -> None:
    k_min = load_control_params().pbks.k_min
    got = shares(arm, 0.0, [0.0] * 10)
    # a stuck rotor: k_rot = k_min, φ_d covers 1 − (1 − k_min)^i of the way (Alg. 1 step 4)
    np.testing.assert_allclose(got, [1.0 - (1.0 - k_min) ** (i + 1) for i in range(10)], atol=1e-12)


def test_a_stuck_rotor_holds_the_arm_within_the_margin(arm: HPNArm) -> None:
    got = shares(arm, 0.02, [0.0] * 10)
    assert max(got) == pytest.approx(0.02, abs=1e-12)  # k_min alone would be at 26 % after 10 cycles
    assert all(b >= a - 1e-12 for a, b in zip(got, got[1:]))  # never moved back


def test_the_arm_follows_the_rotors_measured_progress(arm: HPNArm) -> None:
    # the rotor breaks free to a third of its move and sticks there
    got = shares(arm, 0.05, [0.0, 0.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0])
    assert got[1] <= 0.05 + 1e-12
    assert max(got) == pytest.approx(1.0 / 3.0 + 0.05, abs=1e-9)  # its share plus the margin, no more
    assert got[-1] > 0.3  # and the arm did follow it


def test_a_blocked_rotor_releases_the_bound_after_the_timeout(arm: HPNArm) -> None:
    k_min = load_control_params().pbks.k_min
    got = shares(arm, 0.02, [0.0] * 12, timeout=5)
    assert max(got[:4]) <= 0.02 + 1e-12  # held while the rotor may still break free
    # then Alg. 1's k_min progress from where it was held: no deadlock
    assert got[-1] > 0.02 + 5 * k_min * (1.0 - got[-1])
    assert all(b > a for a, b in zip(got[5:], got[6:]))


def test_a_move_without_a_pra_share_is_not_bounded(arm: HPNArm) -> None:
    s = replace(load_control_params().pbks, progress_margin=0.02)
    bounded, alg1 = PBKS(arm, s), PBKS(arm, replace(s, progress_margin=0.0))
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    for p in (bounded, alg1):
        p.reset(q_n, 0.0)
    for _ in range(5):  # θ_g = θ_0: nothing for the arm to wait for
        assert bounded.step(q_g, 0.0, q_n, 0.0).phi_d == alg1.step(q_g, 0.0, q_n, 0.0).phi_d


def test_the_setting_is_read_checked_and_tunable() -> None:
    params = load_control_params()
    assert params.pbks.stall_timeout >= 1
    with pytest.raises(InputError, match="progress_margin"):
        replace(params.pbks, progress_margin=1.5)
    p = apply_gains(params, {"pbks_progress_margin": 0.03, "pbks_stall_timeout": 30.0})
    assert (p.pbks.progress_margin, p.pbks.stall_timeout) == (0.03, 30)
    assert current_gains(p)["pbks_progress_margin"] == pytest.approx(0.03)


def test_the_paper_algorithm_has_no_bound(arm: HPNArm) -> None:
    params = apply_gains(load_control_params(), {"pbks_progress_margin": 0.05})
    assert params.for_algorithm("paper").pbks.progress_margin == 0.0
    assert params.for_algorithm("qpsoft").pbks.progress_margin == 0.05
    paper = SoftArmController(arm, params=params, algorithm="paper", jacobian="analytic")
    assert paper.pbks is not None and paper.pbks.s.progress_margin == 0.0
    assert SoftArmController(arm, params=params).pbks.s.progress_margin == 0.05


def test_a_moving_goal_is_tracked_without_the_bound(arm: HPNArm) -> None:
    """A time-indexed reference (the Fig. 9 roll) moves the goal every cycle: the controller's
    move_goal tells the synchronizer, and PBKS drops the bound until the next new goal."""
    from types import SimpleNamespace

    from qpsoft.control.stages import StepStatus
    from qpsoft.control.stages.global_ik import Goal
    from qpsoft.control.stages.sync import PBKSSynchronizer

    s = replace(load_control_params().pbks, progress_margin=0.02)
    sync = PBKSSynchronizer(arm, PBKS(arm, s))
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    goal = Goal(np.concatenate([[THETA_G], q_g]), THETA_G)

    def cycle(fresh: bool, T_goal: np.ndarray) -> None:
        cyc = SimpleNamespace(goal_fresh=fresh, q_est=q_n, theta_n=0.0, T_goal=T_goal, status=StepStatus(t=0.0))
        sync.targets(cyc, goal)

    T = np.eye(4)
    cycle(True, T)
    cycle(False, T)  # the same goal: regulation, bounded
    assert not sync.pbks.moving_goal
    moved = T.copy()
    moved[0, 3] = 1e-3
    sync.follow_moving_goal()  # what SoftArmController.move_goal does
    cycle(False, moved)
    assert sync.pbks.moving_goal
    assert shares(arm, 0.0, [0.0] * 3) == pytest.approx(moving_shares(arm, 0.02, 3))
    cycle(True, moved)  # a new goal: bounded again
    assert not sync.pbks.moving_goal

    from qpsoft.control import SoftArmController

    ctrl = SoftArmController(arm, replace(load_control_params(), pbks=s), preset="full")
    ctrl.set_goal(np.eye(4))
    ctrl.move_goal(moved)
    assert ctrl.stages.sync.pbks.moving_goal  # move_goal reaches PBKS


def moving_shares(arm: HPNArm, margin: float, n: int) -> list[float]:
    """:func:`shares` with the rotor stuck and the goal following a moving reference."""
    pbks = PBKS(arm, replace(load_control_params().pbks, progress_margin=margin))
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    pbks.reset(q_n, 0.0)
    pbks.follow_moving_goal()
    phi_0 = pbks.state.phi_n
    phi_g = lie.unwrap_to(arm.phase(q_g), phi_0)
    return [(pbks.step(q_g, THETA_G, q_n, 0.0).phi_d - phi_0) / (phi_g - phi_0) for _ in range(n)]


def test_a_blocked_rotor_is_judged_across_goals(arm: HPNArm) -> None:
    """A new goal every few cycles (Fig. 10's discretised roll) does not restart the stall evidence
    while the rotor stays where it was: the bound is lifted after the timeout all the same."""
    s = replace(load_control_params().pbks, progress_margin=0.02, stall_timeout=5)
    pbks = PBKS(arm, s)
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    got = []
    for k in range(12):
        if k % 3 == 0:
            pbks.reset(q_n, 0.0)  # a new goal, the rotor still at 0
        phi_0 = pbks.state.phi_0
        phi_g = lie.unwrap_to(arm.phase(q_g), phi_0)
        got.append((pbks.step(q_g, THETA_G, q_n, 0.0).phi_d - phi_0) / (phi_g - phi_0))
    assert max(got[:4]) <= 0.02 + 1e-12  # held while the rotor may still break free
    assert got[-1] > 0.05  # then lifted, though no goal lasted the timeout


def test_a_rotor_that_moves_restarts_the_stall_evidence(arm: HPNArm) -> None:
    s = replace(load_control_params().pbks, progress_margin=0.02, stall_timeout=5)
    pbks = PBKS(arm, s)
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    pbks.reset(q_n, 0.0)
    for _ in range(4):
        pbks.step(q_g, THETA_G, q_n, 0.0)
    assert not pbks.rotor_blocked(np.radians(10.0))  # it moved: still again from here
    assert pbks.watch.still == 0 and pbks.watch.theta == pytest.approx(np.radians(10.0))


def creeping_shares(arm: HPNArm, creep_deg: float | None, n: int = 12,
                    lag_deg: float = 0.0) -> tuple[list[float], list[float]]:
    """φ_d's share of the arm's move and the rotor's measured share after each cycle (margin 0.02,
    timeout 5 cycles, the arm held at its start): the rotor creeps ``creep_deg`` [deg] a cycle
    whatever its reference, or (``None``) comes within ``lag_deg`` [deg] of the reference its PID
    followed (the last θ_d)."""
    s = replace(load_control_params().pbks, progress_margin=0.02, stall_timeout=5)
    pbks = PBKS(arm, s)
    q_n, q_g = bent(arm, 0.2), bent(arm, 1.4)
    pbks.reset(q_n, 0.0)
    phi_0 = pbks.state.phi_0
    phi_g = lie.unwrap_to(arm.phase(q_g), phi_0)
    theta, arm_share, rotor_share = 0.0, [], []
    for _ in range(n):
        theta = theta + np.radians(creep_deg) if creep_deg is not None else pbks.state.theta_d - np.radians(lag_deg)
        arm_share.append((pbks.step(q_g, THETA_G, q_n, theta).phi_d - phi_0) / (phi_g - phi_0))
        rotor_share.append(theta / THETA_G)
    return arm_share, rotor_share


def test_a_creeping_rotor_that_cannot_follow_releases_the_bound(arm: HPNArm) -> None:
    """A rotor held by an external constraint (Fig. 10's locked end) that still creeps (0.2° a
    cycle: more than ε_θ every few cycles, so it is never still for the timeout) while its tracking
    error θ_d − θ_n grew over the timeout by more than it moved: the bound is lifted all the same."""
    got, rotor = creeping_shares(arm, 0.2)
    assert all(a <= r + 0.02 + 1e-12 for a, r in zip(got[:5], rotor[:5]))  # held while it may follow
    assert got[-1] > rotor[-1] + 0.05  # then Alg. 1's k_min progress


@pytest.mark.parametrize("lag_deg", [0.0, 1.0])
def test_a_rotor_that_follows_its_reference_keeps_the_bound(arm: HPNArm, lag_deg: float) -> None:
    """Also with a steady lag above ε_θ (its error does not shrink, but it moves far more than it)."""
    got, rotor = creeping_shares(arm, None, lag_deg=lag_deg)
    assert all(a <= max(r, 0.0) + 0.02 + 1e-12 for a, r in zip(got, rotor))  # the share is clipped at 0
    assert rotor[-1] > 0.2  # it did move with its reference


def test_the_rotors_reference_keeps_the_margin_ahead_of_the_rotor(arm: HPNArm) -> None:
    """The other half of the bound: θ_d's share of its move is at least the rotor's measured share
    plus the margin (step 4 alone advances θ_d only with the arm's progress, which mirrors the
    rotor's while the arm is held to it, so both references would crawl)."""
    margin = 0.05
    s = replace(load_control_params().pbks, progress_margin=margin)
    bounded, alg1 = PBKS(arm, s), PBKS(arm, replace(s, progress_margin=0.0))
    q_0, q_g = bent(arm, 0.2), bent(arm, 1.4)
    for p in (bounded, alg1):
        p.reset(q_0, 0.0)
    rotor = np.radians(30.0)  # the rotor has made a third of its move, the arm none of its own
    b = bounded.step(q_g, THETA_G, q_0, rotor)
    a = alg1.step(q_g, THETA_G, q_0, rotor)
    assert b.theta_d / THETA_G == pytest.approx(1.0 / 3.0 + margin, abs=1e-12)
    assert a.theta_d < b.theta_d  # step 4 alone: k_arm = k_min
    done = bounded.step(q_g, THETA_G, q_0, THETA_G)
    assert done.theta_d == pytest.approx(THETA_G, abs=1e-12)  # never beyond the goal


def test_an_arm_already_past_the_bound_is_held_not_sent_back(arm: HPNArm) -> None:
    """The bound pauses the arm's phase progress, it does not reverse it (Alg. 1's κ rules out
    reverse updates too): an arm measured beyond the rotor's share (a model that misreads its own
    twist as bending, the torsion-free ablation) gets φ_d at its measured phase, not behind it."""
    s = replace(load_control_params().pbks, progress_margin=0.02)
    pbks = PBKS(arm, s)
    q_0, q_past, q_g = bent(arm, 0.2), bent(arm, 0.25), bent(arm, 1.4)
    pbks.reset(q_0, 0.0)
    phi_0 = pbks.state.phi_0
    phi_g = lie.unwrap_to(arm.phase(q_g), phi_0)
    first = pbks.step(q_g, THETA_G, q_0, 0.0)
    assert (first.phi_d - phi_0) / (phi_g - phi_0) == pytest.approx(0.02, abs=1e-12)  # held at the margin
    # the rotor still stuck; the arm measured past the bound (4 % of its move), step 4 further on
    r = pbks.step(q_g, THETA_G, q_past, 0.0)
    phi_past = lie.unwrap_to(arm.phase(q_past), phi_0)
    assert 0.02 < (phi_past - phi_0) / (phi_g - phi_0) < (r.phi_d - phi_0) / (phi_g - phi_0) + 1e-9
    assert r.phi_d == pytest.approx(phi_past, abs=1e-9)


def test_the_bound_ships_on_with_the_hand_off_that_bends_the_roll(arm: HPNArm) -> None:
    # the roll tuning chose the margin (0.01) with the hand-off's bending (a handed-off roll the arm
    # closes) and its resumption after a time-indexed motion; the paper algorithm has neither
    params = load_control_params()
    assert params.pbks.progress_margin > 0.0
    assert params.pra_handoff_bending == 1.0 and params.pra_handoff_resume == 1.0
    handoff = SoftArmController(arm, params=params).stages.pra.handoff
    assert handoff is not None and handoff.bending and handoff.resume
    paper = SoftArmController(arm, params=params, algorithm="paper", jacobian="analytic")
    assert paper.stages.pra.handoff is None and paper.pbks.s.progress_margin == 0.0
