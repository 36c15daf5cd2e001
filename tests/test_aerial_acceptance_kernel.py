"""The compiled acceptance test of the System A base allocation (qpsoft/control/aerial/daqp_direct.py,
``acceptance_function``) against :meth:`CycleDaqpForm.accepts`: it never accepts what the form
refuses, it accepts DAQP's ordinary answers, and the allocation's x is the form's own solve's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qpsoft.control.aerial.daqp_direct import CycleDaqpForm, DirectBaseAllocation, acceptance_function
from qpsoft.control.base_allocation import base_limits, exact_problem
from qpsoft.errors import InputError
from qpsoft.robots.omav import Omav
from qpsoft.solvers.qp import FEAS_TOL


@pytest.fixture(scope="module")
def omav() -> Omav:
    return Omav.from_yaml()


def _wrenches(n: int, seed: int) -> list[np.ndarray]:
    """Hover-like wrenches and large ones beyond the thrust limits."""
    rng = np.random.default_rng(seed)
    w = [np.r_[rng.normal(0, 5, 3) + [0, 0, 53.0], rng.normal(0, 1, 3)] for _ in range(n)]
    return w + [np.r_[rng.normal(0, 400, 3), rng.normal(0, 40, 3)] for _ in range(n // 4)]


def test_compiled_check_gives_the_plain_forms_answers(omav: Omav) -> None:
    alloc = DirectBaseAllocation(omav)
    form = alloc._form
    quick = 0
    plain = CycleDaqpForm(exact_problem(omav, np.zeros(6), base_limits(omav, None, None)))
    for w in _wrenches(400, 0):
        form.set_b(w)
        plain.set_b(w)
        ref = plain.solve()
        x = form.solve()
        assert (x is None) == (ref is None)
        if x is not None:
            assert x.tobytes() == ref.tobytes()
            quick += form._check.output[0] == 1.0
    assert quick >= 350  # the ordinary answers pass the compiled test


def test_compiled_test_never_accepts_what_the_form_refuses(omav: Omav) -> None:
    alloc = DirectBaseAllocation(omav)
    form = alloc._form
    f = acceptance_function(form)
    rng = np.random.default_rng(1)
    for w in _wrenches(100, 2):
        form.set_b(w)
        x = form.solve_raw()[0]
        for scale in (0.0, 1e-9, 1e-6, 1e-4, 1e-2):  # answers pushed toward and past the tolerance
            y = x + scale * rng.normal(size=x.size)
            if float(f(np.r_[y, w])) == 1.0:
                assert form.accepts(y)
    bad = np.r_[x[:-1], math.nan]
    assert float(f(np.r_[bad, w])) == 0.0 and not form.accepts(bad)
    far = x.copy()
    far[0] += 10 * FEAS_TOL * max(1.0, float(np.abs(x).max()))
    assert float(f(np.r_[far, w])) == 0.0


def test_forms_with_bounds_are_refused(omav: Omav) -> None:
    p = exact_problem(omav, np.zeros(6), base_limits(omav, None, None))
    boxed = CycleDaqpForm(type(p)(p.P, p.q, p.G, p.h, p.A, p.b, np.full(12, -100.0), np.full(12, 100.0)))
    with pytest.raises(InputError, match="variable bounds"):
        acceptance_function(boxed)
