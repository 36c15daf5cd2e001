"""Disturbance rejection of seed 001 (Sec. V-B.1, Fig. 4–5) on the simulated aerial manipulator.

The base pitches along an arc up to 45° while the EE holds a fixed world point and a 10 N push acts on
the base along x of F_W; fixed vs active arm. Protocol constants come from the ``experiments``
section of ``models/delta_omav_control.yaml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..control.aerial import AerialController, AerialReference, base_reference_for_ee
from ..errors import InputError
from ..lie import rot_y
from ..sim.aerial_plant import AerialPlant
from .aerial_sim import SimResult, add_scheme_argument, gate_note, run_counts, simulate
from .cli_args import ExperimentCommand, build_config, given, run_options
from .common import P_B0, AerialProtocol, aerial_controller, ee_start_point, rms
from .output import Plot, Report, Table, markdown_table
from .trajectories import min_jerk

PAPER_DISTURBANCE = ("Fig. 5: active arm greatly reduces EE error vs fixed; EE error at 18 s and 23 s when the "
                     "target leaves the workspace (no numbers published)")


@dataclass(frozen=True)
class DisturbanceConfig(AerialProtocol):
    """Settings of the disturbance run; None takes the control file's value.

    Attributes:
        phases_s: durations [s] of (hover, pitch up, hold, pitch down, hold).
        force_windows_s: (start, end) [s] intervals of the push; force_N: its size [N].
        pitch_max_deg: top of the arc [deg]; variants: the (arm mode, δ mode) pairs compared, δ mode
        None for the control file's; scheme: the control scheme (None: the control file's).
    """

    phases_s: tuple[float, ...] | None = None
    force_windows_s: tuple[tuple[float, float], ...] | None = None
    force_N: float | None = None
    pitch_max_deg: float | None = None
    variants: tuple[tuple[str, str | None], ...] = (("fixed", None), ("position", None), ("position", "none"))
    scheme: str | None = None

    QUICK: ClassVar[dict[str, Any]] = {"phases_s": (0.5, 2.0, 1.0, 2.0, 0.5), "force_windows_s": ((1.0, 2.5),)}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.phases_s is not None and (len(self.phases_s) != 5 or min(self.phases_s) < 0):
            raise InputError("phases_s must be 5 durations >= 0 s")


COMMAND = ExperimentCommand(
    "aerial_disturbance", __doc__, lambda a: build_config(DisturbanceConfig, a, **given(a, scheme="scheme")),
    lambda cfg, a: run_disturbance(cfg, **run_options(a)), lambda r: disturbance_report(r), "summary.md",
    add_scheme_argument, parallel=False)


def run_disturbance(cfg: DisturbanceConfig, plant: AerialPlant | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. V-B.1: pitching arc with a fixed EE point and a world-x push, per arm mode."""
    m = cfg.reader()
    ph = np.asarray(cfg.phases_s if cfg.phases_s is not None
                    else m.array("experiments.disturbance.phases_s", shape=(5,), lo=0.0))
    win = np.asarray(cfg.force_windows_s if cfg.force_windows_s is not None
                     else m.array("experiments.disturbance.force_windows_s"), float)
    win = win.reshape(-1, 2)
    F = float(cfg.force_N if cfg.force_N is not None else m.scalar("experiments.disturbance.force_N"))
    th_max = math.radians(cfg.pitch_max_deg if cfg.pitch_max_deg is not None
                          else m.scalar("experiments.disturbance.pitch_max_deg"))
    seed = cfg.base_seed()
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
    for i, (mode, comp) in enumerate(cfg.variants):
        ctl = aerial_controller(cfg, mode, **({"compensation": comp} if comp else {}),
                                **({"scheme": cfg.scheme} if cfg.scheme else {}))
        label = mode if comp is None else f"{mode}+{comp}"
        p_fix = ee_start_point(ctl, P_B0, np.eye(3))

        def reference(t: float, ctl: AerialController = ctl, p_fix: np.ndarray = p_fix) -> AerialReference:
            th, dth, ddth = pitch(t)
            z = np.zeros(3)
            return base_reference_for_ee(ctl.mount, ctl.params.nominal_point, p_fix, z, z, rot_y(th),
                                         [0.0, dth, 0.0], [0.0, ddth, 0.0])

        runs[label] = simulate(plant, ctl, reference, duration, np.random.default_rng(seed), f_ext=push,
                               progress=progress, desc=f"disturbance {label}")
    summary = {}
    for mode, r in runs.items():
        e = r.ee_error * 1e3
        summary[mode] = {"ee_rmse_mm": rms(e), "ee_median_mm": float(np.median(e)), "ee_p95_mm": float(np.percentile(e, 95)),
                         "ee_max_mm": float(e.max()), "base_rmse_mm": rms(r.base_error * 1e3),
                         "base_max_mm": float(r.base_error.max() * 1e3), "attitude_rmse_deg": rms(r.att_err_deg),
                         "unreachable_fraction": float(1.0 - r.reachable.mean()),
                         "saturated_fraction": float(r.saturated.mean()), "unstable": r.unstable, **run_counts(r)}
    return {"runs": runs, "summary": summary, "windows": win.tolist(), "force_N": F, "pitch_max_deg": math.degrees(th_max),
            "phases_s": ph.tolist(), "seed": seed, "scheme": ctl.params.scheme,
            "imperfections": list(plant.imperfections.active())}


