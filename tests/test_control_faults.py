"""Faults and bad input (DESIGN §10): commands never leave their range, a lost or rejected
measurement holds the last command exactly, every clip and fallback is reported in the step status,
bad input raises a typed error."""

from __future__ import annotations

from collections import Counter
from dataclasses import fields, replace

import numpy as np
import pytest

import qpsoft.control.stages.pra as pra_mod
from qpsoft import lie
from qpsoft.control.controller import SoftArmController, SolverConfig
from qpsoft.control.params import ControlParams, load_control_params
from qpsoft.control.runner import run_closed_loop
from qpsoft.errors import InputError, QpsoftError, UnknownSolverError
from qpsoft.robots.hpn import HPNArm
from qpsoft.sim.hpn_plant import make_plant
from qpsoft.interface import Measurement

N_STEPS = 1000
T_INITIAL = lie.pose_from_user([0, 450, 300, -90, 0, 0])


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


# the nominal plant's PRA is a frictionless static spring: integral-dominated gains, and the
# stiction/friction compensations of the packaged settings (chosen for the dynamic vane rotor of the
# default plant) switched off, where the settings have them
NOMINAL_PRA = {"pra_kp": 0.05e6, "pra_ki": 0.12e6, "pra_kd": 0.0, "pra_friction_ff": 0.0, "pra_handoff": 0.0,
               "pra_slip_threshold": 0.0}


def nominal_params():
    """Packaged settings; PRA loop for the nominal plant's static PRA (see test_control_pbks)."""
    names = {f.name for f in fields(ControlParams)}
    return replace(load_control_params(), **{k: v for k, v in NOMINAL_PRA.items() if k in names})


def random_reachable(arm: HPNArm, rng: np.random.Generator) -> np.ndarray:
    lo, hi = arm.params.p_min, arm.params.p_max
    P = []
    for _ in range(4):
        pz = rng.uniform(lo, hi)
        r = 0.6 * min(4.0 * min(pz - lo, hi - pz), hi - lo)
        px, py = rng.uniform(-r, r, 2)
        s = max(1.0, (abs(px) + abs(py)) / r)
        P += [px / s, py / s, pz]
    return arm.fk(arm.full_q(arm.q_arm_from_inputs(np.array(P)), rng.uniform(*arm.params.pra.stroke)))


def random_unreachable(rng: np.random.Generator) -> np.ndarray:
    """Far outside the arm's reach (≥ 0.9 m from the base), any orientation."""
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    return lie.transform(lie.exp_so3(rng.uniform(-np.pi, np.pi, 3)), d * rng.uniform(0.9, 1.5))


def corrupt(m: Measurement, kind: str, rng: np.random.Generator) -> object:
    if kind == "nan_pose":
        T = np.array(m.T_world_ee, dtype=float)
        T[rng.integers(0, 3), rng.integers(0, 4)] = np.nan
        return Measurement(m.t, T, m.theta_rot, True)
    if kind == "nan_theta":
        return Measurement(m.t, m.T_world_ee, float("nan"), True)
    if kind == "dropped":
        return Measurement(m.t, np.full((4, 4), np.nan), float("nan"), False)
    if kind == "invalid_flag":  # a finite pose on a frame the tracker marked invalid
        return Measurement(m.t, m.T_world_ee, m.theta_rot, False)
    if kind == "not_a_rotation":
        T = np.array(m.T_world_ee, dtype=float)
        T[:3, :3] *= 1.1
        return Measurement(m.t, T, m.theta_rot, True)
    if kind == "wrong_shape":
        return Measurement(m.t, np.asarray(m.T_world_ee)[:3, :3], m.theta_rot, True)
    raise AssertionError(kind)


LOST_KINDS = ("nan_pose", "nan_theta", "dropped", "invalid_flag")  # dropouts: measurement_lost
REJECTED_KINDS = {"not_a_rotation": "not_a_rotation", "wrong_shape": "wrong_shape"}  # the gate names why
BAD_KINDS = LOST_KINDS + tuple(REJECTED_KINDS)


class Spy:
    """Records what the allocation stages returned inside one controller step."""

    def __init__(self, ctrl: SoftArmController, monkeypatch: pytest.MonkeyPatch) -> None:
        self.arm: list = []
        self.pra: list = []
        inner_alloc = ctrl.allocator.allocate
        inner_pra = pra_mod.allocate_pra

        def alloc(*a, **k):
            r = inner_alloc(*a, **k)
            self.arm.append(r)
            return r

        def pra(*a, **k):
            r = inner_pra(*a, **k)
            self.pra.append(r)
            return r

        monkeypatch.setattr(ctrl.allocator, "allocate", alloc)
        monkeypatch.setattr(pra_mod, "allocate_pra", pra)

    def clear(self) -> None:
        self.arm.clear()
        self.pra.clear()


