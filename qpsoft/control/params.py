"""Controller settings for System S, loaded from ``models/hpn_control.yaml`` (tagged, SI inside).

Each settings dataclass checks its fields against the physical ranges of its bounds table in
``__post_init__``, so a ``dataclasses.replace`` is checked like the file (InputError naming the
field); the loader checks the file's values against the same tables first (ModelFileError naming
the file and the key).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..params import Bound, ModelReader, check_fields, model_path

MPA = 1e6

ITERATIVE_BOUNDS: dict[str, Bound] = {
    "step_size": Bound.positive(1.0),
    "tol_pos": Bound.positive(1e-2),  # m
    "tol_rot": Bound.positive(0.1),  # rad
    "max_iters": Bound(1, 10000, integer=True),
    "damping": Bound(0.0, 1.0),
}
PBKS_BOUNDS: dict[str, Bound] = {
    "k_min": Bound.positive(1.0),
    "eps_phi": Bound.positive(math.pi / 4),  # rad
    "eps_theta": Bound.positive(math.pi / 4),  # rad
    "step_size": Bound.positive(1.0),
    "max_iters": Bound(1, 10000, integer=True),
    "rho_min": Bound(0.0, 0.5),  # m
    "progress_margin": Bound(0.0, 1.0),  # -
    "stall_timeout": Bound(1, 10000, integer=True),  # cycles
}
CONTROL_BOUNDS: dict[str, Bound] = {
    "period": Bound(1e-3, 10.0),  # s
    "rotation_weight": Bound.positive(10.0),  # m/rad
    "ik_regularization": Bound(0.0, 1.0),
    "arm_kp": Bound(0.0, 10.0),
    "arm_ki": Bound(0.0, 10.0),
    "arm_kd": Bound(0.0, 10.0),
    "arm_max_step_pos": Bound.positive(1.0),  # m per cycle
    "arm_max_step_rot": Bound.positive(math.pi),  # rad per cycle
    "pra_kp": Bound(0.0, 1e7),  # Pa/rad: ≤ 10 MPa/rad, a kPa value in the MPa file falls above
    "pra_ki": Bound(0.0, 1e7),
    "pra_kd": Bound(0.0, 1e7),
    "pra_friction_ff": Bound(0.0, 10.0),  # N·m
    "pra_friction_band": Bound.positive(0.5),  # rad
    "pra_handoff": Bound(0.0, math.pi / 2),  # rad
    "pra_slip_threshold": Bound(0.0, math.pi / 4),  # rad
    "pra_slip_lookahead": Bound.positive(100.0),  # cycles
    "pra_rate_ff": Bound(0.0, 10.0),  # N·m
    "arm_rate_ff": Bound(0.0, 2.0),  # -
    "arm_deadband_pos": Bound(0.0, 0.05),  # m
    "arm_deadband_rot": Bound(0.0, math.radians(5.0)),  # rad
    "pra_kick": Bound(0.0, 10.0),  # N·m
    "pra_kick_min_error": Bound(0.0, math.pi / 2),  # rad
    "pra_kick_window": Bound(1.0, 50.0),  # cycles
    "pra_kick_once_per_goal": Bound(0.0, 1.0),  # 0/1
    "pra_slip_arrival": Bound(0.0, math.pi / 2),  # rad
    "pra_handoff_arrival": Bound(0.0, math.pi / 2),  # rad
    "pra_handoff_rate": Bound(0.0, math.pi / 2),  # rad/s
    "pra_handoff_window": Bound.positive(60.0),  # s
    "pra_handoff_bending": Bound(0.0, 1.0),  # 0/1
    "pra_handoff_resume": Bound(0.0, 1.0),  # 0/1
    "pra_rate_band": Bound.positive(1.0),  # rad/s
    "pra_rate_smoothing": Bound(1.0, 100.0),  # cycles
    "pra_goal_lead": Bound(0.0, 1.0),  # -
    "paper_pinv_length_scale": Bound(1e-4, 1.0),  # m: the prismatic coordinates' unit in J⁺ (1 m: minimum norm)
}
ARM_GAINS = ("arm_kp", "arm_ki", "arm_kd")
PID_GAINS = ARM_GAINS + ("pra_kp", "pra_ki", "pra_kd")  # what :class:`GainSet` holds


def _mm(x: Any) -> Any:
    return x * 1e-3


def _mpa(x: Any) -> Any:
    return x * MPA


@dataclass(frozen=True)
class IterativeSettings:
    """Small-step pseudoinverse iteration (Sec. IV-A/B): Δq = α J⁺ ξ until ‖ξ‖ is below the thresholds."""

    step_size: float  # α [-]
    tol_pos: float  # [m]
    tol_rot: float  # [rad]
    max_iters: int
    damping: float  # Tikhonov λ² of J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹

    def __post_init__(self) -> None:
        check_fields(self, ITERATIVE_BOUNDS)


@dataclass(frozen=True)
class PBKSSettings:
    """Alg. 1's settings and the rotor-bounded arm progress beyond it
    (:meth:`~qpsoft.control.pbks.PBKS.bound_progress`): the arm's phase progress at most, the PRA
    reference's at least, the rotor's measured progress plus ``progress_margin`` (0: off, Alg. 1 as
    published), lifted once the rotor has not moved for ``stall_timeout`` cycles (across goals) or its
    tracking error |θ_d − θ_n| has not shrunk over them."""

    k_min: float  # Alg. 1
    eps_phi: float  # [rad]
    eps_theta: float  # [rad]
    step_size: float  # α of the real-time phase projection
    max_iters: int
    rho_min: float  # [m]
    progress_margin: float = 0.0  # [-] share of the move the arm may lead the rotor by (0: off)
    stall_timeout: int = 20  # [cycles] rotor still this long (across goals): Alg. 1's k_min progress again

    def __post_init__(self) -> None:
        check_fields(self, PBKS_BOUNDS)


@dataclass(frozen=True)
class GainSet:
    """One algorithm's PID gains (SI): Eq. (11) arm gains (6,) per task axis [-], Eq. (13) PRA gains
    [Pa/rad]. The paper publishes none; the ``paper`` algorithm has its own, tuned for its unbounded
    steps (``paper.arm`` / ``paper.pra`` of the control model file)."""

    arm_kp: np.ndarray
    arm_ki: np.ndarray
    arm_kd: np.ndarray
    pra_kp: float
    pra_ki: float
    pra_kd: float

    def __post_init__(self) -> None:
        for name in ARM_GAINS:
            if np.shape(getattr(self, name)) != (6,):
                raise InputError(f"gain '{name}' must have shape (6,), got {np.shape(getattr(self, name))}")
        check_fields(self, {k: CONTROL_BOUNDS[k] for k in PID_GAINS})


@dataclass(frozen=True)
class ControlParams:
    """Everything the four presets share: period, iteration settings, PBKS, gains (SI)."""

    period: float  # [s]
    estimation: IterativeSettings
    ik: IterativeSettings
    rotation_weight: float  # [m/rad] orientation weight in bounded IK
    ik_regularization: float
    pbks: PBKSSettings
    arm_kp: np.ndarray  # (6,) Eq. (11)
    arm_ki: np.ndarray
    arm_kd: np.ndarray
    arm_max_step_pos: float  # [m] per cycle
    arm_max_step_rot: float  # [rad] per cycle
    pra_kp: float  # [Pa/rad] Eq. (13)
    pra_ki: float
    pra_kd: float
    pra_friction_ff: float  # [N·m] friction feed-forward (0: off), beyond the paper
    pra_friction_band: float  # [rad] error over which the feed-forward fades in (tanh)
    pra_handoff: float  # [rad] PRA goal increments below this are handed to the arm (0: off)
    pra_slip_threshold: float  # [rad] per-cycle motion that counts as breaking free (0: off)
    pra_slip_lookahead: float  # [cycles] release only if the reference is this few cycles away
    arm_rate_ff: float = 0.0  # [-] gain of a moving arm reference's increment fed forward (0: off)
    arm_deadband_pos: float = 0.0  # [m] position error the arm PID does not act on (0: off)
    arm_deadband_rot: float = 0.0  # [rad] orientation error the arm PID does not act on (0: off)
    pra_rate_ff: float = 0.0  # [N·m] kinetic friction fed forward along a moving goal (0: off)
    pra_rate_band: float = np.radians(1.0)  # [rad/s] goal rate over which it fades in (tanh)
    pra_rate_smoothing: float = 10.0  # [cycles] low-pass of the goal rate
    pra_goal_lead: float = 0.0  # [-] share of θ_g − θ_d the rotor leads by while the goal moves (0: off)
    pra_kick: float = 0.0  # [N·m] breakaway torque sent to a rotor stuck far from θ_d (0: off)
    pra_kick_min_error: float = np.radians(2.0)  # [rad] no kick closer to θ_d than this
    pra_kick_window: float = 3.0  # [cycles] stuck: moved less than the slip threshold over this many
    pra_kick_once_per_goal: float = 0.0  # [0/1] 1: only the first breakaway after a new goal is kicked
    pra_slip_arrival: float = 0.0  # [rad] slip release against θ_g until the rotor first came this close (0: off)
    pra_handoff_arrival: float = 0.0  # [rad] no hand-off until a new goal's rotor first came this close to θ_g (0: off)
    pra_handoff_rate: float = 0.0  # [rad/s] least roll the arm must close per second of a hand-off, else the PRA takes it back (0: off)
    pra_handoff_window: float = 2.0  # [s] over which that progress is measured
    pra_handoff_bending: float = 0.0  # [0/1] 1: while handed off, the arm step bends the roll (torsion columns of Eq. 11 zeroed)
    pra_handoff_resume: float = 0.0  # [0/1] 1: the hand-off resumes once a time-indexed goal has held still for a window
    paper_estimation: IterativeSettings | None = None  # the paper algorithm's (None: ``estimation``)
    paper_ik: IterativeSettings | None = None  # the paper algorithm's (None: ``ik``)
    paper_gains: GainSet | None = None  # the paper algorithm's PID gains (None: the ones above)
    # [m] the paper algorithm's pseudoinverses weigh d1, d2 in units of this length (1 m: W = I)
    paper_pinv_length_scale: float = 1.0
    source: str = ""

    def __post_init__(self) -> None:
        for name in ARM_GAINS:
            if np.shape(getattr(self, name)) != (6,):
                raise InputError(f"parameter '{name}' must have shape (6,), got {np.shape(getattr(self, name))}")
        check_fields(self, CONTROL_BOUNDS)
        for name, section in (("estimation", IterativeSettings), ("ik", IterativeSettings), ("pbks", PBKSSettings)):
            if not isinstance(getattr(self, name), section):
                raise InputError(f"parameter '{name}' must be a {section.__name__}")
        for name in ("paper_estimation", "paper_ik"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), IterativeSettings):
                raise InputError(f"parameter '{name}' must be an IterativeSettings or None")
        if self.paper_gains is not None and not isinstance(self.paper_gains, GainSet):
            raise InputError("parameter 'paper_gains' must be a GainSet or None")

    def gains(self, algorithm: str = "qpsoft") -> GainSet:
        """The PID gains ``algorithm`` runs with (``"paper"``: its own section when there is one)."""
        if algorithm == "paper" and self.paper_gains is not None:
            return self.paper_gains
        return GainSet(*(getattr(self, name) for name in PID_GAINS))

    def for_algorithm(self, algorithm: str) -> "ControlParams":
        """These settings with the PID gains of ``algorithm`` in the gain fields the stages read
        (``"qpsoft"``: unchanged; ``"paper"``: also PBKS without the rotor-bounded arm progress)."""
        if algorithm != "paper":
            return self
        # Alg. 1 as published: no rotor-bounded arm progress (an aid of the qpsoft algorithm)
        pbks = replace(self.pbks, progress_margin=0.0) if self.pbks.progress_margin else self.pbks
        if self.paper_gains is None:
            return self if pbks is self.pbks else replace(self, pbks=pbks)
        g = self.paper_gains
        return replace(self, pbks=pbks, **{name: getattr(g, name) for name in PID_GAINS})

    def iteration_settings(self, algorithm: str) -> tuple[IterativeSettings, IterativeSettings]:
        """(estimation, global IK) settings of ``algorithm`` (``"paper"``: the small-step ones)."""
        if algorithm == "paper":
            return self.paper_estimation or self.estimation, self.paper_ik or self.ik
        return self.estimation, self.ik

    def pinv_length_scale(self, algorithm: str) -> float:
        """[m] the unit of the prismatic coordinates in ``algorithm``'s pseudoinverse steps (the paper
        leaves the metric of q open; ``"qpsoft"``: 1 m, its bounded steps have their own weights)."""
        return self.paper_pinv_length_scale if algorithm == "paper" else 1.0


def _iterative(r: ModelReader, key: str) -> IterativeSettings:
    b = ITERATIVE_BOUNDS
    return IterativeSettings(
        step_size=r.si(f"{key}.step_size", b["step_size"]),
        tol_pos=r.si(f"{key}.tol_pos_mm", b["tol_pos"], _mm),
        tol_rot=r.si(f"{key}.tol_rot_deg", b["tol_rot"], np.radians),
        max_iters=int(r.si(f"{key}.max_iters", b["max_iters"])),
        damping=r.si(f"{key}.damping", b["damping"]),
    )


def _paper_iterative(r: ModelReader, key: str, base: IterativeSettings) -> IterativeSettings:
    """The paper algorithm's α and budget under ``paper.<key>``, the thresholds of ``base``."""
    b = ITERATIVE_BOUNDS
    return replace(base, step_size=r.si(f"paper.{key}.step_size", b["step_size"]),
                   max_iters=int(r.si(f"paper.{key}.max_iters", b["max_iters"])))


