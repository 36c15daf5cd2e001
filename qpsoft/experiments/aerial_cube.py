"""Cube trajectory of seed 001 (Sec. V-B.2, Fig. 6–7) on the simulated aerial manipulator.

The EE traces the edges of a 0.1 m cube at 1 s and 0.5 s per edge (stopping at each vertex, smooth to
acceleration), δ = 0; fixed vs active arm, norm RMSE beside the paper's. Protocol constants come from
the ``experiments`` section of ``models/delta_omav_control.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..control.aerial import AerialController, AerialReference, base_reference_for_ee
from ..errors import InputError
from ..sim.aerial_plant import AerialPlant
from .aerial_sim import SimResult, add_scheme_argument, gate_note, run_counts, simulate
from .cli_args import ExperimentCommand, build_config, float_list, given, run_options
from .common import P_B0, AerialProtocol, aerial_controller, ee_start_point, rms
from .output import Plot, Report, Table, markdown_table
from .trajectories import CUBE_ROUTE, CubeTrajectory

#: Published norm RMSE [mm] of seed 001 (Sec. V-B.2) per (arm, s/edge).
PAPER_CUBE_RMSE_MM = {("fixed", 1.0): 33.2, ("active", 1.0): 9.4, ("fixed", 0.5): None, ("active", 0.5): 17.8}
PAPER_CUBE_NOTE = {("fixed", 0.5): "unstable (not achievable)"}
#: (arm mode, δ mode) of the cube runs: the paper's pair (δ = 0), the velocity-mode servo law, and
#: the active arm with compensation (Fig. 10's comparison; in simulation here).
CUBE_VARIANTS = (("fixed", "none"), ("position", "none"), ("velocity", "none"), ("position", "measured"),
                 ("position", "reference"))


@dataclass(frozen=True)
class CubeConfig(AerialProtocol):
    """Settings of the cube runs; None takes the control file's value.

    Attributes:
        edge_times_s: seconds per edge, one run set each; edge_m: cube edge [m];
        n_edges: edges of :data:`CUBE_ROUTE` traced; variants: (arm mode, δ mode) pairs;
        scheme: the control scheme (None: the control file's).
    """

    edge_times_s: tuple[float, ...] | None = None
    edge_m: float | None = None
    n_edges: int = len(CUBE_ROUTE) - 1
    variants: tuple[tuple[str, str], ...] = CUBE_VARIANTS
    scheme: str | None = None

    QUICK: ClassVar[dict[str, Any]] = {"edge_times_s": (0.5,), "n_edges": 2, "variants": (("fixed", "none"), ("position", "none"))}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.edge_times_s is not None and (not self.edge_times_s or min(self.edge_times_s) <= 0):
            raise InputError("edge_times_s must be one or more times > 0 s")


def variant_list(text: str) -> tuple[tuple[str, str], ...]:
    """``fixed:none,position:measured`` as (arm mode, δ mode) pairs."""
    pairs = tuple(tuple(item.split(":")) for item in text.split(",") if item)
    if not pairs or any(len(p) != 2 for p in pairs):
        raise InputError(f"variants must be arm:delta pairs separated by commas, got '{text}'")
    return pairs  # type: ignore[return-value]


COMMAND = ExperimentCommand(
    "aerial_cube", __doc__, lambda a: build_config(CubeConfig, a, **given(a, edge_times_s="edge_times", scheme="scheme", variants="variants")),
    lambda cfg, a: run_cube(cfg, **run_options(a)), lambda r: cube_report(r), "cube.md",
    lambda p: (p.add_argument("--edge-times", type=float_list, default=None, help="seconds per edge, comma-separated (default 1,0.5)"),
               p.add_argument("--variants", type=variant_list, default=None,
                              help="arm:delta pairs, comma-separated (default all of CUBE_VARIANTS)"),
               add_scheme_argument(p)), parallel=False)


def run_cube(cfg: CubeConfig, plant: AerialPlant | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. V-B.2: the EE traces the cube edges; the base reference follows so the EE reference stays
    at the arm's nominal point (footnote 6). The paper's runs have δ = 0; each variant is an
    (arm mode, compensation) pair, labelled by the arm mode alone when δ = 0. Every variant of one
    edge time shares its noise seed (a paired comparison)."""
    m = cfg.reader()
    times = list(cfg.edge_times_s if cfg.edge_times_s is not None else m.array("experiments.cube.edge_times_s"))
    edge = float(cfg.edge_m if cfg.edge_m is not None else m.scalar("experiments.cube.edge_m", positive=True))
    settle = m.scalar("experiments.cube.settle_s", lo=0.0)
    seed, n_edges = cfg.base_seed(), cfg.n_edges
    plant = plant or AerialPlant.from_yaml()
    runs: dict[tuple[str, float], SimResult] = {}
    rows = []
    for j, T in enumerate(times):
        for mode, comp in cfg.variants:
            label = mode if comp == "none" else f"{mode}+{comp}"
            ctl = aerial_controller(cfg, mode, compensation=comp, **({"scheme": cfg.scheme} if cfg.scheme else {}))
            cube = CubeTrajectory(ee_start_point(ctl, P_B0, np.eye(3)), edge, float(T), settle, n_edges)

            def reference(t: float, ctl: AerialController = ctl, cube: CubeTrajectory = cube) -> AerialReference:
                p, v, a = cube(t)
                z = np.zeros(3)
                return base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p, v, a, np.eye(3), z, z)

            r = simulate(plant, ctl, reference, cube.end + 1.0, np.random.default_rng(seed + 10 * j),
                         progress=progress, desc=f"cube {T:g} s {label}")
            runs[(label, float(T))] = r
            w = r.window(*cube.route_window)
            e = r.ee_error[w] * 1e3
            key = ({"fixed": "fixed", "position": "active"}.get(mode, ""), float(T)) if comp == "none" else ("", 0.0)
            rows.append({"arm": label, "arm_mode": mode, "compensation": comp, "edge_time_s": float(T),
                         "rmse_mm": rms(e) if not r.unstable else float("nan"),
                         "median_mm": float(np.median(e)) if len(e) else float("nan"),
                         "max_mm": float(e.max()) if len(e) else float("nan"),
                         "base_rmse_mm": rms(r.base_error[w] * 1e3), "unstable": r.unstable,
                         "unstable_at_s": r.unstable_at, "saturated_fraction": float(r.saturated[w].mean()) if w.any() else 0.0,
                         "unreachable_fraction": float(1.0 - r.reachable[w].mean()) if w.any() else 0.0,
                         "paper_rmse_mm": PAPER_CUBE_RMSE_MM.get(key), "paper_note": PAPER_CUBE_NOTE.get(key, ""),
                         **run_counts(r)})
    return {"runs": runs, "rows": rows, "edge_m": edge, "seed": seed, "n_edges": n_edges, "scheme": ctl.params.scheme,
            "imperfections": list(plant.imperfections.active())}


