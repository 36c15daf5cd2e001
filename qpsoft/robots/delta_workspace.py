"""The workspace of the delta arm (seed 001, Sec. II-A.2 and IV-B.3): limits, sampling, cube fit.

:class:`SingularityReport` and :class:`WorkspaceMargins` are what
:meth:`Delta.singularity <qpsoft.robots.delta.Delta.singularity>` and
:meth:`Delta.margins <qpsoft.robots.delta.Delta.margins>` return; the functions below answer
questions about the reachable set from those (membership, uniform samples, the largest cube) and
are :class:`~qpsoft.robots.delta.Delta` methods as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError, SingularConfigurationError, UnreachableError
from .delta_geometry import vec3

if TYPE_CHECKING:
    from .delta import Delta


@dataclass(frozen=True)
class SingularityReport:
    """Conditioning of the two constraint matrices of Eq. (2) at one configuration.

    Attributes:
        cond_A: 2-norm condition number of A = ∂Γ/∂p (parallel / uncontrollable-motion singularity).
        cond_B: condition number of the diagonal B = ∂Γ/∂q (serial singularity of a chain).
        serial_margin: per chain, the signed angle [rad] of the distal link from the serial
            singularity (0 when the distal link lines up with the proximal link plane, > 0 elbow-out).
        parallel_singular: A is (numerically) singular.
        serial_singular: some chain is at the serial singularity (|serial_margin| below tolerance).
        within_buffer: some chain is closer to the serial singularity than the buffer angle.
    """

    cond_A: float
    cond_B: float
    serial_margin: np.ndarray
    parallel_singular: bool
    serial_singular: bool
    within_buffer: bool

    @property
    def singular(self) -> bool:
        return self.parallel_singular or self.serial_singular


@dataclass(frozen=True)
class WorkspaceMargins:
    """Signed margins [rad] of one configuration to each workspace limit (all ≥ 0 inside)."""

    joint_lower: np.ndarray
    joint_upper: np.ndarray
    buffer: np.ndarray
    swing: np.ndarray
    fold: np.ndarray

    def minimum(self) -> float:
        """The smallest margin [rad] (negative: some limit is violated)."""
        limits = (self.joint_lower, self.joint_upper, self.buffer, self.swing, self.fold)
        return float(min(a.min() for a in limits))

    def violated(self, tol: float = 0.0) -> list[tuple[int, str]]:
        """(1-based chain, limit name) for every limit violated by more than ``tol``."""
        if self.minimum() >= -tol:  # the common case: nothing violated
            return []
        out = []
        for name in ("joint_lower", "joint_upper", "buffer", "swing", "fold"):
            for i, m in enumerate(getattr(self, name)):
                if m < -tol:
                    out.append((i + 1, name))
        return out



def in_workspace(delta: Delta, p: Any) -> bool:
    """Whether p [m] is reachable with every workspace limit respected."""
    try:
        q = delta.ik(p)
    except UnreachableError:
        return False
    return delta.margins(q).minimum() >= 0.0


def sample_workspace(delta: Delta, n: int, rng: np.random.Generator, max_tries: int = 100) -> np.ndarray:
    """n points (rows, [m]) drawn uniformly in joint space and kept inside the workspace."""
    if n < 0:
        raise InputError(f"n must be >= 0, got {n}")
    out: list[np.ndarray] = []
    for _ in range(max_tries * max(n, 1)):
        if len(out) == n:
            break
        q = rng.uniform(delta.q_min, delta.q_max, size=3)
        try:
            if delta.margins(q).minimum() >= 0.0:
                out.append(delta.fk(q))
        except (UnreachableError, SingularConfigurationError):
            continue
    if len(out) < n:
        raise UnreachableError(f"workspace sampling found only {len(out)} of {n} points")
    return np.array(out).reshape(n, 3)


def cube_fits(delta: Delta, centre: Any, side: float, n: int = 5) -> bool:
    """Whether the axis-aligned cube of edge ``side`` [m] at ``centre`` [m] lies in the workspace.

    Checked on an n×n×n grid of the cube (corners, edges, faces and interior).
    """
    c = np.array(vec3(centre, "centre"))
    if not side > 0:
        raise InputError(f"side must be > 0, got {side}")
    ticks = np.linspace(-0.5 * side, 0.5 * side, n)
    return all(in_workspace(delta, c + [a, b, d]) for a in ticks for b in ticks for d in ticks)


def cube_centre_range(delta: Delta, side: float, z_lo: float = 0.05, z_hi: float = 0.5, step: float = 0.002,
                      n: int = 5) -> tuple[float, float] | None:
    """Range [m] of centre heights z (on the delta axis, from ``z_lo`` to ``z_hi`` in ``step`` [m])
    where a cube of edge ``side`` [m] fits."""
    zs = [z for z in np.arange(z_lo, z_hi + 1e-12, step) if cube_fits(delta, [0.0, 0.0, z], side, n)]
    return (float(min(zs)), float(max(zs))) if zs else None
