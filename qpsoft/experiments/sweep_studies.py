"""The sensitivity studies of :mod:`.sweep`, as data, and their designs (a grid or a Latin hypercube).

A study varies a few parameters (:class:`Axis`) of the plant (``plant.<name>``: an override of
:func:`qpsoft.sim.hpn_plant.make_plant`) or the controller (``control.<name>``: a field of
:class:`~qpsoft.control.params.ControlParams`) and compares one preset that leaves a mechanism out
with the full framework on one Table II metric. :data:`STUDIES` is the one table of the parameter
names, ranges and the paper's numbers the studies are read against.

Two studies are built in (seed 000, Table II):

* ``progress_mismatch`` — PBKS (Sec. IV-B) matches the PRA's progress to the arm's. How fast the
  PRA moves (its valves' flow) against how fast the arm reconfigures (the flow path into its
  airbags and its valves' slew) decides how much overshoot the controller without PBKS
  (``no_pbks``) has over ``full``; the paper: 211.51 mm against 8.06 mm.
* ``unmodelled_twist`` — the arm twists, which the torsion-free model cannot represent: the
  printed cells twist a segment as it extends and as it bends, scattered airbag azimuths turn
  its bending directions, and a payload loads it. The metric is the failure count of
  ``torsion_free`` against ``full``; the paper: 16 of 30 against 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..robots.hpn import BAR


@dataclass(frozen=True)
class Axis:
    """One varied parameter.

    Attributes:
        name: the study's name of the knob (a heat-map axis).
        key: ``plant.<override>`` or ``control.<field>`` (SI values).
        levels: the grid's values (SI); the Latin hypercube spans their min … max.
        log: levels spaced logarithmically (the hypercube samples log-uniformly).
        unit: display unit; ``scale`` converts SI to it (value_display = value · scale).
        nominal: the packaged model file's value (SI), marked on the heat maps.
    """

    name: str
    key: str
    levels: tuple[float, ...]
    log: bool
    unit: str
    scale: float
    nominal: float

    def __post_init__(self) -> None:
        section, _, field = self.key.partition(".")
        if section not in ("plant", "control") or not field:
            raise InputError(f"axis '{self.name}': key '{self.key}' must be plant.<name> or control.<name>")
        if len(self.levels) < 2 or not all(math.isfinite(v) for v in self.levels):
            raise InputError(f"axis '{self.name}' needs at least 2 finite levels, got {self.levels}")
        if self.log and min(self.levels) <= 0:
            raise InputError(f"axis '{self.name}' is logarithmic, so its levels must be > 0, got {self.levels}")

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Values (SI) at the fractions ``u`` ∈ [0, 1] of the range (log-uniform when ``log``)."""
        lo, hi = min(self.levels), max(self.levels)
        if self.log:
            return np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo)))
        return lo + u * (hi - lo)


@dataclass(frozen=True)
class Study:
    """A sensitivity study: axes, the ablated preset against ``full``, the metric and the paper.

    Attributes:
        metric: ``overshoot_mm`` (across-target mean) or ``failures`` (fraction failing 5 mm / 2°).
        effect: metric(ablated) − metric(full) is the mechanism's effect in a cell.
        paper_effect: the same difference in Table II of seed 000.
        negligible: below this effect the mechanism stops mattering (metric units).
    """

    name: str
    title: str
    axes: tuple[Axis, ...]
    ablated: str
    metric: str
    paper_effect: float
    negligible: float
    unit: str

    @property
    def presets(self) -> tuple[str, str]:
        return (self.ablated, "full")


def _paper_effect(ablated: str, metric: str) -> float:
    """Table II of seed 000: ``metric`` of the ablated preset minus that of ``full``."""
    from .table2 import PAPER_TABLE2

    return float(PAPER_TABLE2[ablated][metric] - PAPER_TABLE2["full"][metric])


DEG = math.pi / 180.0  # [rad] per degree
LPSB = 1e-8  # [m³/(s·Pa)] per l/(s·bar) (ISO 6358 sonic conductance)