def _gains(r: ModelReader, prefix: str) -> GainSet:
    """Eq. (11) and (13) gains under ``<prefix>arm`` / ``<prefix>pra`` (PRA gains in MPa/rad)."""
    b = CONTROL_BOUNDS
    return GainSet(
        arm_kp=r.si(f"{prefix}arm.kp", b["arm_kp"], np.asarray, (6,)),
        arm_ki=r.si(f"{prefix}arm.ki", b["arm_ki"], np.asarray, (6,)),
        arm_kd=r.si(f"{prefix}arm.kd", b["arm_kd"], np.asarray, (6,)),
        pra_kp=r.si(f"{prefix}pra.kp", b["pra_kp"], _mpa),
        pra_ki=r.si(f"{prefix}pra.ki", b["pra_ki"], _mpa),
        pra_kd=r.si(f"{prefix}pra.kd", b["pra_kd"], _mpa),
    )


def _pbks(r: ModelReader) -> PBKSSettings:
    b = PBKS_BOUNDS
    return PBKSSettings(
        k_min=r.si("pbks.k_min", b["k_min"]),
        eps_phi=r.si("pbks.eps_phi_deg", b["eps_phi"], np.radians),
        eps_theta=r.si("pbks.eps_theta_deg", b["eps_theta"], np.radians),
        step_size=r.si("pbks.step_size", b["step_size"]),
        max_iters=int(r.si("pbks.max_iters", b["max_iters"])),
        rho_min=r.si("pbks.rho_min_mm", b["rho_min"], _mm),
        progress_margin=r.si("pbks.progress_margin", b["progress_margin"]),
        stall_timeout=int(r.si("pbks.stall_timeout_cycles", b["stall_timeout"])),
    )


