"""What the experiments share: the protocol-config base, System S's initial pose, arm, plants, settled
starts and reproducible process pool, and System A's controller helpers.

Every protocol config extends :class:`ProtocolConfig` (the seed, and the settings of a ``--quick``
smoke run); System S configs extend :class:`SoftArmProtocol` (plant, solvers, settling time), System A
configs :class:`AerialProtocol` (control file; the seed defaults to the model file's).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, Self

import numpy as np

from .. import lie
from ..control.aerial import AerialController
from ..control.controller import SoftArmController, SolverConfig
from ..control.params import ControlParams, load_control_params
from ..control.presets import ALGORITHMS, JACOBIANS, check_choice, get_preset
from ..control.stages import load_gate_settings
from ..control.runner import run_closed_loop
from ..errors import InputError, QpsoftError
from ..params import ModelReader, model_path
from ..robots.hpn import HPNArm, load_hpn_params
from .progress import progress_bar

#: Common initial pose of the System S protocols (seed 000, Sec. V-A), user units [mm, deg]: the
#: ``initial_pose`` of ``models/hpn_arm.yaml``.
INITIAL_POSE: tuple[float, ...] = tuple(float(v) for v in load_hpn_params().initial_user_pose)
#: System A's control file: controller settings and the ``experiments`` protocol constants.
AERIAL_CONTROL_FILE = "delta_omav_control.yaml"
#: Hover position [m] of the System A base at the start of every protocol (F_W).
P_B0 = np.array([0.0, 0.0, 1.5])
PLANTS = ("default", "nominal")


# ----------------------------------------------------------------------------- protocol configs
@dataclass(frozen=True)
class ProtocolConfig:
    """Settings every experiment has. ``seed`` is the base seed of every random number of a run
    (targets, noise); each trial offsets it. ``QUICK`` holds a subclass's ``--quick`` settings."""

    seed: int | None = 0

    QUICK: ClassVar[Mapping[str, Any]] = MappingProxyType({})

    def __post_init__(self) -> None:
        if self.seed is not None and (not isinstance(self.seed, (int, np.integer)) or self.seed < 0):
            raise InputError(f"seed must be a non-negative integer, got {self.seed!r}")

    @classmethod
    def quick(cls, **settings: Any) -> Self:
        """The smoke-run version of the protocol (``QUICK``), with ``settings`` on top."""
        return cls(**{**cls.QUICK, **settings})


@dataclass(frozen=True)
class SoftArmProtocol(ProtocolConfig):
    """System S settings: the plant (``"default"`` simulator or ``"nominal"`` model), the controller's
    ``algorithm`` (``"qpsoft"``: ours with ``solvers``; ``"paper"``: Sec. IV as published, which fixes
    every solver), and the time [s] the start state is regulated for.

    The start state of a protocol is established by our full framework whatever the algorithm under
    test (it prepares the plant, it is not measured)."""

    seed: int = 0
    plant: str = "default"
    solvers: SolverConfig = field(default_factory=SolverConfig)
    settle_s: float = 40.0
    algorithm: str = "qpsoft"
    paper_jacobian: str = "fd"  # the paper algorithm's J_c: "fd" (Sec. III-B) or "analytic" (same iterates)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.plant not in PLANTS:
            raise InputError(f"unknown plant '{self.plant}'; choose one of {PLANTS}")
        if not self.settle_s > 0:
            raise InputError(f"settle_s must be > 0 s, got {self.settle_s}")
        check_choice(self.algorithm, ALGORITHMS, "algorithm")
        check_choice(self.paper_jacobian, JACOBIANS, "paper_jacobian")
        if self.algorithm == "paper" and self.solvers != SolverConfig():
            raise InputError("algorithm 'paper' fixes every solver (Sec. IV); drop the solver options "
                             "(--ik, --allocation) or use algorithm 'qpsoft'")


