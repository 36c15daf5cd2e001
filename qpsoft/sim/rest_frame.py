"""The arm's rest shape of one motion-capture frame, compiled: the chamber-force balance, the TPU
memory and the spread over the sub-elements in one CasADi function.

At every frame the plant turns the chamber pressures into the equilibrium's inputs::

    (rest, scale) = segment_rest(p)                        (:func:`.honeycomb.segment_rest`)
    y ← play(y, rest, w),  c ← c + γ (ρ y − c),  γ = 1 − e^(−Δt/τ_c)      (:class:`.honeycomb.RestMemory`)
    q_rest = base_len + spread · (y + c),  K = k_ref · scale   (:meth:`.arm_statics.ArmStatics.expand`)

:class:`RestFrame` evaluates the three as one SX function, compiled and called through
:class:`qpsoft.compiled.FastFunction` (C once per code hash; the CasADi virtual machine without a
compiler), with the packed input ``[p (16), y (n_seg·4), c (n_seg·4), γ]`` and output
``[q_rest (n), K (n), y, c]``. The operations are those of the NumPy path, in its order; the sums of
the generalized forces are the matrix product's without BLAS, so results agree with it to rounding
(tests/test_sim_rest_frame.py).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..compiled import FastFunction
from .arm_statics import ArmStatics
from .honeycomb import N_CHAMBERS_PER_SEG, RestMemory, RestModel

__all__ = ["RestFrame"]


def _segment_rest_sx(p: ca.SX, model: RestModel) -> tuple[list[ca.SX], list[ca.SX]]:
    """:func:`.honeycomb.segment_rest` on SX: rest states (4 per segment, row-major) and scales."""
    loads = model.loads
    inv_area, m_ref, f_ref, theta_gain, elong_gain, twist_gain = model.per_segment
    p_ref, gain, chi = model.p_ref, model.pressure_gain, model.chi
    rest, scale = [], []
    for s in range(len(m_ref)):
        cols = range(N_CHAMBERS_PER_SEG * s, N_CHAMBERS_PER_SEG * (s + 1))
        mx, my, force = (sum((float(loads[3 * s + r, j]) * p[j] for j in cols), ca.SX(0.0)) for r in range(3))
        mag = ca.hypot(mx, my)
        k = 1.0 + gain * (force * inv_area[s] - p_ref) / p_ref  # k(p̄) = k_ref (1 + c (p̄ − p_ref)/p_ref)
        theta = theta_gain[s] / k * ca.tanh(model.a_bend * mag / m_ref[s])
        inv_mag = theta / ca.if_else(mag > 0.0, mag, 1.0)  # θ_b along M/|M|
        elong = elong_gain[s] * ca.tanh(model.a_axial * force / f_ref[s])
        rest += [mx * inv_mag, my * inv_mag, elong, twist_gain[s] * elong + chi * theta * theta]
        scale.append(k)
    return rest, scale


def _build(model: RestModel, width: np.ndarray, ratio: float, base_len: np.ndarray, spread: np.ndarray,
           k_ref: np.ndarray, scale_index: np.ndarray) -> ca.Function:
    """The SX function [p; y; c; γ] → [q_rest; K; y; c] of the module text."""
    n_rest = width.size
    n_p = model.loads.shape[1]
    packed = ca.SX.sym("u", n_p + 2 * n_rest + 1)
    p, y, c, gamma = packed[:n_p], packed[n_p:n_p + n_rest], packed[n_p + n_rest:n_p + 2 * n_rest], packed[-1]
    rest, scale = _segment_rest_sx(p, model)
    w = width.ravel().tolist()
    y_new = [ca.fmin(ca.fmax(y[i], rest[i] - w[i]), rest[i] + w[i]) for i in range(n_rest)]  # play operator
    c_new = [c[i] + gamma * (ratio * y_new[i] - c[i]) for i in range(n_rest)]  # creep
    r_eff = [y_new[i] + c_new[i] for i in range(n_rest)]
    scales = [*scale, ca.SX(1.0)]  # the axial rows take the factor 1.0 (ArmStatics.expand)
    x_rest, k = [], []
    for i in range(base_len.size):
        (col,) = np.flatnonzero(spread[i])  # one rest coordinate per arm coordinate
        x_rest.append(float(base_len[i]) + float(spread[i, col]) * r_eff[col])
        k.append(float(k_ref[i]) * scales[int(scale_index[i])])
    return ca.Function("rest_frame", [packed], [ca.vertcat(*x_rest, *k, *y_new, *c_new)])


#: per process, the compiled function of each unit (keyed on the bits of its constants), shared by its
#: plants: every call's result is copied out of the function's buffer before the next call
_COMPILED: dict[bytes, FastFunction] = {}


class RestFrame:
    """segment_rest → RestMemory.update → ArmStatics.expand of one frame in one compiled call.

    Args:
        statics: the plant's :class:`~.arm_statics.ArmStatics` (rest model, spread, stiffnesses);
        memory: the plant's :class:`~.honeycomb.RestMemory`, whose ``y`` and ``c`` each call advances.
    """

    def __init__(self, statics: ArmStatics, memory: RestMemory) -> None:
        self.memory = memory
        parts = (statics.rest_model, memory.width, float(memory.ratio), statics.base_len, statics._spread,
                 statics.k_ref, statics._scale_index)
        # keyed on the bits of every constant (the arrays are not hashable): one compile per unit
        arrays = (statics.rest_model.loads, *statics.rest_model.per_segment, memory.width, statics.base_len,
                  statics._spread, statics.k_ref, statics._scale_index)
        key = b"".join(np.ascontiguousarray(a, dtype=float).tobytes() for a in arrays)
        key += repr((memory.ratio, statics.rest_model.p_ref, statics.rest_model.pressure_gain,
                     statics.rest_model.a_bend, statics.rest_model.a_axial, statics.rest_model.chi)).encode()
        if key not in _COMPILED:
            _COMPILED[key] = FastFunction(_build(*parts))
        self._f = _COMPILED[key]
        self._n_p = statics.rest_model.loads.shape[1]
        self._n_rest = memory.width.size
        self._n = statics.base_len.size
        self._u = np.zeros(self._n_p + 2 * self._n_rest + 1)

    @property
    def backend(self) -> str:
        """``compiled-c`` or ``casadi-vm`` (:class:`qpsoft.compiled.FastFunction`)."""
        return self._f.backend

    def __call__(self, p_arm: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(q_rest[1:] (n,), K (n,)) at the chamber pressures ``p_arm`` (16,) [Pa] after ``dt`` [s] of
        the memory, which it advances (its ``y`` and ``c``)."""
        mem, u, n_p, n_r, n = self.memory, self._u, self._n_p, self._n_rest, self._n
        u[:n_p] = p_arm
        u[n_p:n_p + n_r] = mem.y.ravel()
        u[n_p + n_r:n_p + 2 * n_r] = mem.c.ravel()
        u[-1] = mem.creep_gain(dt)
        out = self._f(u).copy()  # one fresh array (the function's buffer is reused), never written after
        shape = mem.width.shape
        mem.y = out[2 * n:2 * n + n_r].reshape(shape)
        mem.c = out[2 * n + n_r:].reshape(shape)
        return out[:n], out[n:2 * n]
