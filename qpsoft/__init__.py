"""qpsoft: optimization-based (QP/NLP) control of manipulators on a moving base."""

from __future__ import annotations

from .errors import (
    InputError,
    ModelFileError,
    NoSolutionFound,
    NotARotationError,
    QpsoftError,
    SingularConfigurationError,
    UnknownSolverError,
    UnreachableError,
)

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "ModelFileError",
    "NoSolutionFound",
    "NotARotationError",
    "QpsoftError",
    "SingularConfigurationError",
    "UnknownSolverError",
    "UnreachableError",
    "__version__",
]
