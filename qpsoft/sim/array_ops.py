"""Two array namespaces for the plant's integration formulas, so each formula is written once.

The valve, chamber-fill and PRA updates (:mod:`.valves`, :mod:`.chambers`, :mod:`.pra`) take an
``ops`` argument: :data:`NUMPY` evaluates them on numbers and arrays (the single-object classes and
their tests), :data:`CASADI` builds them as CasADi SX expressions, which :mod:`.air_frame` compiles
into one function per motion-capture frame. Both spell the same operations (``if_else`` evaluates both
branches and selects, as ``np.where`` and ``casadi.if_else`` do).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class ArrayOps:
    """Element-wise operations of one backend."""

    fmin: Callable[[Any, Any], Any]
    fmax: Callable[[Any, Any], Any]
    fabs: Callable[[Any], Any]
    sign: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    if_else: Callable[[Any, Any, Any], Any]
    logic_and: Callable[[Any, Any], Any]
    logic_or: Callable[[Any, Any], Any]

    def copysign(self, magnitude: Any, sign_of: Any) -> Any:
        """|magnitude| with the sign of ``sign_of`` (+ at 0)."""
        return self.if_else(sign_of >= 0.0, magnitude, -magnitude)

    def clip(self, x: Any, lo: Any, hi: Any) -> Any:
        return self.fmin(self.fmax(x, lo), hi)


NUMPY = ArrayOps(np.minimum, np.maximum, np.abs, np.sign, np.sqrt, np.where, np.logical_and, np.logical_or)
CASADI = ArrayOps(ca.fmin, ca.fmax, ca.fabs, ca.sign, ca.sqrt, ca.if_else, ca.logic_and, ca.logic_or)
