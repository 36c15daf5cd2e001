"""The leaner forms of the System S cycle's small steps give the values, types and errors of the
forms they replace, bit for bit: the PRA's Eq. (13) PID in plain floats and the arm's Eq. (11) PID as
one compiled call, the equivalent-input check,
the reachable limits' right-hand side, the gate's finiteness test on the pose's rows, the arm
allocation's DAQP arrays formed without the task object, PBKS step 1's ρ and the task-step cap."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from qpsoft import lie
from qpsoft.control.allocation import ArmAllocator, IncrementalPID
from qpsoft.control.params import load_control_params
from qpsoft.control.pbks import PBKS
from qpsoft.control.stages.arm import limit_task_step
from qpsoft.control.stages.gate import LOST, arm_frame_rotation, parse_frame
from qpsoft.errors import InputError
from qpsoft.interface import Measurement
from qpsoft.robots import hpn_actuation as actuation
from qpsoft.robots.hpn import HPNArm


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def test_scalar_pid_is_the_array_pid_in_plain_floats() -> None:
    rng = np.random.default_rng(21)
    a, b = IncrementalPID(0.031e6, 0.017e6, 0.042e6), IncrementalPID(0.031e6, 0.017e6, 0.042e6)
    for k in range(400):
        if k % 97 == 0:
            a.reset(), b.reset()
        e = float(rng.normal() * 10.0 ** rng.uniform(-6, 0))
        u = b.scalar(e)
        assert type(u) is float and u == float(a(e)), k
    with pytest.raises(InputError, match="scalar gains"):
        IncrementalPID(np.ones(3), np.ones(3), np.ones(3)).scalar(0.5)


def _check_inputs_reference(P: object) -> np.ndarray:
    """The equivalent-input check as it was: each entry tested for finiteness."""
    P = np.asarray(P, dtype=float).ravel()
    if P.shape != (12,):
        raise InputError("shape")
    if not np.all(np.isfinite(P)):
        raise InputError("NaN or inf")
    return P


def test_equivalent_input_check_accepts_and_rejects_what_it_did() -> None:
    rng = np.random.default_rng(22)
    cases: list[object] = [rng.normal(0.0, 1e5, 12) for _ in range(20)]
    cases += [np.full(12, 1.5e308), np.array([1e308, 1e308] + [0.0] * 10), [1.0] * 12, np.ones((3, 4)),
              np.ones(12, dtype=np.float32), np.array([np.nan] + [0.0] * 11), np.array([np.inf, -np.inf] + [0.0] * 10),
              np.ones(11), "not numbers"]
    for P in cases:
        try:
            ref = _check_inputs_reference(P)
        except (InputError, ValueError) as exc:
            with pytest.raises(type(exc)):
                actuation.check_inputs(P)
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a huge finite P is accepted without an overflow warning
            out = actuation.check_inputs(P)
        assert out.dtype == np.float64 and np.array_equal(out, ref)


def test_reachable_limits_rhs_is_the_concatenated_form(arm: HPNArm) -> None:
    rng = np.random.default_rng(23)
    arm.actuation_limits(arm.q0, np.zeros(12))  # builds the constant parts
    reach = arm._reachable
    for k in range(100):
        q, P = arm.q0 + rng.normal(0.0, 0.2, 21), rng.normal(0.0, 1e5, 12)
        ref = np.concatenate([reach.h_P - reach.G_P @ P + reach.G_q @ q, reach.ties @ q])
        assert np.array_equal(reach.at(q, P).h, ref), k


def test_gate_finiteness_test_on_the_rows_keeps_every_verdict() -> None:
    rng = np.random.default_rng(24)
    R = lie.exp_so3_unchecked(np.array([0.1, -0.2, 0.3]))
    for p, theta in (([0.1, 0.4, 0.3], 0.2), ([1.5e308, 1.5e308, 0.0], 0.1), ([np.nan, 0.0, 0.0], 0.0),
                     ([np.inf, -np.inf, 0.0], 0.0), ([0.0, 0.0, 0.0], np.nan)):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        reason, frame = parse_frame(Measurement(1.0, T, theta, True), 1e-3)
        finite = bool(np.isfinite(T).all()) and math.isfinite(theta)
        assert (reason == LOST) == (not finite)
        if frame is not None:
            assert np.array_equal(frame.T_arm, arm_frame_rotation(theta) @ T)
            assert frame.T_world_ee is not T and np.array_equal(frame.T_world_ee, T)
    T = np.eye(4)
    T[3, 3] = np.nan  # a non-finite entry in the last row is a dropout, not a bad last row
    assert parse_frame(Measurement(1.0, T, 0.0, True), 1e-3) == (LOST, None)
    assert parse_frame(Measurement(1.0, rng.normal(size=(4, 4)), 0.0, True), 1e-3)[0] == "bad_last_row"


def test_daqp_allocation_step_is_the_task_objects(arm: HPNArm) -> None:
    alloc = ArmAllocator(arm, load_control_params().period, "qp:daqp", rotation_weight=0.1)
    rng = np.random.default_rng(25)
    for k in range(100):
        P = arm.pressures_to_inputs(rng.uniform(arm.params.p_min, arm.params.p_max, 16))
        J = arm.jacobian(arm.q0 + np.concatenate([[0.0], rng.normal(0.0, 0.2, 20)]))[:, 1:]
        dq = rng.normal(0.0, 10.0 ** rng.uniform(-4, -1), 20)
        a, b = alloc.allocate(P, dq, J), alloc._daqp(P, alloc._actuated_task(J, dq))
        assert b is not None and np.array_equal(a.P, b.P) and (a.scale, a.clipped) == (b.scale, b.clipped), k


def test_pbks_step_one_rho_is_the_scalar_hypot(arm: HPNArm) -> None:
    pbks = PBKS(arm, load_control_params().pbks)
    rng = np.random.default_rng(26)
    for k in range(100):
        qn, qg = arm.q0[1:] + rng.normal(0.0, 0.3, 20), arm.q0[1:] + rng.normal(0.0, 0.3, 20)
        (_, rho_n), (_, rho_g), _ = pbks._phases(qn, qg)
        tn, tg = arm.fk_arm(qn), arm.fk_arm(qg)
        assert rho_n == float(np.hypot(tn[0, 3], tn[1, 3])) and rho_g == float(np.hypot(tg[0, 3], tg[1, 3])), k


def test_uncut_task_step_is_the_step_itself() -> None:
    v = np.array([1e-4, -2e-4, 0.0, -0.0, 1e-3, 0.0])
    out, cut = limit_task_step(v, 1.0, 1.0)
    assert out.tobytes() == (v * 1.0).tobytes() and not cut


def test_vector_pid_is_the_numpy_form_bit_for_bit() -> None:
    rng = np.random.default_rng(27)
    kp, ki, kd = (rng.uniform(0.0, 2.0, 6) for _ in range(3))
    pid = IncrementalPID(kp, ki, kd)
    e1 = e2 = None
    for k in range(300):
        if k % 101 == 0:
            pid.reset()
            e1 = e2 = None
        if k == 150:
            kp = kp * 0.5  # a gain set anew is the one used from then on
            pid.kp = kp
        e = rng.normal(size=6) * 10.0 ** rng.uniform(-6, 0)
        a = e if e1 is None else e1
        b = a if e2 is None else e2
        ref = kp * (e - a) + ki * e + kd * (e - 2.0 * a + b)
        e2, e1 = a, e
        assert pid(e).tobytes() == ref.tobytes(), k
    with pytest.raises(ValueError):
        pid.ki[0] = 1.0  # the gains are read-only copies
