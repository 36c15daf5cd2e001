"""The default plant's own physics: chamber forces (not the controller's input map), twist coupling,
fabrication scatter per robot, chamber fill time, TPU hysteresis and creep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.robots import hpn_actuation
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim import hpn_plant
from qpsoft.sim.arm_statics import ArmStatics
from qpsoft.sim.chambers import ChamberFill, chamber_volumes
from qpsoft.sim.honeycomb import RestMemory, fabricate
from qpsoft.sim.hpn_plant import load_plant_params, make_plant, with_overrides

BAR = 1e5
BIAS = [0.225e6, 0.225e6]


@pytest.fixture(scope="module")
def params():
    return load_plant_params()


def statics(params, **overrides) -> ArmStatics:
    p = with_overrides(params, **overrides)
    return ArmStatics(p.hpn, p.arm, p.chambers, p.honeycomb)


def twist_of(R: np.ndarray) -> float:
    """Twist of a rotation about its own z axis (swing–twist split) [rad]."""
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    z = (R[1, 0] - R[0, 1]) / 4.0 / w
    return 2.0 * math.atan2(z, w)


def segment_rotations(st: ArmStatics, p16: np.ndarray) -> list[np.ndarray]:
    eq = st.solve(0.0, *st.rest_and_stiffness(p16))
    _, segs = st.poses(0.0, eq.x)
    return [np.linalg.solve(segs[i], segs[i + 1])[:3, :3] for i in range(4)]


def test_the_plant_never_uses_the_controllers_pressure_maps(monkeypatch) -> None:
    def refuse(*args, **kwargs):
        raise AssertionError("the plant called the controller's actuation model")

    for name in ("pressures_to_inputs", "inputs_to_pressures", "q_arm_from_inputs"):
        monkeypatch.setattr(HPNArm, name, refuse)
        monkeypatch.setattr(hpn_actuation, name, refuse, raising=False)
    assert not hasattr(hpn_plant, "HPNArm")
    plant = make_plant(noise=False)
    p = np.zeros(16)
    p[[1, 6, 11]] = 2.0 * BAR
    plant.command(p, BIAS)
    plant.advance(1.0)
    plant.lock_end()
    plant.advance(0.2)
    assert plant.truth().equilibrium_residual <= plant.params.arm.residual_tol


def test_pure_differential_pressure_bends_and_twists(params) -> None:
    st = statics(params, gravity=False)
    base = np.full(16, 1.5 * BAR)
    bent = base.copy()
    bent[[1, 5, 9, 13]], bent[[3, 7, 11, 15]] = 3.0 * BAR, 0.0  # the mean and the axial force stay
    for R0, R in zip(segment_rotations(st, base), segment_rotations(st, bent)):
        bend = math.degrees(math.acos(R[2, 2]))
        twist = math.degrees(twist_of(R) - twist_of(R0))
        assert bend > 20.0
        assert twist > 0.5  # the helical cells twist a bending segment by about a degree or more


def test_twist_coupling_off_gives_no_twist(params) -> None:
    st = statics(params, gravity=False, bend_twist_coupling=0.0, helix_angle=0.0, helix_scatter=0.0,
                 azimuth_scatter=0.0, area_scatter=0.0)  # a bend about x alone, so no chain-order twist
    bent = np.full(16, 1.5 * BAR)
    bent[[1, 5]], bent[[3, 7]] = 3.0 * BAR, 0.0
    for R in segment_rotations(st, bent):
        assert abs(twist_of(R)) < 1e-9


def test_common_pressure_twists_through_the_helix_angle(params) -> None:
    st = statics(params, gravity=False, bend_twist_coupling=0.0, helix_scatter=0.0)
    rest = st.segment_rest_state(np.full(16, 3.0 * BAR))[0]
    beta = params.honeycomb.helix_angle
    expected = math.tan(beta) * rest[:, 2] * params.hpn.length / params.chambers.lever_arm
    assert rest[:, 3] == pytest.approx(expected, rel=1e-12)
    assert np.all(np.degrees(rest[:, 3]) > 0.2) and np.degrees(rest[:, 3].sum()) > 2.0


def test_same_robot_seed_same_robot_other_seed_other_robot(params) -> None:
    def unit(seed: int):
        p = with_overrides(params, robot_seed=seed)
        return fabricate(p.hpn.chamber_azimuth, p.chambers.airbag_size, p.chambers, p.honeycomb)

    a, b, c = unit(3), unit(3), unit(4)
    for field in ("azimuth", "area", "stiffness", "helix"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
        assert not np.allclose(getattr(a, field), getattr(c, field))
    offsets = np.degrees(a.azimuth - params.hpn.chamber_azimuth)
    assert 0.3 < np.std(offsets) < 6.0  # a few degrees
    assert 0.005 < np.std(a.stiffness - 1.0) < 0.1  # a few percent
    assert 0.005 < np.std(a.area / a.nominal_area[:, None] - 1.0) < 0.1


def test_robot_seed_not_noise_seed_decides_the_pose() -> None:
    p = np.zeros(16)
    p[[1, 5, 9]] = 2.0 * BAR

    def tip(**kw) -> np.ndarray:
        plant = make_plant(noise=False, **kw)
        plant.reset(arm_pressures_Pa=p)
        return plant.truth().T_world_ee[:3, 3]

    np.testing.assert_array_equal(tip(seed=1, robot_seed=7), tip(seed=2, robot_seed=7))
    assert np.linalg.norm(tip(seed=1, robot_seed=7) - tip(seed=1, robot_seed=8)) > 1e-3


def test_chamber_fill_step_takes_a_physical_time() -> None:
    """A 0 → 3 bar step on one chamber: 90 % in 0.1–0.5 s, the chamber behind its valve."""
    plant = make_plant(noise=False)
    cmd = np.zeros(16)
    cmd[5] = 3.0 * BAR
    plant.command(cmd, BIAS)
    t90, lagged = None, False
    for _ in range(60):
        plant.advance(1.0 / 60.0)
        p = plant.truth().arm_pressures_Pa[5]
        lagged |= plant.valves.output[5] - p > 0.3 * BAR
        if t90 is None and p >= 0.9 * 3.0 * BAR:
            t90 = plant.t
    assert lagged
    assert t90 is not None and 0.1 <= t90 <= 0.5


def test_fill_is_monotone_and_stops_at_the_valve_pressure(params) -> None:
    st = statics(params)
    v0, dv = chamber_volumes(st.unit.area, params.hpn.length, params.chambers)
    fill = ChamberFill(v0, dv, params.chambers, params.hpn.p_max, params.pra.p_atm, np.full(16, 3.0 * BAR))
    target = np.linspace(0.0, 3.0 * BAR, 16)
    last = fill.p.copy()
    for _ in range(600):
        p = fill.step(1.0 / 600.0, target).copy()
        assert np.all(p <= last + 1e-9) and np.all(p >= target)
        last = p
    np.testing.assert_array_equal(last, target)


def test_hysteresis_loop_has_area(params) -> None:
    def loop_area(**kw) -> float:
        p = with_overrides(params, **kw)
        st = ArmStatics(p.hpn, p.arm, p.chambers, p.honeycomb)
        mem = RestMemory(p.honeycomb, p.hpn.length)
        mem.reset(st.segment_rest_state(np.zeros(16))[0])
        levels = np.r_[np.linspace(0, 3, 31), np.linspace(3, 0, 31)] * BAR
        theta = []
        for level in levels:
            pr = np.zeros(16)
            pr[1] = level
            theta.append(mem.update(st.segment_rest_state(pr)[0], 0.1)[0, 0])
        theta = np.array(theta)
        return abs(float(np.sum(np.diff(levels / BAR) * (theta[1:] + theta[:-1]) / 2)))  # ∮ θ dp

    with_play = loop_area(creep_ratio=0.0)
    assert math.degrees(with_play) > 0.5  # ~2 × play width × 3 bar
    assert loop_area(creep_ratio=0.0, play_bending=0.0) < 1e-12


def test_creep_grows_the_bend_under_a_held_pressure() -> None:
    plant = make_plant(noise=False, gravity=False)
    cmd = np.zeros(16)
    cmd[1] = 2.5 * BAR
    plant.command(cmd, BIAS)
    plant.advance(1.0)
    early = plant.truth().q.copy()
    for _ in range(30):
        plant.advance(1.0)
    late = plant.truth().q
    st = plant.statics
    rx = st.kind == 2
    bend_early, bend_late = np.sum(early[1:][rx & (st.seg == 0)]), np.sum(late[1:][rx & (st.seg == 0)])
    ratio = plant.params.honeycomb.creep_ratio
    assert bend_late > bend_early
    assert (bend_late - bend_early) / bend_early == pytest.approx(ratio * (1 - math.exp(-30 / 20)), rel=0.35)
    assert plant.truth().equilibrium_residual <= plant.params.arm.residual_tol


@pytest.mark.parametrize("key, old, new", [
    ("chambers.lever_arm_mm", "[26.0, 23.0, 20.0, 19.5]", "[26.0, 23.0, 2000.0, 19.5]"),
    ("honeycomb.azimuth_scatter_deg", "value: 2.0", "value: 45.0"),
    ("chambers.sonic_conductance_l_per_s_bar", "value: 0.4", "value: 4.0e+6"),
])
def test_new_plant_parameters_are_range_checked_by_the_loader(tmp_path, key, old, new) -> None:
    from qpsoft.errors import ModelFileError
    from qpsoft.params import model_path

    src = model_path("hpn_plant.yaml").parent
    for name in ("hpn_arm.yaml", "hpn_actuation_jacobian.yaml"):
        (tmp_path / name).write_text((src / name).read_text())
    text = (src / "hpn_plant.yaml").read_text()
    section, leaf = key.split(".")
    start = text.index(f"  {leaf}:")
    assert text[:start].rfind(f"\n{section}:") > text[:start].rfind("\n\n")  # the leaf of that section
    line_end = text.index("}", start)
    edited = text[:start] + text[start:line_end].replace(old, new) + text[line_end:]
    assert edited != text
    (tmp_path / "hpn_plant.yaml").write_text(edited)
    with pytest.raises(ModelFileError) as info:
        load_plant_params(tmp_path / "hpn_plant.yaml")
    assert key in str(info.value) and "hpn_plant.yaml" in str(info.value)


def test_robot_seed_override_is_checked(params) -> None:
    from qpsoft.errors import InputError

    with pytest.raises(InputError, match="robot_seed"):
        with_overrides(params, robot_seed=-1)


def _segment_rest_numpy(p: np.ndarray, model) -> tuple[np.ndarray, np.ndarray]:
    """The balance of honeycomb.segment_rest written on whole arrays (its earlier form)."""
    loads = (model.loads @ p).reshape(-1, 3)
    mx, my, force = loads[:, 0], loads[:, 1], loads[:, 2]
    scale = 1.0 + model.pressure_gain * (force * model.inv_area - model.p_ref) / model.p_ref
    mag = np.hypot(mx, my)
    theta = model.theta_gain / scale * np.tanh(model.a_bend * mag / model.m_ref)
    inv_mag = theta / np.where(mag > 0.0, mag, 1.0)
    elong = model.elong_gain * np.tanh(model.a_axial * force / model.f_ref)
    rest = np.column_stack([mx * inv_mag, my * inv_mag, elong, model.twist_gain * elong + model.chi * theta * theta])
    return rest, scale


def test_rest_state_on_floats_equals_the_array_form_bit_for_bit(params) -> None:
    from qpsoft.sim.honeycomb import segment_rest

    model = ArmStatics(params.hpn, params.arm, params.chambers, params.honeycomb).rest_model
    rng = np.random.default_rng(3)
    for i in range(2000):
        p = rng.uniform(0.0, params.hpn.p_max, 16) * (rng.random(16) < 0.8)
        if i % 10 == 0:
            p = rng.choice([0.0, params.hpn.p_max], 16)
        rest, scale = segment_rest(p, model)
        ref_rest, ref_scale = _segment_rest_numpy(p, model)
        assert rest.tobytes() == ref_rest.tobytes() and scale.tobytes() == ref_scale.tobytes()
