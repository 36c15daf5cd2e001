"""Independent truth for the coupling wrench (closed-chain Pinocchio model) and the paper's mass budget."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from qpsoft.errors import InputError, NotARotationError
from qpsoft.lie import exp_so3
from qpsoft.params import ModelReader, model_path, models_dir
from qpsoft.robots.aerial_dynamics import ArmDynamics
from qpsoft.robots.delta_masses import mass_budget, manipulator_kg, moving_kg, vehicle_kg
from qpsoft.sim.delta_truth import AXES, DeltaTruth, lumped_agreement, sine_sweep, wrench_errors, write_urdf
from qpsoft.sim.delta_urdf import URDF_FILE, JointFriction

G = 9.81


@pytest.fixture(scope="module")
def truth() -> DeltaTruth:
    return DeltaTruth.from_yaml()


def _random_motion(truth: DeltaTruth, rng: np.random.Generator) -> dict[str, np.ndarray]:
    d = truth.geometry.delta
    return {"R_B": exp_so3(rng.normal(size=3)), "v_B": rng.normal(size=3), "a_B": 3 * rng.normal(size=3),
            "omega": 2 * rng.normal(size=3), "domega": 10 * rng.normal(size=3),
            "q": d.ik(d.sample_workspace(1, rng)[0]), "qd": 3 * rng.normal(size=3),
            "qdd": 50 * rng.normal(size=3)}


# ----------------------------------------------------------------------------- masses (Sec. IV-B.2)
def test_mass_budget_matches_the_paper(truth: DeltaTruth) -> None:
    b = mass_budget()
    assert b.moving_kg == pytest.approx(0.28, abs=1e-12)  # "of which only 0.28 kg is moving"
    assert b.manipulator_kg == pytest.approx(0.72, abs=1e-12)  # "including the mounting base weighs 0.72 kg"
    assert b.vehicle_kg == pytest.approx(4.1, abs=1e-12)  # "mounted on a 4.1 kg flying robot"
    assert b.moving_share < 0.06  # "less than 6 %": 4.1 kg excludes the manipulator
    assert (moving_kg(), manipulator_kg(), vehicle_kg()) == (b.moving_kg, b.manipulator_kg, b.vehicle_kg)
    m = ModelReader(model_path("delta_omav.yaml"))
    assert b.moving_kg == pytest.approx(m.scalar("masses.paper_moving_kg"))
    assert b.manipulator_kg == pytest.approx(m.scalar("masses.paper_manipulator_kg"))
    for key in ("masses.paper_moving_kg", "masses.paper_manipulator_kg", "vehicle.mass_kg", "masses.distal_kg"):
        assert m.tagged(key).source == "paper"
    for key in ("masses.delta_base_kg", "masses.proximal_kg", "masses.platform_kg", "masses.elbow_kg",
                "masses.wrist_kg", "vehicle.inertia_kgm2"):  # apportionments of the paper's totals
        t = m.tagged(key)
        assert t.source == "assumed" and "technical report" not in t.reason
    # the dynamics models carry the same moving mass
    assert truth.moving_mass() == pytest.approx(0.28, abs=1e-12)
    assert ArmDynamics.from_yaml("complete").moving_mass() == pytest.approx(0.28, abs=1e-12)


# ----------------------------------------------------------------------------- (a) cross-check of both codes
def test_lumped_truth_equals_complete_model() -> None:
    worst = lumped_agreement(n=20, seed=3)
    print("\nmax |truth - complete|, lumped bodies, 20 random states:")
    print("  delta " + " ".join(f"{a}={v:.1e}" for a, v in zip(AXES, worst["delta"])))
    print("  tau_D " + " ".join(f"{v:.1e}" for v in worst["tau_D"]))
    assert np.all(worst["delta"] < 1e-9)
    assert np.all(worst["tau_D"] < 1e-9)


# ----------------------------------------------------------------------------- (b) real inertias
def test_real_inertias_give_both_models_an_error(truth: DeltaTruth) -> None:
    arms = {m: ArmDynamics.from_yaml(m) for m in ("complete", "simplified")}
    rms = wrench_errors(truth, arms, sine_sweep(truth.geometry.delta, duration_s=3.0, rate_hz=50.0), G)
    print("\nRMS on a 3 s sine sweep [N, N m]:  " + " ".join(f"{a:>9}" for a in AXES))
    for name in ("truth", "complete", "simplified"):
        print(f"  {name:<10}" + " ".join(f"{v:9.2e}" for v in rms[name]))
    assert np.all(rms["complete"] > 1e-6)  # the complete model now carries real modelling error
    assert np.all(rms["complete"] < rms["simplified"])
    assert np.all(rms["simplified"] < 0.25 * rms["truth"])  # both stay models of the same arm


# ----------------------------------------------------------------------------- (c) loop closure
def test_closure_residual_and_forward_dynamics(truth: DeltaTruth) -> None:
    rng = np.random.default_rng(4)
    for _ in range(10):
        mo = truth.motion(**_random_motion(truth, rng))
        assert mo.residual["position_m"] < 1e-12
        assert mo.residual["velocity_m_s"] < 1e-11
        assert mo.residual["acceleration_m_s2"] < 1e-9
    # Pinocchio's forward constraint dynamics under the truth's joint forces returns the prescribed motion
    tau = truth.generalized_forces(mo)
    a = truth.constraint_dynamics(mo, tau)
    assert np.max(np.abs(a - mo.a)) < 1e-9 * np.max(np.abs(mo.a))


def test_friction_loads_the_servos_but_not_the_vehicle(truth: DeltaTruth) -> None:
    rough = DeltaTruth(dataclasses.replace(truth.geometry, friction=JointFriction(0.01, 0.05)), G)
    smooth = DeltaTruth(dataclasses.replace(truth.geometry, friction=JointFriction()), G)
    m = _random_motion(truth, np.random.default_rng(5))
    r, s = rough.coupling_wrench(**m), smooth.coupling_wrench(**m)
    np.testing.assert_allclose(r.delta, s.delta, atol=1e-12)  # internal forces cancel in the momentum balance
    assert np.max(np.abs(r.tau_D - s.tau_D)) > 1e-3


def test_rotor_reaction_reaches_the_vehicle(truth: DeltaTruth) -> None:
    """One servo accelerating from rest: the rotors add J_r N q̈ about its axis to δ, no force."""
    bare = DeltaTruth(dataclasses.replace(truth.geometry, rotor_inertia=0.0), G)
    z, q, qdd = np.zeros(3), truth.geometry.delta.ik([0.0, 0.0, 0.235]), np.array([40.0, 0.0, 0.0])
    args = (np.eye(3), z, z, z, z, q, z, qdd)
    diff = truth.coupling_wrench(*args).delta - bare.coupling_wrench(*args).delta
    np.testing.assert_allclose(diff[:3], 0.0, atol=1e-12)
    g = truth.geometry
    assert np.linalg.norm(diff[3:]) == pytest.approx(g.rotor_inertia * g.gear_ratio * 40.0, rel=1e-9)
    axis = g.mount.R_D @ np.array([0.0, 1.0, 0.0])  # chain 1's servo axis t_1 in F_B
    assert abs(abs(diff[3:] @ axis) - np.linalg.norm(diff[3:])) < 1e-12


# ----------------------------------------------------------------------------- (d) static hover
def test_static_hover_wrench_is_the_arm_weight(truth: DeltaTruth) -> None:
    rng = np.random.default_rng(6)
    d = truth.geometry.delta
    for _ in range(5):
        R_B, q = exp_so3(rng.normal(size=3)), d.ik(d.sample_workspace(1, rng)[0])
        w = truth.static_wrench(R_B, q)
        f = 0.28 * R_B.T @ [0.0, 0.0, -G]
        np.testing.assert_allclose(w[:3], f, atol=1e-12)
        com = R_B.T @ pin.centerOfMass(truth.model, truth.data, truth.configuration(R_B, q))  # F_B origin at W's
        np.testing.assert_allclose(w[3:], np.cross(com, f), atol=1e-12)
        assert abs(w[:3] @ w[3:]) < 1e-12


# ----------------------------------------------------------------------------- URDF
def test_urdf_file_reads_back_to_the_same_truth(truth: DeltaTruth, tmp_path) -> None:
    before = sorted(p.name for p in models_dir().iterdir())
    path = write_urdf(tmp_path)
    assert path == tmp_path / URDF_FILE and "<robot" in path.read_text()
    assert sorted(p.name for p in models_dir().iterdir()) == before
    again = DeltaTruth.from_urdf_file(path, truth.geometry, G)
    m = _random_motion(truth, np.random.default_rng(7))
    a, b = truth.coupling_wrench(**m), again.coupling_wrench(**m)
    np.testing.assert_allclose(a.delta, b.delta, atol=1e-12)
    np.testing.assert_allclose(a.tau_D, b.tau_D, atol=1e-12)


# ----------------------------------------------------------------------------- (e) bad input
def test_bad_input_names_the_argument(truth: DeltaTruth) -> None:
    m = _random_motion(truth, np.random.default_rng(8))
    for name, bad in (("q", [0.1, 0.2]), ("v_B", [np.nan, 0.0, 0.0]), ("qdd", [0.0, np.inf, 0.0]),
                      ("omega", np.zeros((3, 1)))):
        with pytest.raises(InputError, match=name):
            truth.coupling_wrench(**{**m, name: bad})
    with pytest.raises(NotARotationError, match="R_B"):
        truth.coupling_wrench(**{**m, "R_B": 2.0 * np.eye(3)})
    with pytest.raises(InputError, match="tau"):
        truth.constraint_dynamics(truth.motion(**m), np.zeros(3))
    with pytest.raises(InputError, match="gravity"):
        DeltaTruth(truth.geometry, gravity=float("nan"))
    with pytest.raises(InputError, match="JointFriction"):
        JointFriction(viscous=-1.0)
    with pytest.raises(InputError, match="duration_s"):
        sine_sweep(truth.geometry.delta, duration_s=0.0)
