"""Seeded sampling of actuated HPN configurations shared by the control tests."""

from __future__ import annotations

import numpy as np

from qpsoft.robots.hpn import ConfigLimits, HPNArm


def limits_violation(lim: ConfigLimits, q: np.ndarray) -> float:
    """Largest violation of the configuration limits, polytope rows scaled to unit norm [rad or m]."""
    n = np.linalg.norm(lim.G, axis=1)
    rows = float(np.max((lim.G @ q - lim.h) / n, initial=0.0))
    return max(rows, float(np.max(lim.lb - q, initial=0.0)), float(np.max(q - lim.ub, initial=0.0)))


def random_feasible_inputs(arm: HPNArm, rng: np.random.Generator, shrink: float = 0.6) -> np.ndarray:
    """Equivalent inputs P (12,) [Pa] drawn inside the pressure polytope, shrunk by ``shrink``."""
    lo, hi = arm.params.p_min, arm.params.p_max
    P = []
    for _ in range(4):
        pz = rng.uniform(lo, hi)
        r = shrink * min(4.0 * min(pz - lo, hi - pz), hi - lo)
        px, py = rng.uniform(-r, r, 2)
        s = max(1.0, (abs(px) + abs(py)) / r)
        P += [px / s, py / s, pz]
    return np.array(P)


def sample_feasible_configs(arm: HPNArm, n: int, seed: int, shrink: float = 0.6) -> list[np.ndarray]:
    """Configurations q0 + J_a P of random equivalent inputs inside the pressure polytope (shrunk
    by ``shrink``) and the configuration limits, with PRA angles inside 85 % of the stroke."""
    rng = np.random.default_rng(seed)
    G, h = arm.input_polytope()
    lim = arm.configuration_limits()
    out = []
    while len(out) < n:
        P = random_feasible_inputs(arm, rng, shrink)
        assert np.all(G @ P <= h)
        q = arm.full_q(arm.q_arm_from_inputs(P), rng.uniform(*(0.85 * np.array(arm.params.pra.stroke))))
        if limits_violation(lim, q) <= 1e-9:
            out.append(q)
    return out