@pytest.mark.slow
@pytest.mark.parametrize("preset,solvers,n_steps", [
    ("full", SolverConfig(), 400),
    ("full", SolverConfig(ik="pinv", allocation="pinv"), 250),
    ("no_pbks", SolverConfig(), 100),
    ("incremental", SolverConfig(), 250),
], ids=["full-qp", "full-pinv", "no_pbks-qp", "incremental-qp"])
def test_randomized_faults(arm: HPNArm, monkeypatch: pytest.MonkeyPatch, preset: str, solvers: SolverConfig,
                           n_steps: int) -> None:
    """1000 steps in all (400 + 250 + 100 + 250): unreachable goals, lost/NaN/malformed
    measurements and saturating starts, every command checked."""
    rng = np.random.default_rng(n_steps + len(preset))
    p = nominal_params()
    hpn = arm.params
    plant = make_plant("nominal")
    plant.reset()
    ctrl = SoftArmController(arm, p, preset=preset, solvers=solvers)
    ctrl.reset()
    spy = Spy(ctrl, monkeypatch)
    ctrl.set_goal(T_INITIAL)
    seen: Counter = Counter()
    last_cmd = None
    for k in range(n_steps):
        u = rng.uniform()
        if u < 0.04:
            ctrl.set_goal(random_unreachable(rng))
            seen["goal_unreachable"] += 1
        elif u < 0.08:
            ctrl.set_goal(random_reachable(arm, rng))
            seen["goal_reachable"] += 1
        elif u < 0.10:  # saturating start: chambers and PRA at their limits
            pa = rng.choice([hpn.p_min, hpn.p_max], size=16)
            pp = rng.choice([hpn.pra.p_min, hpn.pra.p_max], size=2)
            plant.reset(pa, pp, rng.uniform(*hpn.pra.stroke))
            ctrl.reset(pa, pp)
            last_cmd = None
            seen["saturated_start"] += 1
        m = plant.measure()
        lost_kind = None
        if rng.uniform() < 0.15:
            lost_kind = BAD_KINDS[rng.integers(len(BAD_KINDS))]
            m = corrupt(m, lost_kind, rng)
        spy.clear()
        cmd = ctrl.step(m)
        st = cmd.status
        flags = st.flags().split(";")
        # every command inside its range, finite, right shape
        assert cmd.arm_pressures.shape == (16,) and cmd.pra_pressures.shape == (2,)
        assert np.all(np.isfinite(cmd.arm_pressures)) and np.all(np.isfinite(cmd.pra_pressures))
        assert np.all(cmd.arm_pressures >= hpn.p_min) and np.all(cmd.arm_pressures <= hpn.p_max)
        assert np.all(cmd.pra_pressures >= hpn.pra.p_min) and np.all(cmd.pra_pressures <= hpn.pra.p_max)
        # the command is the controller's own input state: nothing was clipped on the way out
        assert np.max(np.abs(arm.pressures_to_inputs(cmd.arm_pressures) - ctrl.P)) <= 1.0
        if lost_kind is not None:
            seen["lost"] += 1
            if lost_kind in REJECTED_KINDS:
                assert not st.measurement_lost and f"measurement_rejected:{REJECTED_KINDS[lost_kind]}" in flags
                seen["rejected"] += 1
            else:
                assert st.measurement_lost and "measurement_lost" in flags and not st.measurement_rejected
            assert "hold_last_command" in flags
            assert not spy.arm and not spy.pra  # nothing was computed from the bad frame
            if last_cmd is not None:  # the last command, exactly
                np.testing.assert_array_equal(cmd.arm_pressures, last_cmd.arm_pressures)
                np.testing.assert_array_equal(cmd.pra_pressures, last_cmd.pra_pressures)
                seen["held_exactly"] += 1
        else:
            assert not st.measurement_lost and not st.measurement_rejected
            # every clip / fallback an inner stage reported is in the step's flags
            assert len(spy.arm) == 1
            if spy.arm[0].clipped:
                assert "arm_clipped" in flags
                seen["arm_clipped"] += 1
            if spy.arm[0].fallback:
                assert "allocation_qp_failed_pinv_used" in flags
                seen["allocation_fallback"] += 1
            if any(r.clipped for r in spy.pra):
                assert "pra_clipped" in flags
                seen["pra_clipped"] += 1
            if not st.ik_converged:
                assert f"ik_{st.ik_status}" in flags
                seen["ik_not_converged"] += 1
            if st.goal_unreachable:
                assert "goal_unreachable" in flags
                seen["flagged_unreachable"] += 1
            if not st.estimation_converged:
                assert "estimation_not_converged" in flags and "estimation_best_effort" in flags
            if st.theta_d_clipped:
                assert "theta_d_clipped" in flags
                seen["theta_d_clipped"] += 1
            stroke = hpn.pra.stroke
            assert stroke[0] <= ctrl.last["theta_d"] <= stroke[1]
            assert st.nominal == (st.flags() in ("", "task_step_limited"))
        last_cmd = cmd
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(p.period)
    # the run exercised what it claims to
    assert seen["lost"] >= 0.08 * n_steps and seen["held_exactly"] >= 0.05 * n_steps, seen
    assert seen["rejected"] >= 0.02 * n_steps, seen
    assert seen["goal_unreachable"] >= 2 and seen["saturated_start"] >= 1, seen
    assert seen["arm_clipped"] >= 1, seen
    if preset != "incremental" and solvers.ik != "pinv":
        # goal planning flags the unreachable goals the bounded IK cannot reach (and regulates to the
        # nearest reachable pose); the unbounded pinv IK "reaches" them, see below
        assert seen["flagged_unreachable"] >= 1, seen
    if solvers.ik == "pinv":
        # the paper's unbounded IK "reaches" unreachable goals with infeasible configurations; what
        # is reported then is the PRA reference cut to the stroke and the clipped allocation
        assert seen["theta_d_clipped"] >= 1, seen


