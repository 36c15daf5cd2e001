"""System A experiments (seed 001, Sec. V) on the simulated aerial manipulator.

* :func:`run_disturbance` — Sec. V-B.1 / Fig. 4–5: the base pitches along an arc up to 45° while the
  EE holds a fixed world point and a 10 N push acts on the base along x of F_W; fixed vs active arm.
* :func:`run_cube` — Sec. V-B.2 / Fig. 6–7: the EE traces the edges of a 0.1 m cube at 1 s and 0.5 s
  per edge (stopping at each vertex, smooth to acceleration), δ = 0; fixed vs active arm, norm RMSE.
* :func:`run_chirp` — Sec. V-C.2 / Fig. 9: the base holds still while the EE sweeps 0.5 → 2 Hz with
  0.1 m amplitude along x, then z of F_W; base acceleration without and with compensation (from
  filtered measurements as in the paper, and from the planned accelerations).
* :func:`run_model_validation` — Sec. V-C.1 / Table I: the base moves "by hand" while the EE tracks
  the fast cube; the simplified and complete models, fed with the estimated motion, against the
  "measured" wrench (the plant's true coupling wrench plus F/T sensor noise), in F_D.

Each ``write_*`` stores CSV/JSON/Markdown and a PNG with our numbers beside the paper's. Protocol
constants come from the ``experiments`` section of ``models/delta_omav_control.yaml``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..control.aerial import (
    AccelerationEstimator,
    AerialController,
    AerialReference,
    AerialStepStatus,
    LowPass,
    base_reference_for_ee,
)
from ..control.runner import Cycle, TrackingController, run_cycles
from ..errors import InputError
from ..interface import AerialCommand, AerialMeasurement
from ..lie import exp_so3, log_so3, rot_y
from ..params import ModelReader, model_path
from ..robots.aerial_dynamics import ArmDynamics
from ..sim.aerial_plant import AerialPlant, pack_arm_state
from .progress import progress_bar

CONTROL_FILE = "delta_omav_control.yaml"

#: Published figures of seed 001 (Sec. V-B.2 and Table I).
PAPER_CUBE_RMSE_MM = {("fixed", 1.0): 33.2, ("active", 1.0): 9.4, ("fixed", 0.5): None, ("active", 0.5): 17.8}
PAPER_CUBE_NOTE = {("fixed", 0.5): "unstable (not achievable)"}
AXES = ("fx", "fy", "fz", "tx", "ty", "tz")
PAPER_TABLE1: dict[str, dict[str, list[float]]] = {
    "RMS": {"simp": [2.523, 2.217, 1.167, 0.207, 0.222, 0.117], "comp": [2.340, 2.039, 1.162, 0.182, 0.181, 0.125],
            "diff": [0.342, 0.319, 0.312, 0.158, 0.158, 0.058]},
    "mean": {"simp": [0.101, 0.075, -0.246, -0.026, 0.006, 0.016], "comp": [0.135, 0.029, -0.174, -0.014, 0.026, 0.016]},
    "std": {"simp": [2.521, 2.215, 1.140, 0.205, 0.222, 0.116], "comp": [2.336, 2.039, 1.149, 0.182, 0.179, 0.124]},
}


# ----------------------------------------------------------------------------- trajectories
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


# ----------------------------------------------------------------------------- simulation
@dataclass
class SimResult:
    """Logged closed-loop run at the control rate (arrays with one row per control step, SI)."""

    t: np.ndarray
    p_B: np.ndarray
    p_B_ref: np.ndarray
    att_err_deg: np.ndarray
    v_B: np.ndarray
    p_E: np.ndarray
    p_E_ref: np.ndarray
    q: np.ndarray
    pid: np.ndarray
    delta: np.ndarray
    saturated: np.ndarray
    reachable: np.ndarray
    unstable: bool
    unstable_at: float | None
    extra: dict[str, np.ndarray]

    @property
    def ee_error(self) -> np.ndarray:
        """‖p_E − p_E^d‖ [m] per step."""
        return np.linalg.norm(self.p_E - self.p_E_ref, axis=1)

    @property
    def base_error(self) -> np.ndarray:
        return np.linalg.norm(self.p_B - self.p_B_ref, axis=1)

    def base_acceleration(self) -> np.ndarray:
        """True world acceleration of the base origin [m/s²] (central differences of its velocity)."""
        if len(self.t) < 3:
            return np.zeros_like(self.v_B)
        return np.gradient(self.v_B, self.t, axis=0)

    def window(self, t0: float, t1: float) -> np.ndarray:
        return (self.t >= t0) & (self.t <= t1)


def simulate(plant: AerialPlant, controller: AerialController, reference: Callable[[float], AerialReference],
             duration: float, rng: np.random.Generator, f_ext: Callable[[float], np.ndarray] | None = None,
             on_step: Callable[[AerialPlant, AerialCommand, AerialMeasurement, AerialStepStatus], dict] | None = None,
             progress: bool = False, desc: str = "simulate", max_base_error: float = 0.5,
             max_attitude_error_deg: float = 60.0) -> SimResult:
    """Run the closed loop from a hover at the reference's start for ``duration`` [s].

    The plant steps at its own rate (400 Hz), the controller at its rate (200 Hz) on noisy estimates
    drawn from ``rng``. The run stops early, flagged ``unstable``, when the base leaves its reference
    by more than ``max_base_error`` [m] or ``max_attitude_error_deg``, or the state stops being finite.
    """
    dt = controller.params.dt
    n_sub = round(dt / plant.dt)
    if n_sub < 1 or abs(n_sub * plant.dt - dt) > 1e-9:
        raise InputError(f"the control period {dt} s must be a multiple of the plant step {plant.dt} s")
    n = round(duration / dt)
    ref = reference(0.0)
    plant.reset(ref.p_B, ref.R_B, controller.q_nominal, rng=rng)
    controller.reset(plant.measure())
    tracker = TrackingController(controller, reference, dt)
    logs: dict[str, list] = {k: [] for k in ("t", "p_B", "p_B_ref", "att", "v_B", "p_E", "p_E_ref", "q", "pid",
                                             "delta", "sat", "reach")}
    extra: dict[str, list] = {}
    unstable_at = []
    bar = progress_bar(n, progress, desc, "step", mininterval=0.5, leave=False)

    def record(c: Cycle) -> None:
        ref, st, tr = tracker.reference, tracker.status, plant.truth()
        att = math.degrees(float(np.linalg.norm(log_so3(ref.R_B.T @ tr.R))))
        for key, val in (("t", c.t), ("p_B", tr.p), ("p_B_ref", ref.p_B), ("att", att), ("v_B", tr.v),
                         ("p_E", tr.p_E), ("p_E_ref", ref.p_E), ("q", tr.q), ("pid", st.pid), ("delta", st.delta),
                         ("sat", st.saturated), ("reach", st.arm_reachable)):
            logs[key].append(val)
        if on_step is not None:
            for key, val in on_step(plant, c.command, c.measurement, st).items():
                extra.setdefault(key, []).append(val)

    def diverged(c: Cycle) -> bool:
        bar.update(1)
        bad = (not np.all(np.isfinite(plant.x)) or np.linalg.norm(plant.p - tracker.reference.p_B) > max_base_error
               or logs["att"][-1] > max_attitude_error_deg)
        if bad:
            unstable_at.append(c.t)
        return bad

    run_cycles(plant, tracker, n, dt, n_sub, f_ext, on_command=record, on_cycle=diverged)
    bar.close()
    arr = {k: np.asarray(v) for k, v in logs.items()}
    return SimResult(arr["t"], arr["p_B"], arr["p_B_ref"], arr["att"], arr["v_B"], arr["p_E"], arr["p_E_ref"],
                     arr["q"], arr["pid"], arr["delta"], arr["sat"].astype(bool), arr["reach"].astype(bool),
                     bool(unstable_at), unstable_at[0] if unstable_at else None,
                     {k: np.asarray(v) for k, v in extra.items()})


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def _reader(path: str | os.PathLike[str] | None) -> ModelReader:
    return ModelReader(model_path(CONTROL_FILE) if path is None else path)


def _controller(arm_mode: str, control_path: str | os.PathLike[str] | None = None, **overrides: Any) -> AerialController:
    return AerialController.from_yaml(control_path, arm_mode=arm_mode, **overrides)


def _start_point(ctl: AerialController, p_B0: np.ndarray, R_B0: np.ndarray) -> np.ndarray:
    m = ctl.mount
    return p_B0 + R_B0 @ (m.p_D + m.R_D @ ctl.params.nominal_point)


P_B0 = np.array([0.0, 0.0, 1.5])


# ----------------------------------------------------------------------------- disturbance rejection
def run_disturbance(plant: AerialPlant | None = None, phases: Any | None = None, windows: Any | None = None,
                    force: float | None = None, pitch_max_deg: float | None = None, seed: int | None = None,
                    arm_modes: tuple[str, ...] = ("fixed", "position"), control_path: Any | None = None,
                    progress: bool = True) -> dict[str, Any]:
    """Sec. V-B.1: pitching arc with a fixed EE point and a world-x push, per arm mode.

    Args:
        phases: durations [s] of (hover, pitch up, hold, pitch down, hold).
        windows: (start, end) [s] intervals of the push; force: its size [N]; pitch_max_deg: arc top.
    """
    m = _reader(control_path)
    ph = np.asarray(phases if phases is not None else m.array("experiments.disturbance.phases_s", shape=(5,), lo=0.0))
    win = np.asarray(windows if windows is not None else m.array("experiments.disturbance.force_windows_s"), float)
    win = win.reshape(-1, 2)
    F = float(force if force is not None else m.scalar("experiments.disturbance.force_N"))
    th_max = math.radians(pitch_max_deg if pitch_max_deg is not None else m.scalar("experiments.disturbance.pitch_max_deg"))
    seed = int(seed if seed is not None else m.scalar("experiments.seed"))
    plant = plant or AerialPlant.from_yaml()
    edges = np.cumsum(np.r_[0.0, ph])
    duration = float(edges[-1])

    def pitch(t: float) -> tuple[float, float, float]:
        s1, d1, dd1 = min_jerk(t - edges[1], ph[1])
        s2, d2, dd2 = min_jerk(t - edges[3], ph[3])
        return th_max * (s1 - s2), th_max * (d1 - d2), th_max * (dd1 - dd2)

    def push(t: float) -> np.ndarray:
        on = any(a <= t < b for a, b in win)
        return np.array([F if on else 0.0, 0.0, 0.0])

    runs: dict[str, SimResult] = {}
    for i, mode in enumerate(arm_modes):
        ctl = _controller(mode, control_path)
        p_fix = _start_point(ctl, P_B0, np.eye(3))

        def reference(t: float, ctl: AerialController = ctl, p_fix: np.ndarray = p_fix) -> AerialReference:
            th, dth, ddth = pitch(t)
            z = np.zeros(3)
            return base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p_fix, z, z, rot_y(th),
                                         [0.0, dth, 0.0], [0.0, ddth, 0.0])

        runs[mode] = simulate(plant, ctl, reference, duration, np.random.default_rng(seed + i), f_ext=push,
                              progress=progress, desc=f"disturbance {mode}")
    summary = {}
    for mode, r in runs.items():
        e = r.ee_error * 1e3
        summary[mode] = {"ee_rmse_mm": _rms(e), "ee_median_mm": float(np.median(e)), "ee_p95_mm": float(np.percentile(e, 95)),
                         "ee_max_mm": float(e.max()), "base_rmse_mm": _rms(r.base_error * 1e3),
                         "base_max_mm": float(r.base_error.max() * 1e3), "attitude_rmse_deg": _rms(r.att_err_deg),
                         "unreachable_fraction": float(1.0 - r.reachable.mean()),
                         "saturated_fraction": float(r.saturated.mean()), "unstable": r.unstable}
    return {"runs": runs, "summary": summary, "windows": win.tolist(), "force_N": F, "pitch_max_deg": math.degrees(th_max),
            "phases_s": ph.tolist(), "seed": seed}


def write_disturbance(result: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, SimResult] = result["runs"]
    with open(out / "timeseries.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["arm", "t_s", "base_err_mm", "att_err_deg", "ee_err_mm"])
        for mode, r in runs.items():
            for k in range(len(r.t)):
                w.writerow([mode, f"{r.t[k]:.3f}", f"{r.base_error[k] * 1e3:.3f}", f"{r.att_err_deg[k]:.4f}",
                            f"{r.ee_error[k] * 1e3:.3f}"])
    meta = {k: v for k, v in result.items() if k != "runs"}
    meta["paper"] = "Fig. 5: active arm greatly reduces EE error vs fixed; EE error at 18 s and 23 s when the target leaves the workspace (no numbers published)"
    (out / "summary.json").write_text(json.dumps(meta, indent=2))
    lines = ["# Disturbance rejection (seed 001, Sec. V-B.1, Fig. 5)", "",
             (f"Pitch arc to {result['pitch_max_deg']:.0f} deg, {result['force_N']:.0f} N push along x of F_W in "
             f"{result['windows']} s; fixed EE point."), "",
             "| arm | EE RMSE [mm] | EE median [mm] | EE p95 [mm] | EE max [mm] | base RMSE [mm] | base max [mm] | attitude RMSE [deg] | unreachable | unstable |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for mode, s in result["summary"].items():
        lines.append(f"| {mode} | {s['ee_rmse_mm']:.2f} | {s['ee_median_mm']:.2f} | {s['ee_p95_mm']:.2f} | {s['ee_max_mm']:.2f} | "
                     f"{s['base_rmse_mm']:.2f} | {s['base_max_mm']:.2f} | {s['attitude_rmse_deg']:.3f} | "
                     f"{100 * s['unreachable_fraction']:.1f} % | {s['unstable']} |")
    lines += ["", "Paper: no numbers; Fig. 5 shows a significant EE error reduction with the active arm."]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    _plot_disturbance(result, out / "disturbance.png")
    return out


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot_disturbance(result: dict[str, Any], path: Path) -> None:
    plt = _plt()
    runs: dict[str, SimResult] = result["runs"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 10))
    for mode, r in runs.items():
        ax[0].plot(r.t, r.base_error * 1e3, label=mode)
        ax[1].plot(r.t, r.att_err_deg, label=mode)
        ax[2].plot(r.t, r.ee_error * 1e3, label=mode)
    for a in ax[:3]:
        for t0, t1 in result["windows"]:
            a.axvspan(t0, t1, color="r", alpha=0.15)
        a.legend()
        a.grid(alpha=0.3)
    ax[0].set_ylabel("base pos. err [mm]")
    ax[1].set_ylabel("attitude err [deg]")
    ax[2].set_ylabel("EE err [mm]")
    ax[2].set_xlabel("t [s]")
    data = [runs[m].base_error * 1e3 for m in runs] + [runs[m].ee_error * 1e3 for m in runs]
    labels = [f"base ({m})" for m in runs] + [f"EE ({m})" for m in runs]
    ax[3].violinplot(data, showmedians=True)
    ax[3].set_xticks(range(1, len(labels) + 1), labels)
    ax[3].set_ylabel("error [mm]")
    fig.suptitle("Disturbance rejection: pitch arc to 45 deg, 10 N push (red), fixed EE point")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- cube trajectory
#: (arm mode, δ mode) of the cube runs: the paper's pair (δ = 0), the velocity-mode servo law, and
#: the active arm with compensation (Fig. 10's comparison; in simulation here).
CUBE_VARIANTS = (("fixed", "none"), ("position", "none"), ("velocity", "none"), ("position", "measured"),
                 ("position", "reference"))


def run_cube(plant: AerialPlant | None = None, edge_times: Any | None = None, edge: float | None = None,
             n_edges: int = len(CUBE_ROUTE) - 1, variants: tuple[tuple[str, str], ...] = CUBE_VARIANTS,
             seed: int | None = None, control_path: Any | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. V-B.2: the EE traces the cube edges; the base reference follows so the EE reference stays
    at the arm's nominal point (footnote 6). The paper's runs have δ = 0; each variant is an
    (arm mode, compensation) pair, labelled by the arm mode alone when δ = 0. Every variant of one
    edge time shares its noise seed (a paired comparison)."""
    m = _reader(control_path)
    times = list(edge_times if edge_times is not None else m.array("experiments.cube.edge_times_s"))
    edge = float(edge if edge is not None else m.scalar("experiments.cube.edge_m", positive=True))
    settle = m.scalar("experiments.cube.settle_s", lo=0.0)
    seed = int(seed if seed is not None else m.scalar("experiments.seed"))
    plant = plant or AerialPlant.from_yaml()
    runs: dict[tuple[str, float], SimResult] = {}
    rows = []
    for j, T in enumerate(times):
        for mode, comp in variants:
            label = mode if comp == "none" else f"{mode}+{comp}"
            ctl = _controller(mode, control_path, compensation=comp)
            cube = CubeTrajectory(_start_point(ctl, P_B0, np.eye(3)), edge, float(T), settle, n_edges)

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
                         "rmse_mm": _rms(e) if not r.unstable else float("nan"),
                         "median_mm": float(np.median(e)) if len(e) else float("nan"),
                         "max_mm": float(e.max()) if len(e) else float("nan"),
                         "base_rmse_mm": _rms(r.base_error[w] * 1e3), "unstable": r.unstable,
                         "unstable_at_s": r.unstable_at, "saturated_fraction": float(r.saturated[w].mean()) if w.any() else 0.0,
                         "unreachable_fraction": float(1.0 - r.reachable[w].mean()) if w.any() else 0.0,
                         "paper_rmse_mm": PAPER_CUBE_RMSE_MM.get(key), "paper_note": PAPER_CUBE_NOTE.get(key, "")})
    return {"runs": runs, "rows": rows, "edge_m": edge, "seed": seed, "n_edges": n_edges}


