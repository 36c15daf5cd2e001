"""The simulated plants: the truth the controllers face, deliberately not their model.

System S (seed 000): :class:`HPNPlant`, the HPN arm as a quasi-static Pinocchio chain of
sub-elements (:mod:`.arm_statics`) on a dynamic vane rotor (:mod:`.pra`), with proportional valves
(:mod:`.valves`) and motion capture (:mod:`.mocap`); :class:`NominalHPNPlant`, the controller's own
model as a plant (tests); :func:`make_plant` builds either from ``models/hpn_plant.yaml``
(:mod:`.hpn_params`). :mod:`.workspace` samples the plant's reachable poses (Fig. 3(a); also a
script, so it is not imported here).

System A (seed 001): :class:`AerialPlant`, the tilt-rotor base and the delta arm fully coupled, with
the servo model of :mod:`.servo`.

Every plant follows :class:`qpsoft.interface.Plant` (``command``, ``advance``, ``measure``,
``truth``) and draws its noise from its own seeded generator. This subpackage uses ``lie``,
``robots`` and ``interface``, never ``control`` or ``experiments``.
"""

from .aerial_plant import AerialPlant, SensorNoise, pack_arm_state
from .arm_statics import ArmStatics, Equilibrium, EquilibriumError
from .hpn_params import ArmPlantParams, HPNPlantParams, load_plant_params, with_overrides
from .hpn_plant import HPNPlant, make_plant
from .mocap import MocapParams, MotionCapture
from .nominal_plant import NominalHPNPlant
from .pra import PRA, PRAPlantParams
from .servo import ServoParams
from .valves import ValveBank, ValveParams

__all__ = [
    "PRA",
    "AerialPlant",
    "ArmPlantParams",
    "ArmStatics",
    "Equilibrium",
    "EquilibriumError",
    "HPNPlant",
    "HPNPlantParams",
    "MocapParams",
    "MotionCapture",
    "NominalHPNPlant",
    "PRAPlantParams",
    "SensorNoise",
    "ServoParams",
    "ValveBank",
    "ValveParams",
    "load_plant_params",
    "make_plant",
    "pack_arm_state",
    "with_overrides",
]
