"""Every qpsoft error lives in ``qpsoft.errors`` and survives pickling with its type, message and
attributes, so one raised in a worker process reaches the caller typed (not as ``BrokenProcessPool``)."""

from __future__ import annotations

import inspect
import pickle
import typing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from qpsoft import errors
from qpsoft.params import ModelReader
from qpsoft.solvers import QPProblem

ERROR_CLASSES = sorted(
    (cls for _, cls in inspect.getmembers(errors, inspect.isclass)
     if issubclass(cls, BaseException) and cls.__module__ == errors.__name__),
    key=lambda cls: cls.__name__,
)

# one distinctive sample per constructor annotation; a new annotation needs a new entry here
SAMPLES: dict[Any, Any] = {
    str: "a message naming what is wrong",
    int: 3,
    float: 0.25,
    list[str]: ["daqp", "osqp"],
    Any: np.array([0.1, -0.2, 0.3]),
}


def _constructor_arguments(cls: type) -> dict[str, Any]:
    """Keyword arguments for every parameter of ``cls.__init__``, chosen from its annotations."""
    if cls.__init__ is BaseException.__init__:
        return {}
    hints = typing.get_type_hints(cls.__init__, vars(errors))
    kwargs = {}
    for name, param in inspect.signature(cls.__init__).parameters.items():
        if name == "self" or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
            continue
        hint = hints.get(name, Any)
        assert hint in SAMPLES, f"{cls.__name__}.__init__({name}: {hint}): add a sample value to SAMPLES"
        kwargs[name] = SAMPLES[hint]
    return kwargs


def _make(cls: type) -> BaseException:
    kwargs = _constructor_arguments(cls)
    return cls(**kwargs) if kwargs else cls(f"{cls.__name__}: something named is wrong")


def _assert_same_error(a: BaseException, b: BaseException) -> None:
    assert type(b) is type(a)
    assert str(b) == str(a)
    assert b.args == a.args
    assert vars(b).keys() == vars(a).keys()
    for key, value in vars(a).items():
        np.testing.assert_equal(vars(b)[key], value, err_msg=f"{type(a).__name__}.{key}")


def test_the_errors_module_defines_the_whole_hierarchy() -> None:
    names = {cls.__name__ for cls in ERROR_CLASSES}
    assert {"QpsoftError", "ModelFileError", "UnknownSolverError", "NoSolutionFound",
            "ChainUnreachableError", "EquilibriumError"} <= names
    assert all(issubclass(cls, errors.QpsoftError) for cls in ERROR_CLASSES)


def test_moved_errors_still_import_from_their_old_modules() -> None:
    from qpsoft.robots.delta import ChainUnreachableError
    from qpsoft.sim.hpn_plant import EquilibriumError

    assert ChainUnreachableError is errors.ChainUnreachableError
    assert EquilibriumError is errors.EquilibriumError


@pytest.mark.parametrize("cls", ERROR_CLASSES, ids=lambda cls: cls.__name__)
def test_pickle_round_trip_keeps_type_message_and_attributes(cls: type) -> None:
    err = _make(cls)
    for protocol in range(pickle.HIGHEST_PROTOCOL + 1):
        _assert_same_error(err, pickle.loads(pickle.dumps(err, protocol=protocol)))


def test_attributes_set_after_construction_survive() -> None:
    err = errors.NoSolutionFound(QPProblem(P=np.eye(2), q=np.ones(2)), result=np.zeros(2), status="max_iter",
                                 solver="osqp")
    err.cycle = 7
    back = pickle.loads(pickle.dumps(err))
    assert back.cycle == 7 and back.status == "max_iter" and back.solver == "osqp"
    np.testing.assert_array_equal(back.problem.P, np.eye(2))
    assert "osqp" in str(back) and "max_iter" in str(back)


def _unreachable_in_worker(point: list[float]) -> None:
    raise errors.ChainUnreachableError(2, point, "beyond the distal link length")


def test_errors_raised_in_a_worker_process_arrive_typed(tmp_path: Path) -> None:
    with ProcessPoolExecutor(max_workers=1) as pool:
        missing = pool.submit(ModelReader, tmp_path / "absent.yaml")
        unreachable = pool.submit(_unreachable_in_worker, [0.0, 0.0, -2.0])
        with pytest.raises(errors.ModelFileError) as info:
            missing.result(timeout=60)
        assert info.value.path == str(tmp_path / "absent.yaml") and info.value.key == "<file>"
        with pytest.raises(errors.ChainUnreachableError, match="chain 2") as chain:
            unreachable.result(timeout=60)
        assert chain.value.chain == 2
        np.testing.assert_array_equal(chain.value.point, [0.0, 0.0, -2.0])
