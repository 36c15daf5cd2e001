"""Model validation of seed 001 (Sec. V-C.1, Table I) on the simulated aerial manipulator.

The base moves "by hand" while the EE tracks the fast cube; the simplified and complete models, fed
with the estimated motion, against the "measured" wrench, in F_D. The measured wrench is the
independent truth of :mod:`qpsoft.sim.delta_truth` (Pinocchio's closed delta chain with every link's
own inertia and the servo rotors, a model neither controller model shares) evaluated on the plant's
true motion at every control sample, plus F/T sensor noise. Protocol constants come from the
``experiments`` section of ``models/delta_omav_control.yaml``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..control.aerial import (
    AccelerationEstimator,
    AerialController,
    AerialReference,
    AerialStepStatus,
    LowPass,
    base_reference_for_ee,
)
from ..interface import AerialCommand, AerialMeasurement
from ..lie import exp_so3
from ..params import ModelReader
from ..robots.aerial_dynamics import ArmDynamics
from ..robots.delta_masses import mass_budget
from ..sim.aerial_plant import AerialPlant, pack_arm_state
from ..sim.delta_truth import DeltaTruth
from .aerial_sim import add_scheme_argument, gate_note, simulate
from .cli_args import ExperimentCommand, build_config, given, run_options
from .common import P_B0, AerialProtocol, aerial_controller, check_duration, ee_start_point, rms
from .output import Plot, Report, Table
from .trajectories import CUBE_ROUTE, CubeTrajectory, min_jerk

AXES = ("fx", "fy", "fz", "tx", "ty", "tz")
#: Table I of seed 001: model errors against the measured wrench [N, N·m].
PAPER_TABLE1: dict[str, dict[str, list[float]]] = {
    "RMS": {"simp": [2.523, 2.217, 1.167, 0.207, 0.222, 0.117], "comp": [2.340, 2.039, 1.162, 0.182, 0.181, 0.125],
            "diff": [0.342, 0.319, 0.312, 0.158, 0.158, 0.058]},
    "mean": {"simp": [0.101, 0.075, -0.246, -0.026, 0.006, 0.016], "comp": [0.135, 0.029, -0.174, -0.014, 0.026, 0.016]},
    "std": {"simp": [2.521, 2.215, 1.140, 0.205, 0.222, 0.116], "comp": [2.336, 2.039, 1.149, 0.182, 0.179, 0.124]},
}
#: Masses the paper states (Sec. II-B): moving part, manipulator with its base, vehicle [kg].
PAPER_MASSES = {"moving_kg": 0.28, "manipulator_kg": 0.72, "vehicle_kg": 4.1}


@dataclass(frozen=True)
class ValidationConfig(AerialProtocol):
    """Settings of the Table I run: ``duration_s`` [s] (None: the control file's 27 s); ``scheme`` the
    control scheme flying the run (None: the control file's)."""

    duration_s: float | None = None
    scheme: str | None = None

    QUICK: ClassVar[dict[str, Any]] = {"duration_s": 3.0}

    def __post_init__(self) -> None:
        super().__post_init__()
        check_duration(self.duration_s)


COMMAND = ExperimentCommand(
    "aerial_model_validation", __doc__, lambda a: build_config(ValidationConfig, a, **given(a, duration_s="duration", scheme="scheme")),
    lambda cfg, a: run_model_validation(cfg, **run_options(a)), lambda r: table1_report(r), "table1.md",
    lambda p: (p.add_argument("--duration", type=float, default=None, help="run length [s] (default 27)"),
               add_scheme_argument(p)), parallel=False)


def _to_delta_frame(plant: AerialPlant, w: np.ndarray) -> np.ndarray:
    """Wrench about the F_B origin in F_B → about the F_D origin in F_D (the F/T sensor frame)."""
    R_D, p_D = plant.arm.mount.R_D, plant.arm.mount.p_D
    f, tau = w[..., :3], w[..., 3:]
    return np.concatenate([f @ R_D, (tau - np.cross(p_D, f)) @ R_D], axis=-1)


def truth_motion(R_B: np.ndarray, v_B: np.ndarray, x: np.ndarray, gravity: float) -> dict[str, np.ndarray]:
    """Keyword arguments of :meth:`DeltaTruth.coupling_wrench` from the base attitude ``R_B``, its world
    velocity ``v_B`` [m/s] and the packed arm state ``x`` = [s, ω, ω̇, q, q̇, q̈] (SI) of the same instant.

    The world acceleration inverts s = R_Bᵀ(a_B − g): a_B = R_B s + g, g = [0, 0, −gravity] [m/s²].
    """
    a_B = R_B @ x[0:3] + np.array([0.0, 0.0, -gravity])
    return {"R_B": R_B, "v_B": v_B, "a_B": a_B, "omega": x[3:6], "domega": x[6:9], "q": x[9:12], "qd": x[12:15],
            "qdd": x[15:18]}


def axis_rms(x: np.ndarray) -> list[float]:
    """RMS of each column of ``x`` (samples × axes), in the units of ``x``."""
    return np.sqrt(np.mean(x ** 2, axis=0)).tolist()


def wrench_statistics(ex: dict[str, np.ndarray], rate_hz: float) -> tuple[dict[str, dict[str, list[float]]],
                                                                          dict[str, list[float]]]:
    """Table I from the wrenches in F_D (rows: samples at ``rate_hz`` [Hz]): RMS, mean and std of each
    model's error against the measured wrench, the RMS between the models; and further rows."""
    table: dict[str, dict[str, list[float]]] = {"RMS": {}, "mean": {}, "std": {}}
    for name in ("simp", "comp"):
        err = ex[name] - ex["measured"]
        table["RMS"][name] = axis_rms(err)
        table["mean"][name] = err.mean(axis=0).tolist()
        table["std"][name] = err.std(axis=0).tolist()
    table["RMS"]["diff"] = axis_rms(ex["simp"] - ex["comp"])

    def low(x: np.ndarray) -> np.ndarray:  # both signals through the same causal 5 Hz low-pass
        lp = LowPass(5.0, rate_hz, 6)
        lp.reset(x[0])
        return np.array([lp(row) for row in x])

    extra_rows = {
        "RMS simp, true motion": axis_rms(ex["simp_true_motion"] - ex["measured"]),
        "RMS comp, true motion": axis_rms(ex["comp_true_motion"] - ex["measured"]),
        # the modelling error alone: true motion, against the truth without sensor noise
        "RMS simp - truth, true motion, no noise": axis_rms(ex["simp_true_motion"] - ex["truth"]),
        "RMS comp - truth, true motion, no noise": axis_rms(ex["comp_true_motion"] - ex["truth"]),
        "RMS comp, both low-passed 5 Hz": axis_rms(low(ex["comp"]) - low(ex["measured"])),
        "RMS measured wrench": axis_rms(ex["measured"]),
        "std measured wrench": ex["measured"].std(axis=0).tolist(),
    }
    return table, extra_rows


def validation_reference(ctl: AerialController, m: ModelReader, seed: int) -> Callable[[float], AerialReference]:
    """The Table I reference: the EE repeats the cube (``experiments.validation.edge_time_s`` per edge)
    while the base follows random-phase sines in position and attitude (amplitude, angle and frequencies
    from the control file's reader ``m``; phases and tilt axis drawn from ``seed + 1000``)."""
    edge_time = m.scalar("experiments.validation.edge_time_s", positive=True)
    amp = m.scalar("experiments.validation.base_amplitude_m", lo=0.0)
    ang = math.radians(m.scalar("experiments.validation.base_angle_deg", lo=0.0))
    freqs = m.array("experiments.validation.base_frequencies_hz", positive=True)
    rng_exc = np.random.default_rng(seed + 1000)
    phase = rng_exc.uniform(0, 2 * np.pi, size=(4, len(freqs)))
    axis = rng_exc.normal(size=3)
    axis /= np.linalg.norm(axis)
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

    p_E0 = ee_start_point(ctl, P_B0, np.eye(3))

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

    return reference


def run_model_validation(cfg: ValidationConfig, plant: AerialPlant | None = None,
                         progress: bool = True) -> dict[str, Any]:
    """Sec. V-C.1 / Table I: predicted vs "measured" coupling wrench while the base moves and the EE
    tracks the fast cube. Predictions use the estimated (filtered) motion, like the controller; the
    measured wrench is the independent truth (:class:`DeltaTruth`) on the plant's true motion at every
    control sample, plus F/T noise."""
    m = cfg.reader()
    T = float(cfg.duration_s if cfg.duration_s is not None
              else m.scalar("experiments.validation.duration_s", positive=True))
    sf = m.scalar("experiments.validation.ft_force_noise_N", lo=0.0)
    st_ = m.scalar("experiments.validation.ft_torque_noise_Nm", lo=0.0)
    seed = cfg.base_seed()
    plant = plant or AerialPlant.from_yaml()
    ctl = aerial_controller(cfg, "position", **({"scheme": cfg.scheme} if cfg.scheme else {}))
    simp = ArmDynamics(ctl.delta, ctl.mount, ctl.arm.inertia, "simplified", compiled=True)
    comp = ArmDynamics(ctl.delta, ctl.mount, ctl.arm.inertia, "complete", compiled=True)
    truth = DeltaTruth.from_yaml()
    est = AccelerationEstimator(ctl.params.accel_cutoff_hz, ctl.params.rate_hz)
    rng_ft = np.random.default_rng(seed + 2000)
    first = [True]
    residual = [0.0]

    def on_step(plant: AerialPlant, cmd: AerialCommand, meas: AerialMeasurement, st: AerialStepStatus) -> dict:
        if first[0]:
            est.reset(meas)
            first[0] = False
        e = est.update(meas)
        x_true = pack_arm_state(plant, cmd)
        res = truth.coupling_wrench(**truth_motion(plant.R, plant.v, x_true, truth.gravity))
        residual[0] = max(residual[0], res.residual["position_m"])
        ft = res.delta + np.r_[rng_ft.normal(0, sf, 3), rng_ft.normal(0, st_, 3)]
        args = (e.specific_force, e.omega, e.domega, e.q, e.qd, e.qdd)
        return {"measured": ft, "simp": simp.wrench(*args)[0], "comp": comp.wrench(*args)[0],
                "simp_true_motion": np.asarray(simp.wrench_fun(x_true)).ravel()[:6],
                "comp_true_motion": np.asarray(comp.wrench_fun(x_true)).ravel()[:6], "truth": res.delta}

    r = simulate(plant, ctl, validation_reference(ctl, m, seed), T, np.random.default_rng(seed + 3000),
                 on_step=on_step, progress=progress, desc="model validation")
    ex = {k: _to_delta_frame(plant, v) for k, v in r.extra.items()}
    table, extra_rows = wrench_statistics(ex, ctl.params.rate_hz)
    return {"run": r, "wrenches": ex, "table": table, "extra_rows": extra_rows, "duration_s": T, "seed": seed,
            "unreachable_fraction": float(1.0 - r.reachable.mean()), "unstable": r.unstable,
            "ee_rmse_mm": rms(r.ee_error * 1e3), "masses": mass_budget().as_dict(), "scheme": ctl.params.scheme,
            "imperfections": list(plant.imperfections.active()), "gate": r.gate_counts(),
            "truth": {"moving_mass_kg": truth.moving_mass(), "samples": len(r.t),
                      "max_closure_residual_m": residual[0]}}


def markdown_table1(result: dict[str, Any]) -> str:
    """Our Table I beside the paper's, the further rows, and the masses beside the paper's."""
    tab, tr = result["table"], result["truth"]
    lines = ["# Model validation (seed 001, Sec. V-C.1, Table I)", "",
             (f"Scheme: {result['scheme']}; vehicle imperfections on: "
              f"{', '.join(result['imperfections']) or 'none'}; EE RMSE {result['ee_rmse_mm']:.2f} mm."), "",
             gate_note([result["gate"]]), "",
             (f"Model error against the measured wrench in F_D, {result['duration_s']:g} s at 200 Hz; ours / paper. "
              "Measured: the independent truth (Pinocchio's closed delta chain, every link's own inertia, servo "
              f"rotors; {tr['moving_mass_kg']:.3f} kg moving) on the plant's true motion at each of the "
              f"{tr['samples']} control samples, plus F/T noise."), "",
             "| stat | model | f_x [N] | f_y [N] | f_z [N] | t_x [Nm] | t_y [Nm] | t_z [Nm] |",
             "|---|---|---|---|---|---|---|---|"]
    for stat, models in tab.items():
        for model, vals in models.items():
            cells = [f"{v:.3f} / {p:.3f}" for v, p in zip(vals, PAPER_TABLE1[stat][model])]
            lines.append(f"| {stat} | {model} | " + " | ".join(cells) + " |")
    for name, vals in result["extra_rows"].items():
        lines.append(f"| {name} | ours | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
    lines += ["", "| mass [kg], summed from the model | ours | paper |", "|---|---|---|"]
    lines += [f"| {key.removesuffix('_kg')} | {val:.3f} | {PAPER_MASSES[key]:.3f} |"
              for key, val in result["masses"].items()]
    return "\n".join(lines) + "\n"


def plot_table1(result: dict[str, Any], plt: Any) -> Any:
    """3 s of the measured and predicted coupling wrench, per axis."""
    ex, r = result["wrenches"], result["run"]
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
    return fig


def table1_report(result: dict[str, Any]) -> Report:
    """wrenches.csv (measured, noise-free truth and both models per sample), table1.csv, table1.json,
    table1.md and table1.png."""
    ex, tab, r = result["wrenches"], result["table"], result["run"]
    srcs = ("measured", "truth", "simp", "comp")
    wrenches = Table(["t_s"] + [f"{src}_{a}" for src in srcs for a in AXES],
                     [[f"{r.t[k]:.3f}"] + [f"{v:.5f}" for src in srcs for v in ex[src][k]] for k in range(len(r.t))])
    rows = [row for stat, models in tab.items() for model, vals in models.items()
            for row in ([stat, model, "ours", *(f"{v:.4f}" for v in vals)], [stat, model, "paper", *PAPER_TABLE1[stat][model]])]
    doc = {"ours": tab, "paper": PAPER_TABLE1, "extra": result["extra_rows"], "duration_s": result["duration_s"],
           "seed": result["seed"], "unreachable_fraction": result["unreachable_fraction"],
           "ee_rmse_mm": result["ee_rmse_mm"], "masses": result["masses"], "paper_masses": PAPER_MASSES,
           "truth": result["truth"], "gate": result["gate"]}
    return Report(tables={"wrenches.csv": wrenches, "table1.csv": Table(["stat", "model", "source", *AXES], rows)},
                  documents={"table1.json": doc}, markdown={"table1.md": markdown_table1(result)},
                  figures={"table1.png": Plot(lambda plt: plot_table1(result, plt), 110)})
