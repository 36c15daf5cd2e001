"""Seeded sampling of the plant's reachable end-effector poses (seed 000, Fig. 3(a)).

Random feasible chamber pressures and PRA angles are pushed through the plant's quasi-static arm
(gravity and payload included), so the samples are what the simulated robot can actually reach,
not what the controller's model believes. Three pressure distributions are mixed: independent
uniform chambers (the interior), random on/off chambers (polytope vertices), co-planar bending of
all segments and pure common-mode extension (the envelope under maximum bending and extension,
where Fig. 3 measures it).

    python -m qpsoft.sim.workspace --n 3000 --seed 0
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from .arm_statics import ArmStatics, EquilibriumError
from .hpn_params import HPNPlantParams, load_plant_params, with_overrides

PAPER_LATERAL_MM = 1100.0  # Fig. 3(a), "approximately 1100 mm laterally"
PAPER_LONGITUDINAL_MM = 890.0  # Fig. 3(a), "890 mm longitudinally"
MODES = ("uniform", "vertices", "coplanar", "common")


@dataclass(frozen=True)
class WorkspaceSamples:
    """Reachable poses of the plant.

    Attributes:
        T_world_ee: (n, 4, 4) end-effector poses [m].
        arm_pressures_Pa: (n, 16) chamber pressures; theta_rot: (n,) PRA angles [rad];
        mode: (n,) index into :data:`MODES` of the distribution each sample came from;
        failed: samples whose equilibrium did not converge (left out).
    """

    T_world_ee: np.ndarray
    arm_pressures_Pa: np.ndarray
    theta_rot: np.ndarray
    mode: np.ndarray
    failed: int

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) end-effector positions [m]."""
        return self.T_world_ee[:, :3, 3]


def sample_pressures(rng: np.random.Generator, mode: str, n_seg: int, p_min: float, p_max: float) -> np.ndarray:
    """One feasible chamber-pressure vector (4 n_seg,) [Pa] from the named distribution.

    ``uniform``: every chamber uniform in range. ``vertices``: every chamber at p_min or p_max.
    ``coplanar``: every segment bends away from the same chamber (random of the four) with a
    differential that favours the full range, side chambers at a common random level.
    ``common``: every segment straight, its four chambers at one level that favours the full range.
    """
    if mode == "uniform":
        return rng.uniform(p_min, p_max, 4 * n_seg)
    if mode == "vertices":
        return np.where(rng.random(4 * n_seg) < 0.5, p_min, p_max)
    if mode == "coplanar":
        a = int(rng.integers(4))
        p = np.empty((n_seg, 4))
        span = p_max - p_min
        for i in range(n_seg):
            u = np.sqrt(rng.random())  # bias toward full differential
            side = p_min + span * rng.random()
            p[i] = side
            p[i, a] = p_max
            p[i, (a + 2) % 4] = p_max - u * span
        return p.ravel()
    if mode == "common":
        return np.repeat(p_min + (p_max - p_min) * np.sqrt(rng.random(n_seg)), 4)
    raise InputError(f"unknown sampling mode '{mode}'; choose one of {MODES}")


def sample_workspace(n: int, seed: int = 0, params: HPNPlantParams | None = None,
                     modes: tuple[str, ...] = MODES, payload_kg: float = 0.0, **overrides: Any) -> WorkspaceSamples:
    """Sample ``n`` reachable poses (cycling through ``modes``) with PRA angles uniform over the stroke.

    Args:
        n: number of samples; seed: generator seed; params: plant parameters (default model files);
        modes: pressure distributions to cycle through; payload_kg: end-effector payload;
        **overrides: plant parameter overrides (e.g. ``gravity=False``).
    """
    if n < 1:
        raise InputError(f"n must be >= 1, got {n}")
    for m in modes:
        if m not in MODES:
            raise InputError(f"unknown sampling mode '{m}'; choose from {MODES}")
    params = with_overrides(params or load_plant_params(), **overrides)
    hpn = params.hpn
    statics = ArmStatics(hpn, params.arm, params.chambers, params.honeycomb)
    statics.set_payload(payload_kg)
    rng = np.random.default_rng(seed)
    n_seg = len(hpn.length)
    lo, hi = hpn.pra.stroke
    poses, pressures, thetas, kinds = [], [], [], []
    failed = 0
    for k in range(n):
        mode = modes[k % len(modes)]
        p = sample_pressures(rng, mode, n_seg, hpn.p_min, hpn.p_max)
        theta = float(rng.uniform(lo, hi))
        x_rest, stiff = statics.rest_and_stiffness(p)
        try:
            eq = statics.solve(theta, x_rest, stiff)
        except EquilibriumError:
            failed += 1
            continue
        poses.append(statics.poses(theta, eq.x)[0])
        pressures.append(p)
        thetas.append(theta)
        kinds.append(MODES.index(mode))
    # reshape keeps the row shapes when every equilibrium failed (an empty list has no shape of its own)
    return WorkspaceSamples(np.array(poses).reshape(-1, 4, 4), np.array(pressures).reshape(-1, 4 * n_seg),
                            np.array(thetas), np.array(kinds, dtype=int), failed)


def envelope(samples: WorkspaceSamples) -> dict[str, float]:
    """Extent of the sampled positions [mm]: lateral (horizontal) and longitudinal (vertical, z).

    ``lateral_mm`` is the largest horizontal span over 180 directions (Fig. 3(a) shows a side view),
    ``x_span_mm``/``y_span_mm`` the spans along the world axes, ``reach_mm`` the largest distance
    from the vertical axis, ``z_min_mm``/``z_max_mm`` the vertical bounds.
    """
    P = samples.positions * 1e3
    angles = np.linspace(0.0, np.pi, 180, endpoint=False)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    proj = P[:, :2] @ dirs.T
    return {
        "lateral_mm": float(np.max(proj.max(axis=0) - proj.min(axis=0))),
        "longitudinal_mm": float(P[:, 2].max() - P[:, 2].min()),
        "x_span_mm": float(np.ptp(P[:, 0])),
        "y_span_mm": float(np.ptp(P[:, 1])),
        "reach_mm": float(np.max(np.hypot(P[:, 0], P[:, 1]))),
        "z_min_mm": float(P[:, 2].min()),
        "z_max_mm": float(P[:, 2].max()),
        "samples": float(len(P)),
        "failed": float(samples.failed),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Sample the plant's reachable workspace and compare with Fig. 3(a).")
    ap.add_argument("--n", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-gravity", action="store_true")
    args = ap.parse_args(argv)
    env = envelope(sample_workspace(args.n, args.seed, gravity=not args.no_gravity))
    print(f"samples {env['samples']:.0f} (failed {env['failed']:.0f}), seed {args.seed}, "
          f"gravity {'off' if args.no_gravity else 'on'}")
    print(f"{'':18s} {'plant':>8s} {'paper':>8s}")
    print(f"{'lateral [mm]':18s} {env['lateral_mm']:8.0f} {PAPER_LATERAL_MM:8.0f}")
    print(f"{'longitudinal [mm]':18s} {env['longitudinal_mm']:8.0f} {PAPER_LONGITUDINAL_MM:8.0f}")
    print(f"reach {env['reach_mm']:.0f} mm, z in [{env['z_min_mm']:.0f}, {env['z_max_mm']:.0f}] mm, "
          f"x span {env['x_span_mm']:.0f} mm, y span {env['y_span_mm']:.0f} mm")


if __name__ == "__main__":
    main()
