"""The delta arm on a floating base (seed 001, Sec. II-A and III-A): F_D placed in the base frame F_B.

:class:`DeltaMount` holds the placement and gives the end-effector position in the world (Eq. 3),
its Jacobian over base twist and servo rates (Eq. 4) and the servo targets of a world point (Eq. 6).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..lie import rot_x
from ..params import ModelReader, model_path
from .delta_geometry import MODEL_FILE

if TYPE_CHECKING:
    from .delta import Delta


@dataclass(frozen=True)
class DeltaMount:
    """Placement of F_D in the base frame F_B: translation B_p_D [m] and rotation B_R_D."""

    p_D: np.ndarray
    R_D: np.ndarray

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str] | None = None) -> DeltaMount:
        """The mount of a model file (default: the packaged ``delta_omav.yaml``)."""
        m = ModelReader(model_path(MODEL_FILE) if path is None else path)
        return cls(p_D=m.array("delta.mount_offset_m", shape=(3,)),
                   R_D=rot_x(math.radians(m.scalar("delta.mount_rotation_x_deg"))))

    def ee_position(self, delta: Delta, p_B: Any, R_B: Any, q: Any) -> np.ndarray:
        """W_p_E = W_p_B + W_R_B (B_p_D + B_R_D D_p_E(q)) [m] (Eq. 3)."""
        R_B = np.asarray(R_B, dtype=float)
        return np.asarray(p_B, dtype=float) + R_B @ (self.p_D + self.R_D @ delta.fk(q))

    def ee_jacobian(self, delta: Delta, R_B: Any, q: Any) -> np.ndarray:
        """J_E (3×9) with W_v_E = J_E [W_v_B; B_ω_B; q̇_D] (Eq. 4)."""
        R_B = np.asarray(R_B, dtype=float)
        p, J = delta.fk_jacobian(q)
        r = self.p_D + self.R_D @ p
        J_RB = -R_B @ np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return np.hstack([np.eye(3), J_RB, R_B @ self.R_D @ J])

    def joint_targets(self, delta: Delta, p_B: Any, R_B: Any, p_E: Any, strict: bool = False) -> np.ndarray:
        """q_D* = h_E⁻¹(W_p_B, W_R_B, W_p_E^d) [rad] (Eq. 6)."""
        R_B = np.asarray(R_B, dtype=float)
        p_B_E = np.asarray(p_E, dtype=float) - np.asarray(p_B, dtype=float)
        p_D_E = self.R_D.T @ (R_B.T @ p_B_E - self.p_D)
        return delta.ik(p_D_E, strict=strict)
