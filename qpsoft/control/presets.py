"""Presets: which variant of each controller stage runs, with which settings, as plain data.

A :class:`Preset` names the model variant (torsion-aware or not), the Jacobian source and one spec
per stage: :class:`EstimationSpec`, :class:`GlobalIKSpec` (``None``: no global IK),
:class:`SyncSpec`, :class:`ArmSpec` and :class:`PRASpec`. It is validated when built, so an
impossible combination (no global IK but PBKS, a PRA hand-off without global IK) fails at once with
:class:`~qpsoft.errors.InputError`. The four Table II configurations are entries of
:data:`PRESETS`; a fifth is one more entry (or a :class:`Preset` handed to the controller).

Every spec has a ``paper()`` form, Sec. IV of seed 000 as published; :meth:`Preset.as_paper` (or
``get_preset(name, algorithm="paper")``) turns a whole preset into the paper's algorithm.
:class:`SolverConfig` is the user-facing knob set applied onto a preset's stages
(:meth:`SolverConfig.configure`). Every solver is spelled ``pinv``, ``qp:<solver>`` or
``nlp:<solver>``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import InputError
from ..solvers.method import split_method

ALGORITHMS = ("qpsoft", "paper")
SYNC_VARIANTS = ("pbks", "pass_through", "incremental")
PBKS_MODES = ("realtime", "exact")
JACOBIANS = ("analytic", "fd")
IK_LIMITS = ("actuation", "model")


def check_method(method: str, kinds: tuple[str, ...], what: str) -> str:
    """Syntax check of a solver spelling (``pinv`` | ``qp:<solver>`` | ``nlp:<solver>``) for ``what``.

    Whether the solver is installed is checked when the stage is built."""
    split_method(method, kinds, what)
    return method


def check_choice(value: str, choices: tuple[str, ...], what: str) -> str:
    """``value`` if it is one of ``choices``; otherwise an :class:`InputError` naming ``what``."""
    if value not in choices:
        raise InputError(f"{what} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _check_step_size(step_size: float | None, what: str) -> None:
    if step_size is not None and not 0.0 < step_size <= 1.0:
        raise InputError(f"{what} step size α must be in (0, 1], got {step_size}")


@dataclass(frozen=True)
class EstimationSpec:
    """State estimation (IV-B.1): small-step pseudoinverse iteration from q0 (cold) or warm-started.

    Attributes:
        warm_start: start from the previous estimate (beyond the paper; a failed warm start falls
            back to the cold start).
        step_size: α [-] (``None``: the model file's).
    """

    warm_start: bool = False
    step_size: float | None = None

    def __post_init__(self) -> None:
        _check_step_size(self.step_size, "estimation")

    @classmethod
    def paper(cls) -> "EstimationSpec":
        """IV-B.1 as published: every cycle from the vertical q0, with the small step α and the
        iteration budget of the settings' ``paper`` section."""
        return cls(warm_start=False)


@dataclass(frozen=True)
class GlobalIKSpec:
    """Global IK (IV-A.1, Eq. 9), reinitialised from q_n every cycle.

    Attributes:
        plan: once per new goal, a constraint-aware multi-start goal configuration
            (:func:`~qpsoft.control.planning.plan_target`) is the per-cycle IK's second seed
            (its actuated coordinates, torsion from q_n) whenever the start from q_n does not
            converge, and an unreachable goal is replaced by the nearest reachable pose (beyond the
            paper, whose IK starts from q_n only).
        method: ``"pinv"`` (paper), ``"qp:<solver>"`` or ``"nlp:<solver>"``.
        limits: bounded-form limits, ``"actuation"`` (pressure headroom from the applied pressures,
            with the model limits as second opinion) or ``"model"`` (the model's absolute limits).
        warm_start: start from the previous cycle's q_g instead of q_n (beyond the paper).
        step_size: α [-] (``None``: the model file's).
    """

    method: str = "qp:daqp"
    limits: str = "actuation"
    warm_start: bool = False
    step_size: float | None = None
    plan: bool = True

    def __post_init__(self) -> None:
        check_method(self.method, ("pinv", "qp", "nlp"), "global IK")
        check_choice(self.limits, IK_LIMITS, "ik_limits")
        _check_step_size(self.step_size, "global IK")

    @classmethod
    def paper(cls) -> "GlobalIKSpec":
        """IV-A.1 as published: small-step pseudoinverse from q_n every cycle (α and budget of the
        settings' ``paper`` section), no goal planning."""
        return cls(method="pinv", warm_start=False, plan=False)


@dataclass(frozen=True)
class SyncSpec:
    """How the references q_d, θ_d follow from the goal.

    Attributes:
        variant: ``"pbks"`` (Alg. 1), ``"pass_through"`` (q_d = q_g, θ_d = θ_g) or
            ``"incremental"`` (no global IK: the 6-D goal error through J_c incl. θ_rot).
        mode: PBKS step 5 reading, ``"realtime"`` (the paper's) or ``"exact"``.
        unwrap_phase: continuous phase across the −y cut (False: the paper's principal values).
        exact_solver: the exact reading's solver, ``""`` (Newton projection on Φ(q) = φ_d) or
            ``"nlp:<solver>"`` (a CasADi NLP with the configuration bounds).
    """

    variant: str = "pbks"
    mode: str = "realtime"
    unwrap_phase: bool = True
    exact_solver: str = ""

    def __post_init__(self) -> None:
        check_choice(self.variant, SYNC_VARIANTS, "synchronizer variant")
        check_choice(self.mode, PBKS_MODES, "PBKS mode")
        if self.exact_solver:
            if self.mode != "exact":
                raise InputError(f"a PBKS solver ('{self.exact_solver}') is only used by the 'exact' mode")
            check_method(self.exact_solver, ("nlp",), "the exact PBKS reading")

    @classmethod
    def paper(cls, variant: str = "pbks") -> "SyncSpec":
        """Alg. 1 as published (real-time reading, principal-value phase), or ``variant`` with it."""
        return cls(variant=variant, mode="realtime", unwrap_phase=False)


@dataclass(frozen=True)
class ArmSpec:
    """Arm task step (Eq. 11) and pressure allocation (Eq. 12).

    Attributes:
        allocation: ``"pinv"`` (Eq. 12 as published) or ``"qp:<solver>"`` (bounded: J_a ΔP fitted to
            the torsion-aware configuration step Δq under the pressure polytope and rate bounds).
        limit_step: cap the task step per cycle (``arm.max_step_*`` of the settings), beyond the paper.
        rate_limit: scale a pseudoinverse ΔP to the valves' per-cycle slew (False: the paper's, the
            valves clip the pressures and slew as they can).
        rate_feedforward: while the goal moves (a time-indexed reference), add the arm reference's
            per-cycle motion to the task step (``arm.rate_feedforward`` of the settings), beyond the paper.
        deadband: the Eq. (11) PID acts on the task error less its dead-band (``arm.deadband_*`` of
            the settings), beyond the paper.
    """

    allocation: str = "qp:daqp"
    limit_step: bool = True
    rate_limit: bool = True
    rate_feedforward: bool = True
    deadband: bool = True

    def __post_init__(self) -> None:
        check_method(self.allocation, ("pinv", "qp"), "allocation")

    @classmethod
    def paper(cls) -> "ArmSpec":
        """Eq. (11)–(12) as published: pseudoinverse allocation, no task step cap, no rate scaling."""
        return cls(allocation="pinv", limit_step=False, rate_limit=False, rate_feedforward=False, deadband=False)


@dataclass(frozen=True)
class PRASpec:
    """PRA control (Eq. 13 PID, Eq. 14 allocation) and which stiction aid (beyond the paper) is on.

    Attributes:
        handoff: small PRA goal increments handed to the arm (needs global IK).
        slip_release: drop the stiction torque when the rotor breaks free toward θ_d.
        friction_feedforward: the seal friction added in the direction of the angle error.
        rate_feedforward: the kinetic friction added in the direction a moving goal's θ_g travels.
        breakaway_kick: the static friction sent at once to a rotor stuck far from θ_d.
    The aids' thresholds are settings (``pra.*`` of the control model file).
    """

    handoff: bool = True
    slip_release: bool = True
    friction_feedforward: bool = True
    rate_feedforward: bool = True
    breakaway_kick: bool = True

    @classmethod
    def paper(cls) -> "PRASpec":
        """Eq. (13)–(14) as published: no stiction aid."""
        return cls(handoff=False, slip_release=False, friction_feedforward=False, rate_feedforward=False,
                   breakaway_kick=False)


@dataclass(frozen=True)
class Preset:
    """One control configuration: the model variant and one spec per stage (see the module doc).

    Attributes:
        name: registry key.
        description: one line for tables and logs.
        torsion: torsion-aware model (False: the torsion coordinates removed everywhere).
        jacobian: ``"analytic"`` (compiled CasADi) or ``"fd"`` (the paper's finite differences).
        global_ik: the global IK stage, or ``None`` for none (only with the ``incremental`` sync).
        algorithm: ``"qpsoft"`` or ``"paper"`` (set by :meth:`as_paper`), reported by experiments.
    """

    name: str
    description: str = ""
    torsion: bool = True
    jacobian: str = "analytic"
    estimation: EstimationSpec = EstimationSpec()
    global_ik: GlobalIKSpec | None = GlobalIKSpec()
    sync: SyncSpec = SyncSpec()
    arm: ArmSpec = ArmSpec()
    pra: PRASpec = PRASpec()
    algorithm: str = "qpsoft"

    def __post_init__(self) -> None:
        check_choice(self.jacobian, JACOBIANS, "jacobian")
        check_choice(self.algorithm, ALGORITHMS, "algorithm")
        where = f"preset '{self.name}'"
        if self.global_ik is None and self.sync.variant != "incremental":
            raise InputError(f"{where}: no global IK but synchronizer '{self.sync.variant}', which needs the "
                             "global IK goal q_g; use global IK or the 'incremental' synchronizer")
        if self.global_ik is not None and self.sync.variant == "incremental":
            raise InputError(f"{where}: global IK with the 'incremental' synchronizer, which regulates the "
                             "goal pose directly and would ignore q_g; set global_ik=None or another "
                             "synchronizer")
        if self.global_ik is None and self.pra.handoff:
            raise InputError(f"{where}: the PRA hand-off re-solves global IK with θ_rot held, but there is "
                             "no global IK; set pra.handoff=False")

    def as_paper(self) -> "Preset":
        """The same structure (model variant, which synchronizer, global IK or not) with every stage
        in its ``paper`` form: Sec. IV of seed 000 as published (finite-difference Jacobians, small
        steps from q0 / q_n, Alg. 1 with principal-value phases, Eq. 11–12 two-step pseudoinverse
        allocation, Eq. 13–14 PID without stiction aids)."""
        return replace(self, jacobian="fd", estimation=EstimationSpec.paper(),
                       global_ik=None if self.global_ik is None else GlobalIKSpec.paper(),
                       sync=SyncSpec.paper(self.sync.variant), arm=ArmSpec.paper(),
                       pra=PRASpec.paper(),
                       algorithm="paper")


_INCREMENTAL_PRA = PRASpec(handoff=False)  # no global IK to hand off to

PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("full", "torsion-aware estimation, global IK, PBKS, task-space arm + PRA PID"),
    Preset("no_pbks", "as full, but q_d = q_g and θ_d = θ_g (no synchronisation)",
           sync=SyncSpec("pass_through")),
    Preset("torsion_free", "as full, with the torsion coordinates removed", torsion=False),
    Preset("incremental", "torsion-aware incremental control on the 6-D goal error through J_c incl. θ_rot",
           global_ik=None, sync=SyncSpec("incremental"), pra=_INCREMENTAL_PRA),
)}


