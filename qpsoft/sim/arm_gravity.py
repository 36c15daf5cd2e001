"""The arm's generalized gravity and equilibrium residual, compiled: g(q) = ∂V/∂q of the potential
V(q) = −Σᵢ mᵢ g₀ᵀ cᵢ(q) (cᵢ the world position of body i's centre of mass) and the residual ∇U = K (x −
x_rest) + g_x(q) − J_xᵀ (w + λ) of :meth:`.arm_statics.ArmStatics.solve` (DESIGN §5) with its ‖·‖∞,
the tool's LOCAL Jacobian and pose and the locked end's pose error (Eq. 5–6); and the arm's inertia
about the PRA axis M₀₀ with the tool pose.

Pinocchio's ``computeGeneralizedGravity``, ``getJointJacobian`` (LOCAL) and the CRBA give the same
quantities; here the chain's forward kinematics is written once as a CasADi SX expression from the
Pinocchio model (its joints, placements, masses, centres of mass and inertias), g(q) by reverse-mode
differentiation, compiled (:func:`qpsoft.compiled.compile_function`: C once per code hash, the
virtual machine without a compiler) and evaluated through preallocated buffers. The body
parameters and the gravity vector are inputs, so a payload or a gravity change is a write of the
parameter block, not a new function. Results equal Pinocchio's and lie's to rounding
(tests/test_sim_compiled_statics.py).

Packed input (one buffer shared by the three functions): ``[q (nq), x_rest (nq − 1), K (nq − 1), g₀ (3),
m (nb), c (3 nb), w + λ (6), R_lock (9, row-major), p_lock (3), I (9 nb)]`` over the ``nb = njoints −
1`` bodies.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from .. import lie
from ..compiled import BACKEND_COMPILED, BACKEND_VM, compile_function
from ..errors import InputError

__all__ = ["ArmGravity"]

_AXES = {"RX": 0, "RY": 1, "RZ": 2, "PX": 0, "PY": 1, "PZ": 2}


def _rotation(axis: int, c: ca.SX, s: ca.SX) -> ca.SX:
    """R_axis(θ) from c = cos θ, s = sin θ."""
    R = ca.SX.eye(3)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _joint_kinds(model: pin.Model) -> list[tuple[str, int]]:
    """(R or P, axis) of every joint after the universe; InputError on any other kind."""
    kinds = []
    for j in range(1, model.njoints):
        name = model.joints[j].shortname().removeprefix("JointModel")
        if name not in _AXES or model.joints[j].nq != 1:
            raise InputError(f"arm gravity: joint {j} ({model.names[j]}) is {name}; only single-axis "
                             f"revolute (RX, RY, RZ) and prismatic (PX, PY, PZ) joints are supported")
        kinds.append((name[0], _AXES[name]))
    return kinds


def _n_in(model: pin.Model) -> int:
    """Length of the packed input (module text)."""
    return 3 * model.nq - 2 + 3 + 4 * (model.njoints - 1) + 18 + 9 * (model.njoints - 1)


def _build(model: pin.Model, tool: int) -> tuple[ca.Function, ca.Function, ca.Function]:
    """The free-end, loaded-end and axis-inertia SX functions of the module text for ``model``."""
    nq, nb = model.nq, model.njoints - 1
    n = nq - 1
    u = ca.SX.sym("u", _n_in(model))
    q, x_rest, k = u[:nq], u[nq:nq + n], u[nq + n:nq + 2 * n]
    g0 = u[nq + 2 * n:nq + 2 * n + 3]
    mass = u[nq + 2 * n + 3:nq + 2 * n + 3 + nb]
    # column b: body b's centre of mass (its joint's frame)
    lever = ca.reshape(u[nq + 2 * n + 3 + nb:nq + 2 * n + 3 + 4 * nb], 3, nb)
    R = [ca.SX.eye(3)]  # oMi of the universe
    p = [ca.SX.zeros(3)]
    V = ca.SX(0.0)
    for j, (kind, axis) in enumerate(_joint_kinds(model), start=1):
        M = model.jointPlacements[j]
        parent = model.parents[j]
        Rj = ca.mtimes(R[parent], ca.DM(M.rotation))  # oMparent · placement
        pj = p[parent] + ca.mtimes(R[parent], ca.DM(M.translation))
        qj = q[model.joints[j].idx_q]
        if kind == "R":
            Rj = ca.mtimes(Rj, _rotation(axis, ca.cos(qj), ca.sin(qj)))
        else:
            pj = pj + Rj[:, axis] * qj
        R.append(Rj)
        p.append(pj)
        com = pj + ca.mtimes(Rj, lever[:, j - 1])
        V = V - mass[j - 1] * ca.dot(g0, com)  # V = −Σ mᵢ g₀ᵀ cᵢ
    g = ca.gradient(V, q)
    F = k * (q[1:] - x_rest) + g[1:]  # ∇U of a free end
    free = ca.Function("arm_gravity", [u], [ca.vertcat(g, F, ca.mmax(ca.fabs(F)))])
    base = nq + 2 * n + 3 + 4 * nb
    load, R_lock, p_lock = u[base:base + 6], ca.reshape(u[base + 6:base + 15], 3, 3).T, u[base + 15:base + 18]
    J = _local_jacobian(model, tool, R, p, q)
    F_loaded = F - ca.mtimes(J[:, 1:].T, load)  # ∇U − J_xᵀ (w + λ)
    c, cos_angle = _lock_error(R_lock, p_lock, R[tool], p[tool])
    out = ca.vertcat(g, F_loaded, ca.vec(J), ca.vec(R[tool].T), p[tool], c, cos_angle,
                     ca.mmax(ca.fabs(F_loaded)), ca.mmax(ca.fabs(c)))
    inertia = ca.reshape(u[base + 18:], 9, nb)  # column b: body b's rotational inertia about its centre
    M00 = _axis_inertia(R, p, mass, lever, inertia)
    pose = ca.Function("arm_axis_inertia", [u], [ca.vertcat(M00, ca.vec(R[tool].T), p[tool])])
    return free, ca.Function("arm_gravity_loaded", [u], [out]), pose


def _axis_inertia(R: list, p: list, mass: ca.SX, lever: ca.SX, inertia: ca.SX) -> ca.SX:
    """M₀₀ = q̇ᵀ M q̇ at q̇ = e₀ (the first joint, revolute, turning at 1 rad/s): Σᵢ mᵢ |ω × (cᵢ − o)|² +
    ωᵀ Rᵢ Iᵢ Rᵢᵀ ω over the bodies, ω and o the first joint's world axis and origin."""
    omega, origin = R[1][:, 2], p[1]  # checked to be an RZ joint by ArmGravity
    total = ca.SX(0.0)
    for b in range(1, len(R)):
        v = ca.cross(omega, p[b] + ca.mtimes(R[b], lever[:, b - 1]) - origin)
        w = ca.mtimes(R[b].T, omega)  # ω in the body frame
        I_b = ca.reshape(inertia[:, b - 1], 3, 3)
        total = total + mass[b - 1] * ca.dot(v, v) + ca.dot(w, ca.mtimes(I_b, w))
    return total


