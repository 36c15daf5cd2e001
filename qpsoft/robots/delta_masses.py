"""Mass budget of System A summed from the model file itself (seed 001, Sec. II-B and IV-B.2).

The paper states three totals: the manipulator assembly with its mounting base (0.72 kg), the part of it
moving relative to the base (0.28 kg) and the flying robot (4.1 kg, without the manipulator). The model
file lists parts; this module adds them up so that a report can show the totals next to the paper's.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..params import ModelReader, model_path
from .delta import MODEL_FILE

CHAINS = 3  # the delta's three kinematic chains


@dataclass(frozen=True)
class MassBudget:
    """Masses [kg] summed from the parts of a model file.

    Attributes:
        moving_kg: bodies moving relative to the vehicle: per chain a proximal link, an elbow block, a
            distal rod pair and a wrist block, plus the end-effector platform.
        manipulator_kg: the moving bodies plus the delta's mounting base (servos and plate).
        vehicle_kg: the flying robot without the manipulator.
    """

    moving_kg: float
    manipulator_kg: float
    vehicle_kg: float

    @property
    def total_kg(self) -> float:
        """Vehicle and manipulator together [kg]."""
        return self.vehicle_kg + self.manipulator_kg

    @property
    def moving_share(self) -> float:
        """Moving mass over total mass (the paper's "less than 6 %")."""
        return self.moving_kg / self.total_kg

    def as_dict(self) -> dict[str, float]:
        """The three masses [kg] under the keys a report records (``masses.<key>``)."""
        return {"moving_kg": self.moving_kg, "manipulator_kg": self.manipulator_kg,
                "vehicle_kg": self.vehicle_kg}


def mass_budget(path: str | os.PathLike[str] | None = None) -> MassBudget:
    """The :class:`MassBudget` of a model file (default: the packaged ``delta_omav.yaml``)."""
    m = ModelReader(model_path(MODEL_FILE) if path is None else path)
    parts = ("proximal", "elbow", "distal", "wrist")
    per_chain = sum(m.scalar(f"masses.{part}_kg", lo=0.0) for part in parts)
    moving = CHAINS * per_chain + m.scalar("masses.platform_kg", lo=0.0)
    return MassBudget(moving_kg=moving, manipulator_kg=moving + m.scalar("masses.delta_base_kg", lo=0.0),
                      vehicle_kg=m.scalar("vehicle.mass_kg", positive=True))


def moving_kg(path: str | os.PathLike[str] | None = None) -> float:
    """Mass [kg] moving relative to the vehicle, summed from the model file."""
    return mass_budget(path).moving_kg


def manipulator_kg(path: str | os.PathLike[str] | None = None) -> float:
    """Manipulator mass [kg] with its mounting base, summed from the model file."""
    return mass_budget(path).manipulator_kg


def vehicle_kg(path: str | os.PathLike[str] | None = None) -> float:
    """Flying robot mass [kg] without the manipulator, from the model file."""
    return mass_budget(path).vehicle_kg
