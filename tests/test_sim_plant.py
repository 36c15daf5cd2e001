"""The plant interface: commands, time, measurements, truth; bad input; the nominal plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.errors import InputError
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim.hpn_params import load_plant_params, with_overrides
from qpsoft.sim.hpn_plant import MAX_ADVANCE_S, HPNPlant, NominalHPNPlant, make_plant
from qpsoft.interface import Measurement, PlantTruth, SoftArmPlant

BAR, MPA = 1e5, 1e6
BIAS = [0.225 * MPA, 0.225 * MPA]


@pytest.fixture(params=["default", "nominal"])
def plant(request):
    return make_plant(request.param, seed=0)


def test_plants_implement_the_interface(plant) -> None:
    assert isinstance(plant, SoftArmPlant)
    assert isinstance(plant.measure(), Measurement)
    assert isinstance(plant.truth(), PlantTruth)


def test_reset_state_is_vertical_and_at_rest(plant) -> None:
    tr = plant.truth()
    assert tr.t == 0.0 and tr.theta_rot == 0.0
    assert tr.T_world_ee[:2, 3] == pytest.approx([0, 0], abs=1e-12)
    assert 0.54 < tr.T_world_ee[2, 3] <= 0.55
    m = plant.measure()
    assert m.valid and np.linalg.norm(m.T_world_ee[:3, 3] - tr.T_world_ee[:3, 3]) < 2e-3


BAD = [
    (np.full(15, 1e5), BIAS, "shape"),
    (np.full(16, 1e5), [0.1e6], "shape"),
    (np.r_[np.nan, np.zeros(15)], BIAS, "NaN"),
    (np.zeros(16), [np.inf, 0.0], "NaN or inf"),
    (np.r_[3.2 * BAR, np.zeros(15)], BIAS, "outside"),
    (np.r_[-0.1 * BAR, np.zeros(15)], BIAS, "outside"),
    (np.zeros(16), [0.5 * MPA, 0.0], "outside"),
    (np.zeros((4, 4)), BIAS, "shape"),
]


@pytest.mark.parametrize("arm_p, pra_p, why", BAD)
def test_bad_commands_raise_typed_errors_and_apply_nothing(plant, arm_p, pra_p, why) -> None:
    plant.command(np.full(16, 1.0 * BAR), [0.3 * MPA, 0.15 * MPA])
    plant.advance(0.5)
    before = plant.truth()
    with pytest.raises(InputError, match=why):
        plant.command(arm_p, pra_p)
    after = plant.truth()
    assert np.array_equal(before.arm_commands_Pa, after.arm_commands_Pa)
    assert np.array_equal(before.pra_commands_Pa, after.pra_commands_Pa)
    assert after.t == before.t


@pytest.mark.parametrize("d", [-0.1, math.nan, "x"])
def test_bad_durations_raise(plant, d) -> None:
    with pytest.raises(InputError):
        plant.advance(d)
    assert plant.truth().t == 0.0


def test_reset_validates(plant) -> None:
    with pytest.raises(InputError):
        plant.reset(theta_rot=math.radians(200))
    with pytest.raises(InputError):
        plant.reset(arm_pressures_Pa=np.full(16, 4 * BAR))


def test_factory_rejects_unknown_kind_and_parameter() -> None:
    with pytest.raises(InputError, match="unknown plant kind"):
        make_plant("rigid")
    with pytest.raises(InputError, match="unknown plant parameter"):
        make_plant(stifness=3.0)


def test_rounding_outside_range_is_clipped_not_rejected() -> None:
    plant = make_plant()
    plant.command(np.full(16, 3 * BAR + 0.5), [0.45 * MPA + 0.5, -0.5])
    assert np.all(plant.truth().arm_commands_Pa == 3 * BAR)


def test_default_plant_is_not_the_controllers_model() -> None:
    """Same pressures, different poses: gravity, curved segments, the chamber-force balance."""
    p = np.zeros(16)
    p[[1, 6, 9, 14]] = 2.5 * BAR
    real, nominal = make_plant(noise=False), make_plant("nominal")
    for pl in (real, nominal):
        pl.command(p, BIAS)
        pl.advance(2.0)
    gap = np.linalg.norm(real.truth().T_world_ee[:3, 3] - nominal.truth().T_world_ee[:3, 3])
    assert gap > 0.01


def test_default_plant_settles_through_valve_dynamics() -> None:
    plant = make_plant(noise=False)
    p = np.full(16, 2.0 * BAR)
    plant.command(p, BIAS)
    plant.advance(0.05)
    assert np.all(plant.truth().arm_pressures_Pa < 1.5 * BAR)  # lag + slew limit
    plant.advance(2.0)
    tr = plant.truth()
    assert tr.arm_pressures_Pa == pytest.approx(p, abs=1.0)
    assert tr.equilibrium_residual <= plant.params.arm.residual_tol


def test_reset_with_the_tpu_memory_continues_where_the_robot_was() -> None:
    """A trial reset to a settled robot starts at its pose: the play offset and creep it carried
    stay (without them the reset is the long-hold rest shape, a different pose)."""
    plant = make_plant(noise=False)
    rng = np.random.default_rng(5)
    for _ in range(4):  # a history: the play states lag the static rest state
        plant.command(rng.uniform(0, 3 * BAR, 16), BIAS)
        plant.advance(0.5)
    plant.command(np.full(16, 1.0 * BAR), BIAS)
    plant.advance(2.0)
    tr, memory = plant.truth(), plant.rest_memory()
    again = make_plant(noise=False)
    again.reset(tr.arm_pressures_Pa, tr.pra_pressures_Pa, tr.theta_rot, rest_memory=memory)
    gap = np.linalg.norm(again.truth().T_world_ee[:3, 3] - tr.T_world_ee[:3, 3])
    assert gap < 1e-6
    again.reset(tr.arm_pressures_Pa, tr.pra_pressures_Pa, tr.theta_rot)
    assert np.linalg.norm(again.truth().T_world_ee[:3, 3] - tr.T_world_ee[:3, 3]) > 1e-4
    with pytest.raises(InputError, match="play state"):
        again.reset(rest_memory=(np.zeros(3), memory[1]))
    with pytest.raises(InputError, match="no TPU memory"):
        make_plant("nominal").reset(rest_memory=memory)


def test_equilibrium_residual_below_tolerance_at_every_frame() -> None:
    plant = make_plant(noise=False)
    rng = np.random.default_rng(2)
    for _ in range(10):
        plant.command(rng.uniform(0, 3 * BAR, 16), rng.uniform(0, 0.45 * MPA, 2))
        plant.advance(0.1)
        assert plant.truth().equilibrium_residual <= plant.params.arm.residual_tol
    assert len(plant.newton_log) >= 60


def test_payload_lowers_the_bent_arm() -> None:
    p = np.zeros(16)
    p[[1, 5]] = 3 * BAR
    z = []
    for mass in (0.0, 0.2, 0.5):
        plant = make_plant(noise=False, payload_kg=mass)
        plant.reset(arm_pressures_Pa=p)
        z.append(plant.truth().T_world_ee[2, 3])
    assert z[0] > z[1] > z[2]


def test_nominal_plant_equals_the_controller_model() -> None:
    arm = HPNArm.from_yaml()
    plant = make_plant("nominal")
    assert isinstance(plant, NominalHPNPlant)
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 3 * BAR, 16)
    dp = 0.2 * MPA
    plant.command(p, [0.225 * MPA + dp / 2, 0.225 * MPA - dp / 2])
    plant.advance(0.1)
    q_arm = arm.q0[1:] + arm.J_a @ arm.pressures_to_inputs(p)
    theta = arm.params.pra.k_tau * dp / plant.params.nominal_pra_stiffness
    T = arm.fk(np.r_[theta, q_arm])
    m = plant.measure()
    assert np.array_equal(m.T_world_ee, T) and m.theta_rot == pytest.approx(theta)
    assert np.all(plant.truth().q[[4, 9, 14, 19]] == 0.0)  # torsion zero
    assert plant.truth().T_world_segments[-1] == pytest.approx(T, abs=1e-12)
    # full differential reaches the stroke end, and the map clips there
    plant.command(p, [0.45 * MPA, 0.0])
    assert plant.measure().theta_rot == pytest.approx(arm.params.pra.stroke[1], rel=1e-3)
    plant.reset(theta_rot=0.5)
    plant.command(p, [0.45 * MPA, 0.0])
    assert plant.measure().theta_rot == arm.params.pra.stroke[1]


def test_nominal_segments_are_the_model_fk_of_the_leading_segments() -> None:
    plant = make_plant("nominal")
    plant.command(np.linspace(0.5, 2.5, 16) * BAR, [0.3 * MPA, 0.15 * MPA])
    tr = plant.truth()
    arm = plant.arm
    assert tr.T_world_segments.shape == (5, 4, 4)
    np.testing.assert_allclose(tr.T_world_segments[0][:3, :3], lie.rot_z(tr.theta_rot), atol=1e-15)
    np.testing.assert_array_equal(tr.T_world_segments[0][:3, 3], 0.0)
    for i in range(1, 5):  # the pose of segment i's end frame relative to segment i − 1's is Eq. (2) alone
        q = np.zeros(21)
        q[1:6] = tr.q[1 + 5 * (i - 1): 1 + 5 * i]
        rel = lie.inverse(tr.T_world_segments[i - 1]) @ tr.T_world_segments[i]
        np.testing.assert_allclose(rel, arm.fk(q), atol=1e-12)
    np.testing.assert_allclose(tr.T_world_segments[-1], tr.T_world_ee, atol=1e-12)


def test_truth_segments_chain_to_the_end_effector() -> None:
    plant = make_plant()
    assert isinstance(plant, HPNPlant)
    tr = plant.truth()
    assert tr.T_world_segments.shape == (5, 4, 4)
    assert np.allclose(tr.T_world_segments[-1], tr.T_world_ee)


def test_locked_end_reports_reaction_wrench_and_release() -> None:
    plant = make_plant(noise=False)
    assert np.all(np.isnan(plant.truth().reaction_wrench))
    plant.lock_end()
    plant.command(np.zeros(16), [0.35 * MPA, 0.1 * MPA])
    plant.advance(1.5)
    tr = plant.truth()
    assert tr.reaction_wrench[5] == pytest.approx(tr.pra_torque_Nm, abs=plant.params.pra.breakaway_friction + 1e-6)
    plant.lock_end(False)
    plant.advance(0.5)
    assert np.all(np.isnan(plant.truth().reaction_wrench))


# ----------------------------------------------------------------------------- overrides go through the file's checks
BAD_OVERRIDES = [
    ("segment_mass", np.array([-0.2, 0.16, 0.12, 0.10]), "range"),  # negative mass
    ("end_effector_mass", -1.0, "range"),
    ("frame_rate", 0.0, "range"),
    ("dropout_probability", 5.0, "range"),
    ("latency", True, "number"),  # a boolean is no number
    ("latency", "0.01", "number"),
    ("rotor_inertia", math.nan, "finite"),
    ("segment_mass", np.array([0.2, 0.16]), "shape"),
    ("sub_elements", 3, "range"),
    ("sub_elements", 4.5, "whole"),
    ("polytropic_index", 1.6, "range"),
    ("p_atm", 1.01325, "range"),  # bar where Pa belongs
    ("nominal_pra_stiffness", 0.0, "range"),
    ("coulomb_friction", 0.5, "breakaway_friction"),  # above the breakaway friction: cross-field
    ("integration_rate", 650.0, "integration_rate"),  # not a multiple of the frame rate
    ("gravity_direction", np.array([0.0, 0.6, -0.6]), "unit vector"),
]


@pytest.mark.parametrize("name, value, problem", BAD_OVERRIDES, ids=[f"{n}={v!r}" for n, v, _ in BAD_OVERRIDES])
def test_make_plant_overrides_are_checked(name: str, value, problem: str) -> None:
    with pytest.raises(InputError, match=problem) as exc:
        make_plant(**{name: value})
    named = {"coulomb_friction": "breakaway_friction"}.get(name, name)  # a cross-field check names the pair's other
    assert f"parameter '{named}'" in str(exc.value)


@pytest.mark.parametrize("payload", [-0.1, True, 500.0, "0.2"])
def test_payload_override_is_checked(payload) -> None:
    with pytest.raises(InputError, match="payload_kg"):
        make_plant(payload_kg=payload)


@pytest.mark.parametrize("name, value, problem", BAD_OVERRIDES[:4], ids=[n for n, _, _ in BAD_OVERRIDES[:4]])
def test_with_overrides_is_checked(name: str, value, problem: str) -> None:
    with pytest.raises(InputError, match=problem):
        with_overrides(load_plant_params(), **{name: value})


def test_valid_overrides_pass_unchanged() -> None:
    base = load_plant_params()
    p = with_overrides(base, latency=0.05, arm_rate_limit=math.inf, frame_rate=120.0, gravity=False)
    assert p.mocap.latency == 0.05 and p.valves.arm_rate_limit == math.inf and p.mocap.frame_rate == 120.0
    assert p.arm.gravity == 0.0
    same = with_overrides(base, latency=base.mocap.latency)
    assert same.mocap == base.mocap


# ----------------------------------------------------------------------------- advance: no hangs, consistent if interrupted
@pytest.mark.parametrize("d", [MAX_ADVANCE_S * (1 + 1e-9), 1e6, math.inf])
def test_absurd_durations_are_rejected_before_any_work(plant, d) -> None:
    with pytest.raises(InputError):
        plant.advance(d)
    assert plant.truth().t == 0.0


def test_interrupted_advance_leaves_time_and_state_together() -> None:
    plant = make_plant(noise=False)
    plant.command(np.full(16, 1.0 * BAR), [0.3 * MPA, 0.15 * MPA])
    calls = {"n": 0}
    real_run = plant.air.run

    def run_then_fail(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 13:  # a KeyboardInterrupt or a fault deep inside a long advance
            raise RuntimeError("interrupted")
        return real_run(*args, **kwargs)

    plant.air.run = run_then_fail
    with pytest.raises(RuntimeError, match="interrupted"):
        plant.advance(1000.0)
    assert plant._k == 13 * plant.steps_per_frame  # 13 whole frames
    assert plant.t == pytest.approx(plant._k * plant.dt)  # not the requested 1000 s
    assert plant.truth().t == plant.t
    assert plant.measure().t <= plant.t
    plant.air.run = real_run
    plant.advance(0.5)  # it goes on from where it stopped
    assert plant.t == pytest.approx(13 * plant.steps_per_frame * plant.dt + 0.5)
    assert plant._k == math.floor(plant.t / plant.dt + 1e-9)


def test_advance_in_steps_matches_one_advance() -> None:
    a, b = make_plant(seed=4), make_plant(seed=4)
    for p in (a, b):
        p.command(np.full(16, 1.0 * BAR), [0.3 * MPA, 0.15 * MPA])
    a.advance(0.3)
    for _ in range(3):
        b.advance(0.1)
    assert a.t == pytest.approx(b.t) and a._k == b._k
    np.testing.assert_array_equal(a.truth().T_world_ee, b.truth().T_world_ee)


def test_skipped_re_solve_equals_a_fresh_solve() -> None:
    """A frame whose equilibrium inputs are bitwise the last ones reuses the last solution: it must be
    exactly what a warm-started solve gives (zero Newton steps, the same bits)."""
    p = make_plant("default", seed=0, creep_ratio=0.0)  # creep would move the rest shape for minutes
    p.command(np.full(16, 1.2 * BAR), BIAS)
    p.advance(3.0)  # long enough for the valves to reach their fixed point and the rotor to stop
    before = p.truth()
    p.advance(0.1)
    assert p.newton_log[-1] == 0
    st, eq = p.statics, p._eq
    x_rest, k = st.expand(p.memory.y + p.memory.c, st.segment_rest_state(p.chambers.p)[1])
    fresh = st.solve(p.pra.theta, x_rest, k, eq.x, None, None, eq.lam)
    assert fresh.iterations == 0 and fresh.residual == eq.residual and fresh.tau_load == eq.tau_load
    assert np.array_equal(fresh.x, eq.x) and np.array_equal(fresh.lam, eq.lam)
    assert np.array_equal(p.truth().T_world_ee, before.T_world_ee)


def test_equilibrium_continuation_when_newton_fails_from_the_last_one() -> None:
    """A change of the inputs too large for Newton from the last equilibrium (here: a 3-step cap and
    the arm pressurised in one frame) is walked in sub-steps; the result meets the tolerance. When
    even that fails the error says so."""
    from dataclasses import replace

    from qpsoft.errors import EquilibriumError

    p = make_plant(noise=False)
    st = p.statics
    x_rest, k = st.rest_and_stiffness(np.full(16, 2.5 * BAR))
    with pytest.raises(EquilibriumError):  # Newton alone, capped at 3 steps, does not get there
        capped = replace(st.arm, newton_max_iterations=3)
        st.arm, full = capped, st.arm
        st.solve(p.pra.theta, x_rest, k, p._eq.x)
    eq = p._equilibrium(p.pra.theta, x_rest, k)  # 4 or 16 sub-steps of at most 3 steps each
    assert eq.residual <= full.residual_tol
    st.arm = replace(full, newton_max_iterations=0)
    with pytest.raises(EquilibriumError, match="continuation"):
        p._equilibrium(p.pra.theta, x_rest, k)
    st.arm = full


def test_plants_of_one_parameter_set_share_nothing_they_change() -> None:
    """A plant built after others of the same parameters (reusing their unit and chain) behaves as
    the first one did, whatever payload or gravity those were given."""
    def run(p: HPNPlant) -> bytes:
        p.command(np.full(16, 1.3 * BAR), [0.3 * MPA, 0.15 * MPA])
        p.advance(0.5)
        return p.truth().T_world_ee.tobytes() + p.measure().T_world_ee.tobytes()

    first = run(make_plant(seed=2))
    heavy = make_plant(seed=2, payload_kg=0.5)
    heavy.statics.set_gravity(9.81, np.array([1.0, 0.0, 0.0]))
    run(heavy)
    assert run(make_plant(seed=2)) == first
    assert make_plant(seed=2).statics.payload == 0.0


def test_plant_parameters_are_read_again_when_the_file_changes(tmp_path) -> None:
    import shutil

    from qpsoft.params import models_dir

    shutil.copytree(models_dir(), tmp_path / "models")  # the plant file names the arm file, it others
    path = tmp_path / "models" / "hpn_plant.yaml"
    a = load_plant_params(path)
    assert load_plant_params(path) is a  # unchanged files: the parameters read before
    text = path.read_text()
    assert "residual_tol_Nm: {value: 1.0e-8" in text
    # a new value and a new size: the file's stamp changes whatever the clock's resolution
    path.write_text(text.replace("residual_tol_Nm: {value: 1.0e-8", "residual_tol_Nm: {value: 2.0e-08"))
    b = load_plant_params(path)
    assert b.arm.residual_tol == pytest.approx(2e-8) and a.arm.residual_tol == pytest.approx(1e-8)


def test_gravity_along_the_pra_axis_does_not_depend_on_the_rotor_angle() -> None:
    """With gravity along the PRA axis, g(q) is the same bits at every rotor angle, which lets a solve
    start from the last one's g(q) after the rotor turned; off the axis the angle counts."""
    import pinocchio as pin

    p = make_plant(noise=False)
    st = p.statics
    rng = np.random.default_rng(100)
    for _ in range(50):
        x = p._eq.x + rng.normal(0.0, 0.05, st.nq - 1)
        g = [pin.computeGeneralizedGravity(st.model, st.data, np.r_[theta, x]).copy()
             for theta in rng.uniform(-3.0, 3.0, 2)]
        assert g[0].tobytes() == g[1].tobytes()
    assert st._gravity_on_axis
    st.set_gravity(9.81, np.array([0.0, 1.0, -1.0]))
    assert not st._gravity_on_axis


def test_locked_torque_slope_is_the_derivative_of_the_locked_torque() -> None:
    """The torsion-spring slope the rotor sees with the end locked is dτ/dθ of the locked equilibrium:
    it matches central differences of re-solved equilibria (their own error is the solve tolerance
    over the step, ~1e-4 relative)."""
    p = make_plant(noise=False)
    p.command(np.full(16, 1.5 * BAR), [0.3 * MPA, 0.15 * MPA])
    p.lock_end()
    p.advance(0.5)
    st, eq, theta = p.statics, p._eq, p._theta0
    _, x_rest, k = p._solved

    def tau(d: float) -> float:
        return st.solve(theta + d, x_rest, k, eq.x, p.wrench_local, p.T_lock, eq.lam).tau_load

    h = 1e-5
    central = (tau(h) - tau(-h)) / (2 * h)
    assert p._k_load == pytest.approx(central, rel=2e-4)
    assert p._k_load == st.locked_torque_slope(theta, eq, k, p.wrench_local, p.T_lock)