def _local_jacobian(model: pin.Model, tool: int, R: list, p: list, q: ca.SX) -> ca.SX:
    """The tool joint's Jacobian in its own frame (Pinocchio LOCAL, (6, nq)): column j of a joint on
    the tool's support, revolute [Rᵀ(a × (p_tool − o)); Rᵀ a], prismatic [Rᵀ a; 0] (a, o its world
    axis and origin, R the tool's rotation)."""
    J = ca.SX.zeros(6, model.nq)
    Rt = R[tool].T
    for j, (kind, axis) in enumerate(_joint_kinds(model), start=1):
        if j not in model.supports[tool]:
            continue
        a = R[j][:, axis]
        col = model.joints[j].idx_v
        if kind == "R":
            J[:3, col] = ca.mtimes(Rt, ca.cross(a, p[tool] - p[j]))
            J[3:, col] = ca.mtimes(Rt, a)
        else:
            J[:3, col] = ca.mtimes(Rt, a)
    return J


def _lock_error(R_a: ca.SX, p_a: ca.SX, R_b: ca.SX, p_b: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(:func:`qpsoft.lie.pose_error_unchecked` (Eq. 5–6) of pose a → b away from a half turn, cos θ):
    [R_aᵀ (p_b − p_a); Log(R_aᵀ R_b)] with the SO(3) Log's series below ``lie._SMALL``; the caller
    takes the general code where cos θ < ``lie._NEAR_PI_COS``."""
    Rr = ca.mtimes(R_a.T, R_b)  # Eq. (5)
    cos_angle = 0.5 * ((Rr[0, 0] + Rr[1, 1]) + Rr[2, 2] - 1.0)
    a = 0.5 * ca.vertcat(Rr[2, 1] - Rr[1, 2], Rr[0, 2] - Rr[2, 0], Rr[1, 0] - Rr[0, 1])  # sin θ · n
    s2 = ca.dot(a, a)
    small = s2 < lie._SMALL
    s = ca.sqrt(ca.if_else(small, 1.0, s2))  # the unused branch kept finite
    factor = ca.if_else(small, 1.0 + s2 / 6.0 + 3.0 * s2 * s2 / 40.0, ca.atan2(s, cos_angle) / s)  # Eq. (6)
    return ca.vertcat(ca.mtimes(R_a.T, p_b - p_a), a * factor), cos_angle


#: per process, the compiled functions of each chain structure (its joints, placements and tool), shared
_COMPILED: dict[bytes, tuple[tuple[ca.Function, bool], tuple[ca.Function, bool]]] = {}


class ArmGravity:
    """g(q) and the equilibrium residual of one Pinocchio arm model through one compiled call each:
    :meth:`__call__` for a free end, :meth:`loaded` with an end-effector wrench (and lock).

    Args:
        model: the arm's Pinocchio model (single-axis joints); its masses, centres of mass and gravity
            are read by :meth:`set_model_parameters`, to be called again after they change;
        tool: the end-effector joint.
    """

    def __init__(self, model: pin.Model, tool: int) -> None:
        kinds = _joint_kinds(model)
        if kinds[0] != ("R", 2) or model.parents[1] != 0:
            raise InputError(f"arm gravity: the first joint ({model.names[1]}) must be the rotor, a revolute "
                             f"joint about z on the universe; got {kinds[0]} on joint {model.parents[1]}")
        key = repr([(model.joints[j].shortname(), model.parents[j],
                     model.jointPlacements[j].homogeneous.tobytes()) for j in range(1, model.njoints)] + [tool])
        key = key.encode()
        if key not in _COMPILED:
            _COMPILED[key] = tuple(compile_function(f) for f in _build(model, tool))
        functions = _COMPILED[key]
        self.backend = BACKEND_COMPILED if functions[0][1] else BACKEND_VM
        self.nq = nq = model.nq
        n, nb = nq - 1, model.njoints - 1
        self._in = np.zeros(_n_in(model))
        self._out = np.zeros(nq + n + 1)
        self._out_loaded = np.zeros(nq + n + 6 * nq + 12 + 6 + 3)
        self._out_pose = np.zeros(13)
        base = nq + 2 * n + 3 + 4 * nb
        self.q = self._in[:nq]  # views: writing them fills the functions' input
        self.x_rest = self._in[nq:nq + n]
        self.k = self._in[nq + n:nq + 2 * n]
        self._params = self._in[nq + 2 * n:base]
        self.load = self._in[base:base + 6]  # [f; τ] (6,) on the end effector, LOCAL: w + λ
        self.lock = self._in[base + 6:base + 18]  # the locked pose: R (row-major) and p
        self._inertia = self._in[base + 18:]
        self.lock[:9] = np.eye(3).ravel()
        self._nb = nb
        self._evals = []
        for (f, _), out in zip(functions, (self._out, self._out_loaded, self._out_pose)):
            buf, ev = f.buffer()
            buf.set_arg(0, memoryview(self._in))
            buf.set_res(0, memoryview(out))
            self._evals.append((ev, buf, f))  # keeps each buffer and its function alive
        self._eval, self._eval_loaded, self._eval_pose = (e[0] for e in self._evals)
        self.set_model_parameters(model)

    def set_model_parameters(self, model: pin.Model) -> None:
        """Take the gravity vector, body masses, centres of mass and rotational inertias of ``model``
        (the same chain)."""
        nb = self._nb
        prm = self._params
        prm[:3] = model.gravity.linear
        prm[3:3 + nb] = [model.inertias[j].mass for j in range(1, nb + 1)]
        prm[3 + nb:] = np.concatenate([model.inertias[j].lever for j in range(1, nb + 1)])
        inertias = [model.inertias[j].inertia.ravel(order="F") for j in range(1, nb + 1)]
        self._inertia[:] = np.concatenate(inertias)

    def set_lock(self, T_lock: np.ndarray) -> None:
        """The locked end-effector pose (4, 4) the constraint of :meth:`loaded` is taken against."""
        self.lock[:9] = T_lock[:3, :3].ravel()
        self.lock[9:] = T_lock[:3, 3]

    def __call__(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(g (nq,), ∇U (nq − 1,), ‖∇U‖∞) of a free end at :attr:`q`, :attr:`x_rest`, :attr:`k` as
        written; fresh arrays (views of one copy of the output buffer)."""
        self._eval()
        out = self._out.copy()
        nq = self.nq
        return out[:nq], out[nq:-1], float(out[-1])

    def loaded(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                              float, float, float]:
        """(g, ∇U − J_xᵀ (w + λ), J LOCAL (6, nq), T_tool (4, 4), lock error c (6,) (Eq. 5–6 against
        :attr:`lock`), cos θ of its rotation, ‖∇U‖∞, ‖c‖∞) at :attr:`q` with :attr:`load`; fresh arrays.
        Where cos θ < ``lie._NEAR_PI_COS`` the caller recomputes c by the general code."""
        self._eval_loaded()
        out = self._out_loaded.copy()
        nq, n = self.nq, self.nq - 1
        i = nq + n
        J = out[i:i + 6 * nq].reshape(nq, 6).T
        i += 6 * nq
        T = np.eye(4)
        T[:3, :3] = out[i:i + 9].reshape(3, 3)
        T[:3, 3] = out[i + 9:i + 12]
        i += 12
        c, cos_angle, res_f, res_c = out[i:i + 6], float(out[i + 6]), float(out[i + 7]), float(out[i + 8])
        return out[:nq], out[nq:nq + n], J, T, c, cos_angle, res_f, res_c

    def axis_inertia_and_pose(self) -> tuple[float, np.ndarray]:
        """(M₀₀ [kg·m²], T_world_ee (4, 4)) at :attr:`q`: the arm's inertia about the PRA axis, as
        Pinocchio's CRBA gives it, and the tool pose."""
        self._eval_pose()
        out = self._out_pose
        T = np.eye(4)
        T[:3, :3] = out[1:10].reshape(3, 3)
        T[:3, 3] = out[10:13]
        return float(out[0]), T
