"""Fuzzing the public entry points: every bad input gets a typed error or a flagged, safe result.

Each check feeds one entry point inputs from :func:`garbage` (wrong types, text, ragged lists, wrong
shapes, NaN/inf, huge numbers) mixed with inputs of the right shape and wild values, and sorts the
outcome: a :class:`~qpsoft.errors.QpsoftError` subclass (typed), a result the entry point flags as
unusable (the controller holding its command with a flag), a result that passes the entry point's
safety check (accepted), or a failure (a raw exception, or an unsafe result). Failures must be 0.

``pytest tests/test_fuzz.py -s`` prints the counts; ``QPSOFT_FUZZ_EXAMPLES`` sets the examples per
check (``benchmarks/fuzz_budget.py`` runs a large budget).
"""

from __future__ import annotations

import os
import signal
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qpsoft import lie
from qpsoft.control.planning import plan_roll, plan_target
from qpsoft.errors import QpsoftError
from qpsoft.interface import Measurement
from qpsoft.params import ModelReader
from qpsoft.robots.hpn import NQ, HPNArm
from qpsoft.solvers import QPProblem, available_qp_solvers, solve_qp

EXAMPLES = int(os.environ.get("QPSOFT_FUZZ_EXAMPLES", "25"))
#: the smoke run draws the same inputs every time; a large budget draws fresh ones
DERANDOMIZE = "QPSOFT_FUZZ_EXAMPLES" not in os.environ
#: the closed-loop checks run the whole controller; a fifth of the budget keeps the file < 20 s
CYCLE_EXAMPLES = max(5, EXAMPLES // 5)
fuzz = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=DERANDOMIZE,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])
fuzz_cycles = settings(fuzz, max_examples=CYCLE_EXAMPLES)

# overflow to inf in the wild inputs is expected and judged by the results
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning", "ignore::UserWarning")

COUNTS: Counter[str] = Counter()
HANG_S = 10  # [s] an entry point still running after this counts as a hang (a loaded machine is slow)
ABSURD_HANG_S = 2  # [s] the same for the durations known to hang, so that their xfail costs little


# ----------------------------------------------------------------------------- inputs
real = st.floats(allow_nan=True, allow_infinity=True)
wild = st.one_of(real, st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-300, 7.0, -1.0]))
garbage_scalar = st.one_of(wild, st.integers(-(10**30), 10**30), st.booleans(), st.none(), st.text(max_size=4),
                           st.sampled_from(["1.5", "nan", b"0", 1j, object()]))


def garbage(shape: tuple[int, ...] = ()) -> st.SearchStrategy[Any]:
    """Anything: scalars of every type, ragged or nested lists, dicts, arrays of random shape, and
    arrays of ``shape`` itself with wild values (the case a shape check alone lets through)."""
    ragged = st.lists(st.one_of(wild, st.lists(wild, max_size=3), st.text(max_size=2)), max_size=6)
    rand_shape = st.lists(st.integers(0, 5), max_size=3).map(tuple)
    arrays = rand_shape.flatmap(lambda s: st.lists(wild, min_size=int(np.prod(s)), max_size=int(np.prod(s)))
                                .map(lambda v, s=s: np.array(v, dtype=float).reshape(s)))
    size = int(np.prod(shape))
    right_shape = st.lists(wild, min_size=size, max_size=size).map(lambda v: np.array(v, dtype=float).reshape(shape))
    return st.one_of(garbage_scalar, ragged, arrays, right_shape, st.dictionaries(st.text(max_size=2), wild, max_size=2))


def numeric_garbage(shape: tuple[int, ...] = ()) -> st.SearchStrategy[Any]:
    """Numbers only (what a shape and finiteness check must catch): wild scalars, flat lists of any
    length, arrays of random shape and arrays of ``shape`` with wild values."""
    size = int(np.prod(shape))
    right_shape = st.lists(wild, min_size=size, max_size=size).map(lambda v: np.array(v, dtype=float).reshape(shape))
    return st.one_of(wild, st.lists(wild, max_size=24).map(np.array), right_shape)


#: inputs that are not numbers at all, for the entry points outside this change that still raise raw errors
NON_NUMERIC = ["abc", [[1.0, 2.0], [3.0]], [None] * 16, {"p": 1.0}, ["1.0"] * 21]


