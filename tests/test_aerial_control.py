"""System A control (seed 001, Sec. III): servo laws, base inverse dynamics, estimation, closed loop."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from qpsoft.control.aerial import (
    AerialController,
    AerialControlParams,
    AerialReference,
    LowPass,
    base_reference_for_ee,
    pose_errors,
    project_to_workspace,
    relative_ee_motion,
    servo_position_targets,
    servo_velocity_commands,
)
from qpsoft.errors import InputError, ModelFileError, UnknownSolverError, UnreachableError
from qpsoft.experiments.aerial_sim import simulate
from qpsoft.experiments.trajectories import CubeTrajectory
from qpsoft.lie import exp_so3, log_so3, rot_y
from qpsoft.robots.aerial_dynamics import ArmDynamics
from qpsoft.interface import AerialMeasurement
from qpsoft.sim.aerial_plant import AerialPlant
from qpsoft.sim.imperfections import Imperfections

P0 = np.array([0.0, 0.0, 1.5])


@pytest.fixture(scope="module")
def plant() -> AerialPlant:
    """The ideal vehicle: these are the controller's own checks (the imperfect vehicle flies in
    test_aerial_whole_body.py and the experiments)."""
    return AerialPlant.from_yaml(imperfections=Imperfections.none())


@pytest.fixture(scope="module")
def ctl() -> AerialController:
    return AerialController.from_yaml()


def _hover_ref(c: AerialController, R: np.ndarray | None = None) -> AerialReference:
    R = np.eye(3) if R is None else R
    z = np.zeros(3)
    p_E = P0 + R @ (c.mount.p_D + c.mount.R_D @ c.params.nominal_point)
    return base_reference_for_ee(c.mount, c.params.nominal_point, p_E, z, z, R, z, z)


# ----------------------------------------------------------------------------- Eq. (6)-(8)
def _moving_base(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A base pose with consistent world velocity and body rate (constant body rate w0)."""
    w0 = np.array([0.3, -0.5, 0.2])
    p = P0 + np.array([0.2 * np.sin(t), 0.1 * t, -0.05 * np.cos(2 * t)])
    v = np.array([0.2 * np.cos(t), 0.1, 0.1 * np.sin(2 * t)])
    return p, exp_so3(w0 * t), v, w0


def _ee_path(t: float, c: AerialController) -> tuple[np.ndarray, np.ndarray]:
    p_B, R, _, _ = _moving_base(0.0)
    base = p_B + R @ (c.mount.p_D + c.mount.R_D @ c.params.nominal_point)
    return base + 0.03 * np.array([np.sin(3 * t), np.cos(2 * t), np.sin(t)]), \
        0.03 * np.array([3 * np.cos(3 * t), -2 * np.sin(2 * t), np.cos(t)])


