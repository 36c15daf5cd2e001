"""Robot models of both systems: kinematics, statics and dynamics, built from the model files.

System S (seed 000): :class:`HPNArm` (``hpn``) — the 4-segment HPN soft arm on the rotary actuator
(FK, task Jacobian J_c of Eq. 7, phase Φ of Eq. 10) with its parameters :class:`HPNParams`
(``hpn_params``); its actuation — chamber pressures ↔ equivalent inputs, J_a of Eq. 8, the input
polytope and the :class:`ConfigLimits` they imply (``hpn_actuation``); :class:`HPNPinocchio` —
its Pinocchio twin and the URDF export (``hpn_pinocchio``).

System A (seed 001): :class:`Delta` — the delta arm's kinematics (Eq. 1–2; kernel in
``delta_geometry``, workspace and cube fit in ``delta_workspace``) and :class:`DeltaMount` (F_D in
F_B, Eq. 3–4 and 6, ``delta_floating``); :class:`Omav` — the tilt-rotor base and its static
allocation; :class:`ArmDynamics` — the coupling wrench δ of Eq. (9) and the servo torques.

Each name loads its module on first use (CasADi, Pinocchio and the QP layer are slow to import).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "hpn": ("HPNArm", "KinematicsEval"),
    "hpn_params": ("HPNParams", "PRAParams", "ActuationSlopes", "load_hpn_params", "N_SEG", "NQ", "NQ_ARM",
                   "Q_PER_SEG", "COORDINATE_NAMES"),
    "hpn_actuation": ("ConfigLimits",),
    "hpn_pinocchio": ("HPNPinocchio", "build_model", "export_urdf", "load_urdf_model", "urdf_string",
                      "to_pinocchio_q", "from_pinocchio_q"),
    "delta": ("Delta",),
    "delta_geometry": ("GAMMA",),
    "delta_workspace": ("SingularityReport", "WorkspaceMargins"),
    "delta_floating": ("DeltaMount",),
    "omav": ("Omav", "OmavParams", "Allocation"),
    "aerial_dynamics": ("ArmDynamics", "ArmInertia", "Body", "pack_state", "specific_force", "static_wrench",
                        "pinocchio_wrench"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    if name not in _MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_MODULE_OF[name]}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