@st.composite
def near_rotations(draw: st.DrawFn) -> np.ndarray:
    """Rotations, reflections, scaled and perturbed rotations."""
    w = np.array(draw(st.lists(st.floats(-10, 10), min_size=3, max_size=3)))
    R = lie.exp_so3(w)
    kind = draw(st.sampled_from(["rotation", "reflection", "scaled", "noisy"]))
    if kind == "reflection":
        R = R @ np.diag([1.0, 1.0, -1.0])
    elif kind == "scaled":
        R = R * draw(st.floats(0.5, 1.5))
    elif kind == "noisy":
        R = R + draw(st.floats(-1e-2, 1e-2))
    return R


@st.composite
def near_transforms(draw: st.DrawFn) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = draw(near_rotations())
    T[:3, 3] = draw(st.lists(wild, min_size=3, max_size=3))
    if draw(st.booleans()):
        T[3] = draw(st.lists(st.floats(-2, 2), min_size=4, max_size=4))
    return T


# ----------------------------------------------------------------------------- the judge
@contextmanager
def deadline(seconds: int) -> Iterator[None]:
    """TimeoutError inside the block after ``seconds`` (a hang is a failure, not a stuck suite)."""
    def on_alarm(signum: int, frame: Any) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def judge(fn: Callable[[], Any], safe: Callable[[Any], str | bool] = lambda r: True, known: bool = False,
          hang_s: int = HANG_S) -> str:
    """Run ``fn`` and sort its outcome; AssertionError (a failure) on a raw exception or an unsafe
    result. ``safe(result)`` returns True (accepted), ``"flagged"`` or False (unsafe). ``known``:
    an entry point whose failures are expected until another area's change lands (an xfail test);
    they are counted apart."""
    COUNTS["tried"] += 1
    failures = "known failures (xfail)" if known else "failures"
    try:
        with deadline(hang_s):
            result = fn()
    except QpsoftError:
        COUNTS["typed error"] += 1
        return "typed"
    except Exception as exc:  # the failure the fuzzing looks for
        COUNTS[failures] += 1
        raise AssertionError(f"raw {type(exc).__name__}: {exc}") from exc
    verdict = safe(result)
    if verdict is False:
        COUNTS[failures] += 1
        raise AssertionError(f"unsafe result {result!r}")
    outcome = "flagged" if verdict == "flagged" else "accepted"
    COUNTS[f"{outcome} result"] += 1
    return outcome


def finite(*shape: int) -> Callable[[Any], bool]:
    """A safety check: a finite float array of ``shape``."""
    return lambda r: np.shape(r) == shape and bool(np.all(np.isfinite(r)))


@pytest.fixture(scope="module", autouse=True)
def report_counts() -> Iterator[None]:
    yield
    print("\nfuzz counts: " + ", ".join(f"{k} {COUNTS[k]}" for k in
                                       ("tried", "typed error", "flagged result", "accepted result", "failures",
                                        "known failures (xfail)")))


# ----------------------------------------------------------------------------- lie
def _rotation_is_safe(R: Any) -> bool:
    lie.as_rotation(R, tol=1e-6)
    return True


LIE_ONE_ARGUMENT = {
    "hat": (lambda x: lie.hat(x), (3,), finite(3, 3)),
    "vee": (lambda x: lie.vee(x), (3, 3), finite(3)),
    "exp_so3": (lambda x: lie.exp_so3(x), (3,), _rotation_is_safe),
    "log_so3": (lambda x: lie.log_so3(x), (3, 3), finite(3)),
    "left_jacobian_so3": (lambda x: lie.left_jacobian_so3(x), (3,), finite(3, 3)),
    "exp_se3": (lambda x: lie.exp_se3(x), (6,), finite(4, 4)),
    "log_se3": (lambda x: lie.log_se3(x), (4, 4), finite(6)),
    "inverse": (lambda x: lie.inverse(x), (4, 4), finite(4, 4)),
    "error_norms": (lambda x: lie.error_norms(x), (6,), finite(2)),
    "pose_from_user": (lambda x: lie.pose_from_user(x), (6,), finite(4, 4)),
    "pose_to_user": (lambda x: lie.pose_to_user(x), (4, 4), finite(6)),
    "wrap_angle": (lambda x: lie.wrap_angle(x), (), lambda r: -np.pi < r <= np.pi),
    "rot_x": (lambda x: lie.rot_x(x), (), _rotation_is_safe),
    "quat_to_rot": (lambda x: lie.quat_to_rot(x), (4,), lambda r: np.shape(r) == (3, 3)),  # NaN propagates
    "rot_to_quat": (lambda x: lie.rot_to_quat(x), (3, 3), finite(4)),
    "transform": (lambda x: lie.transform(x), (3, 3), finite(4, 4)),
    "as_rotation": (lambda x: lie.as_rotation(x), (3, 3), finite(3, 3)),
}


