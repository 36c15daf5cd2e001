"""System A control (seed 001, Sec. III): delta servo commands and the base inverse-dynamics controller.

* :mod:`.params` — :class:`AerialControlParams`, the settings of ``models/delta_omav_control.yaml``
  (base allocation spelled ``pinv`` or ``qp:<solver>``);
* :mod:`.reference` — :class:`AerialReference` and the helpers that build it
  (:func:`base_reference_for_ee`, :func:`relative_ee_motion`);
* :mod:`.arm_modes` — the servo laws, position mode (Eq. 6, :func:`servo_position_targets`,
  :func:`project_to_workspace`) and velocity mode (Eq. 7–8, :func:`servo_velocity_commands`), and the
  arm stage :class:`ServoCommander`;
* :mod:`.base_control` — pose errors (Eq. 12–13), the PID (Eq. 11, :class:`BasePID`), the base inverse
  dynamics (Eq. 10, :class:`BaseInertia`) and the coupling wrench δ (Eq. 9, :class:`CouplingWrench`);
* :mod:`.filters` — :class:`LowPass` and the :class:`AccelerationEstimator` of Sec. III-B;
* :mod:`.gate` — :class:`AerialGate`, which state estimates the controller uses (the safe state), and
  its :class:`AerialGateSettings`;
* :mod:`.status` — :class:`AerialStepStatus`, what a step clipped, projected, held, rejected or substituted;
* :mod:`.whole_body` — :class:`WholeBodyQP`, the one-QP alternative to the arm, base and allocation
  stages (limits and tasks in :mod:`.wb_limits`);
* :mod:`.controller` — :class:`AerialController`, the 200 Hz cycle over these stages.

Frames and units: world F_W (z up), base F_B (body rates and wrenches about its origin), delta F_D;
SI throughout (m, rad, s, N, N m).
"""

from .arm_modes import (ARM_MODES, ServoCommander, project_to_workspace, servo_position_targets,
                        servo_velocity_commands)
from .base_control import BaseInertia, BasePID, CouplingWrench, pose_errors, virtual_acceleration
from .controller import AerialController, base_inertia
from .filters import AccelerationEstimator, LowPass, MotionEstimate
from .gate import (AerialGate, AerialGateSettings, AerialVerdict, check_measurement_shapes, finite_measurement,
                   load_aerial_gate_settings)
from .params import (ALLOCATION_KINDS, ARM_MODELS, COMPENSATION_MODES, CONTROL_FILE, ROBOT_FILE, SCHEMES,
                     AerialControlParams)
from .reference import AerialReference, base_reference_for_ee, cross3, relative_ee_motion
from .status import AerialStepStatus

__all__ = ["ALLOCATION_KINDS", "ARM_MODELS", "ARM_MODES", "COMPENSATION_MODES", "CONTROL_FILE", "ROBOT_FILE", "SCHEMES",
           "AccelerationEstimator", "AerialControlParams", "AerialController", "AerialGate",
           "AerialGateSettings", "AerialReference", "AerialVerdict",
           "AerialStepStatus", "BaseInertia", "BasePID", "CouplingWrench", "LowPass", "MotionEstimate",
           "ServoCommander", "base_inertia", "base_reference_for_ee", "check_measurement_shapes", "cross3",
           "finite_measurement", "load_aerial_gate_settings", "pose_errors", "project_to_workspace",
           "relative_ee_motion",
           "servo_position_targets", "servo_velocity_commands", "virtual_acceleration"]