@dataclass(frozen=True)
class AerialProtocol(ProtocolConfig):
    """System A settings: ``seed`` None takes the control file's ``experiments.seed``;
    ``control_path`` None the packaged control file."""

    seed: int | None = None
    control_path: str | None = None

    def reader(self) -> ModelReader:
        """The control file's reader (protocol constants under ``experiments``)."""
        return ModelReader(model_path(AERIAL_CONTROL_FILE) if self.control_path is None else self.control_path)

    def base_seed(self) -> int:
        return int(self.seed if self.seed is not None else self.reader().scalar("experiments.seed"))


def check_duration(duration_s: float | None) -> None:
    """A run length [s] that is None (the model file's) or > 0.

    Raises:
        InputError: it is not.
    """
    if duration_s is not None and not duration_s > 0:
        raise InputError(f"duration_s must be > 0 s, got {duration_s}")


# ----------------------------------------------------------------------------- System S
@dataclass(frozen=True)
class InitialState:
    """A settled plant state every trial of a protocol is reset to (pressures [Pa], angle [rad])."""

    arm_pressures: np.ndarray  # (16,) applied [Pa]
    pra_pressures: np.ndarray  # (2,)
    theta_rot: float  # [rad]
    arm_commands: np.ndarray
    pra_commands: np.ndarray
    error_mm: float
    error_deg: float
    rest_play: np.ndarray | None = None  # (n_seg, 4) the TPU memory the settle left (None: none)
    rest_creep: np.ndarray | None = None  # (n_seg, 4)

    @classmethod
    def of(cls, plant: Any, error_mm: float, error_deg: float) -> InitialState:
        """The state ``plant`` is in now: pressures, commands, PRA angle and its TPU memory."""
        tr, memory = plant.truth(), plant.rest_memory()
        play, creep = (None, None) if memory is None else memory
        return cls(tr.arm_pressures_Pa.copy(), tr.pra_pressures_Pa.copy(), float(tr.theta_rot),
                   tr.arm_commands_Pa.copy(), tr.pra_commands_Pa.copy(), error_mm, error_deg, play, creep)

    def reset(self, plant: Any) -> None:
        """Reset ``plant`` to this state, its TPU memory included (the same robot, where it settled)."""
        memory = None if self.rest_play is None else (self.rest_play, self.rest_creep)
        plant.reset(self.arm_pressures, self.pra_pressures, self.theta_rot, rest_memory=memory)


_ARM: dict[bool, HPNArm] = {}


def controller_arm(torsion: bool = True) -> HPNArm:
    """The controller's HPN model from the packaged file, torsion-aware or (``torsion`` False) its
    torsion-free variant (each built once per process)."""
    arm = _ARM.get(torsion)
    if arm is None:
        arm = _ARM[torsion] = HPNArm.from_yaml() if torsion else controller_arm().torsion_free()
    return arm


_SETTINGS: dict[str, tuple[Any, Any]] = {}


def _packaged_settings(name: str, loader: Callable[[], Any]) -> Any:
    """``loader()`` of the packaged file ``name`` (frozen settings), read once per process and again
    only when the file changes (size, modification time): every trial builds a controller."""
    st = model_path(name).stat()
    stamp = (st.st_size, st.st_mtime_ns)
    hit = _SETTINGS.get(loader.__qualname__)
    if hit is None or hit[0] != stamp:
        hit = _SETTINGS[loader.__qualname__] = (stamp, loader())
    return hit[1]


def check_solvers(solvers: SolverConfig) -> None:
    """Build a controller with ``solvers`` once, so an unknown solver is reported before any work.

    Raises:
        QpsoftError: a solver name is unknown or unavailable.
    """
    SoftArmController(controller_arm(), preset="full", solvers=solvers)


def seeded_plant(kind: str, seed: Any) -> Any:
    """A System S plant of ``kind`` whose generator is seeded with ``seed`` (an int or a sequence)."""
    from ..sim.hpn_plant import make_plant

    return make_plant(kind, seed=np.random.default_rng(seed))


