"""Reference trajectories of the System A protocols (seed 001, Sec. V): minimum-jerk segments, the
cube edges (Sec. V-B.2) and the EE chirp (Sec. V-C.2). Times in s, positions in m (F_W); each
trajectory returns (position, velocity, acceleration) and is smooth to acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


def min_jerk(t: float, T: float) -> tuple[float, float, float]:
    """Quintic 0 → 1 over [0, T] with zero rate and acceleration at both ends: (s, ṡ, s̈)."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    x = t / T
    return (10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5, (30 * x ** 2 - 60 * x ** 3 + 30 * x ** 4) / T,
            (60 * x - 180 * x ** 2 + 120 * x ** 3) / T ** 2)


#: Vertex route (unit cube corners) that traverses all 12 edges of the cube (4 traversed twice).
CUBE_ROUTE = ("000", "100", "110", "010", "000", "001", "101", "100", "101", "111", "110", "111", "011",
              "010", "011", "001", "000")


@dataclass(frozen=True)
class CubeTrajectory:
    """EE path along the edges of an axis-aligned cube, one min-jerk segment per edge.

    Starts at ``centre``, moves to the first corner, follows :data:`CUBE_ROUTE` (``n_edges`` of it),
    returns to the centre. Times in s from ``start``; positions in m, F_W.
    """

    centre: np.ndarray
    edge: float
    edge_time: float
    start: float = 0.0
    n_edges: int = len(CUBE_ROUTE) - 1

    def __post_init__(self) -> None:
        if not self.edge > 0 or not self.edge_time > 0:
            raise InputError("cube edge and edge_time must be > 0")
        if not 1 <= self.n_edges <= len(CUBE_ROUTE) - 1:
            raise InputError(f"n_edges must lie in [1, {len(CUBE_ROUTE) - 1}]")

    @property
    def waypoints(self) -> np.ndarray:
        corners = [np.array([float(c) for c in v]) - 0.5 for v in CUBE_ROUTE[: self.n_edges + 1]]
        pts = [np.zeros(3), *corners, np.zeros(3)]
        return np.asarray(self.centre, float) + self.edge * np.array(pts)

    @property
    def route_window(self) -> tuple[float, float]:
        """(start, end) [s] of the edge traversals (excludes the moves from and back to the centre)."""
        return self.start + self.edge_time, self.start + self.edge_time * (self.n_edges + 1)

    @property
    def end(self) -> float:
        return self.start + self.edge_time * (self.n_edges + 2)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.waypoints
        k = int(np.clip(math.floor((t - self.start) / self.edge_time), 0, len(w) - 2))
        s, sd, sdd = min_jerk(t - self.start - k * self.edge_time, self.edge_time)
        d = w[k + 1] - w[k]
        return w[k] + s * d, sd * d, sdd * d


@dataclass(frozen=True)
class ChirpTrajectory:
    """EE oscillation c + a·w(t)·sin φ(t) along ``axis`` with a linear sweep f0 → f1 over ``duration``;
    w fades in and out over ``ramp`` (min-jerk) so the path is smooth to acceleration."""

    centre: np.ndarray
    axis: np.ndarray
    amplitude: float
    f0: float
    f1: float
    duration: float
    ramp: float
    start: float = 0.0

    def frequency(self, t: float) -> float:
        """Instantaneous frequency [Hz] at time t."""
        tau = float(np.clip(t - self.start, 0.0, self.duration))
        return self.f0 + (self.f1 - self.f0) * tau / self.duration

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = t - self.start
        c, e = np.asarray(self.centre, float), np.asarray(self.axis, float)
        if tau <= 0.0 or tau >= self.duration:
            return c.copy(), np.zeros(3), np.zeros(3)
        k = (self.f1 - self.f0) / self.duration
        ph = 2 * math.pi * (self.f0 * tau + 0.5 * k * tau * tau)
        dph, ddph = 2 * math.pi * (self.f0 + k * tau), 2 * math.pi * k
        up, dup, ddup = min_jerk(tau, self.ramp)
        dn, ddn, dddn = min_jerk(self.duration - tau, self.ramp)
        w, dw, ddw = up * dn, dup * dn - up * ddn, ddup * dn - 2 * dup * ddn + up * dddn
        x = w * math.sin(ph)
        dx = dw * math.sin(ph) + w * dph * math.cos(ph)
        ddx = ddw * math.sin(ph) + 2 * dw * dph * math.cos(ph) + w * (ddph * math.cos(ph) - dph * dph * math.sin(ph))
        a = self.amplitude
        return c + a * x * e, a * dx * e, a * ddx * e
