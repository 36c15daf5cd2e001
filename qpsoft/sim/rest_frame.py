"""The arm's rest shape of one motion-capture frame, compiled: the chamber-force balance, the TPU
memory and the spread over the sub-elements in one CasADi function.

At every frame the plant turns the chamber pressures into the equilibrium's inputs::

    (rest, scale) = segment_rest(p)                        (:func:`.honeycomb.segment_rest`)
    y ← play(y, rest, w),  c ← c + γ (ρ y − c),  γ = 1 − e^(−Δt/τ_c)      (:class:`.honeycomb.RestMemory`)
    q_rest = base_len + spread · (y + c),  K = k_ref · scale   (:meth:`.arm_statics.ArmStatics.expand`)

:class:`RestFrame` evaluates the three as one SX function, compiled and called through
:class:`qpsoft.compiled.FastFunction` (C once per code hash; the CasADi virtual machine without a
compiler), with the packed input ``[p (16), y (n_seg·4), c (n_seg·4), γ, the unit's constants]`` and output
``[q_rest (n), K (n), y, c]``. The operations are those of the NumPy path, in its order; the sums of
the generalized forces are the matrix product's without BLAS, so results agree with it to rounding
(tests/test_sim_compiled_statics.py). The unit's constants are inputs, so one compiled function serves every
fabricated unit of one structure.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..compiled import FastFunction
from ..errors import InputError
from .arm_statics import ArmStatics
from .honeycomb import N_CHAMBERS_PER_SEG, RestMemory, RestModel

__all__ = ["RestFrame"]


def _segment_rest_sx(p: ca.SX, k: dict[str, ca.SX], n_seg: int) -> tuple[list[ca.SX], list[ca.SX]]:
    """:func:`.honeycomb.segment_rest` on SX, its constants ``k`` symbolic: rest states (4 per segment,
    row-major) and scales."""
    loads, p_ref, gain, chi = k["loads"], k["p_ref"], k["pressure_gain"], k["chi"]
    rest, scale = [], []
    for s in range(n_seg):
        cols = range(N_CHAMBERS_PER_SEG * s, N_CHAMBERS_PER_SEG * (s + 1))
        mx, my, force = (sum((loads[3 * s + r, j] * p[j] for j in cols), ca.SX(0.0)) for r in range(3))
        mag = ca.hypot(mx, my)
        kp = 1.0 + gain * (force * k["inv_area"][s] - p_ref) / p_ref  # k(p̄) = k_ref (1 + c (p̄ − p_ref)/p_ref)
        theta = k["theta_gain"][s] / kp * ca.tanh(k["a_bend"] * mag / k["m_ref"][s])
        inv_mag = theta / ca.if_else(mag > 0.0, mag, 1.0)  # θ_b along M/|M|
        elong = k["elong_gain"][s] * ca.tanh(k["a_axial"] * force / k["f_ref"][s])
        rest += [mx * inv_mag, my * inv_mag, elong, k["twist_gain"][s] * elong + chi * theta * theta]
        scale.append(kp)
    return rest, scale


def _constant_sizes(n_seg: int, n_p: int, n_rest: int, n: int) -> dict[str, tuple[int, int]]:
    """The unit's constants, in the order they are packed after the frame's input, with their shapes."""
    per_seg = {name: (n_seg, 1) for name in ("inv_area", "m_ref", "f_ref", "theta_gain", "elong_gain", "twist_gain")}
    scalars = {name: (1, 1) for name in ("p_ref", "pressure_gain", "a_bend", "a_axial", "chi", "ratio")}
    return {"loads": (3 * n_seg, n_p), **per_seg, **scalars, "width": (n_rest, 1), "base_len": (n, 1),
            "spread": (n, 1), "k_ref": (n, 1)}


def _constants(statics: ArmStatics, memory: RestMemory, cols: list[int]) -> np.ndarray:
    """The unit's constants packed in the order of :func:`_constant_sizes` (matrices column-major)."""
    m = statics.rest_model
    spread = [statics._spread[i, c] for i, c in enumerate(cols)]
    parts = [m.loads.ravel(order="F"), *m.per_segment,
             [m.p_ref, m.pressure_gain, m.a_bend, m.a_axial, m.chi, memory.ratio],
             memory.width.ravel(), statics.base_len, spread, statics.k_ref]
    return np.concatenate([np.asarray(v, dtype=float).ravel() for v in parts])


