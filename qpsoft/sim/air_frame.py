"""The System S plant's air and rotor integration, compiled: valves, chamber fill and PRA stepped
together at the integration rate by one CasADi function per motion-capture frame.

Between two frames the arm's equilibrium is fixed, so the PRA sees a constant inertia and the load
torque τ(θ) = τ₀ + k (θ − θ₀) linearized at the last frame; everything that changes inside a frame is
the 18 valve outputs, the 16 chamber pressures and the rotor state. :class:`AirFrameIntegrator` writes
the integration step once — :func:`.valves.valve_update`, :func:`.chambers.fill_update` and
:func:`.pra.pra_update` with the CasADi namespace — unrolls it over the steps of a frame into one
SX function, compiled and called through :class:`qpsoft.compiled.FastFunction` (the package's one
compile path: C once per code hash, buffers, the virtual machine without a compiler). The packed
state is ``[valve outputs (18), chamber pressures (16), θ, ω, p_r, p_l]``.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..compiled import FastFunction
from .array_ops import CASADI
from .chambers import FillConstants, fill_update
from .pra import PRAPlantParams, pra_update
from .valves import step_constants, valve_update

N_VALVES = 18
N_ARM = 16
N_STATE = N_VALVES + N_ARM + 4
N_LOAD = 4  # [inertia (kg·m²), τ₀ (N·m), k (N·m/rad), θ₀ (rad)]


def _build(n_steps: int, dt: float, valve_tau: float, rate: tuple[float, ...], lo: tuple[float, ...],
           hi: tuple[float, ...], fill: FillConstants, pra: PRAPlantParams) -> ca.Function:
    """The SX function [state (38); commands (18); load (4)] → [state (38); friction; at_stop] of
    ``n_steps`` integration steps of ``dt`` [s]."""
    packed = ca.SX.sym("x", N_STATE + N_VALVES + N_LOAD)
    x, cmd, load = packed[:N_STATE], packed[N_STATE:N_STATE + N_VALVES], packed[N_STATE + N_VALVES:]
    inertia, tau0, k_load, theta0 = load[0], load[1], load[2], load[3]
    gain, limit = step_constants(dt, valve_tau, np.asarray(rate))
    lo_, hi_, limit_ = ca.DM(lo), ca.DM(hi), ca.DM(limit)
    valves, chambers = x[:N_VALVES], x[N_VALVES:N_VALVES + N_ARM]
    rotor = tuple(x[N_VALVES + N_ARM + i] for i in range(4))
    friction = at_stop = ca.SX(0.0)
    for _ in range(n_steps):
        valves = valve_update(valves, cmd, gain, limit_, lo_, hi_, CASADI)
        chambers = fill_update(chambers, valves[:N_ARM], dt, fill, CASADI)
        tau = tau0 + k_load * (rotor[0] - theta0)
        *rotor, friction, at_stop = pra_update(tuple(rotor), valves[N_ARM], valves[N_ARM + 1], inertia, tau,
                                               dt, pra, CASADI)
    out = ca.vertcat(valves, chambers, *rotor, friction, at_stop)
    return ca.Function(f"air_frame_{n_steps}", [packed], [out])


@lru_cache(maxsize=16)
def _cached(n_steps: int, dt: float, valve_tau: float, rate: tuple[float, ...], lo: tuple[float, ...],
            hi: tuple[float, ...], fill: tuple, pra: PRAPlantParams) -> FastFunction:
    den0, den1, *scalars = fill
    constants = FillConstants(gain=scalars[0], den0=np.asarray(den0), den1=np.asarray(den1), b=scalars[1],
                              inv_span=scalars[2], p_atm=scalars[3])
    return FastFunction(_build(n_steps, dt, valve_tau, rate, lo, hi, constants, pra))


class AirFrameIntegrator:
    """Valves + chambers + PRA over ``steps_per_frame`` integration steps in one call (and single steps
    for partial frames).

    Args:
        dt: [s] integration step; steps_per_frame: steps per motion-capture frame;
        valve_tau: [s] valve lag; rate, lo, hi: (18,) valve slew limits [Pa/s] and ranges [Pa];
        fill: chamber-fill constants; pra: rotor parameters.
    """

    def __init__(self, dt: float, steps_per_frame: int, valve_tau: float, rate: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray, fill: FillConstants, pra: PRAPlantParams) -> None:
        key = (float(dt), float(valve_tau), tuple(map(float, rate)), tuple(map(float, lo)), tuple(map(float, hi)),
               (tuple(map(float, fill.den0)), tuple(map(float, fill.den1)), fill.gain, fill.b, fill.inv_span,
                fill.p_atm), pra)
        self.steps_per_frame = steps_per_frame
        self._packed = np.zeros(N_STATE + N_VALVES + N_LOAD)
        self.state = self._packed[:N_STATE]  # views: writing them fills the function's input
        self.command = self._packed[N_STATE:N_STATE + N_VALVES]
        self.load = self._packed[N_STATE + N_VALVES:]
        # compiled once per process and parameter set, shared by its plants: every call's result is
        # copied out of the function's buffer before the next call (plants run in one thread each)
        self._frame = _cached(steps_per_frame, *key)
        self._single = _cached(1, *key)

    @property
    def backend(self) -> str:
        """``compiled-c`` or ``casadi-vm`` (:class:`qpsoft.compiled.FastFunction`)."""
        return self._frame.backend

    def run(self, n_steps: int) -> tuple[float, bool]:
        """Advance the packed :attr:`state` by ``n_steps`` (a whole frame or single steps) with
        :attr:`command` and :attr:`load`; returns the last step's (friction [N·m], at_stop)."""
        out = self._packed[:N_STATE + 2]
        while n_steps > 0:
            f = self._frame if n_steps >= self.steps_per_frame else self._single
            out = f(self._packed)
            self.state[:] = out[:N_STATE]
            n_steps -= self.steps_per_frame if f is self._frame else 1
        return float(out[N_STATE]), bool(out[N_STATE + 1])