#: The built-in studies; plant keys are ``make_plant`` overrides of the default plant. Each axis
#: spans what the part it stands for can physically be, up to where the protocol breaks (a cell
#: whose plant cannot settle at the initial pose in the protocol's 40 s is kept and reported as
#: unsettled: it marks the edge of the plant's range).
STUDIES: dict[str, Study] = {
    "progress_mismatch": Study(
        name="progress_mismatch", title="Progress mismatch: PRA speed against the arm's reconfiguration rate",
        axes=(
            # slew of the PRA's two proportional valves into their ~8 cm³ chambers: 2 bar/s is a slow
            # regulator (a 4.5 bar swing in > 2 s), 200 bar/s a high-flow servo valve filling them in
            # tens of ms (the plant's bound is 1000 bar/s); 20 bar/s is the packaged plant
            Axis("pra_valve_flow", "plant.pra_rate_limit", (2.0 * BAR, 20.0 * BAR, 200.0 * BAR), True, "bar/s",
                 1.0 / BAR, 20.0 * BAR),
            # ISO 6358 C of each arm chamber's flow path (valve outlet + hose), the air that sets how fast
            # the arm reconfigures: 1.6 is a large valve on a short 6 mm hose, 0.02 a ~0.35 mm orifice
            # (effective area ~5 C mm²) such as a micro valve or a throttled hose; at 0.01 the arm no
            # longer settles the initial pose in the protocol's 40 s (the plant's edge, kept as a level)
            Axis("arm_fill_conductance", "plant.sonic_conductance",
                 (0.01 * LPSB, 0.02 * LPSB, 0.05 * LPSB, 0.1 * LPSB, 0.4 * LPSB, 1.6 * LPSB), True, "l/(s·bar)",
                 1.0 / LPSB, 0.4 * LPSB),
            # slew of the arm's 16 proportional valves: 20 bar/s is the packaged plant, 1 bar/s a slow
            # regulator that needs 3 s for the full 0-3 bar range
            Axis("arm_valve_slew", "plant.arm_rate_limit", (1.0 * BAR, 20.0 * BAR), True, "bar/s",
                 1.0 / BAR, 20.0 * BAR),
        ),
        # negligible: below the full framework's own Table II overshoot (8.06 mm)
        ablated="no_pbks", metric="overshoot_mm", paper_effect=_paper_effect("no_pbks", "overshoot_mm"),
        negligible=8.0, unit="mm"),
    "unmodelled_twist": Study(
        name="unmodelled_twist",
        title="Unmodelled twist: extension and bending twist of the cells, fabrication scatter and payload",
        axes=(
            # lean β of the printed cells, which twists a segment as it extends (θz = tan β ΔL / r): 0.5° is
            # the packaged plant (~2° at full extension of segment 4), 8° a print whose cells visibly lean
            # (~37° there); a deliberately helical honeycomb would lean further, which is a design, not a
            # fabrication error (the plant's bound is 11°)
            Axis("extension_twist", "plant.helix_angle", (0.5 * DEG, 2.5 * DEG, 5.0 * DEG, 8.0 * DEG), False, "deg",
                 1.0 / DEG, 0.5 * DEG),
            # twist under bending χ θ²: 0.05 rad/rad² is the packaged plant (1.8° at segment 1's 45° Table I
            # bend), 0.3 gives 11° there, a cell geometry as strongly coupled as its lean allows
            Axis("bend_twist", "plant.bend_twist_coupling", (0.05, 0.3), False, "rad/rad²", 1.0, 0.05),
            # σ of each airbag array's azimuth about 0/90/180/270°: 2° is the packaged plant (hand-inserted
            # airbags in a printed frame), 6° a sloppy assembly; it turns the bending directions like a twist
            Axis("fabrication_scatter", "plant.azimuth_scatter", (2.0 * DEG, 6.0 * DEG), False, "deg", 1.0 / DEG,
                 2.0 * DEG),
            # point mass at the flange: 0 and Fig. 8's 0.5 kg; its weight on the bent arm loads the twist
            Axis("payload", "plant.payload_kg", (0.0, 0.5), False, "kg", 1.0, 0.0),
        ),
        # negligible: no target of the cell fails more (one of 5 targets is 0.2); with 30 targets, 3 of
        # 30 is a failure count Table II cannot tell from none
        ablated="torsion_free", metric="failures", paper_effect=_paper_effect("torsion_free", "failures") / 30.0,
        negligible=0.1, unit="of targets"),
}


def get_study(name: str) -> Study:
    """The built-in study ``name``.

    Raises:
        InputError: no study has that name.
    """
    if name not in STUDIES:
        raise InputError(f"unknown study '{name}'; choose one of {', '.join(STUDIES)}")
    return STUDIES[name]


def grid_design(axes: tuple[Axis, ...]) -> np.ndarray:
    """Every combination of the axes' levels, (n_cells, n_axes) SI, the last axis fastest."""
    mesh = np.meshgrid(*(np.asarray(a.levels, float) for a in axes), indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def latin_hypercube(axes: tuple[Axis, ...], samples: int, seed: int) -> np.ndarray:
    """``samples`` cells of a seeded Latin hypercube over the axes' ranges, (samples, n_axes) SI."""
    from scipy.stats import qmc

    if samples < 2:
        raise InputError(f"a Latin hypercube needs at least 2 samples, got {samples}")
    u = qmc.LatinHypercube(d=len(axes), seed=np.random.default_rng(seed)).random(samples)
    return np.stack([a.from_unit(u[:, j]) for j, a in enumerate(axes)], axis=1)


def bin_index(axis: Axis, values: np.ndarray, grid: bool, bins: int) -> np.ndarray:
    """Heat-map row/column of each value: its level's index on a grid, else its bin of ``bins``
    equal (log-equal when ``log``) bins of the range."""
    if grid:
        return np.array([int(np.argmin(np.abs(np.asarray(axis.levels) - v))) for v in values])
    lo, hi = min(axis.levels), max(axis.levels)
    u = (np.log(values / lo) / np.log(hi / lo)) if axis.log else (values - lo) / (hi - lo)
    return np.clip((u * bins).astype(int), 0, bins - 1)