def load_control_params(path: str | Path | None = None) -> ControlParams:
    """Load the controller settings (``None``: the packaged ``models/hpn_control.yaml``).

    Each value is checked against the bounds tables after conversion to SI: ModelFileError naming
    the file and the key.
    """
    path = Path(path) if path is not None else model_path("hpn_control.yaml")
    r = ModelReader(path)
    b = CONTROL_BOUNDS
    estimation, ik = _iterative(r, "estimation"), _iterative(r, "global_ik")
    g = _gains(r, "")
    return ControlParams(
        period=r.si("period_s", b["period"]),
        estimation=estimation,
        ik=ik,
        rotation_weight=r.si("global_ik.rotation_weight_m_per_rad", b["rotation_weight"]),
        ik_regularization=r.si("global_ik.regularization", b["ik_regularization"]),
        pbks=_pbks(r),
        arm_kp=g.arm_kp,
        arm_ki=g.arm_ki,
        arm_kd=g.arm_kd,
        arm_max_step_pos=r.si("arm.max_step_mm", b["arm_max_step_pos"], _mm),
        arm_max_step_rot=r.si("arm.max_step_deg", b["arm_max_step_rot"], np.radians),
        pra_kp=g.pra_kp,
        pra_ki=g.pra_ki,
        pra_kd=g.pra_kd,
        pra_friction_ff=r.si("pra.friction_feedforward_Nm", b["pra_friction_ff"]),
        pra_friction_band=r.si("pra.friction_band_deg", b["pra_friction_band"], np.radians),
        pra_handoff=r.si("pra.handoff_deg", b["pra_handoff"], np.radians),
        pra_slip_threshold=r.si("pra.slip_release_threshold_deg", b["pra_slip_threshold"], np.radians),
        pra_slip_lookahead=r.si("pra.slip_release_lookahead_cycles", b["pra_slip_lookahead"]),
        arm_rate_ff=r.si("arm.rate_feedforward", b["arm_rate_ff"]),
        arm_deadband_pos=r.si("arm.deadband_mm", b["arm_deadband_pos"], _mm),
        arm_deadband_rot=r.si("arm.deadband_deg", b["arm_deadband_rot"], np.radians),
        pra_rate_ff=r.si("pra.rate_feedforward_Nm", b["pra_rate_ff"]),
        pra_rate_band=r.si("pra.rate_band_deg_s", b["pra_rate_band"], np.radians),
        pra_rate_smoothing=r.si("pra.rate_smoothing_cycles", b["pra_rate_smoothing"]),
        pra_goal_lead=r.si("pra.moving_goal_lead", b["pra_goal_lead"]),
        pra_kick=r.si("pra.breakaway_kick_Nm", b["pra_kick"]),
        pra_kick_min_error=r.si("pra.breakaway_min_error_deg", b["pra_kick_min_error"], np.radians),
        pra_kick_window=r.si("pra.breakaway_window_cycles", b["pra_kick_window"]),
        pra_kick_once_per_goal=r.si("pra.breakaway_once_per_goal", b["pra_kick_once_per_goal"]),
        pra_slip_arrival=r.si("pra.slip_release_arrival_deg", b["pra_slip_arrival"], np.radians),
        pra_handoff_arrival=r.si("pra.handoff_arrival_deg", b["pra_handoff_arrival"], np.radians),
        pra_handoff_rate=r.si("pra.handoff_rate_deg_s", b["pra_handoff_rate"], np.radians),
        pra_handoff_window=r.si("pra.handoff_window_s", b["pra_handoff_window"]),
        pra_handoff_bending=r.si("pra.handoff_bending", b["pra_handoff_bending"]),
        pra_handoff_resume=r.si("pra.handoff_resume_after_motion", b["pra_handoff_resume"]),
        paper_estimation=_paper_iterative(r, "estimation", estimation),
        paper_ik=_paper_iterative(r, "global_ik", ik),
        paper_gains=_gains(r, "paper."),
        paper_pinv_length_scale=r.si("paper.pinv_length_scale_m", b["paper_pinv_length_scale"]),
        source=str(path),
    )
