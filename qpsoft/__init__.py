"""qpsoft: optimization-based (QP/NLP) control of manipulators on a moving base.

System S (seed 000): a pneumatic soft arm on a rotary base — :class:`HPNArm`,
:class:`SoftArmController`, :func:`make_plant`. System A (seed 001): a delta arm on an
omnidirectional tilt-rotor — :class:`Delta`, :class:`Omav`, :class:`ArmDynamics`, :class:`AerialPlant`,
:class:`AerialController`.

Subpackages and modules, lowest layer first (tests/test_layering.py enforces it): ``errors``,
``params`` (tagged model files, :func:`model_path`), ``compiled`` (the one CasADi compile path),
``lie`` (SO(3)/SE(3), pose_error), ``interface`` (measurement and command types, plant and
controller protocols of both systems); ``robots`` (kinematics and dynamics of both systems);
``solvers`` (the QP/NLP layer); ``control`` (the controllers); ``sim`` (the simulated plants,
beside ``solvers``/``control``: it uses ``robots`` only); ``experiments`` (protocols, metrics,
tables and figures) and ``cli`` (the ``qpsoft`` command).

The errors load with the package; every other name loads its module on first use (CasADi builds,
Pinocchio and the QP solvers are slow to import).
"""

from __future__ import annotations

import importlib
from typing import Any

from .errors import (
    ChainUnreachableError,
    EquilibriumError,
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

_EXPORTS = {
    "qpsoft.params": ("ModelReader", "model_path", "models_dir"),
    "qpsoft.interface": ("Measurement", "PlantTruth", "PressureCommand", "AerialCommand", "AerialMeasurement",
                         "Plant", "Controller", "SoftArmPlant"),
    "qpsoft.robots.hpn": ("HPNArm", "HPNParams", "load_hpn_params"),
    "qpsoft.robots.hpn_pinocchio": ("HPNPinocchio",),
    "qpsoft.robots.delta": ("Delta", "DeltaMount"),
    "qpsoft.robots.omav": ("Omav", "OmavParams"),
    "qpsoft.robots.aerial_dynamics": ("ArmDynamics",),
    "qpsoft.solvers": ("QPProblem", "solve_qp", "WarmOSQP", "NLPSolver"),
    "qpsoft.control.controller": ("SoftArmController",),
    "qpsoft.control.presets": ("Preset", "PRESETS", "get_preset", "SolverConfig"),
    "qpsoft.control.runner": ("run_closed_loop", "run_cycles"),
    "qpsoft.control.planning": ("plan_target", "plan_roll"),
    "qpsoft.control.aerial": ("AerialController", "AerialControlParams", "AerialReference"),
    "qpsoft.sim.hpn_plant": ("make_plant", "HPNPlant", "NominalHPNPlant"),
    "qpsoft.sim.workspace": ("sample_workspace",),
    "qpsoft.sim.aerial_plant": ("AerialPlant",),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}


def __getattr__(name: str) -> Any:
    if name not in _MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_MODULE_OF[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "ChainUnreachableError",
    "EquilibriumError",
    "InputError",
    "ModelFileError",
    "NoSolutionFound",
    "NotARotationError",
    "QpsoftError",
    "SingularConfigurationError",
    "UnknownSolverError",
    "UnreachableError",
    "__version__",
    *_MODULE_OF,
]