@pytest.mark.parametrize("t", [0.0, 0.1, 0.25])
def test_velocity_mode_matches_differentiated_position_targets(ctl: AerialController, t: float) -> None:
    h = 1e-5

    def q_star(tt: float) -> np.ndarray:
        p_B, R, _, _ = _moving_base(tt)
        return servo_position_targets(ctl.delta, ctl.mount, p_B, R, _ee_path(tt, ctl)[0])

    fd = (q_star(t + h) - q_star(t - h)) / (2 * h)
    _, R, v, w = _moving_base(t)
    q = q_star(t)
    qd = servo_velocity_commands(ctl.delta, ctl.mount, R, v, w, q, q, _ee_path(t, ctl)[1], ctl.params.kp_velocity)
    np.testing.assert_allclose(qd, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    # the outer P loop of Eq. (7) adds K_P (q* − q) exactly
    off = np.array([0.01, -0.02, 0.005])
    qd2 = servo_velocity_commands(ctl.delta, ctl.mount, R, v, w, q - off, q, _ee_path(t, ctl)[1], ctl.params.kp_velocity)
    J_E = ctl.mount.ee_jacobian(ctl.delta, R, q - off)
    v_EB = _ee_path(t, ctl)[1] - J_E[:, :3] @ v - J_E[:, 3:6] @ w
    np.testing.assert_allclose(qd2, np.linalg.solve(J_E[:, 6:], v_EB) + ctl.params.kp_velocity * off, atol=1e-12)


def test_position_targets_place_the_ee(ctl: AerialController) -> None:
    p_B, R, _, _ = _moving_base(0.3)
    target = _ee_path(0.3, ctl)[0]
    q = servo_position_targets(ctl.delta, ctl.mount, p_B, R, target)
    np.testing.assert_allclose(ctl.mount.ee_position(ctl.delta, p_B, R, q), target, atol=1e-12)
    with pytest.raises(UnreachableError):
        servo_position_targets(ctl.delta, ctl.mount, p_B, R, target + [0.0, 0.0, -2.0])


def test_projection_stays_inside_and_on_the_segment(ctl: AerialController) -> None:
    inside = ctl.params.nominal_point
    far = inside + np.array([0.4, 0.0, 0.0])
    q, used, ok = project_to_workspace(ctl.delta, far, inside)
    assert not ok
    assert ctl.delta.margins(q).minimum() >= 0.0
    np.testing.assert_allclose(ctl.delta.fk(q), used, atol=1e-9)
    assert np.linalg.norm(np.cross(used - inside, far - inside)) < 1e-9
    assert 0.02 < np.linalg.norm(used - inside) < 0.4
    _, used2, ok2 = project_to_workspace(ctl.delta, inside + 0.01, inside)
    assert ok2 and np.allclose(used2, inside + 0.01)


def test_relative_motion_is_the_derivative_of_the_relative_position(ctl: AerialController) -> None:
    def ref(t: float) -> AerialReference:
        w = np.array([0.0, 0.8 * np.cos(t), 0.0])
        dw = np.array([0.0, -0.8 * np.sin(t), 0.0])
        p_E = P0 + np.array([0.1 * np.sin(2 * t), 0.0, 0.05 * t * t])
        v_E = np.array([0.2 * np.cos(2 * t), 0.0, 0.1 * t])
        a_E = np.array([-0.4 * np.sin(2 * t), 0.0, 0.1])
        r = base_reference_for_ee(ctl.mount, ctl.params.nominal_point, P0, np.zeros(3), np.zeros(3),
                                  rot_y(0.8 * np.sin(t)), w, dw)
        return AerialReference(p_E, v_E, a_E, r.p_B, r.v_B, r.a_B, r.R_B, w, dw)

    t, h = 0.4, 1e-5
    p_m, p_0, p_p = (relative_ee_motion(ctl.mount, ref(t + k * h))[0] for k in (-1, 0, 1))
    _, v, a = relative_ee_motion(ctl.mount, ref(t))
    np.testing.assert_allclose(v, (p_p - p_m) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(a, (p_p - 2 * p_0 + p_m) / h ** 2, atol=1e-3)
    # the base reference built for the EE keeps it at the nominal point
    z = np.zeros(3)
    r = base_reference_for_ee(ctl.mount, ctl.params.nominal_point, P0, z, z, rot_y(0.7), [0, 0.3, 0], [0, 0.1, 0])
    p, v, a = relative_ee_motion(ctl.mount, r)
    np.testing.assert_allclose(p, ctl.params.nominal_point, atol=1e-12)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)


# ----------------------------------------------------------------------------- Eq. (10)-(13)
def test_attitude_error_restores(ctl: AerialController) -> None:
    ref = _hover_ref(ctl)
    R = exp_so3([0.0, 0.05, 0.0])  # pitched nose-down by 0.05 rad relative to the level reference
    e, de = pose_errors(ref.p_B + [0.01, 0.0, 0.0], R, np.array([0.0, 0.0, 0.2]), np.zeros(3), ref)
    np.testing.assert_allclose(e[:3], [-0.01, 0.0, 0.0])
    assert e[4] == pytest.approx(-np.sin(0.05), rel=1e-9)  # points back to the reference
    np.testing.assert_allclose(de[:3], [0.0, 0.0, -0.2])


@pytest.mark.parametrize("attitude", [np.zeros(3), np.array([0.0, 0.7, 0.0]), np.array([0.5, -0.3, 1.0])])
def test_inverse_dynamics_minus_delta_is_the_plant_hover_load(plant: AerialPlant, ctl: AerialController,
                                                               attitude: np.ndarray) -> None:
    R = exp_so3(attitude)
    q = ctl.q_nominal + [0.1, -0.05, 0.02]
    comp = ArmDynamics(ctl.delta, ctl.mount, ctl.arm.inertia, "complete")
    z = np.zeros(3)
    delta = comp.wrench(R.T @ [0, 0, 9.81], z, z, q, z, z)[0]
    u = ctl.base.inverse_dynamics(R, z, z, z, 9.81) - delta  # Eq. (10) at rest
    np.testing.assert_allclose(u, plant.static_loads(R, q)[0], atol=1e-9)
    # and M_B is the plant's base inertia
    assert ctl.base.mass == pytest.approx(plant.base_mass)
    np.testing.assert_allclose(ctl.base.inertia, plant.base_inertia)


def test_low_pass_gain_and_delay() -> None:
    lp = LowPass(10.0, 200.0, 1)
    lp.reset(np.array([1.0]))
    y = [lp(np.array([1.0]))[0] for _ in range(10)]
    np.testing.assert_allclose(y, 1.0, atol=1e-12)  # unit DC gain from a steady start
    t = np.arange(400) / 200.0
    for f, lo, hi in ((1.0, 0.98, 1.01), (10.0, 0.65, 0.76), (60.0, 0.0, 0.1)):
        lp.reset(np.zeros(1))
        out = np.array([lp(np.array([np.sin(2 * np.pi * f * tk)]))[0] for tk in t])
        gain = np.abs(out[200:]).max()
        assert lo <= gain <= hi, (f, gain)
    assert 0.0 < lp.phase_delay(2.0, 200.0) < lp.phase_delay(0.5, 200.0) + 0.01


# ----------------------------------------------------------------------------- bad input
def test_bad_settings_raise_typed_errors(tmp_path) -> None:
    with pytest.raises(InputError):
        AerialController.from_yaml(arm_mode="wobble")
    for kw in ({"compensation": "magic"}, {"allocation": "lp"}, {"allocation": "qp"}, {"allocation": "nlp:ipopt"},
               {"arm_model": "rough"}, {"accel_cutoff_hz": 150.0}, {"kp": np.ones(5)}, {"kd": -np.ones(6)},
               {"nominal_point": [0.0, np.nan, 0.2]}):
        with pytest.raises(InputError):
            AerialControlParams.from_yaml(**kw)
    with pytest.raises(InputError, match="base allocation must be 'pinv' or 'qp:<solver>'"):
        AerialControlParams.from_yaml(allocation="nlp:ipopt")
    with pytest.raises(UnknownSolverError):
        AerialControlParams.from_yaml(allocation="qp:no_such_solver")
    assert AerialControlParams.from_yaml().allocation == "qp:daqp"
    from qpsoft.params import model_path

    text = model_path("delta_omav_control.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("kd_position_s:", "kd_position_sec:"))
    with pytest.raises(ModelFileError, match="base.kd_position_s"):
        AerialControlParams.from_yaml(bad)
    bad.write_text(text.replace("mode: measured", "mode: psychic"))
    with pytest.raises(ModelFileError, match="compensation"):
        AerialControlParams.from_yaml(bad)
    bad.write_text(text.replace('method: "qp:daqp"', "method: qp"))
    with pytest.raises(ModelFileError, match="base allocation"):
        AerialControlParams.from_yaml(bad)


def test_bad_measurements_and_references(plant: AerialPlant) -> None:
    c = AerialController.from_yaml()
    rng = np.random.default_rng(3)
    ref = _hover_ref(c)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=rng)
    m = plant.measure()
    nan = dataclasses.replace(m, p=np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(InputError, match="first measurement"):
        c.step(nan, ref)
    with pytest.raises(InputError, match="shape"):
        c.step(dataclasses.replace(m, q=np.zeros(4)), ref)
    with pytest.raises(InputError):
        c.step(m, "hover")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        c.step(m, ref, f_virtual=[1.0, np.inf, 0.0])
    with pytest.raises(InputError, match="reference p_E"):
        AerialReference.hover(ref.p_B, ref.R_B, [np.nan, 0.0, 0.0])
    with pytest.raises(InputError):
        AerialReference.hover(ref.p_B, np.ones((3, 3)), ref.p_E)
    cmd1, st1 = c.step(m, ref)
    assert st1.measurement_ok and st1.ok
    cmd2, st2 = c.step(nan, ref)  # a lost estimate holds the last command, and says so
    assert st2.held and not st2.measurement_ok and not st2.ok
    assert cmd2 is cmd1
    assert isinstance(m, AerialMeasurement)


def test_status_reports_saturation_and_projection(plant: AerialPlant) -> None:
    for alloc in ("qp:daqp", "pinv"):
        c = AerialController.from_yaml(allocation=alloc)
        ref = _hover_ref(c)
        plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(0))
        m = plant.measure()
        c.reset(m)
        cmd, st = c.step(m, ref, f_virtual=[0.0, 0.0, 400.0])  # beyond the rotors' thrust
        assert st.saturated and not st.ok and st.allocation_residual > 1.0
        assert np.all(cmd.rotor_speed <= c.omav.params.rotor_speed_max + 1e-9)
        far = dataclasses.replace(ref, p_E=ref.p_E + [0.5, 0.0, 0.0])
        cmd, st = c.step(dataclasses.replace(m, t=m.t + c.params.dt), far)  # the same estimate again would be stale
        assert st.measurement_ok
        assert not st.arm_reachable and st.arm_projection_m > 0.3
        assert np.all(cmd.q_ref >= c.delta.q_min) and np.all(cmd.q_ref <= c.delta.q_max)
        assert any("workspace" in s for s in st.messages)


# ----------------------------------------------------------------------------- closed loop
def test_hover_holds_position_on_the_ideal_plant(plant: AerialPlant) -> None:
    for mode in ("position", "velocity"):
        c = AerialController.from_yaml(arm_mode=mode)
        ref = _hover_ref(c, exp_so3([0.0, 0.3, 0.0]))
        r = simulate(plant, c, lambda t, ref=ref: ref, 2.0, np.random.default_rng(1))
        assert not r.unstable
        last = r.window(1.0, 2.0)
        assert r.base_error[last].max() < 0.005  # [m]
        assert r.att_err_deg[last].max() < 0.5
        assert r.ee_error[last].max() < 0.003
        assert not r.saturated.any() and r.reachable.all()
        assert np.linalg.norm(log_so3(ref.R_B.T @ plant.R)) < np.radians(0.5)


def test_active_arm_tracks_better_than_fixed(plant: AerialPlant) -> None:
    rmse = {}
    for mode in ("fixed", "position", "velocity"):
        c = AerialController.from_yaml(arm_mode=mode, compensation="none")
        start = P0 + c.mount.p_D + c.mount.R_D @ c.params.nominal_point
        cube = CubeTrajectory(start, 0.1, 0.5, 0.2, n_edges=3)

        def ref(t: float, c: AerialController = c, cube: CubeTrajectory = cube) -> AerialReference:
            p, v, a = cube(t)
            z = np.zeros(3)
            return base_reference_for_ee(c.mount, c.params.nominal_point, p, v, a, np.eye(3), z, z)

        r = simulate(plant, c, ref, cube.end, np.random.default_rng(2))
        assert not r.unstable
        rmse[mode] = float(np.sqrt(np.mean(r.ee_error[r.window(*cube.route_window)] ** 2)))
    assert rmse["position"] < 0.5 * rmse["fixed"], rmse
    assert rmse["velocity"] < 0.5 * rmse["fixed"], rmse


def test_failed_allocation_qp_falls_back_to_pinv_and_says_so(plant: AerialPlant, monkeypatch) -> None:
    from qpsoft.errors import NoSolutionFound

    c = AerialController.from_yaml(allocation="qp:daqp")
    ref = _hover_ref(c)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(0))
    m = plant.measure()

    def fail(*args, **kwargs):
        raise NoSolutionFound(None, None, "infeasible", "daqp")

    # the direct DAQP form finds no solution, and neither does the QP layer it then hands over to
    monkeypatch.setattr("qpsoft.control.aerial.daqp_direct.CycleDaqpForm.solve", lambda self: None)
    monkeypatch.setattr("qpsoft.control.aerial.daqp_direct.allocate_base_qp", fail)
    monkeypatch.setattr("qpsoft.control.aerial.controller.allocate_base_qp", fail)  # the tilt-sector path
    cmd, st = c.step(m, ref)
    assert st.fallback is not None and "pseudoinverse" in st.fallback and not st.ok
    np.testing.assert_allclose(cmd.rotor_speed, c.omav.allocate_pinv(st.u_B).rotor_speed)


