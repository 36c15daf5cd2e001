"""The qpsoft exception hierarchy.

Every public entry point raises one of these (never a bare ``assert`` or a ``None`` result), so a
caller can tell bad input from an infeasible problem from a solver that gave up.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _rebuilt(cls: type[QpsoftError], args: tuple[Any, ...]) -> QpsoftError:
    """An instance of ``cls`` with ``args`` set and ``__init__`` skipped (pickle fills the attributes)."""
    return cls.__new__(cls, *args)


class QpsoftError(Exception):
    """Base class of every error qpsoft raises on purpose.

    Every subclass pickles with its message and attributes, whatever its ``__init__`` takes, so an
    error raised in a worker process reaches the caller with its own type.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        # the default (type(self), self.args) calls __init__ with the message alone, which fails for
        # subclasses whose __init__ takes the parts the message is built from
        return _rebuilt, (type(self), self.args), self.__dict__


class InputError(QpsoftError, ValueError):
    """An argument has the wrong shape, a non-finite entry, or a value outside its range."""


class NotARotationError(InputError):
    """A 3×3 matrix handed in as a rotation is not orthonormal with determinant +1."""


class ModelFileError(QpsoftError, ValueError):
    """A model (YAML) file is missing, malformed or incomplete; names the file and the key."""

    def __init__(self, path: Any, key: str, problem: str) -> None:
        self.path = str(path)
        self.key = key
        self.problem = problem
        super().__init__(f"{self.path}: key '{key}': {problem}")


class UnknownSolverError(QpsoftError, ValueError):
    """A solver was named that is not installed on this machine; lists those that are."""

    def __init__(self, name: str, available: list[str], kind: str = "QP") -> None:
        self.name = name
        self.available = list(available)
        super().__init__(
            f"unknown {kind} solver '{name}'; available on this machine: {', '.join(self.available)}"
        )


class NoSolutionFound(QpsoftError):
    """A solver returned without a solution (infeasible, iteration limit, numerical failure).

    Attributes:
        problem: the problem that was handed to the solver.
        result: whatever partial result the solver produced (may be ``None``).
        status: the solver's own status string.
    """

    def __init__(self, problem: Any, result: Any = None, status: str = "unknown", solver: str = "") -> None:
        self.problem = problem
        self.result = result
        self.status = status
        self.solver = solver
        super().__init__(f"solver '{solver}' found no solution (status: {status})")


class UnreachableError(QpsoftError, ValueError):
    """A requested target (pose, point) lies outside the reachable set under the bounds."""


class ChainUnreachableError(UnreachableError):
    """One chain of the delta arm cannot reach the requested point; ``chain`` is its 1-based index."""

    def __init__(self, chain: int, point: Any, problem: str) -> None:
        self.chain = chain
        self.point = np.asarray(point, dtype=float)
        super().__init__(f"delta chain {chain} cannot reach p = {self.point.round(5).tolist()} m: {problem}")


class SingularConfigurationError(QpsoftError, ValueError):
    """A configuration is at (or numerically too close to) a kinematic singularity."""


class EquilibriumError(QpsoftError):
    """The arm's quasi-static equilibrium did not converge (the residual is reported)."""
