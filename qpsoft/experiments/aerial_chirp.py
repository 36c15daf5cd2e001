"""EE chirp of seed 001 (Sec. V-C.2, Fig. 9) on the simulated aerial manipulator.

The base holds still while the EE sweeps 0.5 → 2 Hz with 0.1 m amplitude along x, then z of F_W; base
acceleration without and with compensation (from filtered measurements as in the paper, and from the
planned accelerations). Protocol constants come from the ``experiments`` section of
``models/delta_omav_control.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..control.aerial import AerialController, AerialReference, LowPass
from ..errors import InputError
from ..sim.aerial_plant import AerialPlant
from .aerial_sim import SimResult, gate_note, run_counts, simulate
from .cli_args import ExperimentCommand, build_config, given, run_options
from .common import P_B0, AerialProtocol, aerial_controller, check_duration, ee_start_point, rms
from .output import Plot, Report, Table, markdown_table
from .trajectories import ChirpTrajectory

PAPER_CHIRP = ("Paper (Fig. 9, no numbers): compensation reduces the base acceleration, mostly at lower frequencies; "
               "near 2 Hz it becomes less effective (blamed on differentiation and filtering delay).")
#: δ modes of the chirp runs; ``measured@f`` uses an f Hz acceleration filter (a delay sweep).
CHIRP_VARIANTS = ("none", "measured", "reference", "measured@5", "measured@20")


@dataclass(frozen=True)
class ChirpConfig(AerialProtocol):
    """Settings of the chirp runs; None takes the control file's value.

    Attributes:
        duration_s: sweep length [s]; amplitude_m: EE amplitude [m]; axes: world axes excited in turn;
        compensations: δ modes, ``"measured@<f>"`` with an f Hz acceleration filter.
    """

    duration_s: float | None = None
    amplitude_m: float | None = None
    axes: tuple[str, ...] = ("x", "z")
    compensations: tuple[str, ...] = CHIRP_VARIANTS

    QUICK: ClassVar[dict[str, Any]] = {"duration_s": 3.0, "axes": ("x",), "compensations": ("none", "measured", "reference")}

    def __post_init__(self) -> None:
        super().__post_init__()
        for axis in self.axes:
            if axis not in ("x", "y", "z"):
                raise InputError(f"unknown chirp axis '{axis}'")
        check_duration(self.duration_s)


COMMAND = ExperimentCommand(
    "aerial_chirp", __doc__, lambda a: build_config(ChirpConfig, a, **given(a, duration_s="duration")),
    lambda cfg, a: run_chirp(cfg, **run_options(a)), lambda r: chirp_report(r), "chirp.md",
    lambda p: p.add_argument("--duration", type=float, default=None, help="sweep length [s] (default 20)"), parallel=False)


def run_chirp(cfg: ChirpConfig, plant: AerialPlant | None = None, progress: bool = True) -> dict[str, Any]:
    """Sec. V-C.2: base reference fixed and level; EE chirp along world x, then z; base acceleration
    along the excited axis per compensation mode (same noise seed for every mode: a paired comparison).
    A mode ``"measured@<f>"`` estimates the accelerations with a low-pass cutoff of f Hz instead of the
    model file's (the filter delay the paper blames for the loss of compensation near 2 Hz)."""
    m = cfg.reader()
    f0, f1 = m.scalar("experiments.chirp.f_start_hz", positive=True), m.scalar("experiments.chirp.f_end_hz", positive=True)
    amp = float(cfg.amplitude_m if cfg.amplitude_m is not None else m.scalar("experiments.chirp.amplitude_m", positive=True))
    T = float(cfg.duration_s if cfg.duration_s is not None else m.scalar("experiments.chirp.duration_s", positive=True))
    ramp = min(m.scalar("experiments.chirp.ramp_s", positive=True), 0.25 * T)
    settle = m.scalar("experiments.chirp.settle_s", lo=0.0)
    seed = cfg.base_seed()
    plant = plant or AerialPlant.from_yaml()
    runs: dict[tuple[str, str], SimResult] = {}
    rows = []
    delays: dict[str, dict[str, float]] = {}
    for j, axis in enumerate(cfg.axes):
        e_ax = np.eye(3)["xyz".index(axis)]
        for comp in cfg.compensations:
            mode, _, fc = comp.partition("@")
            extra_kw = {"accel_cutoff_hz": float(fc)} if fc else {}
            ctl = aerial_controller(cfg, "position", compensation=mode, **extra_kw)
            delays[comp] = {f"{f:g}Hz": 1e3 * LowPass(ctl.params.accel_cutoff_hz, ctl.params.rate_hz, 1).phase_delay(
                f, ctl.params.rate_hz) for f in (0.5, 1.0, 2.0)}
            chirp = ChirpTrajectory(ee_start_point(ctl, P_B0, np.eye(3)), e_ax, amp, f0, f1, T, ramp, settle)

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
                   "acc_rms_m_s2": rms(acc[w_all]), "base_rmse_mm": rms(r.base_error[w_all] * 1e3),
                   "ee_rmse_mm": rms(r.ee_error[w_all] * 1e3), **run_counts(r)}
            for lo, hi in ((0.5, 1.0), (0.9, 1.1), (1.5, 2.0), (1.8, 2.0)):
                w = w_all & (r.extra["freq"] >= lo) & (r.extra["freq"] <= hi)
                row[f"acc_rms_{lo:g}_{hi:g}Hz"] = rms(acc[w])
            rows.append(row)
    base = {(r["axis"]): r for r in rows if r["compensation"] == "none"}
    for r in rows:
        b = base.get(r["axis"])
        r["acc_rms_vs_none"] = r["acc_rms_m_s2"] / b["acc_rms_m_s2"] if b and b["acc_rms_m_s2"] > 0 else float("nan")
    return {"runs": runs, "rows": rows, "f0_hz": f0, "f1_hz": f1, "amplitude_m": amp, "duration_s": T, "seed": seed,
            "settle_s": settle, "base_mass_kg": ctl.base.mass,
            "filter_delay_ms": delays.get("measured", next(iter(delays.values()))), "filter_delay_by_variant_ms": delays}