def _build(n_seg: int, n_p: int, n_rest: int, cols: tuple[int, ...], scale_index: tuple[int, ...]) -> ca.Function:
    """The SX function [p; y; c; γ; constants] → [q_rest; K; y; c] of the module text, for one structure
    (segment and chamber counts, the rest coordinate of each arm coordinate, the scale of each)."""
    n = len(cols)
    sizes = _constant_sizes(n_seg, n_p, n_rest, n)
    n_const = sum(r * c for r, c in sizes.values())
    packed = ca.SX.sym("u", n_p + 2 * n_rest + 1 + n_const)
    p, y, c, gamma = packed[:n_p], packed[n_p:n_p + n_rest], packed[n_p + n_rest:n_p + 2 * n_rest], packed[n_p + 2 * n_rest]
    k, at = {}, n_p + 2 * n_rest + 1
    for name, (rows, ncols) in sizes.items():
        k[name] = ca.reshape(packed[at:at + rows * ncols], rows, ncols)
        at += rows * ncols
    rest, scale = _segment_rest_sx(p, k, n_seg)
    w = k["width"]
    y_new = [ca.fmin(ca.fmax(y[i], rest[i] - w[i]), rest[i] + w[i]) for i in range(n_rest)]  # play operator
    c_new = [c[i] + gamma * (k["ratio"] * y_new[i] - c[i]) for i in range(n_rest)]  # creep
    r_eff = [y_new[i] + c_new[i] for i in range(n_rest)]
    scales = [*scale, ca.SX(1.0)]  # the axial rows take the factor 1.0 (ArmStatics.expand)
    x_rest = [k["base_len"][i] + k["spread"][i] * r_eff[cols[i]] for i in range(n)]
    stiff = [k["k_ref"][i] * scales[scale_index[i]] for i in range(n)]
    return ca.Function("rest_frame", [packed], [ca.vertcat(*x_rest, *stiff, *y_new, *c_new)])


#: per process, the compiled function of each structure, shared by its plants (the unit's constants are
#: inputs, so one compile serves every fabricated unit): each call's result is copied out of the
#: function's buffer before the next call
_COMPILED: dict[tuple, FastFunction] = {}


class RestFrame:
    """segment_rest → RestMemory.update → ArmStatics.expand of one frame in one compiled call.

    Args:
        statics: the plant's :class:`~.arm_statics.ArmStatics` (rest model, spread, stiffnesses);
        memory: the plant's :class:`~.honeycomb.RestMemory`, whose ``y`` and ``c`` each call advances.
    """

    def __init__(self, statics: ArmStatics, memory: RestMemory) -> None:
        self.memory = memory
        self._n_p = statics.rest_model.loads.shape[1]
        self._n_rest = memory.width.size
        self._n = statics.base_len.size
        cols = [int(np.flatnonzero(row)[0]) for row in statics._spread]  # one rest coordinate per arm coordinate
        if any(np.count_nonzero(row) != 1 for row in statics._spread):
            raise InputError("the compiled rest shape needs one rest coordinate per arm coordinate")
        structure = (statics.n_seg, self._n_p, self._n_rest, tuple(cols), tuple(int(i) for i in statics._scale_index))
        if structure not in _COMPILED:
            _COMPILED[structure] = FastFunction(_build(*structure))
        self._f = _COMPILED[structure]
        head = self._n_p + 2 * self._n_rest + 1
        self._u = np.concatenate([np.zeros(head), _constants(statics, memory, cols)])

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
        u[n_p + 2 * n_r] = mem.creep_gain(dt)
        out = self._f(u).copy()  # one fresh array (the function's buffer is reused), never written after
        shape = mem.width.shape
        mem.y = out[2 * n:2 * n + n_r].reshape(shape)
        mem.c = out[2 * n + n_r:].reshape(shape)
        return out[:n], out[n:2 * n]
