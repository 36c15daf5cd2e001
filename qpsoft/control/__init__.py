"""Controllers.

System S (soft arm HPN on the rotary actuator PRA, seed 000 Sec. IV):

* :mod:`.controller` — :class:`SoftArmController`, the cycle as a pipeline over stage objects;
* :mod:`.stages` — the stages (measurement gate, state estimator, global IK, synchronizers, arm task
  step, PRA controller and its stiction aids) and what a cycle carries (:class:`StepStatus`,
  :class:`Command`);
* :mod:`.presets` — :class:`Preset` (which variant of each stage, as validated data), the Table II
  registry :data:`PRESETS`, the paper algorithm, and the :class:`SolverConfig` knob set;
* :mod:`.iterative`, :mod:`.allocation`, :mod:`.pbks` — the small-step / bounded IK, pressure
  allocation and Alg. 1 the stages use; :mod:`.planning` — target and roll planning;
  :mod:`.params` — the settings of ``models/hpn_control.yaml``; :mod:`.runner` — the closed loop.

System A (delta arm on a tilt-rotor hexacopter): :mod:`.aerial`.
"""

from .controller import SoftArmController, Stages, build_stages
from .params import ControlParams, load_control_params
from .presets import (PRESETS, ArmSpec, EstimationSpec, GlobalIKSpec, Preset, PRASpec, SolverConfig, SyncSpec,
                      get_preset)
from .stages import Command, GateSettings, MeasurementGate, StepStatus, load_gate_settings

__all__ = ["PRESETS", "ArmSpec", "Command", "ControlParams", "EstimationSpec", "GateSettings", "GlobalIKSpec",
           "MeasurementGate", "PRASpec", "Preset", "SoftArmController", "SolverConfig", "Stages", "StepStatus",
           "SyncSpec", "build_stages", "get_preset", "load_control_params", "load_gate_settings"]
