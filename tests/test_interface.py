"""qpsoft.interface: the types and protocols both systems' controllers and plants share."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import qpsoft
from qpsoft import interface
from qpsoft.control.controller import SoftArmController
from qpsoft.control.runner import TrackingController
from qpsoft.errors import InputError
from qpsoft.interface import (
    Controller,
    Plant,
    PressureCommand,
    SoftArmPlant,
    check_duration,
    check_pressures,
    pressure_arrays,
)
from qpsoft.sim.hpn_plant import make_plant

PACKAGE = Path(qpsoft.__file__).parent
BAR, MPA = 1e5, 1e6


def _imports(path: Path) -> set[str]:
    """Absolute names of the qpsoft modules and third-party packages a module imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            mod = ".".join(p for p in (base, node.module or "") if p)
            out |= {mod} if node.module else {f"{mod}.{a.name}" for a in node.names}
    return out


def test_interface_sits_below_control_and_sim() -> None:
    allowed = {"__future__", "dataclasses", "typing", "numpy", "qpsoft.errors", "qpsoft.lie"}
    assert _imports(PACKAGE / "interface.py") <= allowed


def test_no_control_module_imports_the_simulator() -> None:
    for path in sorted((PACKAGE / "control").glob("*.py")):
        sim = {m for m in _imports(path) if m == "qpsoft.sim" or m.startswith("qpsoft.sim.")}
        assert not sim, f"{path.name} imports {sim}"


@pytest.mark.parametrize("kind", ["default", "nominal"])
def test_system_s_plants_implement_both_protocols(kind: str) -> None:
    plant = make_plant(kind, seed=0)
    assert isinstance(plant, Plant) and isinstance(plant, SoftArmPlant)


def test_controllers_implement_the_protocol() -> None:
    assert isinstance(SoftArmController(), Controller)
    assert isinstance(TrackingController(object(), lambda t: t, 0.01), Controller)


def test_a_pressure_command_and_two_vectors_command_the_same() -> None:
    arm, pra = np.full(16, 1.2 * BAR), np.array([0.3 * MPA, 0.15 * MPA])
    a, b = make_plant("nominal"), make_plant("nominal")
    a.command(PressureCommand(arm, pra))
    b.command(arm, pra)
    np.testing.assert_array_equal(a.truth().T_world_ee, b.truth().T_world_ee)
    np.testing.assert_array_equal(a.truth().pra_commands_Pa, pra)


def test_pressure_arrays() -> None:
    arm, pra = np.zeros(16), np.zeros(2)
    assert pressure_arrays(PressureCommand(arm, pra)) == (arm, pra)
    assert pressure_arrays(arm, pra) == (arm, pra)
    with pytest.raises(InputError, match="arm_pressures"):
        pressure_arrays(arm)


def test_check_pressures() -> None:
    np.testing.assert_array_equal(check_pressures([-0.5, 3e5 + 0.5], 2, 0.0, 3e5, "p"), [0.0, 3e5])
    for bad, match in (([0.0], "shape"), ([0.0, np.nan], "NaN"), ([0.0, 3e5 + 2.0], r"p\[1\]")):
        with pytest.raises(InputError, match=match):
            check_pressures(bad, 2, 0.0, 3e5, "p")


def test_check_duration() -> None:
    assert check_duration(0.1) == 0.1 and check_duration(0) == 0.0
    for bad in (-1e-3, np.inf, "soon"):
        with pytest.raises(InputError, match="duration"):
            check_duration(bad)


def test_plant_modules_use_the_interface_types() -> None:
    from qpsoft.sim import aerial_plant

    assert aerial_plant.AerialCommand is interface.AerialCommand
    assert aerial_plant.AerialMeasurement is interface.AerialMeasurement
