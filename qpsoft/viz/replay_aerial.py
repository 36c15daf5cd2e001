"""Record one System A cube run (:func:`~qpsoft.experiments.aerial_cube.run_cube`, one variant) with
the vehicle pose and the delta's joint points per control cycle.

The run itself is the experiment's: :func:`record_cube_run` hands ``run_cube`` a plant that, on every
command it receives (once per control cycle, where the run logs its own row), also keeps its truth.
The delta's points follow from the true servo angles: shoulder ``r_B u_i``, elbow
``(r_B + l_P cos q_i) u_i + l_P sin q_i z`` and wrist ``p + r_T u_i`` in F_D (u_i the chain's
radial direction; Eq. 1's loop closes as ‖wrist − elbow‖ = l_D), then mapped to F_W by Eq. 3.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..interface import AerialCommand
from ..robots.delta_geometry import COS_GAMMA, SIN_GAMMA
from ..sim.aerial_plant import AerialPlant
from .replay import Curve
from .scene import frame_pose

#: Frames per second kept of the 200 Hz control log (the page animates smoothly at this rate).
AERIAL_FPS = 25.0


@dataclass
class AerialReplay:
    """A recorded System A run, one row per frame.

    Attributes:
        title: what was run. t: (N,) [s]. T_world_base: (N, 4, 4) base pose F_B in F_W [m].
        rotor_positions: (6, 3) tilt-unit positions in F_B [m].
        shoulders, elbows, wrists: (N, 3, 3) the delta's chain points in F_W [m].
        p_E, p_E_ref: (N, 3) end-effector point and its reference [m]. q: (N, 3) servo angles [rad].
        base_error_mm: (N,) ‖p_B − p_B^d‖. ee_error_full_mm: ‖p_E − p_E^d‖ at every control cycle.
        reproduction_mm: largest |EE error − the folder's timeseries.csv| (None: not compared).
    """

    title: str
    t: np.ndarray
    T_world_base: np.ndarray
    rotor_positions: np.ndarray
    shoulders: np.ndarray
    elbows: np.ndarray
    wrists: np.ndarray
    p_E: np.ndarray
    p_E_ref: np.ndarray
    q: np.ndarray
    base_error_mm: np.ndarray
    ee_error_full_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reproduction_mm: float | None = None

    def curves(self) -> list[Curve]:
        """EE and base errors and the servo angles."""
        out = [Curve("EE error", "mm", 1e3 * np.linalg.norm(self.p_E - self.p_E_ref, axis=1)),
               Curve("base error", "mm", self.base_error_mm)]
        return out + [Curve(f"servo angle q{i + 1}", "deg", np.degrees(self.q[:, i])) for i in range(3)]


class RecordingAerialPlant(AerialPlant):
    """The aerial plant, keeping its truth each time it takes a command (once per control cycle)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.truth_log: list[Any] = []

    def reset(self, *args: Any, **kwargs: Any) -> AerialCommand:
        """As :meth:`AerialPlant.reset`; starts a new log (after the hover command reset applies)."""
        hover = super().reset(*args, **kwargs)
        self.truth_log = []
        return hover

    def command(self, cmd: AerialCommand) -> None:
        """As :meth:`AerialPlant.command`, then log the truth."""
        super().command(cmd)
        self.truth_log.append(self.truth())


