"""The compiled delta IK (qpsoft.robots.delta_ik_compiled) and FK + Jacobian
(qpsoft.robots.delta_fk_compiled) against the float kernel they replace: the same numbers bit for
bit wherever they answer, and the float kernel's verdicts and errors elsewhere."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.errors import ChainUnreachableError, InputError, SingularConfigurationError, UnreachableError
from qpsoft.robots import delta_fk_compiled as fkc
from qpsoft.robots.delta import Delta
from qpsoft.robots.delta_ik_compiled import CHAINS_OK, LIMITS_OK, N_OUT, build_ik_function


@pytest.fixture(scope="module")
def delta() -> Delta:
    return Delta.from_yaml()


def _float_ik(delta: Delta, p: np.ndarray, strict: bool) -> np.ndarray:
    """The float kernel alone: the three chains, then (strict) the workspace margins."""
    pt = tuple(float(x) for x in p)
    q = (delta._ik_chain(0, pt), delta._ik_chain(1, pt), delta._ik_chain(2, pt))
    if strict and not delta._within_limits(q) and delta._margins(q).violated():
        raise ChainUnreachableError(1, pt, "violates a workspace limit")
    return np.array(q)


def _points(delta: Delta, n: int, seed: int) -> np.ndarray:
    """Workspace points and points of a box around it (most out of reach or past a limit)."""
    rng = np.random.default_rng(seed)
    box = rng.uniform([-0.4, -0.4, -0.1], [0.4, 0.4, 0.6], size=(4 * n, 3))
    return np.r_[delta.sample_workspace(n, rng), box]


@pytest.mark.parametrize("strict", [False, True])
def test_compiled_ik_equals_the_float_kernel_bit_for_bit(delta: Delta, strict: bool) -> None:
    answered = refused = 0
    for p in _points(delta, 400, 3):
        try:
            ref = _float_ik(delta, p, strict)
        except UnreachableError:
            with pytest.raises(UnreachableError):
                delta.ik(p, strict=strict)
            refused += 1
            continue
        assert delta.ik(p, strict=strict).tobytes() == ref.tobytes()
        answered += 1
    assert answered >= 400 and refused >= 100


def test_flags_agree_with_the_float_kernel(delta: Delta) -> None:
    """Where the float kernel answers, the compiled flags are set (no silent detour), and where a
    chain cannot reach or a limit is violated they are not."""
    kernel = delta._ik_kernel
    for p in _points(delta, 200, 4):
        out = kernel(p).tolist()
        assert len(out) == N_OUT
        try:
            _float_ik(delta, p, False)
            chains = True
        except UnreachableError:
            chains = False
        try:
            _float_ik(delta, p, True)
            limits = True
        except UnreachableError:
            limits = False
        assert bool(out[CHAINS_OK]) == chains and bool(out[LIMITS_OK]) == limits


def test_unreachable_points_raise_the_float_kernels_errors(delta: Delta) -> None:
    with pytest.raises(ChainUnreachableError, match="out of reach"):
        delta.ik([0.0, 0.0, 1.0])
    # reachable by every chain but past a workspace limit: strict refuses, the plain IK answers
    past = next(p for p in _points(delta, 50, 6)
                if delta._ik_kernel(p).tolist()[CHAINS_OK] and not delta._ik_kernel(p).tolist()[LIMITS_OK])
    with pytest.raises(ChainUnreachableError, match="workspace limit"):
        delta.ik(past, strict=True)
    assert delta.ik(past).tobytes() == _float_ik(delta, past, False).tobytes()
    with pytest.raises(InputError):
        delta.ik([math.nan, 0.0, 0.2])
    with pytest.raises(InputError):
        delta.ik([0.0, 0.2])


def test_nan_in_the_kernel_sends_the_call_to_the_float_kernel(delta: Delta) -> None:
    """A NaN reaching the compiled function sets no flag (every comparison with NaN is false)."""
    out = delta._ik_kernel(np.array([math.nan, 0.0, 0.2])).tolist()
    assert out[CHAINS_OK] == 0.0 and out[LIMITS_OK] == 0.0


def test_virtual_machine_gives_the_same_bits(delta: Delta) -> None:
    """The uncompiled CasADi function (the fallback without a C compiler) returns the compiled bits."""
    g = (delta._R, delta.l_P, delta.l_D, delta.q_min, delta.q_max, delta.buffer_angle, delta.swing_max,
         delta.elbow_angle_max)
    vm = build_ik_function(g)
    for p in _points(delta, 50, 5):
        assert np.asarray(vm(p)).ravel().tobytes() == delta._ik_kernel(p).tobytes()


# ---------------------------------------------------------------------- FK + Jacobian (delta_fk_compiled)
def _float_fk_jacobian_dot(delta: Delta, q: tuple, qd: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The float kernel alone: FK, A, B, A⁻¹, J and J̇."""
    p, J, Ai, elbows, tangents = delta._float_terms(q)
    return np.array(p), J, delta._jacobian_dot(p, qd, Ai, J, elbows, tangents)


