"""A pure roll residual in a bent configuration: the torsion-aware model keeps it out of the
bending pressures (Sec. IV-B.2, Eq. 11–12), the torsion-free model bends the arm to absorb it.

Both algorithms: the paper's two-step pseudoinverse (Δq = J_c⁺ v, then ΔP = J_a⁺ Δq) and ours
(the bounded fit of J_a ΔP to the task effect of the same Δq's actuated part, under the pressure
polytope and rate bounds).
"""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft.control.controller import SoftArmController
from qpsoft.control.iterative import damped_pinv_step
from qpsoft.robots.hpn import HPNArm

P_BENT = np.tile([0.4e5, -0.3e5, 1.2e5], 4)  # every segment bent, well inside the polytope [Pa]
ROLL = np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # a 1° roll residual about the tool axis, no position


@pytest.fixture(scope="module")
def arm() -> HPNArm:
    return HPNArm.from_yaml()


def bending_bar(arm: HPNArm, preset: str, algorithm: str) -> float:
    """Largest bending input change [bar] the arm step asks for the pure roll residual (Eq. 11–12)."""
    ctrl = SoftArmController(arm, preset=preset, algorithm=algorithm)
    q = ctrl.arm.full_q(ctrl.arm.q_arm_from_inputs(P_BENT), 0.0)
    J_arm = ctrl.jac(q)[1][:, 1:]
    dq = damped_pinv_step(J_arm, ROLL, ctrl.params.estimation.damping)  # Eq. (11), torsion columns kept
    dP = ctrl.allocator.allocate(P_BENT, dq, J_arm).P - P_BENT  # Eq. (12)
    return float(np.max(np.abs(dP.reshape(4, 3)[:, :2]))) / 1e5


@pytest.mark.parametrize("algorithm", ["paper", "qpsoft"])
def test_roll_residual_gives_no_bending_pressure_with_torsion(arm: HPNArm, algorithm: str) -> None:
    full = bending_bar(arm, "full", algorithm)
    torsion_free = bending_bar(arm, "torsion_free", algorithm)
    assert full < 0.01  # near zero: the torsion coordinates take the roll
    assert torsion_free > 0.05 and torsion_free > 10.0 * full