@pytest.mark.parametrize("name", sorted(LIE_ONE_ARGUMENT))
@fuzz
@given(data=st.data())
def test_lie_functions_give_typed_errors_or_safe_results(name: str, data: st.DataObject) -> None:
    fn, shape, safe = LIE_ONE_ARGUMENT[name]
    x = data.draw(st.one_of(garbage(shape), near_rotations() if shape == (3, 3) else garbage(shape),
                            near_transforms() if shape == (4, 4) else garbage(shape)))
    judge(lambda: fn(x), safe)


@fuzz
@given(a=st.one_of(garbage((4, 4)), near_transforms()), b=st.one_of(garbage((4, 4)), near_transforms()),
       u=garbage(), v=garbage())
def test_lie_two_argument_functions(a: Any, b: Any, u: Any, v: Any) -> None:
    judge(lambda: lie.pose_error(a, b), finite(6))
    judge(lambda: lie.unwrap_to(u, v), lambda r: np.isfinite(r))
    judge(lambda: lie.quat_multiply(u, v), finite(4))


# ----------------------------------------------------------------------------- QP layer
@st.composite
def qp_inputs(draw: st.DrawFn) -> dict[str, Any]:
    """Problems of 2 variables: some valid (possibly infeasible or non-convex), some garbage."""
    n = 2
    if draw(st.booleans()):
        L = np.array(draw(st.lists(st.floats(-3, 3), min_size=4, max_size=4))).reshape(2, 2)
        P = L @ L.T if draw(st.booleans()) else L  # convex, or anything
    else:
        P = draw(garbage((n, n)))
    kw = {"P": P, "q": draw(st.one_of(st.lists(st.floats(-5, 5), min_size=2, max_size=2), garbage((n,))))}
    if draw(st.booleans()):
        kw["G"] = draw(st.one_of(st.lists(st.lists(st.floats(-2, 2), min_size=2, max_size=2), min_size=1, max_size=3),
                                 garbage((1, n))))
        rows = len(kw["G"]) if isinstance(kw["G"], list) else 1
        kw["h"] = draw(st.one_of(st.lists(st.floats(-2, 2), min_size=rows, max_size=max(rows, 3)), garbage((1,))))
    if draw(st.booleans()):
        kw["lb"] = draw(st.one_of(st.just([-1.0, -1.0]), garbage((n,))))
        kw["ub"] = draw(st.one_of(st.just([1.0, 1.0]), garbage((n,))))
    return kw


def _qp_solution_is_safe(problem: QPProblem) -> Callable[[Any], bool]:
    return lambda sol: bool(sol.found and np.all(np.isfinite(sol.x)) and problem.violation(sol.x) <= 1e-5
                            * max(1.0, float(np.max(np.abs(sol.x)))))


@fuzz
@given(kw=qp_inputs(), solver=st.sampled_from(available_qp_solvers()))
def test_qp_problems_and_solvers(kw: dict[str, Any], solver: str) -> None:
    problems: list[QPProblem] = []
    judge(lambda: problems.append(QPProblem(**kw)))
    if problems:
        judge(lambda: solve_qp(problems[0], solver), _qp_solution_is_safe(problems[0]))


@fuzz
@given(problem=garbage(), tol=garbage(), init=garbage((2,)))
def test_solve_qp_arguments(problem: Any, tol: Any, init: Any) -> None:
    judge(lambda: solve_qp(problem))
    good = QPProblem(np.eye(2), np.ones(2), lb=-np.ones(2), ub=np.ones(2))
    judge(lambda: solve_qp(good, feas_tol=tol), _qp_solution_is_safe(good))
    judge(lambda: solve_qp(good, "osqp", initvals=init), _qp_solution_is_safe(good))


# ----------------------------------------------------------------------------- the arm
@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


@fuzz
@given(q=numeric_garbage((NQ,)), p=numeric_garbage((16,)))
def test_arm_kinematics_and_actuation_numeric(arm: HPNArm, q: Any, p: Any) -> None:
    judge(lambda: arm.fk(q), finite(4, 4))
    judge(lambda: arm.pressures_to_inputs(p), finite(12))