def markdown_chirp(result: dict[str, Any]) -> str:
    """Our base-acceleration RMS per axis and δ mode, the filter delays, and what the paper shows."""
    rows = [[r["axis"], r["compensation"], f"{r['acc_rms_m_s2']:.3f}", f"{r['acc_rms_vs_none']:.2f}",
             f"{r['acc_rms_0.9_1.1Hz']:.3f}", f"{r['acc_rms_1.8_2Hz']:.3f}", f"{r['base_rmse_mm']:.2f}",
             f"{r['ee_rmse_mm']:.2f}"] for r in result["rows"]]
    header = ["axis", "delta", "acc RMS [m/s^2]", "vs none", "0.9-1.1 Hz", "1.8-2.0 Hz", "base RMSE [mm]", "EE RMSE [mm]"]
    delay_txt = "; ".join(f"{k}: " + ", ".join(f"{f} {v:.1f} ms" for f, v in d.items())
                          for k, d in result["filter_delay_by_variant_ms"].items() if k.startswith("measured"))
    return "\n".join(["# EE chirp, base acceleration (seed 001, Sec. V-C.2, Fig. 9)", "",
                      (f"{result['f0_hz']:g} -> {result['f1_hz']:g} Hz over {result['duration_s']:g} s, amplitude "
                       f"{result['amplitude_m']:g} m; base reference fixed and level. RMS of the true base acceleration "
                       "along the excited axis (world frame)."), "", *markdown_table(header, rows), "",
                      f"Delay of the acceleration estimates (2nd-order low-pass, phase lag as time): {delay_txt}.",
                      gate_note(result["rows"]), PAPER_CHIRP]) + "\n"


def _series_rows(result: dict[str, Any]) -> list[list[Any]]:
    mass, rows = result["base_mass_kg"], []
    for (axis, comp), r in result["runs"].items():
        i = "xyz".index(axis)
        acc = r.base_acceleration()[:, i]
        rows += [[axis, comp, f"{r.t[k]:.3f}", f"{r.extra['freq'][k]:.3f}", f"{acc[k]:.4f}", f"{r.pid[k, i]:.4f}",
                  f"{-r.delta[k, i] / mass:.4f}", f"{r.ee_error[k] * 1e3:.3f}"] for k in range(len(r.t))]
    return rows


def plot_chirp(result: dict[str, Any], plt: Any) -> Any:
    """Base acceleration per compensation mode, and close-ups near 1 and 2 Hz."""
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
    return fig


def chirp_report(result: dict[str, Any]) -> Report:
    """chirp.csv (one row per run), timeseries.csv, chirp.json, chirp.md and chirp.png."""
    rows = result["rows"]
    header = ["axis", "compensation", "t_s", "freq_hz", "base_acc_m_s2", "pid_acc_m_s2", "comp_acc_m_s2", "ee_err_mm"]
    return Report(tables={"chirp.csv": Table(list(rows[0]), [list(r.values()) for r in rows]),
                          "timeseries.csv": Table(header, _series_rows(result))},
                  documents={"chirp.json": {k: v for k, v in result.items() if k != "runs"}},
                  markdown={"chirp.md": markdown_chirp(result)},
                  figures={"chirp.png": Plot(lambda plt: plot_chirp(result, plt), 110)})
