"""The plant's compiled pieces equal the Python and Pinocchio ones to rounding: the arm's g(q),
residual, LOCAL Jacobian, tool pose and lock error (sim/arm_gravity.py) and the rest shape of a
frame (sim/rest_frame.py).

Tolerance: 1e-12 relative to the largest entry of the reference (observed ≲ 1e-15: the compiled code
sums in another order than Pinocchio's recursions and BLAS).
"""

from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
import pytest

from qpsoft import lie
from qpsoft.errors import InputError
from qpsoft.sim.arm_gravity import ArmGravity
from qpsoft.sim.honeycomb import RestMemory
from qpsoft.sim.hpn_plant import ArmStatics, load_plant_params
from qpsoft.sim.rest_frame import RestFrame

RTOL = 1e-12


def close(a: np.ndarray, b: np.ndarray) -> bool:
    """|a − b| ≤ RTOL · max |b| (every entry)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= RTOL * max(np.max(np.abs(b)), 1e-300)))


@pytest.fixture(scope="module")
def params():
    return load_plant_params()


def make_statics(params) -> ArmStatics:
    return ArmStatics(params.hpn, params.arm, params.chambers, params.honeycomb)


def random_q(st: ArmStatics, rng: np.random.Generator) -> np.ndarray:
    x_rest, _ = st.rest_and_stiffness(rng.uniform(0.0, 3e5, 16))
    return np.r_[rng.uniform(-1.5, 1.5), x_rest + rng.normal(0.0, 0.05, st.nq - 1)]


@pytest.mark.parametrize("payload, direction", [(0.0, (0.0, 0.0, -1.0)), (0.5, (0.0, 0.0, -1.0)),
                                                (0.2, (1.0, -0.5, -0.3))])
def test_gravity_and_free_residual_equal_pinocchio(params, payload, direction) -> None:
    st = make_statics(params)
    st.set_payload(payload)
    st.set_gravity(9.81, np.array(direction))
    ag = ArmGravity(st.model, st.tool)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = random_q(st, rng)
        x_rest, k = st.rest_and_stiffness(rng.uniform(0.0, 3e5, 16))
        ag.q[:], ag.x_rest[:], ag.k[:] = q, x_rest, k
        g, F, res = ag()
        g_ref = pin.computeGeneralizedGravity(st.model, st.data, q)
        F_ref = k * (q[1:] - x_rest) + g_ref[1:]
        assert close(g, g_ref)
        assert close(F, F_ref)
        assert abs(res - np.max(np.abs(F_ref))) <= RTOL * np.max(np.abs(F_ref))


def test_loaded_residual_jacobian_pose_and_lock_error_equal_the_python_ones(params) -> None:
    st = make_statics(params)
    st.set_payload(0.2)
    ag = ArmGravity(st.model, st.tool)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = random_q(st, rng)
        x_rest, k = st.rest_and_stiffness(rng.uniform(0.0, 3e5, 16))
        load = rng.normal(0.0, 1.0, 6)
        T_lock = st.tool_pose(q[0], q[1:] + rng.normal(0.0, 0.01, st.nq - 1))  # near the current pose
        ag.q[:], ag.x_rest[:], ag.k[:], ag.load[:] = q, x_rest, k, load
        ag.set_lock(T_lock)
        g, F, J, T, c, cos_angle, res_f, res_c = ag.loaded()
        pin.computeJointJacobians(st.model, st.data, q)
        J_ref = pin.getJointJacobian(st.model, st.data, st.tool, pin.ReferenceFrame.LOCAL)
        T_ref = st.data.oMi[st.tool].homogeneous
        g_ref = pin.computeGeneralizedGravity(st.model, st.data, q)
        F_ref = k * (q[1:] - x_rest) + g_ref[1:] - J_ref[:, 1:].T @ load
        c_ref = lie.pose_error_unchecked(T_lock, T_ref)
        assert close(J, J_ref) and close(T, T_ref) and close(g, g_ref) and close(F, F_ref)
        assert np.all(np.abs(c - c_ref) <= RTOL * max(np.max(np.abs(c_ref)), 1.0))
        assert cos_angle > lie._NEAR_PI_COS
        assert abs(res_f - np.max(np.abs(F_ref))) <= RTOL * np.max(np.abs(F_ref))
        assert abs(res_c - np.max(np.abs(c_ref))) <= RTOL * max(np.max(np.abs(c_ref)), 1.0)


def test_lock_error_near_a_half_turn_takes_the_general_log(params) -> None:
    """cos θ < lie._NEAR_PI_COS: the statics' residual uses lie's general code, as before."""
    st = make_statics(params)
    x_rest, k = st.rest_and_stiffness(np.full(16, 1e5))
    T_lock = st.tool_pose(0.0, x_rest)
    flip = np.eye(4)
    flip[:3, :3] = lie.exp_so3_unchecked(np.array([0.0, 0.0, np.pi - 1e-3]))
    T_lock = T_lock @ flip  # the current pose is nearly half a turn from the lock
    st._q[0] = 0.0
    st._gravity.x_rest[:], st._gravity.k[:] = x_rest, k
    st._gravity.set_lock(T_lock)
    _, c, _, _, _, res_c = st._evaluate(x_rest, np.zeros(6), x_rest, k, np.zeros(6), True, T_lock)
    c_ref = lie.pose_error_unchecked(T_lock, st.tool_pose(0.0, x_rest))
    assert close(c, c_ref) and res_c == float(np.max(np.abs(c)))


def test_unsupported_joints_are_refused_by_name() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "floating")
    with pytest.raises(InputError, match="floating"):
        ArmGravity(model, 1)


def test_rest_frame_equals_segment_rest_memory_and_expand(params) -> None:
    st = make_statics(params)
    memory = RestMemory(params.honeycomb, params.hpn.length)
    memory.reset(st.segment_rest_state(np.zeros(16))[0])
    twin = copy.deepcopy(memory)
    frame = RestFrame(st, memory)
    rng = np.random.default_rng(5)
    for i in range(60):
        p = rng.uniform(0.0, 3e5, 16)
        if i % 5 == 0:
            p[4 * (i % 4):4 * (i % 4) + 4] = 0.0  # a vented segment: |M| = 0
        dt = 1.0 / 60.0 if i % 7 else 0.3
        x_rest, k = frame(p, dt)
        rest, scale = st.segment_rest_state(p)
        x_ref, k_ref = st.expand(twin.update(rest, dt), scale)
        assert close(x_rest, x_ref) and close(k, k_ref)
        assert close(memory.y, twin.y) and close(memory.c, twin.c)
        twin.y, twin.c = memory.y.copy(), memory.c.copy()  # each step from the same memory


@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_axis_inertia_and_pose_equal_the_crba_and_forward_kinematics(params, payload) -> None:
    st = make_statics(params)
    st.set_payload(payload)
    rng = np.random.default_rng(6)
    for _ in range(10):
        q = random_q(st, rng)
        M00, T = st.inertia_and_pose(q[0], q[1:])
        assert abs(M00 - pin.crba(st.model, st.data, q)[0, 0]) <= RTOL * M00
        assert close(T, st.tool_pose(q[0], q[1:]))


def test_a_chain_without_the_rotor_first_is_refused_by_name() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelPZ(), pin.SE3.Identity(), "slider")
    with pytest.raises(InputError, match="slider"):
        ArmGravity(model, 1)


def test_fabricated_units_share_one_compiled_rest_shape_with_their_own_constants() -> None:
    from qpsoft.sim import make_plant

    a, b = (make_plant("default", seed=1, robot_seed=unit) for unit in (3, 4))
    assert a.rest_frame._f is b.rest_frame._f  # one compile for every unit of one structure
    assert not np.array_equal(a.statics.rest_model.loads, b.statics.rest_model.loads)  # scattered units
    rng = np.random.default_rng(7)
    for plant in (a, b):
        twin = copy.deepcopy(plant.memory)
        for _ in range(5):
            p = rng.uniform(0.0, 3e5, 16)
            x_rest, k = plant.rest_frame(p, 1.0 / 60.0)
            rest, scale = plant.statics.segment_rest_state(p)
            x_ref, k_ref = plant.statics.expand(twin.update(rest, 1.0 / 60.0), scale)
            assert close(x_rest, x_ref) and close(k, k_ref)
            twin.y, twin.c = plant.memory.y.copy(), plant.memory.c.copy()
