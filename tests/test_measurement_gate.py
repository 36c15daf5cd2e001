"""The System S measurement gate, its safe state and the cycle deadline (issue 11).

Every class of corrupted frame is rejected with a flag naming why and the last command held; a run
of rejects enters the safe state, which consistent frames end (no lock-out) and isolated outliers
never do; every step is timed against the control period; a short soak on the default plant uses
no corrupted frame and sends no command out of range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from bench_scripts import load_script

import qpsoft.control.controller as controller_mod
from qpsoft import lie
from qpsoft.control import SoftArmController
from qpsoft.control.runner import run_closed_loop
from qpsoft.control.stages.gate import LOST, MeasurementGate, load_gate_settings
from qpsoft.interface import Measurement
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim import make_plant

SETTINGS = load_gate_settings()
STROKE = HPNArm.from_yaml().params.pra.stroke
T_START = lie.pose_from_user([0, 450, 300, -90, 0, 0])
THETA = math.radians(20.0)


def frame(t: float, T: np.ndarray = T_START, theta: float = THETA, valid: bool = True) -> Measurement:
    return Measurement(t, np.array(T, dtype=float), theta, valid)


def shifted(dx_m: float) -> np.ndarray:
    T = T_START.copy()
    T[0, 3] += dx_m
    return T


def fresh_gate() -> MeasurementGate:
    gate = MeasurementGate(SETTINGS, STROKE)
    assert gate.check(frame(0.0)).reason == ""
    return gate


def bad_frames() -> dict[str, Measurement]:
    """One frame per rejection class, all at t = 0.1 s after a good frame at t = 0."""
    mirrored, last_row, sheared = T_START.copy(), T_START.copy(), T_START.copy()
    mirrored[:3, :3] = mirrored[:3, :3] @ np.diag([1.0, -1.0, 1.0])
    last_row[3] = [0.0, 0.0, 0.1, 1.0]
    sheared[:3, :3] = sheared[:3, :3] @ (np.eye(3) + 0.05 * np.triu(np.ones((3, 3)), 1))
    return {
        "reflection": frame(0.1, mirrored), "bad_last_row": frame(0.1, last_row),
        "not_a_rotation": frame(0.1, sheared), "wrong_shape": Measurement(0.1, T_START[:3], THETA, True),
        "theta_outside_stroke": frame(0.1, theta=STROKE[1] + math.radians(30.0)),
        "time_not_finite": frame(float("nan")), "stale_frame": frame(0.0), "time_backwards": frame(-0.1),
        "jump_position": frame(0.1, shifted(0.5)),
        "jump_orientation": frame(0.1, T_START @ lie.transform(lie.rot_x(math.radians(60.0)))),
    }


@pytest.mark.parametrize("reason", list(bad_frames()))
def test_each_corruption_class_is_rejected_by_name(reason: str) -> None:
    assert fresh_gate().check(bad_frames()[reason]).reason == reason


@pytest.mark.parametrize("m", [Measurement("0.1", T_START, THETA, True), Measurement(0.1, T_START.astype(str), THETA, True),
                               Measurement(0.1, T_START, "0.3", True), Measurement(0.1, [[1.0, 2.0], [3.0]], THETA, True),
                               Measurement(0.1, T_START, None, True), Measurement(True, T_START, THETA, True),
                               Measurement(0.1, T_START, THETA, np.ones(2)), object()])
def test_non_numeric_fields_are_rejected_not_raised(m: object) -> None:
    assert fresh_gate().check(m).reason == "non_numeric"


@pytest.mark.parametrize("m", [frame(0.1, valid=False), frame(0.1, np.full((4, 4), np.nan), float("nan"), False),
                               frame(0.1, theta=float("nan")), frame(0.1, np.where(np.eye(4) > 0, np.inf, 0.0))])
def test_dropouts_are_lost_not_rejected(m: Measurement) -> None:
    gate = fresh_gate()
    assert gate.check(m).reason == LOST and gate.rejects == 0


def test_motion_within_the_physical_bound_passes() -> None:
    """A PRA roll moves the end effector fast in the world but not in the arm frame; noise-sized
    changes and the largest allowed arm motion in one period pass."""
    gate = fresh_gate()
    roll = math.radians(30.0)  # 300 deg/s at 0.1 s, below the PRA rate bound
    T_rolled = lie.transform(lie.rot_z(roll)) @ T_START
    assert gate.check(frame(0.1, T_rolled, THETA + roll)).reason == ""
    step = 0.9 * (SETTINGS.noise_pos + SETTINGS.max_ee_speed * 0.1)
    T_moved = T_rolled.copy()
    T_moved[:3, 3] += lie.rot_z(THETA + roll) @ [0.0, 0.0, step]
    assert gate.check(frame(0.2, T_moved, THETA + roll)).reason == ""
    # θ_rot alone jumping by 40° moves the arm-frame pose: not physical
    assert gate.check(frame(0.3, T_moved, THETA + roll + math.radians(40.0))).reason.startswith("jump_")


def test_a_real_move_is_reacquired_through_the_safe_state() -> None:
    """No lock-out: the arm really moved 0.5 m; the gate rejects, enters the safe state after
    ``reject_limit`` rejects and accepts the new pose after ``recover_frames`` consistent frames."""
    gate = fresh_gate()
    N, M = SETTINGS.reject_limit, SETTINGS.recover_frames
    verdicts = [gate.check(frame(0.1 * (k + 1), shifted(0.5))) for k in range(N + M)]
    assert [v.reason for v in verdicts[:N]] == ["jump_position"] * N
    assert [v.safe_state for v in verdicts[:N]] == [False] * (N - 1) + [True]
    assert [v.reason for v in verdicts[N:]] == ["recovering"] * (M - 1) + [""]
    assert verdicts[-1].recovered and not gate.safe_state and gate.last is not None
    assert gate.check(frame(0.1 * (N + M + 1), shifted(0.5))).reason == ""


def test_isolated_outliers_never_end_the_safe_state() -> None:
    gate = fresh_gate()
    for k in range(SETTINGS.reject_limit):
        gate.check(frame(0.1 * (k + 1), shifted(0.5)))
    assert gate.safe_state
    for k in range(40):  # the true pose and a 0.5 m outlier alternating: never consistent
        v = gate.check(frame(1.0 + 0.1 * k, shifted(0.5 * (k % 2))))
        assert v.frame is None and v.safe_state
    # a dropout does not break a run of consistent frames; a rejected frame does
    for k, m in enumerate([frame(6.0), frame(6.1, valid=False), frame(6.2), bad_frames()["reflection"], frame(6.3)]):
        assert gate.check(m).frame is None, k
    assert gate.check(frame(6.4)).frame is None and gate.check(frame(6.5)).recovered


# ----------------------------------------------------------------------------- in the controller
@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def started(arm: HPNArm) -> tuple[SoftArmController, object]:
    plant = make_plant("nominal")
    plant.reset(None, None, THETA)
    ctrl = SoftArmController(arm)
    ctrl.reset(plant.truth().arm_commands_Pa, plant.truth().pra_commands_Pa)
    ctrl.set_goal(T_START)
    return ctrl, plant


def advance(ctrl: SoftArmController, plant, cmd) -> None:
    plant.command(cmd.arm_pressures, cmd.pra_pressures)
    plant.advance(ctrl.params.period)


def test_rejected_frames_hold_the_command_then_safe_state_then_recovery(arm: HPNArm) -> None:
    ctrl, plant = started(arm)
    cmd = ctrl.step(plant.measure())
    assert not (cmd.status.measurement_lost or cmd.status.measurement_rejected or cmd.status.safe_state)
    advance(ctrl, plant, cmd)
    held = cmd
    N, M = SETTINGS.reject_limit, SETTINGS.recover_frames
    for k in range(N + M - 1):
        m = plant.measure()
        T = np.array(m.T_world_ee)
        T[:3, :3] = T[:3, :3] @ np.diag([-1.0, 1.0, 1.0])
        bad = ctrl.step(Measurement(m.t, T, m.theta_rot, True)) if k < N else ctrl.step(m)
        st = bad.status
        np.testing.assert_array_equal(bad.arm_pressures, held.arm_pressures)
        np.testing.assert_array_equal(bad.pra_pressures, held.pra_pressures)
        assert not st.measurement_lost and "hold_last_command" in st.flags() and not st.nominal
        assert st.measurement_rejected == ("reflection" if k < N else "recovering")
        assert st.safe_state == (k >= N - 1) and ("safe_state" in st.flags()) == st.safe_state
        advance(ctrl, plant, bad)
    back = ctrl.step(plant.measure()).status
    assert not back.safe_state and "safe_state_recovered" in back.flags() and back.timings
    assert ctrl.q_est is not None


def test_reset_forgets_the_frames_a_restarted_plant_repeats(arm: HPNArm) -> None:
    ctrl, plant = started(arm)
    m = plant.measure()
    assert not ctrl.step(m).status.measurement_rejected
    assert ctrl.step(m).status.measurement_rejected == "stale_frame"
    ctrl.reset(plant.truth().arm_commands_Pa, plant.truth().pra_commands_Pa)
    ctrl.set_goal(T_START)
    assert not ctrl.step(m).status.measurement_rejected
    assert ctrl.measurement_ok(m) and not ctrl.measurement_ok(bad_frames()["reflection"])


def test_every_step_is_timed_against_the_period(arm: HPNArm, monkeypatch: pytest.MonkeyPatch) -> None:
    ctrl, plant = started(arm)
    st = ctrl.step(plant.measure()).status
    assert 0.0 < st.cycle_time_s and st.deadline_overrun == (st.cycle_time_s > ctrl.params.period)
    assert "deadline" not in st.flags()  # machine-dependent: kept out of the data-only flags
    plant.advance(ctrl.params.period)
    # a clock on which every reading is 1 s later: every cycle overruns, and the trace counts them
    class SlowClock:
        def __init__(self) -> None:
            self.now = 0.0

        def perf_counter(self) -> float:
            self.now += 1.0
            return self.now

    monkeypatch.setattr(controller_mod, "time", SlowClock())
    tr = run_closed_loop(ctrl, plant, T_START, 3 * ctrl.params.period)
    assert tr.deadline_overrun.tolist() == [True] * 3 and tr.overruns == 3


# ----------------------------------------------------------------------------- soak (smoke)
def _soak_module():
    return load_script("soak_control")


@pytest.mark.slow
def test_soak_smoke_uses_no_corrupted_frame_and_stays_in_range() -> None:
    soak = _soak_module()
    res = soak.soak(cycles=100, seed=3, rate=0.4)
    assert res.cycles == 100
    assert sum(res.corrupted.values()) >= 25 and len(res.corrupted) >= 8, res.corrupted
    assert sum(res.corrupted_used.values()) == 0, res.corrupted_used
    assert res.out_of_range == 0
    assert sum(res.rejected.values()) >= sum(res.corrupted.values()) - res.corrupted["dropout"] - \
        res.corrupted["time_repeated"]
