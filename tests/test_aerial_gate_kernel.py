"""The compiled common case of the System A gate (qpsoft/control/aerial/gate_kernel.py) against the
float checks: over sequences of clean, noisy, jumping, malformed and non-finite frames, a gate with
the fast path gives every verdict, reason, detail and state of a gate without it, and the fast path
accepts only frames inside every bound with its margin."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from qpsoft.control.aerial import load_aerial_gate_settings
from qpsoft.control.aerial.gate import AerialGate, Frame, jump_problem
from qpsoft.control.aerial.gate_kernel import N_IN, build_gate_function
from qpsoft.interface import AerialMeasurement
from qpsoft.lie import exp_so3

SETTINGS = load_aerial_gate_settings()
SERVO = (-math.pi / 3, 2 * math.pi / 3)
DT = 0.005


class _FloatGate(AerialGate):
    """The gate with the float checks only."""

    def _accept_fast(self, m, last):
        return None


def _frame(rng: np.random.Generator, t: float, prev: AerialMeasurement | None) -> AerialMeasurement:
    """A frame one period after ``prev`` that moves physically, or (with some chance) one that breaks
    one of the checks, or lies near one of the jump bounds (:func:`_clean` undoes the breaking)."""
    if prev is None:
        return AerialMeasurement(t=t, p=np.array([0.0, 0.0, 1.5]), R=np.eye(3), v=np.zeros(3), gyro=np.zeros(3),
                                 accel=np.array([0.0, 0.0, 9.81]), q=np.full(3, 0.5), qd=np.zeros(3))
    s = SETTINGS
    v = prev.v + rng.normal(0, 0.02, 3)
    m = AerialMeasurement(t=t, p=prev.p + prev.v * DT + rng.normal(0, 1e-4, 3), R=prev.R @ exp_so3(rng.normal(0, 1e-3, 3)),
                          v=v, gyro=prev.gyro + rng.normal(0, 0.01, 3), accel=rng.normal(0, 1, 3) + [0, 0, 9.81],
                          q=np.clip(prev.q + rng.normal(0, 1e-3, 3), 0.0, 1.5), qd=rng.normal(0, 1.0, 3))
    kind = rng.integers(0, 24)
    bound = s.noise_pos + 0.5 * s.max_base_acceleration * DT * DT
    if kind == 0:  # a position jump just inside or just outside its bound
        e = rng.normal(size=3)
        m = dataclasses.replace(m, p=prev.p + prev.v * DT + e / np.linalg.norm(e) * bound * (1 + rng.normal(0, 1e-9)))
    elif kind == 1:
        m = dataclasses.replace(m, v=prev.v + [s.noise_vel + s.max_base_acceleration * DT, 0.0, 0.0])
    elif kind == 2:
        m = dataclasses.replace(m, R=prev.R @ exp_so3([0.0, 0.0, s.noise_rot + 0.5 * s.max_base_angular_acceleration
                                                       * DT * DT + np.linalg.norm(prev.gyro) * DT]))
    elif kind == 3:
        m = dataclasses.replace(m, q=prev.q + [s.noise_servo + s.max_servo_rate * DT, 0.0, 0.0])
    elif kind == 4:
        m = dataclasses.replace(m, qd=np.array([s.max_servo_rate * (1 + 1e-12), 0.0, 0.0]))
    elif kind == 5:
        m = dataclasses.replace(m, accel=np.array([math.nan, 0.0, 9.81]))
    elif kind == 6:
        m = dataclasses.replace(m, R=np.diag([1.0, 1.0, -1.0]))
    elif kind == 7:
        m = dataclasses.replace(m, R=prev.R * (1 + SETTINGS.rotation_tol))
    elif kind == 8:
        m = dataclasses.replace(m, t=prev.t)  # stale
    elif kind == 9:
        m = dataclasses.replace(m, q=np.array([SERVO[1] + s.servo_margin + 1e-3, 0.5, 0.5]))
    elif kind == 10:
        m = dataclasses.replace(m, p=m.p.astype(np.float32))
    elif kind == 11:
        m = dataclasses.replace(m, t=prev.t + 2 * s.jump_horizon)
    return m


def _same(a, b) -> bool:
    fa, fb = a.frame, b.frame
    return ((a.reason, a.detail, a.safe_state, a.recovered) == (b.reason, b.detail, b.safe_state, b.recovered)
            and (fa is None) == (fb is None)
            and (fa is None or all(np.array_equal(getattr(fa.meas, f.name), getattr(fb.meas, f.name))
                                   for f in dataclasses.fields(AerialMeasurement))))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_gate_gives_the_float_gates_verdicts(seed: int) -> None:
    rng = np.random.default_rng(seed)
    fast, slow = AerialGate(SETTINGS, SERVO), _FloatGate(SETTINGS, SERVO)
    quick = []
    fast_path = fast._accept_fast
    fast._accept_fast = lambda m, last: quick.append(fast_path(m, last)) or quick[-1]
    clean, accepted = None, 0
    for k in range(1500):
        m = _frame(rng, 1.0 + k * DT, clean)
        a, b = fast.check(m), slow.check(m)
        assert _same(a, b), (k, a, b)
        assert (fast.rejects, fast.safe_state, fast.newest, len(fast.chain)) == \
            (slow.rejects, slow.safe_state, slow.newest, len(slow.chain))
        accepted += a.reason == ""
        if a.reason == "" or clean is None:
            clean = a.frame.meas if a.frame is not None else m
        else:  # the next frame moves on from the clean state one period later
            clean = dataclasses.replace(clean, t=1.0 + k * DT, p=clean.p + clean.v * DT)
    assert 300 < accepted < 1500 and sum(f is not None for f in quick) > 0.7 * accepted


def test_fast_path_accepts_only_what_the_float_checks_accept() -> None:
    """Each fast accept is a frame the float jump test passes; a frame on a bound goes to the floats."""
    rng = np.random.default_rng(7)
    gate = AerialGate(SETTINGS, SERVO)
    m0 = _frame(rng, 1.0, None)
    gate.check(m0)
    last = gate.last
    for k in range(400):
        m = _frame(rng, 1.0 + DT, last.meas)
        if gate._accept_fast(m, last) is not None:
            assert jump_problem(last, Frame(m), SETTINGS) == ""
    s = SETTINGS
    on_bound = dataclasses.replace(m0, t=1.0 + DT, p=m0.p + [s.noise_pos + 0.5 * s.max_base_acceleration * DT * DT,
                                                             0.0, 0.0])
    assert gate._accept_fast(on_bound, last) is None


def test_virtual_machine_gives_the_compiled_flag() -> None:
    gate = AerialGate(SETTINGS, SERVO)
    rng = np.random.default_rng(3)
    gate.check(_frame(rng, 1.0, None))
    gate.check(_frame(rng, 1.0 + DT, gate.last.meas))
    vm = build_gate_function(SETTINGS, *SERVO)
    u = gate._kernel.input.copy()
    assert u.size == N_IN
    assert float(vm(u)) == gate._kernel.evaluate()[0]
