"""The arm's generalized gravity and equilibrium residual, compiled: g(q) = ∂V/∂q of the potential
V(q) = −Σᵢ mᵢ g₀ᵀ cᵢ(q) (cᵢ the world position of body i's centre of mass) and the free-end residual
∇U = K (x − x_rest) + g_x(q) of :meth:`.arm_statics.ArmStatics.solve` (DESIGN §5), with its ‖·‖∞.

Pinocchio's ``computeGeneralizedGravity`` is the same g(q) (the RNEA at zero velocity and
acceleration); here the chain's forward kinematics is written once as a CasADi SX expression from
the Pinocchio model (its joints, placements, masses and centres of mass), differentiated in reverse
mode, compiled (:func:`qpsoft.compiled.compile_function`: C once per code hash, the virtual machine
without a compiler) and evaluated through preallocated buffers. The masses, centres of mass and the
gravity vector are inputs, so a payload or a gravity change is a write of the parameter block, not a
new function. Results equal Pinocchio's to rounding (tests/test_sim_arm_gravity.py).

Packed input: ``[q (nq), x_rest (nq − 1), K (nq − 1), g₀ (3), m (nb), c (nb, 3)]`` over the ``nb =
njoints − 1`` bodies; output: ``[g (nq), ∇U (nq − 1), ‖∇U‖∞]``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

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


def _build(model: pin.Model) -> ca.Function:
    """The SX function of the module text for the chain of ``model``."""
    nq, nb = model.nq, model.njoints - 1
    n = nq - 1
    u = ca.SX.sym("u", nq + 2 * n + 3 + 4 * nb)
    q, x_rest, k = u[:nq], u[nq:nq + n], u[nq + n:nq + 2 * n]
    g0 = u[nq + 2 * n:nq + 2 * n + 3]
    mass = u[nq + 2 * n + 3:nq + 2 * n + 3 + nb]
    lever = ca.reshape(u[nq + 2 * n + 3 + nb:], 3, nb)  # column b: body b's centre of mass (joint frame)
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
    return ca.Function("arm_gravity", [u], [ca.vertcat(g, F, ca.mmax(ca.fabs(F)))])


#: per process, the compiled function of each chain structure (its joints and placements), shared
_COMPILED: dict[bytes, tuple[ca.Function, bool]] = {}


class ArmGravity:
    """g(q) and the free-end residual of one Pinocchio arm model through one compiled call.

    Args:
        model: the arm's Pinocchio model (single-axis joints); its masses, centres of mass and gravity
            are read by :meth:`set_model_parameters`, to be called again after they change.
    """

    def __init__(self, model: pin.Model) -> None:
        key = repr([(model.joints[j].shortname(), model.parents[j], model.jointPlacements[j].homogeneous.tobytes())
                    for j in range(1, model.njoints)]).encode()
        if key not in _COMPILED:
            _COMPILED[key] = compile_function(_build(model))
        f, compiled = _COMPILED[key]
        self.backend = BACKEND_COMPILED if compiled else BACKEND_VM
        self.nq = nq = model.nq
        n, nb = nq - 1, model.njoints - 1
        self._in = np.zeros(nq + 2 * n + 3 + 4 * nb)
        self._out = np.zeros(nq + n + 1)
        self.q = self._in[:nq]  # views: writing them fills the function's input
        self.x_rest = self._in[nq:nq + n]
        self.k = self._in[nq + n:nq + 2 * n]
        self._params = self._in[nq + 2 * n:]
        self._nb = nb
        buf, self._eval = f.buffer()
        buf.set_arg(0, memoryview(self._in))
        buf.set_res(0, memoryview(self._out))
        self._buf, self._f = buf, f  # keep the buffer and its function alive
        self.set_model_parameters(model)

    def set_model_parameters(self, model: pin.Model) -> None:
        """Take the gravity vector, body masses and centres of mass of ``model`` (the same chain)."""
        nb = self._nb
        prm = self._params
        prm[:3] = model.gravity.linear
        prm[3:3 + nb] = [model.inertias[j].mass for j in range(1, nb + 1)]
        prm[3 + nb:] = np.concatenate([model.inertias[j].lever for j in range(1, nb + 1)])

    def __call__(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(g (nq,), ∇U (nq − 1,), ‖∇U‖∞) at :attr:`q`, :attr:`x_rest`, :attr:`k` as written; fresh
        arrays (views of one copy of the output buffer)."""
        self._eval()
        out = self._out.copy()
        nq = self.nq
        return out[:nq], out[nq:-1], float(out[-1])
