"""PBKS (Alg. 1 of seed 000): κ, the phase-constrained arm target, PBKS off, phase unwrapping.

Invariants (DESIGN §4): Φ(q_d) = φ_d whenever the phase constraint binds; q_d → q_g as φ_d → φ_g;
with PBKS off, q_d = q_g and θ_d = θ_g. A target across the −y cut of atan2 converges with the
unwrapped phase and fails with the paper's principal values.
"""

from __future__ import annotations

import itertools
from dataclasses import fields, replace

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.controller import SoftArmController, SolverConfig
from qpsoft.control.params import ControlParams, load_control_params
from qpsoft.control.pbks import PBKS, PBKSState, kappa
from qpsoft.robots.hpn import TORSION_IDX_ARM, HPNArm
from qpsoft.sim.hpn_plant import make_plant

TOL_MM, TOL_DEG = 0.05, 0.01


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@pytest.fixture(scope="module")
def params():
    return load_control_params()


def alg1(params):
    """The packaged PBKS settings without the rotor-bounded arm progress: Alg. 1 as published
    (the bound has its own tests, test_control_pbks_bound.py)."""
    return replace(params.pbks, progress_margin=0.0)


# the nominal plant's PRA is a frictionless static spring: integral-dominated gains, and the
# stiction/friction compensations of the packaged settings (chosen for the dynamic vane rotor of the
# default plant) switched off, where the settings have them
NOMINAL_PRA = {"pra_kp": 0.05e6, "pra_ki": 0.12e6, "pra_kd": 0.0, "pra_friction_ff": 0.0, "pra_handoff": 0.0,
               "pra_slip_threshold": 0.0}
# and the arm's dead-band, which exists for the default plant's mocap noise and TPU play (the nominal
# plant has neither; the 0.05 mm bar lies far inside it)
NOMINAL_ARM = {"arm_deadband_pos": 0.0, "arm_deadband_rot": 0.0}


def nominal_params():
    """Packaged settings with the PRA loop for the nominal plant's static PRA (a spring, no rotor
    dynamics or friction): the packaged PRA gains, friction feed-forward and hand-off are chosen
    for the dynamic vane rotor of the default plant. Arm gains, limits and period are unchanged;
    the arm's dead-band is off (:data:`NOMINAL_ARM`)."""
    names = {f.name for f in fields(ControlParams)}
    return replace(load_control_params(), **{k: v for k, v in {**NOMINAL_PRA, **NOMINAL_ARM}.items() if k in names})


def bent_inputs(alpha: float, r: float = 1.2e5, pz: float = 1.5e5) -> np.ndarray:
    """Equivalent inputs bending every segment the same way (α = 0: the arm points along −y)."""
    return np.tile([r * np.cos(alpha), r * np.sin(alpha), pz], 4)