def test_compiled_fk_jacobian_equals_the_float_kernel_bit_for_bit(delta: Delta) -> None:
    rng = np.random.default_rng(8)
    qs = np.r_[[delta.ik(p) for p in delta.sample_workspace(300, rng)], rng.uniform(-2.0, 3.0, size=(600, 3))]
    answered = refused = 0
    for q in qs:
        qt, qd = tuple(q.tolist()), tuple(rng.normal(size=3).tolist())
        try:
            ref = _float_fk_jacobian_dot(delta, qt, qd)
        except (SingularConfigurationError, UnreachableError) as exc:
            with pytest.raises(type(exc)):
                delta.fk_jacobian_dot(q, qd)
            with pytest.raises(type(exc)):
                delta.fk_jacobian(q)
            refused += 1
            continue
        got = delta.fk_jacobian_dot(q, qd)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(ref, got))
        p, J = delta.fk_jacobian(q)
        assert p.tobytes() == ref[0].tobytes() and J.tobytes() == ref[1].tobytes()
        answered += 1
    assert answered >= 300 and refused >= 10


def test_fk_jacobian_results_do_not_share_the_kernels_buffer(delta: Delta) -> None:
    q1, q2 = delta.ik([0.0, 0.0, 0.24]), delta.ik([0.03, -0.02, 0.22])
    p1, J1 = delta.fk_jacobian(q1)
    before = (p1.copy(), J1.copy())
    delta.fk_jacobian(q2)
    delta.fk_jacobian_dot(q2, np.ones(3))
    assert np.array_equal(p1, before[0]) and np.array_equal(J1, before[1])


def test_loop_that_cannot_close_sets_no_flag(delta: Delta) -> None:
    """Elbows too far apart for the distal links: the flag is unset and the float kernel raises."""
    q = (3.0, 0.0, 0.0)
    out = fkc.fk_eval(delta._fk_kernel, q).tolist()
    assert len(out) == fkc.N_OUT and out[fkc.OK] == 0.0
    with pytest.raises(UnreachableError, match="cannot close"):
        delta.fk_jacobian(np.array(q))
    with pytest.raises(UnreachableError, match="cannot close"):
        delta.fk_jacobian_dot(np.array(q), np.zeros(3))


def test_fk_virtual_machine_gives_the_same_bits(delta: Delta) -> None:
    vm = fkc.build_fk_function(delta._R, delta.l_P, delta.l_D)
    kernel = delta._fk_kernel
    for p in _points(delta, 30, 9)[:30]:
        q = tuple(delta.ik(p).tolist())
        out = fkc.fk_eval(kernel, q).copy()
        assert np.asarray(vm(kernel.input)).ravel().tobytes() == out.tobytes()
