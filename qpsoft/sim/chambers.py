"""Arm chamber air: geometry of the 16 airbag arrays and their fill through the valve's flow path.

Each chamber is an airbag array (Table I airbag size s, effective pressure area A = π s²/4) on a
lever arm r from the segment axis, fed by its proportional valve through a hose. The valve output
p_v is the regulated pressure at the valve; the chamber pressure p follows it through the flow
path (ISO 6358 sonic conductance C, critical pressure ratio b)::

    ṁ = sgn(p_v − p) C ρ₀ p_up ψ(p_dn/p_up),  ψ = 1 (sonic, ratio ≤ b), √(1 − ((ratio − b)/(1 − b))²)   (ISO 6358)
    ṗ = n R T ṁ / (V + n (p + p_atm) ∂V/∂p),   V = V_tube + V_bag (1 + c_V p/p_max)    (polytropic fill)

so a full 0 → 3 bar swing takes a few tenths of a second: the arm reconfigures at a rate set by
the air, not by the controller. The step is explicit at the integration rate and never crosses the
valve pressure (the flow stops there), which keeps it monotone where ψ has its √ at ratio → 1.
"""

from __future__ import annotations

from dataclasses import dataclass

from typing import Any

import numpy as np

from .array_ops import NUMPY, ArrayOps

GAS_CONSTANT = 287.05  # [J/(kg·K)] dry air
ISO6358_DENSITY = 1.185  # [kg/m³] ISO 6358 reference density (20 °C, 1 atm)


@dataclass(frozen=True)
class ChamberPlantParams:
    """Arm chamber geometry and flow path (SI).

    Attributes:
        airbag_size: [m] (n_seg,) Table I airbag size s.
        lever_arm: [m] (n_seg,) distance of the airbag centres from the segment axis.
        airbag_volume_fraction: [-] vented airbag volume / (A · segment length).
        airbag_compliance: [-] c_V, relative airbag volume growth from vented to p_max.
        tube_volume: [m³] hose and fitting volume between valve and chamber.
        sonic_conductance: [m³/(s·Pa)] ISO 6358 C of the valve outlet + hose.
        critical_ratio: [-] ISO 6358 b.
        fill_polytropic_index: [-] n of the chamber air.
        temperature: [K] supply air temperature.
    """

    airbag_size: np.ndarray
    lever_arm: np.ndarray
    airbag_volume_fraction: float
    airbag_compliance: float
    tube_volume: float
    sonic_conductance: float
    critical_ratio: float
    fill_polytropic_index: float
    temperature: float


def airbag_area(airbag_size: np.ndarray) -> np.ndarray:
    """Effective pressure area A = π s²/4 [m²] of an airbag of size s [m] (a circular patch)."""
    return np.pi * np.asarray(airbag_size, dtype=float) ** 2 / 4.0


def chamber_volumes(area: np.ndarray, length: np.ndarray, ch: ChamberPlantParams) -> tuple[np.ndarray, np.ndarray]:
    """(V₀ [m³], ∂V/∂p [m³/Pa] · p_max) per chamber: the vented volume (hose + airbag) and the
    airbag swell at p_max; ``area`` (n_seg, 4) [m²], ``length`` (n_seg,) [m]."""
    bag = area * ch.airbag_volume_fraction * np.asarray(length)[:, None]
    return (bag + ch.tube_volume).ravel(), (bag * ch.airbag_compliance).ravel()


class ChamberFill:
    """Chamber pressures [Pa, gauge] filling toward their valve outputs (vectorised over chambers).

    Args:
        v0: (n,) vented volume [m³]; dv_full: (n,) volume growth at ``p_max`` [m³];
        ch: flow path; p_max: [Pa] chamber range top; p_atm: [Pa]; p0: (n,) settled pressures.
    """

    def __init__(self, v0: np.ndarray, dv_full: np.ndarray, ch: ChamberPlantParams, p_max: float,
                 p_atm: float, p0: np.ndarray) -> None:
        n = ch.fill_polytropic_index
        dv_dp = np.asarray(dv_full, dtype=float) / p_max
        # V + n (p + p_atm) ∂V/∂p = den0 + den1 p, with V = V₀ + p ∂V/∂p
        self.constants = FillConstants(
            gain=ch.sonic_conductance * ISO6358_DENSITY * GAS_CONSTANT * ch.temperature * n,
            den0=np.asarray(v0, dtype=float) + n * p_atm * dv_dp, den1=(1.0 + n) * dv_dp,
            b=ch.critical_ratio, inv_span=1.0 / (1.0 - ch.critical_ratio), p_atm=p_atm)
        self.p = np.asarray(p0, dtype=float).copy()

    def reset(self, p0: np.ndarray) -> None:
        """Settle every chamber at ``p0`` [Pa]."""
        self.p = np.asarray(p0, dtype=float).copy()

    def step(self, dt: float, p_valve: np.ndarray) -> np.ndarray:
        """Advance by ``dt`` [s] toward the valve outputs ``p_valve`` (n,) [Pa]; returns the pressures."""
        self.p = fill_update(self.p, np.asarray(p_valve, dtype=float), dt, self.constants, NUMPY)
        return self.p


@dataclass(frozen=True)
class FillConstants:
    """Constants of the chamber-fill step (SI): the gain C ρ₀ R T n [m³/s], the denominator
    V + n (p + p_atm) ∂V/∂p = den0 + den1 p [m³, m³/Pa], b and 1/(1 − b) [-], p_atm [Pa]."""

    gain: float
    den0: np.ndarray
    den1: np.ndarray
    b: float
    inv_span: float
    p_atm: float


def fill_update(p: Any, p_valve: Any, dt: float, c: FillConstants, ops: ArrayOps) -> Any:
    """One explicit step of the polytropic fill through the ISO 6358 flow path (module text).

    The step never crosses the valve pressure (the flow stops there), which keeps it monotone where
    ψ has its √ at ratio → 1.
    """
    diff = p_valve - p
    p_up = ops.fmax(p_valve, p) + c.p_atm
    s = ops.fmax(((ops.fmin(p_valve, p) + c.p_atm) / p_up - c.b) * c.inv_span, 0.0)  # (ratio − b)/(1 − b), ≥ 0
    psi = ops.sqrt(1.0 - s * s)
    dp = psi * p_up * (dt * c.gain) / (c.den0 + c.den1 * p)  # |Δp| of this step
    return p + ops.sign(diff) * ops.fmin(dp, ops.fabs(diff))