def markdown_cube(result: dict[str, Any]) -> str:
    """Our RMSE per run beside the paper's."""
    rows = []
    for r in result["rows"]:
        paper = r["paper_note"] or (f"{r['paper_rmse_mm']:.1f}" if r["paper_rmse_mm"] is not None else "-")
        ours = "unstable" if r["unstable"] else f"{r['rmse_mm']:.2f}"
        rows.append([r["arm"], f"{r['edge_time_s']:g}", ours, paper, f"{r['max_mm']:.2f}", f"{r['base_rmse_mm']:.2f}",
                     f"{100 * r['unreachable_fraction']:.1f} %", r["unstable"]])
    header = ["arm", "s/edge", "ours RMSE [mm]", "paper RMSE [mm]", "ours max [mm]", "base RMSE [mm]", "unreachable",
              "unstable"]
    return "\n".join(["# Cube trajectory (seed 001, Sec. V-B.2, Fig. 6-7)", "",
                      f"Scheme: {result['scheme']}; vehicle imperfections on: {', '.join(result['imperfections']) or 'none'}.", "",
                      ("0.1 m cube edges; norm RMSE over the edge traversals. Labels: arm mode (delta = 0, the paper's "
                       "runs) or arm mode + delta mode."), "", *markdown_table(header, rows), "",
                      gate_note(result["rows"])]) + "\n"


def plot_cube(result: dict[str, Any], plt: Any) -> Any:
    """EE paths coloured by error, one panel per run, and the error distributions."""
    runs = result["runs"]
    keys = list(runs)
    labels = list(dict.fromkeys(k[0] for k in keys))
    times = list(dict.fromkeys(k[1] for k in keys))
    nc, nr = len(labels), len(times)
    fig = plt.figure(figsize=(3.3 * nc, 3.3 * nr + 3.0))
    for key in keys:
        r = runs[key]
        ax = fig.add_subplot(nr + 1, nc, times.index(key[1]) * nc + labels.index(key[0]) + 1, projection="3d")
        sc = ax.scatter(*(r.p_E * 1e3).T, c=r.ee_error * 1e3, s=1, cmap="viridis")
        ax.plot(*(r.p_E_ref * 1e3).T, "k-", lw=0.4)
        row = next(x for x in result["rows"] if x["arm"] == key[0] and x["edge_time_s"] == key[1])
        ours = "unstable" if row["unstable"] else f"{row['rmse_mm']:.1f} mm"
        paper = row["paper_note"] or (f"{row['paper_rmse_mm']} mm" if row["paper_rmse_mm"] is not None else "-")
        ax.set_title(f"{key[0]}, {key[1]:g} s/edge\nRMSE ours {ours}, paper {paper}", fontsize=8)
        ax.tick_params(labelsize=6)
        fig.colorbar(sc, ax=ax, shrink=0.5, pad=0.12).ax.tick_params(labelsize=6)
    ax2 = fig.add_subplot(nr + 1, 1, nr + 1)
    ax2.violinplot([runs[k].ee_error * 1e3 for k in keys], showmedians=True)
    ax2.set_xticks(range(1, len(keys) + 1), [f"{k[0]}\n{k[1]:g} s" for k in keys], fontsize=7)
    ax2.set_ylabel("EE error [mm]")
    fig.suptitle("Cube trajectory: EE path colored by error [mm]; reference in black")
    return fig


def cube_report(result: dict[str, Any]) -> Report:
    """cube.csv (one row per run), timeseries.csv, cube.json, cube.md and cube.png."""
    rows = result["rows"]
    series = [[mode, T, f"{r.t[k]:.3f}", *(f"{v * 1e3:.3f}" for v in r.p_E[k]), *(f"{v * 1e3:.3f}" for v in r.p_E_ref[k]),
               f"{r.ee_error[k] * 1e3:.3f}"] for (mode, T), r in result["runs"].items() for k in range(len(r.t))]
    header = ["arm", "edge_time_s", "t_s", "x_mm", "y_mm", "z_mm", "x_ref_mm", "y_ref_mm", "z_ref_mm", "err_mm"]
    return Report(tables={"cube.csv": Table(list(rows[0]), [list(r.values()) for r in rows]),
                          "timeseries.csv": Table(header, series)},
                  documents={"cube.json": {k: v for k, v in result.items() if k != "runs"}},
                  markdown={"cube.md": markdown_cube(result)},
                  figures={"cube.png": Plot(lambda plt: plot_cube(result, plt), 100)})
