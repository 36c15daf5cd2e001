"""The one spelling of how a step is computed: ``pinv``, ``qp:<solver>`` or ``nlp:<solver>``."""

from __future__ import annotations

from typing import NamedTuple

from ..errors import InputError, UnknownSolverError
from .nlp import available_nlp_solvers
from .qp import check_solver

METHOD_KINDS = ("pinv", "qp", "nlp")


class Method(NamedTuple):
    """A parsed method: ``kind`` is ``"pinv"``, ``"qp"`` or ``"nlp"``; ``solver`` is empty for pinv."""

    kind: str
    solver: str

    def __str__(self) -> str:
        return self.kind if self.kind == "pinv" else f"{self.kind}:{self.solver}"


def split_method(method: str, kinds: tuple[str, ...] = METHOD_KINDS, what: str = "") -> Method:
    """Syntax check of ``"pinv"`` | ``"qp:<solver>"`` | ``"nlp:<solver>"`` → :class:`Method`, without
    asking whether the solver is installed (presets are data, validated before any solver is built).

    Args:
        kinds: the kinds the caller accepts (e.g. ``("pinv", "qp")`` for an allocation).
        what: the setting being checked, named in the error (e.g. ``"allocation"``).

    Raises:
        InputError: the text is not one of the accepted forms.
    """
    kind, _, solver = str(method).partition(":")
    accepted = " or ".join("'pinv'" if k == "pinv" else f"'{k}:<solver>'" for k in kinds)
    if kind not in METHOD_KINDS or (str(method) != "pinv" if kind == "pinv" else not solver):
        where = f" for {what}" if what else ""
        raise InputError(f"unknown optimisation method '{method}'{where}: use {accepted}")
    if kind not in kinds:
        raise InputError(f"{what or 'the method'} must be {accepted}, got '{method}'")
    return Method(kind, solver)


def parse_method(method: str, kinds: tuple[str, ...] = METHOD_KINDS, what: str = "") -> Method:
    """``"pinv"`` | ``"qp:<solver>"`` | ``"nlp:<solver>"`` → :class:`Method`, the solver checked as installed.

    Args:
        kinds: the kinds the caller accepts (e.g. ``("pinv", "qp")`` for an allocation).
        what: the setting being checked, named in the error.

    Raises:
        InputError: the text is not one of the accepted forms.
        UnknownSolverError: the named solver is not installed (the message lists those that are).
    """
    kind, solver = split_method(method, kinds, what)
    if kind == "qp":
        return Method("qp", check_solver(solver))
    if kind == "nlp":
        avail = available_nlp_solvers()
        if solver not in avail:
            raise UnknownSolverError(solver, avail, "NLP")
    return Method(kind, solver)
