"""The stages of the System S control cycle (Fig. 6), one small class each.

* :mod:`.estimation` — :class:`StateEstimator` (IV-B.1, cold from q0 or warm-started);
* :mod:`.global_ik` — :class:`GlobalIK` (IV-A.1, Eq. 9; ``pinv`` / ``qp:<solver>`` / ``nlp:<solver>``);
* :mod:`.sync` — :class:`PBKSSynchronizer` (Alg. 1), :class:`PassThrough` (q_d = q_g) and
  :class:`IncrementalReference` (no global IK);
* :mod:`.arm` — :class:`ArmTaskStep` (Eq. 11 PID in task space, Eq. 12 allocation);
* :mod:`.pra` — :class:`PRAController` (Eq. 13–14) with the optional stiction aids
  :class:`PRAHandoff`, :class:`SlipRelease` and :class:`FrictionFeedForward`;
* :mod:`.gate` — :class:`MeasurementGate` (which frames are used; the safe state) and its
  :class:`GateSettings`;
* :mod:`.cycle` — what a cycle carries between stages (:class:`Cycle`, :class:`ArmReference`) and
  reports (:class:`StepStatus`, :class:`Command`).

Which variant of each runs is a :class:`~qpsoft.control.presets.Preset`; the controller builds them.
"""

from .arm import ArmTaskStep, limit_task_step
from .cycle import ArmReference, Command, Cycle, StepStatus
from .estimation import StateEstimator
from .gate import LOST, GateSettings, MeasurementGate, Verdict, load_gate_settings, parse_frame
from .global_ik import Goal, GlobalIK, ik_score
from .pra import FrictionFeedForward, PRAController, PRAHandoff, RateFeedForward, SlipRelease
from .sync import IncrementalReference, PassThrough, PBKSSynchronizer, Synchronizer

__all__ = ["LOST", "ArmReference", "ArmTaskStep", "Command", "Cycle", "FrictionFeedForward", "GateSettings",
           "GlobalIK", "Goal", "IncrementalReference", "MeasurementGate", "Verdict", "load_gate_settings",
           "parse_frame", "PBKSSynchronizer", "PRAController", "PRAHandoff", "PassThrough",
           "RateFeedForward", "SlipRelease", "StateEstimator", "StepStatus", "Synchronizer", "ik_score", "limit_task_step"]
