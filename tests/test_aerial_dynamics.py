"""Coupling wrench δ and servo torques: Pinocchio cross-check, statics, energy balance, model difference."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from qpsoft.errors import InputError
from qpsoft.lie import exp_so3
from qpsoft.robots.aerial_dynamics import (
    ArmDynamics,
    Body,
    pack_state,
    pinocchio_wrench,
    specific_force,
    static_wrench,
)

G = 9.81


@pytest.fixture(scope="module", params=["complete", "simplified"])
def arm(request: pytest.FixtureRequest) -> ArmDynamics:
    return ArmDynamics.from_yaml(request.param)


@pytest.fixture(scope="module")
def both() -> tuple[ArmDynamics, ArmDynamics]:
    return ArmDynamics.from_yaml("complete"), ArmDynamics.from_yaml("simplified")


def _random_motion(arm: ArmDynamics, rng: np.random.Generator):
    p = arm.delta.sample_workspace(1, rng)[0]
    return {"R_B": exp_so3(rng.normal(size=3)), "v_B": rng.normal(size=3), "a_B": 3 * rng.normal(size=3),
            "omega": 2 * rng.normal(size=3), "domega": 10 * rng.normal(size=3), "q": arm.delta.ik(p),
            "qd": 3 * rng.normal(size=3), "qdd": 50 * rng.normal(size=3)}


def test_body_sets(both) -> None:
    comp, simp = both
    names = [b.name for b in comp.bodies]
    assert len(comp.bodies) == 13 and len(simp.bodies) == 4
    for kind in ("proximal", "elbow", "distal", "wrist"):
        assert sum(n.startswith(kind) for n in names) == 3
    # simplified lumps elbows and wrists and drops the distal links
    assert comp.moving_mass() - simp.moving_mass() == pytest.approx(3 * 0.010)
    # the complete set carries the paper's 0.28 kg moving mass (Sec. IV-B.2)
    assert comp.moving_mass() == pytest.approx(0.28)
    assert simp.moving_mass() == pytest.approx(3 * (0.045 + 0.004) + 0.091 + 3 * 0.004)


def test_matches_pinocchio_newton_euler(arm: ArmDynamics) -> None:
    rng = np.random.default_rng(0)
    for _ in range(10):
        m = _random_motion(arm, rng)
        d, tau = arm.wrench(specific_force(m["R_B"], m["a_B"], G), m["omega"], m["domega"], m["q"], m["qd"], m["qdd"])
        d_pin, tau_pin = pinocchio_wrench(arm, gravity=G, **m)
        assert np.max(np.abs(d - d_pin)) < 1e-9
        assert np.max(np.abs(tau - tau_pin)) < 1e-9


def test_static_weight_wrench_at_rest(arm: ArmDynamics) -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        R_B = exp_so3(rng.normal(size=3))
        q = arm.delta.ik(arm.delta.sample_workspace(1, rng)[0])
        d, _ = arm.wrench(specific_force(R_B, np.zeros(3), G), np.zeros(3), np.zeros(3), q, np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(d, static_wrench(arm, R_B, q, G), atol=1e-12)
        np.testing.assert_allclose(d[:3], arm.moving_mass() * R_B.T @ [0, 0, -G], atol=1e-12)
        # the weight's moment is perpendicular to the weight
        assert abs(d[:3] @ d[3:]) < 1e-12


def test_free_fall_and_rigid_translation(arm: ArmDynamics) -> None:
    q = arm.delta.ik([0.01, -0.02, 0.23])
    z = np.zeros(3)
    d, tau = arm.wrench(z, z, z, q, z, z)  # free fall, arm still: no coupling at all
    assert np.max(np.abs(d)) < 1e-14 and np.max(np.abs(tau)) < 1e-14
    s = np.array([1.0, -2.0, 3.0])  # any specific force acts on the arm as one rigid body
    d, _ = arm.wrench(s, z, z, q, z, z)
    np.testing.assert_allclose(d[:3], -arm.moving_mass() * s, atol=1e-12)


def test_servo_torques_balance_energy(arm: ArmDynamics) -> None:
    """With the base fixed under gravity, τ_D · q̇ = d(T + V)/dt along any joint motion."""
    g_B = np.array([0.0, 0.0, -G])
    q0 = arm.delta.ik([0.0, 0.01, 0.23])
    A, w = np.array([0.15, -0.1, 0.12]), np.array([7.0, 5.0, 9.0])

    def motion(t: float):
        return q0 + A * np.sin(w * t), A * w * np.cos(w * t), -A * w * w * np.sin(w * t)

    def energy(t: float) -> float:
        q, qd, _ = motion(t)
        E = 0.0
        for body, st in zip(arm.bodies, arm.body_states(pack_state(-g_B, np.zeros(3), np.zeros(3), q, qd, np.zeros(3)))):
            c = st["R"] @ body.com
            v = st["do"] + np.cross(st["w"], c)
            I = st["R"] @ body.inertia @ st["R"].T
            E += 0.5 * body.mass * v @ v + 0.5 * st["w"] @ I @ st["w"] - body.mass * g_B @ (st["o"] + c)
        return E

    h = 1e-5
    for t in (0.05, 0.2, 0.37):
        q, qd, qdd = motion(t)
        _, tau = arm.wrench(-g_B, np.zeros(3), np.zeros(3), q, qd, qdd)
        dE = (energy(t + h) - energy(t - h)) / (2 * h)
        assert tau @ qd == pytest.approx(dE, rel=1e-6, abs=1e-8)


def test_body_kinematics_close_the_loops(both) -> None:
    comp, _ = both
    rng = np.random.default_rng(2)
    d = comp.delta
    for _ in range(5):
        q = d.ik(d.sample_workspace(1, rng)[0])
        qd, qdd = rng.normal(size=3), rng.normal(size=3)
        x = pack_state(np.zeros(3), np.zeros(3), np.zeros(3), q, qd, qdd)
        st = {b.name: s for b, s in zip(comp.bodies, comp.body_states(x))}
        for i in (1, 2, 3):
            e, r, w = st[f"elbow{i}"], st[f"distal{i}"], st[f"wrist{i}"]
            # the rod's axis runs elbow → wrist with length l_D, its hinge axis is the elbow block's
            np.testing.assert_allclose(np.linalg.norm(w["o"] - e["o"]), d.l_D, atol=1e-12)
            np.testing.assert_allclose(r["R"][:, 0], (w["o"] - e["o"]) / d.l_D, atol=1e-12)
            np.testing.assert_allclose(r["R"][:, 1], e["R"][:, 1], atol=1e-12)
            for s in (e, r, w):
                np.testing.assert_allclose(s["R"].T @ s["R"], np.eye(3), atol=1e-12)
        # origin rates against finite differences
        h = 1e-6
        xp = pack_state(np.zeros(3), np.zeros(3), np.zeros(3), q + h * qd, qd, qdd)
        xm = pack_state(np.zeros(3), np.zeros(3), np.zeros(3), q - h * qd, qd, qdd)
        for sp, sm, s0 in zip(comp.body_states(xp), comp.body_states(xm), comp.body_states(x)):
            np.testing.assert_allclose((sp["o"] - sm["o"]) / (2 * h), s0["do"], atol=1e-8)
            Rdot = (sp["R"] - sm["R"]) / (2 * h)
            W = Rdot @ s0["R"].T
            np.testing.assert_allclose(0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]),
                                       s0["w"], atol=1e-7)


def _fast_trajectory(arm: ArmDynamics, T: float = 27.0, rate: float = 200.0) -> np.ndarray:
    """EE figure-eight at 1.5–2.5 Hz, ±4 cm, while the base rocks and shakes (Table I style excitation)."""
    d = arm.delta
    c = np.array([0.0, 0.0, 0.235])
    amp, f = np.array([0.04, 0.04, 0.03]), 2 * np.pi * np.array([2.0, 1.5, 2.5])
    n_ax = np.array([1.0, 0.5, 0.2]) / np.linalg.norm([1.0, 0.5, 0.2])
    X = []
    for t in np.arange(0.0, T, 1.0 / rate):
        p, pd, pdd = c + amp * np.sin(f * t), amp * f * np.cos(f * t), -amp * f * f * np.sin(f * t)
        q, qd, qdd = d.joint_motion(p, pd, pdd)
        phi, dphi, ddphi = 0.4 * np.sin(2.0 * t), 0.8 * np.cos(2.0 * t), -1.6 * np.sin(2.0 * t)
        R_B = exp_so3(phi * n_ax)
        a_B = np.array([2.0 * np.sin(3.0 * t), 1.5 * np.cos(2.5 * t), 3.0 * np.sin(4.0 * t)])
        X.append(pack_state(specific_force(R_B, a_B, G), dphi * n_ax, ddphi * n_ax, q, qd, qdd))
    return np.array(X)


def test_simplified_vs_complete_on_fast_trajectory(both) -> None:
    comp, simp = both
    X = _fast_trajectory(comp)
    dc, _ = comp.wrench_batch(X)
    ds, _ = simp.wrench_batch(X)
    rms = lambda a: np.sqrt(np.mean(a * a, axis=0))
    diff, rc = rms(dc - ds), rms(dc)
    print("\nTable I layout, complete vs simplified coupling wrench over 27 s at 200 Hz (fast EE figure-eight):")
    print("          force [N]: x      y      z    | torque [N m]: x      y      z")
    print("RMS comp        " + " ".join(f"{v:6.3f}" for v in rc))
    print("RMS diff        " + " ".join(f"{v:6.3f}" for v in diff))
    assert np.all(diff > 0)
    assert np.all(diff < 0.25 * rc)  # the simplification stays small next to the wrench itself
    # and the batch evaluation is the pointwise one
    d0, _ = comp.wrench(*(X[100, 3 * k:3 * k + 3] for k in range(6)))
    np.testing.assert_allclose(dc[100], d0, atol=1e-12)


def test_bad_input(both) -> None:
    comp, _ = both
    z = np.zeros(3)
    with pytest.raises(InputError):
        comp.wrench(z, z, z, [0.1, 0.2], z, z)
    with pytest.raises(InputError):
        comp.wrench(z, [np.nan, 0, 0], z, z, z, z)
    with pytest.raises(InputError):
        comp.wrench_batch(np.zeros((4, 17)))
    with pytest.raises(InputError):
        ArmDynamics(comp.delta, comp.mount, comp.inertia, model="lumped")


def test_body_merge_parallel_axis() -> None:
    a = Body("a", 1.0, np.zeros(3), np.zeros((3, 3)))
    b = Body("b", 1.0, np.zeros(3), np.zeros((3, 3)))
    m = a.merged(b, np.array([2.0, 0.0, 0.0]))
    np.testing.assert_allclose(m.com, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(m.inertia, np.diag([0.0, 2.0, 2.0]))


def test_compiled_wrench_equals_interpreted_bit_for_bit(both) -> None:
    comp, _ = both
    fast = ArmDynamics.from_yaml("complete", compiled=True)
    assert fast.compiled or shutil.which("cc") is None
    rng = np.random.default_rng(5)
    for _ in range(5):
        m = _random_motion(comp, rng)
        args = (specific_force(m["R_B"], m["a_B"], G), m["omega"], m["domega"], m["q"], m["qd"], m["qdd"])
        for a, b in zip(comp.wrench(*args), fast.wrench(*args)):
            np.testing.assert_array_equal(a, b)


def test_compiling_goes_through_the_one_compile_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("QPSOFT_COMPILE", "0")  # the package-wide switch also holds for the arm dynamics
    arm = ArmDynamics.from_yaml("simplified", compiled=True)
    assert not arm.compiled
    assert arm.wrench_fun is arm._symbolic_fun
