"""Proportional valves: first-order lag, slew-rate limit, clipping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.sim.valves import ValveBank, valve_step

BAR = 1e5


def bank(tau: float = 0.03, rate: float = 1e9) -> ValveBank:
    n = 3
    return ValveBank(np.zeros(n), np.full(n, 3 * BAR), np.full(n, rate), tau, np.zeros(n))


def test_first_order_lag_reaches_63_percent_after_one_time_constant() -> None:
    v = bank(tau=0.03)
    v.set_command(np.full(3, 1.0 * BAR))
    dt = 1.0 / 600.0
    for _ in range(18):  # 0.03 s
        v.step(dt)
    assert v.output / BAR == pytest.approx(np.full(3, 1 - math.exp(-1)), rel=1e-9)


def test_rate_limit_bounds_the_slew() -> None:
    v = bank(tau=0.0, rate=20 * BAR)
    v.set_command(np.full(3, 3.0 * BAR))
    dt = 1.0 / 600.0
    for _ in range(60):  # 0.1 s at 20 bar/s → 2 bar
        v.step(dt)
    assert v.output / BAR == pytest.approx(np.full(3, 2.0), rel=1e-9)
    for _ in range(60):
        v.step(dt)
    assert v.settled()


def test_commands_and_outputs_are_clipped_to_range() -> None:
    v = bank(tau=0.0)
    v.set_command(np.array([-1.0, 5.0, 1.0]) * BAR)
    v.step(0.01)
    assert v.output / BAR == pytest.approx([0.0, 3.0, 1.0])
    out = valve_step(np.zeros(2), np.full(2, 9 * BAR), 0.1, 0.0, np.full(2, 1e12), np.zeros(2), np.full(2, BAR))
    assert out == pytest.approx([BAR, BAR])


def test_instant_valve_with_zero_time_constant() -> None:
    v = bank(tau=0.0)
    v.set_command(np.full(3, 2.5 * BAR))
    v.step(1e-3)
    assert v.output == pytest.approx(np.full(3, 2.5 * BAR))