@pytest.mark.parametrize("x", NON_NUMERIC, ids=repr)
def test_arm_kinematics_and_actuation_non_numeric(arm: HPNArm, x: Any) -> None:
    judge(lambda: arm.fk(x), finite(4, 4))
    judge(lambda: arm.pressures_to_inputs(x), finite(12))


# ----------------------------------------------------------------------------- planning
@fuzz
@given(roll=st.one_of(garbage(), st.floats(-1e15, 1e15)), now=st.one_of(garbage(), st.floats(-1, 6)),
       stroke=st.one_of(garbage((2,)), st.tuples(st.floats(-1, 1), st.floats(3, 6))),
       margin=st.one_of(garbage(), st.floats(-1, 1)))
def test_plan_roll(roll: Any, now: Any, stroke: Any, margin: Any) -> None:
    def safe(plan: Any) -> bool:
        lo, hi = stroke[0] + margin, stroke[1] - margin
        inside = all(lo - 1e-9 <= m.theta_from <= hi + 1e-9 and lo - 1e-9 <= m.theta_to <= hi + 1e-9
                     for m in plan.moves if m.kind == "stroke" and len(plan.moves) > 1)
        return inside and abs(sum(m.tool_roll for m in plan.moves) - roll) <= 1e-6 * max(1.0, abs(roll))

    judge(lambda: plan_roll(roll, now, stroke, margin), safe)


@fuzz_cycles
@given(T=st.one_of(garbage((4, 4)), near_transforms().filter(lambda T: not np.all(np.isfinite(T)))),
       q=garbage((NQ,)), tol=garbage())
def test_plan_target_rejects_bad_requests(arm: HPNArm, T: Any, q: Any, tol: Any) -> None:
    def typed_unless_valid(plan: Any) -> bool:
        return np.all(np.isfinite(plan.T_nearest))

    judge(lambda: plan_target(arm, T, max_iters=2, restarts=0), typed_unless_valid)
    T0 = arm.fk(arm.q0)
    judge(lambda: plan_target(arm, T0, q_start=q, max_iters=2, restarts=0), typed_unless_valid)
    judge(lambda: plan_target(arm, T0, tol_mm=tol, max_iters=2, restarts=0), typed_unless_valid)


# ----------------------------------------------------------------------------- the plant
@pytest.fixture(scope="module")
def plant() -> Any:
    from qpsoft.sim.hpn_plant import make_plant

    return make_plant("default", seed=0)


@fuzz
@given(arm_p=st.one_of(numeric_garbage((16,)), st.lists(st.floats(-1e6, 1e6), min_size=16, max_size=16)),
       pra_p=st.one_of(numeric_garbage((2,)), st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=2)))
def test_plant_command_numeric(plant: Any, arm_p: Any, pra_p: Any) -> None:
    judge(lambda: plant.command(arm_p, pra_p))  # in range (within 1 Pa, clipped) or InputError


@pytest.mark.parametrize("x", NON_NUMERIC, ids=repr)
def test_plant_command_non_numeric(plant: Any, x: Any) -> None:
    judge(lambda: plant.command(x, [2e5, 2e5]))
    judge(lambda: plant.command(np.full(16, 2e5), x))


@pytest.fixture(scope="module")
def nominal_plant() -> Any:
    from qpsoft.sim.hpn_plant import make_plant

    return make_plant("nominal")


@fuzz
@given(d=st.one_of(garbage(), st.floats(-1.0, 0.02)))
def test_plant_advance_short_or_bad_durations(nominal_plant: Any, d: Any) -> None:
    t = nominal_plant.t
    if judge(lambda: nominal_plant.advance(d)) == "typed":
        assert nominal_plant.t == t  # a rejected duration changes nothing
    assert np.isfinite(nominal_plant.t) and nominal_plant.t >= t


def test_plant_advance_absurd_durations() -> None:
    from qpsoft.sim.hpn_plant import make_plant

    plant = make_plant("default", seed=0)  # its own: an interrupted advance leaves it inconsistent
    judge(lambda: plant.advance(1e6), hang_s=ABSURD_HANG_S)  # a hang ends as a failure


# ----------------------------------------------------------------------------- the controller
@pytest.fixture(scope="module")
def controller(arm: HPNArm) -> Any:
    from qpsoft.control.controller import SoftArmController

    ctrl = SoftArmController(arm)
    ctrl.set_goal(arm.fk(arm.q0))
    return ctrl


