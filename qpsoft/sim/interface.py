"""The System S plant interface, now in :mod:`qpsoft.interface`; the names stay importable here."""

from ..interface import (
    N_ARM_CHAMBERS,
    N_PRA_CHAMBERS,
    RANGE_TOL_PA,
    Measurement,
    PlantTruth,
    PressureCommand,
    SoftArmPlant,
    check_duration,
    check_pressures,
)

__all__ = ["N_ARM_CHAMBERS", "N_PRA_CHAMBERS", "RANGE_TOL_PA", "Measurement", "PlantTruth", "PressureCommand",
           "SoftArmPlant", "check_duration", "check_pressures"]