def settle_at(T_goal: np.ndarray, seed: Any, settle_s: float = 40.0, plant: str = "default",
              solvers: SolverConfig | None = None, payload_kg: float = 0.0, tol_mm: float = 5.0,
              tol_deg: float = 2.0, params: ControlParams | None = None) -> InitialState:
    """Regulate the plant from the vented rest to ``T_goal`` with the full framework (with the payload
    [kg] attached; ``params``: its settings, default the packaged ones) for ``settle_s`` [s] and
    return the state every trial is reset to.

    Raises:
        InputError: the pose was not reached within ``tol_mm`` / ``tol_deg``.
    """
    p = seeded_plant(plant, seed)
    if payload_kg:
        p.set_payload(payload_kg)
    ctrl = SoftArmController(controller_arm(), preset="full", solvers=solvers, params=params)
    ctrl.reset()
    run_closed_loop(ctrl, p, T_goal, settle_s)
    tr = p.truth()
    mm, deg = lie.error_norms(lie.pose_error_unchecked(tr.T_world_ee, T_goal))
    if mm > tol_mm or deg > tol_deg:
        raise InputError(f"could not settle at {lie.pose_to_user(T_goal).round(1)} ({mm:.1f} mm, {deg:.2f} deg)")
    return InitialState.of(p, mm, deg)


def start_from(init: InitialState, plant: str, seed: Any, payload_kg: float = 0.0, preset: str = "full",
               solvers: SolverConfig | None = None, params: ControlParams | None = None,
               algorithm: str = "qpsoft", paper_jacobian: str = "fd") -> tuple[Any, SoftArmController]:
    """A fresh plant (noise ``seed``, payload [kg]) and controller (``params``: default settings;
    ``algorithm`` ``"paper"`` takes no ``solvers`` and uses ``paper_jacobian``), both reset to the
    settled ``init``."""
    p = seeded_plant(plant, seed)
    if payload_kg:
        p.set_payload(payload_kg)
    init.reset(p)
    # the packaged settings and models, read and built once per process (the controller would read
    # them again for every trial): the same objects, so the same controller
    params = params if params is not None else _packaged_settings("hpn_control.yaml", load_control_params)
    gate = _packaged_settings("hpn_control.yaml", load_gate_settings)
    arm = controller_arm(torsion=get_preset(preset, algorithm).torsion)
    ctrl = SoftArmController(arm, params=params, preset=preset, solvers=None if algorithm == "paper" else solvers,
                             algorithm=algorithm, gate=gate, jacobian=paper_jacobian if algorithm == "paper" else None)
    ctrl.reset(init.arm_commands, init.pra_commands)
    return p, ctrl


def warm_up() -> None:
    """Build, in this process, what every System S trial builds first: the controller's models
    (torsion-aware and torsion-free), the packaged settings, a default plant and a controller of each
    preset (their compiled functions loaded). A worker that runs this on start saves it from its first
    trials; the results do not depend on it."""
    from ..control.presets import PRESETS

    T0 = lie.pose_from_user(INITIAL_POSE)
    for preset in PRESETS:
        ctrl = SoftArmController(controller_arm(get_preset(preset).torsion), preset=preset,
                                 params=_packaged_settings("hpn_control.yaml", load_control_params),
                                 gate=_packaged_settings("hpn_control.yaml", load_gate_settings))
        ctrl.reset()
        try:  # two cycles from the vented rest: every stage's first call (a failure here is no result)
            run_closed_loop(ctrl, seeded_plant("default", 0), T0, 2 * ctrl.params.period)
        except QpsoftError:
            pass


