"""System A measurement gate, safe state and cycle deadline (qpsoft/control/aerial/gate.py, controller.py).

Each rejection reason is driven by a crafted frame and holds the last command; the jump bounds accept
a frame just inside and reject one just outside; N consecutive rejects enter the safe state (the
hover command), K consistent frames leave it; the deadline overrun is counted through a fake clock
(no timed assert); the gate's physical bounds are checked against the robot file; a short soak on
the default plant with 20 % corrupted frames uses none of them and keeps every command in range.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from bench_scripts import load_script

from qpsoft.control.aerial import AerialController, AerialReference, load_aerial_gate_settings
from qpsoft.control.aerial.gate import AerialGate, parse_measurement
from qpsoft.errors import InputError
from qpsoft.experiments.aerial_sim import simulate
from qpsoft.interface import AerialMeasurement
from qpsoft.lie import exp_so3
from qpsoft.params import ModelReader, model_path
from qpsoft.sim.aerial_plant import AerialPlant
from qpsoft.sim.imperfections import Imperfections

P0 = np.array([0.0, 0.0, 1.5])
SETTINGS = load_aerial_gate_settings()


@pytest.fixture(scope="module")
def plant() -> AerialPlant:
    return AerialPlant.from_yaml(imperfections=Imperfections.none())


def _hover(c: AerialController) -> AerialReference:
    return AerialReference.hover(P0, np.eye(3), P0 + c.mount.p_D + c.mount.R_D @ c.params.nominal_point)


def _fly(c: AerialController, plant: AerialPlant, ref: AerialReference, n: int) -> AerialMeasurement:
    """``n`` clean closed-loop cycles; returns the last measurement the controller used."""
    m = plant.measure()
    for _ in range(n):
        m = plant.measure()
        cmd, st = c.step(m, ref)
        assert st.measurement_ok, st.messages
        plant.command(cmd)
        plant.advance(c.params.dt)
    return m


@pytest.fixture()
def flying(plant: AerialPlant):
    """A controller after 40 clean cycles of hover, the plant one period later: (controller, ref,
    last used frame, next clean frame)."""
    c = AerialController.from_yaml()
    ref = _hover(c)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(5))
    c.reset(plant.measure())
    last = _fly(c, plant, ref, 40)
    return c, ref, last, plant.measure()


def _t(m: AerialMeasurement, dt: float) -> AerialMeasurement:
    return dataclasses.replace(m, t=m.t + dt)


CRAFTED = {
    "non_numeric": lambda last, m, c: dataclasses.replace(m, p=np.array(["0", "0", "1.5"])),
    "wrong_shape": lambda last, m, c: dataclasses.replace(m, q=np.zeros(4)),
    "time_not_finite": lambda last, m, c: dataclasses.replace(m, t=float("nan")),
    "non_finite": lambda last, m, c: dataclasses.replace(m, accel=np.array([0.0, np.inf, 9.8])),
    "not_a_rotation": lambda last, m, c: dataclasses.replace(m, R=1.05 * m.R),
    "reflection": lambda last, m, c: dataclasses.replace(m, R=m.R @ np.diag([1.0, -1.0, 1.0])),
    "servo_outside_range": lambda last, m, c: dataclasses.replace(m, q=np.array([c.delta.q_max + 0.5, *m.q[1:]])),
    "servo_rate": lambda last, m, c: dataclasses.replace(m, qd=np.array([0.0, 0.0, 50.0])),
    "stale_frame": lambda last, m, c: last,
    "time_backwards": lambda last, m, c: _t(last, -0.01),
    "time_jump": lambda last, m, c: _t(m, 1.0),
    "jump_position": lambda last, m, c: dataclasses.replace(m, p=m.p + [0.05, 0.0, 0.0]),
    "jump_velocity": lambda last, m, c: dataclasses.replace(m, v=m.v + [0.0, 1.0, 0.0]),
    "jump_attitude": lambda last, m, c: dataclasses.replace(m, R=m.R @ exp_so3([0.0, 0.0, 0.2])),
    "jump_rate": lambda last, m, c: dataclasses.replace(m, gyro=m.gyro + [15.0, 0.0, 0.0]),
    "jump_servo": lambda last, m, c: dataclasses.replace(m, q=m.q + [0.0, 0.3, 0.0]),
}


@pytest.mark.parametrize("reason", sorted(CRAFTED))
def test_each_rejection_reason_holds_the_last_command(flying, reason: str) -> None:
    c, ref, last, m = flying
    held = c._last
    cmd, st = c.step(CRAFTED[reason](last, m, c), ref)
    assert st.measurement_rejected == reason, st.messages
    assert st.held and not st.measurement_ok and not st.ok and not st.safe_state
    assert f"measurement_rejected:{reason}" in st.flags()
    assert cmd is held  # the very command of the last accepted frame
    np.testing.assert_array_equal(st.q_ref, held.q_ref)
    cmd2, st2 = c.step(_t(m, c.params.dt), ref)  # one reject does not lock out: the next clean frame is used
    assert st2.measurement_ok and not st2.measurement_rejected and cmd2 is not held


def test_other_non_numeric_fields_are_rejected_by_name(flying) -> None:
    c, ref, last, m = flying
    for bad in (dataclasses.replace(m, t="0.5"), dataclasses.replace(m, t=True),
                dataclasses.replace(m, q=np.array([True, False, True])), dataclasses.replace(m, R=[[1.0, 0.0], [0.0]]),
                dataclasses.replace(m, gyro=None), SimpleNamespace(t=m.t, p=m.p)):
        cmd, st = c.step(bad, ref)
        assert st.measurement_rejected == "non_numeric" and st.held, st.messages
    assert parse_measurement(m)[0] == ""


def test_jump_bounds_accept_just_inside_and_reject_just_outside(flying) -> None:
    """The bound is the physical one of the settings, not a looser or tighter one."""
    c, ref, last, m = flying
    s = SETTINGS
    dt = m.t - last.t
    slack = s.noise_pos + 0.5 * s.max_base_acceleration * dt * dt  # [m] around p + v dt
    predicted = last.p + last.v * dt
    e = np.array([1.0, 0.0, 0.0])
    gate = c.gate
    inside = dataclasses.replace(m, p=predicted + 0.98 * slack * e, v=last.v, gyro=last.gyro, q=last.q, R=last.R)
    outside = dataclasses.replace(inside, p=predicted + 1.02 * slack * e)
    for frame, expected in ((outside, "jump_position"), (inside, "")):
        probe = AerialGate(s, gate.servo_range)
        assert probe.check(last).reason == ""
        assert probe.check(frame).reason == expected


def test_first_frame_rejected_raises_and_counts_nothing(plant: AerialPlant) -> None:
    c = AerialController.from_yaml()
    ref = _hover(c)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(1))
    m = plant.measure()
    for _ in range(SETTINGS.reject_limit + 1):
        with pytest.raises(InputError, match="first measurement.*reflection"):
            c.step(dataclasses.replace(m, R=-m.R), ref)
    assert c.gate.rejects == 0 and not c.gate.safe_state
    with pytest.raises(InputError, match="reset needs a usable measurement"):
        c.reset(dataclasses.replace(m, t=float("nan")))
    cmd, st = c.step(m, ref)
    assert st.measurement_ok


def test_safe_state_after_n_rejects_hover_command_and_recovery(flying, plant: AerialPlant, monkeypatch) -> None:
    c, ref, last, m = flying
    restarts: list[float] = []
    estimator_reset = c.estimator.reset
    monkeypatch.setattr(c.estimator, "reset", lambda meas: (restarts.append(meas.t), estimator_reset(meas)))
    N, K = SETTINGS.reject_limit, SETTINGS.recover_frames
    held = c._last
    c.pid.integral = 0.3 * c.pid.bound * np.array([1.0, -1.0, 0.5, 0.2, -0.4, 1.0])  # a settled loop's offsets
    integral = c.pid.integral.copy()
    for k in range(1, N + 1):
        bad = dataclasses.replace(m, p=m.p + [0.3, 0.0, 0.0])
        cmd, st = c.step(bad, ref)
        assert st.measurement_rejected == "jump_position"
        if k < N:
            assert not st.safe_state and cmd is held
        plant.command(cmd)
        plant.advance(c.params.dt)
        m = plant.measure()
    # the N-th reject: the safe state, the hover command
    assert st.safe_state and "safe_state" in st.flags()
    np.testing.assert_array_equal(cmd.q_ref, c.q_nominal)
    R = c.gate.last.meas.R
    a_hold = c.pid.ki * c.pid.integral
    expected = (c.base.inverse_dynamics(R, np.zeros(3), a_hold[:3], a_hold[3:], c.gravity)
                - c.coupling.static(R, c.q_nominal))
    np.testing.assert_allclose(st.u_B, expected)
    realised = c.omav.wrench(cmd.tilt, cmd.rotor_speed)
    np.testing.assert_allclose(realised, expected, atol=1e-6)
    # with the integral's share removed, the hover force is the whole vehicle's weight: 4.1 kg airframe
    # and 0.72 kg arm assembly (independent of the model's mass split)
    weight = (4.1 + 0.72) * c.gravity
    lift = R @ realised[:3] - c.base.mass * a_hold[:3]
    np.testing.assert_allclose(lift, [0.0, 0.0, weight], atol=0.02 * weight)
    safe_cmd = cmd
    # the safe state lasts through further rejects and through K - 1 consistent frames
    cmd, st = c.step(dataclasses.replace(m, R=-m.R), ref)
    assert st.safe_state and st.measurement_rejected == "reflection" and cmd is safe_cmd
    for k in range(K):
        plant.command(cmd)
        plant.advance(c.params.dt)
        m = plant.measure()
        cmd, st = c.step(m, ref)
        if k < K - 1:
            assert st.safe_state and st.measurement_rejected == "recovering" and cmd is safe_cmd
    assert st.recovered and st.measurement_ok and not st.safe_state and not st.measurement_rejected
    assert cmd is not safe_cmd and c.gate.rejects == 0
    assert restarts == [m.t]  # the estimator restarted once, at the recovering frame
    assert np.allclose(c.pid.integral, integral, atol=1e-2)  # kept (one more period integrated)
    plant.command(cmd)
    plant.advance(c.params.dt)
    cmd, st = c.step(plant.measure(), ref)
    assert st.measurement_ok and not st.recovered


def test_whole_body_safe_state_and_recovery(plant: AerialPlant) -> None:
    c = AerialController.from_yaml(scheme="whole_body")
    ref = _hover(c)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(6))
    c.reset(plant.measure())
    m = _fly(c, plant, ref, 20)
    for _ in range(SETTINGS.reject_limit):
        m = _t(m, c.params.dt)
        cmd, st = c.step(dataclasses.replace(m, R=m.R @ np.diag([-1.0, 1.0, 1.0])), ref)
    assert st.safe_state and st.measurement_rejected == "reflection"
    np.testing.assert_array_equal(cmd.q_ref, c.q_nominal)
    R = c.gate.last.meas.R
    a_hold = c.pid.ki * c.pid.integral
    expected = (c.base.inverse_dynamics(R, np.zeros(3), a_hold[:3], a_hold[3:], c.gravity)
                - c.coupling.static(R, c.q_nominal))
    np.testing.assert_allclose(c.omav.wrench(cmd.tilt, cmd.rotor_speed), expected, atol=1e-6)
    c.whole_body.q_cmd = c.q_nominal + 0.1  # a stale servo reference the recovery must replace
    for _ in range(SETTINGS.recover_frames):
        plant.command(cmd)
        plant.advance(c.params.dt)
        cmd, st = c.step(plant.measure(), ref)
    assert st.recovered and st.measurement_ok
    # the whole-body servo reference restarted at the held target (one QP step from it)
    assert np.max(np.abs(cmd.q_ref - c.q_nominal)) < 0.02


def test_a_corrupt_frame_restarts_the_recovery_chain(flying, plant: AerialPlant) -> None:
    c, ref, last, m = flying
    K = SETTINGS.recover_frames
    for _ in range(SETTINGS.reject_limit):
        cmd, st = c.step(dataclasses.replace(m, t=float("nan")), ref)
    assert st.safe_state
    seq = []
    for k in range(K + 1):
        plant.command(cmd)
        plant.advance(c.params.dt)
        m = plant.measure()
        frame = dataclasses.replace(m, q=m.q + [0.6, 0.0, 0.0]) if k == K - 2 else m  # the chain's frame before last
        cmd, st = c.step(frame, ref)
        seq.append(st.measurement_rejected)
    # K - 2 consistent, one jumped (restarts the chain: it cannot follow the one before), then 2 more
    assert seq[:K] == ["recovering"] * K and st.safe_state == (K > 2), seq
    while st.safe_state:
        plant.command(cmd)
        plant.advance(c.params.dt)
        cmd, st = c.step(plant.measure(), ref)
    assert st.recovered


def test_deadline_overrun_flagged_counted_and_kept_out_of_the_flags(plant: AerialPlant, monkeypatch) -> None:
    clock = SimpleNamespace(now=0.0)

    def fake_perf_counter() -> float:  # every call 10 ms later: each step takes 2 periods
        clock.now += 0.01
        return clock.now

    monkeypatch.setattr("qpsoft.control.aerial.controller.perf_counter", fake_perf_counter)
    c = AerialController.from_yaml()
    ref = _hover(c)
    r = simulate(plant, c, lambda t: ref, 0.1, np.random.default_rng(2))
    n = len(r.t)
    assert n == 20 and r.overrun.all() and np.allclose(r.cycle_time_s, 0.01)
    counts = r.gate_counts()
    assert counts["deadline_overruns"] == n and counts["frames_rejected"] == 0
    assert counts["cycle_time_max_ms"] == pytest.approx(10.0)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(2))
    c.reset(plant.measure())
    cmd, st = c.step(plant.measure(), ref)
    assert st.deadline_overrun and st.flags() == "" and st.ok


def test_cube_outputs_count_overruns_and_rejections(monkeypatch) -> None:
    from qpsoft.experiments.aerial_cube import CubeConfig, cube_report, run_cube

    ticks = iter(np.arange(0.0, 1e4, 0.006))  # every clock read 6 ms later: each step overruns the 5 ms period
    monkeypatch.setattr("qpsoft.control.aerial.controller.perf_counter", lambda: float(next(ticks)))
    res = run_cube(CubeConfig(edge_times_s=(0.5,), n_edges=1, variants=(("position", "none"),)), progress=False)
    row = res["rows"][0]
    r = next(iter(res["runs"].values()))
    assert row["deadline_overruns"] == len(r.t) and row["frames_rejected"] == 0 and row["safe_state_steps"] == 0
    report = cube_report(res)
    header = list(report.tables["cube.csv"].header)
    assert {"deadline_overruns", "frames_rejected", "safe_state_steps", "cycle_time_max_ms"} <= set(header)
    assert "Measurement gate: 0 frames rejected, 0 steps in the safe state" in report.markdown["cube.md"]
    assert str(len(r.t)) not in report.markdown["cube.md"].split("Measurement gate")[1]  # wall time stays out of it


def test_gate_bounds_cover_the_physical_limits_of_the_robot_file() -> None:
    """The acceleration bounds must not be below what the rotors can give the vehicle (so no real
    motion is rejected); the servo bound must be above the servo's no-load speed."""
    c = AerialController.from_yaml()
    op = c.omav.params
    robot = ModelReader(model_path("delta_omav.yaml"))
    f = op.unit_thrust_max  # [N] per unit; each unit's force points anywhere in its tilt plane
    mass = c.base.mass + robot.scalar("masses.paper_moving_kg")  # airframe, delta base and moving arm
    assert SETTINGS.max_base_acceleration >= 6 * f / mass + c.gravity
    # unit k at r_k = L (cos ψ, sin ψ, 0): ±f along z gives L f (|sin ψ|, |cos ψ|) about x, y;
    # the tangential force L f about z
    tau = f * op.arm_length * np.array([np.abs(np.sin(op.yaw)).sum(), np.abs(np.cos(op.yaw)).sum(), 6.0])
    assert SETTINGS.max_base_angular_acceleration >= np.max(tau / np.diag(c.base.inertia))
    assert SETTINGS.max_servo_rate >= robot.scalar("servo.no_load_speed_rad_s")
    assert SETTINGS.reject_limit * c.params.dt <= SETTINGS.jump_horizon


# ----------------------------------------------------------------------------- soak
def _soak_module():
    return load_script("soak_aerial")


@pytest.mark.slow
def test_soak_uses_no_corrupted_frame_and_keeps_every_command_in_range() -> None:
    soak = _soak_module()
    res = soak.soak(cycles=3000, seed=4, rate=0.2)
    assert res.cycles == 3000 and res.diverged_at is None
    n_bad = sum(res.corrupted.values())
    assert 0.18 * res.cycles <= n_bad <= 0.3 * res.cycles
    assert set(res.corrupted) == set(soak.CLASSES), res.corrupted  # every class drawn
    assert sum(res.corrupted_used.values()) == 0, res.corrupted_used
    assert res.out_of_range == 0
    assert sum(res.rejected.values()) >= n_bad
    assert res.safe_states >= 1 and res.recoveries >= res.safe_states - 1  # the last may outlast the run