def _command_in_range(arm: HPNArm) -> Callable[[Any], str | bool]:
    """Safe: both valve commands finite and inside the valve range; "flagged" when the controller
    says it held or fell back."""
    hpn = arm.params

    def safe(cmd: Any) -> str | bool:
        a, p = np.asarray(cmd.arm_pressures), np.asarray(cmd.pra_pressures)
        ok = (a.shape == (16,) and p.shape == (2,) and np.all(np.isfinite(a)) and np.all(np.isfinite(p))
              and np.all(a >= hpn.p_min - 1.0) and np.all(a <= hpn.p_max + 1.0)
              and np.all(p >= hpn.pra.p_min - 1.0) and np.all(p <= hpn.pra.p_max + 1.0))
        if not ok:
            return False
        status = getattr(cmd, "status", None)
        flagged = status is not None and (getattr(status, "measurement_lost", False) or getattr(status, "fallbacks", []))
        return "flagged" if flagged else True

    return safe


@st.composite
def numeric_measurements(draw: st.DrawFn) -> Measurement:
    """Frames of the right types with corrupt contents: reflected or scaled rotations, bad last rows,
    poses and angles far off, NaN, time stamps anywhere, dropouts."""
    return Measurement(draw(wild), draw(near_transforms()), draw(st.one_of(wild, st.floats(-10, 10))),
                       draw(st.booleans()))


@fuzz_cycles
@given(m=numeric_measurements())
def test_controller_step_with_corrupt_numeric_frames(controller: Any, arm: HPNArm, m: Measurement) -> None:
    judge(lambda: controller.step(m), _command_in_range(arm))


@fuzz_cycles
@given(t=wild, T=numeric_garbage((4, 4)), th=wild, valid=st.one_of(st.booleans(), wild))
def test_controller_step_with_numeric_garbage_fields(controller: Any, arm: HPNArm, t: Any, T: Any, th: Any,
                                                     valid: Any) -> None:
    judge(lambda: controller.step(Measurement(t, T, th, valid)), _command_in_range(arm))


@pytest.mark.parametrize("field", ["t", "T_world_ee", "theta_rot"])
def test_controller_step_with_non_numeric_fields(controller: Any, arm: HPNArm, field: str) -> None:
    fields = {"t": 0.0, "T_world_ee": arm.fk(arm.q0), "theta_rot": 0.0, "valid": True}
    for bad in [*NON_NUMERIC, np.zeros(0), np.zeros(3)]:
        judge(lambda: controller.step(Measurement(**{**fields, field: bad})), _command_in_range(arm))


@fuzz_cycles
@given(m=garbage())
def test_controller_step_with_a_non_measurement(controller: Any, arm: HPNArm, m: Any) -> None:
    judge(lambda: controller.step(m), _command_in_range(arm))


# ----------------------------------------------------------------------------- model files
YAML_SNIPPETS = st.one_of(
    st.text(max_size=60),
    st.sampled_from(["a: 1\na: 2\n", "a: [1, 2\n", "- 1\n- 2\n", "a: !!python/object:os.system x\n", "",
                     "a:\n  value: yes\n  source: s\n  reason: r\n", "a: {value: [1, [2]], source: s, reason: r}\n",
                     "\t- x", "a: &x [*x]\n", "a: 1e999\n", "{", "a: {value: .nan, source: s, reason: r}\n"]),
)


@fuzz
@given(text=YAML_SNIPPETS, key=st.sampled_from(["a", "a.value", "b", "", "a.b.c"]))
def test_model_reader_on_garbage_yaml(tmp_path_factory: pytest.TempPathFactory, text: str, key: str) -> None:
    path = tmp_path_factory.mktemp("yaml") / "model.yaml"
    path.write_text(text, encoding="utf-8")
    readers: list[ModelReader] = []
    judge(lambda: readers.append(ModelReader(path)))
    if readers:
        r = readers[0]
        judge(lambda: r.scalar(key), lambda v: np.isfinite(v))
        judge(lambda: r.array(key), lambda v: bool(np.all(np.isfinite(v))))
        judge(lambda: r.text(key), lambda v: isinstance(v, str))


def test_no_failures_in_the_whole_run() -> None:
    """Last in the file: every outcome above was a typed error, a flagged or an accepted safe result."""
    assert COUNTS["tried"] > 0 and COUNTS["failures"] == 0