def markdown_disturbance(result: dict[str, Any]) -> str:
    """Our errors per arm mode (the paper gives no numbers)."""
    rows = [[mode, f"{s['ee_rmse_mm']:.2f}", f"{s['ee_median_mm']:.2f}", f"{s['ee_p95_mm']:.2f}", f"{s['ee_max_mm']:.2f}",
             f"{s['base_rmse_mm']:.2f}", f"{s['base_max_mm']:.2f}", f"{s['attitude_rmse_deg']:.3f}",
             f"{100 * s['unreachable_fraction']:.1f} %", s["unstable"]] for mode, s in result["summary"].items()]
    header = ["arm", "EE RMSE [mm]", "EE median [mm]", "EE p95 [mm]", "EE max [mm]", "base RMSE [mm]", "base max [mm]",
              "attitude RMSE [deg]", "unreachable", "unstable"]
    return "\n".join(["# Disturbance rejection (seed 001, Sec. V-B.1, Fig. 5)", "",
                      (f"Pitch arc to {result['pitch_max_deg']:.0f} deg, {result['force_N']:.0f} N push along x of F_W "
                       f"in {result['windows']} s; fixed EE point. Scheme: {result['scheme']}; arm labels without a "
                       f"delta mode use the control file's; vehicle imperfections on: "
                       f"{', '.join(result['imperfections']) or 'none'}."), "", *markdown_table(header, rows), "",
                      gate_note(list(result["summary"].values())), "",
                      "Paper: no numbers; Fig. 5 shows a significant EE error reduction with the active arm."]) + "\n"


def plot_disturbance(result: dict[str, Any], plt: Any) -> Any:
    """Base, attitude and EE errors against time (push windows shaded) and their distributions."""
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
    return fig


def disturbance_report(result: dict[str, Any]) -> Report:
    """timeseries.csv, summary.json, summary.md and disturbance.png."""
    runs: dict[str, SimResult] = result["runs"]
    rows = [[mode, f"{r.t[k]:.3f}", f"{r.base_error[k] * 1e3:.3f}", f"{r.att_err_deg[k]:.4f}", f"{r.ee_error[k] * 1e3:.3f}"]
            for mode, r in runs.items() for k in range(len(r.t))]
    meta = {**{k: v for k, v in result.items() if k != "runs"}, "paper": PAPER_DISTURBANCE}
    return Report(tables={"timeseries.csv": Table(["arm", "t_s", "base_err_mm", "att_err_deg", "ee_err_mm"], rows)},
                  documents={"summary.json": meta}, markdown={"summary.md": markdown_disturbance(result)},
                  figures={"disturbance.png": Plot(lambda plt: plot_disturbance(result, plt), 110)})