def regulate(ctrl: SoftArmController, plant: Any, T_goal: np.ndarray,
             duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, Any]:
    """Regulate to ``T_goal`` for ``duration_s`` [s]: (t [s], position error [mm], orientation error
    [deg], the runner's trace); the series start at t = 0 with the error before the first cycle."""
    e0 = lie.error_norms(lie.pose_error_unchecked(plant.truth().T_world_ee, T_goal))
    tr = run_closed_loop(ctrl, plant, T_goal, duration_s)
    t = np.concatenate([[0.0], tr.t - tr.t[0] + ctrl.params.period])
    ep = np.concatenate([[e0[0]], tr.err_pos_mm])
    er = np.concatenate([[e0[1]], tr.err_rot_deg])
    return t, ep, er, tr


def _picklable(value: Any) -> bool:
    try:
        pickle.dumps(value)
    except Exception:  # whatever pickling raises for an object it cannot take
        return False
    return True


@dataclass(frozen=True)
class TypedErrors:
    """``fn`` for a worker process: a :class:`QpsoftError` whose attributes cannot be pickled (a
    NoSolutionFound carrying a compiled CasADi solver) is raised again as the same type with those
    attributes None, so that it reaches the caller typed instead of as a pickling error."""

    fn: Callable[[Any], Any]

    def __call__(self, task: Any) -> Any:
        try:
            return self.fn(task)
        except QpsoftError as exc:
            if _picklable(exc):
                raise
            clean = type(exc).__new__(type(exc), *(a if _picklable(a) else repr(a) for a in exc.args))
            clean.__dict__.update({k: v if _picklable(v) else None for k, v in exc.__dict__.items()})
            raise clean from None


def _worker_context() -> Any:
    """The multiprocessing context of :func:`parallel_map`'s workers: a fork server that has imported
    the experiments once (so a worker starts without re-importing them); spawn where the platform
    has no fork server."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([__name__])
    return ctx


def parallel_map(fn: Callable[[Any], Any], tasks: Sequence[Any], workers: int | None = None,
                 progress: bool = True, desc: str = "trials") -> list[Any]:
    """``[fn(t) for t in tasks]`` in a process pool (``workers``: default all cores, 1 = in process),
    in task order, with a progress bar. Every task carries its own seeds, so the result does not
    depend on the number of workers. A :class:`QpsoftError` raised by a task reaches the caller with
    its own type (its unpicklable attributes None), the worker's traceback as its cause.

    Raises:
        InputError: ``workers`` is not None or an integer >= 1.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1):
        raise InputError(f"workers must be an integer >= 1 (or None: all cores), got {workers!r}")
    workers = workers or os.cpu_count() or 1
    bar = progress_bar(len(tasks), progress, desc, "trial")
    out: list[Any] = []
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            out.append(fn(task))
            bar.update(1)
    else:
        # workers from a fork server, not forked from this process: a process that ran a Dask cluster
        # (Table II) keeps threads whose locks a plain fork copies held, and its children can die
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=_worker_context()) as pool:
            for res in pool.map(TypedErrors(fn), tasks, chunksize=1):
                out.append(res)
                bar.update(1)
    bar.close()
    return out


# ----------------------------------------------------------------------------- System A
def rms(x: np.ndarray) -> float:
    """Root mean square (NaN for an empty array)."""
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def aerial_controller(cfg: AerialProtocol, arm_mode: str, **overrides: Any) -> AerialController:
    """System A's controller of ``cfg``'s control file with ``arm_mode`` and field ``overrides``."""
    return AerialController.from_yaml(cfg.control_path, arm_mode=arm_mode, **overrides)


def ee_start_point(ctl: AerialController, p_B0: np.ndarray = P_B0, R_B0: np.ndarray | None = None) -> np.ndarray:
    """World position [m] of the arm's nominal point with the base at ``p_B0``, ``R_B0`` (level)."""
    R = np.eye(3) if R_B0 is None else R_B0
    m = ctl.mount
    return p_B0 + R @ (m.p_D + m.R_D @ ctl.params.nominal_point)