@pytest.mark.parametrize("override, field", [
    ({"rate_hz": 2e5}, "rate_hz"),  # Hz written as rad/s·1000
    ({"kp": [1e6] * 6}, "kp"),
    ({"nominal_point": [0.0, 0.0, 240.0]}, "nominal_point"),  # mm under an m field
    ({"projection_iterations": 4.5}, "projection_iterations"),
    ({"rate_hz": True}, "rate_hz"),
    ({"tilt_rate_limit": 1}, "tilt_rate_limit"),
])
def test_control_overrides_pass_the_physical_ranges(override: dict, field: str) -> None:
    with pytest.raises(InputError, match=field):
        AerialControlParams.from_yaml(**override)


def test_absurd_servo_readings_hold_the_last_command(plant: AerialPlant) -> None:
    c = AerialController.from_yaml()
    ref = _hover_ref(c)
    plant.reset(ref.p_B, ref.R_B, c.q_nominal, rng=np.random.default_rng(4))
    m = plant.measure()
    past_range = dataclasses.replace(m, q=np.array([c.delta.q_max + 0.5, 0.0, 0.0]))
    with pytest.raises(InputError, match="servo angles"):
        c.step(past_range, ref)  # nothing to hold yet
    cmd1, st1 = c.step(m, ref)
    assert st1.measurement_ok
    for bad in (past_range, dataclasses.replace(m, q=np.array([0.0, c.delta.q_min - 0.5, 0.0])),
                dataclasses.replace(m, qd=np.array([0.0, 0.0, 50.0]))):
        cmd, st = c.step(bad, ref)
        assert st.held and not st.measurement_ok and "holding the last command" in st.messages[-1]
        np.testing.assert_array_equal(cmd.q_ref, cmd1.q_ref)
        np.testing.assert_array_equal(cmd.rotor_speed, cmd1.rotor_speed)
