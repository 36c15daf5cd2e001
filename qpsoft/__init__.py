"""qpsoft: optimization-based (QP/NLP) control of manipulators on a moving base.

System S (seed 000): a pneumatic soft arm on a rotary base — :class:`HPNArm`,
:class:`SoftArmController`, :func:`make_plant`. System A (seed 001): a delta arm on an
omnidirectional tilt-rotor — :class:`Delta`, :class:`Omav`, :class:`ArmDynamics`, :class:`AerialPlant`.
Submodules: ``lie`` (SO(3)/SE(3), pose_error), ``solvers`` (QP/NLP layer), ``robots``, ``control``,
``sim`` (the simulated plants), ``experiments`` (protocols, metrics, tables).
"""

from __future__ import annotations

from typing import Any

from .errors import (
    InputError,
    ModelFileError,
    NoSolutionFound,
    NotARotationError,
    QpsoftError,
    SingularConfigurationError,
    UnknownSolverError,
    UnreachableError,
)

__version__ = "0.1.0"

# Heavy submodules (CasADi builds, Pinocchio) load on first use of their names.
_LAZY = {
    "HPNArm": ("qpsoft.robots.hpn", "HPNArm"),
    "HPNParams": ("qpsoft.robots.hpn", "HPNParams"),
    "load_hpn_params": ("qpsoft.robots.hpn", "load_hpn_params"),
    "HPNPinocchio": ("qpsoft.robots.hpn_pinocchio", "HPNPinocchio"),
    "SoftArmController": ("qpsoft.control.controller", "SoftArmController"),
    "SolverConfig": ("qpsoft.control.controller", "SolverConfig"),
    "PRESETS": ("qpsoft.control.controller", "PRESETS"),
    "run_closed_loop": ("qpsoft.control.runner", "run_closed_loop"),
    "plan_target": ("qpsoft.control.planning", "plan_target"),
    "plan_roll": ("qpsoft.control.planning", "plan_roll"),
    "make_plant": ("qpsoft.sim.hpn_plant", "make_plant"),
    "HPNPlant": ("qpsoft.sim.hpn_plant", "HPNPlant"),
    "NominalHPNPlant": ("qpsoft.sim.hpn_plant", "NominalHPNPlant"),
    "Measurement": ("qpsoft.sim.interface", "Measurement"),
    "PlantTruth": ("qpsoft.sim.interface", "PlantTruth"),
    "SoftArmPlant": ("qpsoft.sim.interface", "SoftArmPlant"),
    "sample_workspace": ("qpsoft.sim.workspace", "sample_workspace"),
    "Delta": ("qpsoft.robots.delta", "Delta"),
    "DeltaMount": ("qpsoft.robots.delta", "DeltaMount"),
    "ChainUnreachableError": ("qpsoft.robots.delta", "ChainUnreachableError"),
    "Omav": ("qpsoft.robots.omav", "Omav"),
    "OmavParams": ("qpsoft.robots.omav", "OmavParams"),
    "ArmDynamics": ("qpsoft.robots.aerial_dynamics", "ArmDynamics"),
    "AerialPlant": ("qpsoft.sim.aerial_plant", "AerialPlant"),
    "AerialController": ("qpsoft.control.aerial", "AerialController"),
    "AerialControlParams": ("qpsoft.control.aerial", "AerialControlParams"),
    "AerialReference": ("qpsoft.control.aerial", "AerialReference"),
    "QPProblem": ("qpsoft.solvers", "QPProblem"),
    "solve_qp": ("qpsoft.solvers", "solve_qp"),
    "WarmOSQP": ("qpsoft.solvers", "WarmOSQP"),
    "NLPSolver": ("qpsoft.solvers", "NLPSolver"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'qpsoft' has no attribute {name!r}")


__all__ = [
    "InputError",
    "ModelFileError",
    "NoSolutionFound",
    "NotARotationError",
    "QpsoftError",
    "SingularConfigurationError",
    "UnknownSolverError",
    "UnreachableError",
    "__version__",
    *_LAZY,
]
