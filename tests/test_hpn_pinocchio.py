"""qpsoft.robots.hpn_pinocchio: the Pinocchio twin and its URDF agree with the CasADi model."""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from qpsoft.errors import InputError
from qpsoft.robots import hpn_pinocchio as hp
from qpsoft.robots.hpn import N_SEG, NQ, HPNArm

N_RANDOM = 120
TOL = 1e-9


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@pytest.fixture(scope="module")
def twin(arm: HPNArm) -> hp.HPNPinocchio:
    return hp.HPNPinocchio.from_params(arm.params)


@pytest.fixture(scope="module")
def urdf_path(arm: HPNArm, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return hp.export_urdf(arm.params, tmp_path_factory.mktemp("urdf") / "hpn_arm.urdf")


@pytest.fixture(scope="module")
def urdf_twin(urdf_path: Path) -> hp.HPNPinocchio:
    return hp.HPNPinocchio.from_urdf(urdf_path)


def random_configs(arm: HPNArm, n: int, seed: int) -> np.ndarray:
    """Inside the configuration box, and half of them far outside it (the kinematics do not care)."""
    lim = arm.configuration_limits()
    rng = np.random.default_rng(seed)
    inside = rng.uniform(lim.lb, lim.ub, size=(n // 2, NQ))
    outside = arm.q0 + rng.uniform(-2.0, 2.0, size=(n - n // 2, NQ))
    return np.vstack([inside, outside])


# ----------------------------------------------------------------------------- ordering
def test_permutation_swaps_theta_x_and_theta_y_per_segment() -> None:
    q = np.arange(NQ, dtype=float)
    q_pin = hp.to_pinocchio_q(q)
    expected = [0]
    for i in range(N_SEG):
        b = 1 + 5 * i
        expected += [b, b + 2, b + 1, b + 3, b + 4]
    np.testing.assert_array_equal(q_pin, expected)
    np.testing.assert_array_equal(hp.from_pinocchio_q(q_pin), q)
    np.testing.assert_array_equal(hp.PIN_FROM_QPSOFT[hp.QPSOFT_FROM_PIN], np.arange(NQ))


def test_joint_order_and_types_follow_eq2(twin: hp.HPNPinocchio) -> None:
    m = twin.model
    assert m.nq == m.nv == NQ
    kinds = [m.joints[j].shortname() for j in range(1, m.njoints)]
    assert kinds == ["JointModelRZ"] + ["JointModelPZ", "JointModelRY", "JointModelRX", "JointModelRZ",
                                        "JointModelPZ"] * N_SEG
    assert list(m.names)[1:3] == ["theta_rot", "seg1_d1"]
    assert m.existFrame(hp.EE_FRAME)


@pytest.mark.parametrize("bad", [np.zeros(20), np.full(21, np.nan)])
def test_bad_configuration_raises(twin: hp.HPNPinocchio, bad: np.ndarray) -> None:
    with pytest.raises(InputError):
        hp.to_pinocchio_q(bad)
    with pytest.raises(InputError):
        twin.fk(bad)


# ----------------------------------------------------------------------------- against the CasADi model
def test_fk_equals_the_casadi_model(arm: HPNArm, twin: hp.HPNPinocchio) -> None:
    np.testing.assert_allclose(twin.fk(arm.q0), arm.fk(arm.q0), atol=TOL)
    for q in random_configs(arm, N_RANDOM, seed=1):
        np.testing.assert_allclose(twin.fk(q), arm.fk(q), atol=TOL, rtol=0)


def test_local_frame_jacobian_equals_jc(arm: HPNArm, twin: hp.HPNPinocchio) -> None:
    for q in random_configs(arm, N_RANDOM, seed=2):
        T, J = twin.fk_jacobian(q)
        T_ref, J_ref = arm.fk_jacobian(q)
        np.testing.assert_allclose(T, T_ref, atol=TOL, rtol=0)
        np.testing.assert_allclose(J, J_ref, atol=TOL, rtol=0)


def test_jacobian_columns_need_the_permutation(arm: HPNArm, twin: hp.HPNPinocchio) -> None:
    # guards the test above against a permutation that is accidentally the identity
    q = random_configs(arm, 2, seed=3)[0]
    J_pin = pin.computeFrameJacobian(twin.model, twin.data, hp.to_pinocchio_q(q), twin.frame_id,
                                     pin.ReferenceFrame.LOCAL)
    assert np.max(np.abs(J_pin - arm.jacobian(q))) > 1e-3
    np.testing.assert_allclose(J_pin[:, hp.QPSOFT_FROM_PIN], arm.jacobian(q), atol=TOL)


# ----------------------------------------------------------------------------- URDF
def test_urdf_is_well_formed(urdf_path: Path) -> None:
    root = ET.parse(urdf_path).getroot()
    joints = root.findall("joint")
    assert len(joints) == NQ + 1  # 21 moving joints + the fixed end-effector joint
    assert sum(j.get("type") == "fixed" for j in joints) == 1
    for j in joints:
        assert j.find("origin").get("xyz") == "0 0 0"  # consecutive joints coincide


def test_urdf_model_equals_the_programmatic_model(twin: hp.HPNPinocchio, urdf_twin: hp.HPNPinocchio) -> None:
    a, b = twin.model, urdf_twin.model
    assert list(a.names) == list(b.names)
    assert [j.shortname() for j in a.joints] == [j.shortname() for j in b.joints]
    np.testing.assert_allclose(a.lowerPositionLimit, b.lowerPositionLimit, rtol=1e-15)
    np.testing.assert_allclose(a.upperPositionLimit, b.upperPositionLimit, rtol=1e-15)
    for ia, ib in zip(a.inertias, b.inertias):
        assert ia.mass == pytest.approx(ib.mass)
        np.testing.assert_allclose(ia.inertia, ib.inertia, atol=1e-15)


def test_urdf_model_kinematics_equal_the_programmatic_model(arm: HPNArm, twin: hp.HPNPinocchio,
                                                            urdf_twin: hp.HPNPinocchio) -> None:
    for q in random_configs(arm, 30, seed=4):
        T_a, J_a = twin.fk_jacobian(q)
        T_b, J_b = urdf_twin.fk_jacobian(q)
        np.testing.assert_allclose(T_b, T_a, atol=1e-12)
        np.testing.assert_allclose(J_b, J_a, atol=1e-12)


def test_limits_are_the_table_i_envelope(arm: HPNArm, twin: hp.HPNPinocchio) -> None:
    q_lo = hp.from_pinocchio_q(twin.model.lowerPositionLimit)
    q_hi = hp.from_pinocchio_q(twin.model.upperPositionLimit)
    assert np.all(q_lo <= arm.q0) and np.all(arm.q0 <= q_hi)
    assert (q_lo[0], q_hi[0]) == pytest.approx(arm.params.pra.stroke)
    np.testing.assert_allclose(q_hi[2::5], arm.params.max_bending)  # θx of each segment
    np.testing.assert_allclose(q_hi[1::5][:N_SEG], arm.params.d1_rest * (1 + arm.params.elongation))


def test_loading_a_missing_or_foreign_urdf_fails(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        hp.load_urdf_model(tmp_path / "absent.urdf")
    other = tmp_path / "other.urdf"
    other.write_text('<robot name="x"><link name="a"/></robot>', encoding="utf-8")
    with pytest.raises(InputError, match=hp.EE_FRAME):
        hp.load_urdf_model(other)


def test_repr(twin: hp.HPNPinocchio) -> None:
    assert "nq=21" in repr(twin)


def test_command_line_export(tmp_path: Path, arm: HPNArm, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli.urdf"
    assert hp.main([str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    q = arm.q0 + 0.1
    np.testing.assert_allclose(hp.HPNPinocchio.from_urdf(out).fk(q), arm.fk(q), atol=TOL)
