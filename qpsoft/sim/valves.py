"""Proportional pressure valves: first-order lag with a slew-rate limit, output clipped to range."""

from __future__ import annotations

import math
from dataclasses import dataclass

from typing import Any

import numpy as np

from .array_ops import NUMPY, ArrayOps


@dataclass(frozen=True)
class ValveParams:
    """Valve dynamics shared by every channel (SI).

    Attributes:
        valve_time_constant: [s] first-order lag τ_v (0: instant).
        arm_rate_limit: [Pa/s] slew limit of the arm-chamber valves (inf: none).
        pra_rate_limit: [Pa/s] slew limit of the PRA-chamber valves.
        integration_rate: [Hz] rate at which valves and PRA are integrated.
    """

    valve_time_constant: float
    arm_rate_limit: float
    pra_rate_limit: float
    integration_rate: float


def valve_step(p: np.ndarray, p_cmd: np.ndarray, dt: float, tau: float, rate: np.ndarray,
               lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """One step of τ ṗ = p_cmd − p (exact discretization), slew-limited to ±rate·dt, clipped.

    Args:
        p: (n,) valve outputs [Pa]; p_cmd: (n,) commands [Pa]; dt: [s]; tau: [s] lag (0: instant);
        rate: (n,) [Pa/s]; lo, hi: (n,) output range [Pa].
    """
    gain, limit = step_constants(dt, tau, rate)
    return valve_update(p, p_cmd, gain, limit, lo, hi, NUMPY)


def step_constants(dt: float, tau: float, rate: np.ndarray) -> tuple[float, np.ndarray]:
    """(lag gain 1 − e^(−dt/τ), slew limit rate·dt [Pa]) of one step of ``dt`` [s]."""
    gain = 1.0 if tau <= 0.0 else -math.expm1(-dt / tau)
    return gain, rate * dt


def valve_update(p: Any, p_cmd: Any, gain: float, limit: Any, lo: Any, hi: Any, ops: ArrayOps) -> Any:
    """p + clip(gain (p_cmd − p), ±limit), clipped to [lo, hi] (:func:`valve_step` with its constants)."""
    return ops.clip(p + ops.clip(gain * (p_cmd - p), -limit, limit), lo, hi)


class ValveBank:
    """n proportional valves with per-channel range and slew limit.

    Args:
        lo, hi: (n,) output range [Pa]; rate: (n,) slew limit [Pa/s]; tau: [s] lag.
        p0: (n,) initial output (settled; also the initial command) [Pa].
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray, rate: np.ndarray, tau: float, p0: np.ndarray) -> None:
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.rate = np.asarray(rate, dtype=float)
        self.tau = float(tau)
        self.output = np.clip(np.asarray(p0, dtype=float), self.lo, self.hi).copy()
        self.command = self.output.copy()
        self._fixed_dt: float | None = None
        self._constants_dt: float | None = None  # the step constants are cached for this dt
        self._constants = step_constants(1.0, self.tau, self.rate)

    def reset(self, p0: np.ndarray) -> None:
        """Settle every valve at ``p0`` [Pa] (output = command)."""
        self.output = np.clip(np.asarray(p0, dtype=float), self.lo, self.hi).copy()
        self.command = self.output.copy()
        self._fixed_dt = None

    def set_command(self, p_cmd: np.ndarray) -> None:
        """New set points [Pa], clipped to the valve range."""
        self.command = np.clip(np.asarray(p_cmd, dtype=float), self.lo, self.hi)
        self._fixed_dt = None

    def step(self, dt: float) -> np.ndarray:
        """Advance by dt [s]; returns the outputs [Pa]."""
        if dt == self._fixed_dt:
            # a step of this dt left every output bit unchanged under the same command, so this one would too
            return self.output
        if dt != self._constants_dt:
            self._constants_dt, self._constants = dt, step_constants(dt, self.tau, self.rate)
        new = valve_update(self.output, self.command, *self._constants, self.lo, self.hi, NUMPY)
        self._fixed_dt = dt if new.tobytes() == self.output.tobytes() else None
        self.output = new
        return self.output

    def settled(self, tol: float = 1.0) -> bool:
        """Every output within ``tol`` Pa of its command."""
        return bool(np.all(np.abs(self.output - self.command) <= tol))
