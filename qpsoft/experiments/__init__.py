"""The reproduced experiments of both systems, one module per table or figure.

System S (seed 000, the soft arm): :mod:`.table2` (Table II and Fig. 7(b)), :mod:`.fig5_identification`
(Fig. 5, the actuation Jacobian), :mod:`.fig8` (one target, repeated), :mod:`.fig9_roll` (the 180° roll),
:mod:`.fig10_blocked_torque` (blocked-output torque), :mod:`.fig11_tasks` (door, lightbulb, pouring);
:mod:`.roll` holds the roll tracker Fig. 9–11 share and :mod:`.metrics` the Table II metrics.

System A (seed 001, the aerial manipulator): :mod:`.aerial_disturbance` (Fig. 4–5), :mod:`.aerial_cube`
(Fig. 6–7), :mod:`.aerial_chirp` (Fig. 9), :mod:`.aerial_model_validation` (Table I), :mod:`.aerial_design`
(Sec. IV-B.1); :mod:`.trajectories` holds their references and :mod:`.aerial_sim` the closed loop.

Shared: :mod:`.common` (the protocol-config base :class:`ProtocolConfig`, the initial pose, settled starts,
the reproducible process pool), :mod:`.output` (the one writer: CSV, JSON, Markdown beside the paper, PNG)
and :mod:`.cli_args` (the command line of every ``experiments/`` script and ``qpsoft table2``).

Each experiment module has a config (extending :class:`ProtocolConfig`), ``run_*`` (the protocol),
``*_report`` (what it writes, as a :class:`Report` for :func:`write_report`) and ``COMMAND`` (its command line). Each module is
imported when one of its names is first used.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name → module that defines it.
_LAZY = {
    "Table2Config": "table2", "run_table2": "table2", "table2_report": "table2",
    "IdentificationConfig": "fig5_identification", "run_fig5": "fig5_identification", "fig5_report": "fig5_identification",
    "Fig8Config": "fig8", "run_fig8": "fig8", "fig8_report": "fig8",
    "RollConfig": "fig9_roll", "run_fig9": "fig9_roll", "fig9_report": "fig9_roll",
    "BlockedConfig": "fig10_blocked_torque", "run_fig10": "fig10_blocked_torque", "fig10_report": "fig10_blocked_torque",
    "TaskConfig": "fig11_tasks", "run_tasks": "fig11_tasks", "tasks_report": "fig11_tasks",
    "DisturbanceConfig": "aerial_disturbance", "run_disturbance": "aerial_disturbance",
    "disturbance_report": "aerial_disturbance",
    "CubeConfig": "aerial_cube", "run_cube": "aerial_cube", "cube_report": "aerial_cube",
    "ChirpConfig": "aerial_chirp", "run_chirp": "aerial_chirp", "chirp_report": "aerial_chirp",
    "ValidationConfig": "aerial_model_validation", "run_model_validation": "aerial_model_validation",
    "table1_report": "aerial_model_validation",
    "DesignConfig": "aerial_design", "run_design_optimization": "aerial_design",
    "design_report": "aerial_design",
    "SimResult": "aerial_sim", "simulate": "aerial_sim",
    "CubeTrajectory": "trajectories", "ChirpTrajectory": "trajectories", "min_jerk": "trajectories",
    "run_command": "cli_args", "ExperimentCommand": "cli_args",
    "ProtocolConfig": "common", "SoftArmProtocol": "common", "AerialProtocol": "common", "INITIAL_POSE": "common",
    "InitialState": "common", "Report": "output", "Table": "output", "Plot": "output", "write_report": "output",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