def test_lost_measurement_on_first_step_holds_reset_pressures(arm: HPNArm) -> None:
    ctrl = SoftArmController(arm, nominal_params())
    pa = np.linspace(0.2e5, 2.8e5, 16)
    ctrl.reset(pa, [0.3e6, 0.15e6])
    ctrl.set_goal(T_INITIAL)
    cmd = ctrl.step(Measurement(0.0, np.full((4, 4), np.nan), float("nan"), False))
    assert cmd.status.measurement_lost
    # the held command reproduces the applied inputs (the null mode of each segment may differ)
    np.testing.assert_allclose(arm.pressures_to_inputs(cmd.arm_pressures), arm.pressures_to_inputs(pa), atol=1e-6)
    np.testing.assert_array_equal(cmd.pra_pressures, [0.3e6, 0.15e6])


def test_unreachable_goal_reports_binding_limits(arm: HPNArm) -> None:
    plant = make_plant("nominal")
    plant.reset()
    ctrl = SoftArmController(arm, nominal_params())
    ctrl.reset()
    tr = run_closed_loop(ctrl, plant, lie.pose_from_user([0, 0, 900, 0, 0, 0]), 2.0)
    assert all("goal_unreachable" in f for f in tr.flags), tr.flags
    ctrl.set_goal(lie.pose_from_user([0, 0, 900, 0, 0, 0]))
    st = ctrl.step(plant.measure()).status
    # the plan finds no configuration: the nearest reachable pose is regulated, with what binds there
    assert st.goal_unreachable and st.ik_binding
    # straight up beyond full extension: the length limits (full common pressure) bind
    assert any("upper bound" in b or "high common pressure" in b for b in st.ik_binding), st.ik_binding


# ----------------------------------------------------------------------------- typed errors
def test_bad_configuration_raises_typed_errors(arm: HPNArm) -> None:
    with pytest.raises(InputError, match="unknown preset"):
        SoftArmController(arm, preset="fastest")
    with pytest.raises(UnknownSolverError):
        SoftArmController(arm, solvers=SolverConfig(ik="qp:no_such_solver"))
    with pytest.raises(UnknownSolverError):
        SoftArmController(arm, solvers=SolverConfig(ik="nlp:no_such_solver"))
    with pytest.raises(UnknownSolverError):
        SoftArmController(arm, solvers=SolverConfig(allocation="qp:no_such_solver"))
    for cfg in (SolverConfig(ik="newton"), SolverConfig(allocation="nlp:ipopt"), SolverConfig(jacobian="complex"),
                SolverConfig(pbks_mode="offline")):
        with pytest.raises(InputError):
            SoftArmController(arm, solvers=cfg)


def test_bad_goal_and_pressures_raise_typed_errors(arm: HPNArm) -> None:
    ctrl = SoftArmController(arm, nominal_params())
    with pytest.raises(InputError):
        ctrl.step(make_plant("nominal").measure())  # no goal yet
    bad_goals = [np.full((4, 4), np.nan), np.eye(3), T_INITIAL * np.array([[1, 1, 1, 1]] * 3 + [[1, 1, 1, 2]])]
    nan_pos = T_INITIAL.copy()
    nan_pos[0, 3] = np.nan
    bad_goals.append(nan_pos)
    for T in bad_goals:
        with pytest.raises(InputError):
            ctrl.set_goal(T)
    for pa, pp in ((np.zeros(15), None), (np.zeros((4, 4)), None), (np.full(16, np.nan), None),
                   (np.full(16, 4e5), None), (np.full(16, -1e4), None), (None, [0.2e6]),
                   (None, [0.5e6, 0.2e6]), (None, [np.nan, 0.2e6])):
        with pytest.raises(InputError):
            ctrl.reset(pa, pp)
    plant = make_plant("nominal")
    with pytest.raises(InputError):
        run_closed_loop(ctrl, plant, T_INITIAL, -1.0)
    with pytest.raises(QpsoftError):
        run_closed_loop(ctrl, plant, np.full((4, 4), np.nan), 1.0)
