"""The nominal System S plant: the controller's own kinematic model (Eq. 4, Eq. 8) as a plant, for tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..interface import N_ARM_CHAMBERS, N_PRA_CHAMBERS, Measurement, PlantTruth, pressure_arrays
from ..interface import check_duration, check_pressures
from ..robots.hpn import Q_PER_SEG, HPNArm
from .hpn_params import HPNPlantParams

MAX_ADVANCE_S = 3600.0  # [s] longest advance() of a System S plant: 2.16 M integration steps, minutes of work


def check_advance(duration_s: Any) -> float:
    """A duration [s] for ``advance``: finite, ≥ 0 and at most :data:`MAX_ADVANCE_S` (longer runs are
    a loop of calls, so a mistyped duration cannot hang a run for hours)."""
    d = check_duration(duration_s)
    if d > MAX_ADVANCE_S:
        raise InputError(f"duration {d:g} s exceeds the {MAX_ADVANCE_S:g} s one advance() may cover; "
                         "advance in shorter calls")
    return d


class NominalHPNPlant:
    """The controller's own model as a plant (tests): no gravity, no noise, instant valves.

    ``q_arm = q0_arm + J_a P`` (Eq. 8 from vertical, torsion zero), pose = ``HPNArm.fk`` (Eq. 4). The
    PRA is a frictionless static spring: θ = θ_ref + k_τ (Δp − Δp_ref)/k_nom, clipped at the stroke,
    with k_nom = ``nominal_pra_stiffness`` (the full ±0.45 MPa differential reaches the stroke
    ends) and (θ_ref, Δp_ref) set by :meth:`reset`.
    """

    def __init__(self, params: HPNPlantParams, arm: HPNArm | None = None) -> None:
        self.params = params
        self.arm = arm if arm is not None else HPNArm.from_yaml(params.arm_file or None)
        self.reset()

    def reset(self, arm_pressures_Pa: Any = None, pra_pressures_Pa: Any = None, theta_rot: float = 0.0,
              rest_memory: None = None) -> None:
        """Start at t = 0 under these pressures [Pa] (default: arm vented, PRA at the bias), the PRA at
        ``theta_rot`` [rad], which becomes the spring's angle at this pressure difference.

        Raises:
            InputError: a ``rest_memory`` (this model has no TPU memory), an angle outside the stroke.
        """
        if rest_memory is not None:
            raise InputError("the nominal plant has no TPU memory to continue from (rest_memory must be None)")
        hpn = self.params.hpn
        p_arm = np.zeros(N_ARM_CHAMBERS) if arm_pressures_Pa is None else arm_pressures_Pa
        p_pra = np.full(N_PRA_CHAMBERS, hpn.pra.bias) if pra_pressures_Pa is None else pra_pressures_Pa
        lo, hi = hpn.pra.stroke
        theta = float(theta_rot)
        if not np.isfinite(theta) or not lo <= theta <= hi:
            raise InputError(f"theta_rot = {theta_rot} rad outside the stroke [{lo:.4f}, {hi:.4f}] rad")
        self.t = 0.0
        self._theta_ref = theta
        p_pra = check_pressures(p_pra, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        self._dp_ref = float(p_pra[0] - p_pra[1])
        self.command(p_arm, p_pra)

    def rest_memory(self) -> None:
        """No TPU memory in the controller's model (:meth:`HPNPlant.rest_memory`)."""

    def command(self, arm_pressures_Pa: Any, pra_pressures_Pa: Any = None) -> None:
        """As :meth:`HPNPlant.command`; the arm and the PRA take their new shape at once."""
        arm_pressures_Pa, pra_pressures_Pa = pressure_arrays(arm_pressures_Pa, pra_pressures_Pa)
        hpn = self.params.hpn
        p_arm = check_pressures(arm_pressures_Pa, N_ARM_CHAMBERS, hpn.p_min, hpn.p_max, "arm pressures")
        p_pra = check_pressures(pra_pressures_Pa, N_PRA_CHAMBERS, hpn.pra.p_min, hpn.pra.p_max, "PRA pressures")
        self._p_arm, self._p_pra = p_arm, p_pra
        q_arm = self.arm.q_arm_from_inputs(self.arm.pressures_to_inputs(p_arm))
        dp = float(p_pra[0] - p_pra[1])
        lo, hi = hpn.pra.stroke
        theta = self._theta_ref + hpn.pra.k_tau * (dp - self._dp_ref) / self.params.nominal_pra_stiffness
        self._q = self.arm.full_q(q_arm, min(max(theta, lo), hi))

    def advance(self, duration_s: float) -> None:
        """Let ``duration_s`` [s] (≤ :data:`MAX_ADVANCE_S`) pass; the model is static, so only the clock moves."""
        self.t += check_advance(duration_s)

    def measure(self) -> Measurement:
        """The exact pose at the current time (no noise, latency or dropouts)."""
        return Measurement(t=self.t, T_world_ee=self.arm.fk(self._q), theta_rot=float(self._q[0]), valid=True)

    def truth(self) -> PlantTruth:
        """Ground truth; the segment poses are the model's FK like the end-effector pose."""
        T = self.arm.fk(self._q)
        lo, hi = self.params.hpn.pra.stroke
        return PlantTruth(
            t=self.t, T_world_ee=T, theta_rot=float(self._q[0]), omega_rot=0.0,
            arm_pressures_Pa=self._p_arm.copy(), pra_pressures_Pa=self._p_pra.copy(),
            arm_commands_Pa=self._p_arm.copy(), pra_commands_Pa=self._p_pra.copy(), q=self._q.copy(),
            equilibrium_residual=0.0, newton_iterations=0, reaction_wrench=np.full(6, np.nan),
            pra_torque_Nm=self.params.hpn.pra.k_tau * float(self._p_pra[0] - self._p_pra[1]),
            at_end_stop=bool(self._q[0] <= lo or self._q[0] >= hi), T_world_segments=self._segment_poses(),
        )

    def _segment_poses(self) -> np.ndarray:
        """Base and segment end poses (n_seg + 1, 4, 4) from the model's FK: the partial products of
        Eq. (3), each the FK with the later segments set to the identity (all their coordinates 0)."""
        n_seg = len(self.params.hpn.length)
        Q = np.tile(self._q, (n_seg + 1, 1))
        for i in range(n_seg):
            Q[i, 1 + Q_PER_SEG * i:] = 0.0
        return self.arm.fk_batch(Q)

    def __repr__(self) -> str:
        return f"NominalHPNPlant(t={self.t:.3f} s)"
