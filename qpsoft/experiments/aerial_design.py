"""Delta design optimization of seed 001 (Sec. IV-B.1): the shortest links whose workspace holds a
0.2 m cube, by an evolutionary optimizer (differential evolution).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import InputError
from ..robots.delta import Delta
from .cli_args import ExperimentCommand, build_config, given, positive_int, run_options
from .common import AerialProtocol
from .output import Plot, Report
from .progress import progress_bar


@dataclass(frozen=True)
class DesignConfig(AerialProtocol):
    """Settings of the design search: cube edge ``side_m`` [m], link ``bounds_m`` ((l_P), (l_D)) [m],
    ``maxiter`` generations of ``popsize`` (× 2) candidates; ``robot_path`` None: the packaged delta."""

    side_m: float = 0.2
    bounds_m: tuple[tuple[float, float], ...] = ((0.08, 0.30), (0.12, 0.40))
    maxiter: int = 30
    popsize: int = 10
    robot_path: str | None = None

    QUICK: ClassVar[dict[str, Any]] = {"maxiter": 2, "popsize": 4}

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.side_m > 0 or self.maxiter < 1 or self.popsize < 1:
            raise InputError("side_m > 0, maxiter >= 1 and popsize >= 1 are required")


COMMAND = ExperimentCommand(
    "aerial_design", __doc__, lambda a: build_config(DesignConfig, a, **given(a, maxiter="maxiter")),
    lambda cfg, a: run_design_optimization(cfg, **run_options(a)), lambda r: design_report(r), "design.md",
    lambda p: p.add_argument("--maxiter", type=positive_int, default=None, help="generations of the optimizer (default 30)"), parallel=False)


def with_links(base: Delta, l_P: float, l_D: float) -> Delta:
    """``base`` with the proximal and distal links ``l_P``, ``l_D`` [m]; every other parameter kept."""
    return Delta(base.r_B, base.r_T, float(l_P), float(l_D), base.q_min, base.q_max, base.buffer_angle,
                 base.swing_max, base.elbow_angle_max)


def cube_infeasibility(delta: Any, side: float, z_grid: np.ndarray, n: int = 3) -> tuple[float, float | None]:
    """Smallest fraction of an n×n×n grid of the axis-aligned cube (edge ``side`` [m], centred on the
    delta axis) outside the workspace, over centre heights ``z_grid`` [m]; and a height where it is 0."""
    ticks = np.linspace(-0.5 * side, 0.5 * side, n)
    pts = np.array([[a, b, c] for a in ticks for b in ticks for c in ticks])
    corners_first = np.argsort(-np.abs(pts).sum(axis=1), kind="stable")  # corners fail first: test them early
    best, best_z = 1.0, None
    for z in z_grid:
        out = 0
        for k in corners_first:
            if not delta.in_workspace(pts[k] + [0.0, 0.0, z]):
                out += 1
                if out / len(pts) >= best:
                    break
        frac = out / len(pts)
        best = min(best, frac)
        if frac == 0.0:
            return 0.0, float(z)
    return best, best_z


def _repair(make: Any, x: np.ndarray, side: float) -> tuple[tuple[float, float] | None, float]:
    """Centre heights where ``make(x)`` holds the cube on the fine grid, and the factor (1 when it
    does) both links were scaled by to get there: grown in 2 % steps, then bisected 6 times."""
    fits = make(x).cube_centre_range(side, step=0.002, n=5)
    scale = 1.0
    if fits is None:  # the coarse grid let a boundary point slip: grow both links until the fine grid holds
        lo, hi = 1.0, 1.0
        while fits is None and hi < 1.5:
            lo, hi = hi, hi + 0.02
            fits = make(hi * x).cube_centre_range(side, step=0.002, n=5)
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            f_mid = make(mid * x).cube_centre_range(side, step=0.002, n=5)
            if f_mid is None:
                lo = mid
            else:
                hi, fits = mid, f_mid
        scale = hi
    return fits, scale


def run_design_optimization(cfg: DesignConfig, progress: bool = True) -> dict[str, Any]:
    """Sec. IV-B.1: link lengths (l_P, l_D) [m] of the shortest delta whose workspace holds a cube of
    edge ``cfg.side_m`` (0.2 m in the paper), by differential evolution (an evolutionary optimizer).

    Cost: l_P + l_D when the cube fits (on a 3×3×3 grid at some height on the delta axis), else
    1 + l_P + l_D + the fraction of grid points outside. If the coarse optimum fails the fine check
    below, both links are scaled up by the smallest factor (bisection, 0.03 % resolution) that passes it.
    The other parameters (r_B, r_T, servo range,
    buffer, swing and folding limits) stay those of the model file. The winner is re-checked on a
    5×5×5 grid with 2 mm height steps. The paper's design also had to reach a landing retraction
    point, which is not modelled here.
    """
    from scipy.optimize import differential_evolution

    side, bounds, maxiter, popsize = cfg.side_m, cfg.bounds_m, cfg.maxiter, cfg.popsize
    base = Delta.from_yaml(cfg.robot_path)
    seed = cfg.base_seed()
    z_grid = np.arange(0.05, 0.50, 0.01)
    evals = [0]
    bar = progress_bar(maxiter, progress, "design optimization", "step", mininterval=0.5, leave=False)

    def make(x: np.ndarray) -> Delta:
        return with_links(base, x[0], x[1])

    def cost(x: np.ndarray) -> float:
        evals[0] += 1
        frac, _ = cube_infeasibility(make(x), side, z_grid)
        return float(x[0] + x[1] + (0.0 if frac == 0.0 else 1.0 + frac))

    def step(*_: Any, **__: Any) -> bool:
        bar.update(1)
        return False

    res = differential_evolution(cost, bounds=list(bounds), maxiter=maxiter, popsize=popsize, seed=seed, tol=1e-6,
                                 polish=False, callback=step)
    bar.close()
    x = np.asarray(res.x, dtype=float)
    fits, scale = _repair(make, x, side)
    paper = base.cube_centre_range(side, step=0.002, n=5)
    x_best = scale * x
    return {"side_m": side, "l_P_m": float(x_best[0]), "l_D_m": float(x_best[1]), "cost": float(res.fun),
            "coarse_optimum_m": x.tolist(), "repair_scale": scale,
            "evaluations": evals[0], "fits_fine_grid": fits is not None, "centre_range_m": fits,
            "published": {"l_P_m": base.l_P, "l_D_m": base.l_D, "centre_range_m": paper},
            "seed": seed, "maxiter": maxiter, "popsize": popsize, "bounds": [list(b) for b in bounds]}


def markdown_design(result: dict[str, Any]) -> str:
    """Our design beside the published one."""
    pub = result["published"]
    lines = ["# Delta design optimization (seed 001, Sec. IV-B.1)", "",
             (f"Shortest links (l_P + l_D) whose workspace holds a {result['side_m']:g} m cube; differential evolution, "
             f"{result['evaluations']} evaluations, seed {result['seed']}; coarse optimum {np.round(result['coarse_optimum_m'], 4).tolist()} m "
              f"scaled by {result['repair_scale']:.4f} to pass the fine 5x5x5 check."), "",
             "| design | l_P [m] | l_D [m] | l_P + l_D [m] | cube centre heights [m] |", "|---|---|---|---|---|",
             (f"| ours | {result['l_P_m']:.4f} | {result['l_D_m']:.4f} | {result['l_P_m'] + result['l_D_m']:.4f} | "
             f"{result['centre_range_m']} |"),
             (f"| published | {pub['l_P_m']:.4f} | {pub['l_D_m']:.4f} | {pub['l_P_m'] + pub['l_D_m']:.4f} | "
             f"{pub['centre_range_m']} |"), "",
             "The published design also reaches a landing retraction point (not modelled here)."]
    return "\n".join(lines) + "\n"


def plot_design(result: dict[str, Any], plt: Any) -> Any:
    """Workspace slices of our and the published design with the cube drawn in."""
    pub = result["published"]
    base = Delta.from_yaml()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
    rng = np.random.default_rng(result["seed"])
    for a, (name, lp, ld) in zip(ax, (("ours", result["l_P_m"], result["l_D_m"]),
                                       ("published", pub["l_P_m"], pub["l_D_m"]))):
        d = with_links(base, lp, ld)
        pts = d.sample_workspace(3000, rng)
        sel = np.abs(pts[:, 1]) < 0.02
        a.scatter(pts[sel, 0], pts[sel, 2], s=2, alpha=0.5)
        rng_z = result["centre_range_m"] if name == "ours" else pub["centre_range_m"]
        if rng_z:
            zc, h = 0.5 * (rng_z[0] + rng_z[1]), 0.5 * result["side_m"]
            a.plot([-h, h, h, -h, -h], [zc - h, zc - h, zc + h, zc + h, zc - h], "r-")
        a.set_title(f"{name}: l_P={lp:.3f} m, l_D={ld:.3f} m (slice |y| < 2 cm)", fontsize=9)
        a.set_xlabel("x [m]")
        a.set_ylabel("z [m] (F_D)")
        a.set_aspect("equal")
    return fig


def design_report(result: dict[str, Any]) -> Report:
    """design.json, design.md and design.png."""
    return Report(documents={"design.json": result}, markdown={"design.md": markdown_design(result)},
                  figures={"design.png": Plot(lambda plt: plot_design(result, plt), 110)})