def random_pair(arm: HPNArm, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two actuated arm configurations with well-defined, distinct phases."""
    while True:
        a, b = rng.uniform(-np.pi, np.pi, 2)
        if abs(lie.wrap_angle(a - b)) < np.radians(30):
            continue
        qa = arm.q_arm_from_inputs(bent_inputs(a, rng.uniform(0.6e5, 1.4e5), rng.uniform(1.0e5, 2.0e5)))
        qb = arm.q_arm_from_inputs(bent_inputs(b, rng.uniform(0.6e5, 1.4e5), rng.uniform(1.0e5, 2.0e5)))
        return qa, qb


# ----------------------------------------------------------------------------- κ (Alg. 1 step 3)
def test_kappa_properties(params) -> None:
    s = params.pbks
    assert s.k_min == pytest.approx(0.03)  # the paper's value, from the model file
    eps, k_min = s.eps_phi, s.k_min
    assert kappa(0.0, 0.5 * eps, eps, k_min) == 1.0  # |d| < ε: synchronised
    assert kappa(-5.0, -0.5 * eps, eps, k_min) == 1.0
    assert kappa(0.3, 1.0, eps, k_min) == pytest.approx(0.3)  # the progress ratio in between
    assert kappa(-0.3, -1.0, eps, k_min) == pytest.approx(0.3)  # sign-symmetric
    assert kappa(2.0, 1.0, eps, k_min) == 1.0  # overshoot clipped to 1
    assert kappa(-0.5, 1.0, eps, k_min) == k_min  # moving away: never below k_min
    assert kappa(0.0, 1.0, eps, k_min) == k_min  # no progress: still k_min, never a stall
    rng = np.random.default_rng(3)
    for _ in range(200):
        d = rng.uniform(-3, 3)
        k = kappa(rng.uniform(-3, 3), d, eps, k_min)
        assert k_min <= k <= 1.0


# ----------------------------------------------------------------------------- step 5 invariants
@pytest.mark.parametrize("mode", ["realtime", "exact", "exact_nlp"])
def test_phase_constraint_holds_when_binding(arm: HPNArm, params, mode: str) -> None:
    pbks = PBKS(arm, alg1(params), "exact" if mode.startswith("exact") else "realtime",
                nlp_solver="ipopt" if mode == "exact_nlp" else None)
    rng = np.random.default_rng(11)
    k_min = params.pbks.k_min
    for _ in range(8):
        q_n, q_g = random_pair(arm, rng)
        # passive torsion measured; global IK (Eq. 9) hands PBKS a q_g with q_n's torsion
        q_n[TORSION_IDX_ARM] = q_g[TORSION_IDX_ARM] = rng.uniform(-0.15, 0.15, len(TORSION_IDX_ARM))
        pbks.reset(q_n, 0.0)
        # the PRA has far to go and has not moved: k_rot = k_min holds the phase reference back
        r = pbks.step(q_g, np.radians(90.0), q_n, 0.0)
        assert r.k_rot == pytest.approx(k_min)
        # Alg. 1 step 4 by hand from the reset state (φ_d = φ_n): φ_d = φ_n + k_min (φ_g − φ_n)
        phi_n = arm.phase(q_n)
        phi_g = lie.unwrap_to(arm.phase(q_g), phi_n)
        assert r.phi_d == pytest.approx(phi_n + k_min * (phi_g - phi_n), abs=1e-12)
        assert abs(phi_g - r.phi_d) > params.pbks.eps_phi  # so the constraint must bind
        assert r.binding, r.status
        phi_qd = lie.unwrap_to(arm.phase(r.q_d_arm), r.phi_d)
        assert phi_qd == pytest.approx(r.phi_d, abs=1e-6), r.status
        # torsion coordinates are not actuated: the target keeps the measured (non-zero) ones
        assert np.min(np.abs(q_n[TORSION_IDX_ARM])) > 0.0
        np.testing.assert_allclose(r.q_d_arm[TORSION_IDX_ARM], q_n[TORSION_IDX_ARM], atol=1e-6)


@pytest.mark.parametrize("mode", ["realtime", "exact"])
def test_target_tends_to_goal_as_phase_reference_reaches_goal_phase(arm: HPNArm, params, mode: str) -> None:
    pbks = PBKS(arm, alg1(params), mode)
    k_min = params.pbks.k_min
    q_n, q_g = random_pair(arm, np.random.default_rng(5))
    pbks.reset(q_n, 0.0)
    phi_n = pbks.state.phi_n
    phi_g = lie.unwrap_to(arm.phase(q_g), phi_n)
    T_g = arm.fk_arm(q_g)
    dist_q, dist_pose = [], []
    for s in (0.2, 0.5, 0.8, 0.95, 0.99, 1.0):
        want = phi_n + s * (phi_g - phi_n)  # the φ_d this cycle should produce (k_rot = k_min)
        prev = (want - k_min * phi_g) / (1.0 - k_min)
        pbks.state = PBKSState(0.0, phi_n, 0.0, prev)
        r = pbks.step(q_g, np.radians(90.0), q_n, 0.0)
        assert r.phi_d == pytest.approx(want, abs=1e-9)
        dist_q.append(float(np.linalg.norm(r.q_d_arm - q_g)))
        dist_pose.append(lie.error_norms(lie.pose_error_unchecked(arm.fk_arm(r.q_d_arm), T_g))[0])
    # φ_d = φ_g: the target is q_g itself
    assert dist_q[-1] == 0.0
    # and on the way there the target approaches the goal (the real-time reading's path is a
    # pseudoinverse path, so it approaches the goal pose; the exact reading approaches q_g itself)
    dist = dist_q if mode == "exact" else dist_pose
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(dist)), dist
    assert dist[-2] < 0.1 * dist[0], dist


def test_pbks_off_gives_global_ik_goal(arm: HPNArm) -> None:
    """no_pbks: the arm tracks q_g (e_k of Eq. 11 against fk(q_g)) and the PRA θ_g, every cycle."""
    p = nominal_params()
    T0 = lie.pose_from_user([0, 450, 300, -90, 0, 0])
    T_goal = lie.transform(lie.rot_z(np.radians(50.0))) @ T0
    results = {}
    for preset in ("no_pbks", "full"):
        plant = make_plant("nominal")
        plant.reset(arm.inputs_to_pressures(bent_inputs(np.radians(180.0))), None, 0.0)
        ctrl = SoftArmController(arm, p, preset=preset)
        ctrl.reset(plant.truth().arm_commands_Pa, plant.truth().pra_commands_Pa)
        ctrl.set_goal(T_goal)
        solved = []
        inner = ctrl.global_ik

        def recording_ik(*args, _inner=inner, _solved=solved, **kwargs):
            res = _inner(*args, **kwargs)
            _solved.append(res)
            return res

        ctrl.global_ik = recording_ik  # records the q_g each cycle used
        gaps = []
        for _ in range(6):
            m = plant.measure()
            solved.clear()
            cmd = ctrl.step(m)
            assert len(solved) == 1  # no PRA hand-off re-solve with these settings
            q_n = ctrl.last["q_n"]
            q_g = solved[0].q
            T_n_arm = lie.transform(lie.rot_z(q_n[0]).T) @ np.asarray(m.T_world_ee)
            e_g = lie.pose_error_unchecked(T_n_arm, arm.fk_arm(q_g[1:]))
            theta_g = float(np.clip(q_g[0], *arm.params.pra.stroke))
            gaps.append((float(np.max(np.abs(ctrl.last["e_arm"] - e_g))), abs(ctrl.last["theta_d"] - theta_g)))
            plant.command(cmd.arm_pressures, cmd.pra_pressures)
            plant.advance(p.period)
        results[preset] = np.array(gaps)
    np.testing.assert_array_equal(results["no_pbks"], 0.0)
    # with PBKS on, the same situation gives a synchronised (different) target: the check can fail
    assert np.max(results["full"][:, 1]) > np.radians(1.0)
    assert np.max(results["full"][:, 0]) > 1e-3


# ----------------------------------------------------------------------------- phase unwrapping
def test_measured_phase_is_continuous_across_the_cut(arm: HPNArm, params) -> None:
    unwrapped = PBKS(arm, alg1(params), unwrap=True)
    principal = PBKS(arm, alg1(params), unwrap=False)
    alphas = np.radians(np.linspace(20.0, -20.0, 21))  # the arm sweeps through −y
    phases = {k: [] for k in ("u", "p")}
    unwrapped.reset(arm.q_arm_from_inputs(bent_inputs(alphas[0])), 0.0)
    for a in alphas:
        q = arm.q_arm_from_inputs(bent_inputs(a))
        phases["u"].append(unwrapped.measured_phase(q))
        phases["p"].append(principal.measured_phase(q))
    du, dp = np.diff(phases["u"]), np.diff(phases["p"])
    assert np.max(np.abs(du)) < np.radians(10.0)  # continuous, beyond π
    assert max(phases["u"]) > np.pi + np.radians(10.0)
    assert np.max(np.abs(dp)) > np.radians(300.0)  # the principal value jumps by ~2π at the cut


def run_across_cut(arm: HPNArm, unwrap: bool) -> dict[str, float]:
    """Start with the arm pointing just past −y (Φ ≈ 170°), goal at Φ ≈ −170° with a 40° PRA roll."""
    p = nominal_params()
    P_s, P_g = bent_inputs(np.radians(12.0)), bent_inputs(np.radians(-12.0))
    T_goal = arm.fk(arm.full_q(arm.q_arm_from_inputs(P_g), np.radians(40.0)))
    plant = make_plant("nominal")
    plant.reset(arm.inputs_to_pressures(P_s), None, 0.0)
    ctrl = SoftArmController(arm, p, preset="full", solvers=SolverConfig(unwrap_phase=unwrap))
    ctrl.reset(plant.truth().arm_commands_Pa, plant.truth().pra_commands_Pa)
    ctrl.set_goal(T_goal)
    e0 = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))[0]
    min_abs_phase, peak = np.inf, 0.0
    for _ in range(300):  # 30 s
        cmd = ctrl.step(plant.measure())
        plant.command(cmd.arm_pressures, cmd.pra_pressures)
        plant.advance(p.period)
        truth = plant.truth()
        min_abs_phase = min(min_abs_phase, abs(arm.phase(truth.q[1:])))
        peak = max(peak, lie.error_norms(lie.pose_error_unchecked(truth.T_world_ee, T_goal))[0])
    mm, deg = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))
    return {"mm": mm, "deg": deg, "min_abs_phase_deg": float(np.degrees(min_abs_phase)), "initial_mm": e0,
            "peak_mm": peak}


@pytest.mark.slow
def test_target_across_the_cut_converges_with_unwrapping(arm: HPNArm) -> None:
    r = run_across_cut(arm, unwrap=True)
    assert r["mm"] <= TOL_MM and r["deg"] <= TOL_DEG, r
    assert r["min_abs_phase_deg"] > 165.0, r  # the arm crossed −y the short way (~20° of phase)
    assert r["peak_mm"] <= r["initial_mm"] + 1.0, r  # and never moved away from the goal


@pytest.mark.slow
def test_principal_value_phase_goes_the_long_way_across_the_cut(arm: HPNArm) -> None:
    """The paper's principal value sees a −340° phase distance instead of +20°: the phase reference
    sweeps the long way round, so the arm first swings away from −y toward +y and the pose error
    grows far beyond the initial error. (Whether the loop recovers afterwards depends on the IK: with
    the bounded IK falling back to the model limits it re-converges on another branch within the
    30 s; what is asserted is the detour, which unwrapping removes.)"""
    r = run_across_cut(arm, unwrap=False)
    assert r["min_abs_phase_deg"] < 150.0, r  # ≥ 20° the wrong way from the start phase (~170°)
    assert r["peak_mm"] > 1.5 * r["initial_mm"], r
