"""Fig. 5: identification of the sparse actuation Jacobian J_a (Eq. 8) on the simulated plant.

Protocol (seed 000 Sec. III-C, Fig. 5): from the vertical, unpressurised arm, one equivalent input of
one segment is raised over the calibrated 0–3 bar range (0–100 %) while the others stay at zero:

* ``Px``: the 90° chamber at ``level × 3 bar`` (its 270° antagonist vented), so Px = level × 3 bar;
* ``Py``: the 180° chamber likewise (Py = level × 3 bar);
* ``Pz``: all four chambers at ``level × 3 bar`` (Pz = level × 3 bar).

At each level the plant settles, then the segment's base and end frames are read by motion capture
(markers on the segment, ``frames`` noisy frames averaged) and reduced to the prismatic–spherical–
prismatic coordinates of Eq. (2): θx, θy from the relative rotation R = R_y(θy) R_x(θx) R_z(θz), and
d = d1 = d2 from the relative position p = d (e_z + R e_z). The least-squares slopes are the
nonzero entries of J_a; each fit reports its intercept and R².
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import InputError
from ..params import model_path, tag
from ..robots.hpn import BAR
from ..sim.hpn_plant import HPNPlant, make_plant
from ..sim.mocap import noisy_pose
from .cli_args import ExperimentCommand, build_config, given, positive_int
from .common import ProtocolConfig
from .output import Plot, Report, Table, markdown_table

INPUTS = ("Px", "Py", "Pz")
_CHAMBER = {"Px": [1], "Py": [2], "Pz": [0, 1, 2, 3]}  # chambers raised, azimuth order [0, 90, 180, 270]°
_QUANTITY = {"Px": "theta_x_deg", "Py": "theta_y_deg", "Pz": "d_mm"}


@dataclass(frozen=True)
class LineFit:
    """y = slope · x + intercept with its coefficient of determination."""

    slope: float
    intercept: float
    r2: float


def fit_line(x: np.ndarray, y: np.ndarray) -> LineFit:
    """Ordinary least-squares line and R² = 1 − SS_res/SS_tot."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.size < 2:
        raise InputError("fit_line needs two equal-length arrays of at least 2 points")
    A = np.stack([x, np.ones_like(x)], axis=1)
    (slope, intercept), *_ = np.linalg.lstsq(A, y, rcond=None)
    ss_res = float(np.sum((y - A @ [slope, intercept]) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return LineFit(float(slope), float(intercept), 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0)


def segment_coordinates(T_rel: np.ndarray) -> tuple[float, float, float, float]:
    """(θx, θy, θz [rad], d [m]) of a segment frame T_rel = T_base⁻¹ T_end under Eq. (2) with d1 = d2.

    R = R_y(θy) R_x(θx) R_z(θz) gives R e_z = (cθx sθy, −sθx, cθx cθy) and R row 1 = (cθx sθz, cθx cθz, −sθx).
    """
    R, p = T_rel[:3, :3], T_rel[:3, 3]
    theta_x = -math.asin(max(-1.0, min(1.0, R[1, 2])))
    theta_y = math.atan2(R[0, 2], R[2, 2])
    theta_z = math.atan2(R[1, 0], R[1, 1])
    a = np.array([0.0, 0.0, 1.0]) + R[:, 2]
    return theta_x, theta_y, theta_z, float(a @ p / (a @ a))


def _measured_segment(plant: HPNPlant, seg: int, rng: np.random.Generator, frames: int) -> np.ndarray:
    """Average of ``frames`` noisy motion-capture reads of segment ``seg``'s coordinates."""
    tr = plant.truth()
    mp = plant.params.mocap
    base, end = tr.T_world_segments[seg], tr.T_world_segments[seg + 1]
    reads = []
    for _ in range(frames):
        Tb = noisy_pose(base, rng, mp.position_noise_rms, mp.orientation_noise_rms)
        Te = noisy_pose(end, rng, mp.position_noise_rms, mp.orientation_noise_rms)
        reads.append(segment_coordinates(np.linalg.solve(Tb, Te)))
    return np.mean(reads, axis=0)


@dataclass(frozen=True)
class IdentificationResult:
    """Fig. 5 data and fits.

    Attributes:
        levels: (k,) input levels [0–1] of the 0–3 bar range.
        inputs_bar: (k,) equivalent input at each level [bar].
        data: {input: (n_seg, k) measured θx/θy [deg] or d = d1 = d2 [mm]}.
        fits: {input: [LineFit per segment]} in deg/bar or mm/bar.
        seed: generator seed; settle_s: settling time per level [s]; frames: mocap frames averaged.
    """

    levels: np.ndarray
    inputs_bar: np.ndarray
    data: dict[str, np.ndarray]
    fits: dict[str, list[LineFit]]
    seed: int
    settle_s: float
    frames: int

    def slopes(self) -> dict[str, list[float]]:
        """The J_a entries in the model file's units (deg/bar, mm/bar)."""
        return {name: [f.slope for f in fits] for name, fits in self.fits.items()}

    def to_json(self) -> dict[str, Any]:
        return {
            "seed": self.seed, "settle_s": self.settle_s, "frames": self.frames,
            "levels": self.levels.tolist(), "inputs_bar": self.inputs_bar.tolist(),
            "quantities": {k: _QUANTITY[k] for k in INPUTS},
            "data": {k: v.tolist() for k, v in self.data.items()},
            "fits": {k: [asdict(f) for f in v] for k, v in self.fits.items()},
        }


def identify_actuation_jacobian(seed: int = 0, levels: np.ndarray | None = None, settle_s: float = 2.0,
                                frames: int = 30, **plant_overrides: Any) -> IdentificationResult:
    """Run the Fig. 5 protocol on the default plant (gravity, valves, noise) for every segment.

    Args:
        seed: seeds the plant and the segment-marker noise; levels: input levels in [0, 1]
        (default 0, 10, …, 100 %); settle_s: [s] per level; frames: noisy frames averaged per read;
        **plant_overrides: passed to :func:`~qpsoft.sim.hpn_plant.make_plant`.
    """
    levels = np.linspace(0.0, 1.0, 11) if levels is None else np.asarray(levels, dtype=float)
    if levels.ndim != 1 or levels.size < 2 or np.any((levels < 0) | (levels > 1)):
        raise InputError("levels must be a 1-D array of at least 2 values in [0, 1]")
    if settle_s <= 0 or frames < 1:
        raise InputError("settle_s must be > 0 and frames >= 1")
    plant = make_plant("default", seed=seed, **plant_overrides)
    rng = np.random.default_rng([seed, 5])
    hpn = plant.params.hpn
    n_seg = len(hpn.length)
    span = hpn.p_max - hpn.p_min
    pra = np.full(2, hpn.pra.bias)
    data = {name: np.zeros((n_seg, levels.size)) for name in INPUTS}
    for name in INPUTS:
        for seg in range(n_seg):
            plant.reset()
            for j, level in enumerate(levels):
                p = np.full(16, hpn.p_min)
                p[[4 * seg + c for c in _CHAMBER[name]]] = hpn.p_min + level * span
                plant.command(p, pra)
                plant.advance(settle_s)
                tx, ty, _, d = _measured_segment(plant, seg, rng, frames)
                data[name][seg, j] = {"Px": math.degrees(tx), "Py": math.degrees(ty), "Pz": d * 1e3}[name]
    inputs_bar = levels * span / BAR
    fits = {name: [fit_line(inputs_bar, data[name][s]) for s in range(n_seg)] for name in INPUTS}
    return IdentificationResult(levels, inputs_bar, data, fits, seed, float(settle_s), int(frames))


def actuation_jacobian_document(result: IdentificationResult, command: str) -> str:
    """The text of ``models/hpn_actuation_jacobian.yaml`` holding the identified slopes (same keys)."""
    sl = result.slopes()
    r2 = {k: [round(f.r2, 5) for f in v] for k, v in result.fits.items()}
    why = (f"Fig. 5 protocol regressed on the simulated default plant (gravity, valves, mocap noise), "
           f"seed {result.seed}: {command}")
    entries = {
        "dtheta_x_dPx_deg_per_bar": (sl["Px"], f"{why}; slope of theta_x on Px; R2 {r2['Px']}"),
        "dtheta_y_dPy_deg_per_bar": (sl["Py"], f"{why}; slope of theta_y on Py; R2 {r2['Py']}"),
        "dd1_dPz_mm_per_bar": (sl["Pz"], f"{why}; slope of d1 = d2 on Pz (symmetric PSP split); R2 {r2['Pz']}"),
        "dd2_dPz_mm_per_bar": (sl["Pz"], f"{why}; slope of d2 = d1 on Pz (symmetric PSP split); R2 {r2['Pz']}"),
    }
    lines = [
        "# Sparse actuation Jacobian J_a (Eq. 8) slopes per segment, for the equivalent inputs P = [Px, Py, Pz].",
        "# Identified by experiments/fig5_identification.py (qpsoft.experiments.fig5_identification) on the",
        "# simulated plant: independent inputs 0-100 % of 0-3 bar from the vertical configuration.",
    ]
    for key, (values, reason) in entries.items():
        leaf = tag([round(v, 4) for v in values], "assumed", reason)
        lines.append(f"{key}: {{value: {json.dumps(leaf['value'])}, source: {leaf['source']},")
        lines.append(f"  reason: {json.dumps(leaf['reason'])}}}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class IdentificationConfig(ProtocolConfig):
    """Settings of the Fig. 5 run: input ``levels`` in [0, 1] of the 0–3 bar range, ``settle_s`` [s]
    per level, ``frames`` noisy motion-capture frames averaged per read."""

    levels: tuple[float, ...] = tuple(np.linspace(0.0, 1.0, 11).tolist())
    settle_s: float = 2.0
    frames: int = 30

    QUICK: ClassVar[dict[str, Any]] = {"levels": (0.0, 0.5, 1.0), "settle_s": 1.0, "frames": 5}

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.levels) < 2 or any(not 0.0 <= lv <= 1.0 for lv in self.levels):
            raise InputError("levels must be at least 2 values in [0, 1]")
        if self.settle_s <= 0 or self.frames < 1:
            raise InputError("settle_s must be > 0 and frames >= 1")


def run_fig5(cfg: IdentificationConfig) -> IdentificationResult:
    """:func:`identify_actuation_jacobian` with ``cfg``'s settings."""
    return identify_actuation_jacobian(cfg.seed, np.array(cfg.levels), cfg.settle_s, cfg.frames)


def plot_fig5(result: IdentificationResult, plt: Any) -> Any:
    """Measured coordinates and fitted lines, one panel per input and segment."""
    n_seg = result.data["Px"].shape[0]
    fig, axes = plt.subplots(3, n_seg, figsize=(3.2 * n_seg, 8.5), sharex=True, squeeze=False)
    ylabels = {"Px": r"$\theta_x$ under $P_x$ [deg]", "Py": r"$\theta_y$ under $P_y$ [deg]",
               "Pz": r"$d_1 = d_2$ under $P_z$ [mm]"}
    pct = 100 * result.levels
    for r, name in enumerate(INPUTS):
        for s in range(n_seg):
            ax = axes[r, s]
            f = result.fits[name][s]
            ax.plot(pct, result.data[name][s], "o", ms=4, label="plant")
            ax.plot(pct, f.slope * result.inputs_bar + f.intercept, "-", lw=1.2,
                    label=f"{f.slope:.3g}/bar, R²={f.r2:.4f}")
            ax.legend(fontsize=7, loc="upper left")
            ax.grid(alpha=0.3)
            if s == 0:
                ax.set_ylabel(ylabels[name])
            if r == 0:
                ax.set_title(f"segment {s + 1}")
            if r == 2:
                ax.set_xlabel("input [% of 0-3 bar]")
    fig.suptitle(f"Actuation-Jacobian identification on the simulated plant (Fig. 5 protocol, seed {result.seed})")
    return fig


def fig5_report(result: IdentificationResult) -> Report:
    """fig5_identification.csv (every read), .json (data and fits), .md (the fits) and .png."""
    n_seg = result.data["Px"].shape[0]
    rows = [[s + 1, name, f"{100 * lv:.1f}", f"{xb:.4f}", _QUANTITY[name], f"{v:.6f}"]
            for name in INPUTS for s in range(n_seg)
            for lv, xb, v in zip(result.levels, result.inputs_bar, result.data[name][s])]
    return Report(tables={"fig5_identification.csv": Table(["segment", "input", "level_pct", "input_bar", "quantity",
                                                            "value"], rows)},
                  documents={"fig5_identification.json": result.to_json()},
                  markdown={"fig5_identification.md": markdown_fig5(result)},
                  figures={"fig5_identification.png": Plot(lambda plt: plot_fig5(result, plt))})


def rewrite_model_file(result: IdentificationResult, command: str, path: Path | None = None) -> Path:
    """Write the identified slopes into ``path`` (default: the packaged
    ``models/hpn_actuation_jacobian.yaml``), naming ``command`` as their origin."""
    path = default_model_file() if path is None else path
    path.write_text(actuation_jacobian_document(result, command), encoding="utf-8")
    return path


def default_model_file() -> Path:
    """``models/hpn_actuation_jacobian.yaml``."""
    return model_path("hpn_actuation_jacobian.yaml")


# ----------------------------------------------------------------------------- command line
def _arguments(p: Any) -> None:
    p.add_argument("--settle", type=float, default=None, help="settling time per level [s] (default 2)")
    p.add_argument("--frames", type=positive_int, default=None, help="mocap frames averaged per read (default 30)")
    p.add_argument("--dry-run", action="store_true", help="do not rewrite the model file (implied by --quick)")


def _run(cfg: IdentificationConfig, args: Any) -> IdentificationResult:
    result = run_fig5(cfg)
    if not (args.dry_run or args.quick):
        command = f"python experiments/fig5_identification.py --seed {cfg.seed} --settle {cfg.settle_s:g}"
        print(f"rewrote {rewrite_model_file(result, command)}")
    return result


def markdown_fig5(result: IdentificationResult) -> str:
    """The identified J_a entries (slopes), intercepts and R² per input and segment."""
    units = {"Px": "deg/bar", "Py": "deg/bar", "Pz": "mm/bar"}
    rows = [[name, s + 1, f"{f.slope:.4f}", units[name], f"{f.intercept:.4f}", f"{f.r2:.5f}"]
            for name in INPUTS for s, f in enumerate(result.fits[name])]
    return "\n".join([f"# Fig. 5: actuation-Jacobian identification on the simulated plant (seed {result.seed})", "",
                      *markdown_table(["input", "segment", "slope", "unit", "intercept", "R²"], rows)]) + "\n"


COMMAND = ExperimentCommand(
    "fig5_identification", __doc__,
    lambda a: build_config(IdentificationConfig, a, **given(a, settle_s="settle", frames="frames")), _run, fig5_report, "fig5_identification.md", _arguments, parallel=False)