def delta_points(delta: Any, q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shoulders, elbows and wrists (3, 3 each) in F_D [m] for servo angles ``q`` [rad] and the
    end-effector point ``p`` (F_D) of the delta ``delta``."""
    u = np.column_stack([COS_GAMMA, SIN_GAMMA, np.zeros(3)])
    z = np.array([0.0, 0.0, 1.0])
    shoulders = delta.r_B * u
    elbows = (delta.r_B + delta.l_P * np.cos(q))[:, None] * u + (delta.l_P * np.sin(q))[:, None] * z
    return shoulders, elbows, p + delta.r_T * u


def _in_world(mount: Any, T_B: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Points of F_D in F_W: p_B + R_B (p_D + R_D x) (Eq. 3)."""
    return T_B[:3, 3] + (mount.p_D + pts @ mount.R_D.T) @ T_B[:3, :3].T


def record_cube_run(arm_mode: str = "position", compensation: str = "none", edge_time_s: float = 1.0,
                    n_edges: int = 2, seed: int | None = None, edge_m: float | None = None) -> AerialReplay:
    """Run the cube experiment for one (arm mode, δ mode) variant and record it; ``None`` settings
    take the control file's.

    Raises:
        InputError: bad settings (from the experiment), or the run and the plant disagree on the cycles.
    """
    from ..experiments.aerial_cube import CubeConfig, run_cube

    cfg = CubeConfig(seed=seed, edge_times_s=(edge_time_s,), edge_m=edge_m, n_edges=n_edges,
                     variants=((arm_mode, compensation),))
    plant = RecordingAerialPlant.from_yaml()
    label = cube_label(arm_mode, compensation)
    run = run_cube(cfg, plant=plant, progress=False)["runs"][(label, float(edge_time_s))]
    truths = plant.truth_log
    if not truths or len(truths) != len(run.t):
        raise InputError(f"the cube run logged {len(run.t)} cycles but the plant {len(truths)} commands")
    keep = np.arange(0, len(truths), max(1, round(1.0 / (AERIAL_FPS * float(np.median(np.diff(run.t)))))))
    T_B = np.array([frame_pose(truths[k].R, truths[k].p) for k in keep])
    delta, mount = plant.arm.delta, plant.arm.mount
    pts = [delta_points(delta, truths[k].q, delta.fk(truths[k].q)) for k in keep]
    world = np.array([[_in_world(mount, T, P) for P in chain] for T, chain in zip(T_B, pts)])
    title = (f"System A cube run: arm '{label}', {edge_time_s:g} s per edge, {n_edges} edges, seed {cfg.base_seed()}"
             f"{', unstable' if run.unstable else ''}")
    out = AerialReplay(title, run.t[keep] - run.t[0], T_B, plant.omav.positions.copy(), world[:, 0], world[:, 1],
                       world[:, 2], run.p_E[keep], run.p_E_ref[keep], run.q[keep], 1e3 * run.base_error[keep])
    out.ee_error_full_mm = 1e3 * run.ee_error
    return out


def cube_label(arm_mode: str, compensation: str) -> str:
    """The run's label in the cube experiment's outputs (the arm mode alone when δ = 0)."""
    return arm_mode if compensation == "none" else f"{arm_mode}+{compensation}"


def record_cube_result(result_dir: str | Path, arm: str | None = None,
                       edge_time_s: float | None = None) -> AerialReplay:
    """Re-run one run of a cube result folder (``cube.json``): the first whose label is ``arm`` and
    whose edge time is ``edge_time_s`` (None: any); its EE error is checked against ``timeseries.csv``.

    Raises:
        InputError: not a cube result folder, or no run matches.
    """
    path = Path(result_dir) / "cube.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        rows, seed, n_edges, edge_m = doc["rows"], int(doc["seed"]), int(doc["n_edges"]), float(doc["edge_m"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path} is not a cube result (cube.json with rows, seed, n_edges, edge_m): {exc}") from None
    match = [r for r in rows if (arm is None or r["arm"] == arm)
             and (edge_time_s is None or abs(r["edge_time_s"] - edge_time_s) < 1e-9)]
    if not match:
        raise InputError(f"no run of {path} has arm {arm!r} and edge time {edge_time_s!r}; runs: "
                         f"{[(r['arm'], r['edge_time_s']) for r in rows]}")
    row = match[0]
    out = record_cube_run(row["arm_mode"], row["compensation"], float(row["edge_time_s"]), n_edges, seed, edge_m)
    ref = _read_cube_error(Path(result_dir) / "timeseries.csv", row["arm"], float(row["edge_time_s"]))
    if ref is not None:
        n = min(len(ref), len(out.ee_error_full_mm))
        out.reproduction_mm = float(np.max(np.abs(out.ee_error_full_mm[:n] - ref[:n])))
    return out


def _read_cube_error(path: Path, arm: str, edge_time_s: float) -> np.ndarray | None:
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        vals = [float(r["err_mm"]) for r in csv.DictReader(fh)
                if r["arm"] == arm and abs(float(r["edge_time_s"]) - edge_time_s) < 1e-9]
    return np.array(vals) if vals else None