def get_preset(name: str | Preset, algorithm: str = "qpsoft") -> Preset:
    """The registered preset ``name`` (or the given preset), as ``algorithm`` (``"qpsoft"``: as
    registered; ``"paper"``: every stage in its paper form)."""
    check_choice(algorithm, ALGORITHMS, "algorithm")
    if isinstance(name, Preset):
        preset = name
    elif name in PRESETS:
        preset = PRESETS[name]
    else:
        raise InputError(f"unknown preset '{name}'; choose one of {', '.join(PRESETS)}")
    return preset.as_paper() if algorithm == "paper" else preset


@dataclass(frozen=True)
class SolverConfig:
    """How each optimisation step is computed, applied onto a preset's stages by :meth:`configure`.

    The default is the bounded QP form of each step (configuration and pressure limits hold at every
    iterate); :meth:`paper_faithful` swaps in the paper's solvers only (the stiction aids, goal
    planning and the model file's iteration budget stay): the paper's algorithm is
    ``get_preset(name, algorithm="paper")`` (``--algorithm paper``).

    Attributes:
        ik: global IK method, ``"pinv"`` (paper), ``"qp:<solver>"`` or ``"nlp:<solver>"``.
        allocation: arm pressure allocation, ``"pinv"`` (paper) or ``"qp:<solver>"``.
        jacobian: ``"analytic"`` (compiled CasADi) or ``"fd"`` (the paper's finite differences).
        estimation_warm_start: start estimation from the previous estimate instead of the vertical q0.
        step_size: overrides α of estimation and global IK (the paper's small step, e.g. 0.1).
        pbks_mode: ``"realtime"`` (paper's reading) or ``"exact"`` (with an ``nlp:`` IK, its solver).
        unwrap_phase: continuous phase across the −y cut (False: the paper's principal values).
        ik_limits: bounded IK limits, ``"actuation"`` or ``"model"`` (see :class:`GlobalIKSpec`).
        ik_warm_start: start global IK from the previous cycle's q_g instead of q_n.
    """

    ik: str = "qp:daqp"
    allocation: str = "qp:daqp"
    jacobian: str = "analytic"
    estimation_warm_start: bool = False
    step_size: float | None = None
    pbks_mode: str = "realtime"
    unwrap_phase: bool = True
    ik_limits: str = "actuation"
    ik_warm_start: bool = False

    @classmethod
    def paper_faithful(cls) -> "SolverConfig":
        """Finite-difference Jacobians and small-step pseudoinverse iterations from q0, as in Sec. IV."""
        return cls(ik="pinv", allocation="pinv", jacobian="fd", estimation_warm_start=False, step_size=0.1,
                   unwrap_phase=False)

    def configure(self, preset: Preset) -> Preset:
        """``preset`` with these solver settings on its stages (its structure and aids unchanged)."""
        ik = GlobalIKSpec(self.ik, self.ik_limits, self.ik_warm_start, self.step_size)
        exact_nlp = self.pbks_mode == "exact" and ik.method.startswith("nlp:")
        sync = replace(preset.sync, mode=self.pbks_mode, unwrap_phase=self.unwrap_phase,
                       exact_solver=ik.method if exact_nlp else "")
        if preset.global_ik is not None:
            ik = replace(ik, plan=preset.global_ik.plan)
        return replace(preset, jacobian=self.jacobian, estimation=EstimationSpec(self.estimation_warm_start,
                                                                                 self.step_size),
                       global_ik=ik if preset.global_ik is not None else None, sync=sync,
                       arm=replace(preset.arm, allocation=self.allocation))