def write_cube(result: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = result["rows"]
    with open(out / "cube.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(out / "timeseries.csv", "w", newline="") as fh:
        w2 = csv.writer(fh)
        w2.writerow(["arm", "edge_time_s", "t_s", "x_mm", "y_mm", "z_mm", "x_ref_mm", "y_ref_mm", "z_ref_mm", "err_mm"])
        for (mode, T), r in result["runs"].items():
            for k in range(len(r.t)):
                w2.writerow([mode, T, f"{r.t[k]:.3f}", *(f"{v * 1e3:.3f}" for v in r.p_E[k]),
                             *(f"{v * 1e3:.3f}" for v in r.p_E_ref[k]), f"{r.ee_error[k] * 1e3:.3f}"])
    (out / "cube.json").write_text(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
    lines = ["# Cube trajectory (seed 001, Sec. V-B.2, Fig. 6-7)", "",
             ("0.1 m cube edges; norm RMSE over the edge traversals. Labels: arm mode (delta = 0, the paper's "
              "runs) or arm mode + delta mode."), "",
             "| arm | s/edge | ours RMSE [mm] | paper RMSE [mm] | ours max [mm] | base RMSE [mm] | unreachable | unstable |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = r["paper_note"] or (f"{r['paper_rmse_mm']:.1f}" if r["paper_rmse_mm"] is not None else "-")
        ours = "unstable" if r["unstable"] else f"{r['rmse_mm']:.2f}"
        lines.append(f"| {r['arm']} | {r['edge_time_s']:g} | {ours} | {paper} | {r['max_mm']:.2f} | {r['base_rmse_mm']:.2f} | "
                     f"{100 * r['unreachable_fraction']:.1f} % | {r['unstable']} |")
    (out / "cube.md").write_text("\n".join(lines) + "\n")
    _plot_cube(result, out / "cube.png")
    return out


def _plot_cube(result: dict[str, Any], path: Path) -> None:
    plt = _plt()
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
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ----------------------------------------------------------------------------- chirp
#: δ modes of the chirp runs; ``measured@f`` uses an f Hz acceleration filter (a delay sweep).
CHIRP_VARIANTS = ("none", "measured", "reference", "measured@5", "measured@20")

def run_chirp(plant: AerialPlant | None = None, duration: float | None = None, amplitude: float | None = None,
              axes: tuple[str, ...] = ("x", "z"), compensations: tuple[str, ...] = CHIRP_VARIANTS,
              seed: int | None = None, control_path: Any | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. V-C.2: base reference fixed and level; EE chirp along world x, then z; base acceleration
    along the excited axis per compensation mode (same noise seed for every mode: a paired comparison).
    A mode ``"measured@<f>"`` estimates the accelerations with a low-pass cutoff of f Hz instead of the
    model file's (the filter delay the paper blames for the loss of compensation near 2 Hz)."""
    m = _reader(control_path)
    f0, f1 = m.scalar("experiments.chirp.f_start_hz", positive=True), m.scalar("experiments.chirp.f_end_hz", positive=True)
    amp = float(amplitude if amplitude is not None else m.scalar("experiments.chirp.amplitude_m", positive=True))
    T = float(duration if duration is not None else m.scalar("experiments.chirp.duration_s", positive=True))
    ramp = min(m.scalar("experiments.chirp.ramp_s", positive=True), 0.25 * T)
    settle = m.scalar("experiments.chirp.settle_s", lo=0.0)
    seed = int(seed if seed is not None else m.scalar("experiments.seed"))
    plant = plant or AerialPlant.from_yaml()
    runs: dict[tuple[str, str], SimResult] = {}
    rows = []
    delays: dict[str, dict[str, float]] = {}
    for j, axis in enumerate(axes):
        if axis not in ("x", "y", "z"):
            raise InputError(f"unknown chirp axis '{axis}'")
        e_ax = np.eye(3)["xyz".index(axis)]
        for comp in compensations:
            mode, _, fc = comp.partition("@")
            extra_kw = {"accel_cutoff_hz": float(fc)} if fc else {}
            ctl = _controller("position", control_path, compensation=mode, **extra_kw)
            delays[comp] = {f"{f:g}Hz": 1e3 * LowPass(ctl.params.accel_cutoff_hz, ctl.params.rate_hz, 1).phase_delay(
                f, ctl.params.rate_hz) for f in (0.5, 1.0, 2.0)}
            chirp = ChirpTrajectory(_start_point(ctl, P_B0, np.eye(3)), e_ax, amp, f0, f1, T, ramp, settle)

            def reference(t: float, chirp: ChirpTrajectory = chirp, ctl: AerialController = ctl) -> AerialReference:
                p, v, a = chirp(t)
                return AerialReference(p, v, a, P_B0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))

            r = simulate(plant, ctl, reference, settle + T + 1.0, np.random.default_rng(seed + 100 + j),
                         progress=progress, desc=f"chirp {axis} {comp}")
            r.extra["freq"] = np.array([chirp.frequency(t) for t in r.t])
            runs[(axis, comp)] = r
            acc = r.base_acceleration()[:, "xyz".index(axis)]
            w_all = r.window(settle, settle + T)
            row = {"axis": axis, "compensation": comp, "unstable": r.unstable,
                   "acc_rms_m_s2": _rms(acc[w_all]), "base_rmse_mm": _rms(r.base_error[w_all] * 1e3),
                   "ee_rmse_mm": _rms(r.ee_error[w_all] * 1e3)}
            for lo, hi in ((0.5, 1.0), (0.9, 1.1), (1.5, 2.0), (1.8, 2.0)):
                w = w_all & (r.extra["freq"] >= lo) & (r.extra["freq"] <= hi)
                row[f"acc_rms_{lo:g}_{hi:g}Hz"] = _rms(acc[w])
            rows.append(row)
    base = {(r["axis"]): r for r in rows if r["compensation"] == "none"}
    for r in rows:
        b = base.get(r["axis"])
        r["acc_rms_vs_none"] = r["acc_rms_m_s2"] / b["acc_rms_m_s2"] if b and b["acc_rms_m_s2"] > 0 else float("nan")
    return {"runs": runs, "rows": rows, "f0_hz": f0, "f1_hz": f1, "amplitude_m": amp, "duration_s": T, "seed": seed,
            "settle_s": settle, "base_mass_kg": ctl.base.mass,
            "filter_delay_ms": delays.get("measured", next(iter(delays.values()))), "filter_delay_by_variant_ms": delays}


def write_chirp(result: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = result["rows"]
    with open(out / "chirp.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(out / "timeseries.csv", "w", newline="") as fh:
        w2 = csv.writer(fh)
        mass = result["base_mass_kg"]
        w2.writerow(["axis", "compensation", "t_s", "freq_hz", "base_acc_m_s2", "pid_acc_m_s2", "comp_acc_m_s2", "ee_err_mm"])
        for (axis, comp), r in result["runs"].items():
            i = "xyz".index(axis)
            acc = r.base_acceleration()[:, i]
            for k in range(len(r.t)):
                w2.writerow([axis, comp, f"{r.t[k]:.3f}", f"{r.extra['freq'][k]:.3f}", f"{acc[k]:.4f}",
                             f"{r.pid[k, i]:.4f}", f"{-r.delta[k, i] / mass:.4f}", f"{r.ee_error[k] * 1e3:.3f}"])
    (out / "chirp.json").write_text(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
    lines = ["# EE chirp, base acceleration (seed 001, Sec. V-C.2, Fig. 9)", "",
             (f"{result['f0_hz']:g} -> {result['f1_hz']:g} Hz over {result['duration_s']:g} s, amplitude "
             f"{result['amplitude_m']:g} m; base reference fixed and level. RMS of the true base acceleration "
             "along the excited axis (world frame)."), "",
             "| axis | delta | acc RMS [m/s^2] | vs none | 0.9-1.1 Hz | 1.8-2.0 Hz | base RMSE [mm] | EE RMSE [mm] |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['axis']} | {r['compensation']} | {r['acc_rms_m_s2']:.3f} | {r['acc_rms_vs_none']:.2f} | "
                     f"{r['acc_rms_0.9_1.1Hz']:.3f} | {r['acc_rms_1.8_2Hz']:.3f} | {r['base_rmse_mm']:.2f} | {r['ee_rmse_mm']:.2f} |")
    delay_txt = "; ".join(f"{k}: " + ", ".join(f"{f} {v:.1f} ms" for f, v in d.items())
                          for k, d in result["filter_delay_by_variant_ms"].items() if k.startswith("measured"))
    lines += ["", f"Delay of the acceleration estimates (2nd-order low-pass, phase lag as time): {delay_txt}.",
              ("Paper (Fig. 9, no numbers): compensation reduces the base acceleration, mostly at lower frequencies; "
              "near 2 Hz it becomes less effective (blamed on differentiation and filtering delay).")]
    (out / "chirp.md").write_text("\n".join(lines) + "\n")
    _plot_chirp(result, out / "chirp.png")
    return out


def _plot_chirp(result: dict[str, Any], path: Path) -> None:
    plt = _plt()
    runs = result["runs"]
    axes = sorted({a for a, _ in runs}, key="xyz".index)
    comps = [c for c in ("none", "measured", "reference") if any(k[1] == c for k in runs)]
    fig, ax = plt.subplots(len(axes) + 2, 1, figsize=(10, 3 * (len(axes) + 2)))
    for i, axis in enumerate(axes):
        for c in comps:
            r = runs[(axis, c)]
            ax[i].plot(r.t, r.base_acceleration()[:, "xyz".index(axis)], lw=0.7, label=f"delta: {c}")
        ax[i].set_ylabel(f"base acc {axis} [m/s²]")
        ax[i].legend(fontsize=8)
        ax[i].grid(alpha=0.3)
    axis = axes[0]
    i = "xyz".index(axis)
    for j, (fa, fb) in enumerate(((0.95, 1.05), (1.8, 1.9))):
        a = ax[len(axes) + j]
        for c in comps:
            r = runs[(axis, c)]
            w = (r.extra["freq"] >= fa) & (r.extra["freq"] <= fb) & r.window(result["settle_s"], result["settle_s"] + result["duration_s"])
            a.plot(r.t[w], r.base_acceleration()[w, i], label=f"actual ({c})")
            if c != "none":
                a.plot(r.t[w], -r.delta[w, i] / result["base_mass_kg"], "--", lw=0.8, label=f"compensation ({c})")
            a.plot(r.t[w], r.pid[w, i], ":", lw=0.8, label=f"PID ({c})")
        a.set_title(f"{axis} axis near {fa:g}-{fb:g} Hz", fontsize=9)
        a.legend(fontsize=7, ncol=3)
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- Table I
def _to_delta_frame(plant: AerialPlant, w: np.ndarray) -> np.ndarray:
    """Wrench about the F_B origin in F_B → about the F_D origin in F_D (the F/T sensor frame)."""
    R_D, p_D = plant.arm.mount.R_D, plant.arm.mount.p_D
    f, tau = w[..., :3], w[..., 3:]
    return np.concatenate([f @ R_D, (tau - np.cross(p_D, f)) @ R_D], axis=-1)


def run_model_validation(plant: AerialPlant | None = None, duration: float | None = None, seed: int | None = None,
                         control_path: Any | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. V-C.1 / Table I: predicted vs "measured" coupling wrench while the base moves and the EE
    tracks the fast cube. Predictions use the estimated (filtered) motion, like the controller."""
    m = _reader(control_path)
    T = float(duration if duration is not None else m.scalar("experiments.validation.duration_s", positive=True))
    edge_time = m.scalar("experiments.validation.edge_time_s", positive=True)
    amp = m.scalar("experiments.validation.base_amplitude_m", lo=0.0)
    ang = math.radians(m.scalar("experiments.validation.base_angle_deg", lo=0.0))
    freqs = m.array("experiments.validation.base_frequencies_hz", positive=True)
    sf, st_ = m.scalar("experiments.validation.ft_force_noise_N", lo=0.0), m.scalar("experiments.validation.ft_torque_noise_Nm", lo=0.0)
    seed = int(seed if seed is not None else m.scalar("experiments.seed"))
    rng_exc = np.random.default_rng(seed + 1000)
    phase = rng_exc.uniform(0, 2 * np.pi, size=(4, len(freqs)))
    axis = rng_exc.normal(size=3)
    axis /= np.linalg.norm(axis)
    plant = plant or AerialPlant.from_yaml()
    ctl = _controller("position", control_path)
    simp = ArmDynamics(ctl.delta, ctl.mount, ctl.arm.inertia, "simplified", compiled=True)
    comp = ArmDynamics(ctl.delta, ctl.mount, ctl.arm.inertia, "complete", compiled=True)
    est = AccelerationEstimator(ctl.params.accel_cutoff_hz, ctl.params.rate_hz)
    w_ = 2 * np.pi * freqs
    n_c = len(CUBE_ROUTE) - 1
    cube_len = edge_time * (n_c + 2)

    def sines(t: float, row: int, scale: float) -> tuple[float, float, float]:
        ramp, dramp, ddramp = min_jerk(t, 1.0)
        s = np.sin(w_ * t + phase[row]) - np.sin(phase[row])
        ds, dds = w_ * np.cos(w_ * t + phase[row]), -w_ ** 2 * np.sin(w_ * t + phase[row])
        k = scale / len(freqs)
        return (k * ramp * s.sum(), k * (dramp * s.sum() + ramp * ds.sum()),
                k * (ddramp * s.sum() + 2 * dramp * ds.sum() + ramp * dds.sum()))

    p_E0 = _start_point(ctl, P_B0, np.eye(3))

    def reference(t: float) -> AerialReference:
        cube = CubeTrajectory(p_E0, 0.1, edge_time, 1.0 + cube_len * math.floor(max(t - 1.0, 0.0) / cube_len), n_c)
        pE, vE, aE = cube(t)
        xs = [sines(t, r, amp) for r in range(3)]
        al, dal, ddal = sines(t, 3, ang)
        R = exp_so3(al * axis)
        rB = base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p_E0, np.zeros(3), np.zeros(3), R,
                                   dal * axis, ddal * axis)
        off = np.array([x[0] for x in xs])
        return AerialReference(pE, vE, aE, rB.p_B + off, rB.v_B + np.array([x[1] for x in xs]),
                               rB.a_B + np.array([x[2] for x in xs]), R, dal * axis, ddal * axis)

    rng_ft = np.random.default_rng(seed + 2000)
    first = [True]

    def on_step(plant: AerialPlant, cmd: AerialCommand, meas: AerialMeasurement, st: AerialStepStatus) -> dict:
        if first[0]:
            est.reset(meas)
            first[0] = False
        e = est.update(meas)
        x_true = pack_arm_state(plant, cmd)
        true = np.asarray(comp.wrench_fun(x_true)).ravel()[:6]
        ft = true + np.r_[rng_ft.normal(0, sf, 3), rng_ft.normal(0, st_, 3)]
        args = (e.specific_force, e.omega, e.domega, e.q, e.qd, e.qdd)
        x_true_s = np.asarray(simp.wrench_fun(x_true)).ravel()[:6]
        return {"measured": ft, "simp": simp.wrench(*args)[0], "comp": comp.wrench(*args)[0],
                "simp_true_motion": x_true_s, "true": true}

    r = simulate(plant, ctl, reference, T, np.random.default_rng(seed + 3000), on_step=on_step, progress=progress,
                 desc="model validation")
    ex = {k: _to_delta_frame(plant, v) for k, v in r.extra.items()}
    table: dict[str, dict[str, list[float]]] = {"RMS": {}, "mean": {}, "std": {}}
    for name in ("simp", "comp"):
        err = ex[name] - ex["measured"]
        table["RMS"][name] = np.sqrt(np.mean(err ** 2, axis=0)).tolist()
        table["mean"][name] = err.mean(axis=0).tolist()
        table["std"][name] = err.std(axis=0).tolist()
    table["RMS"]["diff"] = np.sqrt(np.mean((ex["simp"] - ex["comp"]) ** 2, axis=0)).tolist()
    def low(x: np.ndarray) -> np.ndarray:  # both signals through the same causal 5 Hz low-pass
        lp = LowPass(5.0, ctl.params.rate_hz, 6)
        lp.reset(x[0])
        return np.array([lp(row) for row in x])

    extra_rows = {
        "RMS simp, true motion": np.sqrt(np.mean((ex["simp_true_motion"] - ex["measured"]) ** 2, axis=0)).tolist(),
        "RMS comp, both low-passed 5 Hz": np.sqrt(np.mean((low(ex["comp"]) - low(ex["measured"])) ** 2, axis=0)).tolist(),
        "RMS measured wrench": np.sqrt(np.mean(ex["measured"] ** 2, axis=0)).tolist(),
        "std measured wrench": ex["measured"].std(axis=0).tolist(),
    }
    return {"run": r, "wrenches": ex, "table": table, "extra_rows": extra_rows, "duration_s": T, "seed": seed,
            "unreachable_fraction": float(1.0 - r.reachable.mean()), "unstable": r.unstable,
            "ee_rmse_mm": _rms(r.ee_error * 1e3)}


def write_model_validation(result: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ex, tab = result["wrenches"], result["table"]
    r: SimResult = result["run"]
    with open(out / "wrenches.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s"] + [f"{src}_{a}" for src in ("measured", "simp", "comp") for a in AXES])
        for k in range(len(r.t)):
            w.writerow([f"{r.t[k]:.3f}"] + [f"{v:.5f}" for src in ("measured", "simp", "comp") for v in ex[src][k]])
    with open(out / "table1.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["stat", "model", "source", *AXES])
        for stat, models in tab.items():
            for model, vals in models.items():
                w.writerow([stat, model, "ours", *(f"{v:.4f}" for v in vals)])
                w.writerow([stat, model, "paper", *PAPER_TABLE1[stat][model]])
    (out / "table1.json").write_text(json.dumps({"ours": tab, "paper": PAPER_TABLE1, "extra": result["extra_rows"],
                                                 "duration_s": result["duration_s"], "seed": result["seed"],
                                                 "unreachable_fraction": result["unreachable_fraction"],
                                                 "ee_rmse_mm": result["ee_rmse_mm"]}, indent=2))
    lines = ["# Model validation (seed 001, Sec. V-C.1, Table I)", "",
             (f"Model error against the measured wrench (plant truth + F/T noise) in F_D, {result['duration_s']:g} s at 200 Hz; "
             "ours / paper."), "",
             "| stat | model | f_x [N] | f_y [N] | f_z [N] | t_x [Nm] | t_y [Nm] | t_z [Nm] |", "|---|---|---|---|---|---|---|---|"]
    for stat, models in tab.items():
        for model, vals in models.items():
            cells = [f"{v:.3f} / {p:.3f}" for v, p in zip(vals, PAPER_TABLE1[stat][model])]
            lines.append(f"| {stat} | {model} | " + " | ".join(cells) + " |")
    for name, vals in result["extra_rows"].items():
        lines.append(f"| {name} | ours | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
    (out / "table1.md").write_text("\n".join(lines) + "\n")
    plt = _plt()
    fig, ax = plt.subplots(6, 1, figsize=(10, 12), sharex=True)
    w = r.window(r.t[len(r.t) // 2], r.t[len(r.t) // 2] + 3.0)
    for i, a in enumerate(ax):
        for src, sty in (("measured", "k-"), ("simp", "b--"), ("comp", "r:")):
            a.plot(r.t[w], ex[src][w, i], sty, lw=0.9, label=src)
        a.set_ylabel(AXES[i] + (" [N]" if i < 3 else " [Nm]"))
        a.grid(alpha=0.3)
    ax[0].legend(ncol=3, fontsize=8)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle("Coupling wrench in F_D: measured vs simplified and complete model predictions")
    fig.tight_layout()
    fig.savefig(out / "table1.png", dpi=110)
    plt.close(fig)
    return out


# ----------------------------------------------------------------------------- design optimization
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


def run_design_optimization(side: float = 0.2, bounds: Any = ((0.08, 0.30), (0.12, 0.40)), maxiter: int = 30,
                            popsize: int = 10, seed: int | None = None, robot_path: Any | None = None,
                            control_path: Any | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. IV-B.1: link lengths (l_P, l_D) [m] of the shortest delta whose workspace holds a cube of
    edge ``side`` (0.2 m in the paper), by differential evolution (an evolutionary optimizer).

    Cost: l_P + l_D when the cube fits (on a 3×3×3 grid at some height on the delta axis), else
    1 + l_P + l_D + the fraction of grid points outside. If the coarse optimum fails the fine check
    below, both links are scaled up by the smallest factor (bisection, 0.03 % resolution) that passes it.
    The other parameters (r_B, r_T, servo range,
    buffer, swing and folding limits) stay those of the model file. The winner is re-checked on a
    5×5×5 grid with 2 mm height steps. The paper's design also had to reach a landing retraction
    point, which is not modelled here.
    """
    from scipy.optimize import differential_evolution

    from ..robots.delta import Delta

    base = Delta.from_yaml(robot_path)
    seed = int(seed if seed is not None else _reader(control_path).scalar("experiments.seed"))
    z_grid = np.arange(0.05, 0.50, 0.01)
    evals = [0]
    bar = progress_bar(maxiter, progress, "design optimization", "step", mininterval=0.5, leave=False)

    def make(x: np.ndarray) -> Delta:
        return Delta(base.r_B, base.r_T, float(x[0]), float(x[1]), base.q_min, base.q_max, base.buffer_angle,
                     base.swing_max, base.elbow_angle_max)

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
    paper = base.cube_centre_range(side, step=0.002, n=5)
    x_best = scale * x
    return {"side_m": side, "l_P_m": float(x_best[0]), "l_D_m": float(x_best[1]), "cost": float(res.fun),
            "coarse_optimum_m": x.tolist(), "repair_scale": scale,
            "evaluations": evals[0], "fits_fine_grid": fits is not None, "centre_range_m": fits,
            "published": {"l_P_m": base.l_P, "l_D_m": base.l_D, "centre_range_m": paper},
            "seed": seed, "maxiter": maxiter, "popsize": popsize, "bounds": [list(b) for b in bounds]}


def write_design_optimization(result: dict[str, Any], out: str | os.PathLike[str]) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "design.json").write_text(json.dumps(result, indent=2))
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
    (out / "design.md").write_text("\n".join(lines) + "\n")
    plt = _plt()
    from ..robots.delta import Delta

    base = Delta.from_yaml()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
    rng = np.random.default_rng(result["seed"])
    for a, (name, lp, ld) in zip(ax, (("ours", result["l_P_m"], result["l_D_m"]),
                                       ("published", pub["l_P_m"], pub["l_D_m"]))):
        d = Delta(base.r_B, base.r_T, lp, ld, base.q_min, base.q_max, base.buffer_angle, base.swing_max,
                  base.elbow_angle_max)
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
    fig.tight_layout()
    fig.savefig(out / "design.png", dpi=110)
    plt.close(fig)
    return out


# ----------------------------------------------------------------------------- command line
EXPERIMENTS = ("disturbance", "cube", "chirp", "model_validation", "design_optimization")


def main(name: str, argv: list[str] | None = None) -> int:
    """Command line of one experiment (the thin scripts in ``experiments/`` call this)."""
    import argparse

    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment '{name}'; choose one of {EXPERIMENTS}")
    ap = argparse.ArgumentParser(prog=f"aerial_{name}", description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--out", default=f"results/aerial_{name}", help="output folder")
    ap.add_argument("--seed", type=int, default=None, help="noise seed (default: the model file's)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    if name == "cube":
        ap.add_argument("--edge-times", type=float, nargs="+", default=None, help="seconds per edge")
    if name == "design_optimization":
        ap.add_argument("--maxiter", type=int, default=30, help="generations of the evolutionary optimizer")
    if name in ("chirp", "model_validation"):
        ap.add_argument("--duration", type=float, default=None, help="run length [s]")
    args = ap.parse_args(argv)
    prog = not args.no_progress
    if name == "disturbance":
        res = run_disturbance(seed=args.seed, progress=prog)
        out = write_disturbance(res, args.out)
        print((out / "summary.md").read_text())
    elif name == "cube":
        res = run_cube(edge_times=args.edge_times, seed=args.seed, progress=prog)
        out = write_cube(res, args.out)
        print((out / "cube.md").read_text())
    elif name == "chirp":
        res = run_chirp(duration=args.duration, seed=args.seed, progress=prog)
        out = write_chirp(res, args.out)
        print((out / "chirp.md").read_text())
    elif name == "design_optimization":
        res = run_design_optimization(maxiter=args.maxiter, seed=args.seed, progress=prog)
        out = write_design_optimization(res, args.out)
        print((out / "design.md").read_text())
    else:
        res = run_model_validation(duration=args.duration, seed=args.seed, progress=prog)
        out = write_model_validation(res, args.out)
        print((out / "table1.md").read_text())
    return 0
